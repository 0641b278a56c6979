from __future__ import annotations

import numpy as np
import pytest

from usan_gym.agent import SensorSpec
from usan_gym.agents.formation import FormationClassifier
from usan_gym.agents.perception import (
    GroupMemory,
    PerceivedZone,
    Percept,
    Perception,
    activity_zone,
    attended_zones,
    goal_point,
    perceived_group,
    tracked_ids,
    tracked_people,
)
from usan_gym.agents.selector import load_selector_config
from usan_gym.agents.usan_config import ZoneGeometry
from usan_gym.types import VISUAL_CONTEXTS, Context

CONFIG = load_selector_config()
ZONES = ZoneGeometry()


class FakeCnn:
    """A visual classifier that always says ``context`` and counts its calls."""

    def __init__(self, context: Context = Context.HALLWAY, p: float = 0.9) -> None:
        self.context, self.p, self.calls, self.resets = context, p, 0, 0
        self.gaps: list[float | None] = []

    def predict(self, image: np.ndarray, doorway_gap: float | None = None) -> tuple[Context, np.ndarray]:
        self.calls += 1
        self.gaps.append(doorway_gap)
        probs = np.full(4, (1.0 - self.p) / 3)
        probs[VISUAL_CONTEXTS.index(self.context)] = self.p
        return self.context, probs

    def reset(self) -> None:
        self.resets += 1


def _obs(people=(), velocities=None, goal=(5.0, 0.0), velocity=(0.0, 0.0), image=True, ids=None
         ) -> dict[str, np.ndarray]:
    rows = np.zeros((10, 5))
    people = np.asarray(people, dtype=float).reshape(-1, 2)
    rows[: len(people), :2] = people
    if velocities is not None:
        rows[: len(people), 2:4] = velocities
    rows[: len(people), 4] = np.arange(len(people)) if ids is None else ids
    mask = np.zeros(10, dtype=np.int8)
    mask[: len(people)] = 1
    obs = {"scan": np.full(271, 10.0, dtype=np.float32), "goal": np.asarray(goal, dtype=np.float32),
           "velocity": np.asarray(velocity, dtype=np.float32), "people": rows.astype(np.float32), "people_mask": mask}
    if image:
        obs["image"] = np.zeros((64, 64, 3), dtype=np.uint8)
    return obs


def _perception(source: str = "oracle", cnn: FakeCnn | None = None) -> Perception:
    return Perception(CONFIG, SensorSpec(), source, cnn, FormationClassifier.pretrained())


