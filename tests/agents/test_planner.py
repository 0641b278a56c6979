import subprocess
import sys

import numpy as np
import pytest

from usan_gym.agent import SensorSpec
from usan_gym.agents.dwa import DWA_OBJECTIVES, DWA_WEIGHTS
from usan_gym.agents.objectives import OBJECTIVES, PERSON_ESCAPE_GAIN, ObjectiveParams
from usan_gym.agents.planner import PlanRecord, TrajectoryPlanner, rollout_arcs
from usan_gym.agents.scene import Scene, scan_to_points
from usan_gym.geometry import scan_angles
from usan_gym.types import RobotLimits

LIMITS = RobotLimits()
SENSORS = SensorSpec()


def test_rollout_arcs_exact():
    t = np.array([0.5, 1.0, 2.0])
    poses = rollout_arcs(np.array([[0.5, 0.0], [0.5, 1.0], [0.0, 1.0], [0.4, -0.8]]), t)
    np.testing.assert_allclose(poses[0], np.column_stack([0.5 * t, 0 * t, 0 * t]), atol=1e-15)
    for k, (v, w) in enumerate([(0.5, 1.0), (0.0, 1.0), (0.4, -0.8)], start=1):
        expected = np.column_stack([v / w * np.sin(w * t), v / w * (1 - np.cos(w * t)), w * t])
        np.testing.assert_allclose(poses[k], expected, atol=1e-12)
    # a tiny omega matches the straight line to first order
    tiny = rollout_arcs(np.array([[1.0, 1e-12]]), t)
    np.testing.assert_allclose(tiny[0, :, 0], t, atol=1e-12)
    assert np.isfinite(tiny).all()


@pytest.mark.parametrize("velocity", [(0.0, 0.0), (0.5, 0.7), (0.8, -1.5), (-0.2, 1.5)])
def test_choice_stays_inside_dynamic_window(velocity):
    planner = TrajectoryPlanner(LIMITS)
    rng = np.random.default_rng(0)
    scene = Scene(scan_points=rng.uniform(-4, 4, (100, 2)), goal=[3.0, 2.0],
                  people_positions=[[2.0, -1.0]], people_velocities=[[0.0, 0.5]])
    rec = planner.plan(scene, velocity, ("goal", "personal_space"))
    v_lo, v_hi, w_lo, w_hi = LIMITS.dynamic_window(*velocity)
    assert v_lo - 1e-12 <= rec.v <= v_hi + 1e-12 and w_lo - 1e-12 <= rec.omega <= w_hi + 1e-12
    assert np.all((rec.samples[:, 0] >= v_lo - 1e-12) & (rec.samples[:, 0] <= v_hi + 1e-12))
    assert np.all((rec.samples[:, 1] >= w_lo - 1e-12) & (rec.samples[:, 1] <= w_hi + 1e-12))
    np.testing.assert_allclose(LIMITS.denormalize(rec.action), (rec.v, rec.omega), atol=1e-6)
    assert rec.action.dtype == np.float32


def test_record_contents():
    planner = TrajectoryPlanner(LIMITS)
    rec = planner.plan(Scene(scan_points=[], goal=[3.0, 0.0]), (0.3, 0.0), ("goal", "path"))
    assert isinstance(rec, PlanRecord)
    assert rec.samples.shape == (400, 2) and rec.trajectories.shape == (400, 17, 3)
    assert rec.objective_names == ("goal", "path", "obstacle")
    assert rec.objectives.shape == (400, 3) and rec.valid.shape == (400,) and rec.scores.shape == (400,)
    assert not rec.fallback and 0 <= rec.index < 400
    assert np.isfinite(rec.scores[rec.valid]).all() and not np.isnan(rec.scores).any()
    assert rec.scores[rec.index] <= rec.scores[rec.valid].min() * (1 + 1e-9)


def test_straight_in_free_space():
    planner = TrajectoryPlanner(LIMITS)
    scene = Scene(scan_points=[], goal=[5.0, 0.0])
    for method in ("paccet", "weighted_sum"):
        rec = planner.plan(scene, (0.4, 0.0), ("goal", "path"), method=method)
        assert rec.omega == 0.0
        assert rec.v == pytest.approx(0.5)  # accelerate: v + accel * dt


def test_turns_away_from_wall_ahead():
    planner = TrajectoryPlanner(LIMITS)
    wall = np.column_stack([np.full(81, 1.2), np.linspace(-2, 2, 81)])  # wall 1.2 m ahead
    scene = Scene(scan_points=wall, goal=[3.0, 0.3])
    free = planner.plan(Scene(scan_points=[], goal=[3.0, 0.3]), (0.6, 0.0), ("goal", "path"))
    rec = planner.plan(scene, (0.6, 0.0), ("goal", "path"))
    assert not rec.fallback
    straight = np.flatnonzero(rec.samples[:, 1] == 0.0)
    assert not rec.valid[straight[rec.samples[straight, 0] >= 0.55]].any()  # driving on hits the wall
    assert abs(rec.omega) > 0.2 or rec.v < free.v - 0.15  # it turns away (or slows down hard)
    end = rec.trajectories[rec.index]
    assert np.min(np.linalg.norm(end[:, None, :2] - wall[None], axis=-1)) >= LIMITS.radius + 0.05


