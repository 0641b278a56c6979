"""CLI for the visual context CNN: ``dataset images``, ``train-context``, ``eval-context``.

* ``usan-gym dataset images --per-class N --size 64 --split train --seed S --out DIR`` renders a dataset
  (:mod:`usan_gym.datasets.images`; format: :mod:`usan_gym.datasets.image_store`);
* ``usan-gym dataset drive-frames --goal-seeker N --dwa N --usan N --seed S --out DIR`` records the frames
  of agents' drives, labelled with the region's context (:mod:`usan_gym.datasets.drive_frames`);
* ``usan-gym train-context --data DIR --epochs E --seed S --out FILE`` trains the paper's CNN on
  ``DIR/train`` with early stopping on ``DIR/val`` (or on ``--train`` / ``--val`` folders;
  :mod:`usan_gym.training.context_cnn`);
* ``usan-gym eval-context [--model FILE] --data DIR [DIR ...] [--json] [--confidence-edges P ...]`` prints the paper's
  Table II layout (precision, recall, F1 per class, overall accuracy) and saves a confusion-matrix PNG (with
  edges, also the counts by label and confidence bin that the context filter reads); with ``--tune-filter`` on
  a drive-frames set it chooses the filter's confidence edges, evidence weight and doorway model instead, and
  with ``--replay-filter [--config FILE]`` it replays that filter on the recorded frames and scores it as
  ``--drive`` does (:func:`usan_gym.experiments.perception.replay_context_filter`);
* ``usan-gym eval-context --drive [--envs ...] [--drivers ...] [--episodes N] [--seed S] [--json]`` drives
  episodes (development seeds 500000..) and scores every CNN frame raw and after the context filter
  (:func:`usan_gym.experiments.perception.measure_drive_context`).

The handlers parse and print; torch loads only when a handler runs (the library modules import it
inside their functions), so ``usan-gym --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from usan_gym.agent import SensorSpec
from usan_gym.agents.context_cnn import CLASS_NAMES, default_model_path, load_checkpoint, predict_probabilities
from usan_gym.agents.context_filter import check_confidence_edges, confidence_confusion
from usan_gym.agents.selector import load_selector_config
from usan_gym.datasets.drive_frames import DRIVE_ENVS, DriveFramesConfig, generate_drive_frames
from usan_gym.datasets.image_store import concat_datasets, load_dataset, save_dataset
from usan_gym.datasets.images import SPLITS, ImageDatasetConfig, generate_images
from usan_gym.experiments.filter_tuning import tune_context_filter
from usan_gym.experiments.perception import (
    DRIVE_EVAL_ENVS,
    DRIVE_EVAL_SEED,
    DRIVERS,
    measure_drive_context,
    replay_context_filter,
)
from usan_gym.experiments.plots import save_confusion_png
from usan_gym.training.classification import classification_report
from usan_gym.training.context_cnn import Augmentation, ContextTrainConfig, train_context_files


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
    images = _dataset_subparsers(sub).add_parser(
        "images", help="render robot-camera images of the visual contexts (NPZ + manifest.json)")
    images.add_argument("--per-class", type=int, required=True, help="images per class")
    images.add_argument("--size", type=int, default=64, help="square image side [px]")
    images.add_argument("--split", choices=SPLITS, required=True)
    images.add_argument("--seed", type=int, default=0, help="dataset seed in [0, 999]")
    images.add_argument("--poses-per-reset", type=int, default=4, help="images per class and world")
    images.add_argument("--landmark-restyle", type=float, default=0.0,
                        help="train split: share of worlds whose artworks / machines get training wall styles")
    images.add_argument("--out", required=True, help="output folder")
    images.set_defaults(func=cmd_dataset_images)

    drive = _dataset_subparsers(sub).add_parser(
        "drive-frames", help="record camera frames of agents' drives, labelled with the region's context")
    drive.add_argument("--goal-seeker", type=int, default=0, help="episodes per env of the goal-seeker")
    drive.add_argument("--dwa", type=int, default=0, help="episodes per env of DWA")
    drive.add_argument("--usan", type=int, default=0, help="episodes per env of the USAN agent")
    drive.add_argument("--envs", nargs="+", default=list(DRIVE_ENVS), choices=DRIVE_ENVS, help="env ids driven")
    drive.add_argument("--seed", type=int, default=0, help="dataset seed in [0, 999]")
    drive.add_argument("--frame-every", type=int, default=2, help="one frame every N control steps")
    drive.add_argument("--max-steps", type=int, default=400, help="most control steps per episode")
    drive.add_argument("--size", type=int, default=64, help="square image side [px]")
    drive.add_argument("--out", required=True, help="output folder")
    drive.set_defaults(func=cmd_dataset_drive_frames)

    train = sub.add_parser("train-context", help="train the visual context CNN")
    train.add_argument("--data", default=None, help="folder with train/ and val/ datasets")
    train.add_argument("--train", nargs="+", default=None,
                       help="training dataset folder(s), curated splits and drive frames (default DATA/train)")
    train.add_argument("--val", nargs="+", default=None, help="validation dataset folder(s) (default DATA/val)")
    train.add_argument("--threads", type=int, default=2, help="torch threads")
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
    bare = train.add_mutually_exclusive_group()
    bare.add_argument("--drop-bare-views", action="store_true",
                      help="leave out the drive frames that show nothing of a region their episode never leaves "
                           "(label noise: the same bare wall in every room); folders without content shares "
                           "(drive frames before version 3) keep every frame")
    bare.add_argument("--unsure-bare-views", action="store_true",
                      help="train those frames to the uniform distribution instead (the CNN learns to say it "
                           "cannot tell, so the context filter holds its belief there)")
    train.add_argument("--out", required=True, help="checkpoint file (.pt); a .json with the metrics is written too")
    train.set_defaults(func=cmd_train_context)

    ev = sub.add_parser("eval-context", help="Table II (precision / recall / F1) and confusion matrix, or "
                                             "(--drive) frame accuracy and flicker on drives, raw and filtered")
    ev.add_argument("--model", default=None, help="checkpoint (default: the shipped model)")
    ev.add_argument("--data", nargs="+", default=None, metavar="DIR",
                    help="dataset folder(s) (Table II; several are pooled, e.g. drive frames of several data "
                         "seeds for --tune-filter); not with --drive")
    ev.add_argument("--drive", action="store_true",
                    help="drive episodes and score the CNN and the context filter frame by frame")
    ev.add_argument("--envs", nargs="+", default=list(DRIVE_EVAL_ENVS), help="--drive: env ids")
    ev.add_argument("--drivers", nargs="+", default=["goal_seeker", "dwa"], choices=DRIVERS, help="--drive: agents")
    ev.add_argument("--episodes", type=int, default=3, help="--drive: episodes per env and driver")
    ev.add_argument("--seed", type=int, default=DRIVE_EVAL_SEED,
                    help="--drive: first reset seed (development seeds 500000.. are kept for this measurement)")
    ev.add_argument("--max-steps", type=int, default=1500, help="--drive: most control steps per episode")
    ev.add_argument("--config", default=None,
                    help="--drive, --tune-filter: the agent's usan.yaml (default: the shipped one); --drive: the USAN "
                         "driver runs it too")
    ev.add_argument("--out", default=None, help="--drive, --replay-filter: also write the JSON to this file")
    ev.add_argument("--confidence-edges", nargs="+", type=float, default=None, metavar="P",
                    help="--data: also count frames by the CNN's label and top-probability bin (edges in (0, 1)): "
                         "the context filter's confusion for context_filter.confidence_edges")
    ev.add_argument("--tune-filter", action="store_true",
                    help="--data (a drive-frames set of data seeds): choose the context filter's confidence edges, "
                         "evidence weight and doorway model, k-fold by episode (usan_gym.experiments.filter_tuning)")
    ev.add_argument("--replay-filter", action="store_true",
                    help="--data (drive-frames sets): replay the context filter of --config on the recorded frames "
                         "and score it as --drive does, per env and driver (open loop: the drives are the "
                         "recorded ones); e.g. a candidate filter on USAN drives of held-out data seeds")
    ev.add_argument("--png", default=None, help="confusion-matrix PNG (default DATA/confusion.png)")
    ev.add_argument("--title", default=None, help="figure title")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.set_defaults(func=cmd_eval_context)


# ----------------------------------------------------------------------------- handlers
def cmd_dataset_images(args: argparse.Namespace) -> int:
    """Render and save an image dataset."""
    t0 = time.perf_counter()
    config = ImageDatasetConfig(args.split, args.per_class, size=args.size, seed=args.seed,
                                poses_per_reset=args.poses_per_reset, landmark_restyle=args.landmark_restyle)
    ds = generate_images(config, progress=True)
    out = save_dataset(ds, args.out)
    counts = ", ".join(f"{c} {n}" for c, n in ds.manifest["counts"].items())
    print(f"wrote {len(ds)} images ({counts}) of split {args.split} to {out} in {time.perf_counter() - t0:.1f} s")
    return 0


def cmd_dataset_drive_frames(args: argparse.Namespace) -> int:
    """Record and save a drive-frame dataset."""
    t0 = time.perf_counter()
    config = DriveFramesConfig({"goal_seeker": args.goal_seeker, "dwa": args.dwa, "usan": args.usan},
                               envs=tuple(args.envs), seed=args.seed, frame_every=args.frame_every,
                               max_steps=args.max_steps, size=args.size)
    ds = generate_drive_frames(config, progress=True)
    out = save_dataset(ds, args.out)
    counts = ", ".join(f"{c} {n}" for c, n in ds.manifest["counts"].items())
    print(f"wrote {len(ds)} drive frames ({counts}) from {ds.manifest['seeds']['resets']} episodes to {out} "
          f"in {time.perf_counter() - t0:.1f} s")
    return 0


def _train_config(args: argparse.Namespace) -> ContextTrainConfig:
    """The :class:`usan_gym.training.context_cnn.ContextTrainConfig` of ``train-context``'s flags."""
    aug = Augmentation(brightness=args.color_jitter, contrast=args.color_jitter, saturation=args.saturation_jitter,
                       channel_shuffle=args.channel_shuffle)
    return ContextTrainConfig(epochs=args.epochs, seed=args.seed, batch_size=args.batch_size, lr=args.lr,
                              patience=args.patience, lr_patience=args.lr_patience, dropout=args.dropout,
                              augmentation=aug, progress=True, threads=args.threads,
                              max_seconds=None if args.max_minutes is None else 60.0 * args.max_minutes)


