"""Tests for the kinematic people simulation (envs/people.py)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from usan_gym.envs.layout import Box, GroupSpec, Layout, PersonSpec, QueueSpec
from usan_gym.envs.people import MODE_LEAVE, Crowd, pair_repulsion
from usan_gym.envs.people.crowd import ROBOT_GAP
from usan_gym.scenario import PeopleConfig, Range, ReactionConfig, ScenarioError, load_scenario, scenario_from_mapping

DT = 0.1
FAR_ROBOT = np.array([-100.0, -100.0])
STILL = np.zeros(2)


def corridor_layout(people: list[PersonSpec], width: float = 3.0, length: float = 20.0, **kw) -> Layout:
    """A corridor along +x between two long wall boxes; inner faces at y = +-width/2."""
    t = 0.2
    walls = [
        Box("wall", (length / 2, -width / 2 - t / 2, 1.0), (length, t, 2.0)),
        Box("wall", (length / 2, width / 2 + t / 2, 1.0), (length, t, 2.0)),
    ]
    return Layout(
        bounds=(0.0, -width / 2, length, width / 2),
        boxes=walls + kw.pop("extra_boxes", []),
        regions=[],
        people=people,
        robot_start=np.array([0.0, 0.0, 0.0]),
        waypoints=np.zeros((1, 2)),
        **kw,
    )


def walker(start, goal, speed: float = 1.2) -> PersonSpec:
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    d = goal - start
    heading = float(np.arctan2(d[1], d[0]))
    return PersonSpec("social_force", start, heading, speed=speed, waypoints=goal[None, :])


def run(crowd: Crowd, steps: int, robot=FAR_ROBOT, robot_v=STILL, each=None) -> None:
    for _ in range(steps):
        crowd.step(robot, robot_v)
        if each is not None:
            each(crowd)


@pytest.mark.parametrize("offset", [0.0, 0.1])
def test_head_on_walkers_keep_apart_and_pass(offset):
    cfg = PeopleConfig()
    people = [walker([2.0, offset], [18.0, offset]), walker([18.0, -offset], [2.0, -offset])]
    crowd = Crowd(corridor_layout(people), cfg, np.random.default_rng(0), DT)
    gaps, wall = [], []
    run(crowd, 250, each=lambda c: (
        gaps.append(np.linalg.norm(c.positions[0] - c.positions[1])),
        wall.append(1.5 - np.abs(c.positions[:, 1]).max()),
    ))
    assert min(gaps) >= 2 * cfg.radius
    assert min(wall) >= cfg.radius - 1e-6
    # both got past each other and reached their goals (then stand)
    assert np.linalg.norm(crowd.positions[0] - [18.0, offset]) < 0.35
    assert np.linalg.norm(crowd.positions[1] - [2.0, -offset]) < 0.35
    assert np.allclose(crowd.velocities, 0.0)


@pytest.mark.parametrize("offset", [0.0, 0.15, -0.3])
def test_walker_keeps_clearance_from_standing_robot(offset):
    cfg = PeopleConfig()
    robot = np.array([10.0, 0.0])
    crowd = Crowd(corridor_layout([walker([2.0, offset], [18.0, offset])]), cfg, np.random.default_rng(0), DT)
    clearance = []
    run(crowd, 250, robot=robot,
        each=lambda c: clearance.append(np.linalg.norm(c.positions[0] - robot) - cfg.radius - crowd.robot_radius))
    assert min(clearance) >= 0.3
    assert crowd.positions[0, 0] > 17.5  # it went around, not stuck behind the robot


@pytest.mark.parametrize("width", [1.2, 1.6, 2.0])
@pytest.mark.parametrize("offset", [0.0, 0.2])
def test_walker_squeezed_by_walls_never_walks_into_a_standing_robot(width, offset):
    """In a corridor the walls push a walker back towards a robot in its way; the social force alone let it
    press 0.15 m into the robot's body (1.2-1.6 m wide). It waits or squeezes past, never into it."""
    cfg = PeopleConfig()
    robot = np.array([10.0, offset])
    crowd = Crowd(corridor_layout([walker([2.0, 0.0], [18.0, 0.0], speed=1.3)], width=width), cfg,
                  np.random.default_rng(0), DT)
    clearance = []
    run(crowd, 250, robot=robot,
        each=lambda c: clearance.append(np.linalg.norm(c.positions[0] - robot) - cfg.radius - crowd.robot_radius))
    assert min(clearance) >= ROBOT_GAP - 0.01
    if width >= 2.0:
        assert crowd.positions[0, 0] > 17.5  # room to pass: it went round


