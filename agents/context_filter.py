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

**Doorways** (optional, ``doorway``): in a building the region changes where the robot passes a door, so
the transition can follow the laser instead of a constant hazard (an input-driven transition model).
The doorway gap (:func:`doorway_gap`) is the nearest return on the robot's left plus the nearest on its
right, each over the beams 45-135 deg off the heading: about a door's width (1.44 m in a 1.6 m door)
from a metre before the door plane to a metre after it, a corridor's or a room's width elsewhere. A
frame is near a doorway when the gap fell below ``max_gap`` on one of the frames of the last ``hold``;
the hazard is then ``door_h`` (from a short dwell time, measured as changes per frame near doorways),
elsewhere the room hazard ``h``, which the drives measure as nearly zero: a wrong run mid-room then
needs much more evidence to switch the belief, and a real change at a door needs little.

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
from dataclasses import dataclass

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


#: Beams this far off the heading on each side measure the doorway gap [rad] (45-135 deg).
DOORWAY_SECTOR: tuple[float, float] = (np.pi / 4, 3 * np.pi / 4)


def doorway_gap(scans: np.ndarray, fov: float) -> np.ndarray:
    """The doorway gap [m] (N,) of laser scans (N, beams): nearest return on the left plus nearest on the right.

    Each side's nearest return is taken over the beams whose bearing off the heading lies in
    :data:`DOORWAY_SECTOR` (and within the scan); beams run counter-clockwise from -fov / 2 to +fov / 2.
    A beam with no return reads the range maximum, so an open side counts as far.

    Args:
        scans: Ranges [m], one row per scan (a single scan (beams,) gives (1,)).
        fov: The scan's field of view [rad].

    Raises:
        ValueError: For a field of view that leaves a side without beams in the sector.
    """
    r = np.atleast_2d(np.asarray(scans, dtype=np.float64))
    bearings = np.linspace(-fov / 2, fov / 2, r.shape[1])
    lo, hi = DOORWAY_SECTOR
    left, right = (bearings >= lo) & (bearings <= hi), (bearings <= -lo) & (bearings >= -hi)
    if not left.any() or not right.any():
        raise ValueError(f"a scan of {np.degrees(fov):.0f} deg and {r.shape[1]} beams has no beam 45-135 deg off "
                         "the heading on each side: the doorway gap needs them")
    return r[:, left].min(axis=1) + r[:, right].min(axis=1)


def near_doorway(gaps: np.ndarray, max_gap: float, hold_frames: int,
                 starts: np.ndarray | None = None) -> np.ndarray:
    """Per frame (T,) whether the gap fell below ``max_gap`` on one of the last ``hold_frames`` frames, itself included.

    ``gaps`` (T,) [m] is a sequence cut into episodes at ``starts`` (0 is always a start): a doorway seen in
    one episode is not carried into the next.
    """
    g = np.asarray(gaps, dtype=np.float64)
    t = np.arange(len(g))
    first = np.zeros(len(g), dtype=np.int64)
    cuts = np.unique(np.concatenate([[0], np.asarray([] if starts is None else starts, dtype=np.int64)]))
    cuts = cuts[cuts < len(g)]
    first[cuts] = cuts
    first = np.maximum.accumulate(first)  # each frame's episode start
    last = np.maximum.accumulate(np.where(g < max_gap, t, -1))  # the latest doorway frame so far
    return (last >= first) & (t - last < hold_frames)


def filter_step(belief: np.ndarray, labels: np.ndarray, likelihood: np.ndarray,
                h: float | np.ndarray) -> np.ndarray:
    """One transition + observation update of B beliefs (B, K) with observations (B,); returns (B, K).

    b'_i = (1 - h) b_i + h (1 - b_i) / (K - 1); b_i ∝ b'_i L[i, z] (see the module docstring). ``h`` is one
    hazard for all beliefs or one per belief (B,).
    """
    b = np.asarray(belief, dtype=np.float64)
    k = b.shape[-1]
    h = np.asarray(h, dtype=np.float64)[..., None] if np.ndim(h) else float(h)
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


