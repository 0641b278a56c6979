"""The image dataset in memory (:class:`ImageDataset`) and on disk (:func:`save_dataset`, :func:`load_dataset`).

On-disk format (a folder), numpy and JSON only (no simulator needed to read it):

* ``images.npz`` (``numpy.savez_compressed``): ``images`` uint8 (N, S, S, 3); ``labels`` int64 (N,),
  index into the class names (:data:`usan_gym.types.VISUAL_CONTEXTS` order: art_gallery, hallway,
  other, vending_machine); ``seeds`` int64 (N,), the reset seed of each image; ``poses`` float32 (N, 3),
  camera pose (x [m], y [m], yaw [rad]) in its world; ``sources`` int64 (N,), index into the
  manifest's ``sources``; drive frames (:mod:`usan_gym.datasets.drive_frames`, version 3 on) also
  ``shares`` float64 (N, 3), the share of each image's pixels covered by artworks, vending machines and
  room furniture (:func:`usan_gym.views.frame_shares`); version 4 on also ``gaps`` float64 (N,), each
  frame's doorway gap [m] (:func:`usan_gym.agents.context_filter.doorway_gap`, the least since the
  previous frame).
* ``manifest.json``: ``format`` ("usan-gym-images"), ``generator_version``, ``split``, ``size``,
  ``seed``, ``per_class``, ``classes``, ``counts`` (class -> images), ``sources`` (scenario names),
  ``source_counts`` (scenario -> class -> images), ``seeds`` ({"min", "max", "resets"}),
  ``poses_per_reset``, ``views`` ({"landmark", "route"}: images of each kind), ``appearance`` (the
  overrides used, {} for the defaults).

How the images are made: :mod:`usan_gym.datasets.images`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usan_gym.types import VISUAL_CONTEXTS

FORMAT = "usan-gym-images"
#: Class names, index = label.
CLASS_NAMES: tuple[str, ...] = tuple(c.value for c in VISUAL_CONTEXTS)
ARRAYS: tuple[str, ...] = ("images", "labels", "seeds", "poses", "sources")
OPTIONAL_ARRAYS: tuple[str, ...] = ("shares", "gaps")


@dataclass(frozen=True)
class ImageDataset:
    """Images and labels of one split (see the module docstring for the fields)."""

    images: np.ndarray
    labels: np.ndarray
    seeds: np.ndarray
    poses: np.ndarray
    sources: np.ndarray
    manifest: dict[str, Any] = field(default_factory=dict)
    shares: np.ndarray | None = None
    gaps: np.ndarray | None = None

    def __len__(self) -> int:
        return int(len(self.labels))

    @property
    def classes(self) -> tuple[str, ...]:
        """Class names, index = label."""
        return tuple(self.manifest.get("classes", CLASS_NAMES))


def save_dataset(dataset: ImageDataset, folder: str | Path) -> Path:
    """Write ``images.npz`` and ``manifest.json`` into ``folder`` (created); returns the folder."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    extra = {k: v for k, v in (("shares", dataset.shares), ("gaps", dataset.gaps)) if v is not None}
    np.savez_compressed(out / "images.npz", images=dataset.images, labels=dataset.labels, seeds=dataset.seeds,
                        poses=dataset.poses, sources=dataset.sources, **extra)
    (out / "manifest.json").write_text(json.dumps(dataset.manifest, indent=2) + "\n")
    return out


def load_dataset(folder: str | Path) -> ImageDataset:
    """Read a dataset folder written by :func:`save_dataset` and check it.

    Raises:
        FileNotFoundError: When the folder or its files are missing.
        ValueError: For a corrupt or inconsistent file (shapes, dtypes, labels out of range).
    """
    root = Path(folder)
    npz_path, manifest_path = root / "images.npz", root / "manifest.json"
    for path in (npz_path, manifest_path):
        if not path.is_file():
            raise FileNotFoundError(f"image dataset: {path} not found")
    try:
        manifest = json.loads(manifest_path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"image dataset: {manifest_path} is not valid JSON ({err})") from err
    if not isinstance(manifest, Mapping) or manifest.get("format") != FORMAT:
        raise ValueError(f"image dataset: {manifest_path} is not a {FORMAT!r} manifest")
    try:
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in ARRAYS + tuple(k for k in OPTIONAL_ARRAYS if k in data.files)}
    except (OSError, ValueError, KeyError) as err:
        raise ValueError(f"image dataset: cannot read {npz_path} ({err})") from err
    return _validated(arrays, dict(manifest), npz_path)


def _validated(arrays: dict[str, np.ndarray], manifest: dict[str, Any], path: Path) -> ImageDataset:
    """The dataset of checked arrays: uint8 (N, S, S, 3) images, N rows everywhere, labels in range."""
    images, labels = arrays["images"], arrays["labels"]
    n = len(labels)
    if images.dtype != np.uint8 or images.ndim != 4 or images.shape[-1] != 3 or len(images) != n:
        raise ValueError(f"image dataset {path}: images must be uint8 (N, S, S, 3) with N = {n} labels, "
                         f"got {images.dtype} {images.shape}")
    if any(len(arrays[k]) != n for k in ("seeds", "poses", "sources")):
        raise ValueError(f"image dataset {path}: seeds / poses / sources must have {n} rows")
    classes = manifest.get("classes", list(CLASS_NAMES))
    if n and (labels.min() < 0 or labels.max() >= len(classes)):
        raise ValueError(f"image dataset {path}: labels must be in [0, {len(classes)}), "
                         f"got [{labels.min()}, {labels.max()}]")
    shares = arrays.get("shares")
    if shares is not None and (shares.shape != (n, 3) or not np.all((shares >= 0.0) & (shares <= 1.0))):
        raise ValueError(f"image dataset {path}: shares must be (N, 3) = ({n}, 3) pixel shares in [0, 1], "
                         f"got shape {shares.shape}")
    gaps = arrays.get("gaps")
    if gaps is not None and (gaps.shape != (n,) or not np.all(gaps >= 0.0)):  # False for NaN too
        raise ValueError(f"image dataset {path}: gaps must be (N,) = ({n},) doorway gaps >= 0 m, "
                         f"got shape {gaps.shape}")
    return ImageDataset(images, labels.astype(np.int64), arrays["seeds"].astype(np.int64),
                        arrays["poses"].astype(np.float32), arrays["sources"].astype(np.int64), manifest,
                        None if shares is None else shares.astype(np.float64),
                        None if gaps is None else gaps.astype(np.float64))
