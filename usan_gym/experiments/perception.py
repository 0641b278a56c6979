"""Perception measured on drives through the envs: label flicker of the context CNN, object localization.

Both drive real envs with simple controllers (the ground truth only steers, never feeds the agent)
and compare what the agent's perception reports with the simulator's truth. Deterministic per seed;
nothing here prints (the CLI does).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import usan_gym  # noqa: F401 - registers the envs
from usan_gym.agents.context_cnn import (
    CLASS_NAMES,
    ContextClassifier,
    LabelHold,
    flicker_per_minute,
    rolling_mean,
)
from usan_gym.agents.localization import ObjectTracker, localize_objects
from usan_gym.geometry import point_segment_distance, polygon_edges, world_to_frame


def goal_seeking_action(obs: dict[str, np.ndarray], limits: Any) -> np.ndarray:
    """A simple controller towards the ``goal`` observation: omega = 1.5 * bearing, v = 0.5 max(0, cos b).

    Returns the normalized action (2,) (see :meth:`usan_gym.types.RobotLimits.normalize`).
    """
    _, bearing = float(obs["goal"][0]), float(obs["goal"][1])
    omega = float(np.clip(1.5 * bearing, -limits.omega_max, limits.omega_max))
    v = 0.5 * max(0.0, float(np.cos(bearing)))
    return limits.normalize(v, omega)


def _held_labels(leaders: np.ndarray, hold: int) -> np.ndarray:
    """One episode's leading classes through a fresh :class:`usan_gym.agents.context_cnn.LabelHold`."""
    label_hold = LabelHold(hold)
    return np.array([label_hold.update(int(k)) for k in leaders], dtype=np.int64)


