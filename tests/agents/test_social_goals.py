from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from usan_gym.agents.social_goals import (
    SocialGoal,
    SocialGoalFilter,
    SocialGoals,
    follow_tail,
    group_circle,
    group_join_pose,
    join_goal,
    queue_axis,
    queue_join_point,
)
from usan_gym.agents.usan_config import SocialGoalFilterConfig
from usan_gym.geometry import wrap_angle
from usan_gym.types import Context

FILTER = SocialGoalFilterConfig()


def _ring(center, radius, angles_deg):
    a = np.deg2rad(np.asarray(angles_deg, dtype=float))
    return np.asarray(center, float) + radius * np.stack([np.cos(a), np.sin(a)], axis=1)


@pytest.mark.parametrize("rotation_deg", [0.0, 37.0, -120.0])
def test_group_join_pose_largest_gap(rotation_deg):
    # members at 0, 90, 180 deg on a circle around c0: their mean is c0 + (0, R/3) (rotated), seen from
    # which the gaps are 108.4, 108.4 and 143.1 deg; the largest is bisected at 270 deg (+ rotation)
    c0, radius = np.array([3.0, -1.0]), 1.2
    members = _ring(c0, radius, np.array([0.0, 90.0, 180.0]) + rotation_deg)
    x, y, yaw = group_join_pose(members)
    rot = np.deg2rad(rotation_deg)
    center = members.mean(axis=0)
    np.testing.assert_allclose(center, c0 + radius / 3 * np.array([-np.sin(rot), np.cos(rot)]), atol=1e-12)
    r_mean = radius * (2 * np.sqrt(10) / 3 + 2 / 3) / 3
    b = np.deg2rad(270.0) + rot
    np.testing.assert_allclose([x, y], center + r_mean * np.array([np.cos(b), np.sin(b)]), atol=1e-9)
    assert abs(wrap_angle(yaw - np.arctan2(center[1] - y, center[0] - x))) < 1e-9  # faces the centre


def test_group_join_pose_with_noise():
    rng = np.random.default_rng(0)
    members = _ring([2.0, 2.0], 1.0, [10.0, 100.0, 150.0, 200.0]) + rng.normal(0, 0.03, (4, 2))
    x, y, yaw = group_join_pose(members)
    c, r = group_circle(members)
    assert np.hypot(x - c[0], y - c[1]) == pytest.approx(r)
    assert abs(wrap_angle(yaw - np.arctan2(c[1] - y, c[0] - x))) < 1e-9
    # the slot bisects the gap between the members at ~200 and ~10 deg (the largest, ~170 deg)
    ang = lambda p: np.arctan2(p[1] - c[1], p[0] - c[0])  # noqa: E731
    slot = ang((x, y))
    left, right = wrap_angle(ang(members[0]) - slot), wrap_angle(slot - ang(members[3]))
    assert left == pytest.approx(right, abs=1e-9)
    a = np.sort([ang(m) for m in members])
    gaps = np.diff(np.append(a, a[0] + 2 * np.pi))
    assert 2 * left == pytest.approx(gaps.max()) and gaps.max() > np.sort(gaps)[-2] + 0.5


def test_group_join_pose_tie_goes_to_robot_side():
    members = np.array([[2.0, 1.0], [2.0, -1.0]])  # two members: both gaps 180 deg
    x, y, _ = group_join_pose(members)
    np.testing.assert_allclose([x, y], [1.0, 0.0], atol=1e-9)  # the slot nearest the robot (origin)
    x, y, _ = group_join_pose(members, robot_position=np.array([5.0, 0.0]))
    np.testing.assert_allclose([x, y], [3.0, 0.0], atol=1e-9)


