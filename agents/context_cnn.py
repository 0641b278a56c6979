"""The paper's visual context classifier: a shallow VGG-like CNN over the robot's camera image.

Architecture (paper section "Context Model"; docs/architecture.md, "Perception"), input (B, 3, S, S)
with S divisible by 8:

    conv1 - conv2 - pool - dropout - conv3 - conv4 - conv5 - pool - dropout
    - conv6 - conv7 - conv8 - pool - dropout - flatten - fc1 - dropout - fc2 - fc3 - fc4 - softmax

every conv with 32 filters of 3 x 3, stride 1, "same" padding (1 px) and ReLU; every pool 2 x 2 max
(so the flattened size is 32 * (S / 8)^2); fc1-fc3 with ReLU; fc4 gives the 4 logits over
:data:`usan_gym.types.VISUAL_CONTEXTS` (art_gallery, hallway, other, vending_machine) and
softmax(logits)_k = exp(z_k) / sum_j exp(z_j) the class probabilities.

Pixels enter as x = (rgb / 255 - mean) / std per channel, with the training set's mean and std kept in
the model's buffers and in the checkpoint's meta. The training loop is
:mod:`usan_gym.training.context_cnn`; this module holds what the agent runs: the network, the image to
tensor conversion, the checkpoint format and the per-frame classifier.

On a video the per-frame labels flicker; :class:`ContextClassifier` passes each frame's label through
the context filter (:mod:`usan_gym.agents.context_filter`, a discrete Bayes filter that replaces the
paper's rolling mean). :func:`flicker_per_minute` measures the flicker; :func:`rolling_mean` is kept
to compare with the paper's smoothing.

torch is imported on first use (:func:`network_class`, the tensor and checkpoint functions): importing
this module, as the USAN agent with oracle contexts and ``usan-gym --help`` do, does not load it.
``ContextCNN`` is a module attribute made on first access (``from usan_gym.agents.context_cnn import
ContextCNN`` loads torch); library code that must stay light until it builds a network calls
:func:`network_class` inside its functions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from usan_gym.agents.context_filter import ContextFilter
from usan_gym.types import VISUAL_CONTEXTS, Context

if TYPE_CHECKING:
    import torch
    from torch import nn

CHECKPOINT_VERSION = 1
CLASS_NAMES: tuple[str, ...] = tuple(c.value for c in VISUAL_CONTEXTS)
CONV_LAYERS = 8
FILTERS = 32
KERNEL = 3
POOL_AFTER = (2, 5, 8)  # 1-based conv indices followed by a 2x2 max-pool and dropout
DEFAULT_FC: tuple[int, int, int] = (128, 64, 32)
DEFAULT_MODEL_FILE = "context_cnn.pt"


# ----------------------------------------------------------------------------- the network
@cache
def network_class() -> type[nn.Module]:
    """The class ``ContextCNN``, a ``torch.nn.Module``, defined on the first call (see the module docstring).

    ``ContextCNN(input_size=64, fc=DEFAULT_FC, dropout=0.25, n_classes=4, mean=(0.5,) * 3, std=(0.25,) * 3)``:

    * ``input_size``: square input side S [px]; a multiple of 8, >= 8 (default 64, paper 256);
    * ``fc``: widths of fc1, fc2, fc3 (fc4 has one unit per class);
    * ``dropout``: dropout probability after each pooling and between fc1 and fc2;
    * ``n_classes``: output classes (4);
    * ``mean`` / ``std``: per-channel mean and standard deviation of rgb / 255 used to normalize the input.

    Its ``forward(x)`` maps images (B, 3, S, S) with values rgb / 255 in [0, 1] to logits (B, n_classes),
    ``predict_proba(x)`` to softmax probabilities without gradient; ``input_size``, ``fc_widths`` and
    ``dropout_p`` keep the constructor's arguments, the buffers ``mean`` / ``std`` the normalization.
    """
    # lazy: torch takes about a second to import and nn.Module is the class's base; the agent with oracle
    # contexts and `usan-gym --help` import this module without building a network
    import torch
    from torch import nn

    class ContextCNN(nn.Module):
        """The paper's CNN (see the module docstring and :func:`network_class`)."""

        def __init__(self, input_size: int = 64, fc: Sequence[int] = DEFAULT_FC, dropout: float = 0.25,
                     n_classes: int = len(CLASS_NAMES), mean: Sequence[float] = (0.5, 0.5, 0.5),
                     std: Sequence[float] = (0.25, 0.25, 0.25)) -> None:
            super().__init__()
            _check_arguments(input_size, fc, dropout)
            self.input_size = int(input_size)
            self.fc_widths = tuple(int(w) for w in fc)
            self.dropout_p = float(dropout)
            self.features, self.classifier = _layers(self.input_size, self.fc_widths, dropout, n_classes)
            _init_weights(self)
            self.register_buffer("mean", _channel_tensor(mean, "mean"))
            self.register_buffer("std", _channel_tensor(std, "std"))
            if torch.any(self.std <= 0):
                raise ValueError(f"std must be positive, got {list(std)}")

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            """Logits (B, n_classes) of images (B, 3, S, S) with values rgb / 255 in [0, 1]."""
            if x.ndim != 4 or x.shape[1] != 3 or x.shape[2] != self.input_size or x.shape[3] != self.input_size:
                raise ValueError(f"ContextCNN expects (B, 3, {self.input_size}, {self.input_size}), "
                                 f"got {tuple(x.shape)}")
            return self.classifier(self.features((x - self.mean) / self.std))

        def predict_proba(self, x: torch.Tensor) -> torch.Tensor:
            """Class probabilities softmax(logits) (B, n_classes), rows summing to 1 (no gradient)."""
            with torch.no_grad():
                return torch.softmax(self.forward(x), dim=1)

    ContextCNN.__qualname__ = "ContextCNN"  # pickled and printed by its module attribute's name
    return ContextCNN