def _bare_view_mode(args: argparse.Namespace) -> str:
    """``train-context``'s bare-view flags as a :func:`usan_gym.training.context_cnn.load_datasets` mode."""
    return "drop" if args.drop_bare_views else "unsure" if args.unsure_bare_views else "keep"


def cmd_train_context(args: argparse.Namespace) -> int:
    """Train the CNN and write the checkpoint plus a JSON with its metrics and history."""
    if args.data is None and (args.train is None or args.val is None):
        raise ValueError("train-context needs --data DIR (with train/ and val/) or both --train and --val")
    if args.init is not None and Path(args.init).resolve() == Path(args.out).resolve():
        raise ValueError(f"--init and --out are the same file ({args.out}); write the continued run elsewhere")
    train_dir = [Path(p) for p in args.train] if args.train else [Path(args.data) / "train"]
    val_dir = [Path(p) for p in args.val] if args.val else [Path(args.data) / "val"]
    result = train_context_files(train_dir, val_dir, args.out, _train_config(args), init=args.init,
                                 bare_views=_bare_view_mode(args))
    for h in result.history:
        print(f"epoch {h['epoch']:3d}  loss {h['loss']:.4f}  train acc {h['train_accuracy']:.4f}  "
              f"val acc {h['val_accuracy']:.4f}")
    out = Path(args.out)
    print(f"best epoch {result.meta['best_epoch']} val accuracy {result.meta['metrics']['val_accuracy']:.4f}; "
          f"{result.wall_s:.0f} s; wrote {out} and {out.with_suffix('.json')}")
    return 0


