"""Perception, the USAN agent's first stage (docs/architecture.md, "Perception"): observation -> :class:`Percept`.

One call of :meth:`Perception.perceive` per control step, from observations only:

* odometry: the ``velocity`` observation integrated (the motion of the step that just ended);
* visual context: the robot camera -> the context CNN (every ``perception.cnn_every`` steps) -> its
  context filter's belief over the four contexts (:mod:`~usan_gym.agents.context_filter`), whose
  transitions follow the laser's doorway gap (the least over the steps since the previous CNN frame);
* formation: tracked people -> single-linkage groups -> the largest one -> circularity and linearity
  -> the linear SVM -> queue / O-formation (with its O-space circle);
* objects and activity zones: camera detections + laser -> artwork / vending machine points (tracked
  in the odometry frame) -> a zone from each object to the person attending it.

``context_source="oracle"`` replaces the two classifiers' labels by the ground truth the runner passes
through ``observe_info`` (the ablation); all geometry still comes from observations.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from usan_gym.agent import SensorSpec
from usan_gym.agents.context_filter import doorway_gap
from usan_gym.agents.formation import FormationClassifier, group_people, queue_core
from usan_gym.agents.localization import ObjectTracker, integrate_odometry
from usan_gym.agents.scene import PerceivedGroup, scan_to_points
from usan_gym.agents.social_goals import group_circle
from usan_gym.agents.usan_config import Thresholds, UsanConfig, ZoneGeometry
from usan_gym.types import VISUAL_CONTEXTS, Context

#: Where the visual context comes from: the CNN ("perceived") or the env's ground truth ("oracle").
CONTEXT_SOURCES: tuple[str, ...] = ("perceived", "oracle")


class VisualClassifier(Protocol):
    """What perception needs of the visual context classifier (the shipped CNN is one)."""

    def predict(self, image: np.ndarray, doorway_gap: float | None = None) -> tuple[Context, np.ndarray]:
        """The (filtered) context of one camera image and the class probabilities (4,).

        ``doorway_gap`` [m]: the least doorway gap since the previous image (a filter with a doorway model
        needs it; others ignore it).
        """
        ...

    def reset(self) -> None:
        """Forget the belief (a new episode)."""
        ...


class PerceivedZone(NamedTuple):
    """An activity zone as perceived: a person attending a tracked object, robot frame [m].

    Attributes:
        polygon: (4, 2) trapezoid from the object to the person (:func:`activity_zone`).
        object_point: (2,) the object's localized point.
        person_point: (2,) the attending person's position.
    """

    polygon: np.ndarray
    object_point: np.ndarray
    person_point: np.ndarray


@dataclass(frozen=True)
class Percept:
    """What perception makes of one observation (robot frame at decision time, SI units).

    Attributes:
        scan_points: (M, 2) laser returns [m] (no-hit beams dropped).
        goal: (2,) navigation goal point [m].
        people: (P, 2) tracked people's positions [m].
        velocities: (P, 2) their velocities [m/s].
        visual_context: The visual context (before the selector's confidence fallback).
        visual_confidence: Its probability (the context filter's posterior).
        probs: (4,) the visual classes' probabilities (order of ``usan_gym.types.VISUAL_CONTEXTS``).
        group_context: ``Context.QUEUE`` / ``Context.O_FORMATION`` for a confidently classified group, else None.
        group_members: (n, 2) positions of the largest group [m] (classified or not), or None.
        group_confidence: The SVM's confidence in ``group_context`` (1 for the oracle, 0 without a group).
        o_space: The O-formation's circle, or None when the group context is not an O-formation.
        zones: The activity zones (one per attended object).
        odom: (3,) the robot's odometry pose (x [m], y [m], yaw [rad]) since the episode start.
    """

    scan_points: np.ndarray
    goal: np.ndarray
    people: np.ndarray
    velocities: np.ndarray
    visual_context: Context
    visual_confidence: float
    probs: np.ndarray
    group_context: Context | None
    group_members: np.ndarray | None
    group_confidence: float
    o_space: PerceivedGroup | None
    zones: tuple[PerceivedZone, ...]
    odom: np.ndarray


def goal_point(goal_obs: np.ndarray) -> np.ndarray:
    """(distance [m], bearing [rad]) -> robot-frame point (2,)."""
    d, b = float(goal_obs[0]), float(goal_obs[1])
    return np.array([d * np.cos(b), d * np.sin(b)])


def _tracker_rows(obs: Mapping[str, np.ndarray]) -> np.ndarray:
    """The valid rows (P, 5) of the ``people`` observation (x, y, vx, vy, track id), none without it."""
    if "people" not in obs:
        return np.zeros((0, 5))
    return np.asarray(obs["people"], dtype=np.float64)[np.asarray(obs["people_mask"]).astype(bool)]


def tracked_people(obs: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Positions (P, 2) and velocities (P, 2) of the valid tracker rows."""
    rows = _tracker_rows(obs)
    return rows[:, 0:2], rows[:, 2:4]


def activity_zone(object_xy: np.ndarray, person_xy: np.ndarray, geometry: ZoneGeometry | None = None) -> np.ndarray:
    """Trapezoid (4, 2) from an attended object to the person attending it (robot frame) [m].

    Its parallel sides are ``2 object_half_width`` wide at the object and ``2 person_half_width`` at the person.
    """
    geometry = geometry or ZoneGeometry()
    d = person_xy - object_xy
    n = d / max(float(np.linalg.norm(d)), 1e-9)
    u = np.array([-n[1], n[0]])
    return np.array([object_xy - geometry.object_half_width * u, object_xy + geometry.object_half_width * u,
                     person_xy + geometry.person_half_width * u, person_xy - geometry.person_half_width * u])


def attended_zones(objects: np.ndarray, people: np.ndarray, geometry: ZoneGeometry) -> tuple[PerceivedZone, ...]:
    """The zone of every object (K, 2) and person (P, 2) that are each other's nearest, within ``attending_distance``.

    One object per person: a spectator attends the nearest artwork, not every artwork within reach (in a
    narrow room the far wall's artworks are within ``attending_distance`` too, and their zones would close
    the way round behind the spectator). One person per object: the nearest one's zone covers the others'.
    """
    if not len(objects) or not len(people):
        return ()
    d = np.linalg.norm(objects[:, None, :] - people[None, :, :], axis=2)  # (objects, people)
    nearest_person = np.argmin(d, axis=1)
    nearest_object = np.argmin(d, axis=0)
    mutual = nearest_object[nearest_person] == np.arange(len(objects))
    attended = mutual & (d[np.arange(len(objects)), nearest_person] <= geometry.attending_distance)
    return tuple(PerceivedZone(activity_zone(objects[i], people[nearest_person[i]], geometry), objects[i],
                               people[nearest_person[i]]) for i in np.flatnonzero(attended))


def tracked_ids(obs: Mapping[str, np.ndarray]) -> np.ndarray:
    """Track ids (P,) of the valid tracker rows (the ``people`` observation's last column)."""
    return np.rint(_tracker_rows(obs)[:, 4]).astype(np.int64)


def largest_group_index(positions: np.ndarray, thresholds: Thresholds, velocities: np.ndarray | None = None,
                        remembered: np.ndarray | None = None) -> np.ndarray | None:
    """Row indices of the largest single-linkage group of at least ``min_group_size`` people, or None.

    With ``velocities`` (P, 2) [m/s], only people slower than ``thresholds.group_max_speed`` are grouped:
    groups and queues stand, and a passer-by linking two members would change the group's shape. With
    ``remembered`` (P,) bool (members of the group perceived before, :class:`GroupMemory`), two remembered
    people also link within ``thresholds.group_keep_distance``.
    """
    rows = np.arange(len(positions))
    if velocities is not None and len(positions):
        rows = rows[np.hypot(velocities[:, 0], velocities[:, 1]) <= thresholds.group_max_speed]
    links = None
    if remembered is not None and len(rows):
        kept = np.asarray(remembered, dtype=bool)[rows]
        gap = np.linalg.norm(positions[rows][:, None] - positions[rows][None], axis=-1)
        links = kept[:, None] & kept[None, :] & (gap <= thresholds.group_keep_distance)
    groups = [g for g in group_people(positions[rows], thresholds.group_link_distance, links)
              if len(g) >= thresholds.min_group_size]
    return rows[max(groups, key=len)] if groups else None


def largest_group(positions: np.ndarray, thresholds: Thresholds, velocities: np.ndarray | None = None,
                  remembered: np.ndarray | None = None) -> np.ndarray | None:
    """Positions (n, 2) [m] of :func:`largest_group_index`'s group, or None."""
    rows = largest_group_index(positions, thresholds, velocities, remembered)
    return None if rows is None else positions[rows]


def perceived_group(positions: np.ndarray, thresholds: Thresholds, formation: FormationClassifier,
                    velocities: np.ndarray | None = None, remembered: np.ndarray | None = None
                    ) -> tuple[Context | None, np.ndarray | None, float]:
    """The largest sensed group's context by the formation SVM, its members and the SVM's confidence.

    The context is None (no group, or the SVM below ``formation_confidence``); the members are None
    without a group of ``min_group_size``. A cluster that is no confident queue but holds one once up to
    ``thresholds.queue_outliers`` people are left out (:func:`~usan_gym.agents.formation.queue_core`; the
    queue keeps at least ``min_group_size + 1`` people) is that queue, and its members are the queue's.
    USAN's perception and the planner baselines' join goal (:class:`usan_gym.agents.dwa.JoinGoal`) both
    use it (through :class:`GroupMemory`); ``velocities`` leave walkers out and ``remembered`` keeps a
    widened group together (:func:`largest_group_index`).
    """
    members = largest_group(positions, thresholds, velocities, remembered)
    if members is None:
        return None, None, 0.0
    label, confidence = formation.decision(members)
    if Context(label) is not Context.QUEUE or confidence < thresholds.formation_confidence:
        # The core keeps one more person than a group needs: three of any four people can look like a line
        # (development seeds: 4-person O-formations read as 3-person queues and the robot left its slot).
        core = queue_core(formation, members, thresholds.formation_confidence, thresholds.queue_outliers,
                          thresholds.min_group_size + 1)
        if core is not None:  # a queue with a passer-by linked into its cluster
            return Context.QUEUE, core, formation.predict_proba(core)["queue"]
    if confidence < thresholds.formation_confidence:
        return None, members, confidence
    return Context(label), members, confidence


class GroupMemory:
    """:func:`perceived_group` with a memory of the last group's members (their track ids).

    An O-formation that makes room for a newcomer widens (Kendon): a 3-person circle's members end up
    2.3-2.8 m apart, beyond the single-linkage distance, and without a memory the group, and the social
    goal with it, vanished while the robot approached (development seeds, JoinGroup). People who stood in
    the last group perceived with a context stay linked within ``thresholds.group_keep_distance``; the
    memory follows the tracker's ids, so a member whose track is lost is forgotten, and so is anyone
    tracked faster than ``thresholds.group_max_speed`` since (a walker that slowed beside the group).
    USAN's perception and the planner baselines' join goal share it.

    Args:
        thresholds: The grouping and SVM thresholds.
        formation: The formation SVM.
    """

    def __init__(self, thresholds: Thresholds, formation: FormationClassifier) -> None:
        self.thresholds = thresholds
        self.formation = formation
        self.reset()

    def reset(self) -> None:
        """Forget the remembered members (a new episode)."""
        self.member_ids = np.zeros(0, dtype=np.int64)

    def remembered(self, ids: np.ndarray) -> np.ndarray:
        """Which of the track ids (P,) belong to the remembered group, bool (P,)."""
        return np.isin(ids, self.member_ids)

    def remember(self, positions: np.ndarray, ids: np.ndarray, members: np.ndarray | None) -> None:
        """Keep the ids of the rows of ``positions`` (P, 2) that are ``members`` (n, 2) (None: keep the memory)."""
        if members is not None and len(positions):
            rows = (positions[:, None, :] == members[None, :, :]).all(axis=-1).any(axis=1)
            self.member_ids = ids[rows]

    def forget_walkers(self, ids: np.ndarray, velocities: np.ndarray) -> None:
        """Forget remembered ids (P,) tracked faster than ``thresholds.group_max_speed`` (velocities (P, 2) [m/s]).

        A walker slowed down beside the group when it was remembered walks on; without this it would stay
        linked to the group while it passes slowly within ``group_keep_distance``.
        """
        speed = np.hypot(*np.asarray(velocities, dtype=np.float64).reshape(-1, 2).T)
        fast = ids[speed > self.thresholds.group_max_speed]
        self.member_ids = self.member_ids[~np.isin(self.member_ids, fast)]

    def tracks(self, obs: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """This step's positions (P, 2), velocities (P, 2), ids (P,) and remembered mask (P,), walkers forgotten."""
        positions, velocities = tracked_people(obs)
        ids = tracked_ids(obs)
        self.forget_walkers(ids, velocities)
        return positions, velocities, ids, self.remembered(ids)

    def perceive(self, obs: Mapping[str, np.ndarray]) -> tuple[Context | None, np.ndarray | None, float]:
        """:func:`perceived_group` of this step's tracks; a group with a context is remembered."""
        positions, velocities, ids, remembered = self.tracks(obs)
        group, members, confidence = perceived_group(positions, self.thresholds, self.formation, velocities,
                                                     remembered)
        if group is not None:
            self.remember(positions, ids, members)
        return group, members, confidence


class Perception:
    """The perception stage: keeps the episode's state (odometry, context belief, tracked objects).

    Args:
        config: The agent's configuration (``thresholds``, ``perception``, ``zones``, ``object_tracker``).
        sensors: The robot's sensor geometry and control period.
        context_source: "perceived" (CNN + SVM) or "oracle" (ground-truth labels from the step's ``info``).
        context_classifier: The visual classifier (needed when perceived).
        formation_classifier: The formation SVM.
    """

    def __init__(self, config: UsanConfig, sensors: SensorSpec, context_source: str,
                 context_classifier: VisualClassifier | None, formation_classifier: FormationClassifier) -> None:
        if context_source not in CONTEXT_SOURCES:
            raise ValueError(f"context_source must be 'perceived' or 'oracle', got {context_source!r}")
        if context_classifier is None and context_source == "perceived":
            raise ValueError("the perceived context needs a context classifier")
        self.config = config
        self.sensors = sensors
        self.context_source = context_source
        self.context_classifier = context_classifier
        self.formation = formation_classifier
        self.objects = ObjectTracker(sensors, config.object_tracker)
        self.groups = GroupMemory(config.thresholds, formation_classifier)
        self.reset()

    def reset(self) -> None:
        """Forget the episode: odometry, context belief, tracked objects, step counter."""
        if self.context_classifier is not None:
            self.context_classifier.reset()
        self.objects.reset()
        self.groups.reset()
        self._step = 0
        self._odom = np.zeros(3)
        self._visual = (Context.OTHER, 0.0, np.full(4, 0.25))
        self._doorway_gap = np.inf  # the least doorway gap since the last CNN frame [m]

    def perceive(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> Percept:
        """One step's percept (``info`` is read by the oracle only)."""
        velocity = np.asarray(obs["velocity"], dtype=np.float64)
        if self._step > 0:  # the velocity observed now is what moved the robot since the last decision
            self._odom = integrate_odometry(self._odom, float(velocity[0]), float(velocity[1]), self.sensors.dt)
        visual, confidence, probs = self._visual_context(obs, info)
        people, velocities = tracked_people(obs)
        group, members, group_confidence = self._group_context(obs, info)
        o_space = None
        if group is Context.O_FORMATION and members is not None:
            o_space = PerceivedGroup(*group_circle(members))
        scan = np.asarray(obs["scan"], dtype=np.float64)
        self._step += 1
        return Percept(
            scan_points=scan_to_points(scan, self.sensors.scan_fov, self.sensors.scan_range),
            goal=goal_point(obs["goal"]), people=people, velocities=velocities, visual_context=visual,
            visual_confidence=confidence, probs=probs, group_context=group, group_members=members,
            group_confidence=group_confidence, o_space=o_space, zones=self._zones(obs, people), odom=self._odom,
        )

    def _visual_context(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]
                        ) -> tuple[Context, float, np.ndarray]:
        """The visual context, its confidence and the class probabilities (the CNN's, held between runs)."""
        if self.context_source == "oracle":
            ctx = Context(info.get("visual_context", Context.OTHER.value))
            return ctx, 1.0, np.eye(len(VISUAL_CONTEXTS))[VISUAL_CONTEXTS.index(ctx)]
        if "scan" in obs:
            gap = float(doorway_gap(np.asarray(obs["scan"]), self.sensors.scan_fov)[0])
            self._doorway_gap = min(self._doorway_gap, gap)
        if self._step % self.config.perception.cnn_every == 0 and "image" in obs:
            gap = self._doorway_gap if np.isfinite(self._doorway_gap) else None  # None: no scan seen
            ctx, probs = self.context_classifier.predict(np.asarray(obs["image"]), doorway_gap=gap)
            self._visual = (ctx, float(np.max(probs)), np.asarray(probs, dtype=np.float64))
            self._doorway_gap = np.inf
        return self._visual

    def _group_context(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]
                       ) -> tuple[Context | None, np.ndarray | None, float]:
        """The largest sensed group's context (queue / o_formation), its members and the SVM's confidence."""
        if self.context_source != "oracle":
            return self.groups.perceive(obs)
        positions, velocities, ids, remembered = self.groups.tracks(obs)
        members = largest_group(positions, self.config.thresholds, velocities, remembered)
        if members is None:
            return None, None, 0.0
        truth = info.get("context")
        group = Context(truth) if truth in ("queue", "o_formation") else None
        if group is not None:
            self.groups.remember(positions, ids, members)
        return group, members, 1.0

    def _zones(self, obs: Mapping[str, np.ndarray], people: np.ndarray) -> tuple[PerceivedZone, ...]:
        """Localize and track the objects, then the zones of the attended ones (none without detections)."""
        if "detections" not in obs or "scan" not in obs:
            return ()
        objects = self.objects.update_from_observation(obs)
        if not objects:
            return ()
        return attended_zones(np.array([obj.point for obj in objects]), people, self.config.zones)