def filter_sequences(labels: np.ndarray, likelihood: np.ndarray, h: float | np.ndarray,
                     starts: np.ndarray | None = None) -> np.ndarray:
    """Beliefs (T, K) of an observation sequence (T,), restarted from the uniform belief at each index in ``starts``.

    ``labels`` index the likelihood's columns: CNN labels, or :func:`observation_index` with confidence bins.
    ``h`` is one hazard for every frame or each frame's (T,) (:meth:`ContextFilter.hazards`).

    The sequence's episodes are cut at ``starts`` (0 is always a start) and filtered side by side, one
    vectorized :func:`filter_step` per time index over all episodes.
    """
    y = np.asarray(labels, dtype=np.int64)
    k = likelihood.shape[0]
    bounds = np.unique(np.concatenate([[0], np.asarray([] if starts is None else starts, dtype=np.int64), [len(y)]]))
    lo, hi = bounds[:-1], bounds[1:]
    out = np.zeros((len(y), k))
    belief = np.full((len(lo), k), 1.0 / k)
    per_frame = np.broadcast_to(np.asarray(h, dtype=np.float64), y.shape)
    for t in range(int((hi - lo).max(initial=0))):  # time steps; the episodes run in parallel
        live = lo + t < hi
        belief[live] = filter_step(belief[live], y[lo[live] + t], likelihood, per_frame[lo[live] + t])
        out[lo[live] + t] = belief[live]
    return out