def measure_flicker(steps: int = 1000, seed: int = 0, windows: tuple[int, ...] = (5,),
                    model_path: str | Path | None = None, progress: bool = False,
                    hold: int = 3) -> dict[str, Any]:
    """Drive the MultiContext tour with :func:`goal_seeking_action` and classify every frame.

    Episodes that end (collision, success) are followed by a reset with the next seed until ``steps``
    frames are classified. Flicker = label changes per minute (:func:`flicker_per_minute`), raw and with
    the rolling mean over each of ``windows`` frames (restarted per episode, as
    ``ContextClassifier.reset()`` does), and each of those with the label held for ``hold`` frames
    (:class:`usan_gym.agents.context_cnn.LabelHold`); accuracy against ``info["visual_context"]``.

    Returns:
        {"steps", "seconds", "seed", "episodes", "flicker_raw_per_min", "flicker_truth_per_min",
        "accuracy_raw", "recall_raw": {class: share of its frames labelled right} (classes the drive
        visits), "smoothed": {window: {"flicker_per_min", "accuracy", "held_flicker_per_min", "held_accuracy"}}}.
    """
    clf = ContextClassifier.pretrained(window=1, path=model_path)
    env = gym.make("usan/MultiContext-v0")
    probs, truth, episode_starts = [], [], []
    try:
        obs, info = env.reset(seed=seed)
        for _ in tqdm(range(steps), desc="flicker", unit="step", disable=not progress):
            probs.append(clf.probabilities(obs["image"]))
            truth.append(CLASS_NAMES.index(info["visual_context"]))
            obs, _, terminated, truncated, info = env.step(goal_seeking_action(obs, env.unwrapped.limits))
            if terminated or truncated:
                episode_starts.append(len(probs))
                obs, info = env.reset(seed=seed + len(episode_starts))
        dt = env.unwrapped.dt
    finally:
        env.close()
    p, y = np.asarray(probs), np.asarray(truth)
    raw = p.argmax(axis=1)
    bounds = [0, *episode_starts, len(p)]
    smoothed = {}
    episodes = [(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]
    for w in windows:
        lab = np.concatenate([rolling_mean(p[a:b], w) for a, b in episodes]).argmax(axis=1)
        held = np.concatenate([_held_labels(lab[a:b], hold) for a, b in episodes])
        smoothed[str(w)] = {"flicker_per_min": flicker_per_minute(lab, dt), "accuracy": float(np.mean(lab == y)),
                            "held_flicker_per_min": flicker_per_minute(held, dt),
                            "held_accuracy": float(np.mean(held == y))}
    return {
        "steps": int(len(p)), "seconds": float(len(p) * dt), "seed": int(seed), "episodes": len(episode_starts) + 1,
        "flicker_raw_per_min": flicker_per_minute(raw, dt), "flicker_truth_per_min": flicker_per_minute(y, dt),
        "accuracy_raw": float(np.mean(raw == y)), "smoothed": smoothed,
        "recall_raw": {CLASS_NAMES[c]: float(np.mean(raw[y == c] == c)) for c in np.unique(y)},
    }


def _box_targets(layout: Any, pose: np.ndarray) -> dict[str, tuple[np.ndarray, list[np.ndarray]]]:
    """Per class: robot-frame centres (B, 2) and footprints [(4, 2)] of the artworks / vending machines."""
    out: dict[str, tuple[np.ndarray, list[np.ndarray]]] = {}
    for kind in ("artwork", "vending_machine"):
        boxes = [b for b in layout.boxes if b.kind == kind]
        centres = np.array([b.center[:2] for b in boxes], dtype=np.float64).reshape(-1, 2)
        out[kind] = (world_to_frame(centres, pose), [world_to_frame(b.footprint(), pose) for b in boxes])
    return out


def _errors(points: np.ndarray, centres: np.ndarray, footprints: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point (N, 2) to the nearest box centre and to the nearest box outline [m]."""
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
    result: dict[str, Any] = {}
    for env_id in env_ids:
        env = gym.make(env_id, observe=["scan", "detections", "detections_mask", "velocity", "people", "people_mask"])
        errors: dict[str, list[np.ndarray]] = {"centre": [], "outline": [], "tracker": []}
        try:
            for ep in range(episodes):
                _localization_episode(env, seed + ep, steps, errors)
        finally:
            env.close()
        ce, oe = np.concatenate(errors["centre"]), np.concatenate(errors["outline"])
        te = np.concatenate(errors["tracker"]) if errors["tracker"] else np.zeros(0)
        result[env_id] = {
            "detections": int(len(ce)),
            "median_error_centre": float(np.median(ce)) if len(ce) else float("nan"),
            "median_error_outline": float(np.median(oe)) if len(oe) else float("nan"),
            "p90_error_centre": float(np.quantile(ce, 0.9)) if len(ce) else float("nan"),
            "tracker_median_error_centre": float(np.median(te)) if len(te) else float("nan"),
            "tracker_objects": len(errors["tracker"]),
        }
    return result


def _localization_episode(env: Any, seed: int, steps: int, errors: dict[str, list[np.ndarray]]) -> None:
    """One episode of :func:`measure_localization`: append its errors [m] to ``errors``.

    ``errors["centre"]`` / ``["outline"]`` get one array per step and class (every detection's distance to
    the nearest box centre / outline of its class), ``errors["tracker"]`` one array per tracked object at
    the end.
    """
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    target = np.asarray(base.layout.boxes[base.layout.activity_zones[0].box].center[:2])
    tracker = ObjectTracker()
    for _ in range(steps):
        pose = base.state.robot_pose
        people = obs["people"][obs["people_mask"].astype(bool), :2]
        objects = localize_objects(obs["detections"], obs["detections_mask"], obs["scan"], people=people)
        tracker.update(obs["velocity"], objects)
        for kind, (centres, feet) in _box_targets(base.layout, pose).items():
            pts = np.array([o[1] for o in objects if o[0] == kind]).reshape(-1, 2)
            c, o = _errors(pts, centres, feet)
            errors["centre"].append(c)
            errors["outline"].append(o)
        obs, _, terminated, truncated, _ = env.step(_steer(world_to_frame(target, pose), base))
        if terminated or truncated:
            break
    truth = _box_targets(base.layout, base.state.robot_pose)
    for est in tracker.objects_in_robot_frame():
        centres, feet = truth[est.class_name]
        errors["tracker"].append(_errors(est.point[None], centres, feet)[0])


def _steer(local_target: np.ndarray, base: Any) -> np.ndarray:
    """Normalized action: turn towards a robot-frame target, creep forward once facing it, stop 1.5 m short."""
    bearing = float(np.arctan2(local_target[1], local_target[0]))
    distance = float(np.hypot(*local_target))
    omega = float(np.clip(2.0 * bearing, -1.0, 1.0))
    v = 0.3 if abs(bearing) < 0.3 and distance > 1.5 else 0.0
    return base.limits.normalize(v, omega * 1.5).astype(np.float32)
