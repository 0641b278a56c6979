"""The one classification report, shared by the context CNN and the formation SVM."""

from __future__ import annotations

import numpy as np
import pytest

from usan_gym.agents.context_cnn import CLASS_NAMES
from usan_gym.training.classification import class_indices, classification_report


def test_classification_report_values() -> None:
    rep = classification_report(np.array([0, 0, 1, 1, 2, 3]), np.array([0, 1, 1, 1, 2, 2]), CLASS_NAMES)
    assert rep["accuracy"] == pytest.approx(4 / 6)
    assert rep["confusion"] == [[1, 1, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 1, 0]]
    a, h, v = rep["per_class"]["art_gallery"], rep["per_class"]["hallway"], rep["per_class"]["vending_machine"]
    assert (a["precision"], a["recall"]) == (1.0, 0.5) and a["f1"] == pytest.approx(2 / 3)
    assert h["precision"] == pytest.approx(2 / 3) and h["recall"] == 1.0
    assert v == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "support": 1}
    assert rep["classes"] == list(CLASS_NAMES)


def test_names_and_indices_give_the_same_report() -> None:
    classes = ("o_formation", "queue")
    t, p = np.array([0, 1, 1, 0, 1]), np.array([0, 1, 0, 0, 1])
    names = classification_report(np.array(classes)[t], np.array(classes)[p], classes)
    assert names == classification_report(t, p, classes)
    assert names["confusion"] == [[2, 0], [1, 2]] and names["per_class"]["queue"]["support"] == 3


def test_the_report_matches_scikit_learn() -> None:
    """What the formation SVM reported before the two reports became one (sklearn.metrics)."""
    from sklearn.metrics import accuracy_score, confusion_matrix, precision_recall_fscore_support

    rng = np.random.default_rng(0)
    t, p = rng.integers(0, 4, 200), rng.integers(0, 4, 200)
    p[:3] = 3  # class 3 predicted
    t[t == 2] = 1  # class 2 never true: its recall and F1 are 0
    rep = classification_report(t, p, CLASS_NAMES)
    prec, rec, f1, sup = precision_recall_fscore_support(t, p, labels=[0, 1, 2, 3], zero_division=0)
    assert rep["accuracy"] == accuracy_score(t, p)
    assert rep["confusion"] == confusion_matrix(t, p, labels=[0, 1, 2, 3]).tolist()
    for i, c in enumerate(CLASS_NAMES):
        row = rep["per_class"][c]
        assert (row["precision"], row["recall"], row["support"]) == (prec[i], rec[i], sup[i])
        assert row["f1"] == pytest.approx(f1[i], rel=1e-12, abs=0)


def test_labels_outside_the_classes_are_refused() -> None:
    with pytest.raises(ValueError, match="not one of the classes"):
        class_indices(np.array(["queue", "line"]), ("o_formation", "queue"))
    with pytest.raises(ValueError, match=r"class indices in \[0, 4\)"):
        classification_report(np.array([0, 4]), np.array([0, 1]), CLASS_NAMES)
    with pytest.raises(ValueError, match="equal-length"):
        classification_report(np.array([0, 1]), np.array([0]), CLASS_NAMES)
    with pytest.raises(ValueError, match="1-D"):
        classification_report(np.zeros((2, 2), int), np.zeros((2, 2), int), CLASS_NAMES)
