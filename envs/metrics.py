"""Social-navigation metrics (DESIGN sections 5 and 11): pure functions and a per-episode accumulator.

Conventions: world frame, metres, seconds, radians. Every proxemic quantity (``min_person_distance``,
the intimate zone of 0.45 m and the personal zone of 1.2 m) is measured between BODY SURFACES, i.e.
centre distance minus the robot's and the person's radius, so a value can be negative when the discs
overlap. Zone, O-space and corridor tests use the robot's CENTRE point.

:class:`EpisodeMetrics` is fed one :class:`~usan_gym.envs.state.WorldState` per control step:
``reset(state)`` with the start state, ``update(state)`` after every step (it returns the per-step
flags the rewards use), ``running()`` at any time and ``finalize(outcome, state)`` once at the end.
A metric that does not apply to the layout is absent from the returned dictionaries (never 0 or NaN),
and every value present is a finite Python float.
"""

from __future__ import annotations

import math

import numpy as np

from usan_gym.envs.layout import CorridorSpec, GroupSpec, Layout
from usan_gym.envs.state import WorldState
from usan_gym.geometry import points_in_polygon, segments_intersect, wrap_angle
from usan_gym.types import OUTCOMES

#: Hall's intimate distance between body surfaces [m].
INTIMATE_DISTANCE: float = 0.45
#: Hall's personal distance between body surfaces [m].
PERSONAL_DISTANCE: float = 1.2

#: The canonical episode-metric names of DESIGN section 11 (a stable interface).
CANONICAL_METRICS: tuple[str, ...] = (
    "success",
    "collision_human",
    "collision_obstacle",
    "timeout",
    "time_to_goal",
    "path_length",
    "spl",
    "min_person_distance",
    "min_obstacle_clearance",
    "intimate_space_time",
    "personal_space_time",
    "activity_zone_time",
    "right_side_ratio",
    "o_space_intrusion_time",
    "join_slot_error",
    "join_heading_error",
    "queue_cut",
    "queue_join_error",
    "mean_abs_jerk",
    "stalled_time",
)

#: Further episode metrics of DESIGN section 5 that :meth:`EpisodeMetrics.finalize` also reports.
SUPPLEMENTARY_METRICS: tuple[str, ...] = (
    "intimate_space_fraction",
    "personal_space_fraction",
    "mean_abs_acceleration",
    "max_abs_acceleration",
)

#: Keys of the per-step dictionary returned by :meth:`EpisodeMetrics.update` (each 0.0 or 1.0).
STEP_FLAGS: tuple[str, ...] = ("intimate", "personal", "activity_zone", "o_space", "queue_cut", "left_side")


# ---------------------------------------------------------------------------------------------------
# Pure functions
# ---------------------------------------------------------------------------------------------------


def surface_distances(
    robot_xy: np.ndarray,
    people_xy: np.ndarray,
    active: np.ndarray,
    robot_radius: float,
    person_radius: float,
) -> np.ndarray:
    """Distance between the robot's and each person's body surface.

    ``d_i = |r - p_i| - robot_radius - person_radius`` [m]; negative when the discs overlap;
    ``+inf`` for inactive people. This body-surface distance is what every proxemic metric uses.

    Args:
        robot_xy: (2,) robot centre [m].
        people_xy: (P, 2) person centres [m].
        active: (P,) bool, False for people who left the scene.
        robot_radius: Robot footprint radius [m].
        person_radius: Person body radius [m].

    Returns:
        (P,) float64 distances [m].

    """
    d = np.asarray(people_xy, dtype=np.float64).reshape(-1, 2) - np.asarray(robot_xy, dtype=np.float64)[:2]
    dist = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) - (robot_radius + person_radius)
    return np.where(np.asarray(active, dtype=bool), dist, np.inf)