def test_no_valid_sample_gives_safe_fallback():
    planner = TrajectoryPlanner(LIMITS)
    # boxed in closely on every side: every arc (even standing) is within r + margin
    a = np.linspace(-np.pi, np.pi, 72, endpoint=False)
    ring = 0.3 * np.column_stack([np.cos(a), np.sin(a)])
    rec = planner.plan(Scene(scan_points=ring, goal=[0.0, 3.0]), (0.5, 0.0), ("goal",))
    assert rec.fallback and rec.index == -1 and not rec.valid.any()
    v_lo, v_hi, _, _ = LIMITS.dynamic_window(0.5, 0.0)
    assert rec.v == pytest.approx(v_lo)  # lowest reachable speed (braking)
    assert np.isfinite([rec.v, rec.omega]).all() and np.isfinite(rec.action).all()
    # escape rule: inside the margin but free to turn in place: it stops and turns towards the goal
    side = np.column_stack([np.linspace(-1, 1, 41), np.full(41, -0.3)])
    front = np.column_stack([np.full(41, 0.32), np.linspace(-1, 1, 41)])
    rec = planner.plan(Scene(scan_points=np.concatenate([side, front]), goal=[0.0, 3.0]), (0.0, 0.0), ("goal",))
    assert not rec.fallback or rec.omega > 0
    assert rec.v <= 0.05 + 1e-12 or not rec.fallback


def test_inside_a_persons_threshold_only_moving_away_is_allowed():
    params = ObjectiveParams(person_radius=0.25, person_margin=0.1)  # the USAN agent's: r + 0.35 = 0.61 m
    planner = TrajectoryPlanner(LIMITS, predict_people=True, allow_reverse=False, params=params)
    person = np.array([0.45, -0.25])  # 0.51 m away, ahead right: inside the threshold
    scene = Scene(scan_points=[], goal=[3.0, -1.5], people_positions=[person], people_velocities=[[0.0, 0.0]])
    rec = planner.plan(scene, (0.1, 0.0), ("goal",))
    now = np.hypot(*person)
    ends = rec.trajectories[rec.valid, -1, :2]
    assert np.all(np.hypot(*(ends - person).T) >= now + PERSON_ESCAPE_GAIN)  # every valid sample moves away
    if rec.fallback:  # nothing moves away yet: it stops and turns away from the person (to its left)
        assert rec.omega > 0.0
    else:
        assert np.hypot(*(rec.trajectories[rec.index, -1, :2] - person)) > now


def test_fallback_with_predicted_person():
    planner = TrajectoryPlanner(LIMITS, predict_people=True)
    # a person running into the robot from behind: every sample, even standing, is predicted to collide
    scene = Scene(scan_points=[], goal=[0.0, 3.0], people_positions=[[-1.0, 0.0]], people_velocities=[[2.0, 0.0]])
    rec = planner.plan(scene, (0.0, 0.0), ("goal",))
    # it stops and turns towards the goal: a turn on the spot cannot touch anyone (the footprint is a disc)
    assert rec.fallback and rec.v == 0.0 and rec.omega > 0.0
    # a person far behind: samples are valid again
    scene = Scene(scan_points=[], goal=[0.0, 3.0], people_positions=[[-3.0, 0.0]], people_velocities=[[0.5, 0.0]])
    assert not planner.plan(scene, (0.0, 0.0), ("goal",)).fallback
    # without prediction only the scan counts
    assert not TrajectoryPlanner(LIMITS, predict_people=False).plan(scene, (0.0, 0.0), ("goal",)).fallback


def test_no_reverse_option():
    rec = TrajectoryPlanner(LIMITS, allow_reverse=False).plan(Scene(scan_points=[], goal=[-3.0, 0.0]), (0.0, 0.0),
                                                          ("goal",))
    assert rec.samples[:, 0].min() == 0.0 and rec.v >= 0.0
    rec = TrajectoryPlanner(LIMITS).plan(Scene(scan_points=[], goal=[-3.0, 0.0]), (0.0, 0.0), ("goal",))
    assert rec.samples[:, 0].min() < 0.0


def test_dwa_style_configuration():
    planner = TrajectoryPlanner(LIMITS, predict_people=False)
    wall = np.column_stack([np.linspace(0, 4, 81), np.full(81, -1.0)])
    scene = Scene(scan_points=wall, goal=[4.0, 1.0])
    rec = planner.plan(scene, (0.3, 0.0), DWA_OBJECTIVES, weights=DWA_WEIGHTS, method="weighted_sum")
    assert rec.objective_names == ("goal", "path", "obstacle") and not rec.fallback
    assert rec.omega > 0  # turns towards the goal on the left


