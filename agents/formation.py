"""Formation perception from the laser people tracker: grouping, shape features and a linear SVM.

The USAN agent decides whether the people it tracks stand in a *queue* or an *O-formation*
(docs/architecture.md, "Perception"). Three steps, all on robot-frame positions [m]:

1. :func:`group_people`: single-linkage clustering (connected components of the graph that links
   people closer than ``link_distance``).
2. Two rotation- and translation-invariant shape features of one group's positions:
   :func:`circularity` and :func:`linearity`.
3. :class:`FormationClassifier`: standardization, a linear SVM and Platt-scaled confidence.

Why not the paper's formulas: the paper computes circularity as ``4 pi A / P^2`` but its ``P`` is a sum
of distances between consecutive *tracked* points in tracker order, not the perimeter of a closed
shape, so the value depends on the order people were detected in and can exceed 1. Its "linearity" is
the slope of a least-squares line fit ``y = m x + c``: unbounded (a vertical queue has an infinite slope),
and it changes with the robot's heading although the formation does not. Here the circularity uses the
convex hull (a closed polygon independent of order) and the linearity the eigenvalues of the positions'
covariance, both bounded in [0, 1] and invariant to rotation, translation and scale.

This module works from observations only (numpy, scipy and scikit-learn; no simulator imports).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

#: Default single-linkage distance [m]. The simulator's tightest case decides it: a 3-person
#: O-formation of radius 1.2 m (JoinGroup) has neighbours 2 r sin(51 deg) = 1.87 m apart, so 1.6 m
#: would split it; 2.0 m still separates people passing by at a social distance (Hall: 1.2-3.6 m).
LINK_DISTANCE: float = 2.0

#: The two classes, in the order of :attr:`FormationClassifier.classes` (scikit-learn's sorted order).
CLASSES: tuple[str, str] = ("o_formation", "queue")

#: Feature names, in column order.
FEATURES: tuple[str, str] = ("circularity", "linearity")

#: Identifies a saved classifier file, and the version of its layout.
FORMAT_NAME: str = "usan_gym.formation_svm"
FORMAT_VERSION: int = 1

#: Relative tolerance under which points count as collinear (second singular value / first).
COLLINEAR_TOL: float = 1e-9

#: Package holding the shipped model and its file name.
MODEL_PACKAGE: str = "usan_gym.agents.models"
MODEL_FILE: str = "formation_svm.json"


# ---------------------------------------------------------------------------------------- input


def _as_points(points: Any, name: str = "points") -> np.ndarray:
    """Validate an (n, 2) array of finite positions [m]; return it as float64."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (n, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


# ------------------------------------------------------------------------------------- grouping


def group_people(positions: np.ndarray, link_distance: float = LINK_DISTANCE,
                 links: np.ndarray | None = None) -> list[np.ndarray]:
    """Groups of tracked people by single linkage.

    Two people are linked when ``|p_i - p_j| <= link_distance``; a group is a connected component of
    that graph (so a queue with 1 m spacing is one group however long it is). Components come from
    ``scipy.sparse.csgraph.connected_components`` on the (P, P) adjacency matrix.

    Args:
        positions: (P, 2) people positions [m], any frame.
        link_distance: Largest distance between linked neighbours [m], > 0.
        links: Optional (P, P) bool: pairs linked whatever their distance (a remembered group's members).

    Returns:
        One int array of row indices into ``positions`` per group (singletons included), each sorted,
        groups ordered by their smallest index. Empty list for P = 0.

    Raises:
        ValueError: Wrong shape, NaN/inf, a non-positive ``link_distance`` or ``links`` of another shape.
    """
    # lazy: scipy's submodules cost ~0.2 s to import; loaded on first use
    from scipy.sparse.csgraph import connected_components

    pts = _as_points(positions, "positions")
    if not (math.isfinite(link_distance) and link_distance > 0):
        raise ValueError(f"link_distance must be a positive number of metres, got {link_distance}")
    if len(pts) == 0:
        return []
    distance = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    adjacency = distance <= link_distance
    if links is not None:
        if np.shape(links) != adjacency.shape:
            raise ValueError(f"links must have shape {adjacency.shape}, got {np.shape(links)}")
        adjacency |= np.asarray(links, dtype=bool)
    _, labels = connected_components(adjacency, directed=False)
    # Relabel by first occurrence so that groups come out ordered by their smallest member index.
    _, first = np.unique(labels, return_index=True)
    order = np.argsort(first)
    return [np.flatnonzero(labels == lab) for lab in order]


