"""Procedural textures (numpy), written to PNG files that PyBullet's Tiny renderer loads.

Every style is a function of a generator, so the textures of an episode follow from its seed.
"painting" (artworks) and "machine" (vending machine fronts) are the object styles; the others
decorate walls, floors and furniture. Textures are small (default 64 x 64 px).
"""

from __future__ import annotations

import colorsys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image

OBJECT_STYLES: tuple[str, ...] = ("painting", "machine")


def _colors(rng: np.random.Generator, n: int, saturation: tuple[float, float] = (0.3, 0.9),
            value: tuple[float, float] = (0.35, 1.0)) -> np.ndarray:
    """(n, 3) random colours in [0, 1] drawn in HSV."""
    hsv = np.stack([rng.random(n), rng.uniform(*saturation, n), rng.uniform(*value, n)], axis=1)
    return np.array([colorsys.hsv_to_rgb(*c) for c in hsv])


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    y, x = np.mgrid[0:size, 0:size] / size
    return x, y


def _stripes(rng: np.random.Generator, size: int) -> np.ndarray:
    x, y = _grid(size)
    angle = rng.uniform(0, np.pi)
    phase = (np.cos(angle) * x + np.sin(angle) * y) * rng.integers(2, 9)
    c = _colors(rng, 2)
    return np.where((np.floor(phase) % 2 == 0)[..., None], c[0], c[1])


def _checker(rng: np.random.Generator, size: int) -> np.ndarray:
    x, y = _grid(size)
    n = rng.integers(2, 9)
    c = _colors(rng, 2)
    return np.where(((np.floor(x * n) + np.floor(y * n)) % 2 == 0)[..., None], c[0], c[1])


def _smooth_noise(rng: np.random.Generator, size: int, cells: int) -> np.ndarray:
    """Bilinearly upsampled value noise in [0, 1], (size, size)."""
    coarse = rng.random((cells + 1, cells + 1))
    t = np.linspace(0, cells, size, endpoint=False)
    i = t.astype(int)
    f = t - i
    a = coarse[i][:, i] * (1 - f)[None, :] + coarse[i][:, i + 1] * f[None, :]
    b = coarse[i + 1][:, i] * (1 - f)[None, :] + coarse[i + 1][:, i + 1] * f[None, :]
    return a * (1 - f)[:, None] + b * f[:, None]


def _noise(rng: np.random.Generator, size: int) -> np.ndarray:
    n = _smooth_noise(rng, size, int(rng.integers(3, 9)))
    c = _colors(rng, 2)
    return c[0] * n[..., None] + c[1] * (1 - n[..., None])


def _blobs(rng: np.random.Generator, size: int) -> np.ndarray:
    x, y = _grid(size)
    k = int(rng.integers(3, 8))
    centres, radii, c = rng.random((k, 2)), rng.uniform(0.08, 0.3, k), _colors(rng, k + 1)
    d = np.hypot(x[None] - centres[:, 0, None, None], y[None] - centres[:, 1, None, None]) / radii[:, None, None]
    inside = d < 1.0
    top = np.where(inside.any(axis=0), k - 1 - np.argmax(inside[::-1], axis=0), k)
    return c[top]


def _gradient(rng: np.random.Generator, size: int) -> np.ndarray:
    x, y = _grid(size)
    angle = rng.uniform(0, 2 * np.pi)
    t = np.clip(0.5 + (np.cos(angle) * (x - 0.5) + np.sin(angle) * (y - 0.5)), 0, 1)[..., None]
    c = _colors(rng, 2)
    return c[0] * t + c[1] * (1 - t)


def _marble(rng: np.random.Generator, size: int) -> np.ndarray:
    x, y = _grid(size)
    n = _smooth_noise(rng, size, 4)
    t = (0.5 + 0.5 * np.sin((x + y) * rng.uniform(6, 14) + 6 * n))[..., None]
    c = _colors(rng, 2, saturation=(0.0, 0.3), value=(0.5, 1.0))
    return c[0] * t + c[1] * (1 - t)