def test_bad_arguments():
    planner = TrajectoryPlanner(LIMITS)
    scene = Scene(scan_points=[], goal=[1.0, 0.0])
    with pytest.raises(ValueError):
        planner.plan(scene, (0.0, 0.0), ("nope",))
    with pytest.raises(ValueError):
        planner.plan(scene, (0.0, 0.0), ("goal",), method="sum")
    with pytest.raises(ValueError):
        planner.plan(scene, (np.nan, 0.0), ("goal",))
    with pytest.raises(ValueError):
        planner.plan(scene, (0.0, 0.0), ("goal",), weights={"nope": 1.0})
    with pytest.raises(ValueError):
        TrajectoryPlanner(LIMITS, v_samples=0)


def test_deterministic_and_all_objectives():
    rng = np.random.default_rng(3)
    scene = Scene(scan_points=rng.uniform(-5, 5, (271, 2)) * [1, 0.1] + [0, 1.6], goal=[5.0, 0.0],
                  people_positions=rng.uniform([1, -1], [5, 1], (10, 2)), people_velocities=rng.normal(0, 0.5, (10, 2)),
                  social_goal=[3.0, 0.5, 0.0], activity_zones=[np.array([[2, 0.5], [3, 0.5], [3, 1.0], [2, 1.0]])],
                  corridor=(0.1, 0.0, 2.5), groups=[((4.0, -1.0), 0.7)])
    planner = TrajectoryPlanner(LIMITS)
    a = planner.plan(scene, (0.5, 0.0), tuple(OBJECTIVES))
    b = planner.plan(scene, (0.5, 0.0), tuple(OBJECTIVES))
    assert a.index == b.index and np.array_equal(a.scores, b.scores)
    assert a.objectives.shape == (400, len(OBJECTIVES)) and not np.isnan(a.objectives).any()


def _corridor_scan(robot, walls_y, person, person_radius=0.2):
    """Ranges of a 271-beam 270 deg scan from pose ``robot`` against two walls y = const and a person disc."""
    a = scan_angles(271, np.deg2rad(270.0)) + robot[2]
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    r = np.full(271, 10.0)
    for y in walls_y:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (y - robot[1]) / d[:, 1]
        r = np.minimum(r, np.where((t > 0) & np.isfinite(t), t, 10.0))
    rel = person - robot[:2]
    b = d @ rel
    disc = b * b - (rel @ rel - person_radius**2)
    t = b - np.sqrt(np.maximum(disc, 0.0))
    return np.minimum(r, np.where((disc >= 0) & (t > 0), t, 10.0))


@pytest.mark.parametrize("person_y", [0.0, -0.4, 0.35])
def test_corridor_with_oncoming_walker_never_collides(person_y):
    """8 s in a 2.5 m corridor, a walker coming head-on at 1 m/s who never gives way; planner at 10 Hz."""
    from usan_gym.agents.scene import estimate_corridor
    from usan_gym.geometry import rotate_vectors, world_to_frame

    limits = RobotLimits()
    planner = TrajectoryPlanner(limits, allow_reverse=False)  # the laser does not see behind the robot
    walls = (-1.25, 1.25)
    pose = np.array([0.0, 0.0, 0.0])
    vel = np.array([0.0, 0.0])
    person, person_v = np.array([7.0, person_y]), np.array([-1.0, 0.0])
    goal_world = np.array([10.0, 0.0])
    min_person, min_wall = np.inf, np.inf
    objectives = ("goal", "personal_space", "right_side")
    weights = {"goal": 1.0, "personal_space": 3.0, "right_side": 2.0}  # personal space first, then keep right
    for _ in range(80):
        pts = scan_to_points(_corridor_scan(pose, walls, person), SENSORS.scan_fov, SENSORS.scan_range)
        goal = world_to_frame(goal_world, pose)
        scene = Scene(scan_points=pts, goal=goal, people_positions=world_to_frame(person, pose)[None],
                      people_velocities=rotate_vectors(person_v, -pose[2])[None],
                      corridor=estimate_corridor(pts, goal))
        rec = planner.plan(scene, vel, objectives, weights)
        assert np.isfinite([rec.v, rec.omega]).all()
        v, w = limits.apply_acceleration_limits(rec.v, rec.omega, *vel)
        step = rollout_arcs(np.array([[v, w]]), np.array([limits.dt]))[0, 0]  # exact arc over one period
        c, s = np.cos(pose[2]), np.sin(pose[2])
        pose = np.array([pose[0] + c * step[0] - s * step[1], pose[1] + s * step[0] + c * step[1], pose[2] + step[2]])
        vel = np.array([v, w])
        person = person + limits.dt * person_v
        min_person = min(min_person, np.linalg.norm(pose[:2] - person))
        min_wall = min(min_wall, min(abs(pose[1] - y) for y in walls))
    assert min_person > limits.radius + 0.2  # never touches the walker (body radius 0.2 m)
    assert min_wall > limits.radius + 0.03  # keeps (almost: scan beams are 1 deg apart) the 5 cm margin


def test_import_without_pybullet():
    code = (
        "import sys; sys.modules['pybullet'] = None\n"
        "import usan_gym.agents.planner as p, usan_gym.agents.objectives, usan_gym.agents.social_goals\n"
        "import usan_gym.agents.scene, usan_gym.agents.paccet\n"
        "assert 'usan_gym.envs' not in sys.modules, 'planner imported the simulator'\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
