"""The paper's visual context classifier: a shallow VGG-like CNN over the robot's camera image.

Architecture (paper section "Context Model", DESIGN section 6), input (B, 3, S, S) with S divisible by 8:

    conv1 - conv2 - pool - dropout - conv3 - conv4 - conv5 - pool - dropout
    - conv6 - conv7 - conv8 - pool - dropout - flatten - fc1 - dropout - fc2 - fc3 - fc4 - softmax

every conv with 32 filters of 3 x 3, stride 1, "same" padding (1 px) and ReLU; every pool 2 x 2 max
(so the flattened size is 32 * (S / 8)^2); fc1-fc3 with ReLU; fc4 gives the 4 logits over
:data:`usan_gym.types.VISUAL_CONTEXTS` (art_gallery, hallway, other, vending_machine) and
softmax(logits)_k = exp(z_k) / sum_j exp(z_j) the class probabilities.

Pixels enter as x = (rgb / 255 - mean) / std per channel, with the training set's mean and std kept in
the model's buffers and in the checkpoint's meta.

Training (:func:`train_context`): Adam on the categorical cross-entropy -log softmax(z)_y, random affine
augmentation done in torch (zoom, shear, shifts, horizontal flips through ``affine_grid`` +
``grid_sample``; optional brightness / contrast jitter), early stopping on validation accuracy (the
best epoch's weights are kept), seeded by ``torch.manual_seed`` and a ``torch.Generator``.

On a video the per-frame labels flicker; :class:`ContextClassifier` averages the probabilities of the
last N frames (the paper's rolling mean) before taking the arg-max. :func:`flicker_per_minute`
measures it.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm import tqdm

from usan_gym.types import VISUAL_CONTEXTS, Context

CHECKPOINT_VERSION = 1
CLASS_NAMES: tuple[str, ...] = tuple(c.value for c in VISUAL_CONTEXTS)
CONV_LAYERS = 8
FILTERS = 32
KERNEL = 3
POOL_AFTER = (2, 5, 8)  # 1-based conv indices followed by a 2x2 max-pool and dropout
DEFAULT_FC: tuple[int, int, int] = (128, 64, 32)
DEFAULT_MODEL_FILE = "context_cnn.pt"


class ContextCNN(nn.Module):
    """The paper's CNN (see the module docstring).

    Args:
        input_size: Square input side S [px]; a multiple of 8, >= 8 (default 64, paper 256).
        fc: Widths of fc1, fc2, fc3 (fc4 has one unit per class).
        dropout: Dropout probability after each pooling and between fc1 and fc2.
        n_classes: Output classes (4).
        mean: Per-channel mean of rgb / 255 used to normalize the input.
        std: Per-channel standard deviation of rgb / 255.
    """

    def __init__(self, input_size: int = 64, fc: Sequence[int] = DEFAULT_FC, dropout: float = 0.25,
                 n_classes: int = len(CLASS_NAMES), mean: Sequence[float] = (0.5, 0.5, 0.5),
                 std: Sequence[float] = (0.25, 0.25, 0.25)) -> None:
        super().__init__()
        if input_size < 8 or input_size % 8:
            raise ValueError(f"input_size must be a positive multiple of 8 (3 poolings), got {input_size}")
        if len(fc) != 3 or any(int(w) < 1 for w in fc):
            raise ValueError(f"fc must give 3 positive widths (fc1, fc2, fc3), got {tuple(fc)}")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {dropout}")
        self.input_size = int(input_size)
        self.fc_widths = tuple(int(w) for w in fc)
        self.dropout_p = float(dropout)
        layers: list[nn.Module] = []
        for i in range(1, CONV_LAYERS + 1):
            layers += [nn.Conv2d(3 if i == 1 else FILTERS, FILTERS, KERNEL, stride=1, padding="same"), nn.ReLU()]
            if i in POOL_AFTER:
                layers += [nn.MaxPool2d(2), nn.Dropout(dropout)]
        self.features = nn.Sequential(*layers)
        flat = FILTERS * (self.input_size // 8) ** 2
        w1, w2, w3 = self.fc_widths
        self.classifier = nn.Sequential(
            nn.Flatten(), nn.Linear(flat, w1), nn.ReLU(), nn.Dropout(dropout),
            nn.Linear(w1, w2), nn.ReLU(), nn.Linear(w2, w3), nn.ReLU(), nn.Linear(w3, n_classes),
        )
        self._init_weights()
        self.register_buffer("mean", _channel_tensor(mean, "mean"))
        self.register_buffer("std", _channel_tensor(std, "std"))
        if torch.any(self.std <= 0):
            raise ValueError(f"std must be positive, got {list(std)}")

    def _init_weights(self) -> None:
        """He (Kaiming) normal weights for the ReLU layers, Glorot for fc4, zero biases.

        PyTorch's default init leaves this 12-layer ReLU stack stuck near the uniform prediction
        (loss ln 4) for many steps; He init, std = sqrt(2 / fan_in), keeps activations O(1).
        """
        layers = [m for m in self.modules() if isinstance(m, nn.Conv2d | nn.Linear)]
        for m in layers[:-1]:
            nn.init.kaiming_normal_(m.weight, nonlinearity="relu")
            nn.init.zeros_(m.bias)
        nn.init.xavier_uniform_(layers[-1].weight)
        nn.init.zeros_(layers[-1].bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (B, n_classes) of images (B, 3, S, S) with values rgb / 255 in [0, 1]."""
        if x.ndim != 4 or x.shape[1] != 3 or x.shape[2] != self.input_size or x.shape[3] != self.input_size:
            raise ValueError(f"ContextCNN expects (B, 3, {self.input_size}, {self.input_size}), got {tuple(x.shape)}")
        return self.classifier(self.features((x - self.mean) / self.std))

    def predict_proba(self, x: torch.Tensor) -> torch.Tensor:
        """Class probabilities softmax(logits) (B, n_classes), rows summing to 1 (no gradient)."""
        with torch.no_grad():
            return torch.softmax(self.forward(x), dim=1)


