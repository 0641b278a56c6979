"""Training data for the formation SVM, and accuracy checks of the laser-side perception.

Samples come from the simulator's own behaviours (DESIGN section 6): an O-formation
(``usan_gym.envs.layouts.o_formation``) or a queue at a vending machine
(``usan_gym.envs.layouts.queue_at_machine``) is laid out, the :class:`usan_gym.envs.people.Crowd`
lets it stand (sway, queue members settle) for a few control steps, and the
:class:`usan_gym.envs.tracking.PeopleTracker` observes it (noise, misses, field of view) from a robot
at a random pose. A sample is the (n, 2) array of tracked positions in the robot frame [m].

:func:`measure_localization` runs real envs and compares :func:`usan_gym.agents.localization.localize_objects`
with the ground-truth artwork / vending-machine boxes. Everything is deterministic per seed; this
module never prints (the CLI does).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

#: Version of the sample generator; stored in trained models (bump when samples change).
GENERATOR_VERSION: str = "1"

#: Sampling ranges of the generator (people, metres, degrees).
MEMBERS: tuple[int, int] = (3, 8)
O_RADIUS: tuple[float, float] = (0.7, 1.8)
O_OPENING_DEG: tuple[float, float] = (40.0, 140.0)
QUEUE_SPACING: tuple[float, float] = (0.6, 1.4)
QUEUE_TILT: tuple[float, float] = (-0.6, 0.6)
ROBOT_DISTANCE: tuple[float, float] = (1.5, 7.0)
STAND_STEPS: tuple[int, int] = (1, 20)
#: Closest allowed centre distance of two O-formation members (shoulders touch) [m].
MIN_MEMBER_GAP: float = 0.55
#: Tracked people a sample needs (a group is at least 3 people, DESIGN section 7).
MIN_TRACKED: int = 3
#: Control period [s].
DT: float = 0.1


@dataclass
class FormationData:
    """Formation samples.

    Attributes:
        samples: One (n_i, 2) float array of tracked positions per sample, robot frame [m].
        labels: (N,) class names ("queue" / "o_formation").
        members: (N,) people in the laid-out formation (tracked ones may be fewer).
        seed: Generator seed.
    """

    samples: list[np.ndarray]
    labels: np.ndarray
    members: np.ndarray
    seed: int
    version: str = field(default=GENERATOR_VERSION)

    def __len__(self) -> int:
        return len(self.samples)

    def subset(self, index: np.ndarray) -> FormationData:
        """The samples at ``index`` (int array)."""
        idx = np.asarray(index, dtype=np.int64)
        return FormationData([self.samples[i] for i in idx], self.labels[idx], self.members[idx], self.seed)


# ------------------------------------------------------------------------------------ layouts


def _builder(rng: np.random.Generator) -> Any:
    from usan_gym.envs.layouts import _Builder
    from usan_gym.scenario import AppearanceConfig

    return _Builder(rng, AppearanceConfig())


def _layout(builder: Any) -> Any:
    """Wrap the builder's people into a Layout (robot start and waypoint are unused placeholders)."""
    return builder.build(np.array([-12.0, -12.0, 12.0, 12.0]), np.zeros(3), np.zeros((1, 2)))


def _o_formation_layout(rng: np.random.Generator, members: int) -> Any:
    """An O-formation of ``members`` people; the radius grows until neighbours are MIN_MEMBER_GAP apart."""
    from usan_gym.envs.layouts import o_formation

    radius = rng.uniform(*O_RADIUS)
    opening, direction = rng.uniform(*O_OPENING_DEG), rng.uniform(-np.pi, np.pi)
    centre = rng.uniform(-2.0, 2.0, 2)
    while True:
        b = _builder(rng)
        o_formation(b, centre, members, radius, opening, direction)
        pos = np.array([p.position for p in b.people])
        gaps = np.linalg.norm(pos - np.roll(pos, -1, axis=0), axis=1)[:-1]
        if gaps.min() >= MIN_MEMBER_GAP:
            return _layout(b)
        radius *= 1.1


