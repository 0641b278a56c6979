from __future__ import annotations

import numpy as np
import pytest

from usan_gym.agents.perception import PerceivedZone, Percept, activity_zone
from usan_gym.agents.route import (
    ORBIT_STEP,
    OrbitSide,
    Route,
    RouteStage,
    SocialApproach,
    detour,
    free_lengths,
    orbit_point,
    round_obstacles,
    without_legs,
)
from usan_gym.agents.scene import PerceivedGroup
from usan_gym.agents.usan_config import ApproachConfig, RouteConfig
from usan_gym.types import Context

ROUTE = RouteConfig()
APPROACH = ApproachConfig()
NONE = np.zeros((0, 2))


def _zone(obj: np.ndarray, person: np.ndarray) -> PerceivedZone:
    return PerceivedZone(activity_zone(obj, person), obj, person)


def _percept(goal=(9.0, 0.5), people=NONE, velocities=None, zones=(), o_space=None, group=None, members=None,
             scan_points=NONE) -> Percept:
    people = np.asarray(people, dtype=float).reshape(-1, 2)
    return Percept(
        scan_points=np.asarray(scan_points, dtype=float), goal=np.asarray(goal, dtype=float), people=people,
        velocities=np.zeros_like(people) if velocities is None else np.asarray(velocities, dtype=float),
        visual_context=Context.OTHER, visual_confidence=1.0, probs=np.full(4, 0.25), group_context=group,
        group_members=members, group_confidence=1.0, o_space=o_space, zones=tuple(zones), odom=np.zeros(3))


def test_detour_goes_behind_a_spectator_and_round_a_group() -> None:
    zone = np.array([[4.0, 1.5], [5.0, 1.5], [4.8, -0.2], [4.2, -0.2]])
    goal = np.array([9.0, 0.5])
    point = detour(goal, [PerceivedZone(zone, np.array([4.5, 1.5]), np.array([4.5, -0.2]))], [], None, NONE)
    assert point[1] == pytest.approx(-0.2 - ROUTE.detour_clearance)  # behind the spectator, away from the artwork
    assert np.array_equal(detour(np.array([9.0, 5.0]), [], [], None, NONE), [9.0, 5.0])
    around = detour(goal, [], [PerceivedGroup(np.array([4.5, 0.7]), 1.0)], None, NONE)
    assert np.linalg.norm(around - [4.5, 0.7]) == pytest.approx(1.0 + ROUTE.detour_clearance)
    # standing on the detour point behind the spectator: it is reached, the route goes on to the goal
    obj, person, ahead = np.array([3.1, 0.0]), np.array([1.2, 0.0]), np.array([6.0, 0.0])
    assert np.array_equal(detour(ahead, [_zone(obj, person)], [], None, NONE), ahead)
    farther = [_zone(obj + 1.0, person + 1.0)]  # not reached yet: detour
    assert np.linalg.norm(detour(ahead + 1.0, farther, [], None, NONE) - [1.0, 1.0]) < 1e-9


def _bearing(point: np.ndarray, center: np.ndarray) -> float:
    return float(np.arctan2(point[1] - center[1], point[0] - center[0]))


def test_orbit_point_is_the_tangent_point_from_afar_and_a_step_round_from_near() -> None:
    center, radius = np.array([4.0, 0.0]), 2.0
    goal = np.array([8.0, 0.5])  # beyond the group: the way round anticlockwise passes below it
    far = orbit_point(goal, center, radius, 1.0)
    assert np.linalg.norm(far - center) == pytest.approx(radius)
    assert np.dot(far, far - center) == pytest.approx(0.0, abs=1e-9)  # tangent: the radius is normal to the sight line
    assert far[1] < 0.0  # anticlockwise round the centre from the robot's side (bearing pi) goes below
    assert orbit_point(goal, center, radius, -1.0)[1] > 0.0
    # the robot beside a member, inside the ring: the waypoint is ORBIT_STEP further round, out on the ring
    near_center = np.array([1.0, 0.2])
    point = orbit_point(goal, near_center, radius, 1.0)
    robot_bearing = _bearing(np.zeros(2), near_center)
    assert np.linalg.norm(point - near_center) == pytest.approx(radius)
    assert _bearing(point, near_center) - robot_bearing == pytest.approx(ORBIT_STEP)
    # never past the goal's bearing: close to it, the waypoint is the ring's point towards the goal
    ring_center = np.array([0.0, 1.0])
    goal_20_deg_on = ring_center + 3.0 * np.array([np.cos(np.radians(-70.0)), np.sin(np.radians(-70.0))])
    last = orbit_point(goal_20_deg_on, ring_center, 1.0, 1.0)
    assert _bearing(last, ring_center) == pytest.approx(np.radians(-70.0))
    assert np.linalg.norm(last - ring_center) == pytest.approx(1.0)


