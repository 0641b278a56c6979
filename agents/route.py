"""The route stage of the USAN agent (docs/architecture.md, "Objectives, selection and social goals").

The local planner sees 1.7 s ahead; a social cost it meets that late can only be crossed. Like the
global planner over a social costmap in the paper's ROS stack, the route is checked first, all in the
robot frame, and the planner is given the point to head for (:class:`Route`):

* :func:`detour`: round an activity zone, an O-space, a queue, or a standing person the straight route
  to the goal would cut through;
* :func:`round_obstacles`: round a box the scan shows across the route (:func:`free_lengths`);
* :class:`SocialApproach`: to a social goal through a staging point outside the group (as a person
  would), round the group's circle and members on the way; the final turn on the spot and the stall
  escape.

The detours follow the selection like the objectives do: round activity zones only when
``activity_space`` is on, round O-spaces only when ``o_space`` is on, round a queue only in the queue
context; so a context the classifiers miss costs its social behaviour. The constants are ``usan.yaml``'s
``route`` and ``approach`` sections.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from usan_gym.agents.perception import PerceivedZone, Percept
from usan_gym.agents.scene import PerceivedGroup
from usan_gym.agents.social_goals import queue_axis
from usan_gym.agents.usan_config import ApproachConfig, RouteConfig
from usan_gym.geometry import closest_point_on_segments, points_in_polygon, segments_intersect, wrap_angle
from usan_gym.types import Context

#: The shipped route constants (``usan.yaml`` ``route``), the default of the functions below.
DEFAULT_ROUTE = RouteConfig()


@dataclass(frozen=True)
class Route:
    """The route stage's output for one step (robot frame).

    Attributes:
        waypoint: (2,) the point the planner heads for [m] (the scene's goal).
        target: (3,) the social target x [m], y [m], yaw [rad] (the staging point, or the social goal once
            staged; its point moved round the group on the way), or None without a social goal.
    """

    waypoint: np.ndarray
    target: np.ndarray | None


def _segment_hits_polygon(goal: np.ndarray, polygon: np.ndarray, samples: int) -> bool:
    """Whether the straight route origin -> goal enters ``polygon`` (robot frame)."""
    line = np.linspace(np.zeros(2), goal, samples)
    return bool(points_in_polygon(line, polygon).any())


def _clearance(point: np.ndarray, scan_points: np.ndarray) -> float:
    return float(np.min(np.linalg.norm(scan_points - point, axis=1))) if len(scan_points) else np.inf


def detour(goal: np.ndarray, zones: Sequence[PerceivedZone], groups: Sequence[PerceivedGroup],
           queue: np.ndarray | None, scan_points: np.ndarray, standing: np.ndarray | None = None,
           config: RouteConfig = DEFAULT_ROUTE, orbit: OrbitSide | None = None) -> np.ndarray:
    """The point to head for: the goal, or a detour round what the straight route would cut through.

    Through an activity zone -> behind its person (``detour_clearance`` past the person, away from the
    object); through an O-space -> beside the group's circle on the near side, or, with ``orbit`` (the
    approach to a social goal), round it (:func:`orbit_point`, the shorter way or the way already taken);
    across a queue (the
    polyline of its members) -> round the end with more free space; past a standing person closer than
    ``standing_pass`` -> ``detour_clearance`` beside them on the near side (the planner's personal space
    cost ranks below the goal, so without this a person standing on the route is pushed against, and
    the robot stalls there). The first conflict whose detour point is not reached yet (farther than
    ``detour_reached``) is taken.

    Args:
        goal: (2,) goal [m].
        zones: (polygon, object point, person point) per activity zone.
        groups: O-spaces.
        queue: (n, 2) members of a sensed queue that is not being joined, or None.
        scan_points: (M, 2) laser points, to prefer the open end of a queue.
        standing: (P, 2) standing people (None: none), nearest first or in any order.
        config: The route constants.
        orbit: Orbit a group's circle, the way round kept from earlier steps (None: pass beside it).
    """
    point = next((p for p in _social_detours(goal, zones, groups, queue, scan_points, config, orbit)
                  if np.linalg.norm(p) >= config.detour_reached), None)
    if point is not None:
        return point
    if standing is not None and len(standing):
        return round_standing(goal, np.asarray(standing, dtype=np.float64).reshape(-1, 2), config)
    return goal


#: [rad] The least angle a waypoint round a group is set ahead of the robot's bearing from the group's
#: centre. From near the circle the tangent point is the robot's own bearing; a waypoint a fixed angle
#: ahead still leads it round (and out) instead of through the members beside it.
ORBIT_STEP: float = np.radians(35.0)
#: [rad] When the two ways round differ by less than twice this (the goal almost opposite the robot),
#: the way already taken is kept: the bearings are noisy, and switching sides there sent the robot back
#: and forth into a member (JoinGroup development seed 700012).
ORBIT_HYSTERESIS: float = np.radians(30.0)


def _bearings(goal: np.ndarray, center: np.ndarray) -> tuple[float, float, float]:
    """The robot's (origin's) bearing from ``center``, its distance [m], and the goal's bearing minus it [rad]."""
    robot = -np.asarray(center, dtype=np.float64)
    robot_angle = float(np.arctan2(robot[1], robot[0]))
    to_goal = np.asarray(goal, dtype=np.float64) - center
    delta = float(wrap_angle(np.arctan2(to_goal[1], to_goal[0]) - robot_angle))
    return robot_angle, float(np.linalg.norm(robot)), delta


