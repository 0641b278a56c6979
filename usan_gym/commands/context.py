"""CLI for the visual context CNN: ``dataset images``, ``train-context``, ``eval-context``.

* ``usan-gym dataset images --per-class N --size 64 --split train --seed S --out DIR`` renders a dataset
  (format: :mod:`usan_gym.image_dataset`);
* ``usan-gym train-context --data DIR --epochs E --seed S --out FILE`` trains the paper's CNN on
  ``DIR/train`` with early stopping on ``DIR/val`` (or on ``--train`` / ``--val`` folders);
* ``usan-gym eval-context [--model FILE] --data DIR [--json]`` prints the paper's Table II layout
  (precision, recall, F1 per class, overall accuracy) and saves a confusion-matrix PNG.

Also the measurements used by the bench and the model card: :func:`cnn_inference_ms` and
:func:`measure_flicker`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np


# ----------------------------------------------------------------------------- registration
def _dataset_subparsers(sub: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """The sub-subparsers of ``dataset``, created here or reused when another module made ``dataset``."""
    existing = sub.choices.get("dataset")
    if existing is not None:
        for action in existing._actions:
            if isinstance(action, argparse._SubParsersAction):
                return action
        raise ValueError("a 'dataset' command without subcommands is registered already")
    parser = sub.add_parser("dataset", help="generate datasets from the simulator")
    return parser.add_subparsers(dest="dataset_kind", required=True)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dataset images``, ``train-context`` and ``eval-context`` to the ``usan-gym`` parser."""
    from usan_gym.image_dataset import SPLITS

    images = _dataset_subparsers(sub).add_parser(
        "images", help="render robot-camera images of the visual contexts (NPZ + manifest.json)")
    images.add_argument("--per-class", type=int, required=True, help="images per class")
    images.add_argument("--size", type=int, default=64, help="square image side [px]")
    images.add_argument("--split", choices=SPLITS, required=True)
    images.add_argument("--seed", type=int, default=0, help="dataset seed in [0, 999]")
    images.add_argument("--poses-per-reset", type=int, default=4, help="images per class and world")
    images.add_argument("--out", required=True, help="output folder")
    images.set_defaults(func=cmd_dataset_images)

    train = sub.add_parser("train-context", help="train the visual context CNN")
    train.add_argument("--data", default=None, help="folder with train/ and val/ datasets")
    train.add_argument("--train", default=None, help="training dataset folder (default DATA/train)")
    train.add_argument("--val", default=None, help="validation dataset folder (default DATA/val)")
    train.add_argument("--epochs", type=int, default=30)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--batch-size", type=int, default=64)
    train.add_argument("--lr", type=float, default=1e-3)
    train.add_argument("--patience", type=int, default=8, help="early-stopping patience [epochs]")
    train.add_argument("--lr-patience", type=int, default=3,
                       help="halve the learning rate after this many epochs without a better val accuracy (0 = off)")
    train.add_argument("--dropout", type=float, default=0.25)
    train.add_argument("--color-jitter", type=float, default=0.2,
                       help="brightness and contrast jitter (0 = the paper's geometric augmentation only)")
    train.add_argument("--saturation-jitter", type=float, default=0.0, help="saturation jitter (0 = off)")
    train.add_argument("--channel-shuffle", type=float, default=0.0,
                       help="probability of a random RGB channel permutation per image (0 = off)")
    train.add_argument("--max-minutes", type=float, default=None,
                       help="wall-clock budget: stop after the epoch that passes it (the best epoch is kept)")
    train.add_argument("--init", default=None,
                       help="start from this checkpoint's weights (continue a run; same input size and fc)")
    train.add_argument("--out", required=True, help="checkpoint file (.pt); a .json with the metrics is written too")
    train.set_defaults(func=cmd_train_context)

    ev = sub.add_parser("eval-context", help="Table II (precision / recall / F1) and confusion matrix")
    ev.add_argument("--model", default=None, help="checkpoint (default: the shipped model)")
    ev.add_argument("--data", required=True, help="dataset folder")
    ev.add_argument("--png", default=None, help="confusion-matrix PNG (default DATA/confusion.png)")
    ev.add_argument("--title", default=None, help="figure title")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.set_defaults(func=cmd_eval_context)


