"""Perception measured on drives through the envs: the visual context (CNN and context filter), object localization.

Both drive real envs (the ground truth only steers or scores, never feeds the agent) and compare what
the agent's perception reports with the simulator's truth: :func:`measure_drive_context` (frame accuracy
raw and filtered, label changes per minute, ``usan-gym eval-context --drive``) and
:func:`measure_localization`. :func:`drive_episode` also records the drive-frame dataset
(:mod:`usan_gym.datasets.drive_frames`). Deterministic per seed; nothing here prints (the CLI does).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import usan_gym  # noqa: F401 - registers the envs
from usan_gym import agents
from usan_gym.agent import Agent, SensorSpec
from usan_gym.agents.context_cnn import (
    CLASS_NAMES,
    ContextClassifier,
    default_model_path,
    load_checkpoint,
    predict_probabilities,
)
from usan_gym.agents.context_filter import ContextFilter, doorway_gap, filter_sequences
from usan_gym.agents.localization import ObjectTracker, localize_objects
from usan_gym.agents.selector import load_selector_config
from usan_gym.agents.usan_agent import build_context_filter
from usan_gym.agents.usan_config import UsanConfig
from usan_gym.experiments.runner import make_agent, usan_agent
from usan_gym.experiments.stats import bootstrap_ratio_interval
from usan_gym.geometry import point_segment_distance, polygon_edges, world_to_frame
from usan_gym.seeds import check_not_evaluation
from usan_gym.views import content_table, frame_shares, shows_region

#: The agents that drive perception measurements and drive-frame datasets.
DRIVERS: tuple[str, ...] = ("goal_seeker", "dwa", "usan")
#: Envs of the drive measurement (the issue's targets: each room context and the tour).
DRIVE_EVAL_ENVS: tuple[str, ...] = ("usan/ArtGallery-v0", "usan/VendingMachine-v0", "usan/Hallway-v0", "usan/Other-v0",
                                    "usan/MultiContext-v0")
#: First development seed of the drive measurement (500000..: never used for tuning or training).
DRIVE_EVAL_SEED = 500_000


def make_driver(driver: str, env: gym.Env, seed: int, config: UsanConfig | None = None) -> Agent:
    """The agent that drives a perception measurement or a drive-frame dataset (one of :data:`DRIVERS`).

    ``goal_seeker``: :class:`usan_gym.agents.reference.GoalSeekingAgent` (blind, fast); ``dwa`` and
    ``usan``: :func:`usan_gym.experiments.runner.make_agent`'s (DWA going for USAN's join goal, the USAN
    agent with the shipped CNN and the context filter of ``configs/agents/usan.yaml``). With ``config``
    the USAN agent runs that configuration instead: a candidate filter is measured on the drives it makes
    itself, not on the shipped filter's.
    """
    if driver not in DRIVERS:
        raise ValueError(f"unknown driver {driver!r}; known: {list(DRIVERS)}")
    if driver == "goal_seeker":
        return agents.GoalSeekingAgent(env.unwrapped.limits)
    if driver == "usan" and config is not None:
        return usan_agent(env, seed, config=config)
    return make_agent(driver, env, seed)


class DriveEpisode(NamedTuple):
    """One drive's frames and what the simulator and the laser say of each (F frames)."""

    images: np.ndarray
    """Camera frames (F, S, S, 3) uint8."""
    labels: np.ndarray
    """True visual contexts (F,), index into :data:`CLASS_NAMES`."""
    poses: np.ndarray
    """Robot poses (F, 3) [m, m, rad]."""
    shares: np.ndarray
    """Pixel shares of artworks, vending machines and room furniture (F, 3)."""
    gaps: np.ndarray
    """Doorway gaps (F,) [m]: the least over the control steps since the previous frame, this one's included."""


