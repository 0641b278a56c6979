"""Training of the visual context CNN (``usan-gym train-context``; docs/architecture.md, "Perception").

The network, its checkpoint format and the per-frame classifier are :mod:`usan_gym.agents.context_cnn`;
this module fits the network to an image dataset (:mod:`usan_gym.datasets.images`):

* Adam on the categorical cross-entropy -log softmax(z)_y, mini-batches in a seeded random order; a frame
  labelled :data:`UNSURE` (a bare view, ``bare_views="unsure"``) is fitted to the uniform distribution instead,
  -mean_k log softmax(z)_k, so the network learns to say that it cannot tell;
* random affine augmentation done in torch (zoom, shear, shifts, horizontal flips through
  ``affine_grid`` + ``grid_sample``; optional brightness / contrast / saturation jitter and RGB channel
  permutations), :class:`Augmentation`;
* early stopping on validation accuracy (the best epoch's weights are kept), the learning rate halved
  on a plateau, optional step and wall-clock budgets;
* seeded by ``torch.manual_seed`` (weights, dropout) and one ``torch.Generator`` (order, augmentation).

:class:`ContextTrainConfig` holds a run's settings, :func:`train_context` runs it on arrays and
:func:`train_context_files` on dataset folders, writing the checkpoint and its JSON card.

torch is imported inside the functions: ``usan-gym --help`` imports this module and must stay fast.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from usan_gym.agents.context_cnn import (
    CHECKPOINT_VERSION,
    CLASS_NAMES,
    DEFAULT_FC,
    load_checkpoint,
    network_class,
    predict_probabilities,
    save_checkpoint,
)
from usan_gym.datasets.image_store import load_dataset
from usan_gym.training.classification import classification_report
from usan_gym.views import uninformative_frames

if TYPE_CHECKING:
    import torch
    from torch import nn

#: Training label of a frame whose target is the uniform distribution ("cannot tell"); never a validation label.
UNSURE = -1

#: What :func:`load_datasets` does with the bare views of one-region drive episodes.
BARE_VIEW_MODES = ("keep", "drop", "unsure")

#: The 6 orderings of the RGB channels; row 0 keeps them.
_PERMUTATIONS = np.array([[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]], dtype=np.int64)


# ----------------------------------------------------------------------------- augmentation
@dataclass(frozen=True)
class Augmentation:
    """Random affine and colour augmentation (Keras ImageDataGenerator-like), applied in torch.

    Attributes:
        zoom: Scale factors drawn per axis in [1 - zoom, 1 + zoom].
        shear: Shear factor drawn in [-shear, shear] (x += shear * y, normalized coordinates).
        shift: Translation drawn per axis in [-shift, shift] as a fraction of the image side.
        flip: Probability of a horizontal flip.
        brightness: Multiplicative brightness drawn in [1 - b, 1 + b] (0 = off).
        contrast: Contrast factor drawn in [1 - c, 1 + c] about the image mean (0 = off).
        saturation: Saturation factor drawn in [1 - s, 1 + s] about each pixel's grey (0 = off).
        channel_shuffle: Probability that an image's RGB channels are randomly permuted (0 = off): a
            hue change that keeps shapes and shading, so a class cannot be learned from its palette.
    """

    zoom: float = 0.15
    shear: float = 0.15
    shift: float = 0.1
    flip: float = 0.5
    brightness: float = 0.0
    contrast: float = 0.0
    saturation: float = 0.0
    channel_shuffle: float = 0.0


def augment(x: torch.Tensor, aug: Augmentation, generator: torch.Generator) -> torch.Tensor:
    """Randomly transform a batch (B, 3, H, W) in [0, 1].

    The sampling grid maps each output pixel (u, v) in normalized [-1, 1] coordinates to the input
    point A (u, v) + t with A = [[f * zx, k], [0, zy]] (f = -1 flips, zx, zy zoom, k shear) and
    t = 2 * shift; out-of-image samples repeat the border. Brightness / contrast:
    y = clip((x - m) * c + m, 0, 1) * b with m the image mean; saturation: y = g + s (x - g) with g the
    pixel's channel mean; channel shuffle: one of the 6 RGB permutations, drawn uniformly.
    """
    # lazy: torch takes about a second to import; only training needs it
    import torch
    import torch.nn.functional as F

    b = x.shape[0]

    def uniform(lo: float, hi: float) -> torch.Tensor:
        return lo + (hi - lo) * torch.rand(b, generator=generator)

    zx, zy = uniform(1 - aug.zoom, 1 + aug.zoom), uniform(1 - aug.zoom, 1 + aug.zoom)
    k = uniform(-aug.shear, aug.shear)
    tx, ty = uniform(-2 * aug.shift, 2 * aug.shift), uniform(-2 * aug.shift, 2 * aug.shift)
    f = torch.where(torch.rand(b, generator=generator) < aug.flip, -1.0, 1.0)
    theta = torch.zeros(b, 2, 3)
    theta[:, 0, 0], theta[:, 0, 1], theta[:, 0, 2] = f * zx, k, tx
    theta[:, 1, 1], theta[:, 1, 2] = zy, ty
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    out = F.grid_sample(x, grid, mode="bilinear", padding_mode="border", align_corners=False)
    if aug.contrast > 0:
        m = out.mean(dim=(1, 2, 3), keepdim=True)
        out = (out - m) * uniform(1 - aug.contrast, 1 + aug.contrast).view(b, 1, 1, 1) + m
    if aug.brightness > 0:
        out = out * uniform(1 - aug.brightness, 1 + aug.brightness).view(b, 1, 1, 1)
    if aug.saturation > 0:
        grey = out.mean(dim=1, keepdim=True)
        out = grey + (out - grey) * uniform(1 - aug.saturation, 1 + aug.saturation).view(b, 1, 1, 1)
    if aug.channel_shuffle > 0:
        out = _shuffle_channels(out, torch.rand(b, generator=generator) < aug.channel_shuffle, generator)
    return out.clamp_(0.0, 1.0)


def _shuffle_channels(x: torch.Tensor, chosen: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Permute the RGB channels of the ``chosen`` images (bool (B,)) by a random permutation each.

    One permutation index is drawn for every image (chosen or not), so the generator advances the same way.
    """
    # lazy: torch takes about a second to import; only training needs it
    import torch

    table = torch.from_numpy(_PERMUTATIONS)
    perm = table[torch.randint(len(table), (x.shape[0],), generator=generator)]
    perm[~chosen] = table[0]
    index = perm.view(-1, 3, 1, 1).expand_as(x)
    return torch.gather(x, 1, index)


