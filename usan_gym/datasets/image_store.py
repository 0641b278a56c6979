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

How the images are made: :mod:`usan_gym.datasets.images`. :func:`concat_datasets` pools several folders
(drive frames of several data seeds, say) into one dataset in memory.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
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


def concat_datasets(datasets: Sequence[ImageDataset], names: Sequence[str] | None = None) -> ImageDataset:
    """One dataset of several, rows in the given order (e.g. drive frames of several data seeds, pooled).

    The manifest keeps what the parts share (``format``, ``classes``, ``size``), sums ``counts``, joins
    ``sources`` (each row's source index is remapped) and lists each part's ``split``, ``seed`` and
    ``seeds`` under ``parts``. Drive-frame sets (manifests with ``episodes``) keep their episodes in order
    and their common ``frame_every``. ``shares`` and ``gaps`` are kept when every part has them.

    Args:
        datasets: The parts (at least one).
        names: A name per part for error messages and ``parts`` (its folder, say); default its index.

    Raises:
        ValueError: For no part, parts of different classes or image sizes, or drive-frame sets recorded
            every different number of control steps (their frames would not be one period apart), or a mix
            of drive-frame sets and curated splits.
    """
    sets = list(datasets)
    labels = [str(n) for n in names] if names is not None else [str(i) for i in range(len(sets))]
    if not sets or len(labels) != len(sets):
        raise ValueError(f"need at least one dataset and one name per dataset, got {len(sets)} and {len(labels)}")
    if len(sets) == 1:
        return sets[0]
    _check_same(sets, labels, "image shape", lambda ds: tuple(ds.images.shape[1:]))
    _check_same(sets, labels, "classes", lambda ds: tuple(ds.classes))
    drive = _check_same(sets, labels, "kind (drive frames or curated)", lambda ds: "episodes" in ds.manifest)
    sources = list(dict.fromkeys(s for ds in sets for s in ds.manifest.get("sources", [])))
    remapped = [_remap_sources(ds, sources) for ds in sets]
    manifest: dict[str, Any] = {
        "format": FORMAT, "split": "+".join(str(ds.manifest.get("split", "?")) for ds in sets),
        "size": int(sets[0].images.shape[1]), "classes": list(sets[0].classes),
        "counts": {c: sum(int(ds.manifest.get("counts", {}).get(c, 0)) for ds in sets) for c in sets[0].classes},
        "sources": sources,
        "parts": [{"name": n, "split": ds.manifest.get("split"), "seed": ds.manifest.get("seed"),
                   "seeds": ds.manifest.get("seeds"), "rows": len(ds)} for n, ds in zip(labels, sets, strict=True)]}
    if drive:
        manifest["frame_every"] = _check_same(sets, labels, "frame_every", lambda ds: ds.manifest.get("frame_every"))
        manifest["episodes"] = [e for ds in sets for e in ds.manifest["episodes"]]
    optional = {k: np.concatenate([getattr(ds, k) for ds in sets])
                if all(getattr(ds, k) is not None for ds in sets) else None for k in OPTIONAL_ARRAYS}
    return ImageDataset(np.concatenate([ds.images for ds in sets]), np.concatenate([ds.labels for ds in sets]),
                        np.concatenate([ds.seeds for ds in sets]), np.concatenate([ds.poses for ds in sets]),
                        np.concatenate(remapped), manifest,
                        optional["shares"], optional["gaps"])


def _remap_sources(ds: ImageDataset, sources: Sequence[str]) -> np.ndarray:
    """A part's per-row source indices (N,) into the pooled ``sources`` list (its own when it lists none)."""
    own = ds.manifest.get("sources", [])
    if not own:
        return ds.sources
    return np.array([sources.index(s) for s in own], dtype=np.int64)[ds.sources]


def _check_same(sets: Sequence[ImageDataset], names: Sequence[str], what: str, key: Any) -> Any:
    """The value ``key(ds)`` that every part shares.

    Raises:
        ValueError: Naming the parts and their values when they differ.
    """
    values = [key(ds) for ds in sets]
    if any(v != values[0] for v in values[1:]):
        found = ", ".join(f"{n}: {v}" for n, v in zip(names, values, strict=True))
        raise ValueError(f"datasets to pool must share their {what}; got {found}")
    return values[0]