def __getattr__(name: str) -> Any:
    """``ContextCNN``, made on first access by :func:`network_class` (which imports torch)."""
    if name == "ContextCNN":
        return network_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _check_arguments(input_size: int, fc: Sequence[int], dropout: float) -> None:
    """The constructor's argument checks (ValueError naming the argument)."""
    if input_size < 8 or input_size % 8:
        raise ValueError(f"input_size must be a positive multiple of 8 (3 poolings), got {input_size}")
    if len(fc) != 3 or any(int(w) < 1 for w in fc):
        raise ValueError(f"fc must give 3 positive widths (fc1, fc2, fc3), got {tuple(fc)}")
    if not 0.0 <= dropout < 1.0:
        raise ValueError(f"dropout must be in [0, 1), got {dropout}")


def _layers(input_size: int, fc: tuple[int, ...], dropout: float,
            n_classes: int) -> tuple[nn.Sequential, nn.Sequential]:
    """The ``features`` (convs, pools, dropouts) and ``classifier`` (flatten, fc1-fc4) stacks, in that order."""
    # lazy: torch takes about a second to import; only building a network needs it
    from torch import nn

    layers: list[nn.Module] = []
    for i in range(1, CONV_LAYERS + 1):
        layers += [nn.Conv2d(3 if i == 1 else FILTERS, FILTERS, KERNEL, stride=1, padding="same"), nn.ReLU()]
        if i in POOL_AFTER:
            layers += [nn.MaxPool2d(2), nn.Dropout(dropout)]
    features = nn.Sequential(*layers)
    flat = FILTERS * (input_size // 8) ** 2
    w1, w2, w3 = fc
    classifier = nn.Sequential(
        nn.Flatten(), nn.Linear(flat, w1), nn.ReLU(), nn.Dropout(dropout),
        nn.Linear(w1, w2), nn.ReLU(), nn.Linear(w2, w3), nn.ReLU(), nn.Linear(w3, n_classes),
    )
    return features, classifier


def _init_weights(model: nn.Module) -> None:
    """He (Kaiming) normal weights for the ReLU layers, Glorot for fc4, zero biases.

    PyTorch's default init leaves this 12-layer ReLU stack stuck near the uniform prediction
    (loss ln 4) for many steps; He init, std = sqrt(2 / fan_in), keeps activations O(1).
    """
    # lazy: torch takes about a second to import; only building a network needs it
    from torch import nn

    layers = [m for m in model.modules() if isinstance(m, nn.Conv2d | nn.Linear)]
    for m in layers[:-1]:
        nn.init.kaiming_normal_(m.weight, nonlinearity="relu")
        nn.init.zeros_(m.bias)
    nn.init.xavier_uniform_(layers[-1].weight)
    nn.init.zeros_(layers[-1].bias)


def _channel_tensor(values: Sequence[float], name: str) -> torch.Tensor:
    """Three finite per-channel numbers as a (1, 3, 1, 1) float32 tensor."""
    # lazy: torch takes about a second to import; only building a network needs it
    import torch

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
    # lazy: torch takes about a second to import; only running the network needs it
    import torch

    return torch.from_numpy(np.ascontiguousarray(arr)).permute(0, 3, 1, 2).float().div_(255.0)


def resize(x: torch.Tensor, size: int) -> torch.Tensor:
    """Bilinear (antialiased) resize of (B, 3, H, W) to (B, 3, size, size); a no-op at that size."""
    if x.shape[-2:] == (size, size):
        return x
    # lazy: torch takes about a second to import; only running the network needs it
    import torch.nn.functional as F

    return F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False, antialias=True)