def cmd_eval_context(args: argparse.Namespace) -> int:
    """Evaluate a checkpoint on a dataset (Table II, confusion matrix PNG, optional JSON) or on drives."""
    if args.drive:
        if args.tune_filter:
            raise ValueError("--tune-filter works on a drive-frames set (--data DIR), not with --drive")
        if args.confidence_edges is not None:
            raise ValueError("--confidence-edges counts a dataset's frames (--data); with --drive the filter's "
                             "edges come from --config (context_filter.confidence_edges)")
        return _eval_drive(args)
    if args.data is None:
        raise ValueError("eval-context needs --data DIR (or --drive)")
    if args.replay_filter and (args.tune_filter or args.confidence_edges is not None):
        raise ValueError("--replay-filter scores the filter of --config; it takes neither --tune-filter nor "
                         "--confidence-edges")
    edges = None if args.confidence_edges is None else check_confidence_edges(args.confidence_edges)
    model_path = Path(args.model) if args.model else default_model_path()
    model, _ = load_checkpoint(model_path)
    ds = concat_datasets([load_dataset(d) for d in args.data], args.data)
    if args.tune_filter:
        return _tune_filter(args, model, ds)
    if args.replay_filter:
        return _replay_filter(args, model, ds)
    probs = predict_probabilities(model, ds.images)  # one pass: Table II and the binned counts
    report = classification_report(ds.labels, probs.argmax(axis=1), CLASS_NAMES)
    png = Path(args.png) if args.png else Path(args.data[0]) / (
        "confusion.png" if len(args.data) == 1 else "confusion_pooled.png")
    title = args.title or f"{ds.manifest.get('split', Path(args.data[0]).name)} ({len(ds)} images)"
    save_confusion_png(report, png, title)
    out = {k: report[k] for k in ("accuracy", "per_class", "confusion", "classes")}
    if edges is not None:
        counts = confidence_confusion(ds.labels, probs, edges)
        out["confusion_by_confidence"] = {"edges": list(edges), "counts": counts.astype(int).tolist()}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(format_table(report, title))
    if "confusion_by_confidence" in out:
        print(f"confusion by label and confidence bin (edges {list(edges)}), rows true, columns label x bin:")
        print("\n".join(str(row) for row in out["confusion_by_confidence"]["counts"]))
    print(f"wrote {png}")
    return 0


