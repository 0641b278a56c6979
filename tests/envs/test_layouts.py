from __future__ import annotations

import numpy as np
import pytest

from usan_gym.envs.builders import build_layout, path_cuts_queue
from usan_gym.envs.textures import STYLES, generate_texture
from usan_gym.geometry import point_segment_distance, points_in_polygon, segments_intersect, wrap_angle
from usan_gym.registration import CLAIM_SCENARIOS, SCENARIOS
from usan_gym.scenario import load_scenario
from usan_gym.types import Context

SEEDS = range(12)
#: Every shipped scenario: the paper's contexts and the study's claim families.
ALL_SCENARIOS = sorted([*SCENARIOS.values(), *CLAIM_SCENARIOS.values()])


def _layout(name: str, seed: int):
    return build_layout(load_scenario(name), np.random.default_rng(seed))


@pytest.mark.parametrize("name", ALL_SCENARIOS)
def test_layout_is_a_function_of_the_seed(name: str) -> None:
    a, b, c = _layout(name, 3), _layout(name, 3), _layout(name, 4)
    assert [x.center for x in a.boxes] == [x.center for x in b.boxes]
    assert [x.color for x in a.boxes] == [x.color for x in b.boxes]
    assert np.array_equal(a.robot_start, b.robot_start)
    assert [x.center for x in a.boxes] != [x.center for x in c.boxes]


@pytest.mark.parametrize("name", ALL_SCENARIOS)
def test_start_and_goals_lie_inside_labelled_regions_and_clear_of_obstacles(name: str) -> None:
    for seed in SEEDS:
        layout = _layout(name, seed)
        segments = layout.obstacle_segments()
        for point in [layout.robot_start[:2], *layout.waypoints]:
            assert any(r.contains(point) for r in layout.regions), (name, seed, point)
        assert point_segment_distance(layout.robot_start[None, :2], segments).min() > 0.3, (name, seed)
        xmin, ymin, xmax, ymax = layout.bounds
        assert xmin < layout.robot_start[0] < xmax and ymin < layout.robot_start[1] < ymax


def test_hallway_ground_truth() -> None:
    layout = _layout("hallway", 0)
    assert layout.context_at(layout.robot_start[:2]) is Context.HALLWAY
    (corridor,) = layout.corridors
    assert 2.0 <= corridor.width <= 3.0
    walker = layout.people[0]
    assert walker.behaviour == "social_force"
    assert walker.position[0] > layout.robot_start[0] + 5.0  # ahead, coming towards the robot
    assert walker.waypoints[-1][0] < layout.robot_start[0]


@pytest.mark.parametrize(("name", "behaviour", "context"), [
    ("art_gallery", "spectator", Context.ART_GALLERY),
    ("vending_machine", "machine_user", Context.VENDING_MACHINE),
    ("gallery_viewing_line", "spectator", Context.ART_GALLERY),
    ("vending_viewing_line", "machine_user", Context.VENDING_MACHINE),
])
def test_straight_path_crosses_the_activity_zone(name: str, behaviour: str, context: Context) -> None:
    for seed in SEEDS:
        layout = _layout(name, seed)
        (zone,) = layout.activity_zones
        assert layout.people[zone.person].behaviour == behaviour
        line = np.linspace(layout.robot_start[:2], layout.waypoints[-1], 200)
        assert points_in_polygon(line, zone.polygon).any(), (name, seed)
        assert layout.context_at(line[100]) is context


@pytest.mark.parametrize("name", ["gallery_viewing_line", "vending_viewing_line"])
def test_viewing_line_families_put_the_zone_on_the_right_and_leave_the_left_free(name: str) -> None:
    robot_diameter = 0.52
    for seed in SEEDS:
        layout = _layout(name, seed)
        (zone,) = layout.activity_zones
        person, attended = layout.people[zone.person].position, layout.boxes[zone.box].center
        y_route = layout.robot_start[1]
        assert attended[1] < y_route < person[1], (name, seed)  # object right of the route, person left of it
        assert abs(layout.robot_start[2]) < 1e-9 and layout.waypoints[-1][0] > layout.robot_start[0]
        left_wall = max(r.polygon[:, 1].max() for r in layout.regions)  # the room's north face
        assert left_wall - (person[1] + 0.25) > robot_diameter + 0.3, (name, seed)  # the way round on the left


def test_join_group_social_goal_is_the_free_slot_facing_the_centre() -> None:
    for seed in SEEDS:
        layout = _layout("join_group", seed)
        (group,) = layout.groups
        assert 3 <= len(group.members) <= 6 and layout.task == "join_group"
        slot = group.social_goal
        assert np.linalg.norm(slot[:2] - group.center) == pytest.approx(group.radius)
        to_center = np.arctan2(*(group.center - slot[:2])[::-1])
        assert abs(wrap_angle(slot[2] - to_center)) < 1e-9
        members = np.array([layout.people[i].position for i in group.members])
        # the slot is the bisector of the largest angular gap, and a robot fits next to its neighbours
        angles = np.sort(np.arctan2(*(members - group.center).T[::-1]))
        gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
        slot_angle = np.arctan2(*(slot[:2] - group.center)[::-1])
        k = int(np.argmax(gaps))
        assert abs(wrap_angle(angles[k] + gaps[k] / 2 - slot_angle)) < 1e-6
        assert np.linalg.norm(members - slot[:2], axis=1).min() >= 0.8
        assert layout.context_at(group.center) is Context.O_FORMATION
        assert np.allclose(layout.waypoints[0], group.center)  # the literal goal: the group centre


