from dataclasses import replace

import numpy as np
import pytest

from usan_gym.agent import SensorSpec
from usan_gym.agents.objectives import (
    OBJECTIVES,
    ObjectiveParams,
    Rollout,
    collision_mask,
    scan_clearance,
    validate_objective_names,
)
from usan_gym.agents.scene import CorridorEstimate, PerceivedGroup, Scene, estimate_corridor, scan_to_points
from usan_gym.geometry import scan_angles

P = ObjectiveParams()
SENSORS = SensorSpec()


def points_of(scan):
    """The robot's scan as points (270 deg, 10 m)."""
    return scan_to_points(scan, SENSORS.scan_fov, SENSORS.scan_range)


def rollout_of(poses, dt=0.1):
    poses = np.asarray(poses, dtype=float)
    if poses.ndim == 2:
        poses = poses[:, None, :]
    t = dt * np.arange(1, poses.shape[1] + 1)
    return Rollout(samples=np.zeros((poses.shape[0], 2)), poses=poses, times=t, dt=dt)


def still(points, yaw=0.0, steps=5):
    """Trajectories standing at each point (N, steps, 3)."""
    p = np.asarray(points, dtype=float)
    return np.repeat(np.column_stack([p, np.full(len(p), yaw)])[:, None, :], steps, axis=1)


def raycast(lines, fov=None, n=271, rmax=10.0, circles=()):
    """Ranges of a scan against infinite lines (point, direction) and circles (centre, radius)."""
    a = scan_angles(n, np.deg2rad(270.0) if fov is None else fov)
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    r = np.full(n, rmax)
    for p, u in lines:
        nrm = np.array([-u[1], u[0]])
        denom = d @ nrm
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (np.asarray(p) @ nrm) / denom
        r = np.minimum(r, np.where((t > 0) & np.isfinite(t), t, rmax))
    for c, rad in circles:
        b = d @ np.asarray(c)
        disc = b * b - (np.dot(c, c) - rad * rad)
        t = b - np.sqrt(np.maximum(disc, 0.0))
        r = np.minimum(r, np.where((disc >= 0) & (t > 0), t, rmax))
    return r


def corridor_lines(width, offset, phi):
    u = np.array([np.cos(phi), np.sin(phi)])
    n = np.array([-u[1], u[0]])
    return [(n * (width / 2 - offset), u), (n * (-width / 2 - offset), u)]


# ----------------------------------------------------------------------------- scene


def test_scene_validation():
    s = Scene(scan_points=[], goal=[1.0, 2.0])
    assert s.scan_points.shape == (0, 2) and s.people_velocities.shape == (0, 2)
    with pytest.raises(ValueError):
        Scene(scan_points=np.zeros((3, 3)), goal=[1.0, 0.0])
    with pytest.raises(ValueError):
        Scene(scan_points=[], goal=[np.nan, 0.0])
    with pytest.raises(ValueError):
        Scene(scan_points=[], goal=[1.0, 0.0], people_positions=np.zeros((2, 2)), people_velocities=np.zeros((3, 2)))
    with pytest.raises(ValueError):
        Scene(scan_points=[], goal=[1.0, 0.0], social_goal=[1.0, 2.0])
    with pytest.raises(ValueError):
        Scene(scan_points=[], goal=[1.0, 0.0], corridor=(0.0, 0.0, -1.0))
    s = Scene(scan_points=[], goal=[1, 0], corridor=(0.1, 0.2, 2.0), groups=[((1, 1), 0.5)])
    assert isinstance(s.corridor, CorridorEstimate) and isinstance(s.groups[0], PerceivedGroup)