def test_walker_clearance_follows_the_robot_radius():
    """The walkers keep clear of the robot's surface: a bigger robot is passed further from its centre."""
    cfg = PeopleConfig()
    robot = np.array([10.0, 0.0])
    closest = {}
    for radius in (0.26, 0.6):
        crowd = Crowd(corridor_layout([walker([2.0, 0.0], [18.0, 0.0])]), cfg, np.random.default_rng(0), DT,
                      robot_radius=radius)
        centre = []
        run(crowd, 250, robot=robot, each=lambda c, out=centre: out.append(np.linalg.norm(c.positions[0] - robot)))
        closest[radius] = min(centre)
    assert closest[0.6] > closest[0.26] + 0.05


def test_oncoming_robot_pushes_walker_aside():
    """A robot driving at the walker (velocity given) makes it deviate earlier than a standing one."""
    cfg = PeopleConfig()
    lateral = {}
    for name, v in (("standing", STILL), ("moving", np.array([-0.6, 0.0]))):
        crowd = Crowd(corridor_layout([walker([2.0, 0.1], [18.0, 0.1])]), cfg, np.random.default_rng(0), DT)
        run(crowd, 30, robot=np.array([7.0, 0.0]), robot_v=v)
        lateral[name] = abs(crowd.positions[0, 1] - 0.1)
    assert lateral["moving"] > lateral["standing"] + 0.05


@pytest.mark.parametrize("wall_strength", [10.0, 0.2])
def test_walkers_do_not_penetrate_walls(wall_strength):
    """Default walls repel; weak walls let walkers press on them, and the contact step must hold them."""
    cfg = PeopleConfig()
    cfg = cfg.model_copy(update={"social_force": cfg.social_force.model_copy(update={"wall_strength": wall_strength})})
    people = [walker([3.0, 0.0], [6.0, 8.0]), walker([10.0, 1.0], [14.0, -9.0], speed=1.6)]
    furniture = [Box("furniture", (8.0, 0.0, 0.4), (0.6, 0.6, 0.8), yaw=0.5)]
    layout = corridor_layout(people, extra_boxes=furniture)
    crowd = Crowd(layout, cfg, np.random.default_rng(0), DT)
    worst = []

    def check(c: Crowd) -> None:
        worst.append((1.5 - np.abs(c.positions[:, 1])).min())
        assert np.all(np.abs(c.positions[:, 1]) <= 1.5 - cfg.radius + 1e-6)

    run(crowd, 150, each=check)
    assert min(worst) < cfg.radius + (0.1 if wall_strength > 1.0 else 1e-3)  # pressed against the walls
    assert np.all(crowd.active)


def test_walker_avoids_rotated_box_and_never_enters_it():
    cfg = PeopleConfig()
    box = Box("furniture", (10.0, 0.0, 0.4), (0.8, 0.8, 0.8), yaw=np.pi / 4)
    crowd = Crowd(corridor_layout([walker([2.0, 0.05], [18.0, 0.05])], width=4.0, extra_boxes=[box]), cfg,
                  np.random.default_rng(0), DT)
    centre = np.array([10.0, 0.0])
    dmin = []

    def check(c: Crowd) -> None:
        local = (c.positions[0] - centre) @ np.array([[np.cos(np.pi / 4), -np.sin(np.pi / 4)],
                                                      [np.sin(np.pi / 4), np.cos(np.pi / 4)]])
        q = np.abs(local) - 0.5
        dmin.append(np.linalg.norm(np.maximum(q, 0.0)) + min(max(q[0], q[1]), 0.0))

    run(crowd, 250, each=check)
    assert min(dmin) >= cfg.radius - 1e-6
    assert crowd.positions[0, 0] > 17.5


@pytest.mark.parametrize("loop", [True, False])
def test_walker_rounds_repeat_or_end_at_the_last_waypoint(loop):
    """With ``walkers_loop`` a walker past its last waypoint heads for the first again; without, it stands."""
    points = np.array([[6.0, 0.0], [10.0, 0.0], [14.0, 0.0]])
    person = PersonSpec("social_force", np.array([2.0, 0.0]), 0.0, speed=1.0, waypoints=points)
    crowd = Crowd(corridor_layout([person]), PeopleConfig(walkers_loop=loop), np.random.default_rng(0), DT)
    xs = []
    run(crowd, 400, each=lambda c: xs.append(c.positions[0, 0]))  # 40 s: 12 m out, 8 m back, 4 m out...
    xs = np.asarray(xs)
    reached_last = int(np.argmax(xs > 13.7))
    assert xs[reached_last] > 13.7
    if loop:
        assert xs[reached_last:].min() < 6.3  # back at the first waypoint
        assert np.linalg.norm(crowd.velocities[0]) > 0.3
    else:
        assert np.all(np.abs(xs[reached_last + 20:] - xs[-1]) < 0.05)  # standing: sway only
        assert np.linalg.norm(crowd.velocities[0]) == 0.0


def test_single_waypoint_walkers_stand_at_it_even_with_loops():
    """A hallway walker (one waypoint) stands at the corridor's end even with ``walkers_loop``."""
    crowd = Crowd(corridor_layout([walker([2.0, 0.0], [8.0, 0.0])]), PeopleConfig(), np.random.default_rng(0), DT)
    run(crowd, 150)
    assert abs(crowd.positions[0, 0] - 8.0) < 0.35
    assert np.linalg.norm(crowd.velocities[0]) == 0.0