def in_any_polygon(point: np.ndarray, polygons: list[np.ndarray]) -> bool:
    """Whether ``point`` (2,) lies inside at least one of ``polygons`` (each (n, 2) [m]), even-odd rule.

    Used for activity zones (robot centre point). An empty list gives False.
    """
    p = np.asarray(point, dtype=np.float64)[:2]
    return any(bool(points_in_polygon(p, poly)) for poly in polygons)


def _travel_axis(corridor: CorridorSpec, travel_direction: np.ndarray) -> np.ndarray:
    """Return the unit axis u signed along the travel direction d: ``t = sign(u . d) u``, sign(0) = +1."""
    u = np.asarray(corridor.end, dtype=np.float64) - np.asarray(corridor.start, dtype=np.float64)
    u = u / max(float(np.hypot(u[0], u[1])), 1e-12)
    d = np.asarray(travel_direction, dtype=np.float64)
    return -u if float(u @ d[:2]) < 0.0 else u


def lateral_offset(point: np.ndarray, corridor: CorridorSpec, travel_direction: np.ndarray) -> float:
    """Signed offset [m] of ``point`` from the corridor's centre line, positive = LEFT of travel.

    With ``u`` the unit axis ``start -> end`` and ``t = sign(u . travel_direction) u`` (the axis
    oriented along the travel direction; a perpendicular or zero direction keeps ``u``), the offset is
    the 2D cross product ``t x (point - start) = t_x (y - s_y) - t_y (x - s_x)``. The point is right of
    the centre line (``right_of_centre``) when the offset is negative.

    Args:
        point: (2,) point [m], e.g. the robot centre.
        corridor: The corridor whose centre line is ``start -> end``.
        travel_direction: (2,) any vector along which the robot travels (need not be unit).

    Returns:
        The signed lateral offset [m].

    """
    t = _travel_axis(corridor, travel_direction)
    rel = np.asarray(point, dtype=np.float64)[:2] - np.asarray(corridor.start, dtype=np.float64)
    return float(t[0] * rel[1] - t[1] * rel[0])


def inside_o_space(point: np.ndarray, group: GroupSpec) -> bool:
    """Whether ``point`` (2,) is inside the group's O-space: ``|point - center| < o_space_radius`` [m]."""
    d = np.asarray(point, dtype=np.float64)[:2] - np.asarray(group.center, dtype=np.float64)[:2]
    return bool(math.hypot(float(d[0]), float(d[1])) < group.o_space_radius)


def crosses_queue_line(p_prev: np.ndarray, p_now: np.ndarray, member_positions_in_order: np.ndarray) -> bool:
    """Whether the step segment ``p_prev -> p_now`` crosses the queue line.

    The queue line is the polyline through consecutive members ``q_0 q_1, q_1 q_2, ...`` (head first);
    a crossing is a segment intersection (touching counts) with any of these ``n - 1`` pieces, tested
    for all pieces at once. Fewer than two members form no line (False).

    Args:
        p_prev: (2,) robot position before the step [m].
        p_now: (2,) robot position after the step [m].
        member_positions_in_order: (n, 2) queue members' positions, head first [m].

    """
    q = np.asarray(member_positions_in_order, dtype=np.float64).reshape(-1, 2)
    if len(q) < 2:
        return False
    p0 = np.asarray(p_prev, dtype=np.float64)[:2]
    p1 = np.asarray(p_now, dtype=np.float64)[:2]
    return bool(np.any(segments_intersect(p0[None], p1[None], q[:-1], q[1:])))