def _channel_tensor(values: Sequence[float], name: str) -> torch.Tensor:
    t = torch.as_tensor(np.asarray(values, dtype=np.float32).reshape(-1))
    if t.numel() != 3 or not torch.all(torch.isfinite(t)):
        raise ValueError(f"{name} must be 3 finite numbers, got {values}")
    return t.view(1, 3, 1, 1)


# ----------------------------------------------------------------------------- tensors
def to_tensor(images: np.ndarray) -> torch.Tensor:
    """uint8 images (B, H, W, 3) (or one (H, W, 3)) -> float tensor (B, 3, H, W) of rgb / 255.

    Raises:
        ValueError: For a wrong shape or dtype.
    """
    arr = np.asarray(images)
    if arr.ndim == 3:
        arr = arr[None]
    if arr.ndim != 4 or arr.shape[-1] != 3:
        raise ValueError(f"images must be (B, H, W, 3) or (H, W, 3), got shape {arr.shape}")
    if arr.dtype != np.uint8:
        raise ValueError(f"images must be uint8, got {arr.dtype}")
    return torch.from_numpy(np.ascontiguousarray(arr)).permute(0, 3, 1, 2).float().div_(255.0)


def resize(x: torch.Tensor, size: int) -> torch.Tensor:
    """Bilinear (antialiased) resize of (B, 3, H, W) to (B, 3, size, size); a no-op at that size."""
    if x.shape[-2:] == (size, size):
        return x
    return F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False, antialias=True)


def channel_stats(images: np.ndarray) -> tuple[list[float], list[float]]:
    """Per-channel mean and std of rgb / 255 over uint8 images (N, H, W, 3)."""
    x = np.asarray(images, dtype=np.float64).reshape(-1, 3) / 255.0
    return x.mean(axis=0).tolist(), np.maximum(x.std(axis=0), 1e-3).tolist()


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


_PERMUTATIONS = torch.tensor([[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]])