def test_heading_follows_velocity():
    layout = corridor_layout([walker([2.0, -1.0], [8.0, 1.0])])
    crowd = Crowd(layout, PeopleConfig(), np.random.default_rng(0), DT)
    run(crowd, 10)
    v = crowd.velocities[0]
    assert np.linalg.norm(v) > 0.3
    assert crowd.headings[0] == pytest.approx(np.arctan2(v[1], v[0]))


def queue_layout(n: int = 4, spacing: float = 0.8) -> Layout:
    point, axis = np.array([1.0, 0.0]), np.array([1.0, 0.0])
    people = [
        PersonSpec("queue", point + k * spacing * axis, np.pi, queue=0, queue_index=k, speed=1.0)
        for k in range(n)
    ]
    machine = Box("vending_machine", (0.2, 0.0, 0.9), (0.4, 0.8, 1.8))
    return Layout(
        bounds=(-1.0, -4.0, 10.0, 4.0), boxes=[machine], regions=[], people=people,
        robot_start=np.array([8.0, 3.0, 0.0]), waypoints=np.zeros((1, 2)),
        queues=[QueueSpec(list(range(n)), point, axis, spacing, machine=0)],
    )


def test_queue_keeps_order_and_advances():
    cfg = PeopleConfig(queue_service_time=Range(2.0, 2.0))
    layout = queue_layout()
    q = layout.queues[0]
    crowd = Crowd(layout, cfg, np.random.default_rng(1), DT)
    assert list(crowd.queue_members(0)) == [0, 1, 2, 3]
    assert np.allclose(crowd.queue_tail_goal(0), q.service_point + 4 * q.spacing * q.axis, atol=1e-9)
    # members face the service point (the head faces the machine)
    assert np.allclose(np.cos(crowd.headings[:4]), -1.0)

    def check_order(c: Crowd) -> None:
        m = c.queue_members(0)
        u = (c.positions[m] - q.service_point) @ q.axis
        assert np.all(np.diff(u) > 0.0)

    run(crowd, 19, each=check_order)  # 1.9 s: still served
    assert list(crowd.queue_members(0)) == [0, 1, 2, 3]
    run(crowd, 2, each=check_order)  # past 2 s: the head has left
    assert list(crowd.queue_members(0)) == [1, 2, 3]
    assert crowd._mode[0] == MODE_LEAVE
    # the former second person reaches the service point within a few seconds (0.8 m at 0.6 m/s)
    for _ in range(30):
        crowd.step(FAR_ROBOT, STILL)
        check_order(crowd)
        if np.linalg.norm(crowd.positions[1] - q.service_point) < 0.02:
            break
    assert np.linalg.norm(crowd.positions[1] - q.service_point) < 0.02
    assert np.allclose(crowd.queue_tail_goal(0), q.service_point + 3 * q.spacing * q.axis, atol=0.02)
    # the leaver walked sideways away from the line
    assert abs(crowd.positions[0, 1]) > 1.0
    # ... and is gone (inactive, still) within 20 s
    gone_at = None
    for k in range(200):
        crowd.step(FAR_ROBOT, STILL)
        check_order(crowd)
        if gone_at is None and not crowd.active[0]:
            gone_at = k
    assert gone_at is not None
    assert np.allclose(crowd.velocities[0], 0.0)
    frozen = crowd.positions[0].copy()
    run(crowd, 5)
    assert np.array_equal(crowd.positions[0], frozen)
    # the queue kept advancing: after 20+ s with 2 s service times, everyone has been served
    assert len(crowd.queue_members(0)) == 0
    assert np.allclose(crowd.queue_tail_goal(0), q.service_point)


def test_a_served_head_leaves_through_the_room_not_into_the_wall_beside_the_queue():
    """A wall runs 1 m beside the queue, inside the layout's bounds (which reach 2 m that side).

    The perpendicular nearer the bounds' edge leads into the wall; the head takes the free side, walks
    across the room and is gone at its last waypoint, well before the leave timeout (20 s).
    """
    layout = queue_layout()
    wall = Box("wall", (5.0, 1.1, 1.0), (12.0, 0.2, 2.0))  # inner face at y = 1.0
    layout = Layout(bounds=(-1.0, -8.0, 10.0, 2.0), boxes=[*layout.boxes, wall], regions=[], people=layout.people,
                    robot_start=layout.robot_start, waypoints=layout.waypoints, queues=layout.queues)
    crowd = Crowd(layout, PeopleConfig(queue_service_time=Range(1.0, 1.0)), np.random.default_rng(1), DT)
    run(crowd, 12)
    assert crowd._mode[0] == MODE_LEAVE
    lowest, top = 0.0, -np.inf
    for _ in range(150):
        crowd.step(FAR_ROBOT, STILL)
        if not crowd.active[0]:
            break
        lowest, top = min(lowest, crowd.positions[0, 1]), max(top, crowd.positions[0, 1])
    assert not crowd.active[0], "the leaver was still there after 15 s"
    assert top < 0.5 and lowest < -5.0  # away from the wall, across the room


