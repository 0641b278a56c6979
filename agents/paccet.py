"""Pareto Concavity Elimination Transformation (PaCcET, Yliniemi & Tumer 2014) and a weighted-sum baseline.

All objectives are minimized. :func:`paccet_scores` follows docs/architecture.md, "PaCcET and the planner",
exactly:

1. Drop objectives that are constant over the candidates.
2. P = the non-dominated rows of X. ``p`` dominates ``x`` when ``p <= x`` in every objective and
   ``p != x`` (so that exact duplicates of a front point stay on the front together).
3. Normalize with the front: ``u = min_P - eps``, ``n = max_P``, ``eps = 1e-3 (max_P - min_P)`` per
   objective; ``x_n = (x - u) / (n - u)``. An objective constant on P (but not on all candidates) uses
   the candidates' range ``[min_X - eps, max_X]`` with ``eps = 1e-3 (max_X - min_X)`` instead. The
   normalization is invariant to positive scaling and shifting of an objective.
4. Radial transform: ``d = x_n / |x_n|``; ``v_B = min_{p in P} max_i p_i / d_i`` (exact distance along
   ``d`` at which the ray enters the region weakly dominated by the normalized front);
   ``v_hp = 1 / sum_i d_i`` (distance to the hyperplane ``sum x = 1``); ``x' = x_n v_hp / v_B``.
5. Score ``w . x'``: every front point scores exactly 1 with unit weights, dominated points more,
   except dominated points on the boundary of the dominated region (equal to a front point in some
   objective, worse in the others): their ray enters that region at the point itself, so they score 1
   too. A planner should break equal scores in favour of front points (:func:`pareto_front_mask`).
"""

from __future__ import annotations

import numpy as np

#: Relative utopia offset (fraction of an objective's range).
EPSILON_FRACTION = 1e-3
#: Below this |x_n| a normalized vector counts as the origin (the utopia point).
_TINY = 1e-12