def _queue_layout(rng: np.random.Generator, members: int) -> Any:
    """A queue of ``members`` people at a vending machine facing a random direction."""
    from usan_gym.envs.layouts import queue_at_machine

    b = _builder(rng)
    facing = rng.uniform(-np.pi, np.pi)
    wall = rng.uniform(-2.0, 2.0, 2) - 0.5 * np.array([np.cos(facing), np.sin(facing)])
    # vending_machine(x, y_wall, facing) puts the machine in front of the point (x, y_wall).
    machine = b.vending_machine(float(wall[0]), float(wall[1]), float(facing))
    queue_at_machine(b, machine, members, rng.uniform(*QUEUE_SPACING), rng.uniform(*QUEUE_TILT))
    return _layout(b)


def _observe(layout: Any, rng: np.random.Generator, tracker: Any) -> np.ndarray | None:
    """Let the crowd stand a few steps, then track it from a random robot pose; None if < MIN_TRACKED."""
    from usan_gym.envs.people import Crowd
    from usan_gym.scenario import PeopleConfig

    crowd = Crowd(layout, PeopleConfig(), rng, DT)
    anchors = crowd.positions.copy()
    centre = anchors.mean(axis=0)
    for _ in range(int(rng.integers(STAND_STEPS[0], STAND_STEPS[1] + 1))):
        crowd.step(np.array([100.0, 100.0]), np.zeros(2))
    for _ in range(20):
        angle = rng.uniform(-np.pi, np.pi)
        robot = centre + rng.uniform(*ROBOT_DISTANCE) * np.array([np.cos(angle), np.sin(angle)])
        if np.min(np.linalg.norm(anchors - robot, axis=1)) >= 0.8:
            break
    heading = np.arctan2(*(centre - robot)[::-1]) + rng.uniform(-0.75 * np.pi, 0.75 * np.pi)
    tracker.reset(rng)
    people, mask = tracker.observe(np.array([robot[0], robot[1], heading]), crowd.positions, crowd.velocities,
                                   crowd.active, layout.wall_segments())
    points = people[mask.astype(bool), :2].astype(np.float64)
    return points if len(points) >= MIN_TRACKED else None


def formation_sample(kind: str, rng: np.random.Generator, tracker: Any | None = None) -> tuple[np.ndarray, int]:
    """One tracked formation of ``kind`` ("queue" or "o_formation").

    Draws members in [3, 8], the formation (every orientation, random spacing / radius / opening), the
    standing time and the robot pose; re-draws until at least :data:`MIN_TRACKED` people are tracked.

    Returns:
        (tracked positions (n, 2) robot frame [m], members laid out).
    """
    from usan_gym.envs.tracking import PeopleTracker
    from usan_gym.scenario import LaserConfig, TrackerConfig

    if kind not in ("queue", "o_formation"):
        raise ValueError(f"kind must be 'queue' or 'o_formation', got {kind!r}")
    tracker = tracker or PeopleTracker(TrackerConfig(), laser_fov_deg=LaserConfig().fov)
    while True:
        members = int(rng.integers(MEMBERS[0], MEMBERS[1] + 1))
        layout = _queue_layout(rng, members) if kind == "queue" else _o_formation_layout(rng, members)
        points = _observe(layout, rng, tracker)
        if points is not None:
            return points, members


