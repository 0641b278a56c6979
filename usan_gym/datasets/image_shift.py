"""The ``shifted`` split's unseen conditions (docs/architecture.md, "Perception").

Two generations of the appearance-shift test set, both rendered by :mod:`usan_gym.datasets.images`:

* ``shifted_v1`` (generator 6's ``shifted``): wall, floor and furniture texture styles, palettes and
  light never used by train / val / test (:data:`SHIFTED_V1_APPEARANCE`); artworks, machines, the
  room geometry and the camera stay as in training.
* ``shifted`` (v2): the v1 appearance, plus

  - artwork styles and machine liveries never seen in training (:func:`restyle_landmarks` repaints
    every artwork with a Voronoi mosaic or a portrait and every vending machine with a wrapped livery,
    glass on the right, after the world is built; training only ever shows the env's "painting" and
    "machine" textures);
  - room proportions outside the training ranges (:data:`SHIFTED_LAYOUTS`, per source scenario:
    longer, narrower or wider rooms and corridors than any scenario file draws);
  - camera height and pitch outside the training jitter (:data:`SHIFTED_CAMERA`: the training views
    draw mount height +- 0.15 m and pitch +- 8 deg; shifted views draw an offset of 0.18-0.30 m and
    9-14 deg, either sign).
"""

from __future__ import annotations

import colorsys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from PIL import Image

from usan_gym.envs.textures import generate_texture

#: Appearance families of the ``shifted_v1`` and ``shifted`` splits, disjoint from the scenario defaults.
SHIFTED_V1_APPEARANCE: dict[str, Any] = {
    "texture_styles": ["marble", "tartan", "dots"],
    "palette": ["pastel", "vivid", "dark"],
    "light_ambient": [0.35, 0.48],
    "light_diffuse": [0.62, 0.8],
}
#: Source scenario -> layout ranges of the ``shifted`` split, each outside the scenario file's range.
SHIFTED_LAYOUTS: dict[str, dict[str, list[float]]] = {
    "hallway": {"length": [17.0, 20.0], "width": [3.2, 3.8]},
    "art_gallery": {"length": [13.0, 15.0], "width": [5.0, 5.7]},
    "vending_machine": {"length": [13.0, 15.0], "width": [5.0, 5.7]},
    "other": {"length": [11.5, 13.0], "width": [5.0, 5.7]},
    "join_queue": {"length": [11.5, 12.5], "width": [9.5, 10.5]},
    "multi_context": {"corridor_length": [12.5, 14.0], "corridor_width": [3.0, 3.4],
                      "room_length": [9.5, 10.5], "room_width": [8.5, 9.5]},
}
#: Camera offsets of the ``shifted`` split: |height offset| [m] and |pitch offset| [deg] drawn in these
#: ranges with a random sign (training: U(-0.15, 0.15) m and U(-8, 8) deg).
SHIFTED_CAMERA: dict[str, tuple[float, float]] = {"height_offset": (0.18, 0.30), "pitch_offset": (9.0, 14.0)}
#: Artwork styles and machine liveries of the ``shifted`` split (never in training).
ARTWORK_STYLES: tuple[str, ...] = ("mosaic", "portrait")
MACHINE_LIVERIES: tuple[str, ...] = ("wrap",)
TEXTURE_SIZE = 64  # [px], as the env's textures


def _hsv(rng: np.random.Generator, n: int, saturation: tuple[float, float], value: tuple[float, float]) -> np.ndarray:
    """(n, 3) random RGB colours in [0, 1] drawn in HSV."""
    hsv = np.stack([rng.random(n), rng.uniform(*saturation, n), rng.uniform(*value, n)], axis=1)
    return np.array([colorsys.hsv_to_rgb(*c) for c in hsv])


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    y, x = np.mgrid[0:size, 0:size] / size
    return x, y


def mosaic(rng: np.random.Generator, size: int = TEXTURE_SIZE) -> np.ndarray:
    """A Voronoi mosaic of 8-20 flat cells with dark grout, (size, size, 3) in [0, 1]."""
    x, y = _grid(size)
    k = int(rng.integers(8, 21))
    sites, colors = rng.random((k, 2)), _hsv(rng, k, (0.3, 0.9), (0.4, 1.0))
    d = np.hypot(x[None] - sites[:, 0, None, None], y[None] - sites[:, 1, None, None])
    nearest = np.sort(d, axis=0)
    img = colors[np.argmin(d, axis=0)]
    img[(nearest[1] - nearest[0]) < 0.02] = 0.08
    return img


