"""Kinematic people: positions computed in numpy each control step (DESIGN section 4, "People").

The PyBullet world reads :attr:`Crowd.positions`, :attr:`Crowd.headings` and :attr:`Crowd.active`
after every :meth:`Crowd.step` and pushes the poses; this module knows nothing about PyBullet.

Behaviours (:data:`usan_gym.envs.layout.BEHAVIOURS`):

* ``social_force`` walkers follow the Helbing & Molnar social force model, vectorized over walkers,
  other people, obstacle boxes and the robot (:func:`driving_acceleration`, :func:`pair_repulsion`,
  :func:`obstacle_repulsion`). They visit their waypoints in turn and stand at the last one.
* ``spectator`` / ``machine_user`` stand facing the attended box, ``o_formation`` members stand facing
  the group centre, ``static`` people keep their heading. Standing people sway:
  ``position = anchor + N(0, sway_std)`` drawn afresh every step (the sway does not accumulate), with
  a reported velocity of zero.
* ``queue`` members wait at slots ``service_point + k * spacing * axis`` (k = 0 is the head). The head
  is served for a sampled service time, then leaves as a social-force walker (sideways, then towards
  the nearest bounds edge) and is deactivated; the others move up one slot at
  :data:`QUEUE_WALK_SPEED`, keeping their order, facing the service point.

Inactive people neither move nor repel. Internally the force computations hold 2D vectors as complex
numbers ``x + i y`` (a rotation is a product, a dot product ``a . b = Re(a conj(b))``), which halves
the number of numpy calls; the public arrays are ordinary (P, 2) floats sharing that memory.
Coordinates are world-frame metres, angles radians, times seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usan_gym.envs.layout import Layout, PersonSpec
from usan_gym.scenario import PeopleConfig, SocialForceConfig

#: The robot's body radius as seen by the walkers [m] (Pioneer 3-DX footprint).
ROBOT_RADIUS: float = 0.26
#: Look-ahead of the relative step in the elliptical repulsion (Johansson & Helbing's dt) [s].
LOOKAHEAD: float = 2.0
#: Weight of the sidestep (tangential) part of the repulsion from bodies ahead (see :func:`pair_repulsion`).
SIDESTEP: float = 1.0
#: A walker passes a body ahead on the right unless it is already this far to its left [m].
KEEP_RIGHT_TIE: float = 0.1
#: A walker advances to its next waypoint within this distance [m].
WAYPOINT_RADIUS: float = 0.3
#: Speed at which queue members walk up to their new slot [m/s].
QUEUE_WALK_SPEED: float = 0.6
#: A leaving queue head first walks this far perpendicular to the queue axis [m].
LEAVE_SIDESTEP: float = 2.5
#: A leaving queue head's final point stays this far inside the layout bounds [m].
LEAVE_MARGIN: float = 0.5
#: A leaving queue head is deactivated after this long at the latest [s].
LEAVE_TIMEOUT: float = 20.0
#: Headings of walkers follow the velocity above this speed [m/s].
HEADING_MIN_SPEED: float = 0.05
#: Queue members closer than this to their slot stand there (they sway, velocity 0) [m].
SLOT_TOLERANCE: float = 1e-3

#: Motion modes of a person (walking modes last, so ``mode >= MODE_WALK`` selects social-force walkers).
MODE_STAND, MODE_QUEUE, MODE_WALK, MODE_LEAVE = 0, 1, 2, 3


def as_complex(xy: np.ndarray) -> np.ndarray:
    """View a C-contiguous float64 (N, 2) array as complex (N,) ``x + i y`` (shared memory, no copy)."""
    return xy.view(np.complex128).reshape(xy.shape[:-1])


# ------------------------------------------------------------------------------------------- forces


class ObstacleField:
    """The colliding boxes of a layout as oriented rectangles, for vectorized closest-point queries.

    The closest point of a rectangle's boundary is the closest point over its four footprint edges
    (:meth:`Layout.obstacle_segments`); working in each box's own frame gets it, and the inside/outside
    sign, without a loop over edges. Each box acts through its own closest point, so a person between
    two walls feels both.
    """

    def __init__(self, layout: Layout) -> None:
        """Collect centres, half extents and orientations of every colliding box.

        Args:
            layout: The episode's layout; boxes with ``collides`` False (floors) are left out.
        """
        boxes = [b for b in layout.boxes if b.collides]
        self.count: int = len(boxes)
        self.center: np.ndarray = np.array([complex(*b.center[:2]) for b in boxes], dtype=np.complex128)
        self.half_x: np.ndarray = np.array([0.5 * b.size[0] for b in boxes], dtype=np.float64)
        self.half_y: np.ndarray = np.array([0.5 * b.size[1] for b in boxes], dtype=np.float64)
        self.rot: np.ndarray = np.exp(1j * np.array([b.yaw for b in boxes], dtype=np.float64))

    def geometry(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Outward normals and signed distances from every box to every point.

        In box b's frame (``l = (z - c_b) conj(e^{i yaw_b})``, half extents h) the signed distance is the
        box SDF ``d = |max(q, 0)| + min(max(q_x, q_y), 0)`` with ``q = |l| - h`` per axis; the normal is
        ``sign(l) max(q, 0) / |max(q, 0)|`` outside and ``sign(l)`` along the axis of least penetration
        inside, rotated back by ``e^{i yaw_b}``.

        Args:
            z: (N,) complex query points [m].

        Returns:
            normals (N, B) complex: unit vectors from the box towards the point (out of the box).
            distances (N, B): signed distance from the box boundary [m], negative inside.
        """
        local = (z[:, None] - self.center[None, :]) * self.rot.conj()[None, :]
        lx, ly = local.real, local.imag
        qx, qy = np.abs(lx) - self.half_x, np.abs(ly) - self.half_y
        ox, oy = np.maximum(qx, 0.0), np.maximum(qy, 0.0)
        out = np.hypot(ox, oy)
        outside = out > 0.0
        inv = 1.0 / np.maximum(out, 1e-12)
        gx = np.where(outside, ox * inv, qx >= qy) * np.sign(lx)
        gy = np.where(outside, oy * inv, qy > qx) * np.sign(ly)
        normals = (gx + 1j * gy) * self.rot[None, :]
        return normals, out + np.minimum(np.maximum(qx, qy), 0.0)


