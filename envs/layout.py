"""The static description of one episode's world, in plain numpy: what the simulator builds.

A scenario's layout builder (``usan_gym.envs.builders``) samples a :class:`Layout` from the scenario and
the episode's generator; the PyBullet world, the people, the metrics and the top-down renderer all
read this one object, so they never disagree about where a wall or an activity zone is.
Coordinates are world-frame metres, angles radians, yaw measured counter-clockwise from +x.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from usan_gym.geometry import box_corners, points_in_polygon, polygon_edges
from usan_gym.types import Context

#: Box kinds. Every kind but "floor" collides and is seen by the laser.
BOX_KINDS: tuple[str, ...] = ("wall", "furniture", "artwork", "vending_machine", "floor")

#: Person behaviours (docs/architecture.md, "Environments").
BEHAVIOURS: tuple[str, ...] = ("social_force", "spectator", "machine_user", "o_formation", "queue", "static")

TASKS: tuple[str, ...] = ("pass", "join_group", "join_queue")


@dataclass
class Box:
    """An axis-aligned-in-its-own-frame box: wall, furniture, artwork, vending machine or floor tile.

    Attributes:
        kind: One of :data:`BOX_KINDS`.
        center: (x, y, z) of the box centre [m].
        size: Full extents (sx, sy, sz) along the box's own axes [m].
        yaw: Orientation about z [rad].
        color: RGBA in [0, 1].
        texture: Name of a procedural texture style ("stripes", "checker", "noise", "blobs",
            "gradient", "painting") or None for a plain colour.
        name: Free label for debugging and rendering.
    """

    kind: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    color: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    texture: str | None = None
    name: str = ""

    def footprint(self) -> np.ndarray:
        """Corners (4, 2) of the box's floor footprint [m], counter-clockwise."""
        return box_corners(np.asarray(self.center[:2]), np.asarray(self.size[:2]), self.yaw)

    @property
    def collides(self) -> bool:
        """Whether the box is a physical obstacle (floors are visual only)."""
        return self.kind != "floor"


@dataclass
class Region:
    """A labelled area of the map. Later regions in :attr:`Layout.regions` take precedence."""

    name: str
    context: Context
    polygon: np.ndarray  # (n, 2) [m]

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Bool mask of which points (..., 2) lie inside."""
        return points_in_polygon(points, self.polygon)


@dataclass
class PersonSpec:
    """One person at the start of an episode.

    Attributes:
        behaviour: One of :data:`BEHAVIOURS`.
        position: (2,) start position [m].
        heading: Start heading [rad].
        speed: Preferred walking speed [m/s] (walkers, leaving queue heads).
        waypoints: (n, 2) points a ``social_force`` walker visits in turn [m]; it starts again at the
            first after the last (``people.walkers_loop``) or stops there.
        attends: Index into :attr:`Layout.boxes` of the artwork / machine a spectator or machine user
            faces, or None.
        group: Index into :attr:`Layout.groups` for O-formation members.
        queue: Index into :attr:`Layout.queues` for queue members.
        queue_index: Place in the queue, 0 = head (being served).
        arrives_at: For a ``queue`` newcomer: the time [s] after the start at which they enter the scene
            and walk to the tail of queue ``queue`` (inactive until then); None for everybody else.
        color_seed: Integer the world uses to pick this person's clothes colours.
    """

    behaviour: str
    position: np.ndarray
    heading: float
    speed: float = 1.0
    waypoints: np.ndarray | None = None
    attends: int | None = None
    group: int | None = None
    queue: int | None = None
    queue_index: int | None = None
    arrives_at: float | None = None
    color_seed: int = 0


@dataclass
class GroupSpec:
    """An O-formation: members on a circle facing its centre, with an opening.

    Attributes:
        center: (2,) O-space centre [m].
        radius: Radius of the circle the members stand on [m].
        members: Indices into :attr:`Layout.people`.
        o_space_radius: Radius of the O-space (the inner circle nobody but members may enter) [m].
        social_goal: (x, y, yaw): the free slot at the bisector of the largest gap, facing the centre.
    """

    center: np.ndarray
    radius: float
    members: list[int]
    o_space_radius: float
    social_goal: np.ndarray


@dataclass
class QueueSpec:
    """A line of people waiting at a service point (a vending machine).

    Attributes:
        members: Indices into :attr:`Layout.people`, head first.
        service_point: (2,) where the head stands to be served [m].
        axis: (2,) unit vector from the head towards the tail.
        spacing: Distance between consecutive members [m].
        machine: Index into :attr:`Layout.boxes` of the machine served.
    """

    members: list[int]
    service_point: np.ndarray
    axis: np.ndarray
    spacing: float
    machine: int | None = None


@dataclass
class ActivityZone:
    """The area between a person and the object they attend to (docs/architecture.md, "Metrics").

    Attributes:
        person: Index into :attr:`Layout.people`.
        box: Index into :attr:`Layout.boxes` of the attended object.
        polygon: (4, 2) quadrilateral spanning the person and the object's width plus a margin [m].
    """

    person: int
    box: int
    polygon: np.ndarray


@dataclass
class CorridorSpec:
    """A straight hallway section, for the stay-on-the-right metric.

    Attributes:
        start: (2,) one end of the centre line [m].
        end: (2,) the other end [m].
        width: Wall-to-wall width [m].
    """

    start: np.ndarray
    end: np.ndarray
    width: float

    @property
    def polygon(self) -> np.ndarray:
        """The corridor's floor area (4, 2) [m]."""
        d = self.end - self.start
        length = float(np.linalg.norm(d))
        center = 0.5 * (self.start + self.end)
        return box_corners(center, np.array([length, self.width]), float(np.arctan2(d[1], d[0])))


