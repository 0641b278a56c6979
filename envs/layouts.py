"""Layout builders: a scenario's ``layout`` section + the episode's generator -> :class:`Layout`.

One builder per layout kind (``usan_gym.scenario.LAYOUT_KINDS``). Builders place walls, furniture,
artworks and machines, the people with their behaviours, the robot's start and its tour, and the
ground truth that the metrics need (regions with context labels, activity zones, O-formations,
queues, corridors). Appearance (colours, texture styles) is drawn here too, from the scenario's
palettes, so that one generator draw fixes the whole episode. Distances in metres, angles in radians.
"""

from __future__ import annotations

import colorsys
from collections.abc import Callable

import numpy as np

from usan_gym.geometry import box_corners, point_segment_distance, segments_intersect
from usan_gym.scenario import (
    PALETTES,
    AppearanceConfig,
    BuildingLayout,
    GroupLayout,
    HallwayLayout,
    HomeLayout,
    QueueLayout,
    Scenario,
)
from usan_gym.types import Context

from .layout import ActivityZone, Box, Corridor, Group, Layout, PersonSpec, Queue, Region

WALL_THICKNESS = 0.12
WALL_HEIGHT = 2.6
DOOR_WIDTH = 1.6
PERSON_SHOULDER_HALF_WIDTH = 0.3
#: Centre-to-centre clearance a robot needs beside a standing person at a join slot [m].
SLOT_CLEARANCE = 0.81
#: The robot starts this far along a corridor, so that an oncoming walker has room to pass it and
#: walk on behind it (walkers stop 0.4 m before the corridor's end wall) [m].
HALLWAY_START_X = 2.5
#: Free band either side of a room's straight start-goal route [m].
LINE_CLEARANCE = 1.2


def _rect(xmin: float, ymin: float, xmax: float, ymax: float) -> np.ndarray:
    return np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]], dtype=np.float64)


