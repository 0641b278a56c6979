"""The per-episode metrics accumulator :class:`EpisodeMetrics` (docs/architecture.md, "Metrics").

Fed one :class:`~usan_gym.envs.state.WorldState` per control step: ``reset(state)`` with the start
state, ``update(state)`` after every step (it returns the per-step flags the rewards use),
``running()`` at any time and ``finalize(outcome, state)`` once at the end. World frame, metres,
seconds, radians.
"""

from __future__ import annotations

import math

import numpy as np

from usan_gym.envs.layout import Layout
from usan_gym.envs.state import WorldState
from usan_gym.geometry import wrap_angle
from usan_gym.types import OUTCOMES

from .measures import PolygonSet, SegmentDistance, reference_path_length
from .names import INTIMATE_DISTANCE, PERSONAL_DISTANCE
from .social_geometry import CorridorSides, queue_tail_goal, step_crosses_queue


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
    - ``activity_zone_time`` [s]: time with the robot centre inside the zone of a person still attending
      (active and not walking away: ``WorldState.attending``).
    - ``right_side_ratio``: right-of-centre time / passing-phase time (see :meth:`CorridorSides.step`);
      without any passing-phase step, right-of-centre time / time inside corridors.
    - ``passing_margin`` [m]: min over the people passed in a corridor (the step a person falls behind the
      robot, see :meth:`CorridorSides.step`) of the lateral body-surface gap ``|lateral separation| - r_robot
      - r_person``; ``passing_margin_ratio`` = that gap over the widest margin the corridor leaves to a
      person walking its centre line, ``W / 2 - r_robot - r_person``, clipped to [0, 1] (1: as far aside as
      the corridor allows). Both only after a pass. Feasible where personal space (1.2 m) is not: a 2 m
      hallway leaves at most 1 - 0.26 - 0.25 = 0.49 m.
    - ``o_space_intrusion_time`` [s]: time with the robot centre inside some group's O-space.
    - ``queue_cut``: 1 if some step segment crossed a queue line between consecutive members.
    - ``join_slot_error`` [m] = |x_T - g_xy|, ``join_heading_error`` [rad] = |wrap(yaw_T - g_yaw)| with
      g = groups[0].social_goal; ``queue_join_error`` [m] = |x_T - tail goal of queues[0]|.
    - ``mean_abs_acceleration``, ``max_abs_acceleration`` [m/s^2], ``mean_abs_jerk`` [m/s^3]: of the
      forward speed series (reset state first) by finite differences (``accelerations``, ``jerks``);
      0 while too few samples.
    - ``stalled_time`` [s]: time with |v| < stop_speed.
    - ``people_disturbance`` [m/s]: sum over steps and people of ``state.people_disturbance``, the
      velocity changes the robot forced on people (walkers keeping clear of it, standing people stepping
      back or making room; not queue members waiting for it: ``Crowd.disturbance``); absent without
      people. The distance metrics charge the robot for being near people; this one charges it for the
      people who had to get out of its way.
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
            robot_radius: Robot footprint radius [m] (the scenario's ``robot.radius``).
            person_radius: Person body radius [m] (the scenario's ``people.radius``).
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
        self._obstacle_distance = SegmentDistance(layout.obstacle_segments())
        self._init_zones(layout)
        self._group_specs = layout.groups  # live: groups that make room update their geometry in place
        self._queue_members = [np.asarray(q.members, dtype=np.intp) for q in layout.queues]
        self._corridors = CorridorSides(layout.corridors, len(layout.people), self.passing_range)
        self._waypoints = np.asarray(layout.waypoints, dtype=np.float64).reshape(-1, 2)
        self._started = False

    def _init_zones(self, layout: Layout) -> None:
        polygons = [np.asarray(z.polygon, dtype=np.float64).reshape(-1, 2) for z in layout.activity_zones]
        self._zones = PolygonSet(polygons)
        self._zone_person = np.array([z.person for z in layout.activity_zones], dtype=np.intp)
        allz = np.concatenate(polygons) if polygons else np.zeros((1, 2))
        self._zone_bbox = (*allz.min(axis=0).tolist(), *allz.max(axis=0).tolist())

    # --- per-step pieces -----------------------------------------------------------------------

    def _obstacle_clearance(self, xy: np.ndarray) -> float:
        """Robot centre to the nearest obstacle segment minus the robot radius [m] (+inf without segments)."""
        return self._obstacle_distance(xy) - self.robot_radius

    def _min_surface_distance(self, state: WorldState, xy: np.ndarray) -> float:
        """Min body-surface distance to an active person [m] (+inf when nobody is active)."""
        if not self._has_people:
            return math.inf
        d = state.people_positions - xy
        d2 = float(np.einsum("pd,pd->p", d, d).min(where=state.people_active, initial=math.inf))
        return math.sqrt(d2) - self._sum_radius

    def _in_activity_zone(self, state: WorldState, x: float, y: float) -> bool:
        """Robot centre inside the activity zone of a person who still attends (``WorldState.attending``)."""
        if self._zones.count == 0:
            return False
        xmin, ymin, xmax, ymax = self._zone_bbox
        if x < xmin or x > xmax or y < ymin or y > ymax:
            return False
        inside = self._zones.contains(x, y)
        return bool((inside & state.attending[self._zone_person]).any())

    def _in_o_space(self, x: float, y: float) -> bool:
        """Robot centre inside some group's O-space: ``(x - c_x)^2 + (y - c_y)^2 < r_o^2``."""
        return any((x - float(g.center[0])) ** 2 + (y - float(g.center[1])) ** 2 < float(g.o_space_radius) ** 2
                   for g in self._group_specs)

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

    def _queue_step(self, state: WorldState, xy: np.ndarray, queue_positions: list[np.ndarray] | None) -> bool:
        """Whether this step's segment crossed a queue line; remembers the queues for the join error."""
        if not self._queue_members:
            return False
        queues = self._current_queues(state, queue_positions)
        self._last_queues = queues
        cut = any(step_crosses_queue(self._prev_xy, xy, q) for q in queues)
        self._queue_cut |= cut
        return cut

    def _corridor_step(self, state: WorldState, x: float, y: float) -> bool:
        """Count corridor and passing time (and their right-of-centre parts); True when passing on the left."""
        if not len(self._corridors):
            return False
        in_cor, passing, right = self._corridors.step(state, x, y)
        self._corridor_steps += in_cor
        self._corridor_right_steps += in_cor and right
        self._passing_steps += passing
        self._passing_right_steps += passing and right
        if len(self._corridors.passes):
            self._record_passes(self._corridors.passes, self._corridors.pass_half_width)
        return passing and not right

    def _record_passes(self, separations: np.ndarray, half_width: float) -> None:
        """Keep the smallest passing margin and its ratio to the widest margin of the corridor."""
        gaps = separations - self._sum_radius
        self._min_pass_gap = min(self._min_pass_gap, float(gaps.min()))
        widest = half_width - self._sum_radius
        if widest > 0.0:
            ratio = float(np.clip(gaps.min() / widest, 0.0, 1.0))
            self._min_pass_ratio = min(self._min_pass_ratio, ratio)

    def _update_speed(self, v: float) -> None:
        """Online version of ``accelerations`` / ``jerks`` plus the stalled clock."""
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
        self._intimate_steps = self._personal_steps = self._zone_steps = self._o_space_steps = 0
        self._queue_cut = False
        self._corridor_steps = self._corridor_right_steps = self._passing_steps = self._passing_right_steps = 0
        self._min_pass_gap = self._min_pass_ratio = math.inf
        self._corridors.reset()
        self._prev_v = float(state.robot_velocity[0])
        self._prev_a: float | None = None
        self._sum_abs_a = 0.0
        self._max_abs_a = 0.0
        self._n_a = 0
        self._sum_abs_j = 0.0
        self._n_j = 0
        self._stalled_steps = 0
        self._disturbance = 0.0

    def update(self, state: WorldState, queue_positions: list[np.ndarray] | None = None) -> dict[str, float]:
        """Advance one control step to ``state`` and return this step's flags for the rewards.

        Args:
            state: The world after the step.
            queue_positions: ``queue_positions[q]`` = (n_q, 2) current positions of queue q's remaining
                members, head first; None derives them from ``layout.queues[q].members`` restricted to
                ``state.people_active``.

        Returns:
            Floats 0.0 / 1.0 keyed by ``STEP_FLAGS``: ``intimate`` / ``personal`` (min body-surface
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
        cut = self._queue_step(state, xy, queue_positions)
        left = self._corridor_step(state, x, y)
        self._update_speed(float(state.robot_velocity[0]))
        self._disturbance += float(state.people_disturbance.sum())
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
        if math.isfinite(self._min_pass_gap):
            out["passing_margin"] = self._min_pass_gap
        if math.isfinite(self._min_pass_ratio):
            out["passing_margin_ratio"] = self._min_pass_ratio
        if self.layout.groups:
            out["o_space_intrusion_time"] = self._o_space_steps * dt
        if self.layout.queues:
            out["queue_cut"] = float(self._queue_cut)
        out.update(self._join_errors(self._last_state, self._last_queues))
        out["mean_abs_acceleration"] = float(self._sum_abs_a / self._n_a) if self._n_a else 0.0
        out["max_abs_acceleration"] = float(self._max_abs_a)
        out["mean_abs_jerk"] = float(self._sum_abs_j / self._n_j) if self._n_j else 0.0
        out["stalled_time"] = self._stalled_steps * dt
        if self._has_people:
            out["people_disturbance"] = self._disturbance
        return out

    def finalize(
        self, outcome: str, final_state: WorldState, queue_positions: list[np.ndarray] | None = None
    ) -> dict[str, float]:
        """Return the episode's metrics (names from ``CANONICAL_METRICS``, ``SUPPLEMENTARY_METRICS``).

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