# ----------------------------------------------------------------------------- evaluation
def channel_stats(images: np.ndarray) -> tuple[list[float], list[float]]:
    """Per-channel mean and std of rgb / 255 over uint8 images (N, H, W, 3); std at least 1e-3."""
    x = np.asarray(images, dtype=np.float64).reshape(-1, 3) / 255.0
    return x.mean(axis=0).tolist(), np.maximum(x.std(axis=0), 1e-3).tolist()


def predict_labels(model: nn.Module, images: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """Arg-max labels (N,) of a ``ContextCNN`` on uint8 images (N, H, W, 3), resized to its input when needed."""
    return predict_probabilities(model, images, batch_size).argmax(axis=1).astype(np.int64)


def evaluate(model: nn.Module, images: np.ndarray, labels: np.ndarray) -> dict[str, Any]:
    """:func:`usan_gym.training.classification.classification_report` of a ``ContextCNN`` on a labelled set."""
    return classification_report(np.asarray(labels), predict_labels(model, images), CLASS_NAMES)


# ----------------------------------------------------------------------------- configuration and result
@dataclass(frozen=True)
class ContextTrainConfig:
    """Settings of one training run (``usan-gym train-context`` sets them from its flags).

    Attributes:
        epochs: Most epochs.
        seed: Seeds torch (weights, dropout) and the shuffling / augmentation generator.
        batch_size: Mini-batch size.
        lr: Adam learning rate at the start.
        patience: Stop after this many epochs without a better validation accuracy.
        lr_patience: Halve the learning rate after this many epochs without a better validation
            accuracy (counted from the last improvement or halving); 0 = constant rate.
        fc: fc1-fc3 widths.
        dropout: Dropout probability.
        augmentation: Augmentation, or None for none.
        max_steps: Stop after this many optimizer steps in total (for quick tests), None = no limit.
        max_seconds: Stop after the epoch that passes this wall-clock budget [s], None = no limit.
        threads: ``torch.set_num_threads`` for the run.
        progress: Show a tqdm bar over the epochs.
    """

    epochs: int = 30
    seed: int = 0
    batch_size: int = 64
    lr: float = 1e-3
    patience: int = 8
    lr_patience: int = 0
    fc: tuple[int, int, int] = DEFAULT_FC
    dropout: float = 0.25
    augmentation: Augmentation | None = field(default_factory=Augmentation)
    max_steps: int | None = None
    max_seconds: float | None = None
    threads: int = 2
    progress: bool = False


@dataclass
class ContextTrainResult:
    """What :func:`train_context` returns.

    Attributes:
        model: The ``ContextCNN`` with the best validation epoch's weights, in eval mode.
        meta: Checkpoint meta (classes, input_size, normalization, seed, epochs, metrics, ...).
        history: Per epoch: {"epoch", "loss", "train_accuracy", "val_accuracy", "lr"}.
        wall_s: Wall-clock time of the whole run [s] (set by :func:`train_context_files`, else 0).
    """

    model: nn.Module
    meta: dict[str, Any]
    history: list[dict[str, float]] = field(default_factory=list)
    wall_s: float = 0.0


@dataclass
class _Progress:
    """The loop's running state: best epoch so far, epochs since it (and since the last halving), steps."""

    best_acc: float = -1.0
    best_state: dict[str, Any] | None = None
    best_epoch: int = 0
    stale: int = 0
    lr_stale: int = 0
    steps: int = 0


# ----------------------------------------------------------------------------- the loop
def _check_set(images: np.ndarray, labels: np.ndarray, name: str, allow_unsure: bool = False) -> None:
    """Raise ValueError unless ``images`` are uint8 (N, S, S, 3) with N > 0 labels in [0, classes).

    With ``allow_unsure`` (the training set) a label may also be :data:`UNSURE`, but not every label.
    """
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"{name} images must be uint8 (N, S, S, 3), got {images.dtype} {images.shape}")
    if len(images) != len(labels) or len(images) == 0:
        raise ValueError(f"{name}: {len(images)} images and {len(labels)} labels (need equal, > 0)")
    sure = labels != UNSURE if allow_unsure else np.ones(len(labels), dtype=bool)
    if not sure.any() or labels[sure].min() < 0 or labels[sure].max() >= len(CLASS_NAMES):
        extra = f" or {UNSURE} (unsure), not all unsure" if allow_unsure else ""
        raise ValueError(f"{name} labels must be in [0, {len(CLASS_NAMES)}){extra}")