def test_goal_point_and_tracked_people() -> None:
    assert goal_point(np.array([2.0, np.pi / 2])) == pytest.approx([0.0, 2.0])
    obs = _obs(people=[[1.0, 2.0], [3.0, 4.0]], velocities=[[0.5, 0.0], [0.0, -0.5]])
    positions, velocities = tracked_people(obs)
    np.testing.assert_allclose(positions, [[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_allclose(velocities, [[0.5, 0.0], [0.0, -0.5]])
    assert tracked_people({"scan": obs["scan"]})[0].shape == (0, 2)


def test_activity_zone_is_a_trapezoid_from_the_object_to_the_person() -> None:
    zone = activity_zone(np.array([0.0, 0.0]), np.array([2.0, 0.0]))
    np.testing.assert_allclose(zone, [[0.0, -ZONES.object_half_width], [0.0, ZONES.object_half_width],
                                      [2.0, ZONES.person_half_width], [2.0, -ZONES.person_half_width]], atol=1e-12)


def test_only_attended_objects_have_zones() -> None:
    objects = np.array([[0.0, 0.0], [10.0, 0.0]])
    people = np.array([[2.0, 0.0], [0.0, 3.0]])
    zones = attended_zones(objects, people, ZONES)
    assert len(zones) == 1 and isinstance(zones[0], PerceivedZone)
    assert np.array_equal(zones[0].object_point, objects[0]) and np.array_equal(zones[0].person_point, people[0])
    assert attended_zones(objects, np.zeros((0, 2)), ZONES) == ()
    assert attended_zones(objects, people, ZoneGeometry(attending_distance=1.5)) == ()


def test_a_person_attends_only_the_nearest_object() -> None:
    # A spectator 1.3 m from the artwork they view, 2.2 m from one on the far wall of a narrow gallery.
    objects = np.array([[0.0, -1.3], [0.0, 2.2], [1.5, 2.2]])
    people = np.array([[0.0, 0.0]])
    (zone,) = attended_zones(objects, people, ZONES)
    assert np.array_equal(zone.object_point, objects[0])


def test_oracle_percept_takes_the_labels_and_keeps_the_geometry() -> None:
    perception = _perception("oracle")
    ring = 4.0 + 1.0 * np.stack([np.cos([0.0, 2.1, 4.2]), np.sin([0.0, 2.1, 4.2])], axis=1)
    info = {"visual_context": "art_gallery", "context": "o_formation"}
    percept = perception.perceive(_obs(people=ring), info)
    assert isinstance(percept, Percept)
    assert percept.visual_context is Context.ART_GALLERY and percept.visual_confidence == 1.0
    assert percept.group_context is Context.O_FORMATION and percept.group_confidence == 1.0
    assert percept.o_space.radius == pytest.approx(np.linalg.norm(ring - ring.mean(axis=0), axis=1).mean())
    assert percept.scan_points.shape == (0, 2) and percept.goal == pytest.approx([5.0, 0.0])
    queue = perception.perceive(_obs(people=ring), {"visual_context": "other", "context": "queue"})
    assert queue.group_context is Context.QUEUE and queue.o_space is None
    alone = perception.perceive(_obs(people=ring[:2]), info)  # two people are no group
    assert alone.group_context is None and alone.group_members is None and alone.group_confidence == 0.0


def test_odometry_integrates_the_velocity_of_the_last_step() -> None:
    perception = _perception("oracle")
    first = perception.perceive(_obs(velocity=(0.5, 0.0)), {})
    assert np.array_equal(first.odom, np.zeros(3))  # nothing has moved the robot yet
    second = perception.perceive(_obs(velocity=(0.5, 0.0)), {})
    assert second.odom == pytest.approx([0.05, 0.0, 0.0])
    perception.reset()
    assert np.array_equal(perception.perceive(_obs(), {}).odom, np.zeros(3))


def test_perceived_context_runs_the_cnn_every_n_steps_and_holds_it() -> None:
    cnn = FakeCnn(Context.HALLWAY)
    perception = _perception("perceived", cnn)
    assert cnn.resets == 1
    percepts = [perception.perceive(_obs(), {"visual_context": "art_gallery"}) for _ in range(5)]
    assert cnn.calls == 3 == len(range(0, 5, CONFIG.perception.cnn_every))
    assert all(p.visual_context is Context.HALLWAY and p.visual_confidence == pytest.approx(0.9) for p in percepts)
    blind = _perception("perceived", FakeCnn()).perceive(_obs(image=False), {})
    assert blind.visual_context is Context.OTHER and blind.visual_confidence == 0.0  # no image, no context


def test_the_cnn_gets_the_least_doorway_gap_since_its_last_frame() -> None:
    """A door passed between two CNN frames reaches the filter: the gap is the least over the steps since."""
    cnn = FakeCnn()
    perception = _perception("perceived", cnn)
    door = _obs()
    door["scan"][[45, 225]] = 0.72  # beams 90 deg to the right and to the left: jambs 0.72 m away
    for obs in (_obs(), door, _obs(), _obs(image=False), _obs()):
        perception.perceive(obs, {})
    # frames at steps 0, 2, 4: step 0 open (10 m each side), the door at step 1, steps 3-4 open again
    assert cnn.gaps == [pytest.approx(20.0), pytest.approx(1.44), pytest.approx(20.0)]


def test_perceived_group_needs_a_confident_svm() -> None:
    line = np.stack([np.linspace(2.0, 4.0, 4), np.zeros(4)], axis=1)  # 4 people 0.67 m apart in a line
    percept = _perception("perceived", FakeCnn()).perceive(_obs(people=line), {"context": "o_formation"})
    assert percept.group_context is Context.QUEUE and percept.group_confidence >= CONFIG.thresholds.formation_confidence
    assert percept.o_space is None
    np.testing.assert_allclose(percept.group_members, line, atol=1e-6)


def test_a_passer_by_linked_into_a_queue_does_not_hide_it() -> None:
    queue = np.stack([np.linspace(2.0, 6.4, 5), np.full(5, 1.0)], axis=1)  # 5 people 1.1 m apart
    cluster = np.vstack([queue, [[4.2, 2.4]]])  # a passer-by 1.4 m beside the middle one
    whole = CONFIG.model_copy(update={"thresholds": CONFIG.thresholds.model_copy(update={"queue_outliers": 0})})
    formation = FormationClassifier.pretrained()
    assert perceived_group(cluster, whole.thresholds, formation)[0] is not Context.QUEUE
    group, members, confidence = perceived_group(cluster, CONFIG.thresholds, formation)
    assert group is Context.QUEUE and confidence >= CONFIG.thresholds.formation_confidence
    np.testing.assert_allclose(members, queue)


def _circle(radius: float, n: int = 3, centre=(4.0, 0.0)) -> np.ndarray:
    """``n`` people on ``n + 1`` evenly spaced seats of a circle of ``radius`` [m]; the free seat faces the robot."""
    angles = np.pi + np.arange(1, n + 1) * 2 * np.pi / (n + 1)
    return np.asarray(centre) + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def test_a_group_that_widens_to_make_room_stays_one_group() -> None:
    formation, thresholds = FormationClassifier.pretrained(), CONFIG.thresholds
    close, wide = _circle(1.05), _circle(1.6)  # neighbours 1.5 m apart, then 2.3 m (make room)
    gaps = np.linalg.norm(np.diff(wide, axis=0), axis=1)
    assert np.all(gaps > thresholds.group_link_distance) and np.all(gaps < thresholds.group_keep_distance)
    assert perceived_group(wide, thresholds, formation)[0] is None  # no memory: three people standing apart
    memory = GroupMemory(thresholds, formation)
    assert memory.perceive(_obs(people=close, ids=[7, 8, 9]))[0] is Context.O_FORMATION
    group, members, _ = memory.perceive(_obs(people=wide, ids=[7, 8, 9]))
    assert group is Context.O_FORMATION
    np.testing.assert_allclose(members, wide, atol=1e-6)
    assert memory.perceive(_obs(people=wide, ids=[1, 2, 3]))[0] is None  # other tracks: not remembered
    memory.reset()
    assert memory.perceive(_obs(people=wide, ids=[7, 8, 9]))[0] is None
    np.testing.assert_array_equal(tracked_ids(_obs(people=close, ids=[7, 8, 9])), [7, 8, 9])


def test_bad_perception_options() -> None:
    with pytest.raises(ValueError, match="context_source"):
        Perception(CONFIG, SensorSpec(), "telepathy", None, FormationClassifier.pretrained())
    with pytest.raises(ValueError, match="classifier"):
        Perception(CONFIG, SensorSpec(), "perceived", None, FormationClassifier.pretrained())