class LayoutBuilder:
    """Accumulates the parts of a layout; small helpers keep the per-kind builders declarative."""

    def __init__(self, rng: np.random.Generator, appearance: AppearanceConfig) -> None:
        self.rng = rng
        self.appearance = appearance
        self.palette = appearance.palette[int(rng.integers(len(appearance.palette)))]
        self.boxes: list[Box] = []
        self.regions: list[Region] = []
        self.people: list[PersonSpec] = []
        self.groups: list[Group] = []
        self.queues: list[Queue] = []
        self.zones: list[ActivityZone] = []
        self.corridors: list[Corridor] = []

    # ---------------------------------------------------------------- appearance
    def color(self, palette: str | None = None, alpha: float = 1.0) -> tuple[float, float, float, float]:
        """An RGBA colour from a palette (HSV family), with the scenario's jitter."""
        hue_c, hue_spread, sat, val = PALETTES[palette or self.palette]
        h = (hue_c + self.rng.uniform(-hue_spread, hue_spread)) % 1.0
        rgb = np.array(colorsys.hsv_to_rgb(h, self.rng.uniform(*sat), self.rng.uniform(*val)))
        rgb = np.clip(rgb + self.rng.uniform(-1, 1, 3) * self.appearance.color_jitter, 0.0, 1.0)
        return (float(rgb[0]), float(rgb[1]), float(rgb[2]), alpha)

    def texture(self) -> str:
        """A texture style drawn from the scenario's appearance."""
        styles = self.appearance.texture_styles
        return styles[int(self.rng.integers(len(styles)))]

    # ---------------------------------------------------------------- geometry
    def add_box(self, kind: str, center: tuple[float, float, float], size: tuple[float, float, float],
                yaw: float = 0.0, color: tuple[float, float, float, float] | None = None,
                texture: str | None = None, name: str = "") -> int:
        """Add a static box (wall, furniture, artwork, machine); returns its index in ``boxes``."""
        self.boxes.append(Box(kind, tuple(map(float, center)), tuple(map(float, size)), float(yaw),
                              color or self.color(), texture, name))
        return len(self.boxes) - 1

    def wall(self, p0: np.ndarray, p1: np.ndarray, color: tuple[float, float, float, float],
             texture: str | None) -> None:
        """A straight wall from p0 to p1 (centre line) [m]."""
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        d = p1 - p0
        length = float(np.linalg.norm(d))
        if length < 1e-6:
            return
        mid = 0.5 * (p0 + p1)
        self.add_box("wall", (mid[0], mid[1], WALL_HEIGHT / 2), (length + WALL_THICKNESS, WALL_THICKNESS,
                     WALL_HEIGHT), float(np.arctan2(d[1], d[0])), color, texture, "wall")

    def wall_with_doors(self, p0: np.ndarray, p1: np.ndarray, doors: list[float],
                        color: tuple[float, float, float, float], texture: str | None) -> None:
        """A wall with door gaps centred at the given distances along it [m]."""
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        length = float(np.linalg.norm(p1 - p0))
        u = (p1 - p0) / length
        cuts = [0.0]
        for s in sorted(doors):
            cuts += [s - DOOR_WIDTH / 2, s + DOOR_WIDTH / 2]
        cuts.append(length)
        for a, b in zip(cuts[::2], cuts[1::2], strict=True):
            if b - a > 0.05:
                self.wall(p0 + a * u, p0 + b * u, color, texture)

    def room(self, xmin: float, ymin: float, xmax: float, ymax: float, context: Context, name: str,
             doors: dict[str, list[float]] | None = None, skip: tuple[str, ...] = ()) -> tuple[
                 tuple[float, float, float, float], str | None]:
        """Four walls (with doors given as positions along each side), a floor and a labelled region.

        Args:
            xmin: West wall x [m].
            ymin: South wall y [m].
            xmax: East wall x [m].
            ymax: North wall y [m].
            context: Ground-truth context of the room's region.
            name: Region name.
            doors: Side ("south", "north", "west", "east") -> door centre coordinates along that side
                (x for south/north, y for west/east) [m].
            skip: Sides not to build (shared with a neighbour that builds them).

        Returns:
            The wall colour and texture used, for decorating.
        """
        doors = doors or {}
        wall_color, wall_texture = self.color(), (self.texture() if self.rng.random() < 0.5 else None)
        sides = {
            "south": ((xmin, ymin), (xmax, ymin), xmin),
            "north": ((xmin, ymax), (xmax, ymax), xmin),
            "west": ((xmin, ymin), (xmin, ymax), ymin),
            "east": ((xmax, ymin), (xmax, ymax), ymin),
        }
        for side, (a, b, origin) in sides.items():
            if side not in skip:
                self.wall_with_doors(np.array(a), np.array(b), [d - origin for d in doors.get(side, [])],
                                     wall_color, wall_texture)
        self.add_box("floor", ((xmin + xmax) / 2, (ymin + ymax) / 2, -0.005), (xmax - xmin, ymax - ymin, 0.01),
                     color=self.color("neutral" if self.rng.random() < 0.5 else None),
                     texture=self.texture() if self.rng.random() < 0.5 else None, name=f"{name} floor")
        self.regions.append(Region(name, context, _rect(xmin, ymin, xmax, ymax)))
        return wall_color, wall_texture

    # ---------------------------------------------------------------- objects
    def artwork(self, x: float, y_wall: float, facing: float, width: float, height: float) -> int:
        """A framed picture hung on a wall face at (x, y_wall); ``facing`` = direction it faces [rad]."""
        normal = np.array([np.cos(facing), np.sin(facing)])
        tangent_yaw = facing + np.pi / 2
        center = np.array([x, y_wall]) + normal * (WALL_THICKNESS / 2 + 0.03)
        frame_color = self.color("dark" if self.rng.random() < 0.5 else "warm")
        self.add_box("furniture", (center[0], center[1], 1.5), (width + 0.12, 0.04, height + 0.12), tangent_yaw,
                     frame_color, None, "frame")
        art_center = center + normal * 0.025
        return self.add_box("artwork", (art_center[0], art_center[1], 1.5), (width, 0.02, height), tangent_yaw,
                            self.color("vivid"), "painting", "artwork")

    def vending_machine(self, x: float, y_wall: float, facing: float) -> int:
        """A vending machine standing against a wall, front facing ``facing`` [rad]."""
        normal = np.array([np.cos(facing), np.sin(facing)])
        depth = 0.8
        center = np.array([x, y_wall]) + normal * (WALL_THICKNESS / 2 + depth / 2 + 0.02)
        return self.add_box("vending_machine", (center[0], center[1], 0.9), (0.95, depth, 1.8), facing + np.pi / 2,
                            self.color("vivid"), "machine", "vending machine")

    def furniture(self, center: tuple[float, float], size: tuple[float, float, float], yaw: float,
                  name: str) -> int:
        """Add a piece of furniture standing on the floor; returns its box index."""
        return self.add_box("furniture", (center[0], center[1], size[2] / 2), size, yaw,
                            self.color("warm" if self.rng.random() < 0.6 else None),
                            self.texture() if self.rng.random() < 0.3 else None, name)

    # ---------------------------------------------------------------- people
    def person(self, behaviour: str, position: np.ndarray, heading: float, **kwargs: object) -> int:
        """Add a person of a named behaviour; returns their index in ``people``."""
        self.people.append(PersonSpec(behaviour, np.asarray(position, float), float(heading),
                                      color_seed=int(self.rng.integers(1 << 30)), **kwargs))
        return len(self.people) - 1

    def activity_zone(self, person: int, box: int, margin: float) -> None:
        """Trapezoid from the attended object's face (its width) to the person's shoulders, plus margin."""
        b = self.boxes[box]
        yaw = b.yaw
        u = np.array([np.cos(yaw), np.sin(yaw)])  # along the object's width
        p = self.people[person].position
        c = np.asarray(b.center[:2])
        n = p - c
        n_len = float(np.linalg.norm(n))
        n = n / max(n_len, 1e-9)
        face = c + n * (b.size[1] / 2)
        half_obj = b.size[0] / 2 + margin
        half_person = PERSON_SHOULDER_HALF_WIDTH + margin
        polygon = np.array([face - half_obj * u, face + half_obj * u, p + half_person * u, p - half_person * u])
        self.zones.append(ActivityZone(person, box, polygon))

    def walker(self, start: np.ndarray, waypoints: np.ndarray, speed: float) -> int:
        """Add a social-force walker following ``waypoints`` at ``speed`` [m/s]; returns the person index."""
        d = waypoints[0] - start
        return self.person("social_force", start, float(np.arctan2(d[1], d[0])), speed=speed,
                           waypoints=np.asarray(waypoints, float))

    def build(self, bounds: np.ndarray, robot_start: np.ndarray, waypoints: np.ndarray, task: str = "pass",
              default_context: Context = Context.OTHER) -> Layout:
        """The finished :class:`Layout` (bounds, robot start, waypoints, task, context regions)."""
        pts = np.concatenate([r.polygon for r in self.regions], axis=0) if self.regions else bounds.reshape(2, 2)
        lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
        return Layout(
            bounds=(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])),
            boxes=self.boxes, regions=self.regions, people=self.people,
            robot_start=np.asarray(robot_start, float), waypoints=np.atleast_2d(np.asarray(waypoints, float)),
            task=task, groups=self.groups, queues=self.queues, activity_zones=self.zones,
            corridors=self.corridors, default_context=default_context,
        )