def portrait(rng: np.random.Generator, size: int = TEXTURE_SIZE) -> np.ndarray:
    """A portrait: a dark vertical-gradient ground, an oval head on shoulders, (size, size, 3) in [0, 1]."""
    x, y = _grid(size)
    ground, figure, face = _hsv(rng, 3, (0.2, 0.7), (0.15, 0.9))
    img = ground[None, None] * (0.5 + 0.5 * y[..., None])
    cx = rng.uniform(0.4, 0.6)
    shoulders = (y > 0.7) & (np.abs(x - cx) < 0.38 - 0.3 * (1 - y))
    head = ((x - cx) / 0.16) ** 2 + ((y - 0.42) / 0.22) ** 2 < 1.0
    img[shoulders] = figure
    img[head] = face
    return img


def wrap(rng: np.random.Generator, size: int = TEXTURE_SIZE) -> np.ndarray:
    """A wrapped machine livery: diagonal bands, a round logo, a narrow glass column on the right."""
    x, y = _grid(size)
    c = _hsv(rng, 3, (0.6, 1.0), (0.5, 1.0))
    bands = (np.floor((x + y) * rng.integers(3, 7)) % 2).astype(int)
    img = np.where((bands == 0)[..., None], c[0], c[1])
    img[np.hypot(x - 0.3, y - 0.35) < 0.16] = c[2]
    glass = (x > 0.62) & (x < 0.92) & (y > 0.1) & (y < 0.9)
    img[glass] = [0.55, 0.7, 0.8]
    img[glass & ((y * 8) % 1 < 0.12)] = [0.9, 0.9, 0.9]
    return img


_PAINTERS = {"mosaic": mosaic, "portrait": portrait, "wrap": wrap}
#: Landmark styles of the ``shifted`` split: box kind -> styles.
SHIFTED_LANDMARK_STYLES: dict[str, tuple[str, ...]] = {"artwork": ARTWORK_STYLES, "vending_machine": MACHINE_LIVERIES}
#: Landmark randomization of training data (``ImageDatasetConfig.landmark_restyle``): the wall / floor styles
#: every training split already shows, never the shifted split's, so a landmark is learned by its shape.
TRAIN_LANDMARK_STYLES: dict[str, tuple[str, ...]] = {
    "artwork": ("stripes", "checker", "noise", "blobs", "gradient"),
    "vending_machine": ("stripes", "checker", "noise", "blobs", "gradient"),
}


def _paint(style: str, rng: np.random.Generator) -> np.ndarray:
    """A (64, 64, 3) uint8 texture of one of this module's styles or of the env's (:mod:`usan_gym.envs.textures`)."""
    if style in _PAINTERS:
        return (np.clip(_PAINTERS[style](rng), 0, 1) * 255).astype(np.uint8)
    return generate_texture(style, rng, TEXTURE_SIZE)


def restyle_landmarks(env: Any, rng: np.random.Generator, folder: Path | None = None,
                      styles: dict[str, tuple[str, ...]] | None = None) -> int:
    """Repaint every artwork and vending machine of a reset env; returns how many.

    Each artwork / machine gets a style drawn from ``styles`` (box kind -> styles; default
    :data:`SHIFTED_LANDMARK_STYLES`, the unseen ones), as a fresh texture drawn from ``rng`` (PNG files in
    ``folder``, a temporary folder by default). Only the picture changes: geometry, segmentation and
    labels are those of the built world.
    """
    world, layout = env.world, env.layout
    table = SHIFTED_LANDMARK_STYLES if styles is None else styles
    out = Path(folder or tempfile.mkdtemp(prefix="usan_gym_shift_"))
    out.mkdir(parents=True, exist_ok=True)
    done = 0
    for i, (body, box) in enumerate(zip(world.box_body_ids, layout.boxes, strict=True)):
        kind_styles = table.get(box.kind)
        if not kind_styles:
            continue
        style = kind_styles[int(rng.integers(len(kind_styles)))]
        path = out / f"shift_{i}.png"
        Image.fromarray(_paint(style, rng)).save(path)
        tex = p.loadTexture(str(path), physicsClientId=world.client)
        p.changeVisualShape(int(body), -1, textureUniqueId=tex, rgbaColor=[1.0, 1.0, 1.0, 1.0],
                            physicsClientId=world.client)
        done += 1
    return done


def camera_offsets(rng: np.random.Generator, n: int, shifted: bool, height_jitter: float,
                   pitch_jitter: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-view camera height offsets (n,) [m] and pitch offsets (n,) [deg].

    Training views: U(-jitter, jitter); shifted views: a magnitude from :data:`SHIFTED_CAMERA` with a
    random sign, outside the training jitter.
    """
    if not shifted:
        return rng.uniform(-1, 1, n) * height_jitter, rng.uniform(-1, 1, n) * pitch_jitter
    sign = np.where(rng.random((2, n)) < 0.5, -1.0, 1.0)
    return (sign[0] * rng.uniform(*SHIFTED_CAMERA["height_offset"], n),
            sign[1] * rng.uniform(*SHIFTED_CAMERA["pitch_offset"], n))
