"""The :class:`Crowd`: every person of one episode, advanced by named behaviours each control step.

The behaviours are described in the package docstring (:mod:`usan_gym.envs.people`). World-frame
metres, radians, seconds.
"""

from __future__ import annotations

import numpy as np

from usan_gym.envs.layout import Layout, PersonSpec
from usan_gym.envs.planar import PlanarSection
from usan_gym.scenario import PeopleConfig, RobotConfig

from .forces import ObstacleField, as_complex, driving_acceleration, obstacle_repulsion, pair_repulsion
from .queues import QueueState, exit_waypoints, leave_waypoints
from .reactions import Reactions, steps_towards_robot

#: The robot's body radius the walkers keep clear of when no scenario gives one: the schema's default [m].
DEFAULT_ROBOT_RADIUS: float = RobotConfig().radius
#: A walker advances to its next waypoint within this distance [m].
WAYPOINT_RADIUS: float = 0.3
#: Speed at which queue members walk up to their new slot [m/s].
QUEUE_WALK_SPEED: float = 0.6
#: A leaving queue head is deactivated after this long at the latest [s].
LEAVE_TIMEOUT: float = 20.0
#: Boxes reaching below this height block a leaving head's way out (:func:`.queues.leave_waypoints`) [m].
LEAVE_OBSTACLE_HEIGHT: float = 1.0
#: Headings of walkers follow the velocity above this speed [m/s].
HEADING_MIN_SPEED: float = 0.05
#: Queue members closer than this to their slot stand there (they sway, velocity 0) [m].
SLOT_TOLERANCE: float = 1e-3
#: A newcomer this close to the queue's tail joins the queue [m].
NEWCOMER_JOIN_RADIUS: float = 0.4
#: A newcomer does not set off while the robot is this close to the tail (it would cut in front of the
#: robot joining); it waits outside the scene instead [m].
NEWCOMER_BLOCK: float = 2.5
#: A robot this close to the tail when a newcomer gets there holds the tail: the newcomer stands behind it [m].
ROBOT_HOLDS_TAIL: float = 0.6

#: Walkers do not step closer than this to the robot's body surface [m] (the social force alone lets a walker
#: squeezed by a corridor's walls press into a robot standing in its way).
ROBOT_GAP: float = 0.05

#: Behaviours of the people who attend an object and may finish and walk away (``people.visit_time``).
VISITOR_BEHAVIOURS: tuple[str, ...] = ("spectator", "machine_user")

#: Motion modes of a person (walking modes last, so ``mode >= MODE_WALK`` selects social-force walkers).
MODE_STAND, MODE_QUEUE, MODE_WALK, MODE_LEAVE = 0, 1, 2, 3


