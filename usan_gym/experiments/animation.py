"""The frames of an episode's animation: top-down scene, robot camera, and a panel of text and legend.

One frame per control step (:class:`FrameRecorder`), all of one size within an episode:

* the top-down pane (:meth:`SocialNavEnv.render_top_down`, cropped to the scene, with a metre scale
  bar, the zones where the metrics define them, the path and the planned trajectory);
* the camera pane: the robot camera rendered at display resolution from the same pose and intrinsics
  (:func:`usan_gym.envs.display.camera_view`, never part of an observation), the observation's own
  image as an inset at twice its size (bottom right), and the observation's detections as labelled
  boxes;
* a legend of the top-down pane;
* the text panel: agent, env and seed; time and speed; the true context; the perceived context with
  its confidence and the sensed group; the active objectives; the time in zones so far.

Wide scenes (a building) put the top-down pane above the others (:func:`compose_frame`).

The planned trajectory is the decision's ``"trajectory"`` when the agent's ``step_trace()`` carries
one ((T, 2+) robot-frame positions [m]), else the arc of the commanded (v, omega) held over the
agent's planner horizon: for the sampling planner (docs/architecture.md, "PaCcET and the planner")
that arc is the chosen sample's rollout. Agents without a planner get no planned trajectory.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from PIL import Image, ImageDraw

from usan_gym.agent import Agent
from usan_gym.envs.drawing import (
    PAD_COLOR,
    RGB,
    SEPARATOR_COLOR,
    TEXT_COLOR,
    draw_label,
    paste,
    scale_nearest,
    text_size,
    to_rgb,
)
from usan_gym.envs.palette import (
    ACTIVITY_ZONE_COLOR,
    GOAL_COLOR,
    INTIMATE_SPACE_OUTLINE,
    O_SPACE_COLOR,
    PATH_COLOR,
    PERSON_COLOR,
    PERSONAL_SPACE_COLOR,
    PLAN_COLOR,
    QUEUE_LINE_COLOR,
    ROBOT_COLOR,
)
from usan_gym.geometry import frame_to_world
from usan_gym.types import DETECTION_CLASSES, VISUAL_CONTEXTS, RobotLimits

#: Camera pane image height [px] (its width follows the camera's aspect ratio).
CAMERA_HEIGHT: int = 320
#: Enlargement of the observation inset (nearest neighbour).
INSET_SCALE: int = 2
#: Least width of the text panel beside the camera in a wide layout [px].
PANEL_WIDTH: int = 420
TEXT_SIZE: int = 14
LEGEND_SIZE: int = 12
LINE_HEIGHT: int = 19
SEPARATOR: int = 2
#: Detection box colour per class (:data:`usan_gym.types.DETECTION_CLASSES` order).
DETECTION_COLORS: tuple[RGB, ...] = ((255, 170, 0), (0, 200, 255), (255, 40, 90))

#: Legend entries: label, colour, mark ("disc", "line", "ring", "patch").
LEGEND: tuple[tuple[str, RGB, str], ...] = (
    ("person (tick: heading)", PERSON_COLOR, "disc"),
    ("robot footprint", ROBOT_COLOR, "disc"),
    ("path", PATH_COLOR, "line"),
    ("planned trajectory", PLAN_COLOR, "line"),
    ("personal space (1.2 m)", PERSONAL_SPACE_COLOR, "patch"),
    ("intimate space (0.45 m)", INTIMATE_SPACE_OUTLINE, "patch"),
    ("activity zone", ACTIVITY_ZONE_COLOR[:3], "patch"),
    ("O-space", O_SPACE_COLOR[:3], "patch"),
    ("queue line", QUEUE_LINE_COLOR, "line"),
    ("goal", GOAL_COLOR, "ring"),
)

#: Violation times shown in the text panel: running-metric name -> label.
VIOLATIONS: tuple[tuple[str, str], ...] = (
    ("personal_space_time", "personal"),
    ("intimate_space_time", "intimate"),
    ("activity_zone_time", "activity zone"),
    ("o_space_intrusion_time", "O-space"),
)


def planner_horizon(agent: Agent) -> float | None:
    """The rollout horizon [s] of the agent's local planner (``agent.planner.horizon``), None without one."""
    horizon = getattr(getattr(agent, "planner", None), "horizon", None)
    return float(horizon) if isinstance(horizon, int | float) and horizon > 0 else None