@dataclass
class Layout:
    """Everything static about one episode (see module docstring)."""

    bounds: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax [m]
    boxes: list[Box]
    regions: list[Region]
    people: list[PersonSpec]
    robot_start: np.ndarray  # (x, y, yaw)
    waypoints: np.ndarray  # (n, 2): the tour; the last one is the final goal
    task: str = "pass"
    groups: list[GroupSpec] = field(default_factory=list)
    queues: list[QueueSpec] = field(default_factory=list)
    activity_zones: list[ActivityZone] = field(default_factory=list)
    corridors: list[CorridorSpec] = field(default_factory=list)
    default_context: Context = Context.OTHER
    _region_edges: tuple[np.ndarray, np.ndarray] | None = field(default=None, init=False, repr=False, compare=False)
    _wall_segments: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    def obstacle_segments(self) -> np.ndarray:
        """Edges (S, 2, 2) of every colliding box's footprint [m]."""
        edges = [polygon_edges(b.footprint()) for b in self.boxes if b.collides]
        return np.concatenate(edges, axis=0) if edges else np.zeros((0, 2, 2))

    def wall_segments(self) -> np.ndarray:
        """Edges (S, 2, 2) of the walls' footprints only (for occlusion) [m]; computed once."""
        if self._wall_segments is None:
            edges = [polygon_edges(b.footprint()) for b in self.boxes if b.kind == "wall"]
            self._wall_segments = np.concatenate(edges, axis=0) if edges else np.zeros((0, 2, 2))
        return self._wall_segments

    def regions_containing(self, point: np.ndarray) -> np.ndarray:
        """Bool (R,): which regions contain ``point``; one even-odd test over every region's edges."""
        if self._region_edges is None:
            edges = [polygon_edges(r.polygon) for r in self.regions]
            owner = [np.full(len(e), i) for i, e in enumerate(edges)]
            e = np.concatenate(edges) if edges else np.zeros((0, 2, 2))
            (x0, y0), (x1, y1) = e[:, 0].T, e[:, 1].T
            with np.errstate(divide="ignore", invalid="ignore"):
                slope = (x1 - x0) / (y1 - y0)  # dx/dy per edge; inf/nan on horizontal edges, never crossed
            self._region_edges = (np.stack([x0, y0, y1, slope]),
                                  np.concatenate(owner) if owner else np.zeros(0, dtype=int))
        (x0, y0, y1, slope), owner = self._region_edges
        x, y = float(point[0]), float(point[1])
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(invalid="ignore"):
            hit = crosses & (x < x0 + (y - y0) * slope)
        return np.bincount(owner[hit], minlength=len(self.regions)) % 2 == 1

    def context_at(self, point: np.ndarray) -> Context:
        """Ground-truth context at a point: the last region containing it, else the default."""
        inside = np.flatnonzero(self.regions_containing(point))
        return self.regions[inside[-1]].context if len(inside) else self.default_context

    def visual_context_at(self, point: np.ndarray) -> Context:
        """Like :meth:`context_at` but ignoring group/queue regions (what a camera can tell)."""
        inside = self.regions_containing(point)
        for i in np.flatnonzero(inside)[::-1]:
            if self.regions[i].context not in (Context.O_FORMATION, Context.QUEUE):
                return self.regions[i].context
        return self.default_context
