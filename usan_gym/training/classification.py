"""Classification metrics shared by the training loops of the context CNN and the formation SVM."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def classification_metrics(y_true: np.ndarray, y_pred: np.ndarray, classes: Sequence[str]) -> dict[str, Any]:
    """Accuracy and per-class precision, recall, F1 and support (``sklearn.metrics``).

    Returns:
        ``{"accuracy": a, "per_class": {c: {"precision", "recall", "f1", "support"}}, "confusion": [[...]],
        "classes": [...]}`` (confusion rows = true class, columns = predicted, in ``classes`` order).
    """
    # lazy: scikit-learn costs ~0.5 s to import; only fitting needs it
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