class OrbitSide:
    """The way round a group's circle, kept across control steps: +1 anticlockwise, -1 clockwise, 0 none yet."""

    def __init__(self) -> None:
        self.turn = 0.0

    def choose(self, goal: np.ndarray, center: np.ndarray) -> float:
        """The way round ``center`` [m] from the robot to ``goal`` [m] (robot frame): +1 or -1, remembered.

        The shorter way, unless the two ways are within :data:`ORBIT_HYSTERESIS` of each other and a way
        was taken before: then that way.
        """
        _, _, delta = _bearings(goal, center)
        if not (self.turn and abs(delta) > np.pi - ORBIT_HYSTERESIS):
            self.turn = 1.0 if delta >= 0.0 else -1.0
        return self.turn


def orbit_point(goal: np.ndarray, center: np.ndarray, radius: float, turn: float) -> np.ndarray:
    """The next waypoint (2,) round a circle of ``radius`` [m] about ``center`` towards ``goal``, robot frame.

    From outside the circle it is the tangent point on the ``turn`` side (+1 anticlockwise), at least
    :data:`ORBIT_STEP` ahead of the robot's bearing; from inside, the point ``ORBIT_STEP`` ahead on the
    circle (out and round). Never past the goal's bearing: the last waypoint is the circle's point on the
    way to the goal, from where the straight route clears the group.
    """
    robot_angle, distance, delta = _bearings(goal, center)
    travel = abs(delta) if delta * turn >= 0.0 else 2.0 * np.pi - abs(delta)
    tangent = float(np.arccos(min(1.0, radius / max(distance, 1e-9))))
    angle = robot_angle + turn * min(max(tangent, ORBIT_STEP), travel)
    return np.asarray(center, dtype=np.float64) + radius * np.array([np.cos(angle), np.sin(angle)])


def _social_detours(goal: np.ndarray, zones: Sequence[PerceivedZone], groups: Sequence[PerceivedGroup],
                    queue: np.ndarray | None, scan_points: np.ndarray, config: RouteConfig,
                    orbit: OrbitSide | None) -> Iterator[np.ndarray]:
    """Detour points (2,) for the zones, O-spaces and the queue the straight route conflicts with, in order."""
    clearance = config.detour_clearance
    for polygon, obj, person in zones:
        if _segment_hits_polygon(goal, polygon, config.detour_samples):
            away = person - obj
            yield person + clearance * away / max(float(np.linalg.norm(away)), 1e-9)
    for group in groups:
        closest, dist = closest_point_on_segments(group.center[None], np.array([[np.zeros(2), goal]]))
        if dist[0] >= group.radius + clearance / 2:
            continue
        if orbit is not None:
            yield orbit_point(goal, group.center, group.radius + clearance, orbit.choose(goal, group.center))
            continue
        side = closest[0] - group.center
        if np.linalg.norm(side) < 1e-6:
            side = np.array([-goal[1], goal[0]])
        yield group.center + (group.radius + clearance) * side / np.linalg.norm(side)
    if queue is not None and len(queue) >= 2:
        order = np.argsort(queue @ queue_axis(queue))
        line = queue[order]
        crossing = segments_intersect(np.zeros(2), goal, line[:-1], line[1:])
        if np.any(crossing):
            axis = (line[-1] - line[0]) / max(float(np.linalg.norm(line[-1] - line[0])), 1e-9)
            ends = np.array([line[0] - clearance * axis, line[-1] + clearance * axis])
            yield ends[int(np.argmax([_clearance(e, scan_points) for e in ends]))]