def test_scan_to_points_drops_max_range():
    scan = np.array([1.0, 10.0, 2.0, np.inf, 0.0])
    pts = scan_to_points(scan, fov_rad=np.pi, range_max=10.0)  # beams at -90, -45, 0, 45, 90 deg
    np.testing.assert_allclose(pts, [[0.0, -1.0], [2.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("phi", [0.0, 0.5, -1.1, 2.6])
@pytest.mark.parametrize("offset", [-0.6, 0.0, 0.35])
def test_estimate_corridor_off_centre_and_rotated(phi, offset):
    width = 2.4
    rng = np.random.default_rng(0)
    scan = raycast(corridor_lines(width, offset, phi)) + rng.normal(0, 0.01, 271)
    goal = 6.0 * np.array([np.cos(phi), np.sin(phi)])
    c = estimate_corridor(points_of(scan), goal)
    assert c is not None
    assert c.width == pytest.approx(width, abs=0.03)
    assert c.offset == pytest.approx(offset, abs=0.03)
    assert abs(np.angle(np.exp(1j * (c.direction - phi)))) < np.deg2rad(1.5)
    # goal behind: the axis flips and so does the offset (left/right swap)
    c2 = estimate_corridor(points_of(scan), -goal)
    assert c2.offset == pytest.approx(-offset, abs=0.03)
    assert abs(np.angle(np.exp(1j * (c2.direction - phi - np.pi)))) < np.deg2rad(1.5)


def test_estimate_corridor_ignores_a_person_and_picks_goal_axis():
    lines = corridor_lines(2.0, 0.2, 0.0)
    scan = raycast(lines, circles=[((2.5, 0.3), 0.12), ((2.5, 0.6), 0.12)])
    c = estimate_corridor(points_of(scan), np.array([5.0, 0.0]))
    assert c is not None and c.width == pytest.approx(2.0, abs=0.03) and c.offset == pytest.approx(0.2, abs=0.03)
    # a crossing: walls 2.0 m apart along x and 3.0 m apart along y; the goal picks the axis
    pts = points_of(raycast(lines))
    pts_y = points_of(raycast(corridor_lines(3.0, 0.0, np.pi / 2)))
    both = np.concatenate([pts[np.abs(pts[:, 0]) > 1.6], pts_y[np.abs(pts_y[:, 1]) > 1.1]])
    cy = estimate_corridor(both, np.array([0.0, 5.0]))
    assert cy is not None and cy.width == pytest.approx(3.0, abs=0.05)
    assert abs(np.angle(np.exp(1j * (cy.direction - np.pi / 2)))) < np.deg2rad(2)


def test_estimate_corridor_none():
    goal = np.array([5.0, 0.0])
    assert estimate_corridor(np.zeros((0, 2)), goal) is None
    one_wall = [corridor_lines(2.0, 0.0, 0.0)[0]]
    assert estimate_corridor(points_of(raycast(one_wall)), goal) is None
    assert estimate_corridor(points_of(raycast(corridor_lines(6.0, 0.0, 0.0))), goal) is None
    assert estimate_corridor(points_of(raycast(corridor_lines(1.0, 0.0, 0.0))), goal) is None
    rng = np.random.default_rng(2)
    clutter = rng.uniform(-5, 5, (200, 2))
    assert estimate_corridor(clutter, goal) is None


# ----------------------------------------------------------------------------- objectives


def test_registry_names_shapes_and_absent_inputs():
    assert set(OBJECTIVES) == {"goal", "path", "obstacle", "personal_space", "activity_space", "right_side",
                               "o_space", "social_goal"}
    rng = np.random.default_rng(0)
    ro = rollout_of(rng.uniform(-2, 2, (400, 17, 3)))
    empty = Scene(scan_points=[], goal=[3.0, 0.0])
    for name, obj in OBJECTIVES.items():
        c = obj(ro, empty)
        assert c.shape == (400,) and np.isfinite(c).all(), name
        if name not in ("goal", "path"):
            np.testing.assert_array_equal(c, 0.0, err_msg=name)
    assert validate_objective_names(["goal", "path"]) == ("goal", "path")
    with pytest.raises(ValueError):
        validate_objective_names(["goal", "nope"])
    with pytest.raises(ValueError):
        validate_objective_names(["goal", "goal"])


def test_goal_cost_distance_and_heading():
    scene = Scene(scan_points=[], goal=[3.0, 0.0])
    ro = rollout_of([[1.0, 0.0, 0.0], [1.0, 0.0, np.pi / 2], [3.0, 0.0, 0.0]])
    c = OBJECTIVES["goal"](ro, scene)
    np.testing.assert_allclose(c, [2.0, 2.0 + P.heading_weight * np.pi / 2, 0.0], atol=1e-12)
    # with a goal yaw, at the goal the yaw error counts
    scene = Scene(scan_points=[], goal=[3.0, 0.0], goal_yaw=np.pi / 2)
    c = OBJECTIVES["goal"](rollout_of([[3.0, 0.0, 0.0], [3.0, 0.0, np.pi / 2]]), scene)
    np.testing.assert_allclose(c, [P.heading_weight * np.pi / 2, 0.0], atol=1e-12)
    # the social goal replaces the goal as the target
    scene = Scene(scan_points=[], goal=[3.0, 0.0], social_goal=[1.0, 1.0, 0.0])
    c = OBJECTIVES["goal"](rollout_of([[1.0, 1.0, 0.0], [3.0, 0.0, 0.0]]), scene)
    assert c[0] == pytest.approx(0.0) and c[1] > 2.0


def test_path_cost():
    scene = Scene(scan_points=[], goal=[4.0, 0.0])
    ro = rollout_of([[2.0, 1.0, 0.0], [2.0, -0.5, 0.0], [5.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    np.testing.assert_allclose(OBJECTIVES["path"](ro, scene), [1.0, 0.5, np.sqrt(2.0), 1.0], atol=1e-12)


def test_scan_clearance_matches_brute_force():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-3, 3, (271, 2))
    ro = rollout_of(rng.uniform(-2, 2, (300, 17, 3)))
    scene = Scene(scan_points=pts, goal=[1.0, 0.0])
    got, now = scan_clearance(ro, scene, P)
    cap = P.robot_radius + P.obstacle_influence
    brute = np.linalg.norm(ro.xy[:, :, None, :] - pts[None, None], axis=-1).min(axis=2)
    np.testing.assert_allclose(got, np.minimum(brute, cap), atol=1e-12)
    assert now == pytest.approx(min(np.linalg.norm(pts, axis=1).min(), cap))


def test_obstacle_cost_and_collision_mask():
    scene = Scene(scan_points=[[1.0, 0.0]], goal=[3.0, 0.0])
    # gaps (clearance - r): 0.64 m (beyond d_inf = 0.6: free), 0.5 m (cost 1/0.5 - 1/0.6), far (free)
    ro = rollout_of(still([[0.1, 0.0], [0.24, 0.0], [1.0, 2.0]], steps=3))
    cost = OBJECTIVES["obstacle"](ro, scene)
    np.testing.assert_allclose(cost, [0.0, 1 / 0.5 - 1 / 0.6, 0.0], atol=1e-9)
    np.testing.assert_array_equal(collision_mask(ro, scene, P), [False, False, False])
    hit = rollout_of(still([[0.68, 0.0], [0.7, 0.0]], steps=2))  # clearances 0.32 and 0.30 m
    np.testing.assert_array_equal(collision_mask(hit, scene, P), [False, True])  # r + margin = 0.31


def test_collision_escape_rule():
    scene = Scene(scan_points=[[0.2, 0.0]], goal=[3.0, 0.0])  # already closer than r + margin
    ro = rollout_of([[[-0.1, 0.0, 0.0]], [[0.05, 0.0, 0.0]], [[0.0, 0.1, 0.0]]])
    np.testing.assert_array_equal(collision_mask(ro, scene, P), [False, True, False])


def test_people_collision_mask_uses_prediction():
    # a person 3 m ahead walking towards the robot at 1 m/s reaches x = 1.5 at t = 1.5 s
    scene = Scene(scan_points=[], goal=[5.0, 0.0], people_positions=[[3.0, 0.0]], people_velocities=[[-1.0, 0.0]])
    wait = rollout_of(still([[1.5, 0.0], [1.5, 1.5]], steps=17))
    np.testing.assert_array_equal(collision_mask(wait, scene, P), [True, False])
    np.testing.assert_array_equal(collision_mask(wait, scene, P, include_people=False), [False, False])


def test_people_collision_keeps_the_person_margin_beyond_the_body():
    # a standing person 0.26 + 0.25 + 0.08 m ahead: inside a 0.1 m person margin, outside a 0.05 m one
    scene = Scene(scan_points=[], goal=[5.0, 0.0], people_positions=[[1.0 + 0.59, 0.0]],
                  people_velocities=[[0.0, 0.0]])
    forward = rollout_of(still([[1.0, 0.0]], steps=3))
    body = replace(P, robot_radius=0.26, person_radius=0.25)
    assert collision_mask(forward, scene, replace(body, person_margin=0.1)).tolist() == [True]
    assert collision_mask(forward, scene, replace(body, person_margin=0.05)).tolist() == [False]
    # the scan margin does not widen it: only person_margin counts for people
    assert collision_mask(forward, scene, replace(body, margin=0.2, person_margin=0.05)).tolist() == [False]


def test_usan_plans_with_the_body_model_and_its_person_margin():
    from usan_gym.agents import UsanAgent

    params = UsanAgent.pretrained().planner.params
    assert (params.person_radius, params.person_margin, params.margin) == (0.25, 0.1, 0.05)


def cut(g):
    return max(0.0, g - P.ps_cutoff) / (1.0 - P.ps_cutoff)


def test_personal_space_asymmetric_and_predicted():
    obj = OBJECTIVES["personal_space"]
    static = Scene(scan_points=[], goal=[5, 0], people_positions=[[0.0, 0.0]])
    ro = rollout_of(still([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [3.0, 3.0]], steps=1))
    c = obj(ro, static)
    g = cut(np.exp(-0.5 / P.ps_sigma**2))
    np.testing.assert_allclose(c[:3], g, rtol=1e-6)  # symmetric when standing (float32 inside)
    assert c[3] == 0.0  # beyond the cutoff
    moving = Scene(scan_points=[], goal=[5, 0], people_positions=[[0.0, 0.0]], people_velocities=[[1.0, 0.0]])
    t0 = rollout_of(still([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]], steps=1), dt=1e-9)  # no motion yet
    c = obj(t0, moving)
    sf = P.ps_sigma + P.ps_speed_gain * 1.0
    np.testing.assert_allclose(c, [cut(np.exp(-0.5 / sf**2)), g, g], rtol=1e-6)  # larger in front
    assert c[0] > c[1]
    # standing where the walker will be later costs more than standing where it was
    ro = rollout_of(still([[1.0, 0.0], [-1.0, 0.0]], steps=10))
    c = obj(ro, moving)
    assert c[0] > c[1]


def test_activity_space_time():
    zone = np.array([[1.0, -0.5], [2.0, -0.5], [2.0, 0.5], [1.0, 0.5]])
    scene = Scene(scan_points=[], goal=[3.0, 0.0], activity_zones=[zone])
    half = 2.0 + P.robot_radius + 0.5 * P.zone_margin
    ro = rollout_of(still([[1.5, 0.0], [2.1, 0.0], [half, 0.0], [5.0, 0.0]], steps=10))
    np.testing.assert_allclose(OBJECTIVES["activity_space"](ro, scene), [1.0, 1.0, 0.5, 0.0], atol=1e-9)


def test_right_side_cost():
    obj = OBJECTIVES["right_side"]
    scene = Scene(scan_points=[], goal=[3, 0], corridor=CorridorEstimate(0.0, 0.0, 2.0))
    ro = rollout_of(still([[1.0, -0.5], [1.0, 0.0], [1.0, -0.8], [1.0, 0.5]], steps=3))
    np.testing.assert_allclose(obj(ro, scene), [0.0, 0.5, 0.0, 1.0], atol=1e-12)
    # robot 0.3 m left of centre, corridor axis along +y of the robot frame: lateral = 0.3 - x
    scene = Scene(scan_points=[], goal=[0, 3], corridor=CorridorEstimate(0.3, np.pi / 2, 2.0))
    ro = rollout_of(still([[0.0, 1.0], [0.8, 1.0]], steps=2))
    np.testing.assert_allclose(obj(ro, scene), [0.8, 0.0], atol=1e-12)


def test_o_space_cost():
    scene = Scene(scan_points=[], goal=[3, 0], groups=[PerceivedGroup(np.array([2.0, 0.0]), 1.0)])
    ro = rollout_of(still([[2.0, 0.0], [1.0, 0.0], [1.5, 0.0], [0.0, 0.0]], steps=10))
    tau = P.o_space_tolerance
    np.testing.assert_allclose(OBJECTIVES["o_space"](ro, scene), [1.0 - tau, 0.0, 0.5 - tau, 0.0], atol=1e-12)


def test_social_goal_cost():
    obj = OBJECTIVES["social_goal"]
    scene = Scene(scan_points=[], goal=[3, 0], social_goal=[1.0, 1.0, np.pi])
    ro = rollout_of([[1.0, 1.0, np.pi], [1.0, 1.0, 0.0], [1.0, 0.0, np.pi / 2]])
    c = obj(ro, scene)
    np.testing.assert_allclose(c[:2], [0.0, P.heading_weight * np.pi], atol=1e-12)
    assert c[2] == pytest.approx(1.0)  # 1 m away, facing it
    np.testing.assert_array_equal(obj(ro, Scene(scan_points=[], goal=[3, 0])), 0.0)


def test_params_validation():
    with pytest.raises(ValueError):
        ObjectiveParams(ps_sigma=0.0)
    with pytest.raises(ValueError):
        ObjectiveParams(margin=-0.1)


def _straight_rollouts(speeds, horizon=1.7, dt=0.1) -> Rollout:
    """Straight trajectories along +x at constant ``speeds`` [m/s] over ``horizon`` [s]."""
    t = np.arange(1, int(round(horizon / dt)) + 1) * dt
    speeds = np.asarray(speeds, dtype=float)
    poses = np.zeros((len(speeds), len(t), 3))
    poses[:, :, 0] = speeds[:, None] * t[None]
    return Rollout(samples=np.stack([speeds, np.zeros_like(speeds)], axis=1), poses=poses, times=t, dt=dt)


def test_a_goal_to_pass_through_is_not_braked_for():
    ro = _straight_rollouts([0.2, 0.6, 1.0, 1.2])  # end points 0.34, 1.02, 1.7 and 2.04 m ahead
    stop = OBJECTIVES["goal"](ro, Scene(scan_points=[], goal=[1.0, 0.0]))
    assert np.argmin(stop) == 1  # the end pose error brakes to end on the goal
    passing = OBJECTIVES["goal"](ro, Scene(scan_points=[], goal=[1.0, 0.0], goal_pass_radius=0.2))
    assert np.argmin(passing) == 3 and np.all(np.diff(passing[1:]) < 0)  # the earliest arrival wins
    assert passing[0] == pytest.approx(stop[0])  # never reaches it: the end pose error as before
    assert np.all(passing[1:] <= 0.0)
    # a social goal is stopped on whatever the radius
    social = Scene(scan_points=[], goal=[1.0, 0.0], social_goal=[1.0, 0.0, 0.0], goal_pass_radius=0.2)
    assert np.argmin(OBJECTIVES["goal"](ro, social)) == 1
    with pytest.raises(ValueError, match="goal_pass_radius"):
        Scene(scan_points=[], goal=[1.0, 0.0], goal_pass_radius=0.0)