def queue_tail_goal(
    member_positions_in_order: np.ndarray,
    axis: np.ndarray,
    spacing: float,
    service_point: np.ndarray | None = None,
) -> np.ndarray:
    """Where a newcomer should stand: one spacing behind the last member, ``q_last + spacing * axis`` [m].

    Args:
        member_positions_in_order: (n, 2) current members' positions, head first [m].
        axis: (2,) unit vector from the head towards the tail.
        spacing: Distance between consecutive members [m].
        service_point: (2,) where the head stands; returned when the queue is empty.

    Returns:
        (2,) the tail goal [m].

    Raises:
        ValueError: If the queue is empty and no service point is given.

    """
    q = np.asarray(member_positions_in_order, dtype=np.float64).reshape(-1, 2)
    if len(q) == 0:
        if service_point is None:
            raise ValueError("queue_tail_goal: empty queue and no service_point")
        return np.asarray(service_point, dtype=np.float64)[:2].copy()
    return q[-1] + spacing * np.asarray(axis, dtype=np.float64)[:2]


def accelerations(speeds: np.ndarray, dt: float) -> np.ndarray:
    """Forward accelerations by forward differences, ``a_k = (v_{k+1} - v_k) / dt`` [m/s^2].

    Args:
        speeds: (N,) forward speeds [m/s] sampled every ``dt`` [s].
        dt: Sample period [s].

    Returns:
        (max(N - 1, 0),) accelerations [m/s^2].

    """
    return np.diff(np.asarray(speeds, dtype=np.float64)) / dt


def jerks(speeds: np.ndarray, dt: float) -> np.ndarray:
    """Forward jerks, ``j_k = (a_{k+1} - a_k) / dt = (v_{k+2} - 2 v_{k+1} + v_k) / dt^2`` [m/s^3].

    Args:
        speeds: (N,) forward speeds [m/s] sampled every ``dt`` [s].
        dt: Sample period [s].

    Returns:
        (max(N - 2, 0),) jerks [m/s^3].

    """
    return np.diff(np.asarray(speeds, dtype=np.float64), n=2) / (dt * dt)


def reference_path_length(start_xy: np.ndarray, waypoints: np.ndarray) -> float:
    """Straight-line length ``|w_0 - s| + sum_k |w_{k+1} - w_k|`` [m] of the tour from the start.

    A lower bound of any feasible path through the waypoints (the SPL reference ``L_ref``).
    """
    start = np.asarray(start_xy, dtype=np.float64)[:2]
    pts = np.vstack([start, np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)])
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


class _PolygonSet:
    """Several polygons flattened to one edge list, for a one-shot vectorized even-odd test of a point."""

    def __init__(self, polygons: list[np.ndarray]) -> None:
        polys = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in polygons]
        self.count = len(polys)
        if not polys:
            polys = [np.zeros((0, 2))]
        a = np.concatenate(polys, axis=0)
        b = np.concatenate([np.roll(p, -1, axis=0) for p in polys], axis=0)
        self.owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(polys)]).astype(np.intp)
        self.x0, self.y0, self.y1 = a[:, 0], a[:, 1], b[:, 1]
        dy = b[:, 1] - a[:, 1]
        safe = np.where(dy == 0.0, 1.0, dy)
        self.inv_slope = np.where(dy == 0.0, 0.0, (b[:, 0] - a[:, 0]) / safe)

    def contains(self, x: float, y: float) -> np.ndarray:
        """(count,) bool: which polygons contain (x, y) (even-odd rule, same as ``points_in_polygon``)."""
        crosses = (self.y0 > y) != (self.y1 > y)
        hit = crosses & (x < self.x0 + (y - self.y0) * self.inv_slope)
        return np.bincount(self.owner[hit], minlength=self.count) % 2 == 1


# ---------------------------------------------------------------------------------------------------
# Episode accumulator
# ---------------------------------------------------------------------------------------------------