def round_standing(goal: np.ndarray, standing: np.ndarray, config: RouteConfig = DEFAULT_ROUTE) -> np.ndarray:
    """The detour beside the nearest standing person (P, 2) the straight route passes too closely, or the goal."""
    closest, dist = closest_point_on_segments(standing, np.array([[np.zeros(2), goal]]))
    ahead = standing @ goal > 0.0
    blocking = (ahead & (dist < config.standing_pass)
                & (np.linalg.norm(standing - goal, axis=1) > config.standing_goal))
    if not np.any(blocking):
        return goal
    k = np.flatnonzero(blocking)[np.argmin(np.linalg.norm(standing[blocking], axis=1))]
    side = closest[k] - standing[k]
    if np.linalg.norm(side) < 1e-6:  # dead ahead: pass on the right, as in a corridor
        side = np.array([goal[1], -goal[0]])
    return standing[k] + config.detour_clearance * side / np.linalg.norm(side)


def free_lengths(points: np.ndarray, headings: np.ndarray, half_width: float, cap: float) -> np.ndarray:
    """Free length [m] along each heading (K,) [rad] of a corridor ``2 * half_width`` wide from the origin.

    ``free_k = min(cap, min{ p . u_k : p . u_k > 0, |p x u_k| < half_width })`` over the points (M, 2),
    ``u_k = (cos h_k, sin h_k)``: the distance to the first point inside the corridor.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    u = np.stack([np.cos(headings), np.sin(headings)], axis=1)  # (K, 2)
    along = pts @ u.T  # (M, K)
    across = pts[:, :1] * u[:, 1] - pts[:, 1:] * u[:, 0]
    inside = (along > 0.0) & (np.abs(across) < half_width)
    return np.minimum(np.where(inside, along, cap).min(axis=0, initial=cap), cap)


def round_obstacles(target: np.ndarray, scan_points: np.ndarray, config: RouteConfig = DEFAULT_ROUTE) -> np.ndarray:
    """``target``, or a waypoint along the nearest free heading when the scan blocks the straight route.

    The local planner cannot see round a box between the robot and the goal (it stops in front of it,
    every turn worsening the goal heading): the route is blocked when :func:`free_lengths` along the
    target's bearing is shorter than ``min(|target|, lookahead)``; then the waypoint lies ``gap_free``
    along the heading nearest that bearing with ``gap_free`` free, of ``gap_headings`` round the robot
    (ties: the right one).

    Args:
        target: (2,) point the route heads for [m], robot frame.
        scan_points: (M, 2) laser points without people's legs [m].
        config: The route constants.
    """
    dist = float(np.linalg.norm(target))
    need = min(dist, config.lookahead)
    bearing = float(np.arctan2(target[1], target[0]))
    if dist < 1e-6 or free_lengths(scan_points, np.array([bearing]), config.half_width, need)[0] >= need:
        return target
    steps = np.arange(1, config.gap_headings // 2 + 1)
    offsets = np.stack([-steps, steps], axis=1).reshape(-1) * (2.0 * np.pi / config.gap_headings)  # right first
    headings = bearing + offsets
    free = free_lengths(scan_points, headings, config.half_width, config.gap_free)
    ok = np.flatnonzero(free >= config.gap_free)
    if not len(ok):
        return target
    h = headings[ok[0]]
    return config.gap_free * np.array([np.cos(h), np.sin(h)])


def without_legs(points: np.ndarray, people: np.ndarray, leg_radius: float) -> np.ndarray:
    """Scan points (M, 2) farther than ``leg_radius`` [m] from every tracked person (P, 2)."""
    if not len(people) or not len(points):
        return points
    d2 = ((points[:, None, :] - people[None, :, :]) ** 2).sum(axis=-1)
    return points[d2.min(axis=1) > leg_radius**2]


class SocialApproach:
    """The approach to a social goal: staging point, final turn on the spot, stall escape.

    A person joining a group walks up to it from outside its circle, a person joining a queue from
    behind it: the robot heads for a staging point ``stage_distance`` out along the goal's facing
    direction until it is within ``stage_radius`` of it (or nearer the goal than the staging distance),
    then for the goal itself. Within ``arrival_radius`` of the goal it stops and turns to the goal's
    heading. After ``stall_steps`` planned control steps slower than ``stall_speed`` towards a social
    goal, its final heading is dropped for ``escape_steps`` steps (the target becomes a plain point).

    Args:
        config: ``usan.yaml``'s ``approach`` section.
    """

    def __init__(self, config: ApproachConfig | None = None) -> None:
        self.config = config or ApproachConfig()
        self.reset()

    def reset(self) -> None:
        """A new episode: not staged, no stall."""
        self.staged = False
        self.stalled_steps = 0
        self.escape_steps = 0

    def target(self, social: np.ndarray) -> np.ndarray:
        """The staging point in front of the social goal (3,) until reached, then the social goal itself."""
        cfg = self.config
        facing = np.array([np.cos(social[2]), np.sin(social[2])])
        stage = social[:2] - cfg.stage_distance * facing
        if not self.staged and (np.linalg.norm(stage) < cfg.stage_radius
                                or np.linalg.norm(social[:2]) < cfg.stage_distance):
            self.staged = True
        if self.staged:
            return social
        return np.array([stage[0], stage[1], social[2]])

    def arrived(self, social: np.ndarray) -> bool:
        """Whether the robot stands at the social goal (3,) (within ``arrival_radius``)."""
        return bool(np.linalg.norm(social[:2]) < self.config.arrival_radius)

    def arrival_turn(self, social: np.ndarray, omega_max: float) -> float:
        """The turn rate [rad/s] towards the social goal's heading, on the spot."""
        return float(np.clip(self.config.arrival_turn_gain * wrap_angle(social[2]), -omega_max, omega_max))

    def take_escape_step(self) -> bool:
        """Whether this step escapes a stall (counting it off)."""
        if self.escape_steps <= 0:
            return False
        self.escape_steps -= 1
        return True

    def update_stall(self, speed: float, has_social_goal: bool) -> None:
        """Count planned steps below ``stall_speed`` [m/s] towards a social goal; escape after ``stall_steps``."""
        cfg = self.config
        stalled = has_social_goal and abs(speed) < cfg.stall_speed and self.escape_steps == 0
        self.stalled_steps = self.stalled_steps + 1 if stalled else 0
        if self.stalled_steps >= cfg.stall_steps:
            self.stalled_steps, self.escape_steps = 0, cfg.escape_steps