def standing_layout() -> Layout:
    art = Box("artwork", (5.0, 4.0, 1.5), (1.0, 0.05, 0.8))
    group = GroupSpec(np.array([2.0, -2.0]), 1.0, [1, 2], 0.6, np.array([3.0, -2.0, np.pi]))
    people = [
        PersonSpec("spectator", np.array([4.0, 2.0]), 0.0, attends=0),
        PersonSpec("o_formation", np.array([2.0, -1.0]), 0.0, group=0),
        PersonSpec("o_formation", np.array([1.0, -2.0]), 0.0, group=0),
        PersonSpec("static", np.array([7.0, 0.0]), 1.0),
        PersonSpec("machine_user", np.array([6.0, 2.5]), 0.0, attends=0),
    ]
    return Layout(bounds=(0.0, -5.0, 10.0, 5.0), boxes=[art], regions=[], people=people,
                  robot_start=np.array([0.0, 0.0, 0.0]), waypoints=np.zeros((1, 2)), groups=[group])


def test_standing_people_sway_around_anchor_and_face_targets():
    cfg = PeopleConfig(sway_std=0.01, reactions=ReactionConfig(step_aside=False, make_room=False))
    layout = standing_layout()
    anchors = np.array([p.position for p in layout.people])
    crowd = Crowd(layout, cfg, np.random.default_rng(3), DT)
    expected = np.array([
        np.arctan2(4.0 - 2.0, 5.0 - 4.0), -np.pi / 2, 0.0, 1.0, np.arctan2(4.0 - 2.5, 5.0 - 6.0),
    ])
    offsets = []
    # a walker passing close by does not push standing people
    run(crowd, 200, robot=np.array([5.0, 0.0]), each=lambda c: offsets.append(c.positions - anchors))
    offsets = np.array(offsets)
    dist = np.linalg.norm(offsets, axis=-1)
    assert dist.max() <= 5 * cfg.sway_std
    assert dist.max() > 0.5 * cfg.sway_std  # they do sway
    assert np.abs(offsets.mean(axis=0)).max() < 0.3 * cfg.sway_std  # not accumulating
    assert np.allclose(crowd.velocities, 0.0)
    assert np.allclose(np.angle(np.exp(1j * (crowd.headings - expected))), 0.0, atol=1e-12)


def mixed_layout() -> Layout:
    layout = queue_layout(3)
    layout.people += [walker([3.0, -3.0], [8.0, 3.0]), PersonSpec("static", np.array([5.0, -1.0]), 0.0)]
    return layout


def trajectory(seed: int) -> np.ndarray:
    crowd = Crowd(mixed_layout(), PeopleConfig(), np.random.default_rng(seed), DT)
    out = []
    for k in range(120):
        crowd.step(np.array([6.0, 2.0 - 0.02 * k]), np.array([0.0, -0.2]))
        out.append(np.concatenate([crowd.positions.ravel(), crowd.velocities.ravel(), crowd.headings]))
    return np.array(out)


def test_deterministic_given_seed():
    a, b, c = trajectory(7), trajectory(7), trajectory(8)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_inactive_people_exert_no_force_and_do_not_move():
    people = [walker([2.0, 0.0], [18.0, 0.0]), PersonSpec("static", np.array([6.0, 0.0]), 0.0)]
    blocked = Crowd(corridor_layout(people), PeopleConfig(), np.random.default_rng(0), DT)
    free = Crowd(corridor_layout(people), PeopleConfig(), np.random.default_rng(0), DT)
    free.active[1] = False
    ys_blocked, ys_free = [], []
    for _ in range(80):
        blocked.step(FAR_ROBOT, STILL)
        free.step(FAR_ROBOT, STILL)
        ys_blocked.append(abs(blocked.positions[0, 1]))
        ys_free.append(abs(free.positions[0, 1]))
    assert max(ys_free) < 1e-9  # walked straight through where the inactive person stands
    assert max(ys_blocked) > 0.3
    assert np.array_equal(free.positions[1], [6.0, 0.0])


def test_empty_crowd():
    crowd = Crowd(corridor_layout([]), PeopleConfig(), np.random.default_rng(0), DT)
    run(crowd, 3, robot=np.array([1.0, 0.0]))
    assert crowd.positions.shape == (0, 2)
    assert crowd.velocities.shape == (0, 2)
    assert crowd.headings.shape == (0,)
    assert crowd.active.shape == (0,)
    empty = Layout(bounds=(0, 0, 1, 1), boxes=[], regions=[], people=[], robot_start=np.zeros(3),
                   waypoints=np.zeros((1, 2)))
    Crowd(empty, PeopleConfig(), np.random.default_rng(0), DT).step(np.zeros(2), np.zeros(2))


