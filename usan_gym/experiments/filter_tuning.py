"""Choosing the context filter's confidence edges and evidence weight on drive frames (data seeds).

``usan-gym eval-context --data DRIVE_FRAMES --tune-filter`` runs :func:`tune_context_filter`: for each
candidate pair (confidence edges, evidence weight) the filter's confusion is fitted on some of the set's
episodes and the filter replayed on the others (k-fold by episode, so no frame is filtered by a
likelihood measured on its own episode), and the pair with the best filtered frame accuracy over all
frames wins among those whose MultiContext tours change label at most ``max_change_ratio`` times as often
as the truth (a filter that follows every flicker is not a belief). The dwell time and the floor are the
config's. Run it on a drive-frames set of data seeds (the shipped choice: drive frames seed 1), never on
the drive measurement's seeds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from usan_gym.agents.context_cnn import predict_probabilities
from usan_gym.agents.context_filter import ContextFilter, confidence_confusion, filter_sequences
from usan_gym.agents.usan_config import UsanConfig
from usan_gym.experiments.perception import changes_per_minute

#: Candidate confidence edges (empty: the label alone).
EDGE_CANDIDATES: tuple[tuple[float, ...], ...] = ((), (0.9,), (0.8, 0.95), (0.7, 0.95), (0.6, 0.8, 0.95),
                                                  (0.5, 0.7, 0.9, 0.99))
#: Candidate evidence weights.
WEIGHT_CANDIDATES: tuple[float, ...] = (0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 1.0)
#: The env whose episodes change context (the tour); its label changes bound the choice.
TOUR_ENV = "usan/MultiContext-v0"


def _episode_index(episodes: Sequence[Mapping[str, Any]], frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame its episode index and env name, and each episode's first frame, from a drive-frames manifest.

    Raises:
        ValueError: When the episodes' frame counts do not add up to the set's size.
    """
    lengths = np.array([int(e["frames"]) for e in episodes], dtype=np.int64)
    if lengths.sum() != frames or len(lengths) == 0:
        raise ValueError(f"the manifest's episodes hold {int(lengths.sum())} frames, the set {frames}: "
                         "--tune-filter needs a drive-frames set (usan-gym dataset drive-frames)")
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    return (np.repeat(np.arange(len(lengths)), lengths), np.repeat([str(e["env"]) for e in episodes], lengths),
            starts)


def _held_out_labels(probs: np.ndarray, truth: np.ndarray, episode: np.ndarray, starts: np.ndarray,
                     edges: tuple[float, ...], weight: float, frame_period: float, config: UsanConfig,
                     folds: int) -> np.ndarray:
    """Filtered labels (N,), each episode's from a filter whose confusion was fitted on the other folds."""
    cf = config.context_filter
    labels = np.zeros(len(truth), dtype=np.int64)
    for fold in range(folds):
        train = episode % folds != fold
        missing = sorted(set(range(probs.shape[1])) - set(truth[train].tolist()))
        if missing:
            raise ValueError(f"the episodes outside fold {fold} hold no frames of context(s) {missing}: a filter "
                             "needs every context's row; record more episodes")
        f = ContextFilter(confidence_confusion(truth[train], probs[train], edges), frame_period, cf.dwell_time,
                          cf.floor, weight, edges)
        beliefs = filter_sequences(f.observations(probs.argmax(axis=1), probs.max(axis=1)), f.likelihood, f.h,
                                   starts)
        labels[~train] = beliefs[~train].argmax(axis=1)
    return labels


def _tour_changes(labels: np.ndarray, tour: np.ndarray, starts: np.ndarray, frame_period: float) -> float:
    """Label changes per minute over the tour episodes' frames (0 when the set has no tour)."""
    if not tour.any():
        return 0.0
    index = np.flatnonzero(tour)
    tour_starts = np.flatnonzero(np.isin(index, starts))
    return changes_per_minute(labels[index], tour_starts, frame_period)


def tune_context_filter(model: Any, images: np.ndarray, truth: np.ndarray, episodes: Sequence[Mapping[str, Any]],
                        frame_period: float, config: UsanConfig, **sweep: Any) -> dict[str, Any]:
    """The CNN's outputs on a drive-frames set, then :func:`sweep_context_filter` (keyword arguments go to it)."""
    return sweep_context_filter(predict_probabilities(model, images), truth, episodes, frame_period, config, **sweep)


def sweep_context_filter(probs: np.ndarray, truth: np.ndarray, episodes: Sequence[Mapping[str, Any]],
                         frame_period: float, config: UsanConfig,
                         edge_sets: Sequence[Sequence[float]] = EDGE_CANDIDATES,
                         weights: Sequence[float] = WEIGHT_CANDIDATES, folds: int = 2,
                         max_change_ratio: float = 1.5) -> dict[str, Any]:
    """Sweep (confidence edges, evidence weight) over the CNN's outputs on a drive-frames set (module docstring).

    Args:
        probs: The CNN's softmax outputs (N, K) on the set's frames, in episode order.
        truth: True context indices (N,).
        episodes: The manifest's episodes in order (each with "frames" and "env").
        frame_period: Time between two frames [s] (the set's ``frame_every`` x the control period; the
            agent's CNN period when they match ``perception.cnn_every``).
        config: The agent's config (dwell time and floor of its filter).
        edge_sets: Candidate edges.
        weights: Candidate evidence weights.
        folds: Episode folds (>= 2); episode i is in fold i mod folds.
        max_change_ratio: Most tour label changes per minute, as a multiple of the truth's.

    Returns:
        {"rows": [{"edges", "evidence_weight", "accuracy", "accuracy_tour", "accuracy_per_env",
        "tour_changes_per_min"}], "chosen": the winning row (the first of equals), "truth_tour_changes_per_min",
        "frames", "episodes", "folds", "frame_period_s", "max_change_ratio"}.

    Raises:
        ValueError: For fewer than 2 folds or episodes, a manifest that does not match the set, a fold
            whose complement lacks a context, or no candidate within the change bound.
    """
    if folds < 2 or len(episodes) < folds:
        raise ValueError(f"need folds >= 2 and at least as many episodes, got {folds} folds, {len(episodes)} episodes")
    episode, env, starts = _episode_index(episodes, len(truth))
    probs = np.asarray(probs, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.int64)
    tour = env == TOUR_ENV
    truth_changes = _tour_changes(truth, tour, starts, frame_period)
    rows = []
    for edges in (tuple(float(v) for v in e) for e in edge_sets):
        for weight in weights:
            labels = _held_out_labels(probs, truth, episode, starts, edges, float(weight), frame_period, config,
                                      folds)
            right = labels == truth
            rows.append({"edges": list(edges), "evidence_weight": float(weight), "accuracy": float(right.mean()),
                         "accuracy_tour": float(right[tour].mean()) if tour.any() else None,
                         "accuracy_per_env": {e: float(right[env == e].mean()) for e in dict.fromkeys(env)},
                         "tour_changes_per_min": _tour_changes(labels, tour, starts, frame_period)})
    allowed = [r for r in rows if r["tour_changes_per_min"] <= max_change_ratio * truth_changes + 1e-9]
    if not allowed:
        raise ValueError(f"no candidate keeps the tours' label changes within {max_change_ratio}x the truth's")
    return {"rows": rows, "chosen": max(allowed, key=lambda r: r["accuracy"]),
            "truth_tour_changes_per_min": truth_changes, "frames": int(len(truth)), "episodes": len(episodes),
            "folds": int(folds), "frame_period_s": float(frame_period), "max_change_ratio": float(max_change_ratio)}