def _shuffle_channels(x: torch.Tensor, chosen: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Permute the RGB channels of the ``chosen`` images (bool (B,)) by a random permutation each."""
    perm = _PERMUTATIONS[torch.randint(len(_PERMUTATIONS), (x.shape[0],), generator=generator)]
    perm[~chosen] = _PERMUTATIONS[0]
    index = perm.view(-1, 3, 1, 1).expand_as(x)
    return torch.gather(x, 1, index)


# ----------------------------------------------------------------------------- metrics
def classification_report(y_true: np.ndarray, y_pred: np.ndarray,
                          classes: Sequence[str] = CLASS_NAMES) -> dict[str, Any]:
    """Accuracy, per-class precision / recall / F1 / support and the confusion matrix.

    precision = tp / (tp + fp), recall = tp / (tp + fn), F1 = 2 p r / (p + r) (0 where undefined);
    confusion[i][j] = number of samples of true class i predicted as j.
    """
    t, p = np.asarray(y_true, dtype=np.int64), np.asarray(y_pred, dtype=np.int64)
    if t.shape != p.shape or t.ndim != 1:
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


def predict_labels(model: ContextCNN, images: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """Arg-max labels (N,) of uint8 images (N, H, W, 3), resized to the model's input when needed."""
    model.eval()
    out = []
    with torch.no_grad():
        for start in range(0, len(images), batch_size):
            x = resize(to_tensor(images[start:start + batch_size]), model.input_size)
            out.append(model(x).argmax(dim=1).numpy())
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def evaluate(model: ContextCNN, images: np.ndarray, labels: np.ndarray) -> dict[str, Any]:
    """:func:`classification_report` of the model on a labelled set."""
    return classification_report(np.asarray(labels), predict_labels(model, images))


# ----------------------------------------------------------------------------- training
@dataclass
class TrainResult:
    """What :func:`train_context` returns.

    Attributes:
        model: The network with the best validation epoch's weights, in eval mode.
        meta: Checkpoint meta (classes, input_size, normalization, seed, epochs, metrics, ...).
        history: Per epoch: {"epoch", "loss", "train_accuracy", "val_accuracy"}.
    """

    model: ContextCNN
    meta: dict[str, Any]
    history: list[dict[str, float]] = field(default_factory=list)


def _check_set(images: np.ndarray, labels: np.ndarray, name: str) -> None:
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"{name} images must be uint8 (N, S, S, 3), got {images.dtype} {images.shape}")
    if len(images) != len(labels) or len(images) == 0:
        raise ValueError(f"{name}: {len(images)} images and {len(labels)} labels (need equal, > 0)")
    if labels.min() < 0 or labels.max() >= len(CLASS_NAMES):
        raise ValueError(f"{name} labels must be in [0, {len(CLASS_NAMES)})")


