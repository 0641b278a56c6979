"""The context filter: a discrete Bayes filter over the visual contexts, between the CNN and the selector.

One mechanism replaces the CNN's rolling mean, the label hold and the selector's fallback hold
(docs/architecture.md, "Perception"). The belief b_t (K,) over the K = 4 visual contexts
(:data:`usan_gym.types.VISUAL_CONTEXTS` order) is advanced once per CNN frame:

* **transition** (contexts persist): the robot stays in its region with probability 1 - h per frame
  and otherwise moves to one of the other K - 1 contexts, each equally likely, so
  b'_i = (1 - h) b_i + h (1 - b_i) / (K - 1), with the hazard h = frame period / dwell time (the
  expected time the robot spends in one region, measured from the layouts' drives);
* **observation** (the CNN's measured confusion on drive frames): the CNN's arg-max label z is an
  observation with likelihood P(z | context i) = C[i, z], the row-normalized confusion matrix C (rows
  true context, columns CNN label) floored at ``floor`` so that no single frame can rule a context
  out, counted with the weight w in (0, 1]: b_i ∝ b'_i max(C[i, z], floor)^w. Frames 0.2 s apart are
  not independent looks (a drive along a bare wall gives the same wrong label many frames in a row),
  and C is measured per frame; w = 1 / (frames per independent look) is the standard correction for
  correlated evidence (a tempered likelihood), w = 1 the plain filter.

**Confidence bins** (optional, ``confidence_edges``): the observation can also carry how sure the CNN
was, z = (label, bin of its top softmax probability), with the likelihood measured per label and bin
on the same drive frames: L (K, K x B), column label x B + bin. A frame the CNN reads at 0.99 and one it
reads at 0.5 then weigh what they are measured to be worth, not the same; with no edges (B = 1) the
observation is the label alone.

The label is arg-max b and its confidence max b. Because the transition puts at least h / (K - 1) on
every context before each update, a real change is followed within a bounded number of frames
(:meth:`ContextFilter.switch_frames`); because C says how often a room's frames read as another class
(a gallery's side walls read as hallway), a burst of such frames shifts the belief by the likelihood
ratio C[j, z] / C[i, z] per frame, not by a vote. Everything is vectorized over a batch of B
independent beliefs (B, K) (:func:`filter_step`, :func:`filter_sequences`); :class:`ContextFilter`
holds one belief for the agent.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Confusion entries below this are raised to it (a likelihood no frame can drive to 0).
DEFAULT_FLOOR = 0.01


def check_confidence_edges(edges: Sequence[float]) -> tuple[float, ...]:
    """The confidence bin edges as a tuple: strictly increasing, each in (0, 1) (empty: no bins).

    Raises:
        ValueError: For an edge outside (0, 1), a non-finite one or edges out of order.
    """
    e = tuple(float(v) for v in edges)
    if not all(np.isfinite(v) and 0.0 < v < 1.0 for v in e):
        raise ValueError(f"confidence edges must lie in (0, 1), got {list(e)}")
    if any(b <= a for a, b in zip(e, e[1:], strict=False)):
        raise ValueError(f"confidence edges must be strictly increasing, got {list(e)}")
    return e


def observation_index(labels: np.ndarray, confidences: np.ndarray, edges: Sequence[float] = ()) -> np.ndarray:
    """Observation indices label x B + bin (N,) of CNN labels (N,) and top probabilities (N,), B = len(edges) + 1.

    The bin of a confidence c is the number of edges <= c (c equal to an edge is in the bin above it), so
    bin B - 1 holds the surest frames.

    Raises:
        ValueError: For a confidence outside [0, 1] or not finite.
    """
    c = np.asarray(confidences, dtype=np.float64)
    if not np.all((c >= 0.0) & (c <= 1.0)):  # False for NaN too
        raise ValueError("confidences must be top probabilities in [0, 1]")
    bins = np.searchsorted(np.asarray(edges, dtype=np.float64), c, side="right")
    return np.asarray(labels, dtype=np.int64) * (len(edges) + 1) + bins


def confidence_confusion(truth: np.ndarray, probabilities: np.ndarray, edges: Sequence[float] = ()) -> np.ndarray:
    """Counts (K, K x B) of (true context, CNN label and confidence bin) over frames, the filter's measurement.

    Args:
        truth: True context indices (N,).
        probabilities: The CNN's softmax outputs (N, K).
        edges: Confidence bin edges (:func:`check_confidence_edges`).
    """
    p = np.asarray(probabilities, dtype=np.float64)
    k, edges = p.shape[1], check_confidence_edges(edges)
    counts = np.zeros((k, k * (len(edges) + 1)))
    np.add.at(counts, (np.asarray(truth, dtype=np.int64), observation_index(p.argmax(axis=1), p.max(axis=1), edges)), 1)
    return counts


def observation_model(confusion: Sequence[Sequence[float]] | np.ndarray, floor: float = DEFAULT_FLOOR,
                      bins: int = 1) -> np.ndarray:
    """The likelihood table L (K, K x bins), L[i, z] = P(observation z | context i), from a confusion matrix.

    Rows of ``confusion`` (counts or rates; rows true context, columns the CNN's label, or its label and
    confidence bin, label-major) are normalized to sum to 1, then floored at ``floor``.

    Raises:
        ValueError: For a matrix not (K, K x bins) or non-finite, a negative entry, an empty row or a
            floor outside (0, 1 / (K x bins)).
    """
    c = np.asarray(confusion, dtype=np.float64)
    if bins < 1 or c.ndim != 2 or c.shape[0] < 2 or c.shape[1] != c.shape[0] * bins:
        raise ValueError(f"confusion must be a (K, K x {bins}) matrix with K >= 2 (square without confidence "
                         f"bins), got shape {c.shape}")
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ValueError("confusion entries must be finite and non-negative")
    rows = c.sum(axis=1)
    if np.any(rows <= 0):
        empty = np.flatnonzero(rows <= 0).tolist()
        raise ValueError(f"every confusion row needs a positive sum (rows {empty} are empty)")
    if not 0.0 < floor < 1.0 / c.shape[1]:
        raise ValueError(f"floor must be in (0, 1/{c.shape[1]}) = (0, {1.0 / c.shape[1]:.3f}), got {floor}")
    return np.maximum(c / rows[:, None], floor)


def hazard(frame_period: float, dwell_time: float) -> float:
    """Per-frame probability h = frame_period / dwell_time of leaving the region (0 < h < 1).

    Raises:
        ValueError: For a non-positive period or a dwell time not longer than one frame.
    """
    if not frame_period > 0 or not dwell_time > frame_period:
        raise ValueError(f"need frame_period > 0 and dwell_time > frame_period, got {frame_period} s, {dwell_time} s")
    return float(frame_period / dwell_time)


def filter_step(belief: np.ndarray, labels: np.ndarray, likelihood: np.ndarray, h: float) -> np.ndarray:
    """One transition + observation update of B beliefs (B, K) with observations (B,); returns (B, K).

    b'_i = (1 - h) b_i + h (1 - b_i) / (K - 1); b_i ∝ b'_i L[i, z] (see the module docstring).
    """
    b = np.asarray(belief, dtype=np.float64)
    k = b.shape[-1]
    predicted = (1.0 - h) * b + h * (1.0 - b) / (k - 1)
    posterior = predicted * likelihood[:, np.asarray(labels, dtype=np.int64)].T
    return posterior / posterior.sum(axis=-1, keepdims=True)


def tempered(likelihood: np.ndarray, weight: float) -> np.ndarray:
    """The likelihood table raised to the evidence weight, L^w (0 < w <= 1).

    Raises:
        ValueError: For a weight outside (0, 1].
    """
    if not 0.0 < weight <= 1.0:
        raise ValueError(f"evidence weight must be in (0, 1], got {weight}")
    return np.asarray(likelihood, dtype=np.float64) ** weight


def filter_sequences(labels: np.ndarray, likelihood: np.ndarray, h: float,
                     starts: np.ndarray | None = None) -> np.ndarray:
    """Beliefs (T, K) of an observation sequence (T,), restarted from the uniform belief at each index in ``starts``.

    ``labels`` index the likelihood's columns: CNN labels, or :func:`observation_index` with confidence bins.

    The sequence's episodes are cut at ``starts`` (0 is always a start) and filtered side by side, one
    vectorized :func:`filter_step` per time index over all episodes.
    """
    y = np.asarray(labels, dtype=np.int64)
    k = likelihood.shape[0]
    bounds = np.unique(np.concatenate([[0], np.asarray([] if starts is None else starts, dtype=np.int64), [len(y)]]))
    lo, hi = bounds[:-1], bounds[1:]
    out = np.zeros((len(y), k))
    belief = np.full((len(lo), k), 1.0 / k)
    for t in range(int((hi - lo).max(initial=0))):  # time steps; the episodes run in parallel
        live = lo + t < hi
        belief[live] = filter_step(belief[live], y[lo[live] + t], likelihood, h)
        out[lo[live] + t] = belief[live]
    return out


class ContextFilter:
    """The agent's belief over the visual contexts (see the module docstring).

    Args:
        confusion: (K, K x B) confusion of the CNN on drive frames (rows true context, columns its label,
            or label and confidence bin, label-major), B = len(confidence_edges) + 1.
        frame_period: Time between two CNN frames [s] (``cnn_every`` control steps).
        dwell_time: Expected time the robot stays in one region [s].
        floor: Smallest likelihood of an observation (0 < floor < 1 / (K x B)).
        evidence_weight: Weight w of one frame's evidence, 0 < w <= 1 (see the module docstring).
        confidence_edges: Edges of the CNN's top-probability bins, strictly increasing in (0, 1); empty:
            the observation is the label alone.

    Attributes:
        likelihood: The tempered table L^w (K, K x B) the updates use.
        h: The per-frame switch probability.
        edges: The confidence bin edges.

    Raises:
        ValueError: For a bad matrix, period, dwell time, floor, weight or edges.
    """

    def __init__(self, confusion: Sequence[Sequence[float]] | np.ndarray, frame_period: float, dwell_time: float,
                 floor: float = DEFAULT_FLOOR, evidence_weight: float = 1.0,
                 confidence_edges: Sequence[float] = ()) -> None:
        self.edges = check_confidence_edges(confidence_edges)
        self.likelihood = tempered(observation_model(confusion, floor, len(self.edges) + 1), evidence_weight)
        self.h = hazard(frame_period, dwell_time)
        self.k = len(self.likelihood)
        self.reset()

    def reset(self) -> None:
        """The uniform belief (an episode start: nothing seen yet)."""
        self.belief = np.full(self.k, 1.0 / self.k)

    def observations(self, labels: np.ndarray, confidences: np.ndarray) -> np.ndarray:
        """The likelihood columns (N,) of CNN labels (N,) read with top probabilities (N,)."""
        return observation_index(labels, confidences, self.edges)

    def update(self, label: int, confidence: float | None = None) -> np.ndarray:
        """Advance by one CNN frame labelled ``label`` with top probability ``confidence``; returns the belief (K,).

        Raises:
            ValueError: For a label outside [0, K), a confidence outside [0, 1], or no confidence for a
                filter with confidence bins (a missing one must not pass for a sure frame).
        """
        if not 0 <= int(label) < self.k:
            raise ValueError(f"label must be in [0, {self.k}), got {label}")
        if confidence is None:
            if self.edges:
                raise ValueError("this filter bins the CNN's confidence: update(label, confidence) needs it")
            confidence = 1.0
        z = self.observations(np.array([int(label)]), np.array([float(confidence)]))
        self.belief = filter_step(self.belief[None], z, self.likelihood, self.h)[0]
        return self.belief.copy()

    def _reads(self, context: int, frames: int, confidence: float) -> np.ndarray:
        """Observation indices of ``frames`` frames read as ``context`` with top probability ``confidence``."""
        return self.observations(np.full(frames, int(context)), np.full(frames, float(confidence)))

    def steady_belief(self, context: int, frames: int = 200, confidence: float = 1.0) -> np.ndarray:
        """The belief (K,) after ``frames`` frames that all read ``context`` at ``confidence`` (a fixed point).

        With confidence bins a run of unsure reads settles where that bin's column is highest, which need
        not be ``context``: such a read is as likely in some other context (the measured column says).
        """
        return filter_sequences(self._reads(context, frames, confidence), self.likelihood, self.h)[-1]

    def switch_frames(self, source: int, target: int, limit: int = 1000, confidence: float = 1.0) -> int:
        """Frames of label ``target`` read at ``confidence`` after which arg-max b is ``target`` (from ``source``).

        The bound on how long a real change takes (each frame of the new context read correctly, by
        default surely), or ``limit`` when it never switches.
        """
        belief = self.steady_belief(source)[None]
        z = self._reads(target, 1, confidence)
        for n in range(1, limit + 1):
            belief = filter_step(belief, z, self.likelihood, self.h)
            if int(np.argmax(belief[0])) == int(target):
                return n
        return limit