def test_step_is_fast():
    people = [walker([2.0 + k, 0.1 * k - 0.5], [300.0, 0.0], speed=1.0) for k in range(10)]
    boxes = [Box("furniture", (1 + k * 1.3, 0.0 if k % 2 else 1.0, 0.5), (0.4, 0.3, 1.0)) for k in range(13)]
    layout = corridor_layout(people, length=300.0, extra_boxes=boxes)
    assert len(layout.obstacle_segments()) == 60
    crowd = Crowd(layout, PeopleConfig(), np.random.default_rng(0), DT)
    run(crowd, 10)
    t0 = time.perf_counter()
    run(crowd, 200, robot=np.array([5.0, 0.0]), robot_v=np.array([0.3, 0.0]))
    per_step = (time.perf_counter() - t0) / 200
    assert per_step < 1e-3  # the target is < 100 us; this only catches gross regressions


# ------------------------------------------------------------------------------ reactions


def test_spectator_steps_back_from_a_closing_robot_at_most_the_limit_then_returns():
    cfg = PeopleConfig(sway_std=0.0)
    layout = standing_layout()
    crowd = Crowd(layout, cfg, np.random.default_rng(0), DT)
    home = crowd.positions[0].copy()
    robot, v = np.array([4.0, 0.5]), np.array([0.0, 0.3])  # below the spectator, driving at her
    offsets = []
    for _ in range(60):
        robot = robot + v * DT
        crowd.step(robot, v)
        offsets.append(np.linalg.norm(crowd.positions[0] - home))
        gap = np.linalg.norm(crowd.positions[0] - robot) - cfg.radius - 0.26
        if gap < 0.05:
            break
    limit = cfg.reactions.step_aside_max
    assert max(offsets) > 0.8 * limit  # she stepped back ...
    assert max(offsets) <= limit + 1e-9  # ... at most the configured distance
    assert np.linalg.norm(crowd.velocities[4]) == 0.0  # the machine user, far away, stood still
    # the robot drives off: she walks back to her spot
    for _ in range(40):
        crowd.step(FAR_ROBOT, STILL)
    assert np.linalg.norm(crowd.positions[0] - home) < 1e-9


def test_spectator_stands_still_without_step_aside():
    cfg = PeopleConfig(sway_std=0.0, reactions=ReactionConfig(step_aside=False))
    crowd = Crowd(standing_layout(), cfg, np.random.default_rng(0), DT)
    home = crowd.positions[0].copy()
    robot, v = np.array([4.0, 0.5]), np.array([0.0, 0.3])
    for _ in range(30):
        robot = robot + v * DT
        crowd.step(robot, v)
    assert np.array_equal(crowd.positions[0], home)


def test_stepping_back_never_enters_a_box():
    wall = Box("wall", (4.0, 2.45, 1.0), (4.0, 0.1, 2.0))  # just behind the spectator (face at y = 2.4)
    layout = standing_layout()
    layout.boxes.append(wall)
    layout.people[0] = PersonSpec("spectator", np.array([4.0, 2.1]), 0.0, attends=0)
    cfg = PeopleConfig(sway_std=0.0)
    crowd = Crowd(layout, cfg, np.random.default_rng(0), DT)
    robot, v = np.array([4.0, 0.8]), np.array([0.0, 0.3])
    for _ in range(40):
        robot = robot + v * DT
        crowd.step(robot, v)
        assert crowd.positions[0, 1] <= 2.4 - cfg.radius + 1e-9


def test_group_makes_room_for_an_approaching_robot_and_its_geometry_follows():
    cfg = PeopleConfig(sway_std=0.0)
    layout = standing_layout()
    group = layout.groups[0]
    center0, slot0, radius0, o_space0 = group.center.copy(), group.social_goal[:2].copy(), group.radius, \
        group.o_space_radius
    crowd = Crowd(layout, cfg, np.random.default_rng(0), DT)
    members0 = crowd.positions[[1, 2]].copy()
    run(crowd, 5, robot=slot0 + np.array([5.0, 0.0]))  # far from the slot: nothing happens
    assert np.array_equal(crowd.positions[[1, 2]], members0)
    run(crowd, 40, robot=slot0 + np.array([2.0, 0.0]))  # 2 m from the free slot, standing
    w, unit = cfg.reactions.make_room_widen, (slot0 - center0) / np.linalg.norm(slot0 - center0)
    assert group.radius == pytest.approx(radius0 + w)
    assert group.o_space_radius == pytest.approx(o_space0 + w)
    assert np.allclose(group.social_goal[:2], slot0 + (1.0 + 0.5) * w * unit)
    # every member stands on the new circle, facing its centre, and the gap widened
    r = np.linalg.norm(crowd.positions[[1, 2]] - group.center, axis=1)
    assert np.allclose(r, radius0 + w)
    to_center = group.center - crowd.positions[[1, 2]]
    assert np.allclose(crowd.headings[[1, 2]], np.arctan2(to_center[:, 1], to_center[:, 0]))
    assert np.linalg.norm(crowd.positions[1] - crowd.positions[2]) > np.linalg.norm(members0[0] - members0[1])
    assert np.allclose(crowd.velocities[[1, 2]], 0.0)  # done: they stand again