def test_join_queue_literal_path_cuts_the_line() -> None:
    for seed in SEEDS:
        layout = _layout("join_queue", seed)
        (queue,) = layout.queues
        positions = np.array([p.position for p in layout.people])
        assert path_cuts_queue(layout.robot_start[:2], layout.waypoints[0], queue, positions), seed
        order = (positions[queue.members] - queue.service_point) @ queue.axis
        assert np.all(np.diff(order) > 0)
        assert layout.context_at(positions[queue.members[1]]) is Context.QUEUE


def test_multi_context_tour_visits_every_context_in_order() -> None:
    for seed in SEEDS[:4]:
        layout = _layout("multi_context", seed)
        labels = [layout.context_at(w).value for w in layout.waypoints]
        visual = [layout.visual_context_at(w).value for w in layout.waypoints]
        order = list(dict.fromkeys(visual))
        assert order == ["hallway", "art_gallery", "other", "vending_machine", "other"][: len(order)] or \
            order == ["hallway", "art_gallery", "other", "vending_machine"], (seed, labels)
        assert {"hallway", "art_gallery", "vending_machine", "other"} <= set(visual)
        assert len(layout.groups) == 1 and len(layout.queues) == 1 and len(layout.activity_zones) == 1
        # consecutive waypoints are joined by a door: no wall crosses the straight leg between them
        walls = layout.wall_segments()
        legs = np.stack([layout.waypoints[:-1], layout.waypoints[1:]], axis=1)
        crossing = segments_intersect(legs[:, None, 0], legs[:, None, 1], walls[None, :, 0], walls[None, :, 1])
        assert not crossing.any(), seed


@pytest.mark.parametrize("style", sorted(STYLES))
def test_textures_are_seeded_images(style: str) -> None:
    a = generate_texture(style, np.random.default_rng(1), 32)
    b = generate_texture(style, np.random.default_rng(1), 32)
    c = generate_texture(style, np.random.default_rng(2), 32)
    assert a.shape == (32, 32, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.std() > 1.0  # a pattern, not a flat colour


def test_unknown_texture_style() -> None:
    with pytest.raises(ValueError, match="unknown texture style"):
        generate_texture("plaid", np.random.default_rng(0))


# ------------------------------------------------------------------------------ walkers and crowds


def _walkers(layout) -> list:
    return [p for p in layout.people if p.behaviour == "social_force"]


def _assert_people_clear(layout, where: str) -> None:
    """Nobody inside furniture or a wall, nobody overlapping anybody, every walker turn point free too."""
    from usan_gym.envs.builders.builder import box_clearance

    r = 0.25
    pos = np.array([p.position for p in layout.people])
    gaps = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() >= 2 * r, f"{where}: two people {gaps.min():.2f} m apart"
    assert box_clearance(pos, layout.boxes).min() >= r, f"{where}: a person inside a box"
    turns = np.concatenate([np.asarray(p.waypoints).reshape(-1, 2) for p in _walkers(layout)])
    assert box_clearance(turns, layout.boxes).min() >= r, f"{where}: a walker's waypoint inside a box"


@pytest.mark.parametrize("name", ["art_gallery", "vending_machine", "join_group", "join_queue", "other",
                                  "multi_context"])
def test_every_scenario_has_walkers_by_default(name: str) -> None:
    counts = []
    for seed in range(6):
        layout = _layout(name, seed)
        counts.append(len(_walkers(layout)))
        _assert_people_clear(layout, f"{name} seed {seed}")
    assert min(counts) >= 1, (name, counts)
    if name == "multi_context":
        assert min(counts) >= 4, counts  # busier than one room


@pytest.mark.parametrize(("name", "kind"), [("other", "home"), ("multi_context", "building")])
def test_a_crowd_of_eight_fits_without_overlaps(name: str, kind: str) -> None:
    scenario = load_scenario(name, overrides={"layout": {"kind": kind, "walkers": [8, 8]}})
    for seed in range(5):
        layout = build_layout(scenario, np.random.default_rng(seed))
        assert len(_walkers(layout)) >= 8
        _assert_people_clear(layout, f"{name} seed {seed}")


def test_a_crowd_that_does_not_fit_names_the_layout() -> None:
    scenario = load_scenario("other", overrides={"layout": {"kind": "home", "walkers": [400, 400]}})
    with pytest.raises(ValueError, match=r"home .*cannot place 400 walkers"):
        build_layout(scenario, np.random.default_rng(0))


def test_walker_counts_are_validated() -> None:
    from usan_gym.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="layout"):
        load_scenario("other", overrides={"layout": {"kind": "home", "walkers": [-1, 2]}})