def predict_probabilities(model: nn.Module, images: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """Softmax outputs (N, K) float64 of a ``ContextCNN`` on uint8 images (N, H, W, 3), in eval mode, in batches.

    Images are resized to the model's input when needed; the arg-max of a row is the CNN's label.
    """
    model.eval()  # inference: no dropout (predict_proba runs without gradients)
    out = [model.predict_proba(resize(to_tensor(images[start:start + batch_size]), model.input_size))
           .numpy().astype(np.float64) for start in range(0, len(images), batch_size)]
    return np.concatenate(out) if out else np.zeros((0, len(CLASS_NAMES)))


# ----------------------------------------------------------------------------- checkpoints
def save_checkpoint(model: nn.Module, meta: dict[str, Any], path: str | Path) -> Path:
    """Write a ``ContextCNN``'s {"state_dict", "meta"} with ``torch.save`` (tensors and plain JSON-like meta only)."""
    # lazy: torch takes about a second to import; only writing a checkpoint needs it
    import torch

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": model.state_dict(), "meta": dict(meta)}, out)
    return out


def load_checkpoint(path: str | Path, classes: Sequence[str] = CLASS_NAMES,
                    input_size: int | None = None) -> tuple[nn.Module, dict[str, Any]]:
    """Load a checkpoint written by :func:`save_checkpoint` (``torch.load(weights_only=True)``).

    Args:
        path: The ``.pt`` file.
        classes: The class names the caller expects, in output order.
        input_size: The input size the caller expects, or None to accept the stored one.

    Returns:
        The ``ContextCNN`` in eval mode and its meta.

    Raises:
        FileNotFoundError: When the file is missing.
        ValueError: For a corrupt file, missing keys, other classes, another input size or weights that
            do not fit the architecture.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"context CNN checkpoint {p} not found")
    # lazy: torch takes about a second to import; only reading a checkpoint needs it
    import torch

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
        model = network_class()(int(meta["input_size"]), fc=meta.get("fc", DEFAULT_FC), dropout=float(meta.get(
            "dropout", 0.25)), n_classes=len(classes), mean=norm["mean"], std=norm["std"])
        model.load_state_dict(data["state_dict"], strict=True)
    except (KeyError, TypeError, RuntimeError) as err:
        raise ValueError(f"context CNN checkpoint {p}: weights do not fit the architecture ({err})") from err
    model.eval()
    return model, meta


def default_model_path() -> Path:
    """Path of the shipped checkpoint (package data ``usan_gym.agents.models/context_cnn.pt``)."""
    return Path(str(resources.files("usan_gym.agents.models").joinpath(DEFAULT_MODEL_FILE)))


# ----------------------------------------------------------------------------- smoothing and flicker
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


class ContextClassifier:
    """Per-frame visual context for the agent: the CNN, then the context filter.

    Each call of :meth:`predict` runs the CNN on one frame and advances the
    :class:`~usan_gym.agents.context_filter.ContextFilter` with its arg-max label and top probability;
    the reported context is the belief's arg-max and the probabilities are the belief. Without a filter the CNN's own
    probabilities are reported (one frame, no memory).

    Args:
        model: A trained ``ContextCNN`` (:func:`network_class`).
        context_filter: The Bayes filter over the contexts, or None for the raw CNN.
        classes: Class names of the model's outputs (the filter's order).
    """

    def __init__(self, model: nn.Module, context_filter: ContextFilter | None = None,
                 classes: Sequence[str] = CLASS_NAMES) -> None:
        self.model = model.eval()
        self.context_filter = context_filter
        self.classes = tuple(Context(c) for c in classes)
        if context_filter is not None and context_filter.k != len(self.classes):
            raise ValueError(f"the context filter has {context_filter.k} contexts, the model {len(self.classes)}")

    @classmethod
    def pretrained(cls, context_filter: ContextFilter | None = None,
                   path: str | Path | None = None) -> ContextClassifier:
        """The shipped model (``usan_gym/agents/models/context_cnn.pt``) or the checkpoint at ``path``."""
        model, meta = load_checkpoint(default_model_path() if path is None else path)
        return cls(model, context_filter=context_filter, classes=meta["classes"])

    def reset(self) -> None:
        """Forget the belief (call at every episode start)."""
        if self.context_filter is not None:
            self.context_filter.reset()

    def probabilities(self, image: np.ndarray) -> np.ndarray:
        """Unfiltered class probabilities (C,) of one uint8 image (H, W, 3), resized when needed."""
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[-1] != 3:
            raise ValueError(f"image must be (H, W, 3) uint8, got shape {img.shape}")
        x = resize(to_tensor(img), self.model.input_size)
        return self.model.predict_proba(x)[0].numpy().astype(np.float64)

    def predict(self, image: np.ndarray, doorway_gap: float | None = None) -> tuple[Context, np.ndarray]:
        """Context and probabilities (C,): the filter's belief after this frame (the CNN's without a filter).

        ``doorway_gap`` [m]: the frame's doorway gap, for a filter whose transitions follow doorways
        (:meth:`~usan_gym.agents.context_filter.ContextFilter.update`).
        """
        probs = self.probabilities(image)
        if self.context_filter is not None:
            probs = self.context_filter.update(int(np.argmax(probs)), float(np.max(probs)), doorway_gap)
        return self.classes[int(np.argmax(probs))], probs


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return int(sum(math.prod(p.shape) for p in model.parameters() if p.requires_grad))
