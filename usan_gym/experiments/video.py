"""Write rendered frames as an animated GIF or an MP4 video (imageio; MP4 through its ffmpeg plugin)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import imageio.v2 as imageio_v2
import imageio.v3 as iio
import numpy as np

#: File suffixes :func:`save_animation` can write.
SUFFIXES: tuple[str, ...] = (".gif", ".mp4")


def _as_rgb_frames(frames: Sequence[np.ndarray]) -> np.ndarray:
    """Validate frames and stack them as (T, H, W, 3) uint8.

    Grey (H, W) frames are replicated to RGB and an alpha channel is dropped; non-uint8 values are
    clipped to [0, 255] and cast.

    Raises:
        ValueError: No frames, a frame of unsupported shape, or frames of differing shapes.

    """
    if len(frames) == 0:
        raise ValueError("save_animation: no frames to write")
    arrays = [np.asarray(f) for f in frames]
    first = arrays[0].shape
    for i, a in enumerate(arrays):
        if a.shape != first:
            raise ValueError(
                f"save_animation: all frames must have one shape; frame 0 is {first}, frame {i} is {a.shape}"
            )
    if not (len(first) == 2 or (len(first) == 3 and first[2] in (3, 4))) or first[0] == 0 or first[1] == 0:
        raise ValueError(f"save_animation: frames must be (H, W), (H, W, 3) or (H, W, 4), got {first}")
    stack = np.stack(arrays)
    if stack.dtype != np.uint8:
        stack = np.clip(stack, 0, 255).astype(np.uint8)
    if stack.ndim == 3:
        stack = np.repeat(stack[..., None], 3, axis=3)
    return np.ascontiguousarray(stack[..., :3])


def _pad_even(frames: np.ndarray) -> np.ndarray:
    """Pad (T, H, W, 3) at the bottom / right by edge replication to even H and W (yuv420p needs it)."""
    pad_h, pad_w = frames.shape[1] % 2, frames.shape[2] % 2
    if not (pad_h or pad_w):
        return frames
    return np.pad(frames, ((0, 0), (0, pad_h), (0, pad_w), (0, 0)), mode="edge")


def save_animation(frames: Sequence[np.ndarray], path: str | Path, fps: float) -> Path:
    """Write ``frames`` as an animation, the format chosen by the file suffix.

    ``.gif``: every frame shown ``1000 / fps`` ms, looping forever (GIF stores centiseconds; Pillow
    merges consecutive identical frames, adding their durations). ``.mp4``: H.264, yuv420p, ``fps``
    frames per second, frames padded by edge replication to even height and width. The parent folder
    is created when missing.

    Args:
        frames: Images (H, W, 3) uint8 (also (H, W) grey or (H, W, 4)), all of one shape.
        path: Output file; its suffix (case-insensitive) must be ``.gif`` or ``.mp4``.
        fps: Frames per second [1/s], positive.

    Returns:
        The path written.

    Raises:
        ValueError: Unknown suffix, no frames, frames of differing or unsupported shapes, or fps <= 0.

    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"save_animation: unknown suffix {out.suffix!r} for {out}; use one of {SUFFIXES}")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"save_animation: fps must be positive, got {fps}")
    stack = _as_rgb_frames(frames)
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        iio.imwrite(out, stack, extension=".gif", duration=1000.0 / float(fps), loop=0)
    else:
        with imageio_v2.get_writer(out, format="FFMPEG", mode="I", fps=float(fps), codec="libx264",
                                   pixelformat="yuv420p", macro_block_size=1) as writer:
            for frame in _pad_even(stack):
                writer.append_data(frame)
    return out
