"""Top-down picture of the world for the env's ``rgb_array`` render mode (docs/architecture.md, "Environments").

:class:`TopDownRenderer` draws a :class:`~usan_gym.envs.layout.Layout` and a
:class:`~usan_gym.envs.state.WorldState` into a fixed-size RGB image. Everything that never moves
(region floors, boxes, activity zones, corridor centre lines, O-spaces, social goals, tour waypoints)
is drawn once into a cached background; each frame copies it and adds the dynamic layer (proxemic
rings, queue lines and tails, the current waypoint, the path, people and the robot).

Pixel mapping (world +y is image up), with ``x0 = xmin - margin``, ``y1 = ymax + margin`` and
``s`` = pixels per metre::

    u = (x - x0) * s        (column coordinate, pixel c covers u in [c, c + 1))
    v = (y1 - y) * s        (row coordinate, pixel r covers v in [r, r + 1))
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from usan_gym.envs.layout import Box, Layout
from usan_gym.envs.metrics import queue_tail_goal
from usan_gym.envs.state import WorldState
from usan_gym.types import Context

RGB = tuple[int, int, int]
RGBA = tuple[int, int, int, int]

#: Margin drawn around ``Layout.bounds`` on every side [m].
MARGIN: float = 0.5

#: Floor tint of each ground-truth context (fixed, light, distinguishable).
CONTEXT_COLORS: dict[Context, RGB] = {
    Context.HALLWAY: (214, 226, 242),
    Context.ART_GALLERY: (238, 226, 246),
    Context.VENDING_MACHINE: (218, 240, 218),
    Context.O_FORMATION: (248, 224, 222),
    Context.QUEUE: (246, 240, 206),
    Context.OTHER: (236, 233, 222),
}

#: Image colour outside the layout's bounds.
OUTSIDE_COLOR: RGB = (250, 250, 250)
#: Fixed fill colour per box kind ("artwork" and "floor" use the box's own colour).
BOX_COLORS: dict[str, RGB] = {
    "wall": (70, 70, 70),
    "furniture": (139, 94, 52),
    "vending_machine": (96, 112, 134),
}
ARTWORK_FRAME_COLOR: RGB = (112, 82, 30)
ACTIVITY_ZONE_COLOR: RGBA = (255, 150, 30, 80)
CORRIDOR_LINE_COLOR: RGB = (120, 130, 150)
O_SPACE_COLOR: RGBA = (220, 40, 40, 70)
SOCIAL_GOAL_COLOR: RGB = (170, 20, 20)
QUEUE_LINE_COLOR: RGB = (120, 40, 150)
QUEUE_TAIL_COLOR: RGB = (120, 40, 150)
WAYPOINT_COLOR: RGB = (90, 90, 90)
CURRENT_WAYPOINT_COLOR: RGB = (230, 0, 0)
PERSONAL_SPACE_COLOR: RGBA = (240, 190, 40, 45)
INTIMATE_SPACE_COLOR: RGBA = (230, 80, 40, 70)
PERSON_COLOR: RGB = (30, 100, 210)
PERSON_HEADING_COLOR: RGB = (10, 30, 80)
ROBOT_COLOR: RGB = (0, 170, 70)
ROBOT_HEADING_COLOR: RGB = (0, 0, 0)
PATH_COLOR: RGB = (200, 0, 200)
SEPARATOR_COLOR: RGB = (40, 40, 40)
PAD_COLOR: RGB = (255, 255, 255)

#: Hall's proxemic distances beyond the body surface [m].
PERSONAL_DISTANCE: float = 1.2
INTIMATE_DISTANCE: float = 0.45

#: Corridor centre-line dash length and period [m].
DASH_LENGTH: float = 0.3
DASH_PERIOD: float = 0.5

#: Half-size of a tour-waypoint cross [m] and of the social-goal triangle [m].
WAYPOINT_SIZE: float = 0.15
SOCIAL_GOAL_SIZE: float = 0.25


def _rgb(color: tuple[float, ...]) -> RGB:
    """Convert an RGB(A) colour in [0, 1] to 8-bit RGB: ``round(255 * clip(c, 0, 1))``."""
    c = np.round(255.0 * np.clip(np.asarray(color[:3], dtype=np.float64), 0.0, 1.0)).astype(int)
    return int(c[0]), int(c[1]), int(c[2])


def _circle_boxes(centers: np.ndarray, radius: float) -> np.ndarray:
    """PIL bounding boxes (N, 4) = (u - r, v - r, u + r, v + r) of circles centred at (N, 2) [px]."""
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    return np.concatenate([c - radius, c + radius], axis=1)


def _heading_segments(centers: np.ndarray, headings: np.ndarray, length: float) -> np.ndarray:
    """Image-space segments (N, 4) from each centre along its world heading.

    With image rows growing downwards the end point is ``(u + L cos(h), v - L sin(h))`` [px].
    """
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    h = np.asarray(headings, dtype=np.float64).reshape(-1)
    end = c + length * np.stack([np.cos(h), -np.sin(h)], axis=-1)
    return np.concatenate([c, end], axis=1)


def _cross_segments(centers: np.ndarray, half: float) -> np.ndarray:
    """Two diagonal segments per centre forming an 'x' of half-size ``half`` [px]: (2N, 4)."""
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    d1 = np.array([half, half])
    d2 = np.array([half, -half])
    a = np.concatenate([c - d1, c + d1], axis=1)
    b = np.concatenate([c - d2, c + d2], axis=1)
    return np.concatenate([a, b], axis=0)


def _dash_segments(start: np.ndarray, end: np.ndarray, dash: float, period: float) -> np.ndarray:
    """Dashes (K, 2, 2) along the segment start -> end [m].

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