# ------------------------------------------------------------------------------- formations


def o_formation(builder: LayoutBuilder, center: np.ndarray, members: int, radius: float, opening_deg: float,
                opening_direction: float, region_margin: float = 2.5) -> Group:
    """Place an O-formation and return its :class:`Group` (also appended to the builder).

    Members stand on a circle of ``radius`` facing its centre, evenly spaced outside an opening whose
    bisector points along ``opening_direction`` [rad]. The opening is widened where needed so that it is
    the largest gap and a robot fits into the slot (``SLOT_CLEARANCE`` to each neighbour). The
    ``o_formation`` region reaches ``region_margin`` beyond the members' circle.
    """
    min_fit = np.degrees(4.0 * np.arcsin(min(1.0, SLOT_CLEARANCE / (2.0 * radius))))
    opening = np.radians(max(opening_deg, 1.3 * 360.0 / members, min_fit))
    gap = (2 * np.pi - opening) / max(members - 1, 1)
    angles = opening_direction + opening / 2 + gap * np.arange(members)
    indices = []
    for a in angles:
        pos = center + radius * np.array([np.cos(a), np.sin(a)])
        indices.append(builder.person("o_formation", pos, float(a + np.pi), group=len(builder.groups)))
    slot = center + radius * np.array([np.cos(opening_direction), np.sin(opening_direction)])
    group = Group(center=np.asarray(center, float), radius=float(radius), members=indices,
                  o_space_radius=float(radius - 0.25), social_goal=np.array([slot[0], slot[1],
                                                                             opening_direction + np.pi]))
    group.social_goal[2] = float(np.arctan2(np.sin(group.social_goal[2]), np.cos(group.social_goal[2])))
    builder.groups.append(group)
    builder.regions.append(Region("group", Context.O_FORMATION, _circle(center, radius + region_margin)))
    return group