def _drive_frames_period(args: argparse.Namespace, ds: Any) -> float:
    """The time between two frames [s] of a drive-frames set.

    Raises:
        ValueError: When the set is not a drive-frames set (its manifest lists no episodes).
    """
    if "episodes" not in ds.manifest:
        raise ValueError(f"{' '.join(args.data)} is not a drive-frames set (its manifest lists no episodes)")
    return int(ds.manifest["frame_every"]) * SensorSpec().dt


def _replay_filter(args: argparse.Namespace, model: Any, ds: Any) -> int:
    """``eval-context --data DRIVE_FRAMES --replay-filter``: the filter of ``--config`` on recorded frames.

    Raises:
        ValueError: When a set is not a drive-frames set or stores no content shares.
    """
    config = load_selector_config(args.config) if args.config else load_selector_config()
    period = _drive_frames_period(args, ds)
    if ds.shares is None:
        raise ValueError(f"{' '.join(args.data)}: not every set stores content shares (drive frames before "
                         "version 3), which tell the bare views apart: record it again")
    result = replay_context_filter(predict_probabilities(model, ds.images), ds.labels, ds.manifest["episodes"],
                                   period, ds.shares, ds.gaps, config)
    result["data"] = list(args.data)
    return _report_drive_scores(args, result)


def _tune_filter(args: argparse.Namespace, model: Any, ds: Any) -> int:
    """``eval-context --data DRIVE_FRAMES --tune-filter``: :mod:`usan_gym.experiments.filter_tuning`."""
    config = load_selector_config(args.config) if args.config else load_selector_config()
    period = _drive_frames_period(args, ds)
    result = tune_context_filter(model, ds.images, ds.labels, ds.manifest["episodes"], period, config, gaps=ds.gaps)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{result['frames']} frames, {result['episodes']} episodes, {result['folds']}-fold by episode; "
          f"tour label changes: truth {result['truth_tour_changes_per_min']:.1f} / min, "
          f"allowed {result['max_change_ratio']}x")
    if ds.gaps is None:
        print(f"{' '.join(args.data)}: not every set stores doorway gaps (drive frames before version 4): "
              "no doorway model tried")
    print(f"{'doorway [m, s]':14s} {'edges':24s} {'weight':>6s} {'all':>6s} {'tour':>6s} {'chg/min':>8s}")
    for r in result["rows"]:
        tour = "-" if r["accuracy_tour"] is None else f"{r['accuracy_tour']:.3f}"
        print(f"{_doorway_name(r['doorway']):14s} {str(r['edges']):24s} {r['evidence_weight']:6.3f} "
              f"{r['accuracy']:6.3f} {tour:>6s} {r['tour_changes_per_min']:8.1f}")
    c = result["chosen"]
    print(f"chosen: confidence_edges {c['edges']}, evidence_weight {c['evidence_weight']}, doorway "
          f"{_doorway_name(c['doorway'])} (all frames {c['accuracy']:.3f}); its confusion: eval-context --data "
          f"{' '.join(args.data)} --json --confidence-edges ...")
    if c["doorway"] is not None:
        d = c["doorway"]
        print(f"  context_filter.doorway: max_gap {d['max_gap']}, hold {d['hold']}, dwell_time {d['dwell_time']:.2f}; "
              f"context_filter.dwell_time {d['room_dwell_time']:.1f} (fitted on the whole set)")
    return 0


