"""Choosing the context filter's confidence edges, evidence weight and doorway model on drive frames (data seeds).

``usan-gym eval-context --data DRIVE_FRAMES --tune-filter`` runs :func:`tune_context_filter`: for each
candidate (confidence edges, evidence weight, doorway model) the filter's confusion is fitted on some of
the set's episodes and the filter replayed on the others (k-fold by episode, so no frame is filtered by a
likelihood measured on its own episode), and the candidate with the best filtered frame accuracy over all
frames wins among those whose MultiContext tours change label at most ``max_change_ratio`` times as often
as the truth (a filter that follows every flicker is not a belief). The floor is the config's; without a
doorway model so is the dwell time. A doorway model (a gap threshold and a hold, :data:`DOORWAY_CANDIDATES`)
takes its two hazards from the same training episodes (:func:`doorway_hazards`: region changes per frame
near doorways and away from them, by the rule of succession). Run it on a drive-frames set of data seeds
(the shipped choice: drive frames seed 1), never on the drive measurement's seeds.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from usan_gym.agents.context_cnn import predict_probabilities
from usan_gym.agents.context_filter import ContextFilter, Doorway, confidence_confusion, filter_sequences, near_doorway
from usan_gym.agents.usan_config import UsanConfig
from usan_gym.experiments.perception import changes_per_minute, episode_index

#: Candidate confidence edges (empty: the label alone).
EDGE_CANDIDATES: tuple[tuple[float, ...], ...] = ((), (0.9,), (0.8, 0.95), (0.7, 0.95), (0.6, 0.8, 0.95),
                                                  (0.5, 0.7, 0.9, 0.99))
#: Candidate evidence weights.
WEIGHT_CANDIDATES: tuple[float, ...] = (0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 1.0)
#: Candidate doorway models (max gap [m], hold [s]); None: one hazard everywhere. A door is 1.6 m wide and
#: its gap reads about 1.44 m; corridors are 2-3 m wide.
DOORWAY_CANDIDATES: tuple[tuple[float, float] | None, ...] = (None, (1.6, 1.0), (1.6, 2.0), (1.6, 4.0), (1.8, 1.0),
                                                              (1.8, 2.0), (1.8, 4.0))
#: The env whose episodes change context (the tour); its label changes bound the choice.
TOUR_ENV = "usan/MultiContext-v0"


def doorway_hazards(truth: np.ndarray, near: np.ndarray, starts: np.ndarray,
                    rows: np.ndarray | None = None) -> tuple[float, float]:
    """Per-frame region-change probabilities (near a doorway, away from one) of drive frames.

    A frame whose true context differs from the previous frame's (in the same episode) is a change; each
    hazard is (changes + 1) / (frames + 2) over the frames near (``near``) or away from doorways, by
    Laplace's rule of succession, so that a kind of frame with no change seen still gets a small hazard.
    ``rows`` (N,) bool restricts the count to some episodes' frames.
    """
    y = np.asarray(truth)
    change = np.zeros(len(y), dtype=bool)
    change[1:] = y[1:] != y[:-1]
    change[np.asarray(starts, dtype=np.int64)] = False
    rows = np.ones(len(y), dtype=bool) if rows is None else rows
    near_rows, away_rows = rows & near, rows & ~near
    return (float((change[near_rows].sum() + 1) / (near_rows.sum() + 2)),
            float((change[away_rows].sum() + 1) / (away_rows.sum() + 2)))


def fitted_doorway(truth: np.ndarray, gaps: np.ndarray, starts: np.ndarray, max_gap: float, hold: float,
                   frame_period: float, rows: np.ndarray | None = None) -> tuple[Doorway, float]:
    """The doorway model (``max_gap`` [m], ``hold`` [s]) with hazards fitted on drive frames, and the room dwell [s].

    Both hazards come from :func:`doorway_hazards` (over ``rows``), turned into dwell times
    frame_period / hazard.
    """
    hold_frames = Doorway(max_gap, hold, 1.0).hold_frames(frame_period)
    near_h, away_h = doorway_hazards(truth, near_doorway(gaps, max_gap, hold_frames, starts), starts, rows)
    return Doorway(max_gap, hold, frame_period / near_h), frame_period / away_h


def _held_out_labels(probs: np.ndarray, truth: np.ndarray, episode: np.ndarray, starts: np.ndarray,
                     edges: tuple[float, ...], weight: float, frame_period: float, config: UsanConfig,
                     folds: int, gaps: np.ndarray | None = None,
                     doorway: tuple[float, float] | None = None) -> np.ndarray:
    """Filtered labels (N,), each episode's from a filter whose confusion and hazards were fitted on the other folds."""
    cf = config.context_filter
    labels = np.zeros(len(truth), dtype=np.int64)
    for fold in range(folds):
        train = episode % folds != fold
        missing = sorted(set(range(probs.shape[1])) - set(truth[train].tolist()))
        if missing:
            raise ValueError(f"the episodes outside fold {fold} hold no frames of context(s) {missing}: a filter "
                             "needs every context's row; record more episodes")
        door, dwell = None, cf.dwell_time
        if doorway is not None:
            door, dwell = fitted_doorway(truth, gaps, starts, *doorway, frame_period, train)
        f = ContextFilter(confidence_confusion(truth[train], probs[train], edges), frame_period, dwell,
                          cf.floor, weight, edges, door)
        beliefs = filter_sequences(f.observations(probs.argmax(axis=1), probs.max(axis=1)), f.likelihood,
                                   f.hazards(gaps, starts), starts)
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