def driving_acceleration(
    z: np.ndarray, v: np.ndarray, goals: np.ndarray, speeds: np.ndarray, tau: float
) -> tuple[np.ndarray, np.ndarray]:
    """Relaxation towards the desired velocity: ``a = (v0 e - v) / tau``, ``e = (g - x) / |g - x|``.

    Args:
        z: (W,) complex walker positions x [m].
        v: (W,) complex velocities [m/s].
        goals: (W,) complex current waypoints g [m].
        speeds: (W,) preferred speeds v0 [m/s].
        tau: Relaxation time [s].

    Returns:
        acceleration (W,) complex [m/s^2] and the desired directions e (W,) complex (zero at the goal).
    """
    to_goal = goals - z
    e = to_goal / np.maximum(np.abs(to_goal), 1e-9)
    return (speeds * e - v) / tau, e


def pair_repulsion(
    z: np.ndarray,
    v: np.ndarray,
    e: np.ndarray,
    sources: np.ndarray,
    source_velocities: np.ndarray,
    mask: np.ndarray,
    strength: np.ndarray,
    fall_off: np.ndarray,
    contact: np.ndarray,
    anisotropy: float,
) -> np.ndarray:
    """Anisotropic, anticipating exponential repulsion of walkers from bodies (people and the robot).

    For walker i and source j, with ``r = x_i - x_j``, ``d = |r|`` and the relative step
    ``y = (v_j - v_i) dt_la`` (dt_la = :data:`LOOKAHEAD`), Johansson & Helbing's elliptical semi-minor
    axis is ``b = sqrt((d + |r - y|)^2 - |y|^2) / 2`` (``b = d`` when nobody moves). The effective
    distance is ``d_e = min(d, b)`` (never weaker than the circular model) with the normal ``n = r / d``
    if ``d <= b``, else the ellipse normal ``r/d + (r - y)/|r - y|`` normalized. Then

    ``f_ij = A_j exp((c_j - d_e) / B_j) w_ij [n + kappa max(cos phi, 0)^2 sigma_ij t_i]``,

    ``w_ij = lambda + (1 - lambda)(1 + cos phi)/2`` (Helbing's anisotropy), ``cos phi = -n . e_i``, c_j the
    contact distance (sum of radii), ``t_i = (e_y, -e_x)`` the walker's right-hand side and
    kappa = :data:`SIDESTEP`. The sidestep acts only on bodies ahead; its side
    ``sigma_ij = sign(tie - l_ij)``, with ``l_ij = e_i x r = Im(conj(e_i) r)`` the walker's offset to the
    left of the source and tie = :data:`KEEP_RIGHT_TIE`, keeps the side the walker is already on and
    passes nearly head-on bodies on the right. It breaks the symmetry a purely radial force gets stuck
    in (two people head-on, a robot straight ahead); the elliptical distance makes walkers react to
    approaching bodies early enough to keep clear of them.

    Args:
        z: (W,) complex walker positions [m].
        v: (W,) complex walker velocities [m/s].
        e: (W,) complex desired directions (unit or zero).
        sources: (Q,) complex source positions [m].
        source_velocities: (Q,) complex source velocities [m/s].
        mask: (W, Q) bool: which pairs interact.
        strength: (Q,) A_j [m/s^2].
        fall_off: (Q,) B_j [m].
        contact: (Q,) c_j [m].
        anisotropy: lambda in [0, 1], the weight of sources straight behind.

    Returns:
        (W,) complex acceleration [m/s^2].
    """
    r = z[:, None] - sources[None, :]
    y = (source_velocities[None, :] - v[:, None]) * LOOKAHEAD
    d = np.maximum(np.abs(r), 1e-9)
    ahead = r - y
    d_ahead = np.maximum(np.abs(ahead), 1e-9)
    s = d + d_ahead
    b = 0.5 * np.sqrt(np.maximum(s * s - (y * y.conj()).real, 0.0))
    radial = r / d
    bisector = radial + ahead / d_ahead
    b_len = np.abs(bisector)
    n = np.where((b < d) & (b_len > 1e-6), bisector / np.maximum(b_len, 1e-9), radial)
    e_conj = e.conj()[:, None]
    cos_phi = -(n * e_conj).real
    weight = (0.5 * (1.0 + anisotropy)) + (0.5 * (1.0 - anisotropy)) * cos_phi
    mag = (strength * np.exp((contact - np.minimum(d, b)) / fall_off)) * weight * mask
    side = np.sign(KEEP_RIGHT_TIE - (r * e_conj).imag)
    bias = SIDESTEP * (mag * np.maximum(cos_phi, 0.0) ** 2 * side).sum(axis=1)
    return (mag * n).sum(axis=1) - 1j * bias * e