def _doorway_name(doorway: dict[str, float] | None) -> str:
    """A doorway model as "max_gap, hold" ("-" for none)."""
    return "-" if doorway is None else f"{doorway['max_gap']:g}, {doorway['hold']:g}"


def _eval_drive(args: argparse.Namespace) -> int:
    """``eval-context --drive``: :func:`usan_gym.experiments.perception.measure_drive_context`."""
    config = None if args.config is None else load_selector_config(args.config)
    result = measure_drive_context(args.envs, args.drivers, args.episodes, args.seed, args.max_steps,
                                   model_path=args.model, config=config, progress=True)
    return _report_drive_scores(args, result)


def _report_drive_scores(args: argparse.Namespace, result: dict[str, Any]) -> int:
    """Write the drive scores' JSON to ``--out`` (when given) and print it (``--json``) or the table."""
    text = json.dumps(result, indent=2)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")
    print(text if args.json else format_drive_table(result))
    return 0


# ----------------------------------------------------------------------------- output
def format_drive_table(result: dict[str, Any]) -> str:
    """Per env: frames, accuracy raw / filtered and its 95 % interval, label changes per minute, bare views.

    The interval resamples episodes (``accuracy_filtered_ci95``); the label changes are raw / filtered / the
    truth's. The last two columns: the share of frames that show nothing of their region and the filtered accuracy
    on them (``per_view``).
    """
    head = (f"drives: {', '.join(result['drivers'])}, {result['episodes']} episode(s) each, seeds "
            f"{result['seeds'][0]}-{result['seeds'][1]}" if "seeds" in result else
            f"filter replayed on {result['frames']} recorded frames of {result['episodes']} episodes "
            f"({', '.join(result['data'])})")
    rows = [*result["per_env"].items(), *result.get("per_driver", {}).items(), ("all", result["all"])]
    lines = [head,
             f"{'env':24s} {'frames':>6s} {'acc raw':>8s} {'filtered':>8s} {'95 % (episodes)':>15s} "
             f"{'chg/min raw':>11s} {'filtered':>8s} {'truth':>6s} {'bare':>5s} {'filt.':>6s}"]
    for name, r in rows:
        c, bare = r["changes_per_min"], r["per_view"]["bare"]
        bare_acc = "-" if bare["filtered"] is None else f"{bare['filtered']:.3f}"
        low, high = r["accuracy_filtered_ci95"]
        lines.append(f"{name:24s} {r['frames']:6d} {r['accuracy_raw']:8.3f} {r['accuracy_filtered']:8.3f} "
                     f"{f'[{low:.3f}, {high:.3f}]':>15s} {c['raw']:11.1f} {c['filtered']:8.1f} {c['truth']:6.1f} "
                     f"{bare['frames'] / max(r['frames'], 1):5.2f} {bare_acc:>6s}")
    if "cnn_filter_ms" in result:
        lines.append(f"CNN + filter: {result['cnn_filter_ms']:.2f} ms per frame")
    return "\n".join(lines)



def format_table(report: dict[str, Any], title: str = "") -> str:
    """The paper's Table II layout: class, precision, recall, F1 (and support), then the accuracy."""
    lines = [title] if title else []
    lines.append(f"{'Class':18s} {'Precision':>9s} {'Recall':>7s} {'F1-Score':>8s} {'Support':>8s}")
    for c, m in report["per_class"].items():
        lines.append(f"{c:18s} {m['precision']:9.3f} {m['recall']:7.3f} {m['f1']:8.3f} {m['support']:8d}")
    lines.append(f"{'accuracy':18s} {report['accuracy']:9.4f}")
    return "\n".join(lines)
