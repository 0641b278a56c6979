"""Small raster-drawing helpers of the pictures (PIL and numpy): shapes in pixel space, fonts, labels, blending.

Used by the top-down renderer (:mod:`usan_gym.envs.render`), the human window
(:mod:`usan_gym.envs.display`) and the animation frames (``usan_gym.experiments.animation``). Pixel
coordinates are PIL's: ``(u, v)`` = (column, row), pixel ``c`` centred on ``u = c``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from PIL import Image, ImageDraw, ImageFont

RGB = tuple[int, int, int]
RGBA = tuple[int, int, int, int]

SEPARATOR_COLOR: RGB = (40, 40, 40)
PAD_COLOR: RGB = (255, 255, 255)
TEXT_COLOR: RGB = (25, 25, 25)
HALO_COLOR: RGB = (255, 255, 255)

#: Scale-bar lengths to choose from [m].
NICE_LENGTHS: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)


def unit_to_rgb(color: tuple[float, ...]) -> RGB:
    """Convert an RGB(A) colour in [0, 1] to 8-bit RGB: ``round(255 * clip(c, 0, 1))``."""
    c = np.round(255.0 * np.clip(np.asarray(color[:3], dtype=np.float64), 0.0, 1.0)).astype(int)
    return int(c[0]), int(c[1]), int(c[2])


def circle_boxes(centers: np.ndarray, radius: float) -> np.ndarray:
    """PIL bounding boxes (N, 4) = (u - r, v - r, u + r, v + r) of circles centred at (N, 2) [px]."""
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    return np.concatenate([c - radius, c + radius], axis=1)


def heading_segments(centers: np.ndarray, headings: np.ndarray, length: float) -> np.ndarray:
    """Image-space segments (N, 4) from each centre along its world heading.

    With image rows growing downwards the end point is ``(u + L cos(h), v - L sin(h))`` [px].
    """
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    h = np.asarray(headings, dtype=np.float64).reshape(-1)
    end = c + length * np.stack([np.cos(h), -np.sin(h)], axis=-1)
    return np.concatenate([c, end], axis=1)


def cross_segments(centers: np.ndarray, half: float) -> np.ndarray:
    """Two diagonal segments per centre forming an 'x' of half-size ``half`` [px]: (2N, 4)."""
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    d1 = np.array([half, half])
    d2 = np.array([half, -half])
    a = np.concatenate([c - d1, c + d1], axis=1)
    b = np.concatenate([c - d2, c + d2], axis=1)
    return np.concatenate([a, b], axis=0)


def dash_segments(start: np.ndarray, end: np.ndarray, dash: float, period: float) -> np.ndarray:
    """Dashes (K, 2, 2) along the segment start -> end (any unit).

    Dash k spans arc lengths ``[k * period, min(k * period + dash, L)]`` with ``L = |end - start|``.
    """
    start = np.asarray(start, dtype=np.float64)
    d = np.asarray(end, dtype=np.float64) - start
    length = float(np.linalg.norm(d))
    if length <= 0.0:
        return np.zeros((0, 2, 2))
    t0 = np.arange(0.0, length, period)
    t1 = np.minimum(t0 + dash, length)
    direction = d / length
    return np.stack([start + t0[:, None] * direction, start + t1[:, None] * direction], axis=1)


def triangle(center: np.ndarray, yaw: float, size: float) -> np.ndarray:
    """Vertices (3, 2) of an isosceles triangle at ``center`` pointing along ``yaw`` (world frame, [m]).

    Tip at ``center + size * d`` with ``d = (cos, sin)(yaw)``; base corners at
    ``center - 0.6 size * d +- 0.6 size * n``, ``n`` the left normal of ``d``.
    """
    d = np.array([math.cos(yaw), math.sin(yaw)])
    n = np.array([-d[1], d[0]])
    c = np.asarray(center, dtype=np.float64)[:2]
    return np.stack([c + size * d, c - 0.6 * size * d + 0.6 * size * n, c - 0.6 * size * d - 0.6 * size * n])


@functools.lru_cache(maxsize=16)
def font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's bundled font at ``size`` px (a bitmap font of fixed size where FreeType is missing)."""
    return ImageFont.load_default(size=size)


def text_size(text: str, size: int) -> tuple[int, int]:
    """Width and height [px] of ``text`` in :func:`font` ``(size)``."""
    left, top, right, bottom = font(size).getbbox(text)
    return int(math.ceil(right - min(left, 0))), int(math.ceil(bottom - min(top, 0)))


def draw_label(draw: ImageDraw.ImageDraw, xy: tuple[float, float], text: str, size: int,
               fill: RGB = TEXT_COLOR, halo: RGB | None = HALO_COLOR, anchor: str = "la") -> None:
    """Draw ``text`` at ``xy`` [px] (PIL anchor, default left-ascender), with a 2 px halo when ``halo``."""
    stroke = 2 if halo is not None else 0
    draw.text(xy, text, fill=fill, font=font(size), anchor=anchor, stroke_width=stroke, stroke_fill=halo)


