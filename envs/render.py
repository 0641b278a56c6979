"""Top-down picture of the world: the env's ``rgb_array`` frames, the animations and the trajectory figures.

:class:`TopDownRenderer` draws a :class:`~usan_gym.envs.layout.Layout` and a
:class:`~usan_gym.envs.state.WorldState` into a fixed-size RGB image of the scene (the walls and
everything placed in them, not the context regions' extent, which reach far outside). The zones
are drawn where the metrics define them (docs/architecture.md, "Metrics"):

* personal and intimate space: the union of the discs of radius ``person_radius + 1.2`` m and
  ``+ 0.45`` m round every active person (the metrics compare body surfaces, so the robot violates
  a zone when its footprint overlaps it);
* activity zones of people still present, O-spaces (the robot's centre inside counts), the queue
  line through the current members (a robot step crossing it is a cut) and the queue's tail goal;
* the context regions only as thin outlines with their context's name.

The colours are in :mod:`usan_gym.envs.palette`, the raster helpers in :mod:`usan_gym.envs.drawing`.

Everything that never moves (floor, boxes, region outlines, corridor centre lines, tour waypoints,
the scale bar) is drawn once into a cached background; each frame copies it and adds the dynamic
layer (zones, O-spaces and social goals over them, queue lines, the goal, the path, the planned
trajectory, people and the robot).

Pixel mapping (world +y is image up), with ``(x0, y0, x1, y1)`` the drawn area (:func:`scene_bounds`
plus ``MARGIN``) and ``s`` pixels per metre::

    u = (x - x0) * s        (column coordinate, pixel c covers u in [c, c + 1))
    v = (y1 - y) * s        (row coordinate, pixel r covers v in [r, r + 1))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from usan_gym.envs.drawing import (
    RGB,
    RGBA,
    blend,
    circle_boxes,
    compose_side_by_side,
    cross_segments,
    dash_segments,
    draw_label,
    heading_segments,
    mask_outline,
    nice_length,
    text_size,
    triangle,
    unit_to_rgb,
)
from usan_gym.envs.layout import Box, Layout
from usan_gym.envs.metrics import INTIMATE_DISTANCE, PERSONAL_DISTANCE, queue_tail_goal
from usan_gym.envs.palette import (
    ACTIVITY_ZONE_COLOR,
    ARTWORK_FRAME_COLOR,
    BOX_COLORS,
    CONTEXT_COLORS,
    CORRIDOR_LINE_COLOR,
    CURRENT_WAYPOINT_COLOR,
    DASH_LENGTH,
    DASH_PERIOD,
    FLOOR_BOX_ALPHA,
    FLOOR_COLOR,
    GOAL_COLOR,
    INTIMATE_SPACE_ALPHA,
    INTIMATE_SPACE_COLOR,
    INTIMATE_SPACE_OUTLINE,
    LABEL_SIZE,
    O_SPACE_COLOR,
    PATH_COLOR,
    PERSON_COLOR,
    PERSON_HEADING_COLOR,
    PERSONAL_SPACE_ALPHA,
    PERSONAL_SPACE_COLOR,
    PERSONAL_SPACE_OUTLINE,
    PLAN_COLOR,
    QUEUE_LINE_COLOR,
    QUEUE_TAIL_COLOR,
    ROBOT_COLOR,
    ROBOT_HEADING_COLOR,
    ROBOT_OUTLINE_COLOR,
    SCALE_BAR_COLOR,
    SOCIAL_GOAL_COLOR,
    SOCIAL_GOAL_SIZE,
    WAYPOINT_COLOR,
    WAYPOINT_SIZE,
)
from usan_gym.envs.state import WorldState
from usan_gym.types import Context

__all__ = ["TopDownPicture", "TopDownRenderer", "compose_side_by_side", "queue_tail", "scene_bounds"]

#: Margin drawn around :func:`scene_bounds` on every side [m].
MARGIN: float = 0.5

@dataclass(frozen=True)
class TopDownPicture:
    """A top-down image with the world rectangle it shows (for ``imshow(image, extent=extent)``).

    Attributes:
        image: (H, W, 3) uint8.
        extent: (x_left, x_right, y_bottom, y_top) of the image's outer edges [m].
    """

    image: np.ndarray
    extent: tuple[float, float, float, float]


def scene_bounds(layout: Layout) -> tuple[float, float, float, float]:
    """The scene's extent (xmin, ymin, xmax, ymax) [m], without margin.

    The box of every box footprint (walls, furniture, floors), the robot's start, the waypoints, the
    people's start positions, the social goals and the queues' service points; ``layout.bounds``
    (the regions' extent) only when there is none of these.
    """
    parts = [b.footprint() for b in layout.boxes]
    parts.append(np.asarray(layout.robot_start, dtype=np.float64)[:2].reshape(1, 2))
    parts.append(np.asarray(layout.waypoints, dtype=np.float64).reshape(-1, 2))
    parts += [np.asarray(p.position, dtype=np.float64)[:2].reshape(1, 2) for p in layout.people]
    parts += [np.asarray(g.social_goal, dtype=np.float64)[:2].reshape(1, 2) for g in layout.groups]
    parts += [np.asarray(q.service_point, dtype=np.float64)[:2].reshape(1, 2) for q in layout.queues]
    points = np.concatenate(parts, axis=0)
    if len(points) == 0:
        return tuple(float(b) for b in layout.bounds)
    lo, hi = points.min(axis=0), points.max(axis=0)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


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


def _first_fit(mask: np.ndarray, h: int, w: int) -> tuple[int, int] | None:
    """Top-left (row, col) of the first ``h x w`` box (top row first, then leftmost) wholly inside ``mask``.

    One summed-area table tests every position at once; None when no box fits.
    """
    rows, cols = mask.shape
    if h > rows or w > cols:
        return None
    table = np.zeros((rows + 1, cols + 1), dtype=np.int32)
    table[1:, 1:] = mask.astype(np.int32).cumsum(axis=0).cumsum(axis=1)
    inside = table[h:, w:] - table[:-h, w:] - table[h:, :-w] + table[:-h, :-w]
    hits = np.argwhere(inside == h * w)
    return None if hits.size == 0 else (int(hits[0, 0]), int(hits[0, 1]))


class TopDownRenderer:
    """Renders a layout and world states as top-down RGB images (see module docstring).

    Args:
        layout: The static world.
        robot_radius: Robot footprint radius [m].
        person_radius: Person body radius [m].
        pixels_per_metre: Scale [px/m]; None picks ``max_size / max(span_x, span_y)`` where
            ``span = scene extent + 2 * MARGIN``.
        max_size: Largest image side [px] when the scale is picked automatically.
        bounds: (xmin, ymin, xmax, ymax) to draw [m] (before the margin); default :func:`scene_bounds`.

    """

    def __init__(self, layout: Layout, robot_radius: float, person_radius: float,
                 pixels_per_metre: float | None = None, max_size: int = 480,
                 bounds: tuple[float, float, float, float] | None = None) -> None:
        xmin, ymin, xmax, ymax = (float(b) for b in (scene_bounds(layout) if bounds is None else bounds))
        if not (xmax > xmin and ymax > ymin):
            raise ValueError(f"TopDownRenderer: scene bounds {(xmin, ymin, xmax, ymax)} are empty")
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
        s = self.pixels_per_metre
        # World coordinates of the pixel centres: x of each column, y of each row [m].
        self._xs = self.origin[0] + (np.arange(self.width) + 0.5) / s
        self._ys = self.origin[1] - (np.arange(self.height) + 0.5) / s
        self.scale_bar_length = nice_length(self.width / s)
        self.scale_bar_box = self._scale_bar_box()
        self._background = self._build_background()

    # ------------------------------------------------------------------ transforms
    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape (H, W, 3) of every rendered frame."""
        return self.height, self.width, 3

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_left, x_right, y_bottom, y_top) of the image's outer edges [m] (matplotlib's ``extent``)."""
        s = self.pixels_per_metre
        x0, y1 = float(self.origin[0]), float(self.origin[1])
        return x0, x0 + self.width / s, y1 - self.height / s, y1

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
        """Draw every static element once (floor, region outlines, boxes, corridors, groups, waypoints)."""
        image = Image.new("RGB", (self.width, self.height), FLOOR_COLOR)
        draw = ImageDraw.Draw(image, "RGBA")
        alpha = int(round(255 * FLOOR_BOX_ALPHA))
        for box in self.layout.boxes:
            if box.kind == "floor":
                self._polygon(draw, box.footprint(), fill=(*unit_to_rgb(box.color), alpha))
        self._draw_corridors(draw)
        for region in self.layout.regions:
            color = CONTEXT_COLORS.get(region.context, CONTEXT_COLORS[Context.OTHER])
            self._polygon(draw, region.polygon, fill=None, outline=color, width=1)
        for box in self.layout.boxes:
            if box.kind != "floor":
                self._draw_box(draw, box)
        self._draw_region_labels(draw)
        self._draw_waypoints(draw)
        self._draw_scale_bar(draw)
        return image

    def _polygon(self, draw: ImageDraw.ImageDraw, polygon: np.ndarray, fill: RGB | RGBA | None,
                 outline: RGB | None = None, width: int = 1) -> None:
        """Fill (and outline) a world polygon (n, 2) [m]."""
        draw.polygon(self._px(polygon).ravel().tolist(), fill=fill, outline=outline, width=width)

    def _draw_region_labels(self, draw: ImageDraw.ImageDraw) -> None:
        """Each context region's name at the top left of its visible floor, clear of boxes and other labels."""
        solid = Image.new("1", (self.width, self.height), 0)
        for b in self.layout.boxes:
            if b.collides:
                ImageDraw.Draw(solid).polygon(self._px(b.footprint()).ravel().tolist(), fill=1)
        free = ~np.asarray(solid)
        m = int(round(MARGIN * self.pixels_per_metre))
        free[:m], free[self.height - m :], free[:, :m], free[:, self.width - m :] = False, False, False, False
        for region in self.layout.regions:
            color = CONTEXT_COLORS.get(region.context, CONTEXT_COLORS[Context.OTHER])
            label = f"{region.context.value} region"
            mask = Image.new("1", (self.width, self.height), 0)
            ImageDraw.Draw(mask).polygon(self._px(region.polygon).ravel().tolist(), fill=1)
            w, h = text_size(label, LABEL_SIZE - 1)
            corner = _first_fit(np.asarray(mask) & free, h + 4, w + 4)
            if corner is not None:
                r, c = corner
                free[r : r + h + 4, c : c + w + 4] = False
                draw_label(draw, (c + 2, r + 2), label, LABEL_SIZE - 1, fill=color, anchor="lt")

    def _draw_box(self, draw: ImageDraw.ImageDraw, box: Box) -> None:
        """Draw a colliding box: fixed colour by kind; artworks in their own colour with a frame."""
        if box.kind == "artwork":
            frame = max(1, int(round(0.04 * self.pixels_per_metre)))
            self._polygon(draw, box.footprint(), fill=unit_to_rgb(box.color), outline=ARTWORK_FRAME_COLOR,
                          width=frame)
        else:
            self._polygon(draw, box.footprint(), fill=BOX_COLORS.get(box.kind, unit_to_rgb(box.color)))

    def _draw_corridors(self, draw: ImageDraw.ImageDraw) -> None:
        """Dashed centre line of every corridor (the keep-right metric's reference)."""
        for corridor in self.layout.corridors:
            dashes = self._px(dash_segments(corridor.start, corridor.end, DASH_LENGTH, DASH_PERIOD))
            for dash in dashes.reshape(-1, 4).tolist():
                draw.line(dash, fill=CORRIDOR_LINE_COLOR, width=1)

    def _draw_groups(self, draw: ImageDraw.ImageDraw) -> None:
        """Translucent O-space disc and a social-goal triangle pointing along the goal's yaw."""
        for group in self.layout.groups:
            r = group.o_space_radius * self.pixels_per_metre
            draw.ellipse(circle_boxes(self._px(group.center[:2]), r)[0].tolist(), fill=O_SPACE_COLOR,
                         outline=O_SPACE_COLOR[:3], width=2)
            goal = np.asarray(group.social_goal, dtype=np.float64)
            self._polygon(draw, triangle(goal[:2], float(goal[2]), SOCIAL_GOAL_SIZE), fill=SOCIAL_GOAL_COLOR)

    def _draw_waypoints(self, draw: ImageDraw.ImageDraw) -> None:
        """Small crosses at the tour waypoints."""
        waypoints = np.asarray(self.layout.waypoints, dtype=np.float64).reshape(-1, 2)
        half = WAYPOINT_SIZE * self.pixels_per_metre
        for seg in cross_segments(self._px(waypoints), half).tolist():
            draw.line(seg, fill=WAYPOINT_COLOR, width=1)

    def _scale_bar_box(self) -> tuple[int, int, int, int]:
        """Pixel box (c0, r0, c1, r1) of the scale bar, bottom left, ``scale_bar_length`` long (c1 exclusive)."""
        length = int(round(self.scale_bar_length * self.pixels_per_metre))
        c0 = 10
        r1 = self.height - 8
        return c0, r1 - 4, c0 + length, r1

    def _draw_scale_bar(self, draw: ImageDraw.ImageDraw) -> None:
        """A black bar of ``scale_bar_length`` metres on a white card, its length written above it."""
        c0, r0, c1, r1 = self.scale_bar_box
        label = f"{self.scale_bar_length:g} m"
        draw.rectangle([c0 - 5, r0 - LABEL_SIZE - 7, c1 + 4, r1 + 4], fill=(255, 255, 255, 200))
        draw.rectangle([c0, r0, c1 - 1, r1 - 1], fill=SCALE_BAR_COLOR)
        draw_label(draw, ((c0 + c1) / 2, r0 - 2), label, LABEL_SIZE, fill=SCALE_BAR_COLOR, halo=None,
                   anchor="md")

    # ------------------------------------------------------------------ dynamic layer
    def render(self, state: WorldState, path: np.ndarray | None = None, plan: np.ndarray | None = None,
               queue_lines: list[np.ndarray] | None = None, goal: np.ndarray | None = None,
               robot: bool = True) -> np.ndarray:
        """Draw one frame.

        Args:
            state: The dynamic world (only active people are drawn).
            path: Optional (n, 2) robot positions so far [m], drawn as a polyline.
            plan: Optional (n, 2) positions the robot plans to pass [m] (e.g. the local planner's
                chosen trajectory), drawn as a thick polyline with a dot at its end.
            queue_lines: Per queue, the (n_q, 2) positions of its current members, head first (what
                the metrics test crossings against); None derives them from the layout's members
                who are active.
            goal: Optional (2,) task goal to mark with a ring (e.g. the queue's tail goal); None marks
                each queue's tail behind its last member.
            robot: Draw the robot (False for a picture of the scene alone).

        Returns:
            (H, W, 3) uint8 image, H and W fixed by the layout (:attr:`shape`).

        """
        positions = np.asarray(state.people_positions, dtype=np.float64).reshape(-1, 2)
        active = np.asarray(state.people_active, dtype=bool).reshape(-1)
        headings = np.asarray(state.people_headings, dtype=np.float64).reshape(-1)
        pixels = np.array(self._background)
        self._draw_proxemics(pixels, positions[active])
        image = Image.fromarray(pixels)
        draw = ImageDraw.Draw(image, "RGBA")
        self._draw_activity_zones(draw, np.asarray(state.attending, dtype=bool).reshape(-1))
        self._draw_groups(draw)
        lines = self._queue_lines(positions, active) if queue_lines is None else queue_lines
        self._draw_queues(draw, lines)
        self._draw_goal(draw, positions, active, goal)
        self._draw_current_waypoint(draw, int(state.waypoint_index))
        if path is not None:
            self._draw_polyline(draw, path, PATH_COLOR, 2)
        if plan is not None:
            self._draw_plan(draw, plan)
        self._draw_people(draw, self._px(positions[active]), headings[active])
        if robot:
            self._draw_robot(draw, np.asarray(state.robot_pose, dtype=np.float64))
        return np.asarray(image).copy()

    def picture(self, state: WorldState, **kwargs: object) -> TopDownPicture:
        """:meth:`render` with the world rectangle it shows (keyword arguments as :meth:`render`'s)."""
        return TopDownPicture(self.render(state, **kwargs), self.extent)

    def _draw_proxemics(self, pixels: np.ndarray, people: np.ndarray) -> None:
        """Tint the union of the personal and the intimate discs round the people, outlined (in place)."""
        if len(people) == 0:
            return
        s = self.pixels_per_metre
        outer = self.person_radius + PERSONAL_DISTANCE
        # Only the rows and columns within reach of somebody's personal disc.
        cols = np.flatnonzero((self._xs >= people[:, 0].min() - outer) & (self._xs <= people[:, 0].max() + outer))
        rows = np.flatnonzero((self._ys >= people[:, 1].min() - outer) & (self._ys <= people[:, 1].max() + outer))
        if cols.size == 0 or rows.size == 0:
            return
        dx = (self._xs[cols][None, :] - people[:, :1]).astype(np.float32)  # (P, w)
        dy = (self._ys[rows][None, :] - people[:, 1:]).astype(np.float32)  # (P, h)
        d2 = (dy[:, :, None] ** 2 + dx[:, None, :] ** 2).min(axis=0)  # (h, w) squared distance to the nearest
        window = pixels[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
        zones = ((outer, PERSONAL_SPACE_COLOR, PERSONAL_SPACE_ALPHA, PERSONAL_SPACE_OUTLINE),
                 (self.person_radius + INTIMATE_DISTANCE, INTIMATE_SPACE_COLOR, INTIMATE_SPACE_ALPHA,
                  INTIMATE_SPACE_OUTLINE))
        for radius, color, alpha, outline in zones:
            inside = d2 < radius**2
            blend(window, inside, color, alpha)
            window[mask_outline(inside) & (d2 >= (radius - 1.5 / s) ** 2)] = outline

    def _draw_activity_zones(self, draw: ImageDraw.ImageDraw, active: np.ndarray) -> None:
        """The activity zone of each person still attending (the metric ignores those who left or walk away)."""
        for zone in self.layout.activity_zones:
            if 0 <= zone.person < len(active) and active[zone.person]:
                self._polygon(draw, zone.polygon, fill=ACTIVITY_ZONE_COLOR, outline=ACTIVITY_ZONE_COLOR[:3])

    def _queue_lines(self, positions: np.ndarray, active: np.ndarray) -> list[np.ndarray]:
        """Per queue, the positions of its layout members who are active, head first."""
        lines = []
        for queue in self.layout.queues:
            idx = np.asarray(queue.members, dtype=int)
            idx = idx[(idx >= 0) & (idx < len(active))]
            lines.append(positions[idx[active[idx]]])
        return lines

    def _draw_queues(self, draw: ImageDraw.ImageDraw, lines: list[np.ndarray]) -> None:
        """The polyline through each queue's current members, head first (the queue-cut metric's line)."""
        for line in lines:
            points = np.asarray(line, dtype=np.float64).reshape(-1, 2)
            if len(points) >= 2:
                draw.line(self._px(points).ravel().tolist(), fill=QUEUE_LINE_COLOR, width=3)

    def _draw_goal(self, draw: ImageDraw.ImageDraw, positions: np.ndarray, active: np.ndarray,
                   goal: np.ndarray | None) -> None:
        """A ring at ``goal``, or (no goal given) at each queue's tail behind its last active member."""
        r = max(3.0, 0.15 * self.pixels_per_metre)
        if goal is not None:
            points = np.asarray(goal, dtype=np.float64)[:2].reshape(1, 2)
            color = GOAL_COLOR
        else:
            points = np.array([queue_tail(positions, active, q.members, q.service_point, q.axis, q.spacing)
                               for q in self.layout.queues]).reshape(-1, 2)
            color = QUEUE_TAIL_COLOR
        for bbox in circle_boxes(self._px(points), r).tolist():
            draw.ellipse(bbox, outline=color, width=3)

    def _draw_current_waypoint(self, draw: ImageDraw.ImageDraw, index: int) -> None:
        """Highlight the waypoint the robot is heading for with a larger, thicker red cross."""
        if self.layout.task != "pass":
            return  # a join task's literal goal (group centre, service point) is not where the robot should stop
        waypoints = np.asarray(self.layout.waypoints, dtype=np.float64).reshape(-1, 2)
        if not 0 <= index < len(waypoints):
            return
        half = 1.6 * WAYPOINT_SIZE * self.pixels_per_metre
        for seg in cross_segments(self._px(waypoints[index]), half).tolist():
            draw.line(seg, fill=CURRENT_WAYPOINT_COLOR, width=3)

    def _draw_polyline(self, draw: ImageDraw.ImageDraw, points: np.ndarray, color: RGB, width: int) -> None:
        """Polyline through the points (n, 2) [m]."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(pts) >= 2:
            draw.line(self._px(pts).ravel().tolist(), fill=color, width=width, joint="curve")

    def _draw_plan(self, draw: ImageDraw.ImageDraw, plan: np.ndarray) -> None:
        """The planned trajectory: a thick orange polyline with a dot at its end."""
        pts = np.asarray(plan, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 0:
            return
        self._draw_polyline(draw, pts, PLAN_COLOR, 3)
        draw.ellipse(circle_boxes(self._px(pts[-1]), 3.5)[0].tolist(), fill=PLAN_COLOR)

    def _draw_people(self, draw: ImageDraw.ImageDraw, people_px: np.ndarray, headings: np.ndarray) -> None:
        """Body discs of ``person_radius`` with a heading tick reaching 0.15 m beyond the body."""
        s = self.pixels_per_metre
        boxes = circle_boxes(people_px, self.person_radius * s)
        ticks = heading_segments(people_px, headings, (self.person_radius + 0.15) * s)
        tick_width = max(2, int(round(0.06 * s)))
        for bbox, tick in zip(boxes.tolist(), ticks.tolist(), strict=True):
            draw.ellipse(bbox, fill=PERSON_COLOR)
            draw.line(tick, fill=PERSON_HEADING_COLOR, width=tick_width)

    def _draw_robot(self, draw: ImageDraw.ImageDraw, pose: np.ndarray) -> None:
        """Robot footprint of ``robot_radius`` (outlined) with a heading line from its centre to 1.5 radii ahead."""
        s = self.pixels_per_metre
        center = self._px(pose[:2])
        draw.ellipse(circle_boxes(center, self.robot_radius * s)[0].tolist(), fill=ROBOT_COLOR,
                     outline=ROBOT_OUTLINE_COLOR, width=max(1, int(round(0.03 * s))))
        line = heading_segments(center, pose[2:3], 1.5 * self.robot_radius * s)[0]
        draw.line(line.tolist(), fill=ROBOT_HEADING_COLOR, width=max(2, int(round(0.05 * s))))