class EpisodeMetrics:
    """Accumulates the metrics of one episode from a sequence of world states.

    Time advances by ``dt`` per :meth:`update` call; a time metric adds ``dt`` whenever its condition
    holds in the state passed to that call. Minima (person distance, obstacle clearance) also include
    the reset state. Definitions (units in brackets):

    - ``path_length`` [m] = sum of |x_k - x_{k-1}| of the robot centre.
    - ``spl`` = success * L_ref / max(path_length, L_ref), L_ref = straight line from the robot's reset
      position through every ``layout.waypoints`` (a lower bound; spl = success when L_ref = 0).
    - ``min_person_distance`` [m] = min over states and active people of the body-surface distance.
    - ``min_obstacle_clearance`` [m] = min over states of (distance from the robot centre to the nearest
      ``layout.obstacle_segments()``) - robot_radius.
    - ``intimate_space_time`` / ``personal_space_time`` [s]: time with the min body-surface distance
      < 0.45 m / < 1.2 m (personal includes intimate); ``*_fraction`` = that time / elapsed time.
    - ``activity_zone_time`` [s]: time with the robot centre inside the zone of a person still active.
    - ``right_side_ratio``: right-of-centre time / passing-phase time (see :meth:`_corridor_step`);
      without any passing-phase step, right-of-centre time / time inside corridors.
    - ``o_space_intrusion_time`` [s]: time with the robot centre inside some group's O-space.
    - ``queue_cut``: 1 if some step segment crossed a queue line between consecutive members.
    - ``join_slot_error`` [m] = |x_T - g_xy|, ``join_heading_error`` [rad] = |wrap(yaw_T - g_yaw)| with
      g = groups[0].social_goal; ``queue_join_error`` [m] = |x_T - tail goal of queues[0]|.
    - ``mean_abs_acceleration``, ``max_abs_acceleration`` [m/s^2], ``mean_abs_jerk`` [m/s^3]: of the
      forward speed series (reset state first) by finite differences (:func:`accelerations`,
      :func:`jerks`); 0 while too few samples.
    - ``stalled_time`` [s]: time with |v| < stop_speed.
    """

    def __init__(
        self,
        layout: Layout,
        robot_radius: float,
        person_radius: float,
        dt: float,
        stop_speed: float = 0.05,
        passing_range: float = 6.0,
    ) -> None:
        """Precompute everything static about the layout.

        Args:
            layout: The episode's static world.
            robot_radius: Robot footprint radius [m].
            person_radius: Person body radius [m].
            dt: Control period [s], added to the clock per :meth:`update`.
            stop_speed: Below this |v| [m/s] the robot counts as stalled.
            passing_range: How far ahead along the corridor [m] a person makes a passing phase.

        """
        if not dt > 0:
            raise ValueError(f"EpisodeMetrics: dt must be positive, got {dt}")
        self.layout = layout
        self.robot_radius = float(robot_radius)
        self.person_radius = float(person_radius)
        self.dt = float(dt)
        self.stop_speed = float(stop_speed)
        self.passing_range = float(passing_range)
        self._has_people = len(layout.people) > 0
        self._sum_radius = self.robot_radius + self.person_radius
        self._init_obstacles(layout)
        self._init_zones(layout)
        self._init_groups(layout)
        self._queue_members = [np.asarray(q.members, dtype=np.intp) for q in layout.queues]
        self._init_corridors(layout)
        self._waypoints = np.asarray(layout.waypoints, dtype=np.float64).reshape(-1, 2)
        self._started = False

    # --- static precomputation -----------------------------------------------------------------

    def _init_obstacles(self, layout: Layout) -> None:
        seg = layout.obstacle_segments()
        self._seg_a = seg[:, 0].copy()
        self._seg_ab = seg[:, 1] - seg[:, 0]
        self._seg_inv_den = 1.0 / np.maximum(np.einsum("sd,sd->s", self._seg_ab, self._seg_ab), 1e-12)

    def _init_zones(self, layout: Layout) -> None:
        polygons = [np.asarray(z.polygon, dtype=np.float64).reshape(-1, 2) for z in layout.activity_zones]
        self._zones = _PolygonSet(polygons)
        self._zone_person = np.array([z.person for z in layout.activity_zones], dtype=np.intp)
        allz = np.concatenate(polygons) if polygons else np.zeros((1, 2))
        self._zone_bbox = (*allz.min(axis=0).tolist(), *allz.max(axis=0).tolist())

    def _init_groups(self, layout: Layout) -> None:
        self._groups = [
            (float(g.center[0]), float(g.center[1]), float(g.o_space_radius) ** 2) for g in layout.groups
        ]

    def _init_corridors(self, layout: Layout) -> None:
        """Per corridor: start, unit axis u, length L, half width, and the frame map to (along, lateral)."""
        self._corridors = []
        for c in layout.corridors:
            start = np.asarray(c.start, dtype=np.float64)[:2]
            d = np.asarray(c.end, dtype=np.float64)[:2] - start
            length = float(np.hypot(d[0], d[1]))
            ux, uy = (d / max(length, 1e-12)).tolist()
            # [along, lateral] = (p - s) @ frame, along = (p - s) . u, lateral = u x (p - s).
            frame = np.array([[ux, -uy], [uy, ux]])
            origin = start @ frame
            mid = np.array([0.5 * length, 0.0])
            half = np.array([0.5 * length, 0.5 * float(c.width)])
            self._corridors.append((float(start[0]), float(start[1]), ux, uy, length, 0.5 * float(c.width),
                                    frame, origin + mid, half))

    # --- per-step pieces -----------------------------------------------------------------------

    def _obstacle_clearance(self, xy: np.ndarray) -> float:
        """Robot centre to the nearest obstacle segment minus the robot radius [m] (+inf without segments).

        Per segment a + t (b - a): ``t = clip((x - a) . (b - a) / |b - a|^2, 0, 1)``, distance
        ``|x - a - t (b - a)|``.
        """
        if len(self._seg_a) == 0:
            return math.inf
        ap = xy - self._seg_a
        t = np.einsum("sd,sd->s", ap, self._seg_ab) * self._seg_inv_den
        np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
        d = ap - t[:, None] * self._seg_ab
        return math.sqrt(float(np.einsum("sd,sd->s", d, d).min())) - self.robot_radius

    def _min_surface_distance(self, state: WorldState, xy: np.ndarray) -> float:
        """Min body-surface distance to an active person [m] (+inf when nobody is active)."""
        if not self._has_people:
            return math.inf
        d = state.people_positions - xy
        d2 = float(np.einsum("pd,pd->p", d, d).min(where=state.people_active, initial=math.inf))
        return math.sqrt(d2) - self._sum_radius

    def _in_activity_zone(self, state: WorldState, x: float, y: float) -> bool:
        """Robot centre inside the activity zone of a person who is still active."""
        if self._zones.count == 0:
            return False
        xmin, ymin, xmax, ymax = self._zone_bbox
        if x < xmin or x > xmax or y < ymin or y > ymax:
            return False
        inside = self._zones.contains(x, y)
        return bool((inside & state.people_active[self._zone_person]).any())

    def _in_o_space(self, x: float, y: float) -> bool:
        """Robot centre inside some group's O-space: ``(x - c_x)^2 + (y - c_y)^2 < r_o^2``."""
        return any((x - cx) ** 2 + (y - cy) ** 2 < r2 for cx, cy, r2 in self._groups)

    def _current_queues(
        self, state: WorldState, queue_positions: list[np.ndarray] | None
    ) -> list[np.ndarray]:
        """Per queue, the (n_q, 2) positions of its current members, head first."""
        if queue_positions is not None:
            return [np.asarray(q, dtype=np.float64).reshape(-1, 2) for q in queue_positions]
        out = []
        for members in self._queue_members:
            idx = members[state.people_active[members]]
            out.append(state.people_positions[idx])
        return out

    @staticmethod
    def _step_crosses(p0: np.ndarray, p1: np.ndarray, q: np.ndarray) -> bool:
        """:func:`crosses_queue_line` with a cheap exit: no member pair straddles the step's line.

        ``s_i = (p1 - p0) x (q_i - p0)``; a pair can only intersect when ``s_i s_{i+1} <= 0`` (a necessary
        condition of :func:`usan_gym.geometry.segments_intersect`), so the full test runs only then.
        """
        if len(q) < 2:
            return False
        dx, dy = float(p1[0] - p0[0]), float(p1[1] - p0[1])
        side = dx * (q[:, 1] - float(p0[1])) - dy * (q[:, 0] - float(p0[0]))
        if not (side[:-1] * side[1:] <= 0.0).any():
            return False
        return crosses_queue_line(p0, p1, q)

    def _corridor_step(self, state: WorldState, x: float, y: float) -> tuple[bool, bool, bool]:
        """Corridor state of this step: (inside a corridor, in a passing phase, right of the centre line).

        The robot is in corridor c (the first whose rectangle contains its centre) when
        ``0 <= (x - s_c) . u_c <= L_c`` and ``|u_c x (x - s_c)| <= W_c / 2``. Travel direction
        ``t = sign(u_c . (cos yaw, sin yaw)) u_c``. A person i is ahead by ``a_i = t . (p_i - x)``; the
        passing phase holds when some active person inside corridor c has ``0 < a_i <= passing_range``
        and has not been passed yet; person i counts as passed (for corridor c, for the rest of the
        episode) once it is active, inside c with the robot, and ``a_i <= 0``. Right of centre: the
        lateral offset ``t x (x - s_c) < 0`` (see :func:`lateral_offset`).
        """
        found = None
        for c, (sx, sy, ux, uy, length, hw, *_) in enumerate(self._corridors):
            rx, ry = x - sx, y - sy
            along = rx * ux + ry * uy
            lat = ux * ry - uy * rx
            if 0.0 <= along <= length and abs(lat) <= hw:
                found = c
                break
        if found is None:
            return False, False, False
        c = found
        _, _, ux, uy, length, _, frame, center, half = self._corridors[c]
        yaw = float(state.robot_pose[2])
        sign = -1.0 if ux * math.cos(yaw) + uy * math.sin(yaw) < 0.0 else 1.0
        right = sign * lat < 0.0
        if not self._has_people:
            return True, False, right
        local = state.people_positions @ frame  # (P, 2): along + u.s, lateral + u x s
        there = (np.abs(local - center) <= half).all(axis=1) & state.people_active
        ahead = sign * (local[:, 0] - (along + center[0] - 0.5 * length))
        passed = self._passed[c]
        passed |= there & (ahead <= 0.0)
        passing = bool((there & ~passed & (ahead <= self.passing_range)).any())
        return True, passing, right

    # --- public API ----------------------------------------------------------------------------

    def reset(self, state: WorldState) -> None:
        """Start a new episode at ``state`` (clears every accumulator)."""
        xy = np.asarray(state.robot_pose[:2], dtype=np.float64).copy()
        self._started = True
        self._start_xy = xy
        self._prev_xy = xy
        self._last_state = state
        self._last_queues: list[np.ndarray] | None = None
        self._l_ref = reference_path_length(xy, self._waypoints)
        self._steps = 0
        self._path = 0.0
        self._min_person = self._min_surface_distance(state, xy)
        self._min_obstacle = self._obstacle_clearance(xy)
        self._intimate_steps = 0
        self._personal_steps = 0
        self._zone_steps = 0
        self._o_space_steps = 0
        self._queue_cut = False
        self._corridor_steps = 0
        self._corridor_right_steps = 0
        self._passing_steps = 0
        self._passing_right_steps = 0
        self._passed = np.zeros((len(self._corridors), len(self.layout.people)), dtype=bool)
        self._prev_v = float(state.robot_velocity[0])
        self._prev_a: float | None = None
        self._sum_abs_a = 0.0
        self._max_abs_a = 0.0
        self._n_a = 0
        self._sum_abs_j = 0.0
        self._n_j = 0
        self._stalled_steps = 0

    def update(self, state: WorldState, queue_positions: list[np.ndarray] | None = None) -> dict[str, float]:
        """Advance one control step to ``state`` and return this step's flags for the rewards.

        Args:
            state: The world after the step.
            queue_positions: ``queue_positions[q]`` = (n_q, 2) current positions of queue q's remaining
                members, head first; None derives them from ``layout.queues[q].members`` restricted to
                ``state.people_active``.

        Returns:
            Floats 0.0 / 1.0 keyed by :data:`STEP_FLAGS`: ``intimate`` / ``personal`` (min body-surface
            distance < 0.45 / 1.2 m), ``activity_zone``, ``o_space`` (robot centre inside), ``queue_cut``
            (this step's segment crossed a queue line), ``left_side`` (not right of the centre line
            during a hallway passing phase).

        """
        if not self._started:
            raise RuntimeError("EpisodeMetrics.update called before reset")
        xy = np.asarray(state.robot_pose[:2], dtype=np.float64)
        x, y = float(xy[0]), float(xy[1])
        px, py = float(self._prev_xy[0]), float(self._prev_xy[1])
        self._steps += 1
        self._path += math.hypot(x - px, y - py)

        d_person = self._min_surface_distance(state, xy)
        self._min_person = min(self._min_person, d_person)
        self._min_obstacle = min(self._min_obstacle, self._obstacle_clearance(xy))
        intimate = d_person < INTIMATE_DISTANCE
        personal = d_person < PERSONAL_DISTANCE
        self._intimate_steps += intimate
        self._personal_steps += personal

        zone = self._in_activity_zone(state, x, y)
        self._zone_steps += zone
        o_space = self._in_o_space(x, y)
        self._o_space_steps += o_space

        cut = False
        if self._queue_members:
            queues = self._current_queues(state, queue_positions)
            self._last_queues = queues
            cut = any(self._step_crosses(self._prev_xy, xy, q) for q in queues)
            self._queue_cut |= cut

        left = False
        if self._corridors:
            in_cor, passing, right = self._corridor_step(state, x, y)
            self._corridor_steps += in_cor
            self._corridor_right_steps += in_cor and right
            self._passing_steps += passing
            self._passing_right_steps += passing and right
            left = passing and not right

        self._update_speed(float(state.robot_velocity[0]))
        self._prev_xy = xy.copy()
        self._last_state = state
        return {
            "intimate": float(intimate),
            "personal": float(personal),
            "activity_zone": float(zone),
            "o_space": float(o_space),
            "queue_cut": float(cut),
            "left_side": float(left),
        }

    def _update_speed(self, v: float) -> None:
        """Online version of :func:`accelerations` / :func:`jerks` plus the stalled clock."""
        a = (v - self._prev_v) / self.dt
        self._sum_abs_a += abs(a)
        self._max_abs_a = max(self._max_abs_a, abs(a))
        self._n_a += 1
        if self._prev_a is not None:
            self._sum_abs_j += abs(a - self._prev_a) / self.dt
            self._n_j += 1
        self._prev_a = a
        self._prev_v = v
        self._stalled_steps += abs(v) < self.stop_speed

    def _right_side_ratio(self) -> float | None:
        if self._passing_steps > 0:
            return self._passing_right_steps / self._passing_steps
        if self._corridor_steps > 0:
            return self._corridor_right_steps / self._corridor_steps
        return None

    def _join_errors(self, state: WorldState, queues: list[np.ndarray] | None) -> dict[str, float]:
        """Final-position errors of the join tasks (empty for a pass task)."""
        out: dict[str, float] = {}
        xy = np.asarray(state.robot_pose[:2], dtype=np.float64)
        if self.layout.task == "join_group" and self.layout.groups:
            goal = np.asarray(self.layout.groups[0].social_goal, dtype=np.float64)
            out["join_slot_error"] = float(np.hypot(*(xy - goal[:2])))
            out["join_heading_error"] = float(abs(wrap_angle(float(state.robot_pose[2]) - float(goal[2]))))
        if self.layout.task == "join_queue" and self.layout.queues:
            q = self.layout.queues[0]
            members = queues[0] if queues is not None else self._current_queues(state, None)[0]
            tail = queue_tail_goal(members, q.axis, q.spacing, service_point=q.service_point)
            out["queue_join_error"] = float(np.hypot(*(xy - tail)))
        return out

    def running(self) -> dict[str, float]:
        """Metrics so far, with the final names (outcome flags, ``time_to_goal`` and ``spl`` excluded).

        Times are step counts times ``dt`` [s]; join errors are those of the last state seen. Every
        value is a finite float.
        """
        if not self._started:
            raise RuntimeError("EpisodeMetrics.running called before reset")
        dt, n = self.dt, self._steps
        out: dict[str, float] = {"path_length": float(self._path)}
        if self._has_people and math.isfinite(self._min_person):
            out["min_person_distance"] = float(self._min_person)
        if math.isfinite(self._min_obstacle):
            out["min_obstacle_clearance"] = float(self._min_obstacle)
        out["intimate_space_time"] = self._intimate_steps * dt
        out["personal_space_time"] = self._personal_steps * dt
        out["intimate_space_fraction"] = self._intimate_steps / n if n else 0.0
        out["personal_space_fraction"] = self._personal_steps / n if n else 0.0
        if self.layout.activity_zones:
            out["activity_zone_time"] = self._zone_steps * dt
        ratio = self._right_side_ratio() if self.layout.corridors else None
        if ratio is not None:
            out["right_side_ratio"] = float(ratio)
        if self.layout.groups:
            out["o_space_intrusion_time"] = self._o_space_steps * dt
        if self.layout.queues:
            out["queue_cut"] = float(self._queue_cut)
        out.update(self._join_errors(self._last_state, self._last_queues))
        out["mean_abs_acceleration"] = float(self._sum_abs_a / self._n_a) if self._n_a else 0.0
        out["max_abs_acceleration"] = float(self._max_abs_a)
        out["mean_abs_jerk"] = float(self._sum_abs_j / self._n_j) if self._n_j else 0.0
        out["stalled_time"] = self._stalled_steps * dt
        return out

    def finalize(
        self, outcome: str, final_state: WorldState, queue_positions: list[np.ndarray] | None = None
    ) -> dict[str, float]:
        """Return the episode's metrics (names from :data:`CANONICAL_METRICS`, :data:`SUPPLEMENTARY_METRICS`).

        ``final_state`` is the last state (normally already passed to :meth:`update`); it fixes the
        join errors. ``time_to_goal`` [s] = elapsed time, only on success. Does not change the
        accumulator.

        Args:
            outcome: One of ``success``, ``collision_human``, ``collision_obstacle``, ``timeout``.
            final_state: The world at the end of the episode.
            queue_positions: Current queue members' positions (as in :meth:`update`); None reuses the
                last ones given to :meth:`update`, or derives them from ``final_state``.

        Returns:
            Metric name -> finite float; metrics that do not apply are absent.

        """
        if outcome not in OUTCOMES:
            raise ValueError(f"EpisodeMetrics.finalize: unknown outcome {outcome!r}, expected {OUTCOMES}")
        out = {name: float(outcome == name) for name in OUTCOMES}
        out.update(self.running())
        queues = queue_positions if queue_positions is not None else self._last_queues
        for key in ("join_slot_error", "join_heading_error", "queue_join_error"):
            out.pop(key, None)
        out.update(self._join_errors(final_state, None if queues is None else list(queues)))
        success = out["success"]
        if success:
            out["time_to_goal"] = self._steps * self.dt
        l_ref = self._l_ref
        out["spl"] = float(success * l_ref / max(self._path, l_ref)) if l_ref > 0 else float(success)
        return out
