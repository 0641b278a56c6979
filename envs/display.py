"""Pictures for people, never for the agent: the robot camera at display resolution and the human window.

:func:`camera_view` renders the robot camera from the same pose, mount height, pitch, field of view
and lighting as the observation camera (:meth:`usan_gym.envs.world.World.camera_image`) but at a
display resolution; it draws nothing random and changes no state, so observations are the same
whether or not it runs.

``render_mode="human"`` shows frames in a Tk window (:class:`TkWindow`). Where there is no display
(Linux without ``DISPLAY`` or ``WAYLAND_DISPLAY``, or a Tk that cannot reach it) the env warns
with :class:`NoDisplayWarning`, naming ``DISPLAY``, and shows nothing (Gymnasium's ``check_env``
makes every render mode, so the env must still run); :class:`TkWindow` itself raises
:class:`DisplayUnavailableError`. Tests replace :data:`window_factory` with a fake window.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
import pybullet as p
from PIL import Image

from usan_gym.envs.world import World

try:  # Tk is optional in some Python builds; only the human render mode needs it
    import tkinter

    from PIL import ImageTk
except ImportError:  # pragma: no cover - depends on the Python build
    tkinter = None  # type: ignore[assignment]
    ImageTk = None  # type: ignore[assignment]

#: Default height of the display camera image [px] (its width follows the camera's aspect ratio).
DISPLAY_CAMERA_HEIGHT: int = 320


class DisplayUnavailableError(RuntimeError):
    """A window was asked for where none can be opened."""


class NoDisplayWarning(UserWarning):
    """``render_mode="human"`` where no window can be opened: the env runs, its frames are not shown."""


def camera_view(world: World, pose: np.ndarray, height: int = DISPLAY_CAMERA_HEIGHT) -> np.ndarray:
    """The robot camera rendered at ``height`` px for people to look at (never part of an observation).

    Same eye (0.1 m ahead of the robot centre at the camera's mount height), the same downward pitch,
    vertical field of view, near / far planes and lighting as the observation camera; the width is
    ``round(height * W / H)`` for the observation's ``W x H``.

    Args:
        world: The env's PyBullet world (after ``build``).
        pose: (3,) robot pose x [m], y [m], yaw [rad].
        height: Image height [px], positive.

    Returns:
        (height, width, 3) uint8 RGB.

    """
    if height < 1:
        raise ValueError(f"camera_view: height must be positive, got {height}")
    world.sync_bodies()
    cfg = world.camera_config
    width = max(1, int(round(height * cfg.width / cfg.height)))
    vfov = float(np.degrees(2 * np.arctan(np.tan(np.radians(cfg.hfov) / 2) * cfg.height / cfg.width)))
    projection = p.computeProjectionMatrixFOV(fov=vfov, aspect=cfg.width / cfg.height, nearVal=cfg.near,
                                              farVal=cfg.far)
    c, s = float(np.cos(pose[2])), float(np.sin(pose[2]))
    eye = [float(pose[0]) + 0.1 * c, float(pose[1]) + 0.1 * s, world.camera_height]
    target = [eye[0] + c, eye[1] + s, eye[2] - float(np.tan(world.camera_pitch))]
    view = p.computeViewMatrix(eye, target, [0, 0, 1], physicsClientId=world.client)
    light = world.lighting
    _, _, rgba, _, _ = p.getCameraImage(
        width, height, view, projection, lightDirection=list(light.direction), lightColor=list(light.color),
        lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse, lightSpecularCoeff=0.05, shadow=0,
        renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=world.client,
    )
    return np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3])


# ---------------------------------------------------------------------------------------- the window


class Window(Protocol):
    """What the human render mode needs of a window."""

    def show(self, frame: np.ndarray) -> None:
        """Display one (H, W, 3) uint8 frame."""

    def close(self) -> None:
        """Close the window (safe to call twice)."""


def display_problem() -> str | None:
    """Why no window can be opened here (None where a display may exist).

    On Linux and the BSDs a window needs an X or Wayland server, named by ``DISPLAY`` or
    ``WAYLAND_DISPLAY``; macOS and Windows always have a display. Tk must be installed.
    """
    unix = sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd"))
    if unix and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return ("render_mode='human' needs a display, but DISPLAY (and WAYLAND_DISPLAY) is not set, so there is "
                "no screen to open a window on. Use render_mode='rgb_array' and save the frames (`usan-gym run` "
                "writes a GIF or MP4), or run under a virtual display (xvfb-run) or with DISPLAY set.")
    if tkinter is None:
        return "render_mode='human' needs Tk (tkinter), which this Python lacks; use render_mode='rgb_array'."
    return None


def require_display() -> None:
    """Raise :class:`DisplayUnavailableError` (naming ``DISPLAY``) when :func:`display_problem` finds one."""
    problem = display_problem()
    if problem is not None:
        raise DisplayUnavailableError(problem)


class TkWindow:
    """A Tk window showing frames at most ``fps`` times a second (it waits when frames come faster).

    Closing the window by hand stops the display; later frames are dropped.

    Args:
        title: Window title.
        fps: Frames per second [1/s].

    Raises:
        DisplayUnavailableError: Tk cannot open a window on ``DISPLAY``.

    """

    def __init__(self, title: str, fps: float) -> None:
        require_display()
        try:
            self._root = tkinter.Tk()
        except tkinter.TclError as err:
            raise DisplayUnavailableError(
                f"render_mode='human': Tk cannot open a window on DISPLAY={os.environ.get('DISPLAY')!r} ({err}); "
                "use render_mode='rgb_array' or fix DISPLAY") from err
        self._root.title(title)
        self._label = tkinter.Label(self._root)
        self._label.pack()
        self._photo = None
        self._period = 1.0 / float(fps)
        self._shown_at = -np.inf
        self.open = True

    def show(self, frame: np.ndarray) -> None:
        """Display ``frame`` (H, W, 3) uint8, then process the window's events."""
        if not self.open:
            return
        wait = self._period - (time.perf_counter() - self._shown_at)
        if wait > 0:
            time.sleep(wait)
        try:
            self._photo = ImageTk.PhotoImage(Image.fromarray(np.asarray(frame, dtype=np.uint8)), master=self._root)
            self._label.configure(image=self._photo)
            self._root.update()
        except tkinter.TclError:  # closed by hand
            self.open = False
        self._shown_at = time.perf_counter()

    def close(self) -> None:
        """Destroy the window (safe to call twice)."""
        if self.open:
            self.open = False
            try:
                self._root.destroy()
            except tkinter.TclError:
                pass


#: Makes the human render mode's window from (title, fps); tests put a fake here.
window_factory: Callable[[str, float], Window] = TkWindow