def _triangle(center: np.ndarray, yaw: float, size: float) -> np.ndarray:
    """Vertices (3, 2) of an isosceles triangle at ``center`` pointing along ``yaw`` [m].

    Tip at ``center + size * d`` with ``d = (cos, sin)(yaw)``; base corners at
    ``center - 0.6 size * d +- 0.6 size * n``, ``n`` the left normal of ``d``.
    """
    d = np.array([math.cos(yaw), math.sin(yaw)])
    n = np.array([-d[1], d[0]])
    c = np.asarray(center, dtype=np.float64)[:2]
    return np.stack([c + size * d, c - 0.6 * size * d + 0.6 * size * n, c - 0.6 * size * d - 0.6 * size * n])


def queue_tail(positions: np.ndarray, active: np.ndarray, members: list[int], service_point: np.ndarray,
               axis: np.ndarray, spacing: float) -> np.ndarray:
    """Queue-tail goal: the place behind the last active member [m].

    ``tail = p_last + spacing * axis`` where ``p_last`` is the position of the last active member
    (members listed head first); with no active member the tail is the service point.

    Args:
        positions: (P, 2) people positions [m].
        active: (P,) bool activity mask.
        members: Indices of the queue's members into ``positions``, head first.
        service_point: (2,) where the head is served [m].
        axis: (2,) unit vector from head to tail.
        spacing: Distance between consecutive members [m].

    Returns:
        (2,) tail point [m].

    """
    idx = np.asarray(members, dtype=int)
    idx = idx[(idx >= 0) & (idx < len(active))]
    idx = idx[np.asarray(active, dtype=bool)[idx]]
    return queue_tail_goal(np.asarray(positions, dtype=np.float64)[idx], axis, spacing, service_point)