def _initial_model(size: int, config: ContextTrainConfig, train_images: np.ndarray,
                   init: nn.Module | None) -> tuple[nn.Module, list[float], list[float]]:
    """A He-initialized network normalized by the training set, or a copy of ``init``; with its mean and std."""
    if init is None:
        mean, std = channel_stats(train_images)
        return network_class()(size, fc=config.fc, dropout=config.dropout, mean=mean, std=std), mean, std
    if init.input_size != size or tuple(init.fc_widths) != tuple(config.fc):
        raise ValueError(f"init network takes {init.input_size} px with fc {list(init.fc_widths)}, "
                         f"the data {size} px with fc {list(config.fc)}")
    mean, std = init.mean.flatten().tolist(), init.std.flatten().tolist()
    model = network_class()(size, fc=config.fc, dropout=config.dropout, mean=mean, std=std)
    model.load_state_dict(init.state_dict())
    return model, mean, std


def _train_epoch(model: nn.Module, optim: torch.optim.Optimizer, x_all: torch.Tensor, y_all: torch.Tensor,
                 config: ContextTrainConfig, gen: torch.Generator, state: _Progress) -> tuple[float, float]:
    """One pass over the training set in a random order; returns (mean loss, train accuracy on the sure frames).

    Stops early when ``config.max_steps`` optimizer steps are reached (``state.steps`` counts them).
    """
    # lazy: torch takes about a second to import; only training needs it
    import torch

    model.train()
    order = torch.randperm(len(y_all), generator=gen)
    total, counted, correct, loss_sum = 0, 0, 0, 0.0
    for start in range(0, len(order), config.batch_size):
        idx = order[start:start + config.batch_size]
        x = x_all[idx].permute(0, 3, 1, 2).float().div_(255.0)
        if config.augmentation is not None:
            x = augment(x, config.augmentation, gen)
        logits = model(x)
        y = y_all[idx]
        loss = frame_loss(logits, y)
        optim.zero_grad()
        loss.backward()
        optim.step()
        state.steps += 1
        loss_sum += float(loss.detach()) * len(idx)
        sure = y != UNSURE
        correct += int((logits.argmax(1)[sure] == y[sure]).sum())
        total += len(idx)
        counted += int(sure.sum())
        if config.max_steps is not None and state.steps >= config.max_steps:
            break
    return loss_sum / total, correct / max(counted, 1)