def test_orbit_side_takes_the_shorter_way_and_keeps_it_when_the_ways_are_alike() -> None:
    center = np.array([3.0, 0.0])
    side = OrbitSide()
    # the robot on the centre's west (bearing pi): anticlockwise goes by the south
    assert side.choose(np.array([6.0, -1.5]), center) == 1.0  # goal south-east: anticlockwise is shorter
    assert side.choose(np.array([6.0, 0.3]), center) == 1.0  # nearly opposite: the way taken is kept
    assert side.choose(np.array([4.0, 2.0]), center) == -1.0  # clearly shorter the other way: switch
    assert OrbitSide().choose(np.array([6.0, 0.3]), center) == -1.0  # no memory: the shorter way (by the north)


def test_route_stage_goes_round_a_group_it_already_is_beside() -> None:
    # JoinGroup development seed 700012 at t = 6 s (world frame shifted to the robot): the robot beside member
    # `member`, on the far side of the group from the social goal. The old detour point lay beyond that
    # member (the straight line to it passed 0.25 m from their centre); the robot pushed against them 20 s.
    stage = RouteStage()
    group = PerceivedGroup(np.array([1.19, 0.66]), 1.26)
    member = np.array([-0.03, 0.61])
    social = np.array([1.54, 1.87, -1.88])  # the free slot, facing the centre
    route = stage.plan(_percept(goal=(1.19, 0.66), people=[member], o_space=group, group=Context.O_FORMATION),
                       social, ("goal", "o_space", "social_goal"))
    waypoint = route.waypoint
    assert np.linalg.norm(waypoint - group.center) == pytest.approx(group.radius + ROUTE.detour_clearance)
    turned = np.arctan2(*(waypoint - group.center)[::-1]) - np.arctan2(*(-group.center)[::-1])
    assert abs(np.arctan2(np.sin(turned), np.cos(turned))) == pytest.approx(ORBIT_STEP)  # out and a step round
    along = np.clip(member @ waypoint / (waypoint @ waypoint), 0.0, 1.0)
    assert np.linalg.norm(member - along * waypoint) > 0.45  # past the member, not through them


def test_detour_rounds_a_queue_at_its_open_end() -> None:
    queue = np.array([[3.0, -1.5], [3.0, -0.5], [3.0, 0.5], [3.0, 1.5]])  # across the route
    wall = np.stack([np.full(5, 3.0), np.linspace(-3.5, -2.5, 5)], axis=1)  # clutter beyond the lower end
    point = detour(np.array([6.0, 0.0]), [], [], queue, wall)
    assert point == pytest.approx([3.0, 1.5 + ROUTE.detour_clearance])
    assert np.array_equal(detour(np.array([2.0, 0.0]), [], [], queue, wall), [2.0, 0.0])  # short of the queue


def test_detour_passes_beside_a_standing_person_on_the_route() -> None:
    goal = np.array([6.0, 0.0])
    beside = detour(goal, [], [], None, NONE, standing=np.array([[3.0, 0.3]]))
    assert abs(beside[0] - 3.0) < 1e-9 and beside[1] == pytest.approx(0.3 - ROUTE.detour_clearance)  # near side
    ahead = detour(goal, [], [], None, NONE, standing=np.array([[3.0, 0.0]]))
    assert ahead[1] == pytest.approx(-ROUTE.detour_clearance)  # dead ahead: pass on the right
    # nobody on the route, the person behind the robot, or standing at the goal: straight on
    for person in ([3.0, 1.5], [-0.5, 0.1], [5.5, 0.2]):
        assert np.array_equal(detour(goal, [], [], None, NONE, standing=np.array([person])), goal)
    # two people on the route: round the nearer one first
    two = detour(goal, [], [], None, NONE, standing=np.array([[4.0, -0.2], [2.0, 0.2]]))
    assert two[0] == pytest.approx(2.0)
    # the constants come from the config
    wide = detour(goal, [], [], None, NONE, standing=np.array([[3.0, 0.0]]), config=RouteConfig(detour_clearance=2.0))
    assert wide[1] == pytest.approx(-2.0)