# ------------------------------------------------------------------------------------- features


def _is_collinear(pts: np.ndarray) -> bool:
    """Whether the points lie on one line (or one point): second singular value <= tol * first."""
    centred = pts - pts.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return bool(s[0] == 0.0 or s[-1] <= COLLINEAR_TOL * s[0])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices (h, 2) of the convex hull, counter-clockwise (scipy's Qhull).

    Args:
        points: (n, 2) positions [m].

    Returns:
        The hull polygon; an empty (0, 2) array when n < 3 or the points are collinear.
    """
    # lazy: scipy's submodules cost ~0.2 s to import; loaded on first use
    from scipy.spatial import ConvexHull, QhullError

    pts = _as_points(points)
    if len(pts) < 3 or _is_collinear(pts):
        return np.zeros((0, 2))
    try:
        hull = ConvexHull(pts)
    except QhullError:  # numerically flat input that passed the guard
        return np.zeros((0, 2))
    return pts[hull.vertices]


def polygon_area_perimeter(polygon: np.ndarray) -> tuple[float, float]:
    """Shoelace area and closed perimeter of a simple polygon.

    ``A = |sum_i (x_i y_{i+1} - x_{i+1} y_i)| / 2`` and ``P = sum_i |v_{i+1} - v_i|`` with the index
    taken modulo n (the last vertex joins the first).

    Args:
        polygon: (n, 2) vertices in order [m].

    Returns:
        (A [m^2], P [m]); (0, 0) for an empty polygon.
    """
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    if len(poly) == 0:
        return 0.0, 0.0
    nxt = np.roll(poly, -1, axis=0)
    area = 0.5 * abs(float(np.sum(poly[:, 0] * nxt[:, 1] - nxt[:, 0] * poly[:, 1])))
    perimeter = float(np.sum(np.linalg.norm(nxt - poly, axis=1)))
    return area, perimeter


def circularity(points: np.ndarray) -> float:
    """Isoperimetric quotient of the convex hull: ``4 pi A / P^2``.

    A and P are the shoelace area and closed perimeter of the points' convex hull
    (:func:`polygon_area_perimeter`). 1 for a circle, pi/4 = 0.785 for a square, 0.605 for an equilateral
    triangle, 0 for collinear points or fewer than 3 points. Invariant to rotation, translation, scale
    and the order of the points (unlike the paper's version, see the module docstring).

    Args:
        points: (n, 2) positions of one group [m].

    Returns:
        Circularity in [0, 1].

    Raises:
        ValueError: Wrong shape or NaN/inf.
    """
    area, perimeter = polygon_area_perimeter(convex_hull(points))
    if perimeter <= 0.0:
        return 0.0
    return float(min(4.0 * np.pi * area / perimeter**2, 1.0))


def linearity(points: np.ndarray) -> float:
    """How line-like the points are: ``1 - l2 / l1`` of their 2x2 covariance.

    ``C = (1/n) sum_i (p_i - m)(p_i - m)^T`` with eigenvalues ``l1 >= l2 >= 0``. 1 for points on a line,
    0 for an isotropic spread (a ring of evenly spaced people, a square). Unlike the paper's slope of a
    least-squares fit it is bounded and invariant to rotation, translation and scale. 0 when every point
    coincides (or n < 2: no direction at all).

    Args:
        points: (n, 2) positions of one group [m].

    Returns:
        Linearity in [0, 1].

    Raises:
        ValueError: Wrong shape or NaN/inf.
    """
    pts = _as_points(points)
    if len(pts) < 2:
        return 0.0
    centred = pts - pts.mean(axis=0)
    cov = centred.T @ centred / len(pts)
    l2, l1 = np.linalg.eigvalsh(cov)
    if l1 <= 0.0:
        return 0.0
    return float(np.clip(1.0 - max(l2, 0.0) / l1, 0.0, 1.0))


def formation_features(points: np.ndarray) -> np.ndarray:
    """Feature vector (2,) ``[circularity, linearity]`` of one group (see :data:`FEATURES`)."""
    return np.array([circularity(points), linearity(points)], dtype=np.float64)


def features_of(samples: list[np.ndarray]) -> np.ndarray:
    """Feature matrix (N, 2) of a list of groups, one row per group."""
    return np.array([formation_features(s) for s in samples], dtype=np.float64).reshape(-1, 2)


def leave_one_out(points: np.ndarray) -> np.ndarray:
    """(n, n - 1, 2) subsets of n positions, subset i without point i (in the original order)."""
    pts = _as_points(points)
    n = len(pts)
    keep = ~np.eye(n, dtype=bool)
    return np.broadcast_to(pts, (n, n, 2))[keep].reshape(n, n - 1, 2)


# ---------------------------------------------------------------------------------------- Platt


def _sigmoid(x: np.ndarray) -> np.ndarray:
    """Numerically stable logistic ``1 / (1 + exp(-x))``."""
    x = np.asarray(x, dtype=np.float64)
    out = np.empty_like(x)
    pos = x >= 0
    out[pos] = 1.0 / (1.0 + np.exp(-x[pos]))
    ex = np.exp(x[~pos])
    out[~pos] = ex / (1.0 + ex)
    return out


def fit_platt(decision: np.ndarray, positive: np.ndarray, iterations: int = 100) -> tuple[float, float]:
    """Platt scaling: fit ``P(positive | f) = 1 / (1 + exp(A f + B))`` to decision values f.

    Newton's method with backtracking on the cross-entropy against Platt's smoothed targets
    ``t+ = (N+ + 1) / (N+ + 2)``, ``t- = 1 / (N- + 2)`` (Lin, Lin & Weng 2007), which keeps A and B
    finite even when the classes are perfectly separated.

    Args:
        decision: (N,) SVM decision values.
        positive: (N,) bool, True for the positive class.
        iterations: Most Newton steps.

    Returns:
        (A, B); A < 0 when larger decision values mean the positive class.

    Raises:
        ValueError: Mismatched lengths or a class without samples.
    """
    f = np.asarray(decision, dtype=np.float64).reshape(-1)
    y = np.asarray(positive, dtype=bool).reshape(-1)
    if len(f) != len(y):
        raise ValueError(f"decision ({len(f)}) and positive ({len(y)}) differ in length")
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        raise ValueError("Platt scaling needs samples of both classes")
    t = np.where(y, (n_pos + 1.0) / (n_pos + 2.0), 1.0 / (n_neg + 2.0))
    params = np.array([0.0, math.log((n_neg + 1.0) / (n_pos + 1.0))])

    def loss(ab: np.ndarray) -> float:
        z = ab[0] * f + ab[1]  # p = sigmoid(-z)
        return float(np.sum(t * np.logaddexp(0.0, z) + (1.0 - t) * np.logaddexp(0.0, -z)))

    current = loss(params)
    for _ in range(iterations):
        p = _sigmoid(-(params[0] * f + params[1]))
        d = t - p  # dL/dz
        grad = np.array([np.sum(d * f), np.sum(d)])
        w = p * (1.0 - p)
        hess = np.array([[np.sum(w * f * f), np.sum(w * f)], [np.sum(w * f), np.sum(w)]]) + 1e-12 * np.eye(2)
        if np.max(np.abs(grad)) < 1e-8:
            break
        step = np.linalg.solve(hess, -grad)
        scale = 1.0
        while scale > 1e-10:
            candidate = params + scale * step
            value = loss(candidate)
            if value < current + 1e-4 * scale * float(grad @ step):
                params, current = candidate, value
                break
            scale *= 0.5
        else:
            break
    return float(params[0]), float(params[1])


# ----------------------------------------------------------------------------------- classifier


def _reject_constant(name: str) -> float:
    """JSON hook: NaN / Infinity are not valid model numbers."""
    raise ValueError(f"non-finite constant {name}")


def _number(value: Any, name: str) -> float:
    """A finite float from a JSON value, else ValueError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"formation model field {name!r} must be a finite number, got {value!r}")
    return float(value)


def _vector(value: Any, name: str, length: int) -> np.ndarray:
    """A finite float vector of a given length from a JSON list, else ValueError."""
    if not isinstance(value, list) or len(value) != length:
        raise ValueError(f"formation model field {name!r} must be a list of {length} numbers, got {value!r}")
    arr = np.array([_number(v, f"{name}[{i}]") for i, v in enumerate(value)], dtype=np.float64)
    return arr


class FormationClassifier:
    """Queue vs O-formation from one group's positions: scaler + linear SVM + Platt confidence.

    With features x = [circularity, linearity] (:func:`formation_features`), the standardized
    ``z = (x - mean) / scale``, the decision value ``f = w . z + b`` and
    ``P(classes[1]) = 1 / (1 + exp(A f + B))``. The label is ``classes[1]`` ("queue") when f > 0.

    Attributes:
        mean: (2,) feature means of the training set.
        scale: (2,) feature standard deviations of the training set (> 0).
        coef: (2,) SVM weights w on the standardized features.
        intercept: SVM bias b.
        platt_a: Platt slope A.
        platt_b: Platt offset B.
        classes: (negative, positive) class names.
        metadata: Free JSON-compatible information (metrics, seed, generator version, command).
    """

    def __init__(self, mean: np.ndarray, scale: np.ndarray, coef: np.ndarray, intercept: float,
                 platt_a: float, platt_b: float, classes: tuple[str, str] = CLASSES,
                 metadata: Mapping[str, Any] | None = None) -> None:
        """Create a classifier from its parameters (see the class docstring); validates them."""
        self.mean = _vector(list(np.asarray(mean, dtype=float).reshape(-1)), "scaler_mean", 2)
        self.scale = _vector(list(np.asarray(scale, dtype=float).reshape(-1)), "scaler_scale", 2)
        if np.any(self.scale <= 0):
            raise ValueError(f"formation model scaler_scale must be positive, got {self.scale.tolist()}")
        self.coef = _vector(list(np.asarray(coef, dtype=float).reshape(-1)), "coef", 2)
        self.intercept = _number(float(intercept), "intercept")
        self.platt_a = _number(float(platt_a), "platt_a")
        self.platt_b = _number(float(platt_b), "platt_b")
        if tuple(classes) != CLASSES:
            raise ValueError(f"formation model classes must be {list(CLASSES)}, got {list(classes)}")
        self.classes: tuple[str, str] = CLASSES
        self.metadata: dict[str, Any] = dict(metadata or {})

    # ------------------------------------------------------------------------------- training
    @classmethod
    def fit(cls, features: np.ndarray, labels: np.ndarray, seed: int = 0, c: float = 1.0,
            metadata: Mapping[str, Any] | None = None) -> FormationClassifier:
        """Train on a feature matrix.

        ``sklearn.preprocessing.StandardScaler`` then ``sklearn.svm.LinearSVC(C=c)``; Platt's A, B are
        fitted (:func:`fit_platt`) to 5-fold cross-validated decision values so that the confidence is
        not fitted to the SVM's own training margins.

        Args:
            features: (N, 2) rows [circularity, linearity].
            labels: (N,) class names from :data:`CLASSES`.
            seed: Seed of the SVM solver and the cross-validation folds.
            c: SVM regularization constant C.
            metadata: Stored with the model.

        Returns:
            The trained classifier.

        Raises:
            ValueError: Bad shapes, NaN, unknown labels or a missing class.
        """
        # lazy: scikit-learn costs ~0.5 s to import; only fitting needs it
        from sklearn.model_selection import StratifiedKFold, cross_val_predict
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.svm import LinearSVC

        x = np.asarray(features, dtype=np.float64)
        y = np.asarray(labels)
        if x.ndim != 2 or x.shape[1] != 2 or len(x) != len(y):
            raise ValueError(f"features must be (N, 2) with N labels, got {x.shape} and {y.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("features contain NaN or inf")
        unknown = sorted(set(y.tolist()) - set(CLASSES))
        if unknown or len(set(y.tolist())) != 2:
            raise ValueError(f"labels must cover exactly {list(CLASSES)}, got {sorted(set(y.tolist()))}")
        positive = y == CLASSES[1]

        def model() -> Any:
            return make_pipeline(StandardScaler(), LinearSVC(C=c, random_state=seed, max_iter=10000))

        folds = StratifiedKFold(n_splits=min(5, int(positive.sum()), int((~positive).sum())), shuffle=True,
                                random_state=seed)
        cv_decision = cross_val_predict(model(), x, positive, cv=folds, method="decision_function")
        a, b = fit_platt(cv_decision, positive)
        pipe = model().fit(x, positive)
        scaler, svm = pipe[0], pipe[1]
        return cls(scaler.mean_, scaler.scale_, svm.coef_.reshape(-1), float(svm.intercept_[0]), a, b,
                   CLASSES, metadata)

    # ------------------------------------------------------------------------------- inference
    def decision_values(self, features: np.ndarray) -> np.ndarray:
        """SVM decision values ``f = w . (x - mean) / scale + b`` for a feature matrix (N, 2)."""
        x = np.asarray(features, dtype=np.float64).reshape(-1, 2)
        return ((x - self.mean) / self.scale) @ self.coef + self.intercept

    def proba_from_features(self, features: np.ndarray) -> np.ndarray:
        """(N, 2) probabilities of ``classes`` (columns) for a feature matrix (N, 2)."""
        p_pos = _sigmoid(-(self.platt_a * self.decision_values(features) + self.platt_b))
        return np.stack([1.0 - p_pos, p_pos], axis=1)

    def predict_features(self, features: np.ndarray) -> np.ndarray:
        """(N,) class names for a feature matrix (N, 2) (the sign of the decision value)."""
        return np.where(self.decision_values(features) > 0.0, self.classes[1], self.classes[0])

    @staticmethod
    def _group_features(points: np.ndarray) -> np.ndarray:
        pts = _as_points(points)
        if len(pts) < 2:
            raise ValueError(f"a formation needs at least 2 positions, got {len(pts)}")
        return formation_features(pts)[None, :]

    def predict(self, points: np.ndarray) -> str:
        """``"queue"`` or ``"o_formation"`` for one group's (n >= 2, 2) positions [m]."""
        return str(self.predict_features(self._group_features(points))[0])

    def predict_proba(self, points: np.ndarray) -> dict[str, float]:
        """Calibrated probabilities ``{"o_formation": p, "queue": 1 - p}`` for one group's positions."""
        proba = self.proba_from_features(self._group_features(points))[0]
        return {name: float(p) for name, p in zip(self.classes, proba, strict=True)}

    def decision(self, points: np.ndarray) -> tuple[str, float]:
        """(label, confidence): the SVM's label and the calibrated probability of that label."""
        feats = self._group_features(points)
        label = str(self.predict_features(feats)[0])
        proba = self.proba_from_features(feats)[0]
        return label, float(proba[self.classes.index(label)])

    # ------------------------------------------------------------------------------- storage
    def to_dict(self) -> dict[str, Any]:
        """The model as JSON-compatible numbers (see :meth:`save`)."""
        return {
            "format": FORMAT_NAME, "format_version": FORMAT_VERSION, "features": list(FEATURES),
            "classes": list(self.classes), "scaler_mean": self.mean.tolist(), "scaler_scale": self.scale.tolist(),
            "coef": self.coef.tolist(), "intercept": self.intercept, "platt_a": self.platt_a,
            "platt_b": self.platt_b, "metadata": self.metadata,
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "formation model") -> FormationClassifier:
        """Rebuild a classifier from :meth:`to_dict` output; ValueError for anything inconsistent."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: expected a JSON object, got {type(data).__name__}")
        if data.get("format") != FORMAT_NAME:
            raise ValueError(f"{source}: not a formation SVM file (format {data.get('format')!r})")
        if data.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{source}: format_version {data.get('format_version')!r} is not supported "
                             f"(this code reads {FORMAT_VERSION}); retrain with `usan-gym train-formation`")
        if data.get("features") != list(FEATURES):
            raise ValueError(f"{source}: features {data.get('features')!r} differ from {list(FEATURES)}")
        required = ("classes", "scaler_mean", "scaler_scale", "coef", "intercept", "platt_a", "platt_b")
        missing = [k for k in required if k not in data]
        if missing:
            raise ValueError(f"{source}: missing field(s) {missing}")
        classes = data["classes"]
        if not isinstance(classes, list) or tuple(classes) != CLASSES:
            raise ValueError(f"{source}: classes must be {list(CLASSES)}, got {classes!r}")
        metadata = data.get("metadata", {})
        if not isinstance(metadata, dict):
            raise ValueError(f"{source}: metadata must be an object")
        return cls(_vector(data["scaler_mean"], "scaler_mean", 2), _vector(data["scaler_scale"], "scaler_scale", 2),
                   _vector(data["coef"], "coef", 2), _number(data["intercept"], "intercept"),
                   _number(data["platt_a"], "platt_a"), _number(data["platt_b"], "platt_b"), CLASSES, metadata)

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON (plain numbers, no pickle); returns the path."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
        return out

    @classmethod
    def loads(cls, text: str, source: str = "formation model") -> FormationClassifier:
        """Parse a model from JSON text; ValueError for corrupt or incompatible content."""
        try:
            data = json.loads(text, parse_constant=_reject_constant)
        except ValueError as err:  # json.JSONDecodeError is a ValueError
            raise ValueError(f"{source}: corrupt JSON ({err})") from err
        return cls.from_dict(data, source)

    @classmethod
    def load(cls, path: str | Path) -> FormationClassifier:
        """Read a model written by :meth:`save`.

        Raises:
            FileNotFoundError: No such file.
            ValueError: Corrupt JSON, another format, another version, or bad numbers.
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError as err:
            raise ValueError(f"{p}: not a UTF-8 JSON file") from err
        return cls.loads(text, str(p))

    @classmethod
    def pretrained(cls) -> FormationClassifier:
        """The shipped model ``usan_gym/agents/models/formation_svm.json`` (see formation_svm.md)."""
        resource = resources.files(MODEL_PACKAGE).joinpath(MODEL_FILE)
        return cls.loads(resource.read_text(encoding="utf-8"), f"{MODEL_PACKAGE}/{MODEL_FILE}")


def queue_core(classifier: FormationClassifier, points: np.ndarray, confidence: float, max_outliers: int = 1,
               min_size: int = 3) -> np.ndarray | None:
    """The queue inside a cluster that also holds a few other people, or None.

    Single linkage puts everyone within the link distance of a queue member into the queue's cluster: a
    passer-by slowing down beside the line, a served person walking off, a newcomer stopping behind the
    tail. One such person off the line turns the cluster's convex hull from a sliver into a triangle,
    and the SVM, which reads mainly the circularity, calls it an O-formation. An O-formation stays one
    whatever member is left out (its remaining members still span an arc), so the robust reading is: if
    the whole cluster is not a confident queue, drop ``k = 1 .. max_outliers`` people greedily, each time
    the one whose removal gives the most confident queue, and accept the first subset of at least
    ``min_size`` people that the SVM calls a queue with at least ``confidence``.

    Args:
        classifier: The formation SVM.
        points: (n, 2) positions of one cluster [m].
        confidence: Calibrated queue probability the subset needs, in (0, 1].
        max_outliers: Most people dropped, >= 0.
        min_size: Fewest people a queue keeps, >= 2.

    Returns:
        The queue's (m, 2) positions (in the input order), or None: no queue with at most
        ``max_outliers`` people removed.
    """
    pts = _as_points(points)
    for _ in range(max_outliers):
        if len(pts) - 1 < min_size:
            return None
        subsets = leave_one_out(pts)
        p_queue = classifier.proba_from_features(features_of(list(subsets)))[:, 1]
        best = int(np.argmax(p_queue))
        pts = subsets[best]
        if p_queue[best] >= confidence:
            return pts
    return None