@dataclass(frozen=True)
class Doorway:
    """The doorway transition model (see the module docstring).

    Attributes:
        max_gap: A doorway gap below this [m] marks a frame as a doorway frame.
        hold: How long after the last doorway frame the doorway hazard holds [s].
        dwell_time: Expected time to a region change while near a doorway [s] (the hazard there is
            frame period / dwell_time).
    """

    max_gap: float
    hold: float
    dwell_time: float

    def __post_init__(self) -> None:
        if not all(np.isfinite(v) and v > 0 for v in (self.max_gap, self.hold, self.dwell_time)):
            raise ValueError(f"doorway max_gap, hold and dwell_time must be positive, got {self.max_gap} m, "
                             f"{self.hold} s, {self.dwell_time} s")

    def hold_frames(self, frame_period: float) -> int:
        """The hold in frames of ``frame_period`` [s] (at least 1: the doorway frame itself)."""
        return max(1, round(self.hold / frame_period))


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
        doorway: The doorway transition model, or None for one hazard everywhere; with it ``dwell_time`` is
            the expected time in a region away from doorways.

    Attributes:
        likelihood: The tempered table L^w (K, K x B) the updates use.
        h: The per-frame switch probability (away from doorways with a doorway model).
        door_h: The per-frame switch probability near a doorway (``h`` without a doorway model).
        hold_frames: Frames the doorway hazard holds after a doorway frame (0 without a doorway model).
        edges: The confidence bin edges.

    Raises:
        ValueError: For a bad matrix, period, dwell time, floor, weight or edges.
    """

    def __init__(self, confusion: Sequence[Sequence[float]] | np.ndarray, frame_period: float, dwell_time: float,
                 floor: float = DEFAULT_FLOOR, evidence_weight: float = 1.0,
                 confidence_edges: Sequence[float] = (), doorway: Doorway | None = None) -> None:
        self.edges = check_confidence_edges(confidence_edges)
        self.likelihood = tempered(observation_model(confusion, floor, len(self.edges) + 1), evidence_weight)
        self.h = hazard(frame_period, dwell_time)
        self.doorway = doorway
        self.door_h = self.h if doorway is None else hazard(frame_period, doorway.dwell_time)
        self.hold_frames = 0 if doorway is None else doorway.hold_frames(frame_period)
        self.k = len(self.likelihood)
        self.reset()

    def reset(self) -> None:
        """The uniform belief (an episode start: nothing seen yet), no doorway seen."""
        self.belief = np.full(self.k, 1.0 / self.k)
        self._since_doorway = self.hold_frames  # frames since the last doorway frame (hold_frames: none near)

    def hazards(self, gaps: np.ndarray | None, starts: np.ndarray | None = None) -> np.ndarray | float:
        """Each frame's hazard (T,) from its doorway gap (T,) [m], episodes cut at ``starts``; ``h`` without a model.

        Raises:
            ValueError: When the filter has a doorway model and no gaps are given.
        """
        if self.doorway is None:
            return self.h
        if gaps is None:
            raise ValueError("this filter's transitions follow doorways: it needs each frame's doorway gap")
        near = near_doorway(gaps, self.doorway.max_gap, self.hold_frames, starts)
        return np.where(near, self.door_h, self.h)

    def observations(self, labels: np.ndarray, confidences: np.ndarray) -> np.ndarray:
        """The likelihood columns (N,) of CNN labels (N,) read with top probabilities (N,)."""
        return observation_index(labels, confidences, self.edges)

    def update(self, label: int, confidence: float | None = None, doorway_gap: float | None = None) -> np.ndarray:
        """Advance by one CNN frame labelled ``label`` with top probability ``confidence``; returns the belief (K,).

        ``doorway_gap`` [m] is the frame's doorway gap (the least of :func:`doorway_gap` over the control
        steps since the previous CNN frame), needed by a filter with a doorway model.

        Raises:
            ValueError: For a label outside [0, K), a confidence outside [0, 1], no confidence for a
                filter with confidence bins (a missing one must not pass for a sure frame), or no (or a
                NaN) gap for a filter with a doorway model.
        """
        if not 0 <= int(label) < self.k:
            raise ValueError(f"label must be in [0, {self.k}), got {label}")
        if confidence is None:
            if self.edges:
                raise ValueError("this filter bins the CNN's confidence: update(label, confidence) needs it")
            confidence = 1.0
        z = self.observations(np.array([int(label)]), np.array([float(confidence)]))
        self.belief = filter_step(self.belief[None], z, self.likelihood, self._next_hazard(doorway_gap))[0]
        return self.belief.copy()

    def _next_hazard(self, gap: float | None) -> float:
        """This frame's hazard, counting the frames since the last doorway frame."""
        if self.doorway is None:
            return self.h
        if gap is None or np.isnan(gap):
            raise ValueError("this filter's transitions follow doorways: update(..., doorway_gap=) needs the gap")
        self._since_doorway = 0 if gap < self.doorway.max_gap else min(self._since_doorway + 1, self.hold_frames)
        return self.door_h if self._since_doorway < self.hold_frames else self.h

    def _reads(self, context: int, frames: int, confidence: float) -> np.ndarray:
        """Observation indices of ``frames`` frames read as ``context`` with top probability ``confidence``."""
        return self.observations(np.full(frames, int(context)), np.full(frames, float(confidence)))

    def steady_belief(self, context: int, frames: int = 200, confidence: float = 1.0) -> np.ndarray:
        """The belief (K,) after ``frames`` frames that all read ``context`` at ``confidence`` (a fixed point).

        With confidence bins a run of unsure reads settles where that bin's column is highest, which need
        not be ``context``: such a read is as likely in some other context (the measured column says).
        """
        return filter_sequences(self._reads(context, frames, confidence), self.likelihood, self.h)[-1]

    def switch_frames(self, source: int, target: int, limit: int = 1000, confidence: float = 1.0,
                      at_doorway: bool = False) -> int:
        """Frames of label ``target`` read at ``confidence`` after which arg-max b is ``target`` (from ``source``).

        The bound on how long a real change takes (each frame of the new context read correctly, by
        default surely), or ``limit`` when it never switches; ``at_doorway``: every frame near a doorway
        (the change where the robot passes a door), else away from one.
        """
        belief = self.steady_belief(source)[None]
        z = self._reads(target, 1, confidence)
        h = self.door_h if at_doorway else self.h
        for n in range(1, limit + 1):
            belief = filter_step(belief, z, self.likelihood, h)
            if int(np.argmax(belief[0])) == int(target):
                return n
        return limit