def test_free_lengths_along_headings() -> None:
    wall = np.stack([np.full(21, 2.0), np.linspace(-1.0, 1.0, 21)], axis=1)  # x = 2 m, |y| <= 1 m
    headings = np.array([0.0, np.pi / 2, np.pi, np.arctan2(1.5, 2.0), np.arctan2(1.0, 2.0)])
    free = free_lengths(wall, headings, 0.3, 5.0)
    # ahead: the wall; sideways, behind, and 0.4 m clear of its end: free; at its end: (2, 0.7), the first
    # point within 0.3 m of that heading
    np.testing.assert_allclose(free, [2.0, 5.0, 5.0, 5.0, 2.10], atol=0.01)
    assert free_lengths(NONE, np.array([0.3]), 0.3, 4.0)[0] == 4.0


def test_round_obstacles_heads_past_a_box_and_keeps_a_free_route() -> None:
    box = np.stack([np.full(11, 1.0), np.linspace(-0.5, 0.5, 11)], axis=1)  # 1 m ahead, 1 m wide
    goal = np.array([5.0, 0.0])
    way = round_obstacles(goal, box)
    assert np.linalg.norm(way) == pytest.approx(ROUTE.gap_free)
    assert way[1] < 0  # symmetric: the right side
    # the waypoint's corridor is free of the box
    heading = np.array([np.arctan2(way[1], way[0])])
    assert free_lengths(box, heading, ROUTE.half_width, ROUTE.gap_free)[0] >= ROUTE.gap_free
    assert np.array_equal(round_obstacles(goal, box + [0.0, 2.0]), goal)  # box beside the route
    far = box + [ROUTE.lookahead + 1.0, 0.0]
    assert np.array_equal(round_obstacles(goal, far), goal)  # beyond the lookahead: the planner's business


def test_without_legs_drops_the_points_at_people() -> None:
    points = np.array([[1.0, 0.0], [1.3, 0.0], [3.0, 0.0]])
    kept = without_legs(points, np.array([[1.1, 0.1]]), ROUTE.leg_radius)
    assert np.array_equal(kept, [[3.0, 0.0]])
    assert without_legs(points, NONE, ROUTE.leg_radius) is points


def test_staged_approach_goes_through_the_staging_point() -> None:
    approach = SocialApproach()
    social = np.array([3.0, 0.0, 0.0])  # facing +x: the staging point lies 1 m before it
    assert approach.target(social) == pytest.approx([3.0 - APPROACH.stage_distance, 0.0, 0.0])
    assert not approach.staged
    near_stage = social - [3.0 - APPROACH.stage_distance - 0.1, 0.0, 0.0]  # the stage is 0.1 m away
    assert np.array_equal(approach.target(near_stage), near_stage) and approach.staged
    assert np.array_equal(approach.target(social), social)  # staged for good, until reset
    approach.reset()
    assert not approach.staged


def test_arrival_turns_on_the_spot_towards_the_goal_heading() -> None:
    approach = SocialApproach()
    assert approach.arrived(np.array([0.1, 0.1, 1.0])) and not approach.arrived(np.array([0.5, 0.0, 0.0]))
    assert approach.arrival_turn(np.array([0.0, 0.0, 0.2]), 1.5) == pytest.approx(APPROACH.arrival_turn_gain * 0.2)
    assert approach.arrival_turn(np.array([0.0, 0.0, -3.0]), 1.5) == -1.5  # clipped