def obstacle_repulsion(
    normals: np.ndarray, distances: np.ndarray, radius: float, cfg: SocialForceConfig
) -> np.ndarray:
    """Exponential repulsion from the closest point of every obstacle box.

    ``f_ib = A_w exp((r - d_ib) / B_w) n_ib`` summed over boxes b (d_ib signed, negative inside).

    Args:
        normals: (W, B) complex outward unit normals from :meth:`ObstacleField.geometry`.
        distances: (W, B) signed distances [m].
        radius: Body radius r [m].
        cfg: A_w = wall_strength [m/s^2], B_w = wall_range [m].

    Returns:
        (W,) complex acceleration [m/s^2].
    """
    return (cfg.wall_strength * np.exp((radius - distances) / cfg.wall_range) * normals).sum(axis=1)


# ------------------------------------------------------------------------------------------- queues


@dataclass
class QueueState:
    """The changing part of one queue.

    Attributes:
        members: Indices of the people still waiting, head first.
        service_point: (2,) where the head stands [m].
        axis: (2,) unit vector from the head towards the tail.
        spacing: Distance between consecutive slots [m].
        service_left: Remaining service time of the head [s] (counts down once it stands at its slot).
    """

    members: list[int]
    service_point: np.ndarray
    axis: np.ndarray
    spacing: float
    service_left: float

    def slots(self) -> np.ndarray:
        """Slot positions (M, 2) of the members: ``service_point + k spacing axis`` [m]."""
        k = np.arange(len(self.members), dtype=np.float64)
        return self.service_point[None, :] + (k * self.spacing)[:, None] * self.axis[None, :]