# ----------------------------------------------------------------------------- handlers
def cmd_dataset_images(args: argparse.Namespace) -> int:
    """Render and save an image dataset."""
    from usan_gym.image_dataset import generate_images, save_dataset

    t0 = time.perf_counter()
    ds = generate_images(args.split, args.per_class, size=args.size, seed=args.seed,
                         poses_per_reset=args.poses_per_reset, progress=True)
    out = save_dataset(ds, args.out)
    counts = ", ".join(f"{c} {n}" for c, n in ds.manifest["counts"].items())
    print(f"wrote {len(ds)} images ({counts}) of split {args.split} to {out} in {time.perf_counter() - t0:.1f} s")
    return 0


def cmd_train_context(args: argparse.Namespace) -> int:
    """Train the CNN and write the checkpoint plus a JSON with its metrics and history."""
    from usan_gym.agents.context_cnn import Augmentation, evaluate, load_checkpoint, save_checkpoint, train_context
    from usan_gym.image_dataset import load_dataset

    if args.data is None and (args.train is None or args.val is None):
        raise ValueError("train-context needs --data DIR (with train/ and val/) or both --train and --val")
    train_dir = Path(args.train or Path(args.data) / "train")
    val_dir = Path(args.val or Path(args.data) / "val")
    train, val = load_dataset(train_dir), load_dataset(val_dir)
    init = None
    if args.init is not None:
        init, init_meta = load_checkpoint(args.init, input_size=int(train.images.shape[1]))
        if Path(args.init).resolve() == Path(args.out).resolve():
            raise ValueError(f"--init and --out are the same file ({args.out}); write the continued run elsewhere")
    t0 = time.perf_counter()
    aug = Augmentation(brightness=args.color_jitter, contrast=args.color_jitter, saturation=args.saturation_jitter,
                       channel_shuffle=args.channel_shuffle)
    result = train_context(train.images, train.labels, val.images, val.labels, epochs=args.epochs, seed=args.seed,
                           batch_size=args.batch_size, lr=args.lr, patience=args.patience, dropout=args.dropout,
                           augmentation=aug, progress=True, lr_patience=args.lr_patience, init=init,
                           on_best=lambda m, meta: save_checkpoint(m, meta, args.out),
                           max_seconds=None if args.max_minutes is None else 60.0 * args.max_minutes)
    wall = time.perf_counter() - t0
    meta = result.meta
    meta["train_wall_clock_s"] = round(wall, 1)
    meta["lr_patience"] = args.lr_patience
    if init is not None:
        meta["init"] = {"checkpoint": str(args.init), "seed": init_meta.get("seed"), "epochs": init_meta.get("epochs"),
                        "best_epoch": init_meta.get("best_epoch"),
                        "val_accuracy": init_meta.get("metrics", {}).get("val_accuracy")}
    meta["data"] = {"train": str(train_dir), "val": str(val_dir), "train_size": len(train), "val_size": len(val)}
    meta["metrics"]["val"] = evaluate(result.model, val.images, val.labels)
    out = save_checkpoint(result.model, meta, args.out)
    out.with_suffix(".json").write_text(json.dumps({"meta": meta, "history": result.history}, indent=2) + "\n")
    for h in result.history:
        print(f"epoch {h['epoch']:3d}  loss {h['loss']:.4f}  train acc {h['train_accuracy']:.4f}  "
              f"val acc {h['val_accuracy']:.4f}")
    print(f"best epoch {meta['best_epoch']} val accuracy {meta['metrics']['val_accuracy']:.4f}; "
          f"{wall:.0f} s; wrote {out} and {out.with_suffix('.json')}")
    return 0