def train_context(train_images: np.ndarray, train_labels: np.ndarray, val_images: np.ndarray,
                  val_labels: np.ndarray, epochs: int = 30, seed: int = 0, batch_size: int = 64,
                  lr: float = 1e-3, patience: int = 8, fc: Sequence[int] = DEFAULT_FC, dropout: float = 0.25,
                  augmentation: Augmentation | None = Augmentation(), max_steps: int | None = None,
                  max_seconds: float | None = None, on_best: Callable[[ContextCNN, dict[str, Any]], None] | None = None,
                  threads: int = 2, lr_patience: int = 0, progress: bool = False,
                  init: ContextCNN | None = None) -> TrainResult:
    """Train a :class:`ContextCNN` on uint8 images (N, S, S, 3) with labels in CLASS_NAMES order.

    Args:
        train_images: Training images; S (a multiple of 8) becomes the input size.
        train_labels: (N,) int labels.
        val_images: Validation images, same size.
        val_labels: (M,) int labels.
        epochs: Most epochs.
        seed: Seeds torch (weights, dropout) and the shuffling / augmentation generator.
        batch_size: Mini-batch size.
        lr: Adam learning rate.
        patience: Stop after this many epochs without a better validation accuracy.
        fc: fc1-fc3 widths.
        dropout: Dropout probability.
        augmentation: Augmentation, or None for none.
        max_steps: Stop after this many optimizer steps in total (for quick tests), None = no limit.
        max_seconds: Stop after the epoch that passes this wall-clock budget [s], None = no limit.
        on_best: Called with (model, meta) whenever the validation accuracy improves (e.g. to save a
            checkpoint, so that a stopped run keeps its best epoch).
        threads: ``torch.set_num_threads`` for the run.
        lr_patience: Halve the learning rate after this many epochs without a better validation
            accuracy (counted from the last improvement or halving); 0 = constant rate.
        progress: Show tqdm bars.
        init: Start from this trained network (its weights and input normalization; same input size
            and fc widths) instead of He-initialized weights: to continue a run that hit its budget.
            The optimizer state starts fresh, so pass the rate the run had reached as ``lr``.

    Returns:
        The best model (by validation accuracy, ties to the earlier epoch), its meta and the history.

    Raises:
        ValueError: For bad data, or an ``init`` network of another input size or fc widths.
    """
    train_labels, val_labels = np.asarray(train_labels, np.int64), np.asarray(val_labels, np.int64)
    _check_set(train_images, train_labels, "train")
    _check_set(val_images, val_labels, "val")
    size = int(train_images.shape[1])
    if val_images.shape[1:] != train_images.shape[1:]:
        raise ValueError(f"val images {val_images.shape[1:]} differ from train images {train_images.shape[1:]}")
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    if init is None:
        mean, std = channel_stats(train_images)
        model = ContextCNN(size, fc=fc, dropout=dropout, mean=mean, std=std)
    else:
        if init.input_size != size or tuple(init.fc_widths) != tuple(fc):
            raise ValueError(f"init network takes {init.input_size} px with fc {list(init.fc_widths)}, "
                             f"the data {size} px with fc {list(fc)}")
        mean, std = init.mean.flatten().tolist(), init.std.flatten().tolist()
        model = ContextCNN(size, fc=fc, dropout=dropout, mean=mean, std=std)
        model.load_state_dict(init.state_dict())
    optim = torch.optim.Adam(model.parameters(), lr=lr)
    x_all, y_all = torch.from_numpy(train_images), torch.from_numpy(train_labels)
    best_acc, best_state, best_epoch, stale, steps, lr_stale = -1.0, None, 0, 0, 0, 0
    t_start = time.perf_counter()
    history: list[dict[str, float]] = []
    bar = tqdm(range(1, epochs + 1), desc="train-context", unit="epoch", disable=not progress)
    for epoch in bar:
        model.train()
        order = torch.randperm(len(y_all), generator=gen)
        total, correct, loss_sum = 0, 0, 0.0
        for start in range(0, len(order), batch_size):
            idx = order[start:start + batch_size]
            x = x_all[idx].permute(0, 3, 1, 2).float().div_(255.0)
            if augmentation is not None:
                x = augment(x, augmentation, gen)
            logits = model(x)
            loss = F.cross_entropy(logits, y_all[idx])
            optim.zero_grad()
            loss.backward()
            optim.step()
            steps += 1
            loss_sum += float(loss.detach()) * len(idx)
            correct += int((logits.argmax(1) == y_all[idx]).sum())
            total += len(idx)
            if max_steps is not None and steps >= max_steps:
                break
        val_acc = float(np.mean(predict_labels(model, val_images) == val_labels))
        history.append({"epoch": epoch, "loss": loss_sum / total, "train_accuracy": correct / total,
                        "val_accuracy": val_acc, "lr": optim.param_groups[0]["lr"]})
        bar.set_postfix(loss=f"{loss_sum / total:.3f}", val=f"{val_acc:.3f}")
        if val_acc > best_acc:
            best_acc, best_epoch, stale, lr_stale = val_acc, epoch, 0, 0
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            if on_best is not None:
                on_best(model, _meta(model, history, best_epoch, seed, batch_size, lr, patience, augmentation, mean,
                                     std, dropout, time.perf_counter() - t_start))
        else:
            stale, lr_stale = stale + 1, lr_stale + 1
            if lr_patience and lr_stale >= lr_patience:  # a plateau: smaller steps (ReduceLROnPlateau)
                lr_stale = 0
                for group in optim.param_groups:
                    group["lr"] *= 0.5
        over_time = max_seconds is not None and time.perf_counter() - t_start > max_seconds
        if stale >= patience or over_time or (max_steps is not None and steps >= max_steps):
            break
    model.load_state_dict(best_state)
    model.eval()
    meta = _meta(model, history, best_epoch, seed, batch_size, lr, patience, augmentation, mean, std, dropout,
                 time.perf_counter() - t_start)
    return TrainResult(model, meta, history)


