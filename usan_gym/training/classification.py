"""The one classification report of the project: the context CNN's and the formation SVM's metrics.

``usan-gym eval-context --json`` prints it as is (docs/architecture.md, "Stable outputs"), and the
training loops of :mod:`usan_gym.training.context_cnn` and :mod:`usan_gym.training.formation_svm`
store it in their models' metadata.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def class_indices(labels: np.ndarray, classes: Sequence[str], name: str = "labels") -> np.ndarray:
    """Labels (N,) as int64 indices into ``classes``: integer labels as they are, names looked up.

    Raises:
        ValueError: For a label outside ``classes`` (an index out of range or an unknown name), or
            labels that are not 1-D.
    """
    arr = np.asarray(labels)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    n = len(classes)
    if np.issubdtype(arr.dtype, np.integer):
        if len(arr) and (arr.min() < 0 or arr.max() >= n):
            raise ValueError(f"{name} must be class indices in [0, {n}), got [{arr.min()}, {arr.max()}]")
        return arr.astype(np.int64)
    match = arr[:, None] == np.asarray(list(classes), dtype=object)[None, :]  # (N, C)
    known = match.any(axis=1)
    if not known.all():
        raise ValueError(f"{name}: {arr[~known][0]!r} is not one of the classes {list(classes)}")
    return match.argmax(axis=1).astype(np.int64)


def classification_report(y_true: np.ndarray, y_pred: np.ndarray, classes: Sequence[str]) -> dict[str, Any]:
    """Accuracy, per-class precision / recall / F1 / support and the confusion matrix.

    precision = tp / (tp + fp), recall = tp / (tp + fn), F1 = 2 p r / (p + r) (each 0 where its
    denominator is 0); accuracy = sum(tp) / N; confusion[i][j] = samples of true class i predicted as j.

    Args:
        y_true: (N,) true labels: indices into ``classes`` or class names.
        y_pred: (N,) predicted labels, of the same kind.
        classes: Class names, in the order of the rows and columns.

    Returns:
        ``{"accuracy": a, "per_class": {c: {"precision", "recall", "f1", "support"}}, "confusion": [[...]],
        "classes": [...]}``, JSON-ready.

    Raises:
        ValueError: For arrays of different lengths or labels outside ``classes``.
    """
    t, p = class_indices(y_true, classes, "y_true"), class_indices(y_pred, classes, "y_pred")
    if t.shape != p.shape:
        raise ValueError(f"y_true and y_pred must be equal-length 1-D arrays, got {t.shape} and {p.shape}")
    n = len(classes)
    cm = np.bincount(t * n + p, minlength=n * n).reshape(n, n)
    tp = np.diag(cm).astype(np.float64)
    col, row = cm.sum(axis=0), cm.sum(axis=1)
    precision = np.divide(tp, col, out=np.zeros(n), where=col > 0)
    recall = np.divide(tp, row, out=np.zeros(n), where=row > 0)
    denom = precision + recall
    f1 = np.divide(2 * precision * recall, denom, out=np.zeros(n), where=denom > 0)
    return {
        "accuracy": float(tp.sum() / max(len(t), 1)),
        "per_class": {c: {"precision": float(precision[i]), "recall": float(recall[i]), "f1": float(f1[i]),
                          "support": int(row[i])} for i, c in enumerate(classes)},
        "confusion": cm.tolist(),
        "classes": list(classes),
    }
