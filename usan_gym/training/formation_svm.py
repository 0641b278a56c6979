"""Training of the queue / O-formation SVM on simulated tracks (``usan-gym train-formation``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from usan_gym.agents.formation import CLASSES, FormationClassifier, features_of
from usan_gym.datasets.formations import GENERATOR_VERSION, generate_formations, stratified_split
from usan_gym.training.classification import classification_report


def train_formation_classifier(n_samples: int = 600, seed: int = 0, test_fraction: float = 0.2,
                               progress: bool = False) -> tuple[FormationClassifier, dict[str, Any]]:
    """Generate data, split 80/20 (stratified), fit the classifier on train, measure train and test.

    Returns:
        (FormationClassifier with the metrics in its metadata, {"train": report, "test": report}), each
        report a :func:`usan_gym.training.classification.classification_report`.
    """
    data = generate_formations(n_samples, seed, progress)
    train, test = stratified_split(data.labels, test_fraction, seed)
    x = features_of(data.samples)
    clf = FormationClassifier.fit(x[train], data.labels[train], seed=seed)
    metrics = {
        "train": classification_report(data.labels[train], clf.predict_features(x[train]), CLASSES),
        "test": classification_report(data.labels[test], clf.predict_features(x[test]), CLASSES),
    }
    clf.metadata.update({
        "seed": seed, "samples": n_samples, "train_samples": len(train), "test_samples": len(test),
        "generator_version": GENERATOR_VERSION, "class_counts": {c: int(np.sum(data.labels == c)) for c in CLASSES},
        "metrics": metrics,
    })
    return clf, metrics