def cmd_eval_context(args: argparse.Namespace) -> int:
    """Evaluate a checkpoint on a dataset: Table II, confusion matrix PNG, optional JSON."""
    from usan_gym.agents.context_cnn import default_model_path, evaluate, load_checkpoint
    from usan_gym.image_dataset import load_dataset

    model_path = Path(args.model) if args.model else default_model_path()
    model, _ = load_checkpoint(model_path)
    ds = load_dataset(args.data)
    report = evaluate(model, ds.images, ds.labels)
    png = Path(args.png) if args.png else Path(args.data) / "confusion.png"
    title = args.title or f"{ds.manifest.get('split', Path(args.data).name)} ({len(ds)} images)"
    save_confusion_png(report, png, title)
    if args.json:
        print(json.dumps({k: report[k] for k in ("accuracy", "per_class", "confusion", "classes")}, indent=2))
        return 0
    print(format_table(report, title))
    print(f"wrote {png}")
    return 0


# ----------------------------------------------------------------------------- output
def format_table(report: dict[str, Any], title: str = "") -> str:
    """The paper's Table II layout: class, precision, recall, F1 (and support), then the accuracy."""
    lines = [title] if title else []
    lines.append(f"{'Class':18s} {'Precision':>9s} {'Recall':>7s} {'F1-Score':>8s} {'Support':>8s}")
    for c, m in report["per_class"].items():
        lines.append(f"{c:18s} {m['precision']:9.3f} {m['recall']:7.3f} {m['f1']:8.3f} {m['support']:8d}")
    lines.append(f"{'accuracy':18s} {report['accuracy']:9.4f}")
    return "\n".join(lines)


def save_confusion_png(report: dict[str, Any], path: str | Path, title: str = "") -> Path:
    """Confusion matrix as row percentages (C_ij = % of class i predicted as j), like the paper's figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cm = np.asarray(report["confusion"], dtype=np.float64)
    pct = 100.0 * cm / np.maximum(cm.sum(axis=1, keepdims=True), 1.0)
    classes = report["classes"]
    fig, ax = plt.subplots(figsize=(5.2, 4.6), dpi=110)
    ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
    for i, j in np.ndindex(pct.shape):
        ax.text(j, i, f"{pct[i, j]:.1f}%", ha="center", va="center", color="white" if pct[i, j] > 55 else "black")
    ticks = np.arange(len(classes))
    ax.set_xticks(ticks, [c.replace("_", "\n") for c in classes])
    ax.set_yticks(ticks, [c.replace("_", "\n") for c in classes])
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(f"{title}\naccuracy {100 * report['accuracy']:.2f}%" if title else
                 f"accuracy {100 * report['accuracy']:.2f}%")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


# ----------------------------------------------------------------------------- measurements
def cnn_inference_ms(size: int = 64, repeats: int = 50, model: Any = None) -> float:
    """Median per-frame latency [ms] of the context CNN at batch 1 on one CPU thread.

    Args:
        size: Input side [px] (a multiple of 8); an untrained network of that size is timed unless
            ``model`` is given (the cost does not depend on the weights).
        repeats: Timed forward passes (after 5 warm-up passes).
        model: Optional :class:`usan_gym.agents.context_cnn.ContextCNN` to time instead.
    """
    import torch

    from usan_gym.agents.context_cnn import ContextCNN

    net = (model if model is not None else ContextCNN(size)).eval()
    x = torch.rand(1, 3, net.input_size, net.input_size, generator=torch.Generator().manual_seed(0))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        times = []
        with torch.no_grad():
            for k in range(5 + repeats):
                t0 = time.perf_counter()
                net(x)
                if k >= 5:
                    times.append(1000.0 * (time.perf_counter() - t0))
    finally:
        torch.set_num_threads(threads)
    return float(statistics.median(times))


def goal_seeking_action(obs: dict[str, np.ndarray], limits: Any) -> np.ndarray:
    """A simple controller towards the ``goal`` observation: omega = 1.5 * bearing, v = 0.5 max(0, cos b).

    Returns the normalized action (2,) (see :meth:`usan_gym.types.RobotLimits.normalize`).
    """
    _, bearing = float(obs["goal"][0]), float(obs["goal"][1])
    omega = float(np.clip(1.5 * bearing, -limits.omega_max, limits.omega_max))
    v = 0.5 * max(0.0, float(np.cos(bearing)))
    return limits.normalize(v, omega)


def _held_labels(leaders: np.ndarray, hold: int) -> np.ndarray:
    """One episode's leading classes through a fresh :class:`usan_gym.agents.context_cnn.LabelHold`."""
    from usan_gym.agents.context_cnn import LabelHold

    label_hold = LabelHold(hold)
    return np.array([label_hold.update(int(k)) for k in leaders], dtype=np.int64)


