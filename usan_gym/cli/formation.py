"""``usan-gym train-formation``: train the queue / O-formation SVM on simulator data and write its JSON."""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path
from typing import Any

from usan_gym.agents.formation import MODEL_FILE, MODEL_PACKAGE
from usan_gym.training.formation_svm import train_formation_classifier


def shipped_model_path() -> Path | None:
    """``agents/models/formation_svm.json`` of the source tree, or None outside a source checkout.

    The models package counts as a source tree when the folder two levels up holds ``pyproject.toml``
    (an editable install from the repository), so that retraining refreshes the shipped file.
    """
    folder = Path(str(resources.files(MODEL_PACKAGE)))
    return folder / MODEL_FILE if (folder.parent.parent / "pyproject.toml").is_file() else None


def format_report(metrics: dict[str, Any]) -> str:
    """A precision / recall / F1 table per split and class, with accuracies."""
    lines = [f"{'split':6s} {'class':12s} {'precision':>9s} {'recall':>7s} {'f1':>7s} {'support':>8s}"]
    for split, m in metrics.items():
        for name, row in m["per_class"].items():
            lines.append(f"{split:6s} {name:12s} {row['precision']:9.4f} {row['recall']:7.4f} {row['f1']:7.4f} "
                         f"{row['support']:8d}")
        lines.append(f"{split:6s} {'accuracy':12s} {m['accuracy']:9.4f}")
    return "\n".join(lines)


def cmd_train_formation(args: argparse.Namespace) -> int:
    """Generate formation samples, train, print the metrics table, write the model JSON."""
    out = Path(args.out) if args.out else shipped_model_path()
    if out is None:
        raise ValueError("--out is required outside the source tree (the shipped model folder is read-only)")
    if args.samples < 10:
        raise ValueError(f"--samples must be at least 10, got {args.samples}")
    clf, metrics = train_formation_classifier(args.samples, args.seed, progress=True)
    clf.metadata["command"] = f"usan-gym train-formation --samples {args.samples} --seed {args.seed}"
    print(format_report(metrics))
    print(f"svm: coef {clf.coef.round(4).tolist()} intercept {clf.intercept:.4f}; "
          f"platt A {clf.platt_a:.4f} B {clf.platt_b:.4f}")
    print(f"wrote {clf.save(out)}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``train-formation`` to the CLI's subparsers."""
    p = subparsers.add_parser("train-formation", help="train the queue / O-formation SVM on simulated tracks")
    p.add_argument("--samples", type=int, default=600, help="samples to generate (balanced classes)")
    p.add_argument("--seed", type=int, default=0, help="seed of the data, split and solver")
    p.add_argument("--out", default=None,
                   help="model JSON (default: agents/models/formation_svm.json when run from the source tree)")
    p.set_defaults(func=cmd_train_formation)