def _meta(model: ContextCNN, history: list[dict[str, float]], best_epoch: int, seed: int, batch_size: int, lr: float,
          patience: int, augmentation: Augmentation | None, mean: list[float], std: list[float], dropout: float,
          seconds: float) -> dict[str, Any]:
    """Checkpoint meta of a training run (JSON-ready)."""
    best = history[best_epoch - 1]
    return {
        "classes": list(CLASS_NAMES), "input_size": model.input_size, "fc": list(model.fc_widths), "dropout": dropout,
        "normalization": {"mean": mean, "std": std}, "seed": int(seed), "epochs": len(history),
        "best_epoch": best_epoch, "batch_size": batch_size, "lr": lr, "patience": patience,
        "augmentation": None if augmentation is None else augmentation.__dict__.copy(),
        "metrics": {"val_accuracy": best["val_accuracy"], "train_accuracy": best["train_accuracy"],
                    "train_loss": best["loss"]},
        "train_seconds": round(seconds, 1), "version": CHECKPOINT_VERSION,
    }


# ----------------------------------------------------------------------------- checkpoints
def save_checkpoint(model: ContextCNN, meta: dict[str, Any], path: str | Path) -> Path:
    """Write {"state_dict", "meta"} with ``torch.save`` (tensors and plain JSON-like meta only)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": model.state_dict(), "meta": dict(meta)}, out)
    return out


def load_checkpoint(path: str | Path, classes: Sequence[str] = CLASS_NAMES,
                    input_size: int | None = None) -> tuple[ContextCNN, dict[str, Any]]:
    """Load a checkpoint written by :func:`save_checkpoint` (``torch.load(weights_only=True)``).

    Args:
        path: The ``.pt`` file.
        classes: The class names the caller expects, in output order.
        input_size: The input size the caller expects, or None to accept the stored one.

    Returns:
        The model in eval mode and its meta.

    Raises:
        FileNotFoundError: When the file is missing.
        ValueError: For a corrupt file, missing keys, other classes, another input size or weights that
            do not fit the architecture.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"context CNN checkpoint {p} not found")
    try:
        data = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - torch raises many types for a damaged file
        raise ValueError(f"context CNN checkpoint {p} is corrupt or not a weights-only torch file ({err})") from err
    if not isinstance(data, dict) or not isinstance(data.get("state_dict"), dict) or not isinstance(
            data.get("meta"), dict):
        raise ValueError(f"context CNN checkpoint {p} must hold a dict with 'state_dict' and 'meta'")
    meta = data["meta"]
    missing = [k for k in ("classes", "input_size", "normalization", "version") if k not in meta]
    if missing:
        raise ValueError(f"context CNN checkpoint {p}: meta lacks {missing}")
    if list(meta["classes"]) != list(classes):
        raise ValueError(f"context CNN checkpoint {p} has classes {list(meta['classes'])}, expected {list(classes)}")
    if input_size is not None and int(meta["input_size"]) != int(input_size):
        raise ValueError(f"context CNN checkpoint {p} has input size {meta['input_size']}, expected {input_size}")
    try:
        norm = meta["normalization"]
        model = ContextCNN(int(meta["input_size"]), fc=meta.get("fc", DEFAULT_FC), dropout=float(meta.get(
            "dropout", 0.25)), n_classes=len(classes), mean=norm["mean"], std=norm["std"])
        model.load_state_dict(data["state_dict"], strict=True)
    except (KeyError, TypeError, RuntimeError) as err:
        raise ValueError(f"context CNN checkpoint {p}: weights do not fit the architecture ({err})") from err
    model.eval()
    return model, meta


def default_model_path() -> Path:
    """Path of the shipped checkpoint (package data ``usan_gym.agents.models/context_cnn.pt``)."""
    return Path(str(resources.files("usan_gym.agents.models").joinpath(DEFAULT_MODEL_FILE)))


# ----------------------------------------------------------------------------- smoothing
def rolling_mean(probs: np.ndarray, window: int) -> np.ndarray:
    """Causal rolling mean (T, C) of a probability sequence (T, C) over the last ``window`` frames.

    smoothed_t = mean(probs[max(0, t - window + 1) : t + 1]) (shorter at the start), via cumulative sums.
    """
    if window < 1:
        raise ValueError(f"window must be at least 1, got {window}")
    p = np.asarray(probs, dtype=np.float64)
    if p.ndim != 2:
        raise ValueError(f"probs must be (T, C), got shape {p.shape}")
    c = np.concatenate([np.zeros((1, p.shape[1])), np.cumsum(p, axis=0)])
    t = np.arange(1, len(p) + 1)
    lo = np.maximum(t - window, 0)
    return (c[t] - c[lo]) / (t - lo)[:, None]