def _as_matrix(objectives: np.ndarray) -> np.ndarray:
    """Validate an objective matrix: (N, k) finite floats."""
    x = np.asarray(objectives, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise ValueError(f"objectives must be an (N, k) matrix, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("objectives contain NaN or infinite values")
    return x


def _as_weights(weights: np.ndarray | None, k: int) -> np.ndarray:
    """Validate weights: (k,) finite, non-negative; None gives all ones."""
    if weights is None:
        return np.ones(k)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape != (k,):
        raise ValueError(f"weights must have shape ({k},), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"weights must be finite and non-negative, got {w}")
    return w


def pareto_front_mask(objectives: np.ndarray) -> np.ndarray:
    """Non-dominated rows of an objective matrix (minimization).

    Row ``j`` is dominated when some row ``i`` has ``X_i <= X_j`` in every objective and ``X_i != X_j``
    (strictly better in at least one). Exact duplicates of a front point are all on the front.

    Args:
        objectives: (N, k) objective values, lower is better.

    Returns:
        bool (N,): True for rows on the Pareto front.
    """
    x = _as_matrix(objectives)
    if x.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    le = np.ones((x.shape[0], x.shape[0]), dtype=bool)  # le[i, j]: X_i <= X_j in every objective
    for col in x.T:  # k column passes over (N, N), no (N, N, k) temporary
        le &= col[:, None] <= col[None, :]
    dominates = le & ~le.T  # X_i <= X_j and not X_j <= X_i, i.e. X_i != X_j
    return ~np.any(dominates, axis=0)


def _normalization(x: np.ndarray, front: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Utopia ``u`` and nadir ``n`` per objective (section 8, step 3); every column varies over x."""
    f_lo, f_hi = front.min(axis=0), front.max(axis=0)
    x_lo, x_hi = x.min(axis=0), x.max(axis=0)
    flat = f_hi <= f_lo  # constant on the front -> the candidates' range
    lo = np.where(flat, x_lo, f_lo)
    hi = np.where(flat, x_hi, f_hi)
    utopia = lo - EPSILON_FRACTION * (hi - lo)
    return utopia, hi


def radial_transform(normalized: np.ndarray, front: np.ndarray) -> np.ndarray:
    """PaCcET's transform of normalized points against a normalized front (section 8, step 4).

    ``d = x_n / |x_n|``, ``v_B = min_p max_i p_i / d_i``, ``v_hp = 1 / sum_i d_i``, ``x' = x_n v_hp / v_B``.
    A point at the origin (the utopia) maps to the origin.

    Args:
        normalized: (N, k) normalized candidates, every entry >= 0.
        front: (F, k) normalized front points, every entry > 0.

    Returns:
        (N, k) transformed points.
    """
    norm = np.linalg.norm(normalized, axis=1)
    origin = norm < _TINY
    d = normalized / np.where(origin, 1.0, norm)[:, None]
    with np.errstate(divide="ignore"):
        inv_d = np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0), np.inf)
    # (N, F): max_i p_i / d_i; p_i > 0, so a zero direction component gives +inf for that front point.
    ratio = front[None, :, 0] * inv_d[:, None, 0]
    for i in range(1, front.shape[1]):  # k column passes over (N, F)
        np.maximum(ratio, front[None, :, i] * inv_d[:, None, i], out=ratio)
    v_b = ratio.min(axis=1)
    v_hp = 1.0 / np.maximum(d.sum(axis=1), _TINY)
    scale = np.where(origin | ~np.isfinite(v_b), 0.0, v_hp / np.where(np.isfinite(v_b), np.maximum(v_b, _TINY), 1.0))
    return normalized * scale[:, None]


def paccet_rank(objectives: np.ndarray, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """PaCcET scores and the Pareto front mask of the candidates, computed together.

    Args:
        objectives: (N, k) objective values, lower is better, finite.
        weights: (k,) non-negative weights (default all ones).

    Returns:
        ((N,) scores as :func:`paccet_scores`, bool (N,) front mask over the non-constant objectives;
        all True when every objective is constant).
    """
    x = _as_matrix(objectives)
    n, k = x.shape
    w = _as_weights(weights, k)
    if n == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    varying = x.max(axis=0) > x.min(axis=0)
    if not np.any(varying):
        return np.full(n, w.sum() / max(k, 1)), np.ones(n, dtype=bool)
    x, w = x[:, varying], w[varying]
    on_front = pareto_front_mask(x)
    front = x[on_front]
    utopia, nadir = _normalization(x, front)
    span = nadir - utopia  # > 0 for every varying column
    xn = (x - utopia) / span
    fn = (front - utopia) / span
    return radial_transform(xn, fn) @ w, on_front


def paccet_scores(objectives: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """PaCcET fitness of every candidate (lower is better; docs/architecture.md, "PaCcET and the planner").

    Args:
        objectives: (N, k) objective values of N candidates, lower is better, finite.
        weights: (k,) non-negative weights (default all ones), indexed like the columns of
            ``objectives``; weights of dropped (constant) objectives are ignored.

    Returns:
        (N,) scores ``w . x'``. Front points score exactly 1 with unit weights, dominated points more
        (see the module notes for boundary points). All-constant objectives (or N = 1) give every
        candidate the same score (the sum of the weights divided by k, i.e. 1 for unit weights).
        Deterministic, never NaN.

    Raises:
        ValueError: On a wrong shape, NaN/inf objectives or bad weights.
    """
    return paccet_rank(objectives, weights)[0]


def weighted_sum_scores(objectives: np.ndarray, weights: np.ndarray | None = None,
                        normalize: bool = True) -> np.ndarray:
    """Weighted sum of objectives (the traditional planner and the PaCcET ablation).

    With ``normalize``, each objective is min-max normalized over the candidates,
    ``x_n = (x - min_X) / (max_X - min_X)`` (a constant objective becomes 0), then ``score = w . x_n``.
    Without it, ``score = w . x`` on the raw values (ROS base_local_planner style biases).

    Args:
        objectives: (N, k) objective values, lower is better, finite.
        weights: (k,) non-negative weights (default all ones).
        normalize: Min-max normalize each objective first.

    Returns:
        (N,) scores, lower is better.

    Raises:
        ValueError: On a wrong shape, NaN/inf objectives or bad weights.
    """
    x = _as_matrix(objectives)
    w = _as_weights(weights, x.shape[1])
    if x.shape[0] == 0:
        return np.zeros(0)
    if normalize:
        lo, hi = x.min(axis=0), x.max(axis=0)
        span = hi - lo
        x = np.where(span > 0, (x - lo) / np.where(span > 0, span, 1.0), 0.0)
    return x @ w