def _tartan(rng: np.random.Generator, size: int) -> np.ndarray:
    x, y = _grid(size)
    n = rng.integers(3, 7)
    c = _colors(rng, 3)
    bx, by = (np.floor(x * n * 2) % 3).astype(int), (np.floor(y * n * 2) % 3).astype(int)
    return 0.5 * (c[bx] + c[by])


def _dots(rng: np.random.Generator, size: int) -> np.ndarray:
    x, y = _grid(size)
    n = rng.integers(3, 9)
    c = _colors(rng, 2)
    d = np.hypot((x * n) % 1 - 0.5, (y * n) % 1 - 0.5)
    return np.where((d < rng.uniform(0.15, 0.4))[..., None], c[0], c[1])


def _painting(rng: np.random.Generator, size: int) -> np.ndarray:
    """An abstract or landscape-like picture: a sky/ground split with shapes, in vivid colours."""
    x, y = _grid(size)
    c = _colors(rng, 6, saturation=(0.4, 1.0), value=(0.3, 1.0))
    horizon = rng.uniform(0.3, 0.7) + 0.1 * np.sin(x * rng.uniform(3, 12))
    img = np.where((y < horizon)[..., None], c[0], c[1]) * (0.7 + 0.3 * _smooth_noise(rng, size, 6))[..., None]
    for k in range(2, 2 + int(rng.integers(1, 5))):
        cx, cy, r = rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9), rng.uniform(0.05, 0.2)
        mask = np.hypot(x - cx, y - cy) < r
        img[mask] = c[k]
    return img


def _machine(rng: np.random.Generator, size: int) -> np.ndarray:
    """A vending machine front: a body colour, a glass panel with rows of products, a coin panel."""
    x, y = _grid(size)
    body, glass = _colors(rng, 1, (0.5, 1.0), (0.4, 0.9))[0], np.array([0.15, 0.18, 0.22])
    img = np.broadcast_to(body, (size, size, 3)).copy()
    in_glass = (x > 0.08) & (x < 0.7) & (y > 0.06) & (y < 0.8)
    img[in_glass] = glass
    rows, cols = int(rng.integers(4, 7)), int(rng.integers(4, 7))
    products = _colors(rng, rows * cols, (0.5, 1.0), (0.6, 1.0)).reshape(rows, cols, 3)
    gx, gy = (x - 0.08) / 0.62, (y - 0.06) / 0.74
    ri, ci = np.clip((gy * rows).astype(int), 0, rows - 1), np.clip((gx * cols).astype(int), 0, cols - 1)
    fx, fy = (gx * cols) % 1, (gy * rows) % 1
    item = in_glass & (fx > 0.2) & (fx < 0.8) & (fy > 0.25) & (fy < 0.85)
    img[item] = products[ri[item], ci[item]]
    panel = (x > 0.76) & (x < 0.92) & (y > 0.2) & (y < 0.5)
    img[panel] = [0.1, 0.1, 0.1]
    img[(x > 0.1) & (x < 0.68) & (y > 0.84) & (y < 0.94)] = [0.05, 0.05, 0.05]
    return img


STYLES: dict[str, Callable[[np.random.Generator, int], np.ndarray]] = {
    "stripes": _stripes,
    "checker": _checker,
    "noise": _noise,
    "blobs": _blobs,
    "gradient": _gradient,
    "marble": _marble,
    "tartan": _tartan,
    "dots": _dots,
    "painting": _painting,
    "machine": _machine,
}


def generate_texture(style: str, rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """A (size, size, 3) uint8 texture of the given style.

    Raises:
        ValueError: For an unknown style.
    """
    if style not in STYLES:
        raise ValueError(f"unknown texture style {style!r}; known: {sorted(STYLES)}")
    img = STYLES[style](rng, size)
    return (np.clip(img, 0.0, 1.0) * 255).astype(np.uint8)


def write_texture(image: np.ndarray, folder: Path, name: str) -> Path:
    """Save a texture as PNG in ``folder`` and return its path."""
    path = folder / f"{name}.png"
    Image.fromarray(image).save(path)
    return path