def test_group_does_not_step_into_a_robot_beside_it():
    cfg = PeopleConfig(sway_std=0.0)
    layout = standing_layout()
    crowd = Crowd(layout, cfg, np.random.default_rng(0), DT)
    member = crowd.positions[1].copy()  # (2, -1): it would step out, away from the centre (2, -2)
    robot = member + np.array([0.0, 0.26 + cfg.radius + 0.2])  # 0.2 m beyond its body, where it would go
    run(crowd, 30, robot=robot)
    gap = np.linalg.norm(crowd.positions[1] - robot) - 0.26 - cfg.radius
    assert gap >= 0.2 - 1e-9


@pytest.mark.parametrize("queue_yield", [True, False])
def test_queue_members_wait_for_a_robot_in_their_way(queue_yield):
    # the robot stands beside the line between the head's slot and the second member: walking up, the
    # second member would pass 0.45 m from its centre (its body 0.06 m inside the robot's)
    cfg = PeopleConfig(sway_std=0.0, queue_service_time=Range(1.0, 1.0),
                       reactions=ReactionConfig(queue_yield=queue_yield))
    crowd = Crowd(queue_layout(), cfg, np.random.default_rng(0), DT)
    robot = np.array([1.4, -0.45])  # on the side away from where the served head leaves
    gaps = []
    run(crowd, 60, robot=robot, each=lambda c: gaps.append(
        np.min(np.linalg.norm(c.positions[c.active] - robot, axis=1)) - 0.26 - cfg.radius))
    if queue_yield:
        assert min(gaps) >= 0.0
        assert list(crowd.queue_members(0)) != []  # the queue still stands there, waiting
    else:
        assert min(gaps) < 0.0


def test_visitors_finish_and_walk_away_into_the_room():
    cfg = PeopleConfig(sway_std=0.0, visit_time=Range(1.0, 2.0))
    layout = standing_layout()
    crowd = Crowd(layout, cfg, np.random.default_rng(0), DT)
    visitors, others = [0, 4], [1, 2, 3]
    art = np.array([5.0, 4.0])
    start = crowd.positions.copy()
    run(crowd, 5)  # before the earliest leaving time: everyone attends
    assert crowd.attending.all() and np.array_equal(crowd.positions, start)
    far, inside_box = np.zeros(2), []
    for _ in range(150):
        crowd.step(FAR_ROBOT, STILL)
        here = crowd.active[visitors]
        far = np.maximum(far, np.where(here, np.linalg.norm(crowd.positions[visitors] - art, axis=1), 0.0))
        inside_box.append(bool(np.any(np.abs(crowd.positions[visitors][here] - art) < [0.5, 0.025])))
    # they walked away from the artwork (the room is 9 m deep below it) and left the scene
    assert np.all(far > np.linalg.norm(start[visitors] - art, axis=1) + 3.0)
    assert not crowd.active[visitors].any() and not crowd.attending[visitors].any()
    assert not any(inside_box)
    # the group and the static person stay: only spectators and machine users finish a visit
    assert crowd.active[others].all() and crowd.attending[others].all()
    assert np.allclose(crowd.positions[others], start[others])


def test_without_visit_time_visitors_stay_and_draw_nothing():
    layout = standing_layout()
    rng_a, rng_b = np.random.default_rng(4), np.random.default_rng(4)
    crowd = Crowd(layout, PeopleConfig(sway_std=0.0), rng_a, DT)
    Crowd(standing_layout(), PeopleConfig(sway_std=0.0, visit_time=Range(5.0, 9.0)), rng_b, DT)
    assert rng_a.random() != rng_b.random()  # the feature draws its times at reset ...
    rng_c = np.random.default_rng(4)
    Crowd(standing_layout(), PeopleConfig(sway_std=0.0), rng_c, DT)
    assert rng_c.random() == np.random.default_rng(4).random()  # ... and without it nothing is drawn
    rng_d = np.random.default_rng(4)
    Crowd(standing_layout(), PeopleConfig(sway_std=0.0, visit_time=Range(5.0, 5.0)), rng_d, DT)
    assert rng_d.random() == np.random.default_rng(4).random()  # a fixed length draws nothing either
    run(crowd, 300)
    assert crowd.attending.all() and crowd.active.all()