def test_stall_towards_a_social_goal_starts_an_escape() -> None:
    approach = SocialApproach()
    for _ in range(APPROACH.stall_steps - 1):
        approach.update_stall(0.0, has_social_goal=True)
    assert not approach.take_escape_step()
    approach.update_stall(0.3, has_social_goal=True)  # moving again: the count restarts
    for _ in range(APPROACH.stall_steps - 1):
        approach.update_stall(0.0, has_social_goal=True)
    approach.update_stall(0.0, has_social_goal=False)  # no social goal (e.g. waiting for a walker): no escape
    assert approach.escape_steps == 0
    for _ in range(APPROACH.stall_steps):
        approach.update_stall(0.0, has_social_goal=True)
    assert approach.escape_steps == APPROACH.escape_steps
    assert sum(approach.take_escape_step() for _ in range(APPROACH.escape_steps + 5)) == APPROACH.escape_steps
    approach.update_stall(0.0, has_social_goal=True)
    approach.reset()
    assert approach.escape_steps == 0 and approach.stalled_steps == 0


def test_route_stage_detours_only_round_what_the_selection_switches_on() -> None:
    stage = RouteStage()
    spectator = PerceivedZone(np.array([[4.0, 1.5], [5.0, 1.5], [4.8, -0.2], [4.2, -0.2]]),
                              np.array([4.5, 1.5]), np.array([4.5, -0.2]))
    percept = _percept(zones=[spectator], o_space=None)
    straight = stage.plan(percept, None, ("goal", "path"))
    assert isinstance(straight, Route) and straight.target is None
    assert np.array_equal(straight.waypoint, percept.goal)
    behind = stage.plan(percept, None, ("goal", "activity_space"))
    assert behind.waypoint[1] < -1.0
    group = _percept(o_space=PerceivedGroup(np.array([4.5, 0.7]), 1.0))
    assert np.array_equal(stage.plan(group, None, ("goal",)).waypoint, group.goal)
    assert np.linalg.norm(stage.plan(group, None, ("goal", "o_space")).waypoint - [4.5, 0.7]) > 2.0


def test_route_stage_heads_for_the_staging_point_of_a_social_goal() -> None:
    stage = RouteStage()
    social = np.array([4.0, 0.0, 0.0])
    route = stage.plan(_percept(goal=(5.0, 0.0)), social, ("goal", "social_goal"))
    assert route.target == pytest.approx([4.0 - APPROACH.stage_distance, 0.0, 0.0])
    assert np.array_equal(route.waypoint, route.target[:2])  # the planner drives to the target itself
    # a person standing on the way to the staging point is passed beside
    blocked = RouteStage().plan(_percept(goal=(5.0, 0.0), people=[[1.5, 0.0]]), social, ("goal", "social_goal"))
    assert blocked.target[1] == pytest.approx(-ROUTE.detour_clearance) and blocked.target[2] == 0.0


def test_route_stage_without_social_detours_goes_straight() -> None:
    spectator = PerceivedZone(np.array([[4.0, 1.5], [5.0, 1.5], [4.8, -0.2], [4.2, -0.2]]),
                              np.array([4.5, 1.5]), np.array([4.5, -0.2]))
    everything = ("goal", "activity_space", "o_space")
    percept = _percept(zones=[spectator], people=[[2.0, 0.2]], o_space=PerceivedGroup(np.array([6.5, 0.6]), 1.0))
    assert not np.array_equal(RouteStage().plan(percept, None, everything).waypoint, percept.goal)
    assert np.array_equal(RouteStage(social_detours=False).plan(percept, None, everything).waypoint, percept.goal)
    social = np.array([4.0, 0.0, 0.0])
    blocked = _percept(goal=(5.0, 0.0), people=[[1.5, 0.0]])
    target = RouteStage(social_detours=False).plan(blocked, social, ("goal", "social_goal")).target
    assert target == pytest.approx([4.0 - APPROACH.stage_distance, 0.0, 0.0])  # staged, not led round the person
    # boxes are still rounded: a wall of scan points across the straight route
    wall = np.column_stack([np.full(40, 1.5), np.linspace(-1.0, 1.0, 40)])
    walled = _percept(goal=(5.0, 0.0), scan_points=wall)
    assert not np.array_equal(RouteStage(social_detours=False).plan(walled, None, ("goal",)).waypoint, walled.goal)