def _circle(center: np.ndarray, radius: float, n: int = 24) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.asarray(center) + radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def queue_at_machine(builder: LayoutBuilder, machine: int, members: int, spacing: float, tilt: float,
                     region_margin: float = 1.8) -> Queue:
    """A straight queue in front of a machine, leaning by ``tilt`` [rad] from the machine's normal.

    The ``queue`` region reaches ``region_margin`` [m] either side of the line and beyond its ends.
    """
    b = builder.boxes[machine]
    facing = b.yaw - np.pi / 2
    normal = np.array([np.cos(facing), np.sin(facing)])
    service = np.asarray(b.center[:2]) + normal * (b.size[1] / 2 + 0.6)
    axis = np.array([np.cos(facing + tilt), np.sin(facing + tilt)])
    q_index = len(builder.queues)
    idx = []
    for k in range(members):
        pos = service + k * spacing * axis
        toward = service - pos if k else -normal
        idx.append(builder.person("queue", pos, float(np.arctan2(toward[1], toward[0])), queue=q_index,
                                  queue_index=k))
    queue = Queue(members=idx, service_point=service, axis=axis, spacing=float(spacing), machine=machine)
    builder.queues.append(queue)
    line = np.array([service - 0.5 * axis, service + (members * spacing + region_margin) * axis])
    perp = np.array([-axis[1], axis[0]]) * region_margin
    builder.regions.append(Region("queue", Context.QUEUE, np.array(
        [line[0] - perp, line[1] - perp, line[1] + perp, line[0] + perp])))
    return queue


def _path_cuts_queue(start: np.ndarray, goal: np.ndarray, queue: Queue, positions: np.ndarray) -> bool:
    line = positions[queue.members]
    p0, p1 = line[:-1], line[1:]
    return bool(np.any(segments_intersect(start[None], goal[None], p0, p1)))


# ------------------------------------------------------------------------------------ kinds


def build_hallway(p: HallwayLayout, rng: np.random.Generator, appearance: AppearanceConfig,
                  origin: np.ndarray | None = None, builder: LayoutBuilder | None = None) -> tuple[LayoutBuilder, dict]:
    """A corridor along +x from ``origin``; oncoming walkers. Returns the builder and key points."""
    b = builder or LayoutBuilder(rng, appearance)
    o = np.zeros(2) if origin is None else origin
    length, width = p.length.sample(rng), p.width.sample(rng)
    color, texture = b.color(), b.texture() if rng.random() < 0.5 else None
    half = width / 2 + WALL_THICKNESS / 2  # ``width`` is the clear width between the wall faces
    b.wall(o + [0, -half], o + [length, -half], color, texture)
    b.wall(o + [0, half], o + [length, half], color, texture)
    for _ in range(p.doors.sample(rng)):  # door panels and notice boards give the corridor its look
        x = rng.uniform(1.0, length - 1.0)
        side = 1.0 if rng.random() < 0.5 else -1.0
        y = o[1] + side * (width / 2 - 0.015)
        b.add_box("furniture", (o[0] + x, y, 1.05), (0.9, 0.03, 2.1), 0.0, b.color("dark"), None, "door")
    b.add_box("floor", (o[0] + length / 2, o[1], -0.005), (length, width, 0.01), color=b.color("neutral"),
              texture=b.texture() if rng.random() < 0.5 else None, name="corridor floor")
    b.regions.append(Region("hallway", Context.HALLWAY, _rect(o[0], o[1] - width / 2, o[0] + length,
                                                              o[1] + width / 2)))
    b.corridors.append(Corridor(o + [0.0, 0.0], o + [length, 0.0], width))
    for _ in range(p.walkers.sample(rng)):
        ahead = min(HALLWAY_START_X + p.walker_start.sample(rng), length - 0.5)
        start = o + [ahead, p.walker_lateral.sample(rng) * width / 2]
        b.walker(start, np.array([o + [0.4, start[1] - o[1]]]), rng.uniform(0.8, 1.2))
    return b, {"length": length, "width": width}


def _hallway(scenario: Scenario, rng: np.random.Generator) -> Layout:
    p: HallwayLayout = scenario.layout
    b, info = build_hallway(p, rng, scenario.appearance)
    length, width = info["length"], info["width"]
    half = width / 2 + WALL_THICKNESS
    b.wall([0, -half], [0, half], b.boxes[0].color, b.boxes[0].texture)
    b.wall([length, -half], [length, half], b.boxes[0].color, b.boxes[0].texture)
    return b.build(np.array([0, -width, length, width]), np.array([HALLWAY_START_X, 0.0, 0.0]),
                   np.array([[length - 1.0, 0.0]]), default_context=Context.HALLWAY)