def flicker_per_minute(labels: np.ndarray, dt: float) -> float:
    """Label changes per minute of a per-frame label sequence (T,) taken every ``dt`` seconds.

    flicker = #{t : label_t != label_(t-1)} / (T * dt / 60).
    """
    y = np.asarray(labels)
    if dt <= 0 or y.ndim != 1:
        raise ValueError(f"need a 1-D label sequence and dt > 0, got shape {y.shape}, dt {dt}")
    if len(y) < 2:
        return 0.0
    return float(np.count_nonzero(y[1:] != y[:-1]) / (len(y) * dt / 60.0))


class LabelHold:
    """A label that switches only once another class has led for ``hold`` updates in a row.

    ``hold = 1`` reports every update's leader. The first update sets the label without waiting.
    """

    def __init__(self, hold: int = 1) -> None:
        if hold < 1:
            raise ValueError(f"hold must be at least 1, got {hold}")
        self.hold = int(hold)
        self.reset()

    def reset(self) -> None:
        """Forget the label (episode start)."""
        self._label: int | None = None
        self._challenger: tuple[int, int] = (-1, 0)  # (class, updates it has led)

    def update(self, leader: int) -> int:
        """Advance with this update's leading class; returns the label to report."""
        if self._label is None or leader == self._label:
            self._label, self._challenger = leader, (-1, 0)
            return leader
        cls, count = self._challenger
        count = count + 1 if cls == leader else 1
        if count >= self.hold:
            self._label, self._challenger = leader, (-1, 0)
        else:
            self._challenger = (leader, count)
        return self._label


class ContextClassifier:
    """Per-frame visual context with a rolling mean of the probabilities (for the agent).

    The reported label can also be held (:class:`LabelHold`): it changes only once another class has
    led the rolling mean for ``hold`` frames in a row (1 = the mean's argmax every frame), which keeps
    a room's label across the few frames of a bare wall or a doorway.

    Args:
        model: A trained :class:`ContextCNN`.
        window: Frames N averaged (1 = no smoothing).
        classes: Class names of the model's outputs.
        hold: Frames a new leading class must persist before the label switches (>= 1).
    """

    def __init__(self, model: ContextCNN, window: int = 5, classes: Sequence[str] = CLASS_NAMES,
                 hold: int = 1) -> None:
        if window < 1:
            raise ValueError(f"window must be at least 1, got {window}")
        self.model = model.eval()
        self.window = int(window)
        self.label_hold = LabelHold(hold)
        self.classes = tuple(Context(c) for c in classes)
        self._history: deque[np.ndarray] = deque(maxlen=self.window)

    @classmethod
    def pretrained(cls, window: int = 5, path: str | Path | None = None, hold: int = 1) -> ContextClassifier:
        """The shipped model (``usan_gym/agents/models/context_cnn.pt``) or the checkpoint at ``path``."""
        model, meta = load_checkpoint(default_model_path() if path is None else path)
        return cls(model, window=window, classes=meta["classes"], hold=hold)

    def reset(self) -> None:
        """Forget past frames and the held label (call at every episode start)."""
        self._history.clear()
        self.label_hold.reset()

    def probabilities(self, image: np.ndarray) -> np.ndarray:
        """Unsmoothed class probabilities (C,) of one uint8 image (H, W, 3), resized when needed."""
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[-1] != 3:
            raise ValueError(f"image must be (H, W, 3) uint8, got shape {img.shape}")
        x = resize(to_tensor(img), self.model.input_size)
        return self.model.predict_proba(x)[0].numpy().astype(np.float64)

    def predict(self, image: np.ndarray) -> tuple[Context, np.ndarray]:
        """Context (held, see the class docstring) and smoothed probabilities (C,).

        The probabilities are the mean of the last ``window`` frames'.
        """
        self._history.append(self.probabilities(image))
        probs = np.mean(np.stack(self._history), axis=0)
        return self.classes[self.label_hold.update(int(np.argmax(probs)))], probs


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return int(sum(math.prod(p.shape) for p in model.parameters() if p.requires_grad))