def test_a_visitor_stepped_back_still_walks_away():
    # she leaves while stepped back from a robot that stays beside her: the reaction must not pull the
    # walker back to her spot
    cfg = PeopleConfig(sway_std=0.0, visit_time=Range(1.5, 1.5))
    crowd = Crowd(standing_layout(), cfg, np.random.default_rng(0), DT)
    home = np.array([4.0, 2.0])
    robot, v = np.array([5.0, 2.0]), np.array([-0.3, 0.0])
    for _ in range(10):  # closing in from her side: she steps back (to -x)
        robot = robot + v * DT
        crowd.step(robot, v)
    for _ in range(4):  # the robot stands by her, within return_distance: she stays stepped back
        crowd.step(robot, STILL)
    assert crowd.attending[0] and np.linalg.norm(crowd.positions[0] - home) > 0.1
    far = 0.0
    for _ in range(60):
        crowd.step(robot, STILL)
        if crowd.active[0]:
            far = max(far, float(np.linalg.norm(crowd.positions[0] - home)))
    assert far > 1.5  # she walked away (straight back from the artwork, towards -y)


def test_reaction_fields_are_validated():
    with pytest.raises(ScenarioError, match="notice_distance"):
        scenario_from_mapping({"people": {"reactions": {"notice_distance": -1.0}}}, "bad.yaml")
    with pytest.raises(ScenarioError, match="make_rooom"):
        scenario_from_mapping({"people": {"reactions": {"make_rooom": True}}}, "bad.yaml")
    with pytest.raises(ScenarioError, match=r"bad.yaml.*'people.visit_time'.*greater than or equal to 0"):
        scenario_from_mapping({"people": {"visit_time": [-1.0, 5.0]}}, "bad.yaml")
    with pytest.raises(ScenarioError, match=r"'people.visit_time'.*inverted"):
        scenario_from_mapping({"people": {"visit_time": [9.0, 5.0]}}, "bad.yaml")
    assert load_scenario("art_gallery", {"people": {"visit_time": 30}}).people.visit_time == Range(30.0, 30.0)
    assert load_scenario("art_gallery").people.visit_time is None


def _queue_with_newcomer(arrives_at: float = 1.0) -> Layout:
    layout = queue_layout(3)
    layout.people.append(PersonSpec("queue", np.array([6.0, -3.0]), np.pi / 2, queue=0, arrives_at=arrives_at,
                                    speed=1.0))
    return layout


def test_a_newcomer_walks_in_and_joins_the_tail():
    cfg = PeopleConfig(queue_service_time=Range(100.0, 100.0))  # nobody is served meanwhile
    crowd = Crowd(_queue_with_newcomer(1.0), cfg, np.random.default_rng(0), DT)
    q = crowd._queues[0]
    tail0 = crowd.queue_tail_goal(0).copy()
    assert not crowd.active[3]  # outside the scene until it arrives
    run(crowd, 9)
    assert not crowd.active[3]
    run(crowd, 2)
    assert crowd.active[3] and np.linalg.norm(crowd.velocities[3]) > 0.0  # walking in
    for _ in range(150):
        crowd.step(FAR_ROBOT, STILL)
        if len(crowd.queue_members(0)) == 4:
            break
    assert list(crowd.queue_members(0)) == [0, 1, 2, 3]
    run(crowd, 40)
    assert np.linalg.norm(crowd.positions[3] - (q.service_point + 3 * q.spacing * q.axis)) < 0.05  # in its slot
    assert np.allclose(crowd.queue_tail_goal(0), tail0 + q.spacing * q.axis, atol=0.05)  # the tail moved back


def test_a_newcomer_waits_while_the_robot_is_at_the_tail_and_stands_behind_a_robot_holding_it():
    cfg = PeopleConfig(queue_service_time=Range(100.0, 100.0))
    crowd = Crowd(_queue_with_newcomer(0.5), cfg, np.random.default_rng(0), DT)
    tail = crowd.queue_tail_goal(0).copy()
    run(crowd, 30, robot=tail + np.array([1.0, 0.0]))  # the robot 1 m from the tail: the newcomer waits
    assert not crowd.active[3]
    run(crowd, 2)  # the robot went far: it enters ...
    assert crowd.active[3]
    run(crowd, 150, robot=tail)  # ... but the robot stepped into the tail meanwhile
    assert list(crowd.queue_members(0)) == [0, 1, 2]
    assert np.linalg.norm(crowd.positions[3] - tail) > 0.5


# ---------------------------------------------------------------------------------- disturbance


def test_the_robots_part_of_the_repulsion_is_the_force_with_only_the_robot_on():
    """``pair_repulsion``'s second result equals the total force computed with every source but the last masked."""
    rng = np.random.default_rng(5)
    w, q = 4, 6
    z = rng.normal(size=w) + 1j * rng.normal(size=w)
    v = rng.normal(size=w) + 1j * rng.normal(size=w)
    e = np.exp(1j * rng.uniform(-np.pi, np.pi, w))
    sources = rng.normal(size=q) * 2 + 1j * rng.normal(size=q) * 2
    source_v = rng.normal(size=q) + 1j * rng.normal(size=q)
    args = (np.full(q, 2.0), np.full(q, 0.5), np.full(q, 0.5), 0.3)
    mask = np.ones((w, q), dtype=bool)
    _, robot_part = pair_repulsion(z, v, e, sources, source_v, mask, *args)
    only_robot = np.zeros((w, q), dtype=bool)
    only_robot[:, -1] = True
    alone, _ = pair_repulsion(z, v, e, sources, source_v, only_robot, *args)
    assert np.allclose(robot_part, alone, rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(robot_part) > 0.0)