def test_group_join_pose_bad_input():
    with pytest.raises(ValueError):
        group_join_pose(np.array([[1.0, 1.0]]))
    with pytest.raises(ValueError):
        group_join_pose(np.array([[1.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError):
        group_join_pose(np.ones((3, 2)))


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 135.0, -80.0])
def test_queue_join_point_with_service_point(angle_deg):
    rng = np.random.default_rng(1)
    u = np.array([np.cos(np.deg2rad(angle_deg)), np.sin(np.deg2rad(angle_deg))])
    service = np.array([4.0, 2.0])
    spacing = 0.9
    members = service + np.outer(0.8 + spacing * np.arange(4), u)  # head 0.8 m from the machine
    perm = rng.permutation(4)
    x, y, yaw = queue_join_point(members[perm] + rng.normal(0, 0.01, (4, 2)), service)
    expected = members[-1] + spacing * u
    assert np.hypot(x - expected[0], y - expected[1]) < 0.06
    assert abs(wrap_angle(yaw - np.arctan2(-u[1], -u[0]))) < 0.05  # facing the head


def test_queue_join_point_without_service_point_joins_the_near_end():
    members = np.array([[3.0, 0.0], [4.0, 0.0], [5.0, 0.0]])
    x, y, yaw = queue_join_point(members)  # robot at the origin: the tail is the near end
    np.testing.assert_allclose([x, y, yaw], [2.0, 0.0, 0.0], atol=1e-9)
    x, y, yaw = queue_join_point(members, service_point=np.array([2.0, 0.0]))
    np.testing.assert_allclose([x, y], [6.0, 0.0], atol=1e-9)
    assert abs(wrap_angle(yaw - np.pi)) < 1e-9


def test_queue_axis_and_min_spacing():
    members = np.array([[0.0, 0.0], [0.1, 0.1], [0.2, 0.2]])
    a = queue_axis(members)
    assert abs(abs(a @ np.array([1.0, 1.0]) / np.sqrt(2)) - 1.0) < 1e-9
    x, y, _ = queue_join_point(members, service_point=np.array([-1.0, -1.0]), min_spacing=0.5)
    np.testing.assert_allclose([x, y], [0.2 + 0.5 / np.sqrt(2), 0.2 + 0.5 / np.sqrt(2)], atol=1e-9)
    with pytest.raises(ValueError):
        queue_join_point(np.zeros((3, 2)))


def test_join_goal_only_for_a_group_at_the_goal() -> None:
    ring = _ring([4.0, 0.0], 1.2, [0.0, 120.0, 240.0])
    slot = join_goal(Context.O_FORMATION, ring, np.array([4.5, 0.0]), 2.0)
    assert np.allclose(slot, group_join_pose(ring))
    assert join_goal(Context.O_FORMATION, ring, np.array([9.0, 0.0]), 2.0) is None  # the goal is elsewhere
    queue = np.array([[3.0, 0.0], [4.0, 0.0], [5.0, 0.0]])
    machine = np.array([2.2, 0.0])  # the goal: the service point at the head
    assert np.allclose(join_goal(Context.QUEUE, queue, machine, 2.0), queue_join_point(queue, machine))
    assert join_goal(Context.QUEUE, queue, np.array([3.0, 5.0]), 2.0) is None
    assert join_goal(None, queue, machine, 2.0) is None and join_goal(Context.QUEUE, None, machine, 2.0) is None


def _confirmed(update: Callable[..., Any], *args: Any) -> Any:
    """The output of ``update(*args)`` repeated ``confirm`` times: a new goal is taken after that many."""
    for _ in range(FILTER.confirm):
        out = update(*args)
    return out


def test_social_goal_filter_takes_a_first_goal_only_once_confirmed() -> None:
    # Other development seed 6: three walkers read as a queue for one frame; the goal, held for
    # `missing` steps, sent the robot 5 s off its way.
    f, odom = SocialGoalFilter(), np.zeros(3)
    goal = np.array([3.0, 0.0, 0.0])
    for _ in range(FILTER.confirm - 1):
        assert f.update(goal, odom) is None
        assert f.update(None, odom) is None  # a frame without the group does not count against it
    assert np.allclose(f.update(goal, odom), goal)
    fresh = SocialGoalFilter()
    fresh.update(goal, odom)
    for _ in range(FILTER.confirm):
        assert fresh.update(None, odom) is None  # seen once: never pursued
    assert SocialGoalFilter(SocialGoalFilterConfig(confirm=1)).update(goal, odom) is not None


def test_social_goal_filter_ignores_a_one_frame_jump() -> None:
    f = SocialGoalFilter()
    odom = np.zeros(3)
    first = _confirmed(f.update, np.array([3.0, 0.0, 0.0]), odom)
    jumped = f.update(np.array([6.0, 2.0, 1.0]), odom)
    assert np.allclose(first, jumped)
    for _ in range(FILTER.confirm):
        held = f.update(np.array([6.0, 2.0, 1.0]), odom)
    assert np.allclose(held[:2], [6.0, 2.0])


def test_social_goal_filter_blends_small_moves_and_holds_in_the_odometry_frame() -> None:
    f = SocialGoalFilter()
    _confirmed(f.update, np.array([3.0, 0.0, 0.0]), np.zeros(3))
    blended = f.update(np.array([3.5, 0.0, 0.0]), np.zeros(3))
    assert blended[0] == pytest.approx(3.0 + FILTER.alpha * 0.5)
    moved = f.update(None, np.array([1.0, 0.0, 0.0]))  # the robot drove 1 m towards it; no estimate
    assert moved[0] == pytest.approx(blended[0] - 1.0)


def test_social_goal_filter_forgets_a_goal_missing_for_long() -> None:
    f, odom = SocialGoalFilter(), np.zeros(3)
    _confirmed(f.update, np.array([3.0, 0.0, 0.0]), odom)
    for _ in range(FILTER.missing - 1):
        assert f.update(None, odom) is not None  # held through a few missed frames
    assert f.update(None, odom) is None  # then forgotten
    assert np.allclose(_confirmed(f.update, np.array([2.0, 1.0, 0.5]), odom), [2.0, 1.0, 0.5])  # a new goal
    short = SocialGoalFilter(SocialGoalFilterConfig(missing=2))
    _confirmed(short.update, np.array([3.0, 0.0, 0.0]), odom)
    assert short.update(None, odom) is not None and short.update(None, odom) is None


def test_social_goals_stage_filters_the_join_goal() -> None:
    stage = SocialGoals(2.0)
    ring = _ring([4.0, 0.0], 1.2, [0.0, 120.0, 240.0])
    assert stage.update(Context.O_FORMATION, ring, np.array([4.5, 0.0]), np.zeros(3)).pose is None  # not yet
    out = _confirmed(stage.update, Context.O_FORMATION, ring, np.array([4.5, 0.0]), np.zeros(3))
    assert isinstance(out, SocialGoal) and np.allclose(out.pose, out.estimate)
    held = stage.update(None, None, np.array([4.5, 0.0]), np.zeros(3))  # the group unseen for a frame: held
    assert held.estimate is None and np.allclose(held.pose, out.pose)
    stage.reset()
    assert stage.update(None, None, np.array([4.5, 0.0]), np.zeros(3)).pose is None


def test_follow_tail_reestimates_the_goal_behind_the_tail_person() -> None:
    held = np.array([2.0, 0.0, 0.0])  # facing +x: the tail person stands 0.9 m ahead, at (2.9, 0)
    people = np.array([[3.2, 0.2], [6.0, 3.0]])  # the tail stepped 0.3 m on (the head was served); a passer-by
    assert follow_tail(held, 0.9, people, 0.6) == pytest.approx([2.3, 0.2, 0.0])
    assert follow_tail(held, 0.9, np.array([[4.0, 0.0]]), 0.6) is None  # nobody near the tail's place
    assert follow_tail(held, 0.9, people, 0.0) is None  # off
    assert follow_tail(held, 0.9, np.zeros((0, 2)), 0.6) is None
    assert follow_tail(held, 0.9, people, 0.6, max_range=1.5) is None  # the robot not at the tail: not followed


def test_follow_tail_finds_a_tail_that_advanced_by_whole_slots_and_the_empty_queue() -> None:
    held = np.array([0.0, 0.0, 0.0])  # facing +x: the tail stood at (1, 0); the service point 4 spacings ahead
    machine = np.array([4.0, 0.0])
    advanced = np.array([[2.05, 0.1], [3.0, 0.0]])  # served twice: the tail now stands on the second slot
    assert follow_tail(held, 1.0, advanced, 0.6, service_point=machine) == pytest.approx([1.05, 0.1, 0.0])
    assert follow_tail(held, 1.0, advanced, 0.6) is None  # without the service point only the first slot
    walker = np.array([[2.0, 3.0]])  # nobody on the line any more: the next customer stands at the machine
    assert follow_tail(held, 1.0, walker, 0.6, service_point=machine) == pytest.approx([4.0, 0.0, 0.0])
    assert follow_tail(held, 1.0, np.zeros((0, 2)), 0.6, service_point=machine) == pytest.approx([4.0, 0.0, 0.0])


def test_a_queue_read_as_a_circle_for_a_few_frames_is_still_followed() -> None:
    """JoinQueue development seed 700065: two people left in the queue plus a leaver read as a circle for a
    few frames, then as nothing (a queue needs three); the held goal must still follow the tail up."""
    queue = np.array([[2.8, 0.0], [1.8, 0.0], [0.8, 0.0]])
    machine, odom = np.array([3.8, 0.0]), np.zeros(3)
    stage = SocialGoals(2.0)
    _confirmed(stage.update, Context.QUEUE, queue, machine, odom, queue)
    for _ in range(10):
        stage.update(Context.QUEUE, queue, machine, odom, queue)
    ring = np.array([[2.8, 0.0], [1.8, 0.0], [2.3, 1.2]])  # the first two and a leaver, by the machine
    for _ in range(FILTER.confirm - 1):
        stage.update(Context.O_FORMATION, ring, machine, odom, ring)
    served = np.array([[2.8, 0.0], [1.8, 0.0]])  # the third served... the last two stand, a queue too short to see
    for _ in range(FILTER.confirm + 2):
        out = stage.update(None, None, machine, odom, served)
    assert out.pose[:2] == pytest.approx([0.8, 0.0], abs=0.1)  # behind the tail, which is one slot on
    circle = SocialGoals(2.0)  # a group read as a group most of the time is not followed as a queue
    _confirmed(circle.update, Context.O_FORMATION, ring, machine, odom)
    for _ in range(10):
        circle.update(Context.O_FORMATION, ring, machine, odom, ring)
    slot = circle.filter.goal.copy()
    for _ in range(3):
        circle.update(Context.QUEUE, queue, machine, odom, queue)
    for _ in range(FILTER.confirm + 2):
        circle.update(None, None, machine, odom, served)
    assert circle.filter.goal is not None and np.linalg.norm(circle.filter.goal[:2] - slot[:2]) < FILTER.jump


def test_social_goals_follow_a_queue_whose_tail_hides_the_rest() -> None:
    # JoinQueue development seed 700009: behind the tail, the tracker saw only the tail person; the held
    # goal was forgotten after `missing` steps while the queue moved on, and the robot timed out.
    queue = np.array([[2.8, 0.0], [1.8, 0.0], [0.8, 0.0]])  # the machine at (3.8, 0); the robot just behind the tail
    machine, odom = np.array([3.8, 0.0]), np.zeros(3)
    stage = SocialGoals(2.0)
    first = _confirmed(stage.update, Context.QUEUE, queue, machine, odom, queue)
    assert first.pose[:2] == pytest.approx([-0.2, 0.0])
    tail = queue[-1].copy()
    for _ in range(FILTER.missing + 10):  # the queue unseen longer than `missing`, its tail moving on
        tail += np.array([0.01, 0.0])
        out = stage.update(None, None, machine, odom, tail[None])
    assert out.pose is not None and out.pose[0] == pytest.approx(tail[0] - 1.0, abs=0.05)
    without_people = SocialGoals(2.0)  # the old rule: held, then forgotten
    _confirmed(without_people.update, Context.QUEUE, queue, machine, odom, queue)
    for _ in range(FILTER.missing):
        gone = without_people.update(None, None, machine, odom)
    assert gone.pose is None
    group = SocialGoals(2.0)  # an O-formation's slot does not follow anybody
    ring = _ring([4.0, 0.0], 1.2, [0.0, 120.0, 240.0])
    _confirmed(group.update, Context.O_FORMATION, ring, np.array([4.0, 0.0]), odom)
    ring_slot = group.filter.goal.copy()
    for _ in range(FILTER.missing):
        lost = group.update(None, None, np.array([4.0, 0.0]), odom, np.array([[5.2, 0.0]]))
    assert lost.pose is None and ring_slot is not None