Bounds = tuple[float, float, float, float]


def ray_exit_distance(point: np.ndarray, direction: np.ndarray, bounds: Bounds) -> float:
    """Distance t >= 0 along ``point + t direction`` to the edge of the rectangle ``bounds``.

    ``t = min over axes of (edge - p) / d`` with the edge on the side the direction points to
    (0 when the point is already outside).

    Args:
        point: (2,) start [m].
        direction: (2,) unit direction.
        bounds: (xmin, ymin, xmax, ymax) [m].
    """
    lo, hi = np.asarray(bounds[:2], dtype=np.float64), np.asarray(bounds[2:], dtype=np.float64)
    edge = np.where(direction > 0, hi, lo)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(direction != 0, (edge - point) / direction, np.inf)
    return float(max(np.min(t), 0.0))


def leave_waypoints(head: np.ndarray, axis: np.ndarray, bounds: Bounds) -> np.ndarray:
    """Waypoints (2, 2) of a leaving queue head: a side step, then a point by the nearest bounds edge.

    Of the two perpendiculars ``+-(-a_y, a_x)`` to the axis a, the one whose ray leaves the bounds first
    (exit distance t_exit) is taken; the final point is at ``t_far = max(t_exit - LEAVE_MARGIN, 0)``
    along it and the side step at ``min(LEAVE_SIDESTEP, t_far)``.

    Args:
        head: (2,) the head's position [m].
        axis: (2,) the queue axis (unit).
        bounds: Layout bounds (xmin, ymin, xmax, ymax) [m].
    """
    perp = np.array([-axis[1], axis[0]])
    exits = [ray_exit_distance(head, s * perp, bounds) for s in (1.0, -1.0)]
    side = 1.0 if exits[0] <= exits[1] else -1.0
    t_far = max(min(exits) - LEAVE_MARGIN, 0.0)
    t_side = min(LEAVE_SIDESTEP, t_far)
    return head[None, :] + np.array([[t_side], [t_far]]) * (side * perp)[None, :]


# -------------------------------------------------------------------------------------------- crowd


def facing(spec: PersonSpec, layout: Layout) -> float:
    """Heading [rad] of a standing person: towards the attended box or group centre, else its own.

    ``heading = atan2(t_y - p_y, t_x - p_x)`` for the target t (box centre of ``attends`` for spectators
    and machine users, ``groups[group].center`` for O-formation members).
    """
    target = None
    if spec.behaviour in ("spectator", "machine_user") and spec.attends is not None:
        target = np.asarray(layout.boxes[spec.attends].center[:2], dtype=np.float64)
    elif spec.behaviour == "o_formation" and spec.group is not None:
        target = np.asarray(layout.groups[spec.group].center, dtype=np.float64)
    if target is None:
        return float(spec.heading)
    d = target - np.asarray(spec.position, dtype=np.float64)
    return float(np.arctan2(d[1], d[0])) if np.hypot(d[0], d[1]) > 1e-9 else float(spec.heading)