def frame_loss(logits: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """Mean loss of a batch: cross-entropy to the label, or to the uniform distribution where it is UNSURE.

    Args:
        logits: (B, classes) network outputs.
        labels: (B,) int64 labels in [0, classes) or :data:`UNSURE`.

    Returns:
        The scalar mean over the batch of -log softmax(z)_y (sure) and -mean_k log softmax(z)_k (unsure).
    """
    # lazy: torch takes about a second to import; only training needs it
    import torch
    import torch.nn.functional as F

    sure = labels != UNSURE
    if bool(sure.all()):  # the plain loss, bit for bit as runs without unsure frames always had it
        return F.cross_entropy(logits, labels)
    log_p = F.log_softmax(logits, dim=1)
    to_label = -log_p.gather(1, labels.clamp(min=0).unsqueeze(1)).squeeze(1)
    return torch.where(sure, to_label, -log_p.mean(dim=1)).mean()


def _after_epoch(state: _Progress, model: nn.Module, optim: torch.optim.Optimizer, epoch: int, val_acc: float,
                 lr_patience: int) -> bool:
    """Book-keep one epoch's validation accuracy; returns whether it is the best so far.

    A better epoch keeps a copy of the weights and resets both counters; otherwise, after ``lr_patience``
    epochs without one (0 = never), the learning rate is halved (ReduceLROnPlateau).
    """
    if val_acc > state.best_acc:
        state.best_acc, state.best_epoch, state.stale, state.lr_stale = val_acc, epoch, 0, 0
        state.best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        return True
    state.stale, state.lr_stale = state.stale + 1, state.lr_stale + 1
    if lr_patience and state.lr_stale >= lr_patience:  # a plateau: smaller steps
        state.lr_stale = 0
        for group in optim.param_groups:
            group["lr"] *= 0.5
    return False


def _done(state: _Progress, config: ContextTrainConfig, seconds: float) -> bool:
    """Early stopping: patience spent, wall-clock budget passed or step budget reached."""
    over_time = config.max_seconds is not None and seconds > config.max_seconds
    out_of_steps = config.max_steps is not None and state.steps >= config.max_steps
    return state.stale >= config.patience or over_time or out_of_steps


def train_context(train_images: np.ndarray, train_labels: np.ndarray, val_images: np.ndarray,
                  val_labels: np.ndarray, config: ContextTrainConfig | None = None, *,
                  init: nn.Module | None = None,
                  on_best: Callable[[nn.Module, dict[str, Any]], None] | None = None) -> ContextTrainResult:
    """Train a ``ContextCNN`` on uint8 images (N, S, S, 3) with labels in CLASS_NAMES order.

    Args:
        train_images: Training images; S (a multiple of 8) becomes the input size.
        train_labels: (N,) int labels, or :data:`UNSURE` for a uniform target.
        val_images: Validation images, same size.
        val_labels: (M,) int labels.
        config: The run's settings (default :class:`ContextTrainConfig`).
        init: Start from this trained network (its weights and input normalization; same input size
            and fc widths) instead of He-initialized weights: to continue a run that hit its budget.
            The optimizer state starts fresh, so pass the rate the run had reached as ``config.lr``.
        on_best: Called with (model, meta) whenever the validation accuracy improves (e.g. to save a
            checkpoint, so that a stopped run keeps its best epoch).

    Returns:
        The best model (by validation accuracy, ties to the earlier epoch), its meta and the history.

    Raises:
        ValueError: For bad data, or an ``init`` network of another input size or fc widths.
    """
    # lazy: torch takes about a second to import; only training needs it
    import torch

    config = config or ContextTrainConfig()
    train_labels, val_labels = np.asarray(train_labels, np.int64), np.asarray(val_labels, np.int64)
    _check_set(train_images, train_labels, "train", allow_unsure=True)
    _check_set(val_images, val_labels, "val")
    if val_images.shape[1:] != train_images.shape[1:]:
        raise ValueError(f"val images {val_images.shape[1:]} differ from train images {train_images.shape[1:]}")
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    gen = torch.Generator().manual_seed(config.seed)
    model, mean, std = _initial_model(int(train_images.shape[1]), config, train_images, init)
    optim = torch.optim.Adam(model.parameters(), lr=config.lr)
    x_all, y_all = torch.from_numpy(train_images), torch.from_numpy(train_labels)
    state, history = _Progress(), []
    t_start = time.perf_counter()
    bar = tqdm(range(1, config.epochs + 1), desc="train-context", unit="epoch", disable=not config.progress)
    for epoch in bar:
        loss, train_acc = _train_epoch(model, optim, x_all, y_all, config, gen, state)
        val_acc = float(np.mean(predict_labels(model, val_images) == val_labels))
        history.append({"epoch": epoch, "loss": loss, "train_accuracy": train_acc, "val_accuracy": val_acc,
                        "lr": optim.param_groups[0]["lr"]})
        bar.set_postfix(loss=f"{loss:.3f}", val=f"{val_acc:.3f}")
        if _after_epoch(state, model, optim, epoch, val_acc, config.lr_patience) and on_best is not None:
            on_best(model, _meta(model, history, state.best_epoch, config, mean, std, time.perf_counter() - t_start))
        if _done(state, config, time.perf_counter() - t_start):
            break
    model.load_state_dict(state.best_state)
    model.eval()
    meta = _meta(model, history, state.best_epoch, config, mean, std, time.perf_counter() - t_start)
    return ContextTrainResult(model, meta, history)


def _meta(model: nn.Module, history: list[dict[str, float]], best_epoch: int, config: ContextTrainConfig,
          mean: list[float], std: list[float], seconds: float) -> dict[str, Any]:
    """Checkpoint meta of a training run (JSON-ready)."""
    best = history[best_epoch - 1]
    aug = config.augmentation
    return {
        "classes": list(CLASS_NAMES), "input_size": model.input_size, "fc": list(model.fc_widths),
        "dropout": config.dropout, "normalization": {"mean": mean, "std": std}, "seed": int(config.seed),
        "epochs": len(history), "best_epoch": best_epoch, "batch_size": config.batch_size, "lr": config.lr,
        "patience": config.patience, "augmentation": None if aug is None else asdict(aug),
        "metrics": {"val_accuracy": best["val_accuracy"], "train_accuracy": best["train_accuracy"],
                    "train_loss": best["loss"]},
        "train_seconds": round(seconds, 1), "version": CHECKPOINT_VERSION,
    }


# ----------------------------------------------------------------------------- dataset folders
def load_datasets(folders: str | Path | Sequence[str | Path],
                  bare_views: str = "keep") -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]]]:
    """Images and labels of one or more dataset folders, concatenated, and each folder's manifest summary.

    A curated split (:mod:`usan_gym.datasets.images`) and drive frames (:mod:`usan_gym.datasets.drive_frames`)
    can be mixed; all must have the same image size. ``bare_views`` says what becomes of the drive frames that
    show nothing of a region their episode never leaves (:func:`usan_gym.views.uninformative_frames`: the same
    bare wall in every room, so their region label is label noise): "keep" them, "drop" them, or label them
    :data:`UNSURE` ("unsure": the network is taught the uniform distribution there). A folder without content
    shares keeps every frame and label. Each summary counts the frames so treated as ``dropped`` or ``unsure``.

    Raises:
        ValueError: When the folders hold images of different sizes, no folder is given or the mode is unknown.
    """
    if bare_views not in BARE_VIEW_MODES:
        raise ValueError(f"bare_views must be one of {BARE_VIEW_MODES}, got {bare_views!r}")
    paths = [folders] if isinstance(folders, str | Path) else list(folders)
    if not paths:
        raise ValueError("no dataset folder given")
    sets = [load_dataset(p) for p in paths]
    shapes = {ds.images.shape[1:] for ds in sets}
    if len(shapes) != 1:
        raise ValueError(f"datasets {[str(p) for p in paths]} have different image shapes {sorted(shapes)}")
    parts = [_training_part(ds, bare_views) for ds in sets]
    summary = [{"folder": str(p), "size": len(labels), "dropped": len(ds) - len(labels),
                "unsure": int(np.sum(labels == UNSURE)),
                **{key: ds.manifest.get(key) for key in ("split", "counts", "seeds", "generator_version")}}
               for p, ds, (_, labels) in zip(paths, sets, parts, strict=True)]
    return (np.concatenate([images for images, _ in parts]),
            np.concatenate([labels for _, labels in parts]), summary)