def _attended_room(scenario: Scenario, rng: np.random.Generator, machine: bool) -> Layout:
    """Gallery or vending lobby: a person attends an object on the north wall; the path crosses between."""
    p = scenario.layout
    b = LayoutBuilder(rng, scenario.appearance)
    length, width = p.length.sample(rng), p.width.sample(rng)
    context = Context.VENDING_MACHINE if machine else Context.ART_GALLERY
    b.room(0, -width / 2, length, width / 2, context, "vending area" if machine else "gallery")
    y_wall = width / 2
    x_attended = length / 2 + rng.uniform(-1.0, 1.0)
    if machine:
        box = b.vending_machine(x_attended, y_wall, -np.pi / 2)
        distance = p.user_distance.sample(rng)
        others = p.machines.sample(rng) - 1
        for k in range(others):
            side = 1.0 if k % 2 == 0 else -1.0
            b.vending_machine(x_attended + side * (1.1 + 1.1 * (k // 2)), y_wall, -np.pi / 2)
        front = b.boxes[box].center[1] - b.boxes[box].size[1] / 2
        pos = np.array([x_attended, front - distance])
        person = b.person("machine_user", pos, np.pi / 2, attends=box)
    else:
        width_art, height_art = rng.uniform(0.8, 1.4), rng.uniform(0.6, 1.1)
        box = b.artwork(x_attended, y_wall, -np.pi / 2, width_art, height_art)
        _decorate_gallery(b, p.artworks.sample(rng) - 1, length, width, x_attended)
        distance = p.spectator_distance.sample(rng)
        front = y_wall - WALL_THICKNESS / 2 - 0.05
        pos = np.array([x_attended, front - distance])
        person = b.person("spectator", pos, np.pi / 2, attends=box)
    b.activity_zone(person, box, p.activity_margin)
    y_path = 0.5 * (front + pos[1])
    _add_walkers(b, p.walkers.sample(rng), (0.5, -width / 2 + 0.5, length - 0.5, y_path - 1.0))
    return b.build(np.zeros(4), np.array([0.8, y_path, 0.0]), np.array([[length - 0.8, y_path]]),
                   default_context=context)


def _decorate_gallery(b: LayoutBuilder, count: int, length: float, width: float, x_taken: float) -> None:
    """Hang ``count`` more artworks on free wall slots (north, south, and end walls)."""
    slots = [(x, width / 2, -np.pi / 2) for x in np.arange(1.2, length - 1.0, 1.8) if abs(x - x_taken) > 1.5]
    slots += [(x, -width / 2, np.pi / 2) for x in np.arange(1.2, length - 1.0, 1.8)]
    order = b.rng.permutation(len(slots))[:count]
    for i in order:
        x, y, facing = slots[int(i)]
        b.artwork(float(x), y, facing, b.rng.uniform(0.6, 1.3), b.rng.uniform(0.5, 1.0))


def _add_walkers(b: LayoutBuilder, count: int, area: tuple[float, float, float, float]) -> None:
    """Walkers going back and forth between random points of an area (xmin, ymin, xmax, ymax)."""
    xmin, ymin, xmax, ymax = area
    if xmax <= xmin or ymax <= ymin:
        return
    for _ in range(count):
        pts = np.stack([b.rng.uniform(xmin, xmax, 4), b.rng.uniform(ymin, ymax, 4)], axis=1)
        b.walker(pts[0], pts[1:], b.rng.uniform(0.6, 1.1))


def _gallery(scenario: Scenario, rng: np.random.Generator) -> Layout:
    return _attended_room(scenario, rng, machine=False)


def _vending(scenario: Scenario, rng: np.random.Generator) -> Layout:
    return _attended_room(scenario, rng, machine=True)


def _group(scenario: Scenario, rng: np.random.Generator) -> Layout:
    p: GroupLayout = scenario.layout
    b = LayoutBuilder(rng, scenario.appearance)
    length, width = p.length.sample(rng), p.width.sample(rng)
    room_context = Context(p.room_context)
    b.room(0, -width / 2, length, width / 2, room_context, "lobby")
    center = np.array([length * 0.62, rng.uniform(-0.6, 0.6)])
    distance = p.robot_distance.sample(rng)
    margin = 0.8
    lo, hi = np.array([margin, -width / 2 + margin]), np.array([length - margin, width / 2 - margin])
    # Directions from the centre whose start point lies in the room (drawn at once; the first one kept).
    angles = rng.uniform(-np.pi, np.pi, 32)
    candidates = center + distance * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    inside = np.all((candidates >= lo) & (candidates <= hi), axis=1)
    robot_xy = candidates[int(np.argmax(inside))] if inside.any() else np.clip(candidates[0], lo, hi)
    to_robot = float(np.arctan2(*(robot_xy - center)[::-1]))
    side = 1.0 if rng.random() < 0.5 else -1.0
    opening_direction = to_robot + side * rng.uniform(np.radians(45), np.radians(120))
    # The join task is the whole episode: the group's region covers the room.
    o_formation(b, center, p.members.sample(rng), p.radius.sample(rng), p.opening.sample(rng), opening_direction,
                region_margin=max(length, width))
    _furnish_walls(b, 2, length, width, keep_clear=robot_xy)
    yaw = float(np.arctan2(*(center - robot_xy)[::-1]))
    return b.build(np.zeros(4), np.array([robot_xy[0], robot_xy[1], yaw]), center[None], task="join_group",
                   default_context=room_context)


def _furnish_walls(b: LayoutBuilder, count: int, length: float, width: float, keep_clear: np.ndarray) -> None:
    """Benches along the south wall, none within 1.5 m of ``keep_clear`` (the robot's start)."""
    for x in b.rng.uniform(1.0, length - 1.0, count):
        center = np.array([x, -width / 2 + 0.33])
        if np.linalg.norm(center - keep_clear) > 1.5:
            b.furniture((float(center[0]), float(center[1])), (1.2, 0.5, 0.45), 0.0, "bench")


def _queue(scenario: Scenario, rng: np.random.Generator) -> Layout:
    p: QueueLayout = scenario.layout
    b = LayoutBuilder(rng, scenario.appearance)
    members, spacing = p.members.sample(rng), p.spacing.sample(rng)
    length = max(p.length.sample(rng), 6.0)
    width = max(p.width.sample(rng), members * spacing + 4.0)
    b.room(0, -width / 2, length, width / 2, Context.VENDING_MACHINE, "vending area")
    x_machine = length * 0.4
    machine = b.vending_machine(x_machine, width / 2, -np.pi / 2)
    for k in range(p.machines.sample(rng) - 1):
        b.vending_machine(x_machine - 1.1 * (k + 1), width / 2, -np.pi / 2)
    tilt = rng.uniform(np.radians(25), np.radians(50))
    queue = queue_at_machine(b, machine, members, spacing, tilt, region_margin=max(length, width))
    positions = np.array([pp.position for pp in b.people])
    # The goal the robot is told about is the machine front the queue faces; the robot starts on the
    # open side of the line, far enough along it that the straight path to the machine cuts the queue.
    facing = b.boxes[machine].yaw - np.pi / 2
    machine_normal = np.array([np.cos(facing), np.sin(facing)])
    goal = np.asarray(b.boxes[machine].center[:2]) + machine_normal * (b.boxes[machine].size[1] / 2 + 0.3)
    normal = np.array([-queue.axis[1], queue.axis[0]])
    if float(normal @ machine_normal) < 0:
        normal = -normal
    offset = p.robot_offset.sample(rng)
    lo, hi = np.array([0.7, -width / 2 + 0.7]), np.array([length - 0.7, width / 2 - 0.7])
    start = None
    for frac in np.linspace(0.5, 1.5, 11):
        cand = np.clip(queue.service_point + frac * members * spacing * queue.axis + offset * normal, lo, hi)
        clear = np.min(np.linalg.norm(positions - cand, axis=1)) > 1.2
        if clear and _path_cuts_queue(cand, goal, queue, positions):
            start = cand
            break
    if start is None:  # a room too small for the preferred offset: start level with the tail
        start = np.clip(queue.service_point + members * spacing * queue.axis + 1.5 * normal, lo, hi)
    yaw = float(np.arctan2(*(goal - start)[::-1]))
    return b.build(np.zeros(4), np.array([start[0], start[1], yaw]), goal[None], task="join_queue",
                   default_context=Context.VENDING_MACHINE)


_FURNITURE: dict[str, list[tuple[str, tuple[float, float, float]]]] = {
    "kitchen": [("counter", (2.0, 0.6, 0.9)), ("fridge", (0.7, 0.7, 1.8)), ("island", (1.6, 0.9, 0.9)),
                ("table", (1.2, 0.8, 0.75)), ("shelf", (1.0, 0.4, 1.6))],
    "living": [("sofa", (2.0, 0.9, 0.8)), ("armchair", (0.9, 0.9, 0.8)), ("coffee table", (1.0, 0.6, 0.45)),
               ("tv stand", (1.6, 0.45, 0.6)), ("bookshelf", (1.0, 0.4, 1.8))],
    "dining": [("dining table", (1.8, 1.0, 0.75)), ("sideboard", (1.6, 0.5, 0.9)), ("chair", (0.45, 0.45, 0.9)),
               ("cabinet", (1.0, 0.5, 1.8)), ("plant", (0.4, 0.4, 1.2))],
}


def furnish_home(b: LayoutBuilder, room: str, count: int, xmin: float, ymin: float, xmax: float, ymax: float,
                 keep_clear: list[np.ndarray], keep_line: np.ndarray | None = None) -> None:
    """Place ``count`` pieces of a room type along the walls and in the room.

    A band around each ``keep_clear`` point (start, goal, doors) stays free, and so does a corridor of
    ``LINE_CLEARANCE`` around the segment ``keep_line`` (2, 2) when given: the agents have no global
    planner (no map), so a piece of furniture across the straight route would be a dead end.
    """
    catalogue = _FURNITURE[room]
    placed: list[np.ndarray] = []
    for k in range(count * 4):
        if len(placed) >= count:
            break
        name, size = catalogue[(k + int(b.rng.integers(len(catalogue)))) % len(catalogue)]
        along_wall = b.rng.random() < 0.7
        if along_wall:
            side = int(b.rng.integers(4))
            yaw = 0.0 if side < 2 else np.pi / 2
            depth = size[1] / 2 + WALL_THICKNESS / 2 + 0.02
            if side == 0:
                c = np.array([b.rng.uniform(xmin + 1, xmax - 1), ymin + depth])
            elif side == 1:
                c = np.array([b.rng.uniform(xmin + 1, xmax - 1), ymax - depth])
            elif side == 2:
                c = np.array([xmin + depth, b.rng.uniform(ymin + 1, ymax - 1)])
            else:
                c = np.array([xmax - depth, b.rng.uniform(ymin + 1, ymax - 1)])
        else:
            yaw = float(b.rng.uniform(0, np.pi))
            c = np.array([b.rng.uniform(xmin + 2, xmax - 2), b.rng.uniform(ymin + 1.5, ymax - 1.5)])
        corners = box_corners(c, np.array(size[:2]), yaw)
        if any(np.min(np.linalg.norm(corners - q, axis=1)) < 1.3 or np.linalg.norm(c - q) < 1.5 for q in keep_clear):
            continue
        if keep_line is not None and point_segment_distance(corners, keep_line[None]).min() < LINE_CLEARANCE:
            continue
        if any(np.linalg.norm(c - q) < 1.6 for q in placed):
            continue
        placed.append(c)
        b.furniture((float(c[0]), float(c[1])), size, yaw, name)


def _home(scenario: Scenario, rng: np.random.Generator) -> Layout:
    p: HomeLayout = scenario.layout
    b = LayoutBuilder(rng, scenario.appearance)
    length, width = p.length.sample(rng), p.width.sample(rng)
    room = p.room[int(rng.integers(len(p.room)))]
    b.room(0, -width / 2, length, width / 2, Context.OTHER, room)
    start = np.array([0.8, rng.uniform(-width / 4, width / 4)])
    goal = np.array([length - 0.8, rng.uniform(-width / 4, width / 4)])
    furnish_home(b, room, p.furniture.sample(rng), 0, -width / 2, length, width / 2, [start, goal],
                 keep_line=np.array([start, goal]))
    _add_walkers(b, p.walkers.sample(rng), (1.5, -width / 2 + 1.0, length - 1.5, width / 2 - 1.0))
    return b.build(np.zeros(4), np.array([start[0], start[1], 0.0]), goal[None], default_context=Context.OTHER)


def _building(scenario: Scenario, rng: np.random.Generator) -> Layout:
    """Corridor -> gallery -> lobby with a group -> vending area with a queue -> kitchen, along +x."""
    p: BuildingLayout = scenario.layout
    b = LayoutBuilder(rng, scenario.appearance)
    hall = HallwayLayout(length=p.corridor_length, width=p.corridor_width)
    _, info = build_hallway(hall, rng, scenario.appearance, origin=np.zeros(2), builder=b)
    cw, x = info["width"], info["length"]
    corridor_color, corridor_texture = b.boxes[0].color, b.boxes[0].texture
    b.wall([0, -cw / 2 - WALL_THICKNESS], [0, cw / 2 + WALL_THICKNESS], corridor_color, corridor_texture)
    rw = p.room_width.sample(rng)
    waypoints: list[np.ndarray] = [np.array([x - 1.0, 0.0])]
    # Gallery: doors placed so that the straight line between them crosses the spectator's activity zone.
    gl = p.room_length.sample(rng)
    distance = rng.uniform(1.8, 2.3)
    front = rw / 2 - WALL_THICKNESS / 2 - 0.05
    y_door = front - distance / 2
    y_door = float(np.clip(y_door, -rw / 2 + 1.0, rw / 2 - 1.0))
    b.room(x, -rw / 2, x + gl, rw / 2, Context.ART_GALLERY, "gallery",
           doors={"west": [0.0], "east": [y_door]})
    x_art = x + gl / 2
    art = b.artwork(x_art, rw / 2, -np.pi / 2, rng.uniform(0.8, 1.3), rng.uniform(0.6, 1.0))
    spectator = b.person("spectator", np.array([x_art, front - distance]), np.pi / 2, attends=art)
    b.activity_zone(spectator, art, 0.2)
    for k, xs in enumerate(np.arange(x + 1.2, x + gl - 1.0, 1.9)):
        if k % 2 == 0:
            b.artwork(float(xs), -rw / 2, np.pi / 2, rng.uniform(0.6, 1.2), rng.uniform(0.5, 0.9))
    waypoints += [np.array([x + 0.8, 0.0]), np.array([x + gl - 0.8, y_door])]
    x += gl
    # Lobby with an O-formation just south of the straight line between the doors, open towards it.
    ll = p.room_length.sample(rng)
    y_out = rng.uniform(0.3, 1.0)
    b.room(x, -rw / 2, x + ll, rw / 2, Context.OTHER, "lobby", doors={"east": [y_out]}, skip=("west",))
    center = np.array([x + ll / 2, 0.5 * (y_door + y_out) - rng.uniform(0.9, 1.2)])
    o_formation(b, center, p.group_members.sample(rng), rng.uniform(0.9, 1.1), 100.0, np.pi / 2)
    waypoints += [np.array([x + 0.8, y_door]), np.array([x + ll - 0.8, y_out])]
    x += ll
    # Vending area with a queue running from a machine on the north wall down across the tour line,
    # with room to walk round its tail.
    vl = p.room_length.sample(rng)
    y_next = rng.uniform(0.3, 1.0)
    b.room(x, -rw / 2, x + vl, rw / 2, Context.VENDING_MACHINE, "vending area", doors={"east": [y_next]},
           skip=("west",))
    machine = b.vending_machine(x + vl * 0.55, rw / 2, -np.pi / 2)
    b.vending_machine(x + vl * 0.55 + 1.1, rw / 2, -np.pi / 2)
    members = p.queue_members.sample(rng)
    spacing = float(rng.uniform(1.0, 1.15))
    queue_at_machine(b, machine, members, spacing, float(rng.uniform(-0.15, 0.15)))
    waypoints += [np.array([x + 0.8, y_out]), np.array([x + vl - 0.8, y_next])]
    x += vl
    # Kitchen: the tour ends here.
    kl = p.room_length.sample(rng)
    b.room(x, -rw / 2, x + kl, rw / 2, Context.OTHER, "kitchen", skip=("west",))
    goal = np.array([x + kl - 1.0, rng.uniform(-1.0, 1.0)])
    furnish_home(b, "kitchen", 4, x, -rw / 2, x + kl, rw / 2, [np.array([x, y_next]), goal,
                                                                 np.array([x + 1.0, y_next])],
                 keep_line=np.array([[x + 0.8, y_next], goal]))
    waypoints += [np.array([x + 0.8, y_next]), goal]
    # The corridor joins the gallery's west door; close the gallery's west wall around the corridor.
    return b.build(np.zeros(4), np.array([HALLWAY_START_X, 0.0, 0.0]), np.array(waypoints),
                   default_context=Context.OTHER)


BUILDERS: dict[str, Callable[[Scenario, np.random.Generator], Layout]] = {
    "hallway": _hallway,
    "gallery": _gallery,
    "vending": _vending,
    "group": _group,
    "queue": _queue,
    "home": _home,
    "building": _building,
}


def build_layout(scenario: Scenario, rng: np.random.Generator) -> Layout:
    """Sample the episode's :class:`Layout` for ``scenario`` from ``rng``."""
    return BUILDERS[scenario.layout.kind](scenario, rng)