def _doorway_row(doorway: tuple[float, float] | None, truth: np.ndarray, gaps: np.ndarray | None,
                 starts: np.ndarray, frame_period: float) -> dict[str, Any] | None:
    """A row's doorway model as the config writes it, its hazards fitted on all the set's frames."""
    if doorway is None:
        return None
    door, room_dwell = fitted_doorway(truth, gaps, starts, *doorway, frame_period)
    return {"max_gap": door.max_gap, "hold": door.hold, "dwell_time": door.dwell_time, "room_dwell_time": room_dwell}


def sweep_context_filter(probs: np.ndarray, truth: np.ndarray, episodes: Sequence[Mapping[str, Any]],
                         frame_period: float, config: UsanConfig,
                         edge_sets: Sequence[Sequence[float]] = EDGE_CANDIDATES,
                         weights: Sequence[float] = WEIGHT_CANDIDATES, folds: int = 2,
                         max_change_ratio: float = 1.5, gaps: np.ndarray | None = None,
                         doorways: Sequence[tuple[float, float] | None] = DOORWAY_CANDIDATES) -> dict[str, Any]:
    """Sweep (confidence edges, evidence weight, doorway model) over the CNN's outputs on drive frames (see above).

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
        gaps: Each frame's doorway gap (N,) [m] (a drive-frames set of version 4 on); None: only the
            candidates without a doorway model are tried.
        doorways: Candidate doorway models (max gap [m], hold [s]), None for one hazard everywhere.

    Returns:
        {"rows": [{"edges", "evidence_weight", "doorway", "accuracy", "accuracy_tour", "accuracy_per_env",
        "tour_changes_per_min"}], "chosen": the winning row (the first of equals), "truth_tour_changes_per_min",
        "frames", "episodes", "folds", "frame_period_s", "max_change_ratio"}; a row's "doorway" is None or
        {"max_gap", "hold", "dwell_time", "room_dwell_time"} with the hazards fitted on the whole set (the
        config's ``context_filter.doorway`` and ``dwell_time``).

    Raises:
        ValueError: For fewer than 2 folds or episodes, a manifest that does not match the set, gaps that do
            not match it, a fold whose complement lacks a context, or no candidate within the change bound.
    """
    if folds < 2 or len(episodes) < folds:
        raise ValueError(f"need folds >= 2 and at least as many episodes, got {folds} folds, {len(episodes)} episodes")
    if gaps is not None and np.shape(gaps) != np.shape(truth):
        raise ValueError(f"gaps must have one value per frame ({len(truth)}), got shape {np.shape(gaps)}")
    doorways = [None if d is None else (float(d[0]), float(d[1])) for d in doorways if d is None or gaps is not None]
    gaps = None if gaps is None else np.asarray(gaps, dtype=np.float64)
    episode, env, starts = episode_index(episodes, len(truth))
    probs = np.asarray(probs, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.int64)
    tour = env == TOUR_ENV
    truth_changes = _tour_changes(truth, tour, starts, frame_period)
    door_rows = {d: _doorway_row(d, truth, gaps, starts, frame_period) for d in doorways}  # one fit per model
    rows = []
    for doorway, edges, weight in itertools.product(doorways, (tuple(float(v) for v in e) for e in edge_sets),
                                                    weights):
        labels = _held_out_labels(probs, truth, episode, starts, edges, float(weight), frame_period, config,
                                  folds, gaps, doorway)
        right = labels == truth
        rows.append({"edges": list(edges), "evidence_weight": float(weight), "doorway": door_rows[doorway],
                     "accuracy": float(right.mean()),
                     "accuracy_tour": float(right[tour].mean()) if tour.any() else None,
                     "accuracy_per_env": {e: float(right[env == e].mean()) for e in dict.fromkeys(env)},
                     "tour_changes_per_min": _tour_changes(labels, tour, starts, frame_period)})
    allowed = [r for r in rows if r["tour_changes_per_min"] <= max_change_ratio * truth_changes + 1e-9]
    if not allowed:
        raise ValueError(f"no candidate keeps the tours' label changes within {max_change_ratio}x the truth's")
    return {"rows": rows, "chosen": max(allowed, key=lambda r: r["accuracy"]),
            "truth_tour_changes_per_min": truth_changes, "frames": int(len(truth)), "episodes": len(episodes),
            "folds": int(folds), "frame_period_s": float(frame_period), "max_change_ratio": float(max_change_ratio)}
