"""Tests of usan_gym.envs.metrics on hand-made geometry and scripted episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usan_gym.envs.layout import ActivityZone, Box, CorridorSpec, GroupSpec, Layout, PersonSpec, QueueSpec
from usan_gym.envs.metrics import (
    CANONICAL_METRICS,
    STEP_FLAGS,
    SUPPLEMENTARY_METRICS,
    CorridorSides,
    EpisodeMetrics,
    PolygonSet,
    accelerations,
    crosses_queue_line,
    in_any_polygon,
    inside_o_space,
    jerks,
    lateral_offset,
    queue_tail_goal,
    reference_path_length,
    step_crosses_queue,
    surface_distances,
)
from usan_gym.envs.state import WorldState
from usan_gym.geometry import points_in_polygon

R_ROBOT, R_PERSON, DT = 0.26, 0.25, 0.1


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------


def make_state(
    pose: tuple[float, float, float],
    v: float = 0.0,
    people: list[tuple[float, float]] | None = None,
    active: list[bool] | None = None,
    t: float = 0.0,
) -> WorldState:
    pts = np.array(people if people else np.zeros((0, 2)), dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    act = np.ones(n, dtype=bool) if active is None else np.array(active, dtype=bool)
    return WorldState(
        time=t,
        robot_pose=np.array(pose, dtype=np.float64),
        robot_velocity=np.array([v, 0.0]),
        people_positions=pts,
        people_velocities=np.zeros((n, 2)),
        people_headings=np.zeros(n),
        people_active=act,
    )


def make_layout(people: list[tuple[float, float]], **kwargs) -> Layout:
    specs = [PersonSpec("static", np.array(p, dtype=np.float64), 0.0) for p in people]
    defaults = dict(
        bounds=(-20.0, -20.0, 20.0, 20.0),
        boxes=[],
        regions=[],
        people=specs,
        robot_start=np.zeros(3),
        waypoints=np.array([[10.0, 0.0]]),
    )
    defaults.update(kwargs)
    return Layout(**defaults)


def assert_all_finite_floats(d: dict[str, float]) -> None:
    for k, v in d.items():
        assert type(v) is float, (k, type(v))
        assert math.isfinite(v), (k, v)


# --------------------------------------------------------------------------------------------------
# pure functions
# --------------------------------------------------------------------------------------------------


def test_surface_distances_hand_values():
    d = surface_distances(
        np.array([0.0, 0.0]),
        np.array([[1.0, 0.0], [0.0, 0.3], [5.0, 5.0], [-3.0, 4.0]]),
        np.array([True, True, False, True]),
        R_ROBOT,
        R_PERSON,
    )
    assert d.shape == (4,)
    assert d[0] == pytest.approx(0.49)
    assert d[1] == pytest.approx(0.3 - 0.51)  # overlapping bodies: negative
    assert d[2] == np.inf
    assert d[3] == pytest.approx(5.0 - 0.51)


def test_surface_distances_empty():
    d = surface_distances(np.array([1.0, 2.0]), np.zeros((0, 2)), np.zeros(0, dtype=bool), R_ROBOT, R_PERSON)
    assert d.shape == (0,)


def test_in_any_polygon():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    tri = np.array([[2.0, 0.0], [4.0, 0.0], [3.0, 2.0]])
    # An L shape (non-convex): the notch (1.5, 1.5) is outside.
    ell = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]])
    assert in_any_polygon(np.array([0.5, 0.5]), [square, tri])
    assert in_any_polygon(np.array([3.0, 1.0]), [square, tri])
    assert not in_any_polygon(np.array([1.5, 0.5]), [square, tri])
    assert not in_any_polygon(np.array([0.5, 0.5]), [])
    assert in_any_polygon(np.array([0.5, 1.5]), [ell])
    assert not in_any_polygon(np.array([1.5, 1.5]), [ell])


def test_polygon_set_matches_points_in_polygon():
    rng = np.random.default_rng(3)
    ell = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]])
    quad = np.array([[3.0, -1.0], [5.0, 0.0], [4.5, 2.0], [3.2, 1.0]])
    pset = PolygonSet([ell, quad])
    for p in rng.uniform(-1.0, 6.0, size=(400, 2)):
        got = pset.contains(float(p[0]), float(p[1]))
        assert got[0] == bool(points_in_polygon(p, ell))
        assert got[1] == bool(points_in_polygon(p, quad))


def test_lateral_offset_sign_follows_travel_direction():
    cor = CorridorSpec(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 3.0)
    p = np.array([5.0, 1.0])
    assert lateral_offset(p, cor, np.array([1.0, 0.0])) == pytest.approx(1.0)  # left of +x travel
    assert lateral_offset(p, cor, np.array([-2.0, 0.3])) == pytest.approx(-1.0)  # right of -x travel
    assert lateral_offset(p, cor, np.array([0.0, 1.0])) == pytest.approx(1.0)  # perpendicular: start->end
    assert lateral_offset(np.array([3.0, -0.4]), cor, np.array([1.0, 0.0])) == pytest.approx(-0.4)


def test_lateral_offset_diagonal_corridor():
    cor = CorridorSpec(np.array([0.0, 0.0]), np.array([4.0, 4.0]), 2.0)
    # (0, 1) is left of travel towards +x+y, by 1/sqrt(2).
    assert lateral_offset(np.array([0.0, 1.0]), cor, np.array([1.0, 1.0])) == pytest.approx(math.sqrt(0.5))
    assert lateral_offset(np.array([0.0, 1.0]), cor, np.array([-1.0, -0.5])) == pytest.approx(-math.sqrt(0.5))
    assert lateral_offset(np.array([2.0, 2.0]), cor, np.array([1.0, 1.0])) == pytest.approx(0.0)


def test_inside_o_space():
    g = GroupSpec(np.array([2.0, 2.0]), 1.0, [0, 1, 2], 0.5, np.array([3.0, 2.0, math.pi]))
    assert inside_o_space(np.array([2.3, 2.0]), g)
    assert inside_o_space(np.array([2.0, 1.6]), g)
    assert not inside_o_space(np.array([2.5, 2.0]), g)  # on the boundary: strict
    assert not inside_o_space(np.array([3.0, 3.0]), g)


def test_crosses_queue_line():
    q = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 2.0]])
    assert crosses_queue_line(np.array([-0.1, 0.5]), np.array([0.1, 0.5]), q)  # between members 0 and 1
    assert crosses_queue_line(np.array([0.1, 1.5]), np.array([-0.1, 1.6]), q)  # between members 1 and 2
    assert not crosses_queue_line(np.array([-0.1, 2.5]), np.array([0.1, 2.5]), q)  # behind the tail
    assert not crosses_queue_line(np.array([-0.1, -0.5]), np.array([0.1, -0.5]), q)  # in front of the head
    assert not crosses_queue_line(np.array([0.5, 0.0]), np.array([0.5, 2.0]), q)  # parallel
    assert not crosses_queue_line(np.array([-0.3, 0.5]), np.array([-0.1, 0.5]), q)  # stops short
    assert not crosses_queue_line(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), q[:1])  # one member: no line
    assert not crosses_queue_line(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), np.zeros((0, 2)))


def test_step_crosses_prefilter_is_exact():
    rng = np.random.default_rng(7)
    for _ in range(300):
        q = np.cumsum(rng.normal(0.0, 0.7, size=(4, 2)), axis=0)
        p0 = rng.uniform(-2.0, 2.0, 2)
        p1 = p0 + rng.normal(0.0, 0.8, 2)
        assert step_crosses_queue(p0, p1, q) == crosses_queue_line(p0, p1, q)


def test_queue_tail_goal():
    q = np.array([[0.0, 0.0], [0.8, 0.0]])
    np.testing.assert_allclose(queue_tail_goal(q, np.array([1.0, 0.0]), 0.8), [1.6, 0.0])
    np.testing.assert_allclose(queue_tail_goal(q[:1], np.array([0.0, -1.0]), 0.5), [0.0, -0.5])
    empty = queue_tail_goal(np.zeros((0, 2)), np.array([1.0, 0.0]), 0.8, service_point=np.array([2.0, 3.0]))
    np.testing.assert_allclose(empty, [2.0, 3.0])
    with pytest.raises(ValueError):
        queue_tail_goal(np.zeros((0, 2)), np.array([1.0, 0.0]), 0.8)


def test_accelerations_and_jerks():
    v = np.array([0.0, 0.1, 0.3, 0.3])
    np.testing.assert_allclose(accelerations(v, 0.1), [1.0, 2.0, 0.0])
    np.testing.assert_allclose(jerks(v, 0.1), [10.0, -20.0])
    assert accelerations(np.array([0.2]), 0.1).shape == (0,)
    assert jerks(np.array([0.2, 0.3]), 0.1).shape == (0,)


def test_reference_path_length():
    wps = np.array([[3.0, 4.0], [3.0, 0.0]])
    assert reference_path_length(np.array([0.0, 0.0, 1.0]), wps) == pytest.approx(9.0)
    assert reference_path_length(np.array([1.0, 1.0]), np.zeros((0, 2))) == 0.0


def test_canonical_names():
    assert len(CANONICAL_METRICS) == 20 and len(set(CANONICAL_METRICS)) == 20
    for name in ("success", "spl", "right_side_ratio", "queue_join_error", "stalled_time", "mean_abs_jerk"):
        assert name in CANONICAL_METRICS
    assert not set(SUPPLEMENTARY_METRICS) & set(CANONICAL_METRICS)


# --------------------------------------------------------------------------------------------------
# EpisodeMetrics on scripted episodes
# --------------------------------------------------------------------------------------------------


def _proxemics_episode() -> tuple[EpisodeMetrics, list[dict[str, float]], WorldState]:
    """One static person at the origin, a wall whose top edge is y = -1.9, the robot on y = 0."""
    wall = Box("wall", (0.0, -2.0, 1.0), (10.0, 0.2, 2.0))
    layout = make_layout([(0.0, 0.0)], boxes=[wall], waypoints=np.array([[3.0, 2.0]]))
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    person = [(0.0, 0.0)]
    m.reset(make_state((3.0, 0.0, math.pi), 0.0, person))
    xs = [2.0, 1.5, 1.0, 0.9, 2.0]
    vs = [0.5, 0.5, 0.2, 0.0, 0.03]
    flags = []
    last = None
    for k, (x, v) in enumerate(zip(xs, vs, strict=True)):
        last = make_state((x, 0.0, math.pi), v, person, t=(k + 1) * DT)
        flags.append(m.update(last))
    return m, flags, last


def test_proxemic_times_and_standard_metrics():
    m, flags, last = _proxemics_episode()
    # surface distances: x - 0.51 = 1.49, 0.99, 0.49, 0.39, 1.49
    assert [f["intimate"] for f in flags] == [0.0, 0.0, 0.0, 1.0, 0.0]
    assert [f["personal"] for f in flags] == [0.0, 1.0, 1.0, 1.0, 0.0]
    for f in flags:
        assert set(f) == set(STEP_FLAGS)
        assert f["activity_zone"] == f["o_space"] == f["queue_cut"] == f["left_side"] == 0.0
    out = m.finalize("success", last)
    assert_all_finite_floats(out)
    assert out["success"] == 1.0 and out["timeout"] == 0.0
    assert out["collision_human"] == out["collision_obstacle"] == 0.0
    assert out["intimate_space_time"] == pytest.approx(0.1)
    assert out["personal_space_time"] == pytest.approx(0.3)
    assert out["intimate_space_fraction"] == pytest.approx(0.2)
    assert out["personal_space_fraction"] == pytest.approx(0.6)
    assert out["min_person_distance"] == pytest.approx(0.39)
    assert out["min_obstacle_clearance"] == pytest.approx(1.9 - 0.26)
    assert out["path_length"] == pytest.approx(1.0 + 0.5 + 0.5 + 0.1 + 1.1)
    assert out["time_to_goal"] == pytest.approx(0.5)
    assert out["spl"] == pytest.approx(2.0 / 3.2)  # L_ref = |(3, 0) - (3, 2)| = 2
    # speeds 0, 0.5, 0.5, 0.2, 0.0, 0.03: a = 5, 0, -3, -2, 0.3; j = -50, -30, 10, 23
    assert out["mean_abs_acceleration"] == pytest.approx(10.3 / 5)
    assert out["max_abs_acceleration"] == pytest.approx(5.0)
    assert out["mean_abs_jerk"] == pytest.approx(113.0 / 4)
    speeds = np.array([0.0, 0.5, 0.5, 0.2, 0.0, 0.03])
    assert out["mean_abs_jerk"] == pytest.approx(np.abs(jerks(speeds, DT)).mean())
    assert out["mean_abs_acceleration"] == pytest.approx(np.abs(accelerations(speeds, DT)).mean())
    assert out["stalled_time"] == pytest.approx(0.2)  # |v| < 0.05 at v = 0.0 and 0.03


def test_absent_metrics_without_zones_groups_queues_corridors():
    m, _, last = _proxemics_episode()
    out = m.finalize("timeout", last)
    for name in (
        "activity_zone_time",
        "right_side_ratio",
        "o_space_intrusion_time",
        "join_slot_error",
        "join_heading_error",
        "queue_cut",
        "queue_join_error",
        "time_to_goal",
    ):
        assert name not in out
    assert out["timeout"] == 1.0 and out["success"] == 0.0 and out["spl"] == 0.0
    present = set(CANONICAL_METRICS) - {
        "activity_zone_time", "right_side_ratio", "o_space_intrusion_time", "join_slot_error",
        "join_heading_error", "queue_cut", "queue_join_error", "time_to_goal",
    }
    assert present <= set(out)
    assert set(out) <= set(CANONICAL_METRICS) | set(SUPPLEMENTARY_METRICS)
    assert_all_finite_floats(out)


def test_running_matches_final_names():
    m, _, last = _proxemics_episode()
    run = m.running()
    assert_all_finite_floats(run)
    final = m.finalize("collision_human", last)
    assert final["collision_human"] == 1.0
    assert set(final) - set(run) == {"success", "collision_human", "collision_obstacle", "timeout", "spl"}
    for k, v in run.items():
        assert final[k] == pytest.approx(v)
    # finalize does not change the accumulator
    assert m.running() == run


def test_no_people_no_obstacles_layout():
    layout = make_layout([], waypoints=np.zeros((0, 2)))
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    m.reset(make_state((0.0, 0.0, 0.0)))
    assert_all_finite_floats(m.running())  # before any update
    m.update(make_state((0.1, 0.0, 0.0), 1.0))
    out = m.finalize("success", make_state((0.1, 0.0, 0.0), 1.0))
    assert_all_finite_floats(out)
    assert "min_person_distance" not in out
    assert "min_obstacle_clearance" not in out
    assert out["intimate_space_time"] == 0.0 and out["personal_space_time"] == 0.0
    assert out["spl"] == 1.0  # L_ref = 0


def test_inactive_people_are_ignored():
    layout = make_layout([(1.0, 0.0), (0.6, 0.0)])
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    people = [(1.0, 0.0), (0.6, 0.0)]
    m.reset(make_state((0.0, 0.0, 0.0), 0.0, people, active=[True, False]))
    f = m.update(make_state((0.0, 0.0, 0.0), 0.0, people, active=[True, False]))
    assert f["intimate"] == 0.0 and f["personal"] == 1.0  # 0.49 m to the active one
    assert m.running()["min_person_distance"] == pytest.approx(0.49)


ZONE_PEOPLE = [(2.5, 3.0)]


def zone_metrics() -> EpisodeMetrics:
    """Metrics of a spectator at (2.5, 3) with the activity zone x 1-2 m, y -0.5-0.5 m; reset at the origin."""
    zone = np.array([[1.0, -0.5], [2.0, -0.5], [2.0, 0.5], [1.0, 0.5]])
    art = Box("artwork", (3.0, 0.0, 1.0), (0.1, 1.0, 1.0))
    layout = make_layout(ZONE_PEOPLE, boxes=[art], activity_zones=[ActivityZone(0, 0, zone)])
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    m.reset(make_state((0.0, 0.0, 0.0), 0.0, ZONE_PEOPLE))
    return m


def test_activity_zone_time_and_inactive_owner():
    m, people = zone_metrics(), ZONE_PEOPLE
    xs = (0.5, 1.2, 1.5, 1.8, 2.2)
    flags = [m.update(make_state((x, 0.0, 0.0), 0.5, people))["activity_zone"] for x in xs]
    assert flags == [0.0, 1.0, 1.0, 1.0, 0.0]
    # the spectator leaves: the zone no longer applies
    assert m.update(make_state((1.5, 0.0, 0.0), 0.5, people, active=[False]))["activity_zone"] == 0.0
    out = m.finalize("timeout", make_state((1.5, 0.0, 0.0), 0.5, people, active=[False]))
    assert out["activity_zone_time"] == pytest.approx(0.3)
    assert "o_space_intrusion_time" not in out and "right_side_ratio" not in out


def test_a_visitor_walking_away_has_no_activity_zone():
    m = zone_metrics()
    state = make_state((1.5, 0.0, 0.0), 0.5, ZONE_PEOPLE)
    assert m.update(state)["activity_zone"] == 1.0
    state.people_attending = np.array([False])  # still in the scene, but walking out of it
    assert state.people_active.all() and not state.attending.any()
    assert m.update(state)["activity_zone"] == 0.0


def test_o_space_and_join_group_errors():
    members = [(0.0, 0.9), (-0.9, 0.0), (0.0, -0.9)]
    group = GroupSpec(np.array([0.0, 0.0]), 0.9, [0, 1, 2], 0.5, np.array([1.0, 0.0, math.pi]))
    layout = make_layout(members, groups=[group], task="join_group", waypoints=np.array([[0.0, 0.0]]))
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    m.reset(make_state((2.0, 0.0, math.pi), 0.0, members))
    path = [(0.4, 0.0, math.pi), (0.3, 0.0, math.pi), (1.1, 0.1, -3.1)]
    flags = [m.update(make_state(p, 0.3, members))["o_space"] for p in path]
    assert flags == [1.0, 1.0, 0.0]
    out = m.finalize("success", make_state(path[-1], 0.0, members))
    assert out["o_space_intrusion_time"] == pytest.approx(0.2)
    assert out["join_slot_error"] == pytest.approx(math.hypot(0.1, 0.1))
    # |wrap(-3.1 - pi)| = 2 pi - 3.1 - pi = pi - 3.1 (wraps around)
    assert out["join_heading_error"] == pytest.approx(math.pi - 3.1)
    assert "queue_cut" not in out and "queue_join_error" not in out
    assert_all_finite_floats(out)


def _queue_layout() -> Layout:
    members = [(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)]
    queue = QueueSpec([0, 1, 2], np.array([0.0, -1.0]), np.array([0.0, 1.0]), 1.0)
    return make_layout(members, queues=[queue], task="join_queue", waypoints=np.array([[0.0, -1.0]]))


def test_queue_cut_and_join_error():
    layout = _queue_layout()
    members = [(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)]
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    m.reset(make_state((-1.0, 0.5, 0.0), 0.0, members))
    path = [(1.0, 0.5, 0.0), (1.0, 3.0, 1.57), (0.1, 3.1, 3.14)]
    cuts = [m.update(make_state(p, 0.3, members))["queue_cut"] for p in path]
    assert cuts == [1.0, 0.0, 0.0]
    out = m.finalize("success", make_state(path[-1], 0.0, members))
    assert out["queue_cut"] == 1.0
    assert out["queue_join_error"] == pytest.approx(math.hypot(0.1, 0.1))  # tail goal (0, 3)


def test_queue_walk_around_tail_is_no_cut():
    layout = _queue_layout()
    members = [(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)]
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    m.reset(make_state((-1.0, 0.5, 0.0), 0.0, members))
    for p in [(-1.0, 3.5, 1.57), (1.0, 3.5, 0.0), (0.0, 3.0, -1.57)]:
        assert m.update(make_state(p, 0.3, members))["queue_cut"] == 0.0
    out = m.finalize("success", make_state((0.0, 3.0, -1.57), 0.0, members))
    assert out["queue_cut"] == 0.0
    assert out["queue_join_error"] == pytest.approx(0.0)


def test_queue_members_from_active_and_explicit_positions():
    layout = _queue_layout()
    members = [(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)]
    # The tail member left (inactive): the tail goal moves to (0, 2) and the gap 1-2 is no line.
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    m.reset(make_state((-1.0, 1.5, 0.0), 0.0, members, active=[True, True, False]))
    f = m.update(make_state((1.0, 1.5, 0.0), 0.3, members, active=[True, True, False]))
    assert f["queue_cut"] == 0.0
    out = m.finalize("timeout", make_state((0.0, 2.0, 0.0), 0.0, members, active=[True, True, False]))
    assert out["queue_join_error"] == pytest.approx(0.0)
    # The env passes the queue explicitly (the head left, the others moved up).
    m2 = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    m2.reset(make_state((-1.0, 0.5, 0.0), 0.0, members))
    moved = [np.array([[0.0, 0.0], [0.0, 1.0]])]
    f2 = m2.update(make_state((1.0, 0.5, 0.0), 0.3, members), queue_positions=moved)
    assert f2["queue_cut"] == 1.0
    out2 = m2.finalize("timeout", make_state((0.0, 2.5, 0.0), 0.0, members))
    assert out2["queue_join_error"] == pytest.approx(0.5)  # tail goal (0, 2) from the last queue given


def _hallway_layout(person: tuple[float, float]) -> Layout:
    walls = [Box("wall", (5.0, 1.6, 1.0), (10.0, 0.2, 2.0)), Box("wall", (5.0, -1.6, 1.0), (10.0, 0.2, 2.0))]
    cor = CorridorSpec(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 3.0)
    return make_layout([person], boxes=walls, corridors=[cor])


def test_right_side_ratio_over_passing_phase():
    person = [(5.0, 0.8)]
    m = EpisodeMetrics(_hallway_layout(person[0]), R_ROBOT, R_PERSON, DT)
    m.reset(make_state((0.0, -0.5, 0.0), 0.0, person))
    left = []
    for k in range(1, 17):
        x = 0.5 * k
        y = 0.5 if k in (7, 8) or k >= 13 else -0.5
        left.append(m.update(make_state((x, y, 0.0), 0.5, person))["left_side"])
    # Passing phase k = 1..9 (person ahead by 4.5 .. 0.5 m, passed at k = 10); right at k = 1..6 and 9.
    assert left == [0.0] * 6 + [1.0, 1.0] + [0.0] * 8
    out = m.finalize("success", make_state((8.0, 0.5, 0.0), 0.5, person))
    assert out["right_side_ratio"] == pytest.approx(7.0 / 9.0)
    assert out["min_obstacle_clearance"] == pytest.approx(1.5 - 0.5 - 0.26)


def test_passing_margin_is_the_lateral_gap_when_a_person_falls_behind():
    person = [(5.0, 0.8)]
    m = EpisodeMetrics(_hallway_layout(person[0]), R_ROBOT, R_PERSON, DT)
    m.reset(make_state((0.0, -0.5, 0.0), 0.0, person))
    assert "passing_margin" not in m.running()
    for k in range(1, 10):  # up to x = 4.5: the person is still ahead
        m.update(make_state((0.5 * k, -0.2, 0.0), 0.5, person))
    assert "passing_margin" not in m.running() and "passing_margin_ratio" not in m.running()
    m.update(make_state((5.0, -0.5, 0.0), 0.5, person))  # passed here, 1.3 m apart across the corridor
    m.update(make_state((5.5, 0.7, 0.0), 0.5, person))  # closer afterwards: already passed, not counted
    out = m.finalize("success", make_state((5.5, 0.7, 0.0), 0.5, person))
    gap = 1.3 - R_ROBOT - R_PERSON
    assert out["passing_margin"] == pytest.approx(gap)
    assert out["passing_margin_ratio"] == pytest.approx(min(1.0, gap / (1.5 - R_ROBOT - R_PERSON)))
    # A pass body to body: the gap is negative, the ratio clipped at 0.
    m.reset(make_state((4.0, 0.8, 0.0), 0.0, person))
    m.update(make_state((5.2, 0.6, 0.0), 0.5, person))
    out = m.running()
    assert out["passing_margin"] == pytest.approx(0.2 - R_ROBOT - R_PERSON) and out["passing_margin_ratio"] == 0.0


def test_right_side_follows_heading_and_passed_people_stay_passed():
    person = [(5.0, 0.0)]
    m = EpisodeMetrics(_hallway_layout(person[0]), R_ROBOT, R_PERSON, DT)
    # Heading -x from x = 9: right of travel is y > 0.
    m.reset(make_state((9.0, 0.5, math.pi), 0.0, person))
    for x in (8.0, 7.0, 6.0):
        assert m.update(make_state((x, 0.5, math.pi), 0.5, person))["left_side"] == 0.0
    assert m.update(make_state((5.5, -0.5, math.pi), 0.5, person))["left_side"] == 1.0
    # Passed at x = 4.5; then it turns around on the left: the person is ahead again but already passed.
    m.update(make_state((4.5, 0.5, math.pi), 0.5, person))
    for x in (4.0, 4.5):
        assert m.update(make_state((x, 0.5, 0.0), 0.5, person))["left_side"] == 0.0
    assert m.running()["right_side_ratio"] == pytest.approx(3.0 / 4.0)


def test_passing_range_limits_the_phase():
    person = [(9.5, 0.0)]
    m = EpisodeMetrics(_hallway_layout(person[0]), R_ROBOT, R_PERSON, DT, passing_range=6.0)
    m.reset(make_state((1.0, 0.5, 0.0), 0.0, person))
    # 8.5 m ahead: out of range, on the left, not a passing phase.
    assert m.update(make_state((1.0, 0.5, 0.0), 0.0, person))["left_side"] == 0.0
    # 4.5 m ahead: passing, on the right.
    assert m.update(make_state((5.0, -0.5, 0.0), 0.5, person))["left_side"] == 0.0
    assert m.running()["right_side_ratio"] == pytest.approx(1.0)


def test_right_side_ratio_fallback_and_absence():
    # The only person stands outside the corridor: no passing phase, fall back to time in corridors.
    person = [(5.0, 5.0)]
    m = EpisodeMetrics(_hallway_layout(person[0]), R_ROBOT, R_PERSON, DT)
    m.reset(make_state((-3.0, 0.0, 0.0), 0.0, person))
    for pose in [(-2.0, 0.0, 0.0), (1.0, -0.5, 0.0), (2.0, -0.5, 0.0), (3.0, 0.5, 0.0), (4.0, -0.2, 0.0)]:
        f = m.update(make_state(pose, 0.5, person))
        assert f["left_side"] == 0.0
    assert m.running()["right_side_ratio"] == pytest.approx(3.0 / 4.0)
    # Never inside a corridor: absent.
    m2 = EpisodeMetrics(_hallway_layout(person[0]), R_ROBOT, R_PERSON, DT)
    m2.reset(make_state((-3.0, 0.0, 0.0), 0.0, person))
    m2.update(make_state((-2.0, 0.0, 0.0), 0.5, person))
    out = m2.finalize("timeout", make_state((-2.0, 0.0, 0.0), 0.5, person))
    assert "right_side_ratio" not in out
    assert_all_finite_floats(out)


def test_corridor_right_matches_lateral_offset():
    cor = CorridorSpec(np.array([1.0, 2.0]), np.array([7.0, 5.0]), 2.5)
    sides = CorridorSides([cor], 0, passing_range=6.0)
    rng = np.random.default_rng(11)
    u = (cor.end - cor.start) / np.linalg.norm(cor.end - cor.start)
    n = np.array([-u[1], u[0]])
    for _ in range(100):
        p = cor.start + rng.uniform(-0.5, 7.2) * u + rng.uniform(-1.6, 1.6) * n
        yaw = rng.uniform(-math.pi, math.pi)
        state = make_state((p[0], p[1], yaw))
        inside, passing, right = sides.step(state, float(p[0]), float(p[1]))
        assert inside == bool(points_in_polygon(p, cor.polygon))
        assert not passing
        if inside:
            off = lateral_offset(p, cor, np.array([math.cos(yaw), math.sin(yaw)]))
            assert right == (off < 0.0)


def test_errors():
    layout = make_layout([])
    m = EpisodeMetrics(layout, R_ROBOT, R_PERSON, DT)
    with pytest.raises(RuntimeError):
        m.update(make_state((0.0, 0.0, 0.0)))
    m.reset(make_state((0.0, 0.0, 0.0)))
    with pytest.raises(ValueError):
        m.finalize("crashed", make_state((0.0, 0.0, 0.0)))
    with pytest.raises(ValueError):
        EpisodeMetrics(layout, R_ROBOT, R_PERSON, 0.0)


def test_reset_clears_accumulators():
    m, _, last = _proxemics_episode()
    m.reset(make_state((3.0, 0.0, math.pi), 0.0, [(0.0, 0.0)]))
    run = m.running()
    assert run["path_length"] == 0.0 and run["personal_space_time"] == 0.0
    assert run["min_person_distance"] == pytest.approx(3.0 - 0.51)