class TopDownRenderer:
    """Renders a layout and world states as top-down RGB images (see module docstring).

    Args:
        layout: The static world.
        robot_radius: Robot footprint radius [m].
        person_radius: Person body radius [m].
        pixels_per_metre: Scale [px/m]; None picks ``max_size / max(span_x, span_y)`` where
            ``span = bounds extent + 2 * MARGIN``.
        max_size: Largest image side [px] when the scale is picked automatically.

    """

    def __init__(self, layout: Layout, robot_radius: float, person_radius: float,
                 pixels_per_metre: float | None = None, max_size: int = 480) -> None:
        xmin, ymin, xmax, ymax = (float(b) for b in layout.bounds)
        if not (xmax > xmin and ymax > ymin):
            raise ValueError(f"TopDownRenderer: layout bounds {layout.bounds} are empty")
        if robot_radius <= 0 or person_radius <= 0:
            raise ValueError("TopDownRenderer: robot_radius and person_radius must be positive")
        span_x, span_y = xmax - xmin + 2 * MARGIN, ymax - ymin + 2 * MARGIN
        if pixels_per_metre is None:
            if max_size < 1:
                raise ValueError(f"TopDownRenderer: max_size must be >= 1, got {max_size}")
            pixels_per_metre = max_size / max(span_x, span_y)
        if pixels_per_metre <= 0:
            raise ValueError(f"TopDownRenderer: pixels_per_metre must be positive, got {pixels_per_metre}")
        self.layout = layout
        self.robot_radius = float(robot_radius)
        self.person_radius = float(person_radius)
        self.pixels_per_metre = float(pixels_per_metre)
        self.origin = np.array([xmin - MARGIN, ymax + MARGIN])
        self.width = max(1, int(round(span_x * self.pixels_per_metre)))
        self.height = max(1, int(round(span_y * self.pixels_per_metre)))
        self._background = self._build_background()

    # ------------------------------------------------------------------ transforms
    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape (H, W, 3) of every rendered frame."""
        return self.height, self.width, 3

    @property
    def background(self) -> np.ndarray:
        """A copy of the cached static background (H, W, 3) uint8."""
        return np.array(self._background)

    def world_to_pixel(self, points: np.ndarray) -> np.ndarray:
        """Continuous image coordinates (..., 2) = (u, v) of world points (..., 2) [m].

        ``u = (x - x0) * s``, ``v = (y1 - y) * s`` (module docstring); the containing pixel is
        (row, col) = (floor(v), floor(u)).
        """
        p = np.asarray(points, dtype=np.float64)
        s = self.pixels_per_metre
        return np.stack([(p[..., 0] - self.origin[0]) * s, (self.origin[1] - p[..., 1]) * s], axis=-1)

    def pixel_index(self, points: np.ndarray) -> np.ndarray:
        """Integer (row, col) indices (..., 2) of the pixels containing world points (..., 2) [m]."""
        uv = np.floor(self.world_to_pixel(points)).astype(int)
        return uv[..., ::-1]

    def _px(self, points: np.ndarray) -> np.ndarray:
        """PIL coordinates (..., 2) of world points: ``world_to_pixel - 0.5`` (PIL centres pixel c at c)."""
        return self.world_to_pixel(points) - 0.5

    # ------------------------------------------------------------------ static layer
    def _build_background(self) -> Image.Image:
        """Draw every static element once (regions, boxes, zones, corridors, groups, waypoints)."""
        image = Image.new("RGB", (self.width, self.height), OUTSIDE_COLOR)
        draw = ImageDraw.Draw(image, "RGBA")
        xmin, ymin, xmax, ymax = (float(b) for b in self.layout.bounds)
        bounds = self._px(np.array([[xmin, ymax], [xmax, ymin]])).ravel().tolist()
        draw.rectangle(bounds, fill=CONTEXT_COLORS.get(self.layout.default_context, OUTSIDE_COLOR))
        for region in self.layout.regions:
            self._polygon(draw, region.polygon, fill=CONTEXT_COLORS.get(region.context, OUTSIDE_COLOR))
        for box in self.layout.boxes:
            if box.kind == "floor":
                self._polygon(draw, box.footprint(), fill=_rgb(box.color))
        for zone in self.layout.activity_zones:
            self._polygon(draw, zone.polygon, fill=ACTIVITY_ZONE_COLOR, outline=ACTIVITY_ZONE_COLOR[:3])
        self._draw_corridors(draw)
        for box in self.layout.boxes:
            if box.kind != "floor":
                self._draw_box(draw, box)
        self._draw_groups(draw)
        self._draw_waypoints(draw)
        return image

    def _polygon(self, draw: ImageDraw.ImageDraw, polygon: np.ndarray, fill: RGB | RGBA,
                 outline: RGB | None = None, width: int = 1) -> None:
        """Fill a world polygon (n, 2) [m]."""
        draw.polygon(self._px(polygon).ravel().tolist(), fill=fill, outline=outline, width=width)

    def _draw_box(self, draw: ImageDraw.ImageDraw, box: Box) -> None:
        """Draw a colliding box: fixed colour by kind; artworks in their own colour with a frame."""
        if box.kind == "artwork":
            frame = max(1, int(round(0.04 * self.pixels_per_metre)))
            self._polygon(draw, box.footprint(), fill=_rgb(box.color), outline=ARTWORK_FRAME_COLOR,
                          width=frame)
        else:
            self._polygon(draw, box.footprint(), fill=BOX_COLORS.get(box.kind, _rgb(box.color)))

    def _draw_corridors(self, draw: ImageDraw.ImageDraw) -> None:
        """Dashed centre line of every corridor."""
        for corridor in self.layout.corridors:
            dashes = self._px(_dash_segments(corridor.start, corridor.end, DASH_LENGTH, DASH_PERIOD))
            for dash in dashes.reshape(-1, 4).tolist():
                draw.line(dash, fill=CORRIDOR_LINE_COLOR, width=1)

    def _draw_groups(self, draw: ImageDraw.ImageDraw) -> None:
        """Translucent O-space circle and a social-goal triangle pointing along the goal's yaw."""
        for group in self.layout.groups:
            r = group.o_space_radius * self.pixels_per_metre
            draw.ellipse(_circle_boxes(self._px(group.center[:2]), r)[0].tolist(), fill=O_SPACE_COLOR,
                         outline=O_SPACE_COLOR[:3])
            goal = np.asarray(group.social_goal, dtype=np.float64)
            self._polygon(draw, _triangle(goal[:2], float(goal[2]), SOCIAL_GOAL_SIZE), fill=SOCIAL_GOAL_COLOR)

    def _draw_waypoints(self, draw: ImageDraw.ImageDraw) -> None:
        """Small crosses at the tour waypoints."""
        waypoints = np.asarray(self.layout.waypoints, dtype=np.float64).reshape(-1, 2)
        half = WAYPOINT_SIZE * self.pixels_per_metre
        for seg in _cross_segments(self._px(waypoints), half).tolist():
            draw.line(seg, fill=WAYPOINT_COLOR, width=1)

    # ------------------------------------------------------------------ dynamic layer
    def render(self, state: WorldState, path: np.ndarray | None = None) -> np.ndarray:
        """Draw one frame.

        Args:
            state: The dynamic world (only active people are drawn).
            path: Optional (n, 2) robot positions so far [m], drawn as a polyline.

        Returns:
            (H, W, 3) uint8 image, H and W fixed by the layout (:attr:`shape`).

        """
        image = self._background.copy()
        draw = ImageDraw.Draw(image, "RGBA")
        positions = np.asarray(state.people_positions, dtype=np.float64).reshape(-1, 2)
        active = np.asarray(state.people_active, dtype=bool).reshape(-1)
        headings = np.asarray(state.people_headings, dtype=np.float64).reshape(-1)
        people_px = self._px(positions[active])
        self._draw_proxemics(draw, people_px)
        self._draw_queues(draw, positions, active)
        self._draw_current_waypoint(draw, int(state.waypoint_index))
        if path is not None:
            self._draw_path(draw, path)
        self._draw_people(draw, people_px, headings[active])
        self._draw_robot(draw, np.asarray(state.robot_pose, dtype=np.float64))
        return np.asarray(image).copy()

    def _draw_proxemics(self, draw: ImageDraw.ImageDraw, people_px: np.ndarray) -> None:
        """Translucent personal (r + 1.2 m) and intimate (r + 0.45 m) rings around each person."""
        s = self.pixels_per_metre
        rings = ((PERSONAL_DISTANCE, PERSONAL_SPACE_COLOR), (INTIMATE_DISTANCE, INTIMATE_SPACE_COLOR))
        for ring, color in rings:
            boxes = _circle_boxes(people_px, (self.person_radius + ring) * s)
            for bbox in boxes.tolist():
                draw.ellipse(bbox, fill=color, outline=color[:3])

    def _draw_queues(self, draw: ImageDraw.ImageDraw, positions: np.ndarray, active: np.ndarray) -> None:
        """Draw a line through each queue's active members (head first) and a ring at its tail goal."""
        r = max(2.0, 0.12 * self.pixels_per_metre)
        for queue in self.layout.queues:
            idx = np.asarray(queue.members, dtype=int)
            idx = idx[(idx >= 0) & (idx < len(active))]
            idx = idx[active[idx]]
            if idx.size >= 2:
                draw.line(self._px(positions[idx]).ravel().tolist(), fill=QUEUE_LINE_COLOR, width=2)
            tail = queue_tail(positions, active, queue.members, queue.service_point, queue.axis,
                              queue.spacing)
            draw.ellipse(_circle_boxes(self._px(tail), r)[0].tolist(), outline=QUEUE_TAIL_COLOR, width=2)

    def _draw_current_waypoint(self, draw: ImageDraw.ImageDraw, index: int) -> None:
        """Highlight the waypoint the robot is heading for with a larger, thicker red cross."""
        waypoints = np.asarray(self.layout.waypoints, dtype=np.float64).reshape(-1, 2)
        if not 0 <= index < len(waypoints):
            return
        half = 1.6 * WAYPOINT_SIZE * self.pixels_per_metre
        for seg in _cross_segments(self._px(waypoints[index]), half).tolist():
            draw.line(seg, fill=CURRENT_WAYPOINT_COLOR, width=3)

    def _draw_path(self, draw: ImageDraw.ImageDraw, path: np.ndarray) -> None:
        """Polyline through the path's points."""
        points = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(points) >= 2:
            draw.line(self._px(points).ravel().tolist(), fill=PATH_COLOR, width=2)

    def _draw_people(self, draw: ImageDraw.ImageDraw, people_px: np.ndarray, headings: np.ndarray) -> None:
        """Body discs of ``person_radius`` with a heading tick reaching 0.15 m beyond the body."""
        s = self.pixels_per_metre
        boxes = _circle_boxes(people_px, self.person_radius * s)
        ticks = _heading_segments(people_px, headings, (self.person_radius + 0.15) * s)
        tick_width = max(1, int(round(0.05 * s)))
        for bbox, tick in zip(boxes.tolist(), ticks.tolist(), strict=True):
            draw.ellipse(bbox, fill=PERSON_COLOR)
            draw.line(tick, fill=PERSON_HEADING_COLOR, width=tick_width)

    def _draw_robot(self, draw: ImageDraw.ImageDraw, pose: np.ndarray) -> None:
        """Robot disc of ``robot_radius`` with a heading line from its centre to 1.5 radii ahead."""
        s = self.pixels_per_metre
        center = self._px(pose[:2])
        draw.ellipse(_circle_boxes(center, self.robot_radius * s)[0].tolist(), fill=ROBOT_COLOR)
        line = _heading_segments(center, pose[2:3], 1.5 * self.robot_radius * s)[0]
        draw.line(line.tolist(), fill=ROBOT_HEADING_COLOR, width=max(1, int(round(0.05 * s))))


def _to_rgb(image: np.ndarray, name: str) -> np.ndarray:
    """Validate an image and return it as (h, w, 3) uint8 (grey replicated, alpha dropped)."""
    a = np.asarray(image)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(
            f"compose_side_by_side: {name} must be (H, W), (H, W, 3) or (H, W, 4), got {a.shape}"
        )
    return np.ascontiguousarray(a[..., :3]).astype(np.uint8, copy=False)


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
    top_rgb = _to_rgb(top, "top")
    if camera is None:
        return top_rgb
    cam = _to_rgb(camera, "camera")
    height = top_rgb.shape[0]
    if cam.shape[0] <= height:
        k = height // cam.shape[0]
        cam = np.repeat(np.repeat(cam, k, axis=0), k, axis=1)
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