def _training_part(ds: Any, bare_views: str) -> tuple[np.ndarray, np.ndarray]:
    """Images and labels of one folder under a :data:`BARE_VIEW_MODES` mode (see :func:`load_datasets`)."""
    if bare_views == "keep" or ds.shares is None:
        return ds.images, ds.labels
    bare = uninformative_frames(ds.labels, ds.shares, ds.seeds, ds.classes)
    if bare_views == "drop":
        return ds.images[~bare], ds.labels[~bare]
    return ds.images, np.where(bare, UNSURE, ds.labels)


def train_context_files(train_dir: str | Path | Sequence[str | Path], val_dir: str | Path | Sequence[str | Path],
                        out: str | Path, config: ContextTrainConfig | None = None,
                        init: str | Path | None = None, bare_views: str = "keep") -> ContextTrainResult:
    """Train on dataset folders, write the checkpoint ``out`` and its card ``out`` with suffix ``.json``.

    The checkpoint is rewritten at every better epoch (a stopped run keeps its best one). Its final meta
    adds ``train_wall_clock_s``, ``lr_patience``, ``init`` (the continued checkpoint, if any), ``data``
    (folders and sizes) and ``metrics.val`` (:func:`evaluate` on the validation set); the card is
    ``{"meta", "history"}``.

    Args:
        train_dir: Training dataset folder(s) (:func:`load_datasets`: curated splits and drive frames).
        val_dir: Validation dataset folder(s) (early stopping on their union).
        out: Checkpoint file (.pt).
        config: The run's settings.
        init: A checkpoint to continue from (same input size and fc widths), or None.
        bare_views: "keep", "drop" or "unsure": what becomes of the uninformative drive frames of the training
            folders (:func:`load_datasets`); the validation folders keep every frame and label, so runs with
            each mode stay comparable.

    Returns:
        The result, with ``wall_s`` set.
    """
    config = config or ContextTrainConfig()
    train_images, train_labels, train_sets = load_datasets(train_dir, bare_views)
    val_images, val_labels, val_sets = load_datasets(val_dir)
    init_model, init_meta = (None, {}) if init is None else load_checkpoint(init, input_size=int(train_images.shape[1]))
    t0 = time.perf_counter()
    result = train_context(train_images, train_labels, val_images, val_labels, config, init=init_model,
                           on_best=lambda m, meta: save_checkpoint(m, meta, out))
    result.wall_s = time.perf_counter() - t0
    meta = result.meta
    meta["train_wall_clock_s"] = round(result.wall_s, 1)
    meta["lr_patience"] = config.lr_patience
    if init is not None:
        meta["init"] = {"checkpoint": str(init), "seed": init_meta.get("seed"), "epochs": init_meta.get("epochs"),
                        "best_epoch": init_meta.get("best_epoch"),
                        "val_accuracy": init_meta.get("metrics", {}).get("val_accuracy")}
    meta["data"] = {"train": train_sets, "val": val_sets, "train_size": int(len(train_labels)),
                    "val_size": int(len(val_labels)), "bare_views": bare_views}
    meta["metrics"]["val"] = evaluate(result.model, val_images, val_labels)
    path = save_checkpoint(result.model, meta, out)
    path.with_suffix(".json").write_text(json.dumps({"meta": meta, "history": result.history}, indent=2) + "\n")
    return result