def arc(pose: np.ndarray, v: float, omega: float, times: np.ndarray) -> np.ndarray:
    """Positions (T, 2) [m] of the unicycle from ``pose`` at constant (v [m/s], omega [rad/s]) at ``times`` [s].

    ``omega ~ 0``: ``p + v t (cos, sin)(yaw)``; else with ``r = v / omega``:
    ``x + r (sin(yaw + omega t) - sin yaw)``, ``y - r (cos(yaw + omega t) - cos yaw)``
    (the closed form of :func:`usan_gym.geometry.integrate_unicycle`).
    """
    x, y, yaw = (float(c) for c in np.asarray(pose, dtype=np.float64)[:3])
    t = np.asarray(times, dtype=np.float64)
    if abs(omega) < 1e-9:
        return np.stack([x + v * t * math.cos(yaw), y + v * t * math.sin(yaw)], axis=-1)
    r = v / omega
    end = yaw + omega * t
    return np.stack([x + r * (np.sin(end) - math.sin(yaw)), y - r * (np.cos(end) - math.cos(yaw))], axis=-1)


def planned_path(pose: np.ndarray, decision: Mapping[str, Any] | None, action: np.ndarray | None,
                 limits: RobotLimits, horizon: float | None) -> np.ndarray | None:
    """The trajectory to draw (n, 2) in the world frame [m], or None (see module docstring).

    Args:
        pose: (3,) robot pose when the decision was made.
        decision: The agent's ``step_trace()`` (may hold ``"trajectory"``: (T, 2+) robot frame [m]).
        action: The normalized action the agent returned.
        limits: The robot's limits (to turn the action into (v, omega)).
        horizon: The planner's horizon [s]; None for an agent without a planner.

    """
    if decision and decision.get("trajectory") is not None:
        local = np.asarray(decision["trajectory"], dtype=np.float64).reshape(-1, np.shape(decision["trajectory"])[-1])
        return frame_to_world(local[:, :2], np.asarray(pose, dtype=np.float64))
    if action is None or horizon is None:
        return None
    v, omega = limits.denormalize(np.asarray(action, dtype=np.float64).reshape(-1)[:2])
    times = np.linspace(0.0, horizon, max(2, int(math.ceil(horizon / 0.05)) + 1))
    return arc(pose, v, omega, times)


# ---------------------------------------------------------------------------------------- panes