def drive_episode(env: gym.Env, agent: Agent, seed: int, frame_every: int, max_steps: int) -> DriveEpisode:
    """One episode's frames, true contexts, poses, content shares and doorway gaps (:class:`DriveEpisode`).

    A frame is taken at steps 0, ``frame_every``, ... (before the step's action; the USAN agent runs its
    CNN on the same steps when ``frame_every`` is its ``cnn_every``), up to ``max_steps`` steps or the
    episode's end. The label is ``info["visual_context"]`` (index into :data:`CLASS_NAMES`). The content
    shares are the pixel shares of artworks, vending machines and room furniture on the frame's
    segmentation buffer (:func:`usan_gym.views.frame_shares`): what the view shows of its
    region, which the label alone does not say. The doorway gap (:func:`usan_gym.agents.context_filter.doorway_gap`
    of the ``scan`` observation) is what the agent's context filter sees at the same frames.
    """
    obs, info = env.reset(seed=seed)
    agent.reset()
    base = env.unwrapped
    content = content_table(base.layout, base.world)
    fov = SensorSpec.from_scenario(base.scenario).scan_fov
    images, labels, poses, shares, gaps = [], [], [], [], []
    least_gap = np.inf
    start = True
    for step in range(max_steps):
        least_gap = min(least_gap, float(doorway_gap(obs["scan"], fov)[0]))
        if step % frame_every == 0:
            images.append(np.asarray(obs["image"], dtype=np.uint8))
            labels.append(CLASS_NAMES.index(info["visual_context"]))
            poses.append(np.asarray(base.state.robot_pose, dtype=np.float32))
            seg = base.camera_segmentation
            if seg is None:  # the env observes no detections: render the same view's buffer
                seg = base.world.camera_image(base.state.robot_pose, segmentation=True)[1]
            shares.append(frame_shares(seg, content))
            gaps.append(least_gap)
            least_gap = np.inf
        agent.observe_info(info)
        action, _ = agent.predict(obs, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return DriveEpisode(np.stack(images), np.asarray(labels, dtype=np.int64), np.stack(poses), np.stack(shares),
                        np.asarray(gaps, dtype=np.float64))


def changes_per_minute(labels: np.ndarray, starts: np.ndarray, frame_period: float) -> float:
    """Label changes per minute of a sequence cut into episodes at ``starts`` (changes across a cut do not count)."""
    y = np.asarray(labels)
    if len(y) < 2:
        return 0.0
    change = y[1:] != y[:-1]
    change[np.asarray(starts, dtype=np.int64)[(starts > 0) & (starts < len(y))] - 1] = False
    return float(np.count_nonzero(change) / (len(y) * frame_period / 60.0))


def dwell_time(labels: np.ndarray, starts: np.ndarray, frame_period: float) -> float:
    """Mean time [s] the true context stays the same: frames x period / runs (a run ends at a change or a cut)."""
    y = np.asarray(labels)
    cuts = np.zeros(len(y), dtype=bool)
    cuts[np.asarray(starts, dtype=np.int64)[np.asarray(starts) < len(y)]] = True
    cuts[0] = True
    cuts[1:] |= y[1:] != y[:-1]
    return float(len(y) * frame_period / max(int(cuts.sum()), 1))


def accuracy_interval(right: np.ndarray, starts: np.ndarray, resamples: int = 2000) -> list[float]:
    """95 % interval [low, high] of the frame accuracy of drives cut into episodes at ``starts``.

    The episodes are resampled (:func:`~usan_gym.experiments.stats.bootstrap_ratio_interval`): a drive's
    frames are correlated, so the frames alone would give an interval far too narrow. Seeded (generator 0),
    so the same drives give the same interval.
    """
    right = np.asarray(right, dtype=np.float64)
    starts = np.asarray(starts, dtype=np.int64)
    episode = np.searchsorted(starts, np.arange(len(right)), side="right") - 1
    ci = bootstrap_ratio_interval(np.bincount(episode, weights=right, minlength=len(starts)),
                                  np.bincount(episode, minlength=len(starts)), np.random.default_rng(0), resamples)
    return [ci.low, ci.high]


def _view_scores(pred: np.ndarray, filtered: np.ndarray, truth: np.ndarray, shows: np.ndarray) -> dict[str, Any]:
    """Frames and accuracy raw / filtered of the frames that show their region and of the bare ones."""
    out = {}
    for name, rows in (("shows_region", shows), ("bare", ~shows)):
        right = (pred[rows] == truth[rows], filtered[rows] == truth[rows])
        out[name] = {"frames": int(rows.sum()), "raw": float(right[0].mean()) if rows.any() else None,
                     "filtered": float(right[1].mean()) if rows.any() else None}
    return out


def _scores(pred: np.ndarray, filtered: np.ndarray, truth: np.ndarray, starts: np.ndarray,
            frame_period: float, shows: np.ndarray) -> dict[str, Any]:
    """Frame accuracy raw / filtered, per class and per view, and label changes per minute of one set of drives.

    ``shows`` (N,) marks the frames that show their region (:func:`usan_gym.views.shows_region`).
    """
    per_class = {CLASS_NAMES[c]: {"frames": int(np.sum(truth == c)), "raw": float(np.mean(pred[truth == c] == c)),
                                  "filtered": float(np.mean(filtered[truth == c] == c))} for c in np.unique(truth)}
    return {
        "frames": int(len(truth)), "accuracy_raw": float(np.mean(pred == truth)),
        "accuracy_filtered": float(np.mean(filtered == truth)),
        "accuracy_filtered_ci95": accuracy_interval(filtered == truth, starts), "per_class": per_class,
        "per_view": _view_scores(pred, filtered, truth, shows),
        "changes_per_min": {"raw": changes_per_minute(pred, starts, frame_period),
                            "filtered": changes_per_minute(filtered, starts, frame_period),
                            "truth": changes_per_minute(truth, starts, frame_period)},
        "dwell_time_truth_s": dwell_time(truth, starts, frame_period),
    }


def cnn_filter_ms(classifier: ContextClassifier, image: np.ndarray, runs: int = 50,
                  doorway_gap: float | None = None) -> float:
    """Median wall time [ms] of one :meth:`ContextClassifier.predict` (CNN + filter) on one frame, one CPU thread.

    The agent's whole per-frame cost: the image to a tensor, the CNN at batch 1, the filter's update
    (with the frame's doorway gap [m] when its transitions follow doorways).
    """
    # lazy: torch takes about a second to import; only timing the network needs it
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for _ in range(5):  # warm-up (the first calls allocate)
            classifier.predict(image, doorway_gap)
        times = []
        for _ in range(runs):
            t0 = time.perf_counter()
            classifier.predict(image, doorway_gap)
            times.append(time.perf_counter() - t0)
    finally:
        torch.set_num_threads(threads)
        classifier.reset()
    return 1000.0 * float(np.median(times))


def measure_drive_context(env_ids: Sequence[str] = DRIVE_EVAL_ENVS, drivers: Sequence[str] = ("goal_seeker", "dwa"),
                          episodes: int = 3, seed: int = DRIVE_EVAL_SEED, max_steps: int = 1500,
                          model_path: str | Path | None = None, config: UsanConfig | None = None,
                          progress: bool = False) -> dict[str, Any]:
    """The visual context on drives, raw CNN and after the context filter, against ``info["visual_context"]``.

    Each driver drives ``episodes`` episodes of every env on the development seeds ``seed + k`` (the
    default 500000.. are kept for this measurement: nothing is tuned on them); a frame is taken every
    ``perception.cnn_every`` steps, as the agent's CNN runs. The frames are classified in one batch and
    their observations (label, and confidence bin when ``context_filter.confidence_edges`` is set) replayed
    through the agent's :class:`~usan_gym.agents.context_filter.ContextFilter` (``config.context_filter``,
    restarted per episode; its hazards from each frame's doorway gap when ``context_filter.doorway`` is
    set): the same observations and beliefs the agent has on those frames. Label changes
    per minute count within episodes only.

    Returns:
        {"seeds": [first, last], "drivers", "episodes", "frame_period_s", "filter": {...}, "model",
        "per_env": {env: {"frames", "accuracy_raw", "accuracy_filtered", "per_class": {class: {"frames",
        "raw", "filtered"}}, "per_view": {"shows_region" | "bare": {"frames", "raw", "filtered"}},
        "changes_per_min": {"raw", "filtered", "truth"}, "dwell_time_truth_s"}},
        "all": the same over every env, "cnn_filter_ms": median per frame (one thread)}.
    """
    config = config or load_selector_config()
    check_not_evaluation(range(seed, seed + episodes), "the drive measurement of the context filter")
    model, _ = load_checkpoint(default_model_path() if model_path is None else model_path)
    every = config.perception.cnn_every
    result: dict[str, Any] = {"per_env": {}}
    collected: list[tuple[np.ndarray, ...]] = []
    bar = tqdm(total=len(env_ids) * len(drivers) * episodes, desc="drive context", unit="episode",
               disable=not progress)
    for env_id in env_ids:
        env = gym.make(env_id)
        try:
            period = every * env.unwrapped.dt
            frames, truth, starts, shows, gaps = [], [], [], [], []
            for driver in drivers:
                for k in range(episodes):
                    agent = make_driver(driver, env, seed + k, config)
                    drive = drive_episode(env, agent, seed + k, every, max_steps)
                    starts.append(sum(len(f) for f in frames))
                    frames.append(drive.images)
                    truth.append(drive.labels)
                    shows.append(shows_region(drive.labels, drive.shares))
                    gaps.append(drive.gaps)
                    bar.update(1)
        finally:
            env.close()
        y, st = np.concatenate(truth), np.asarray(starts)
        probs = predict_probabilities(model, np.concatenate(frames))
        pred = probs.argmax(axis=1)
        cf = build_context_filter(config, period / every)
        filtered = filter_sequences(cf.observations(pred, probs.max(axis=1)), cf.likelihood,
                                    cf.hazards(np.concatenate(gaps), st), st).argmax(axis=1)
        view = np.concatenate(shows)
        result["per_env"][env_id] = _scores(pred, filtered, y, st, period, view)
        collected.append((pred, filtered, y, st, view))
    bar.close()
    offsets = np.cumsum([0] + [len(c[2]) for c in collected[:-1]])
    result["all"] = _scores(*(np.concatenate([c[i] for c in collected]) for i in range(3)),
                            np.concatenate([c[3] + o for c, o in zip(collected, offsets, strict=True)]), period,
                            np.concatenate([c[4] for c in collected]))
    clf = ContextClassifier(model, build_context_filter(config, period / every))
    result["cnn_filter_ms"] = cnn_filter_ms(clf, np.concatenate(frames)[0], doorway_gap=float(gaps[0][0]))
    result.update({"seeds": [int(seed), int(seed + episodes - 1)], "drivers": list(drivers), "episodes": int(episodes),
                   "frame_period_s": period, "model": str(model_path or default_model_path()),
                   "filter": filter_summary(config, cf)})
    return result


def filter_summary(config: UsanConfig, context_filter: ContextFilter) -> dict[str, Any]:
    """The context filter's parameters (``config.context_filter``) and per-frame hazards, JSON-ready."""
    cf = config.context_filter
    return {"dwell_time": cf.dwell_time, "floor": cf.floor, "evidence_weight": cf.evidence_weight,
            "hazard_per_frame": context_filter.h,
            "doorway": None if cf.doorway is None else cf.doorway.model_dump(),
            "doorway_hazard_per_frame": context_filter.door_h, "confidence_edges": list(cf.confidence_edges),
            "confusion": [list(r) for r in cf.confusion]}


def episode_index(episodes: Sequence[Mapping[str, Any]], frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame its episode index and env name, and each episode's first frame, from a drive-frames manifest.

    Raises:
        ValueError: When the episodes' frame counts do not add up to the set's size.
    """
    lengths = np.array([int(e["frames"]) for e in episodes], dtype=np.int64)
    if lengths.sum() != frames or len(lengths) == 0:
        raise ValueError(f"the manifest's episodes hold {int(lengths.sum())} frames, the set {frames}: "
                         "this needs a drive-frames set (usan-gym dataset drive-frames)")
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    return (np.repeat(np.arange(len(lengths)), lengths), np.repeat([str(e["env"]) for e in episodes], lengths),
            starts)


def replay_context_filter(probs: np.ndarray, truth: np.ndarray, episodes: Sequence[Mapping[str, Any]],
                          frame_period: float, shares: np.ndarray, gaps: np.ndarray | None = None,
                          config: UsanConfig | None = None) -> dict[str, Any]:
    """A configuration's context filter replayed on recorded drive frames, scored as the drive measurement is.

    The frames' CNN outputs are filtered episode by episode as the agent filters them (the same observations
    and, with a doorway model, hazards from each frame's recorded doorway gap) and scored per env, per driver
    and over all (:func:`measure_drive_context`'s fields). The drives are the recorded ones, which the
    filter did not steer: for a candidate filter an open-loop check in seconds on held-out data seeds,
    before the closed-loop drive measurement.

    Args:
        probs: CNN probabilities (N, K) of the frames.
        truth: True visual contexts (N,), index into :data:`CLASS_NAMES`.
        episodes: The set's manifest episodes in frame order ({"driver", "env", "frames", ...}).
        frame_period: Time between two frames [s] (``frame_every`` control steps).
        shares: Content shares (N, 3) (drive frames version 3 on), which tell the bare views apart.
        gaps: Doorway gaps (N,) [m] (drive frames version 4 on); needed by a filter with a doorway model.
        config: The agent's configuration (default: the shipped ``usan.yaml``).

    Raises:
        ValueError: When the episodes do not add up to the frames, or the filter needs gaps the set lacks.
    """
    config = config or load_selector_config()
    episode, env, starts = episode_index(episodes, len(truth))
    driver = np.array([str(e["driver"]) for e in episodes])[episode]
    cf = build_context_filter(config, frame_period / config.perception.cnn_every)
    if cf.doorway is not None and gaps is None:
        raise ValueError("the filter's transitions follow doorways and this set stores no doorway gaps "
                         "(drive frames before version 4): record it again or use a filter without `doorway`")
    pred = probs.argmax(axis=1)
    filtered = filter_sequences(cf.observations(pred, probs.max(axis=1)), cf.likelihood, cf.hazards(gaps, starts),
                                starts).argmax(axis=1)
    shows = shows_region(truth, shares)

    def scores(rows: np.ndarray) -> dict[str, Any]:
        """The scores of the frames ``rows`` (whole episodes), their episodes' starts renumbered."""
        picked = np.flatnonzero(rows)
        kept = np.searchsorted(picked, starts[np.isin(starts, picked)])
        return _scores(pred[rows], filtered[rows], truth[rows], kept, frame_period, shows[rows])

    return {"per_env": {e: scores(env == e) for e in dict.fromkeys(env.tolist())},
            "per_driver": {d: scores(driver == d) for d in dict.fromkeys(driver.tolist())},
            "all": scores(np.ones(len(truth), dtype=bool)), "frames": int(len(truth)), "episodes": len(episodes),
            "frame_period_s": frame_period, "filter": filter_summary(config, cf)}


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