def generate_formations(n_samples: int = 600, seed: int = 0, progress: bool = False) -> FormationData:
    """Balanced formation samples (``n // 2`` O-formations, the rest queues), shuffled, deterministic per seed.

    Args:
        n_samples: Number of samples, >= 4.
        seed: Seed of the one generator everything is drawn from.
        progress: Show a tqdm bar.

    Raises:
        ValueError: ``n_samples < 4``.
    """
    from usan_gym.envs.tracking import PeopleTracker
    from usan_gym.scenario import LaserConfig, TrackerConfig

    if n_samples < 4:
        raise ValueError(f"n_samples must be at least 4, got {n_samples}")
    rng = np.random.default_rng(seed)
    kinds = np.array(["o_formation"] * (n_samples // 2) + ["queue"] * (n_samples - n_samples // 2))
    kinds = kinds[rng.permutation(n_samples)]
    tracker = PeopleTracker(TrackerConfig(), laser_fov_deg=LaserConfig().fov)
    samples, members = [], []
    for kind in tqdm(kinds, desc="formations", unit="sample", disable=not progress):
        pts, m = formation_sample(str(kind), rng, tracker)
        samples.append(pts)
        members.append(m)
    return FormationData(samples, kinds, np.array(members, dtype=np.int64), seed)


def stratified_split(labels: np.ndarray, test_fraction: float = 0.2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Train / test indices of a stratified, seeded split (``sklearn.model_selection.train_test_split``)."""
    from sklearn.model_selection import train_test_split

    idx = np.arange(len(labels))
    train, test = train_test_split(idx, test_size=test_fraction, stratify=labels, random_state=seed)
    return np.sort(train), np.sort(test)


# ------------------------------------------------------------------------------------ metrics


def classification_metrics(y_true: np.ndarray, y_pred: np.ndarray, classes: Sequence[str]) -> dict[str, Any]:
    """Accuracy and per-class precision, recall, F1 and support (``sklearn.metrics``).

    Returns:
        ``{"accuracy": a, "per_class": {c: {"precision", "recall", "f1", "support"}}, "confusion": [[...]],
        "classes": [...]}`` (confusion rows = true class, columns = predicted, in ``classes`` order).
    """
    from sklearn.metrics import accuracy_score, confusion_matrix, precision_recall_fscore_support

    labels = list(classes)
    p, r, f, s = precision_recall_fscore_support(y_true, y_pred, labels=labels, zero_division=0)
    return {
        "accuracy": float(accuracy_score(y_true, y_pred)),
        "per_class": {c: {"precision": float(p[i]), "recall": float(r[i]), "f1": float(f[i]), "support": int(s[i])}
                      for i, c in enumerate(labels)},
        "confusion": confusion_matrix(y_true, y_pred, labels=labels).tolist(),
        "classes": labels,
    }


def train_formation_classifier(n_samples: int = 600, seed: int = 0, test_fraction: float = 0.2,
                               progress: bool = False) -> tuple[Any, dict[str, Any]]:
    """Generate data, split 80/20 (stratified), fit the classifier on train, measure train and test.

    Returns:
        (FormationClassifier with the metrics in its metadata, metrics dict with "train" and "test").
    """
    from usan_gym.agents.formation import CLASSES, FormationClassifier, features_of

    data = generate_formations(n_samples, seed, progress)
    train, test = stratified_split(data.labels, test_fraction, seed)
    x = features_of(data.samples)
    clf = FormationClassifier.fit(x[train], data.labels[train], seed=seed)
    metrics = {
        "train": classification_metrics(data.labels[train], clf.predict_features(x[train]), CLASSES),
        "test": classification_metrics(data.labels[test], clf.predict_features(x[test]), CLASSES),
    }
    clf.metadata.update({
        "seed": seed, "samples": n_samples, "train_samples": len(train), "test_samples": len(test),
        "generator_version": GENERATOR_VERSION, "class_counts": {c: int(np.sum(data.labels == c)) for c in CLASSES},
        "metrics": metrics,
    })
    return clf, metrics


# ------------------------------------------------------------------------------- localization


def _box_targets(layout: Any, pose: np.ndarray) -> dict[str, tuple[np.ndarray, list[np.ndarray]]]:
    """Per class: robot-frame centres (B, 2) and footprints [(4, 2)] of the artworks / vending machines."""
    from usan_gym.geometry import world_to_frame

    out: dict[str, tuple[np.ndarray, list[np.ndarray]]] = {}
    for kind in ("artwork", "vending_machine"):
        boxes = [b for b in layout.boxes if b.kind == kind]
        centres = np.array([b.center[:2] for b in boxes], dtype=np.float64).reshape(-1, 2)
        out[kind] = (world_to_frame(centres, pose), [world_to_frame(b.footprint(), pose) for b in boxes])
    return out


def _errors(points: np.ndarray, centres: np.ndarray, footprints: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point (N, 2) to the nearest box centre and to the nearest box outline [m]."""
    from usan_gym.geometry import point_segment_distance, polygon_edges

    if len(centres) == 0 or len(points) == 0:
        return np.zeros(0), np.zeros(0)
    to_centre = np.linalg.norm(points[:, None, :] - centres[None, :, :], axis=-1).min(axis=1)
    edges = np.concatenate([polygon_edges(f) for f in footprints])
    to_outline = point_segment_distance(points, edges).min(axis=1)
    return to_centre, to_outline


def measure_localization(env_ids: Sequence[str] = ("usan/ArtGallery-v0", "usan/VendingMachine-v0"),
                         episodes: int = 3, steps: int = 40, seed: int = 0) -> dict[str, Any]:
    """Median localization error of camera + laser fusion on real envs.

    Each episode the robot turns towards the attended object (the ground truth steers, only to bring it
    into view) and creeps towards it; every detection of an artwork / vending machine is localized with
    :func:`usan_gym.agents.localization.localize_objects` and compared with the nearest box of that kind
    (``env.unwrapped.layout.boxes``, moved into the robot frame): the distance to its centre and to its
    footprint outline (the laser sees the front face; a machine's centre is 0.4 m behind it). The
    :class:`~usan_gym.agents.localization.ObjectTracker` estimates at the end are scored the same way.

    Returns:
        ``{env_id: {"detections": n, "median_error_centre": m, "median_error_outline": m,
        "p90_error_centre": m, "tracker_median_error_centre": m, "tracker_objects": k}}`` [m].
    """
    import gymnasium as gym

    import usan_gym  # noqa: F401  (registers the envs)
    from usan_gym.agents.localization import ObjectTracker, localize_objects
    from usan_gym.geometry import world_to_frame

    result: dict[str, Any] = {}
    for env_id in env_ids:
        env = gym.make(env_id, observe=["scan", "detections", "detections_mask", "velocity", "people", "people_mask"])
        centre_err, outline_err, track_err, tracked = [], [], [], 0
        try:
            for ep in range(episodes):
                obs, _ = env.reset(seed=seed + ep)
                base = env.unwrapped
                target = np.asarray(base.layout.boxes[base.layout.activity_zones[0].box].center[:2])
                tracker = ObjectTracker()
                for _ in range(steps):
                    pose = base.state.robot_pose
                    people = obs["people"][obs["people_mask"].astype(bool), :2]
                    objects = localize_objects(obs["detections"], obs["detections_mask"], obs["scan"], people=people)
                    tracker.update(obs["velocity"], objects)
                    truth = _box_targets(base.layout, pose)
                    for kind, (centres, feet) in truth.items():
                        pts = np.array([o[1] for o in objects if o[0] == kind]).reshape(-1, 2)
                        c, o = _errors(pts, centres, feet)
                        centre_err.append(c)
                        outline_err.append(o)
                    obs, _, terminated, truncated, _ = env.step(_steer(world_to_frame(target, pose), base))
                    if terminated or truncated:
                        break
                truth = _box_targets(base.layout, base.state.robot_pose)
                for est in tracker.objects_in_robot_frame():
                    centres, feet = truth[est.class_name]
                    track_err.append(_errors(est.point[None], centres, feet)[0])
                    tracked += 1
        finally:
            env.close()
        ce, oe = np.concatenate(centre_err), np.concatenate(outline_err)
        te = np.concatenate(track_err) if track_err else np.zeros(0)
        result[env_id] = {
            "detections": int(len(ce)),
            "median_error_centre": float(np.median(ce)) if len(ce) else float("nan"),
            "median_error_outline": float(np.median(oe)) if len(oe) else float("nan"),
            "p90_error_centre": float(np.quantile(ce, 0.9)) if len(ce) else float("nan"),
            "tracker_median_error_centre": float(np.median(te)) if len(te) else float("nan"),
            "tracker_objects": tracked,
        }
    return result


def _steer(local_target: np.ndarray, base: Any) -> np.ndarray:
    """Normalized action: turn towards a robot-frame target, creep forward once facing it, stop 1.5 m short."""
    bearing = float(np.arctan2(local_target[1], local_target[0]))
    distance = float(np.hypot(*local_target))
    omega = float(np.clip(2.0 * bearing, -1.0, 1.0))
    v = 0.3 if abs(bearing) < 0.3 and distance > 1.5 else 0.0
    return base.limits.normalize(v, omega * 1.5).astype(np.float32)