def camera_pane(camera: np.ndarray, observation: np.ndarray | None, detections: np.ndarray | None,
                mask: np.ndarray | None) -> np.ndarray:
    """The display camera with the detections' boxes and the observation inset (bottom right, 2x).

    Args:
        camera: (H, W, 3) uint8 display-resolution camera image.
        observation: (h, w, 3) uint8 observation image, or None.
        detections: (D, 6) rows [class, u_min, u_max, v_min, v_max, score] in normalized image
            coordinates, or None.
        mask: (D,) 1 = row valid.

    Returns:
        (H, W, 3) uint8.

    """
    image = Image.fromarray(to_rgb(camera, "camera_pane: camera"))
    draw = ImageDraw.Draw(image)
    width, height = image.size
    if detections is not None and mask is not None:
        rows = np.asarray(detections, dtype=np.float64)[np.asarray(mask).astype(bool)]
        for cls, u0, u1, v0, v1, score in rows.tolist():
            k = int(cls)
            color = DETECTION_COLORS[k % len(DETECTION_COLORS)]
            box = [u0 * width, v0 * height, max(u0 * width, u1 * width - 1), max(v0 * height, v1 * height - 1)]
            draw.rectangle(box, outline=color, width=2)
            name = DETECTION_CLASSES[k] if 0 <= k < len(DETECTION_CLASSES) else str(k)
            draw_label(draw, (box[0] + 3, max(box[1] - 2, 12)), f"{name} {score:.2f}", LEGEND_SIZE, fill=color,
                       halo=(0, 0, 0), anchor="ls")
    if observation is not None:
        inset = scale_nearest(to_rgb(observation, "camera_pane: observation"), INSET_SCALE)
        h, w = inset.shape[:2]
        x0, y0 = width - w - 6, height - h - 6
        draw.rectangle([x0 - 2, y0 - 2, x0 + w + 1, y0 + h + 1], fill=PAD_COLOR)
        paste(image, inset, (x0, y0))
        draw_label(draw, (x0 + w // 2, y0 - 5), f"observation {observation.shape[1]}x{observation.shape[0]}",
                   LEGEND_SIZE - 1, anchor="md")
    return np.asarray(image).copy()


def _wrap(text: str, size: int, width: int) -> list[str]:
    """Break ``text`` at ", " and spaces into lines of at most ``width`` px (a word longer stays whole)."""
    words, lines, line = text.split(" "), [], ""
    for word in words:
        trial = f"{line} {word}" if line else word
        if line and text_size(trial, size)[0] > width:
            lines.append(line)
            line = "    " + word
        else:
            line = trial
    return [*lines, line]


def _confidence(visual: str, probs: Sequence[float]) -> str:
    """`` 87 %``: the classifier's probability of the selected context, or its own top class where that differs.

    The selection may hold a context the CNN's latest probabilities do not rank first (``probs`` in
    :data:`usan_gym.types.VISUAL_CONTEXTS` order).
    """
    names = [c.value for c in VISUAL_CONTEXTS]
    if len(probs) != len(names):
        return ""
    top = int(np.argmax(probs))
    if names[top] == visual:
        return f" {100 * probs[top]:.0f} %"
    return f" (CNN: {names[top]} {100 * probs[top]:.0f} %)"


def frame_text(title: str, info: Mapping[str, Any], decision: Mapping[str, Any] | None, velocity: np.ndarray,
               time_s: float) -> list[str]:
    """The text panel's lines (before wrapping): title with time and speed, contexts, objectives, violations.

    Args:
        title: Agent, env and seed.
        info: The env's ``info`` at this state (``context``, ``metrics``, at the end ``outcome``).
        decision: The agent's ``step_trace()`` for this state ({} or None for agents reporting none).
        velocity: (2,) the robot's (v [m/s], omega [rad/s]).
        time_s: Time since reset [s].

    """
    outcome = f"    outcome: {info['outcome']}" if "outcome" in info else ""
    lines = [f"{title}    t {time_s:5.1f} s    v {velocity[0]:+.2f} m/s    omega {velocity[1]:+.2f} rad/s{outcome}"]
    perceived = "perceived: - (this agent reports no perception)"
    if decision and "visual" in decision:
        conf = _confidence(decision["visual"], decision.get("probs") or [])
        group = decision.get("group")
        group_text = (f", group {group} {100 * float(decision.get('group_confidence') or 0):.0f} %"
                      if group else ", no group")
        perceived = f"perceived: {decision['visual']}{conf}{group_text}"
    lines.append(f"true context: {info.get('context', '?')}    {perceived}")
    objectives = decision.get("objectives") if decision else None
    fallback = "  [fallback: no safe sample]" if decision and decision.get("fallback") else ""
    lines.append("objectives: " + (", ".join(objectives) if objectives else "-") + fallback)
    metrics = info.get("metrics") or {}
    shown = [f"{label} {metrics[name]:.1f} s" for name, label in VIOLATIONS if name in metrics]
    if "queue_cut" in metrics:
        shown.append(f"queue cuts {metrics['queue_cut']:.0f}")
    lines.append("in zones so far: " + (", ".join(shown) if shown else "-"))
    return lines


#: Text lines a text panel has room for (wrapped lines beyond are dropped).
TEXT_LINES: int = 5


def text_panel(lines: Sequence[str], width: int, height: int | None = None) -> np.ndarray:
    """The text lines wrapped to ``width`` [px], as (height, width, 3) uint8.

    ``height`` defaults to :data:`TEXT_LINES` lines; wrapped lines that do not fit are dropped.
    """
    height = 12 + TEXT_LINES * LINE_HEIGHT if height is None else height
    image = Image.new("RGB", (width, height), PAD_COLOR)
    draw = ImageDraw.Draw(image)
    room = max(1, (height - 12) // LINE_HEIGHT)
    wrapped = [w for line in lines for w in _wrap(line, TEXT_SIZE, width - 16)][:room]
    for i, line in enumerate(wrapped):
        draw_label(draw, (8, 8 + i * LINE_HEIGHT), line, TEXT_SIZE, fill=TEXT_COLOR, halo=None)
    return np.asarray(image).copy()


def legend_panel(width: int) -> np.ndarray:
    """The legend of the top-down pane in two columns, as (H, width, 3) uint8."""
    rows = (len(LEGEND) + 1) // 2
    row_h = LEGEND_SIZE + 6
    image = Image.new("RGB", (width, 10 + rows * row_h), PAD_COLOR)
    draw = ImageDraw.Draw(image, "RGBA")
    column = (width - 12) // 2
    for k, (label, color, mark) in enumerate(LEGEND):
        x, y = 6 + (k % 2) * column, 6 + (k // 2) * row_h
        _legend_mark(draw, x, y + LEGEND_SIZE // 2 + 1, color, mark)
        draw_label(draw, (x + 21, y), label, LEGEND_SIZE, fill=TEXT_COLOR, halo=None)
    return np.asarray(image).copy()


def _legend_mark(draw: ImageDraw.ImageDraw, x: int, y: int, color: RGB, mark: str) -> None:
    """A 16 px legend symbol centred on row ``y``, starting at column ``x``."""
    if mark == "disc":
        draw.ellipse([x + 3, y - 5, x + 13, y + 5], fill=color)
    elif mark == "line":
        draw.line([(x, y), (x + 16, y)], fill=color, width=3)
    elif mark == "ring":
        draw.ellipse([x + 3, y - 5, x + 13, y + 5], outline=color, width=2)
    else:
        draw.rectangle([x, y - 5, x + 16, y + 5], fill=(*color, 110), outline=color)


def is_wide(top: np.ndarray) -> bool:
    """Whether a top-down pane goes across the frame's top (width >= 1.6 height) rather than at its left."""
    return top.shape[1] >= 1.6 * top.shape[0]


def _stack(panes: Sequence[np.ndarray], vertical: bool, center: bool = False) -> np.ndarray:
    """Panes one under (or beside) the other on white, divided by dark lines, left (top) aligned or centred."""
    axis = 0 if vertical else 1
    size = sum(p.shape[axis] for p in panes) + SEPARATOR * (len(panes) - 1)
    other = max(p.shape[1 - axis] for p in panes)
    out = np.full((size, other, 3) if vertical else (other, size, 3), PAD_COLOR, dtype=np.uint8)
    at = 0
    for k, pane in enumerate(panes):
        if k:
            if vertical:
                out[at : at + SEPARATOR] = SEPARATOR_COLOR
            else:
                out[:, at : at + SEPARATOR] = SEPARATOR_COLOR
            at += SEPARATOR
        h, w = pane.shape[:2]
        if vertical:
            c = (other - w) // 2 if center else 0
            out[at : at + h, c : c + w] = pane
        else:
            r = (other - h) // 2 if center else 0
            out[r : r + h, at : at + w] = pane
        at += pane.shape[axis]
    return out


def compose_frame(top: np.ndarray, camera: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """Arrange the panes of one frame (see module docstring) and return it as (H, W, 3) uint8.

    Tall scenes: ``[top-down | camera over legend]`` over a text strip across the frame. Wide scenes
    (:func:`is_wide`): the top-down pane over ``[camera | text over legend]``.
    """
    top, camera = to_rgb(top, "compose_frame: top"), to_rgb(camera, "compose_frame: camera")
    if is_wide(top):
        width = max(PANEL_WIDTH, top.shape[1] - camera.shape[1] - SEPARATOR)
        legend = legend_panel(width)
        text = text_panel(lines, width, max(camera.shape[0] - legend.shape[0] - SEPARATOR, 12 + 3 * LINE_HEIGHT))
        return _stack([top, _stack([camera, _stack([text, legend], vertical=True)], vertical=False)],
                      vertical=True, center=True)
    row = _stack([top, _stack([camera, legend_panel(camera.shape[1])], vertical=True)], vertical=False)
    return _stack([row, text_panel(lines, row.shape[1])], vertical=True)


class FrameRecorder:
    """Makes the animation frames of one episode of a usan-gym env (see module docstring).

    Args:
        env: The env (wrappers allowed); its ``unwrapped`` has ``render_top_down`` and ``render_camera``.
        title: First line of the text panel (agent, env, seed).
        horizon: The agent's planner horizon [s] (:func:`planner_horizon`); None draws no planned arc.

    """

    def __init__(self, env: gym.Env, title: str, horizon: float | None) -> None:
        self.base = env.unwrapped
        self.title = title
        self.horizon = horizon
        self._last: Mapping[str, Any] | None = None

    def frame(self, observation: Mapping[str, np.ndarray], info: Mapping[str, Any],
              decision: Mapping[str, Any] | None = None, action: np.ndarray | None = None) -> np.ndarray:
        """The frame of the current state with the decision taken in it.

        None at the episode's end: the text keeps the last decision's contexts and objectives, and
        no trajectory is drawn.
        """
        base = self.base
        state = base.state
        plan = planned_path(state.robot_pose, decision, action, base.limits, self.horizon)
        if decision is None:
            decision = self._last
        self._last = decision
        top = base.render_top_down(plan=plan)
        image = observation.get("image")
        camera = camera_pane(base.render_camera(CAMERA_HEIGHT), image if image is not None else base.robot_camera(),
                             observation.get("detections"), observation.get("detections_mask"))
        lines = frame_text(self.title, info, decision, np.asarray(state.robot_velocity), float(state.time))
        return compose_frame(top, camera, lines)