def measure_flicker(steps: int = 1000, seed: int = 0, windows: tuple[int, ...] = (5,),
                    model_path: str | Path | None = None, progress: bool = False,
                    hold: int = 3) -> dict[str, Any]:
    """Drive the MultiContext tour with :func:`goal_seeking_action` and classify every frame.

    Episodes that end (collision, success) are followed by a reset with the next seed until ``steps``
    frames are classified. Flicker = label changes per minute (:func:`flicker_per_minute`), raw and with
    the rolling mean over each of ``windows`` frames (restarted per episode, as
    ``ContextClassifier.reset()`` does), and each of those with the label held for ``hold`` frames
    (:class:`usan_gym.agents.context_cnn.LabelHold`); accuracy against ``info["visual_context"]``.

    Returns:
        {"steps", "seconds", "seed", "episodes", "flicker_raw_per_min", "flicker_truth_per_min",
        "accuracy_raw", "recall_raw": {class: share of its frames labelled right} (classes the drive
        visits), "smoothed": {window: {"flicker_per_min", "accuracy", "held_flicker_per_min", "held_accuracy"}}}.
    """
    import gymnasium as gym
    from tqdm import tqdm

    import usan_gym  # noqa: F401 - registers the envs
    from usan_gym.agents.context_cnn import (
        CLASS_NAMES,
        ContextClassifier,
        flicker_per_minute,
        rolling_mean,
    )

    clf = ContextClassifier.pretrained(window=1, path=model_path)
    env = gym.make("usan/MultiContext-v0")
    probs, truth, episode_starts = [], [], []
    try:
        obs, info = env.reset(seed=seed)
        for _ in tqdm(range(steps), desc="flicker", unit="step", disable=not progress):
            probs.append(clf.probabilities(obs["image"]))
            truth.append(CLASS_NAMES.index(info["visual_context"]))
            obs, _, terminated, truncated, info = env.step(goal_seeking_action(obs, env.unwrapped.limits))
            if terminated or truncated:
                episode_starts.append(len(probs))
                obs, info = env.reset(seed=seed + len(episode_starts))
        dt = env.unwrapped.dt
    finally:
        env.close()
    p, y = np.asarray(probs), np.asarray(truth)
    raw = p.argmax(axis=1)
    bounds = [0, *episode_starts, len(p)]
    smoothed = {}
    episodes = [(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]
    for w in windows:
        lab = np.concatenate([rolling_mean(p[a:b], w) for a, b in episodes]).argmax(axis=1)
        held = np.concatenate([_held_labels(lab[a:b], hold) for a, b in episodes])
        smoothed[str(w)] = {"flicker_per_min": flicker_per_minute(lab, dt), "accuracy": float(np.mean(lab == y)),
                            "held_flicker_per_min": flicker_per_minute(held, dt),
                            "held_accuracy": float(np.mean(held == y))}
    return {
        "steps": int(len(p)), "seconds": float(len(p) * dt), "seed": int(seed), "episodes": len(episode_starts) + 1,
        "flicker_raw_per_min": flicker_per_minute(raw, dt), "flicker_truth_per_min": flicker_per_minute(y, dt),
        "accuracy_raw": float(np.mean(raw == y)), "smoothed": smoothed,
        "recall_raw": {CLASS_NAMES[c]: float(np.mean(raw[y == c] == c)) for c in np.unique(y)},
    }