def test_a_walker_kept_off_a_robot_in_its_way_counts_as_disturbed_a_far_robot_does_not():
    cfg = PeopleConfig()
    totals = {}
    for name, robot in (("in_the_way", np.array([10.0, 0.0])), ("far", FAR_ROBOT)):
        crowd = Crowd(corridor_layout([walker([2.0, 0.0], [18.0, 0.0])]), cfg, np.random.default_rng(0), DT)
        seen = []
        run(crowd, 150, robot=robot, each=lambda c, out=seen: out.append(c.disturbance.copy()))
        totals[name] = np.sum(seen)
        assert np.all(np.asarray(seen) >= 0.0)
    assert totals["far"] < 1e-6
    assert totals["in_the_way"] > 0.3  # it swerved round a robot standing in the corridor


def test_a_robot_driving_at_a_walker_disturbs_it_more_than_one_standing_aside():
    cfg = PeopleConfig()
    totals = {}
    for name, start, v in (("driving_at", np.array([12.0, 0.0]), np.array([-0.6, 0.0])),
                           ("aside", np.array([10.0, 1.2]), STILL)):
        crowd = Crowd(corridor_layout([walker([2.0, 0.0], [18.0, 0.0])]), cfg, np.random.default_rng(0), DT)
        robot, total = start.copy(), 0.0
        for _ in range(100):
            robot = robot + v * DT
            crowd.step(robot, v)
            total += crowd.disturbance.sum()
        totals[name] = total
    assert totals["driving_at"] > 2.0 * totals["aside"]


def test_a_spectator_stepping_back_and_walking_home_counts_each_change_of_her_velocity():
    cfg = PeopleConfig(sway_std=0.0, reactions=ReactionConfig(make_room=False))
    crowd = Crowd(standing_layout(), cfg, np.random.default_rng(0), DT)
    robot, v = np.array([4.0, 0.5]), np.array([0.0, 0.3])
    velocities, disturbance = [np.zeros(2)], []
    for _ in range(60):
        robot = robot + v * DT
        crowd.step(robot, v)
        velocities.append(crowd.velocities[0].copy())
        disturbance.append(crowd.disturbance[0])
        if np.linalg.norm(crowd.positions[0] - robot) - cfg.radius - 0.26 < 0.05:
            break
    for _ in range(40):
        crowd.step(FAR_ROBOT, STILL)
        velocities.append(crowd.velocities[0].copy())
        disturbance.append(crowd.disturbance[0])
    expected = np.linalg.norm(np.diff(np.asarray(velocities), axis=0), axis=1)
    assert np.allclose(disturbance, expected)
    speed = cfg.reactions.step_aside_speed
    assert np.sum(disturbance) >= 3.9 * speed  # started and stopped stepping back, then walking home


def test_a_group_making_room_counts_its_members_starting_and_stopping():
    cfg = PeopleConfig(sway_std=0.0, reactions=ReactionConfig(step_aside=False))
    layout = standing_layout()
    crowd = Crowd(layout, cfg, np.random.default_rng(0), DT)
    slot = layout.groups[0].social_goal[:2].copy()
    totals = np.zeros(len(layout.people))
    for _ in range(40):
        crowd.step(slot + np.array([2.0, 0.0]), STILL)
        totals += crowd.disturbance
    moved = totals[[1, 2]]
    assert np.all(moved > 0.0)  # both members stepped out to widen the circle ...
    assert np.all(totals[[0, 3, 4]] == 0.0)  # ... nobody else moved
    # the member that moves most walks at make_room_speed, then slows for the last bit and stops: 2 x speed
    assert moved.max() == pytest.approx(2.0 * cfg.reactions.make_room_speed)


def test_the_env_passes_who_attends_to_the_metrics_and_the_picture():
    import gymnasium as gym

    import usan_gym  # noqa: F401  (registers the envs)

    env = gym.make("usan/ArtGallery-v0", observe=["scan", "goal"], render_mode="rgb_array",
                   scenario_overrides={"people": {"visit_time": [0.5, 0.5]}})
    try:
        env.reset(seed=3)
        u = env.unwrapped
        visitors = np.flatnonzero([p.behaviour == "spectator" for p in u.layout.people])
        assert len(visitors) and u.state.attending[visitors].all()
        for _ in range(10):
            env.step(np.zeros(2, dtype=np.float32))
        assert not u.state.attending[visitors].any()
        assert u.state.people_active[visitors].all()  # walking out, still in the scene
        assert env.render().shape[2] == 3
    finally:
        env.close()