class RouteStage:
    """The route stage: the social approach, the detours and obstacle rounding of one step.

    Args:
        route: ``usan.yaml``'s ``route`` section.
        approach: ``usan.yaml``'s ``approach`` section.
        social_detours: Detours round activity zones, O-spaces, queues, standing people and (on the way to a
            staging point) a group's circle; False is the ablation without them: the route is the straight
            line to the goal or the social target, with boxes still rounded.
    """

    def __init__(self, route: RouteConfig | None = None, approach: ApproachConfig | None = None,
                 social_detours: bool = True) -> None:
        self.config = route or RouteConfig()
        self.approach = SocialApproach(approach)
        self.social_detours = social_detours
        self.reset()

    def reset(self) -> None:
        """A new episode."""
        self.approach.reset()
        self.orbit = OrbitSide()

    def plan(self, percept: Percept, social: np.ndarray | None, objectives: Collection[str]) -> Route:
        """The route to the social goal (3,) or, without one, to the goal, given the selected objectives."""
        cfg = self.config
        groups = [] if percept.o_space is None else [percept.o_space]
        target = None if social is None else self.approach.target(social)
        if target is not None and not self.approach.staged and self.social_detours:
            # On the way to the staging point, go round the group's circle and its members, not through.
            point = detour(target[:2], [], groups, None, percept.scan_points, standing=percept.people, config=cfg,
                           orbit=self.orbit)
            target = np.array([point[0], point[1], target[2]])
        if target is not None:  # the planner drives to the social goal itself (see navigation_target)
            return Route(waypoint=target[:2], target=target)
        people = percept.people
        if not self.social_detours:
            return Route(waypoint=round_obstacles(percept.goal, without_legs(percept.scan_points, people,
                                                                             cfg.leg_radius), cfg), target=None)
        queue = percept.group_members if percept.group_context is Context.QUEUE else None
        standing = people[np.hypot(*percept.velocities.T) < cfg.standing_speed] if len(people) else None
        zones = percept.zones if "activity_space" in objectives else []
        waypoint = detour(percept.goal, zones, groups if "o_space" in objectives else [], queue,
                          percept.scan_points, standing=standing, config=cfg)
        return Route(waypoint=round_obstacles(waypoint, without_legs(percept.scan_points, people, cfg.leg_radius),
                                              cfg), target=None)