def keep_off_robot(z: np.ndarray, v: np.ndarray, robot_z: complex, limit: float, dt: float) -> np.ndarray:
    """Walker velocities (W,) complex [m/s] without their component towards the robot where a step gets too close.

    With ``n`` the unit vector from the robot to a walker, a walker whose step ``z + v dt`` would end
    closer than ``limit`` [m] (centre to centre) to the robot keeps ``v - min(v . n, 0) n``: it may walk
    along or away from the robot's body, not into it.
    """
    rel = z - robot_z
    normal = rel / np.maximum(np.abs(rel), 1e-9)
    close = np.abs(z + v * dt - robot_z) < limit
    inward = np.minimum((normal * v.conj()).real, 0.0)
    return np.where(close, v - inward * normal, v)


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
        disturbance: (P,) magnitude of the velocity change the robot forced on each person in the last
            step [m/s]: for walkers the robot's social force times dt plus the velocity towards the robot
            that :func:`keep_off_robot` removed, for reacting standing people the change of their reaction
            velocity (:meth:`_count_reactions`); zero for everyone else (queue members who wait for the
            robot and newcomers held back by it are not counted). What people spend avoiding the robot,
            which the robot's own distance to them does not show (a walker who steps aside keeps the
            robot's personal-space time low). A walker who leaves the scene in a step keeps that step's
            value although it is no longer active.
        time: Time since construction [s].
    """

    def __init__(self, layout: Layout, config: PeopleConfig, rng: np.random.Generator, dt: float,
                 robot_radius: float = DEFAULT_ROBOT_RADIUS) -> None:
        """Set everyone at their start pose and sample the first service time of every queue.

        Args:
            layout: The episode's layout (people, boxes, groups, queues, bounds).
            config: People parameters (radius, sway, service times, social force).
            rng: The episode's generator (service times, visit lengths with ``visit_time`` and sway); nothing
                else draws randomness.
            dt: Control period [s].
            robot_radius: The robot's body radius [m] (the scenario's ``robot.radius``): walkers are
                repelled from its surface.
        """
        self.layout, self.config, self.rng, self.dt = layout, config, rng, float(dt)
        self.robot_radius = float(robot_radius)
        self.time = 0.0
        people = layout.people
        n = self._n = len(people)
        self._anchor = np.array([p.position for p in people], dtype=np.float64).reshape(n, 2)
        self.positions = self._anchor.copy()
        self.velocities = np.zeros((n, 2))
        self._za, self._zv = as_complex(self._anchor), as_complex(self.velocities)
        self.headings = np.array([facing(p, layout) for p in people], dtype=np.float64)
        self.active = np.ones(n, dtype=bool)
        self.disturbance = np.zeros(n)
        self._reaction_velocity = np.zeros((n, 2))
        self._mode = np.full(n, MODE_STAND, dtype=np.int64)
        speeds = [p.speed if p.speed > 0 else config.walker_speed.mid for p in people]
        self._speed = np.array(speeds, dtype=np.float64).reshape(n)
        self._leave_clock = np.zeros(n)
        self._obstacles = ObstacleField(layout)
        self._leave_obstacles = PlanarSection(layout.boxes, 0.0, LEAVE_OBSTACLE_HEIGHT)
        self._init_sources()
        self._init_walkers(people)
        self._slot = np.zeros(n, dtype=np.complex128)
        self._face_point = np.zeros(n, dtype=np.complex128)
        self._face_fallback = np.zeros(n)
        self._queues = self._init_queues(layout)
        self._face_service_points(np.nonzero(self._mode == MODE_QUEUE)[0])
        self._reactions = Reactions(layout, config, self.robot_radius, self._anchor, self._obstacles)
        self._init_newcomers(people)
        self._init_visits(people)

    # ------------------------------------------------------------------------------------ set-up

    def _init_sources(self) -> None:
        """Per-source repulsion parameters: every person, then the robot (last row)."""
        n, sf, r = self._n, self.config.social_force, self.config.radius
        self._strength = np.append(np.full(n, sf.person_strength), sf.robot_strength)
        self._fall_off = np.append(np.full(n, sf.person_range), sf.robot_range)
        self._contact = np.append(np.full(n, 2.0 * r), r + self.robot_radius)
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
        # Only the layout's own walkers loop: leaving queue heads and newcomers get waypoints later.
        self._loops = (self._wp_count >= 2) & self.config.walkers_loop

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

    def _init_newcomers(self, people: list[PersonSpec]) -> None:
        """Queue newcomers (``arrives_at`` set) stay inactive, outside the scene, until they arrive."""
        self._arrives_at = np.array([np.inf if p.arrives_at is None or p.queue is None else float(p.arrives_at)
                                     for p in people], dtype=np.float64).reshape(self._n)
        self._newcomer_queue = np.array([-1 if p.queue is None else int(p.queue) for p in people],
                                        dtype=np.int64).reshape(self._n)
        self._arriving = np.zeros(self._n, dtype=bool)
        self._has_newcomers = bool(np.isfinite(self._arrives_at).any())
        self.active[np.isfinite(self._arrives_at)] = False

    def _init_visits(self, people: list[PersonSpec]) -> None:
        """Each standing spectator and machine user's leaving time (``people.visit_time``; never when unset).

        One uniform draw per visitor, in layout order, after the queues' service times; none at all when
        ``visit_time`` is unset, so the episode's random stream is the same as without the feature.
        """
        self._leaves_at = np.full(self._n, np.inf)
        self._leave_away = np.zeros((self._n, 2))
        span = self.config.visit_time
        is_visitor = np.array([p.behaviour in VISITOR_BEHAVIOURS for p in people], dtype=bool).reshape(self._n)
        visitors = np.flatnonzero(is_visitor & (self._mode == MODE_STAND))
        self._has_visits = span is not None and len(visitors) > 0
        if not self._has_visits:
            return
        # like Range.sample: a fixed length (lo == hi) draws nothing
        self._leaves_at[visitors] = span.lo if span.lo == span.hi else self.rng.uniform(span.lo, span.hi,
                                                                                          len(visitors))
        # the way out: straight back from what they attend (their heading's opposite without a target)
        boxes = self.layout.boxes
        away = np.array([self._anchor[i] - np.asarray(boxes[people[i].attends].center[:2], dtype=np.float64)
                         if people[i].attends is not None else -np.array([np.cos(self.headings[i]),
                                                                           np.sin(self.headings[i])])
                         for i in visitors], dtype=np.float64).reshape(-1, 2)
        self._leave_away[visitors] = away / np.maximum(np.hypot(away[:, 0], away[:, 1]), 1e-12)[:, None]

    def _finish_visits(self) -> None:
        """Visitors whose time is up walk away: leavers with :func:`.queues.exit_waypoints` straight back.

        The way out leads straight away from the attended object (from the person's heading without one)
        across the room to its far side, where the visitor leaves the scene (:meth:`_advance_waypoints`).
        A visitor stepping back from the robot stops doing so of its own accord: its reaction velocity is
        cleared, so setting off is not counted as a disturbance.
        """
        if not self._has_visits:
            return
        due = np.flatnonzero((self._leaves_at <= self.time) & self.active & (self._mode == MODE_STAND))
        for i in due:  # rare events (once per visitor and episode)
            exit_path = exit_waypoints(self._anchor[i], self._leave_away[i][None, :], self.layout.bounds,
                                       self._leave_obstacles)
            self._reaction_velocity[i] = 0.0
            self._mode[i] = MODE_LEAVE
            self._waypoints[i, :2] = as_complex(np.ascontiguousarray(exit_path))
            self._wp_count[i], self._wp_index[i] = 2, 0
            self._leave_clock[i] = 0.0
            self._zv[i] = 0.0
            self._leaves_at[i] = np.inf

    @property
    def attending(self) -> np.ndarray:
        """(P,) bool: people in the scene who are not walking out of it (an activity zone needs its person there)."""
        return self.active & (self._mode != MODE_LEAVE)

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

        Order: queue service (heads may leave), visitors whose visit is over set off
        (``people.visit_time``), social-force walkers (headings follow their velocity
        above :data:`HEADING_MIN_SPEED`), queue members walking up (facing the service point), standing
        people's reactions to the robot (:mod:`.reactions`: stepping back, making room), sway of
        standing people (one (P, 2) normal draw per step).

        Args:
            robot_xy: (2,) robot position [m].
            robot_velocity_xy: (2,) robot velocity in the world frame [m/s].
        """
        self.time += self.dt
        self.disturbance = np.zeros(self._n)
        for q in self._queues:
            self._serve(q)
        self._finish_visits()
        robot = np.asarray(robot_xy, dtype=np.float64)[:2]
        self._start_arrivals(robot)
        self._step_walkers(complex(*robot), complex(*np.asarray(robot_velocity_xy)[:2]))
        self._finish_arrivals(robot)
        resting = self._step_queue_members(robot)
        reacting, reaction_velocity = self._reactions.step(
            self._anchor, self.headings, self.active & (self._mode == MODE_STAND), np.asarray(robot_xy),
            np.asarray(robot_velocity_xy), self.dt)
        standing = ((self._mode == MODE_STAND) | resting) & self.active
        if self.config.sway_std > 0.0:
            sway = self.rng.normal(0.0, self.config.sway_std, size=(self._n, 2))
            self.positions = self._anchor + sway * standing[:, None]
        else:
            self.positions = self._anchor.copy()
        self.velocities[standing | ~self.active] = 0.0
        self.velocities[reacting] = reaction_velocity
        self._count_reactions(reacting, reaction_velocity)

    def _count_reactions(self, reacting: np.ndarray, reaction_velocity: np.ndarray) -> None:
        """Add the change of every reacting person's velocity (starting, keeping on, stopping) to :attr:`disturbance`.

        Standing people move only because of the robot, so the whole change of their reaction velocity is
        forced: a spectator stepping back at 0.3 m/s and stopping again counts 0.6 m/s.
        """
        if len(reacting) == 0 and not self._reaction_velocity.any():  # the usual step: nobody reacts or stops
            return
        now = np.zeros((self._n, 2))
        now[reacting] = reaction_velocity
        change = now - self._reaction_velocity
        self.disturbance += np.hypot(change[:, 0], change[:, 1])
        self._reaction_velocity = now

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
        exit_path = leave_waypoints(self._anchor[head], q.axis, self.layout.bounds, self._leave_obstacles)
        self._waypoints[head, :2] = as_complex(exit_path)
        self._wp_count[head], self._wp_index[head] = 2, 0
        self._leave_clock[head] = 0.0
        self._zv[head] = 0.0
        self._assign_slots(q)
        q.service_left = self.config.queue_service_time.sample(self.rng) if q.members else 0.0

    def _start_arrivals(self, robot_xy: np.ndarray) -> None:
        """Newcomers whose time has come enter as walkers heading for their queue's tail.

        Each arriving newcomer's waypoint follows the tail as the queue advances. One waits (stays out of
        the scene) while the robot is within :data:`NEWCOMER_BLOCK` of the tail.
        """
        if not self._has_newcomers:  # most layouts have none: skip the per-step scans
            return
        due = np.flatnonzero(~self.active & (self._arrives_at <= self.time))
        for i in due:  # rare events (a few newcomers per episode)
            q = int(self._newcomer_queue[i])
            if np.hypot(*(self.queue_tail_goal(q) - robot_xy)) < NEWCOMER_BLOCK:
                continue
            self.active[i], self._arriving[i], self._arrives_at[i] = True, True, np.inf
            self._mode[i], self._wp_count[i], self._wp_index[i] = MODE_WALK, 1, 0
            self._zv[i] = 0.0
        for i in np.flatnonzero(self._arriving):
            self._waypoints[i, 0] = complex(*self.queue_tail_goal(int(self._newcomer_queue[i])))

    def _finish_arrivals(self, robot_xy: np.ndarray) -> None:
        """A newcomer at the tail joins the queue, or stands behind a robot that holds the tail."""
        if not self._has_newcomers:
            return
        for i in np.flatnonzero(self._arriving & self.active):
            q = self._queues[int(self._newcomer_queue[i])]
            tail = self.queue_tail_goal(int(self._newcomer_queue[i]))
            at_tail = abs(self._za[i] - complex(*tail)) <= NEWCOMER_JOIN_RADIUS or self._mode[i] == MODE_STAND
            if not at_tail:
                continue
            self._arriving[i] = False
            if np.hypot(*(tail - robot_xy)) < ROBOT_HOLDS_TAIL:  # behind the robot, not a member
                self._waypoints[i, 0] = complex(*(tail + q.spacing * q.axis))
                self._mode[i] = MODE_WALK
                continue
            if not q.members:  # an empty queue: the newcomer is served next
                q.service_left = self.config.queue_service_time.sample(self.rng)
            q.members.append(int(i))
            self._mode[i] = MODE_QUEUE
            self._zv[i] = 0.0
            self._face_point[i] = complex(*q.service_point)
            self._face_fallback[i] = np.arctan2(-q.axis[1], -q.axis[0])
            self._assign_slots(q)

    def _step_queue_members(self, robot_xy: np.ndarray) -> np.ndarray:
        """Move waiting members towards their slots at :data:`QUEUE_WALK_SPEED`, keeping their order.

        Each member moves ``min(|s - x|, v_q dt)`` straight towards its slot s, unless (``reactions.queue_yield``)
        that step brings its body closer to the robot's while their surface distance after it is below
        ``reactions.notice_distance``: the member then waits this step. Along each queue the axis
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
        after = before + delta * (step / np.maximum(dist, 1e-12))
        reactions = self.config.reactions
        if reactions.queue_yield:
            robot = complex(*robot_xy)
            wait = steps_towards_robot(np.abs(before - robot), np.abs(after - robot),
                                       self.robot_radius + self.config.radius, reactions.notice_distance)
            after = np.where(wait, before, after)
        self._za[idx] = after
        for q in self._queues:
            self._keep_order(q)
        self._zv[idx] = (self._za[idx] - before) / self.dt
        resting[idx] = (dist <= SLOT_TOLERANCE) | (self._za[idx] == before)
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
        Before the move a walker whose step would end within :data:`ROBOT_GAP` of the robot's body drops
        the part of its velocity towards the robot (:func:`keep_off_robot`): people do not walk into a
        robot; one that the robot drives into is not pushed out, so the robot's collision still counts.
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
        repulsion, from_robot = pair_repulsion(
            z, v, e, self._source_z, self._source_v, self._not_self[idx] & self._source_on[None, :],
            self._strength, self._fall_off, self._contact, cfg.anisotropy,
        )
        acc += repulsion
        if self._obstacles.count:
            normals, dist = self._obstacles.geometry(z)
            acc += obstacle_repulsion(normals, dist, r, cfg)
        v = v + acc * dt
        v *= np.minimum(1.0, cfg.max_speed / np.maximum(np.abs(v), 1e-12))
        kept = keep_off_robot(z, v, robot_z, self._contact[n] + ROBOT_GAP, dt)
        self.disturbance[idx] = np.abs(from_robot) * dt + np.abs(v - kept)
        v = kept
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

        Past the last waypoint a looping walker (``people.walkers_loop``, two or more waypoints) heads
        for its first one again, other walkers stand (velocity 0) and leavers are deactivated; a leaver
        is also deactivated :data:`LEAVE_TIMEOUT` after it started leaving.
        """
        leaving = self._mode[idx] == MODE_LEAVE
        gone = np.zeros(len(idx), dtype=bool)
        if leaving.any():
            self._leave_clock[idx[leaving]] += self.dt
            gone = leaving & (self._leave_clock[idx] >= LEAVE_TIMEOUT)
        if reached.any():
            self._wp_index[idx] += reached
            done = self._wp_index[idx] >= self._wp_count[idx]
            again = done & self._loops[idx]
            self._wp_index[idx[again]] = 0
            done &= ~again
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