def nice_length(span: float, fraction: float = 0.2) -> float:
    """The longest of :data:`NICE_LENGTHS` not above ``fraction * span`` (the shortest if none is) [m]."""
    target = fraction * float(span)
    lengths = np.asarray(NICE_LENGTHS)
    fitting = lengths[lengths <= target]
    return float(fitting[-1]) if fitting.size else float(lengths[0])


def blend(image: np.ndarray, mask: np.ndarray, color: RGB, alpha: float) -> None:
    """In place: ``image[mask] = (1 - alpha) image[mask] + alpha color`` (rounded), for (H, W, 3) uint8."""
    if not mask.any():
        return
    region = image[mask].astype(np.float32)
    image[mask] = np.round((1.0 - alpha) * region + alpha * np.asarray(color, dtype=np.float32)).astype(np.uint8)


def mask_outline(mask: np.ndarray) -> np.ndarray:
    """Pixels of ``mask`` (H, W) bool with a 4-neighbour outside it (the image border counts as outside)."""
    padded = np.pad(mask, 1, constant_values=False)
    inner = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    return mask & ~inner


def to_rgb(image: np.ndarray, name: str) -> np.ndarray:
    """Validate an image and return it as (h, w, 3) uint8 (grey replicated, alpha dropped)."""
    a = np.asarray(image)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"{name} must be (H, W), (H, W, 3) or (H, W, 4), got {a.shape}")
    return np.ascontiguousarray(a[..., :3]).astype(np.uint8, copy=False)


def scale_nearest(image: np.ndarray, factor: int) -> np.ndarray:
    """Enlarge (h, w, 3) by an integer ``factor`` >= 1, nearest neighbour (each pixel a factor x factor block)."""
    return np.repeat(np.repeat(image, factor, axis=0), factor, axis=1)


def compose_side_by_side(top: np.ndarray, camera: np.ndarray | None, separator: int = 2) -> np.ndarray:
    """Put the camera image to the right of the top view, in one frame of the top view's height.

    The camera image (h, w) is scaled by nearest neighbour with an integer factor: up by
    ``k = H // h`` when ``h <= H`` (so ``k * h <= H`` is as close to H as possible from below), else
    down by keeping every ``d = ceil(h / H)``-th row and column. It is centred vertically on a white
    pad; a ``separator``-pixel dark column divides the two.

    Args:
        top: (H, W, 3) uint8 top view.
        camera: (h, w, 3) uint8 camera image, or None.
        separator: Width of the dividing column [px].

    Returns:
        ``top`` itself (as uint8 RGB) without a camera, else (H, W + separator + w', 3) uint8 where
        ``w' = k * w`` (or ``ceil(w / d)``).

    """
    top_rgb = to_rgb(top, "compose_side_by_side: top")
    if camera is None:
        return top_rgb
    cam = to_rgb(camera, "compose_side_by_side: camera")
    height = top_rgb.shape[0]
    if cam.shape[0] <= height:
        cam = scale_nearest(cam, height // cam.shape[0])
    else:
        d = -(-cam.shape[0] // height)
        cam = cam[::d, ::d]
    out = np.empty((height, top_rgb.shape[1] + separator + cam.shape[1], 3), dtype=np.uint8)
    out[:, : top_rgb.shape[1]] = top_rgb
    out[:, top_rgb.shape[1] : top_rgb.shape[1] + separator] = SEPARATOR_COLOR
    right = out[:, top_rgb.shape[1] + separator :]
    right[:] = PAD_COLOR
    y0 = (height - cam.shape[0]) // 2
    right[y0 : y0 + cam.shape[0]] = cam
    return out


def paste(canvas: Image.Image, image: np.ndarray, xy: tuple[int, int]) -> None:
    """Paste an (h, w, 3) uint8 array into a PIL canvas with its top-left corner at ``xy`` [px]."""
    canvas.paste(Image.fromarray(to_rgb(image, "paste: image")), (int(xy[0]), int(xy[1])))


def hstack(images: list[np.ndarray], separator: int = 2) -> np.ndarray:
    """Images side by side, top-aligned on a white pad of the tallest one's height, divided by dark columns."""
    arrays = [to_rgb(a, "hstack: image") for a in images]
    height = max(a.shape[0] for a in arrays)
    width = sum(a.shape[1] for a in arrays) + separator * (len(arrays) - 1)
    out = np.full((height, width, 3), PAD_COLOR, dtype=np.uint8)
    c = 0
    for k, a in enumerate(arrays):
        if k:
            out[:, c : c + separator] = SEPARATOR_COLOR
            c += separator
        out[: a.shape[0], c : c + a.shape[1]] = a
        c += a.shape[1]
    return out


def with_caption(image: np.ndarray, text: str, size: int = 14) -> np.ndarray:
    """``image`` under a white strip holding one line of ``text`` (``size`` px) at its left."""
    rgb = to_rgb(image, "with_caption: image")
    strip = size + 10
    canvas = Image.new("RGB", (rgb.shape[1], rgb.shape[0] + strip), PAD_COLOR)
    canvas.paste(Image.fromarray(rgb), (0, strip))
    draw_label(ImageDraw.Draw(canvas), (6, strip // 2), text, size, halo=None, anchor="lm")
    return np.asarray(canvas).copy()