class Crowd:
    """All people of one episode, advanced by :meth:`step` every control period ``dt``.

    A ``social_force`` person without waypoints, or a ``queue`` person not listed in a layout queue,
    stands like a ``static`` one. :attr:`positions` is a new array after every step; the other arrays
    are updated in place.

    Attributes:
        positions: (P, 2) reported positions [m] (standing people include their sway).
        velocities: (P, 2) [m/s] (zero for standing and inactive people).
        headings: (P,) [rad].
        active: (P,) bool; False once a person has left the scene.
        time: Time since construction [s].
    """

    def __init__(self, layout: Layout, config: PeopleConfig, rng: np.random.Generator, dt: float) -> None:
        """Set everyone at their start pose and sample the first service time of every queue.

        Args:
            layout: The episode's layout (people, boxes, groups, queues, bounds).
            config: People parameters (radius, sway, service times, social force).
            rng: The episode's generator (service times and sway); nothing else draws randomness.
            dt: Control period [s].
        """
        self.layout, self.config, self.rng, self.dt = layout, config, rng, float(dt)
        self.time = 0.0
        people = layout.people
        n = self._n = len(people)
        self._anchor = np.array([p.position for p in people], dtype=np.float64).reshape(n, 2)
        self.positions = self._anchor.copy()
        self.velocities = np.zeros((n, 2))
        self._za, self._zv = as_complex(self._anchor), as_complex(self.velocities)
        self.headings = np.array([facing(p, layout) for p in people], dtype=np.float64)
        self.active = np.ones(n, dtype=bool)
        self._mode = np.full(n, MODE_STAND, dtype=np.int64)
        speeds = [p.speed if p.speed > 0 else config.walker_speed.mid for p in people]
        self._speed = np.array(speeds, dtype=np.float64).reshape(n)
        self._leave_clock = np.zeros(n)
        self._obstacles = ObstacleField(layout)
        self._init_sources()
        self._init_walkers(people)
        self._slot = np.zeros(n, dtype=np.complex128)
        self._face_point = np.zeros(n, dtype=np.complex128)
        self._face_fallback = np.zeros(n)
        self._queues = self._init_queues(layout)
        self._face_service_points(np.nonzero(self._mode == MODE_QUEUE)[0])

    # ------------------------------------------------------------------------------------ set-up

    def _init_sources(self) -> None:
        """Per-source repulsion parameters: every person, then the robot (last row)."""
        n, sf, r = self._n, self.config.social_force, self.config.radius
        self._strength = np.append(np.full(n, sf.person_strength), sf.robot_strength)
        self._fall_off = np.append(np.full(n, sf.person_range), sf.robot_range)
        self._contact = np.append(np.full(n, 2.0 * r), r + ROBOT_RADIUS)
        self._source_on = np.ones(n + 1, dtype=bool)
        self._not_self = np.ones((n, n + 1), dtype=bool)
        self._not_self[np.arange(n), np.arange(n)] = False
        self._source_z = np.zeros(n + 1, dtype=np.complex128)
        self._source_v = np.zeros(n + 1, dtype=np.complex128)

    def _init_walkers(self, people: list[PersonSpec]) -> None:
        """Padded complex waypoint table (P, Wmax), waypoint counts and indices; walkers get MODE_WALK."""
        counts = [0 if p.waypoints is None else len(np.asarray(p.waypoints).reshape(-1, 2)) for p in people]
        self._waypoints = np.zeros((self._n, max([2, *counts])), dtype=np.complex128)
        self._wp_count = np.zeros(self._n, dtype=np.int64)
        self._wp_index = np.zeros(self._n, dtype=np.int64)
        for i, (p, c) in enumerate(zip(people, counts, strict=True)):
            if p.behaviour == "social_force" and c > 0:
                points = np.ascontiguousarray(p.waypoints, dtype=np.float64).reshape(-1, 2)
                self._waypoints[i, :c] = as_complex(points)
                self._wp_count[i] = c
                self._mode[i] = MODE_WALK

    def _init_queues(self, layout: Layout) -> list[QueueState]:
        """One :class:`QueueState` per layout queue (its ``queue`` members, head first).

        Each non-empty queue samples its head's first service time, queue by queue in layout order.
        """
        states = []
        for queue in layout.queues:
            members = [i for i in queue.members if layout.people[i].behaviour == "queue"]
            axis = np.asarray(queue.axis, dtype=np.float64)
            axis = axis / max(float(np.hypot(axis[0], axis[1])), 1e-12)
            point = np.asarray(queue.service_point, dtype=np.float64)
            service = self.config.queue_service_time.sample(self.rng) if members else 0.0
            state = QueueState(members, point, axis, float(queue.spacing), service)
            self._mode[members] = MODE_QUEUE
            self._face_point[members] = complex(point[0], point[1])
            self._face_fallback[members] = np.arctan2(-axis[1], -axis[0])
            self._assign_slots(state)
            states.append(state)
        return states

    def _assign_slots(self, q: QueueState) -> None:
        """Give the remaining members of ``q`` their slots, head first."""
        if q.members:
            self._slot[q.members] = as_complex(np.ascontiguousarray(q.slots()))

    # ---------------------------------------------------------------------------------- public API

    def queue_members(self, queue: int) -> np.ndarray:
        """Indices (M,) of the people still waiting in queue ``queue``, head first."""
        return np.asarray(self._queues[queue].members, dtype=np.int64)

    def queue_tail_goal(self, queue: int) -> np.ndarray:
        """(2,) where a newcomer should stand [m]: last member's anchor + ``spacing * axis``.

        The service point when the queue is empty. The anchor is the member's position without sway.
        """
        q = self._queues[queue]
        if not q.members:
            return q.service_point.copy()
        return self._anchor[q.members[-1]] + q.spacing * q.axis

    def step(self, robot_xy: np.ndarray, robot_velocity_xy: np.ndarray) -> None:
        """Advance everyone by ``dt``.

        Order: queue service (heads may leave), social-force walkers (headings follow their velocity
        above :data:`HEADING_MIN_SPEED`), queue members walking up (facing the service point), sway of
        standing people (one (P, 2) normal draw per step; their headings never change).

        Args:
            robot_xy: (2,) robot position [m].
            robot_velocity_xy: (2,) robot velocity in the world frame [m/s].
        """
        self.time += self.dt
        for q in self._queues:
            self._serve(q)
        self._step_walkers(complex(*np.asarray(robot_xy)[:2]), complex(*np.asarray(robot_velocity_xy)[:2]))
        resting = self._step_queue_members()
        standing = ((self._mode == MODE_STAND) | resting) & self.active
        if self.config.sway_std > 0.0:
            sway = self.rng.normal(0.0, self.config.sway_std, size=(self._n, 2))
            self.positions = self._anchor + sway * standing[:, None]
        else:
            self.positions = self._anchor.copy()
        self.velocities[standing | ~self.active] = 0.0

    # ------------------------------------------------------------------------------------ queues

    def _serve(self, q: QueueState) -> None:
        """Count the head's service time down while it stands at its slot; at zero it leaves.

        The leaving head becomes a walker with :func:`leave_waypoints`; the others get the next slot
        and the new head a freshly sampled service time.
        """
        if not q.members:
            return
        head = q.members[0]
        if abs(self._za[head] - self._slot[head]) <= SLOT_TOLERANCE:
            q.service_left -= self.dt
        if q.service_left > 0.0:
            return
        q.members.pop(0)
        self._mode[head] = MODE_LEAVE
        exit_path = leave_waypoints(self._anchor[head], q.axis, self.layout.bounds)
        self._waypoints[head, :2] = as_complex(exit_path)
        self._wp_count[head], self._wp_index[head] = 2, 0
        self._leave_clock[head] = 0.0
        self._zv[head] = 0.0
        self._assign_slots(q)
        q.service_left = self.config.queue_service_time.sample(self.rng) if q.members else 0.0

    def _step_queue_members(self) -> np.ndarray:
        """Move waiting members towards their slots at :data:`QUEUE_WALK_SPEED`, keeping their order.

        Each member moves ``min(|s - x|, v_q dt)`` straight towards its slot s. Along each queue the axis
        projections ``u_k = (x_k - service_point) . axis`` are then made increasing by at least half a
        spacing: ``u'_k = cummax(u_k - k g) + k g`` with ``g = spacing / 2`` (nobody is moved forward).

        Returns:
            (P,) bool: members already standing at their slot (they sway and report zero velocity).
        """
        resting = np.zeros(self._n, dtype=bool)
        idx = np.nonzero((self._mode == MODE_QUEUE) & self.active)[0]
        if len(idx) == 0:
            return resting
        before = self._za[idx]
        delta = self._slot[idx] - before
        dist = np.abs(delta)
        step = np.minimum(dist, QUEUE_WALK_SPEED * self.dt)
        self._za[idx] = before + delta * (step / np.maximum(dist, 1e-12))
        for q in self._queues:
            self._keep_order(q)
        self._zv[idx] = (self._za[idx] - before) / self.dt
        resting[idx] = dist <= SLOT_TOLERANCE
        self._face_service_points(idx)
        return resting

    def _keep_order(self, q: QueueState) -> None:
        """Push members back along the axis so that no one overtakes the one ahead (see caller)."""
        if len(q.members) < 2:
            return
        m = np.asarray(q.members)
        k = np.arange(len(m)) * (0.5 * q.spacing)
        u = (self._anchor[m] - q.service_point) @ q.axis
        shift = np.maximum.accumulate(u - k) + k - u
        if np.any(shift > 0.0):
            self._anchor[m] += shift[:, None] * q.axis[None, :]

    # ----------------------------------------------------------------------------------- walkers

    def _step_walkers(self, robot_z: complex, robot_v: complex) -> None:
        """Integrate the social force model for every active walker (walking or leaving a queue).

        ``a = (v0 e - v)/tau + sum_j f_ij + sum_b f_ib`` (people and the robot, :func:`pair_repulsion`;
        boxes, :func:`obstacle_repulsion`), semi-implicit Euler ``v <- cap(v + a dt, max_speed)``,
        ``x <- x + v dt``. Contact with obstacles is then resolved with the step's box geometry to first
        order (exact for flat faces): the distance after the move is ``d' = d + n . v dt``; a body with
        ``d' < r`` is moved out by ``r - d'`` along n and loses its inward speed ``min(v . n, 0) n``.
        """
        idx = np.nonzero((self._mode >= MODE_WALK) & self.active)[0]
        if len(idx) == 0:
            return
        cfg, r, dt, n = self.config.social_force, self.config.radius, self.dt, self._n
        z, v = self._za[idx], self._zv[idx]
        goals = self._waypoints[idx, self._wp_index[idx]]
        acc, e = driving_acceleration(z, v, goals, self._speed[idx], cfg.tau)
        self._source_on[:n] = self.active
        self._source_z[:n], self._source_z[n] = self._za, robot_z
        self._source_v[:n], self._source_v[n] = self._zv, robot_v
        acc += pair_repulsion(
            z, v, e, self._source_z, self._source_v, self._not_self[idx] & self._source_on[None, :],
            self._strength, self._fall_off, self._contact, cfg.anisotropy,
        )
        if self._obstacles.count:
            normals, dist = self._obstacles.geometry(z)
            acc += obstacle_repulsion(normals, dist, r, cfg)
        v = v + acc * dt
        v *= np.minimum(1.0, cfg.max_speed / np.maximum(np.abs(v), 1e-12))
        z = z + v * dt
        if self._obstacles.count:
            depth = np.maximum(r - dist - (normals * (v * dt).conj()[:, None]).real, 0.0)
            if depth.any():
                z = z + (depth * normals).sum(axis=1)
                inward = np.minimum((normals * v.conj()[:, None]).real, 0.0) * (depth > 0.0)
                v = v - (inward * normals).sum(axis=1)
        self._za[idx], self._zv[idx] = z, v
        moving = np.abs(v) > HEADING_MIN_SPEED
        self.headings[idx[moving]] = np.angle(v[moving])
        self._advance_waypoints(idx, np.abs(z - goals) <= WAYPOINT_RADIUS)

    def _advance_waypoints(self, idx: np.ndarray, reached: np.ndarray) -> None:
        """Switch walkers within :data:`WAYPOINT_RADIUS` of their waypoint to the next one.

        Past the last waypoint walkers stand (velocity 0) and leavers are deactivated; a leaver is also
        deactivated :data:`LEAVE_TIMEOUT` after it started leaving.
        """
        leaving = self._mode[idx] == MODE_LEAVE
        gone = np.zeros(len(idx), dtype=bool)
        if leaving.any():
            self._leave_clock[idx[leaving]] += self.dt
            gone = leaving & (self._leave_clock[idx] >= LEAVE_TIMEOUT)
        if reached.any():
            self._wp_index[idx] += reached
            done = self._wp_index[idx] >= self._wp_count[idx]
            self._wp_index[idx] = np.minimum(self._wp_index[idx], self._wp_count[idx] - 1)
            gone |= leaving & done
            arrived = idx[done & ~leaving]
            self._mode[arrived] = MODE_STAND
            self._zv[arrived] = 0.0
        if gone.any():
            self.active[idx[gone]] = False
            self._zv[idx[gone]] = 0.0

    # ---------------------------------------------------------------------------------- headings

    def _face_service_points(self, idx: np.ndarray) -> None:
        """Queue members ``idx`` face the service point: ``atan2`` of (service point - position).

        Within 0.1 m of it (the head) they face along ``-axis``.
        """
        to_point = self._face_point[idx] - self._za[idx]
        self.headings[idx] = np.where(np.abs(to_point) > 0.1, np.angle(to_point), self._face_fallback[idx])
