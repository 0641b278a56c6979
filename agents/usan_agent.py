"""The USAN agent: context perception -> objective selection -> PaCcET local planner (DESIGN section 3).

``UsanAgent.predict(obs)`` has the Stable-Baselines3 signature and uses observations only:

* the robot camera -> the paper's CNN -> rolling mean -> visual context (art gallery / hallway /
  vending machine / other), run every ``cnn_every`` steps;
* tracked people -> grouping -> circularity and linearity -> linear SVM -> queue / O-formation;
* camera detections + laser -> artwork / vending machine positions -> activity zones;
* the sensed contexts -> :class:`ObjectiveSelector` -> cardinal objectives (+ a social goal from geometry
  when the goal is a group or a queue) -> :class:`PaccetPlanner`.

``context_source="oracle"`` replaces the two classifiers' labels by the ground truth that the runner
passes through :meth:`observe_info` (the ablation); the geometry still comes from observations.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from usan_gym.geometry import (
    closest_point_on_segments,
    frame_to_world,
    points_in_polygon,
    segments_intersect,
    world_to_frame,
    wrap_angle,
)
from usan_gym.types import VISUAL_CONTEXTS, Context, RobotLimits

from .context_cnn import ContextClassifier
from .formation import FormationClassifier, group_people
from .localization import ObjectTracker, integrate_odometry
from .planner import DWA_OBJECTIVES, DWA_WEIGHTS, PaccetPlanner, PlanRecord
from .scene import Group, Scene, estimate_corridor, scan_to_points
from .selector import ObjectiveSelector, Selection, SelectorConfig, load_selector_config
from .social_goals import group_join_pose, queue_axis, queue_join_point

SCAN_FOV = np.radians(270.0)
SCAN_RANGE = 10.0
#: Half widths of an activity zone at the attended object and at the person [m].
ZONE_HALF_OBJECT, ZONE_HALF_PERSON = 0.7, 0.45
#: A person within this distance of a detected object attends to it [m].
ATTENDING_DISTANCE = 3.2
#: Final approach to a social goal: within this distance, stop and turn to the goal heading [m].
ARRIVAL_RADIUS = 0.3
ARRIVAL_TURN_GAIN = 2.0
#: A social goal is approached through a staging point this far out along its facing direction (from
#: outside the group's circle, from behind the queue), as a person would; reached within STAGE_RADIUS [m].
STAGE_DISTANCE, STAGE_RADIUS = 1.0, 0.45
#: Detours pass this far beyond a person / a group's circle / a queue's end [m]; route samples.
DETOUR_CLEARANCE, DETOUR_SAMPLES = 1.2, 50
#: A detour point this close to the robot is reached [m]: the route goes on to the goal (or the next
#: conflict), else a zone whose person stands still keeps the robot parked on its detour point.
DETOUR_REACHED = 0.5
#: A person slower than this stands [m/s]; a route passing a standing person's centre closer than
#: STANDING_PASS [m] goes round them, unless the goal is within STANDING_GOAL [m] of them.
STANDING_SPEED, STANDING_PASS, STANDING_GOAL = 0.2, 0.9, 1.0
#: Route check against the laser: the straight route is blocked when a scan point (people's legs left
#: out) lies within ROUTE_HALF_WIDTH [m] of it in the first ROUTE_LOOKAHEAD [m]; the detour then heads
#: along the heading nearest the route's that has GAP_FREE [m] free, of GAP_HEADINGS around the robot.
ROUTE_HALF_WIDTH, ROUTE_LOOKAHEAD, GAP_FREE, GAP_HEADINGS = 0.4, 2.0, 1.5, 72
#: Scan points this close to a tracked person are that person's legs [m].
LEG_RADIUS = 0.45
#: Stall escape: after STALL_STEPS planned control steps slower than STALL_SPEED [m/s] on the way to a
#: social goal, its final heading is dropped for ESCAPE_STEPS steps (the target becomes a plain point).
STALL_SPEED, STALL_STEPS, ESCAPE_STEPS = 0.05, 20, 20


def _segment_hits_polygon(goal: np.ndarray, polygon: np.ndarray) -> bool:
    """Whether the straight route origin -> goal enters ``polygon`` (robot frame)."""
    line = np.linspace(np.zeros(2), goal, DETOUR_SAMPLES)
    return bool(points_in_polygon(line, polygon).any())


def _clearance(point: np.ndarray, scan_points: np.ndarray) -> float:
    return float(np.min(np.linalg.norm(scan_points - point, axis=1))) if len(scan_points) else np.inf


def detour(goal: np.ndarray, zones: list[tuple[np.ndarray, np.ndarray, np.ndarray]], groups: list[Group],
           queue: np.ndarray | None, scan_points: np.ndarray, standing: np.ndarray | None = None) -> np.ndarray:
    """The point to head for: the goal, or a detour round what the straight route would cut through.

    The local planner sees 1.7 s ahead; a social cost it meets that late can only be crossed. Like the
    global planner over a social costmap in the paper's ROS stack, the route is checked first, all in the
    robot frame: through an activity zone -> behind its person (``DETOUR_CLEARANCE`` past the person, away
    from the object); through an O-space -> round the group's circle on the near side; across a queue
    (the polyline of its members) -> round the end with more free space; past a standing person closer
    than ``STANDING_PASS`` -> ``DETOUR_CLEARANCE`` beside them on the near side (the planner's personal
    space cost ranks below the goal, so without this a person standing on the route is pushed against,
    and the robot stalls there). The first conflict whose detour point is not reached yet (farther than
    ``DETOUR_REACHED``) is taken.

    Args:
        goal: (2,) goal [m].
        zones: (polygon, object point, person point) per activity zone.
        groups: O-spaces.
        queue: (n, 2) members of a sensed queue that is not being joined, or None.
        scan_points: (M, 2) laser points, to prefer the open end of a queue.
        standing: (P, 2) standing people (None: none), nearest first or in any order.
    """
    point = next((p for p in _social_detours(goal, zones, groups, queue, scan_points)
                  if np.linalg.norm(p) >= DETOUR_REACHED), None)
    if point is not None:
        return point
    if standing is not None and len(standing):
        return _round_standing(goal, np.asarray(standing, dtype=np.float64).reshape(-1, 2))
    return goal


def _social_detours(goal: np.ndarray, zones: list[tuple[np.ndarray, np.ndarray, np.ndarray]], groups: list[Group],
                    queue: np.ndarray | None, scan_points: np.ndarray) -> Iterator[np.ndarray]:
    """Detour points (2,) for the zones, O-spaces and the queue the straight route conflicts with, in order."""
    for polygon, obj, person in zones:
        if _segment_hits_polygon(goal, polygon):
            away = person - obj
            yield person + DETOUR_CLEARANCE * away / max(float(np.linalg.norm(away)), 1e-9)
    for group in groups:
        closest, dist = closest_point_on_segments(group.center[None], np.array([[np.zeros(2), goal]]))
        if dist[0] < group.radius + DETOUR_CLEARANCE / 2:
            side = closest[0] - group.center
            if np.linalg.norm(side) < 1e-6:
                side = np.array([-goal[1], goal[0]])
            yield group.center + (group.radius + DETOUR_CLEARANCE) * side / np.linalg.norm(side)
    if queue is not None and len(queue) >= 2:
        order = np.argsort(queue @ queue_axis(queue))
        line = queue[order]
        crossing = segments_intersect(np.zeros(2), goal, line[:-1], line[1:])
        if np.any(crossing):
            axis = (line[-1] - line[0]) / max(float(np.linalg.norm(line[-1] - line[0])), 1e-9)
            ends = np.array([line[0] - DETOUR_CLEARANCE * axis, line[-1] + DETOUR_CLEARANCE * axis])
            yield ends[int(np.argmax([_clearance(e, scan_points) for e in ends]))]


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


def round_obstacles(target: np.ndarray, scan_points: np.ndarray) -> np.ndarray:
    """``target``, or a waypoint along the nearest free heading when the scan blocks the straight route.

    The local planner cannot see round a box between the robot and the goal (it stops in front of it,
    every turn worsening the goal heading): the route is blocked when :func:`free_lengths` along the
    target's bearing is shorter than ``min(|target|, ROUTE_LOOKAHEAD)``; then the waypoint lies
    ``GAP_FREE`` along the heading nearest that bearing with ``GAP_FREE`` free (ties: the right one).

    Args:
        target: (2,) point the route heads for [m], robot frame.
        scan_points: (M, 2) laser points without people's legs [m].
    """
    dist = float(np.linalg.norm(target))
    need = min(dist, ROUTE_LOOKAHEAD)
    bearing = float(np.arctan2(target[1], target[0]))
    if dist < 1e-6 or free_lengths(scan_points, np.array([bearing]), ROUTE_HALF_WIDTH, need)[0] >= need:
        return target
    steps = np.arange(1, GAP_HEADINGS // 2 + 1)
    offsets = np.stack([-steps, steps], axis=1).reshape(-1) * (2.0 * np.pi / GAP_HEADINGS)  # right first
    headings = bearing + offsets
    free = free_lengths(scan_points, headings, ROUTE_HALF_WIDTH, GAP_FREE)
    ok = np.flatnonzero(free >= GAP_FREE)
    if not len(ok):
        return target
    h = headings[ok[0]]
    return GAP_FREE * np.array([np.cos(h), np.sin(h)])


def _without_legs(points: np.ndarray, people: np.ndarray) -> np.ndarray:
    """Scan points (M, 2) farther than ``LEG_RADIUS`` from every tracked person (P, 2)."""
    if not len(people) or not len(points):
        return points
    d2 = ((points[:, None, :] - people[None, :, :]) ** 2).sum(axis=-1)
    return points[d2.min(axis=1) > LEG_RADIUS**2]


def _round_standing(goal: np.ndarray, standing: np.ndarray) -> np.ndarray:
    """The detour beside the nearest standing person the straight route passes too closely, or the goal."""
    closest, dist = closest_point_on_segments(standing, np.array([[np.zeros(2), goal]]))
    ahead = standing @ goal > 0.0
    blocking = ahead & (dist < STANDING_PASS) & (np.linalg.norm(standing - goal, axis=1) > STANDING_GOAL)
    if not np.any(blocking):
        return goal
    k = np.flatnonzero(blocking)[np.argmin(np.linalg.norm(standing[blocking], axis=1))]
    side = closest[k] - standing[k]
    if np.linalg.norm(side) < 1e-6:  # dead ahead: pass on the right, as in a corridor
        side = np.array([goal[1], -goal[0]])
    return standing[k] + DETOUR_CLEARANCE * side / np.linalg.norm(side)


class SocialGoalFilter:
    """Holds a social goal steady in the odometry frame against tracker flicker.

    A group seen partly (a missed member, an occlusion) gives a goal that jumps. New estimates within
    ``JUMP`` of the held goal are blended in (exponential average, rate ``ALPHA``); a jump is accepted
    only after ``CONFIRM`` consecutive estimates agree on it. Without an estimate the goal is held, for
    at most ``MISSING`` updates in a row: a queue that has dissolved (everyone served) must not keep
    the robot waiting at its old tail.
    """

    ALPHA, JUMP, CONFIRM, MISSING = 0.3, 0.8, 5, 50

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the goal (a new episode)."""
        self.goal: np.ndarray | None = None  # (x, y, yaw) in the odometry frame
        self._pending: np.ndarray | None = None
        self._count = 0
        self._missing = 0

    def update(self, estimate: np.ndarray | None, odom: np.ndarray) -> np.ndarray | None:
        """Blend ``estimate`` (robot frame, or None) in; return the held goal in the robot frame."""
        self._missing = 0 if estimate is not None else self._missing + 1
        if self._missing >= self.MISSING:
            self.reset()
        if estimate is not None:
            new = np.array([*frame_to_world(estimate[:2], odom), float(wrap_angle(estimate[2] + odom[2]))])
            if self.goal is None:
                self.goal = new
            elif np.linalg.norm(new[:2] - self.goal[:2]) < self.JUMP:
                self._pending, self._count = None, 0
                self.goal[:2] += self.ALPHA * (new[:2] - self.goal[:2])
                self.goal[2] = float(wrap_angle(self.goal[2] + self.ALPHA * wrap_angle(new[2] - self.goal[2])))
            else:
                same = self._pending is not None and np.linalg.norm(new[:2] - self._pending[:2]) < self.JUMP / 2
                self._pending, self._count = new, (self._count + 1 if same else 1)
                if self._count >= self.CONFIRM:
                    self.goal, self._pending, self._count = new, None, 0
        if self.goal is None:
            return None
        local = world_to_frame(self.goal[:2], odom)
        return np.array([local[0], local[1], float(wrap_angle(self.goal[2] - odom[2]))])


def goal_point(goal_obs: np.ndarray) -> np.ndarray:
    """(distance [m], bearing [rad]) -> robot-frame point (2,)."""
    d, b = float(goal_obs[0]), float(goal_obs[1])
    return np.array([d * np.cos(b), d * np.sin(b)])


def tracked_people(obs: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Positions (P, 2) and velocities (P, 2) of the valid tracker rows."""
    if "people" not in obs:
        return np.zeros((0, 2)), np.zeros((0, 2))
    rows = np.asarray(obs["people"], dtype=np.float64)[np.asarray(obs["people_mask"]).astype(bool)]
    return rows[:, 0:2], rows[:, 2:4]


def activity_zone(object_xy: np.ndarray, person_xy: np.ndarray) -> np.ndarray:
    """Trapezoid (4, 2) from an attended object to the person attending it (robot frame) [m]."""
    d = person_xy - object_xy
    n = d / max(float(np.linalg.norm(d)), 1e-9)
    u = np.array([-n[1], n[0]])
    return np.array([object_xy - ZONE_HALF_OBJECT * u, object_xy + ZONE_HALF_OBJECT * u,
                     person_xy + ZONE_HALF_PERSON * u, person_xy - ZONE_HALF_PERSON * u])


class UsanAgent:
    """Unified socially-aware navigation (see module docstring).

    Args:
        limits: The robot's limits (shared with the env).
        config: The objective table (default: ``configs/agents/usan.yaml``).
        context_source: "perceived" (CNN + SVM) or "oracle" (ground-truth labels via :meth:`observe_info`).
        method: "paccet" or "weighted_sum" (ablation).
        all_objectives: Every objective on in every context (ablation).
        context_classifier: A visual classifier with ``predict(image) -> (Context, probs)`` and ``reset()``;
            default: the shipped CNN.
        formation_classifier: Default: the shipped SVM.
    """

    def __init__(self, limits: RobotLimits | None = None, config: SelectorConfig | None = None,
                 context_source: str = "perceived", method: str = "paccet", all_objectives: bool = False,
                 context_classifier: Any = None, formation_classifier: FormationClassifier | None = None) -> None:
        if context_source not in ("perceived", "oracle"):
            raise ValueError(f"context_source must be 'perceived' or 'oracle', got {context_source!r}")
        if method not in ("paccet", "weighted_sum"):
            raise ValueError(f"method must be 'paccet' or 'weighted_sum', got {method!r}")
        self.limits = limits or RobotLimits()
        self.config = config or load_selector_config()
        self.context_source = context_source
        self.method = method
        self.selector = ObjectiveSelector(self.config, all_objectives=all_objectives)
        # No reversing: the laser does not see behind the robot.
        self.planner = PaccetPlanner(self.limits, allow_reverse=False)
        if context_classifier is None and context_source == "perceived":

            perception = self.config.perception
            context_classifier = ContextClassifier.pretrained(window=perception.smoothing_window,
                                                              hold=perception.label_hold)
        self.context_classifier = context_classifier
        self.formation = formation_classifier or FormationClassifier.pretrained()
        self.objects = ObjectTracker(dt=self.limits.dt)
        self._info: Mapping[str, Any] = {}
        self.reset()

    @classmethod
    def pretrained(cls, **kwargs: Any) -> UsanAgent:
        """The agent with the shipped CNN and SVM (keyword arguments as the constructor's)."""
        return cls(**kwargs)

    # ------------------------------------------------------------------ episode hooks
    def reset(self) -> None:
        """Forget the episode: smoothing window, tracked objects, step counter."""
        if self.context_classifier is not None:
            self.context_classifier.reset()
        self.selector.reset()
        self.objects.reset()
        self._step = 0
        self._visual = (Context.OTHER, 0.0, np.full(4, 0.25))
        self._last: dict[str, Any] = {}
        self._info = {}
        self._staged = False
        self._stalled_steps = 0
        self._escape_steps = 0
        self._odom = np.zeros(3)
        self._social = SocialGoalFilter()

    def observe_info(self, info: Mapping[str, Any]) -> None:
        """Ground-truth labels for the oracle ablation (ignored by the perceived agent)."""
        self._info = info

    def step_trace(self) -> dict[str, Any]:
        """The last decision, JSON-ready: objectives, perceived contexts, probabilities, fallback."""
        return dict(self._last)

    # ------------------------------------------------------------------ perception
    def _visual_context(self, obs: Mapping[str, np.ndarray]) -> tuple[Context, float, np.ndarray]:
        if self.context_source == "oracle":
            ctx = Context(self._info.get("visual_context", Context.OTHER.value))
            return ctx, 1.0, np.eye(len(VISUAL_CONTEXTS))[VISUAL_CONTEXTS.index(ctx)]
        if self._step % self.config.perception.cnn_every == 0 and "image" in obs:
            ctx, probs = self.context_classifier.predict(np.asarray(obs["image"]))
            self._visual = (ctx, float(np.max(probs)), np.asarray(probs, dtype=np.float64))
        return self._visual

    def _group_context(self, positions: np.ndarray) -> tuple[Context | None, np.ndarray | None, float]:
        """The largest sensed group, its context (queue / o_formation) and the SVM's confidence."""
        th = self.config.thresholds
        groups = [g for g in group_people(positions, th.group_link_distance) if len(g) >= th.min_group_size]
        if not groups:
            return None, None, 0.0
        members = positions[max(groups, key=len)]
        label, confidence = self.formation.decision(members)
        if self.context_source == "oracle":
            truth = self._info.get("context")
            return (Context(truth) if truth in ("queue", "o_formation") else None), members, 1.0
        if confidence < th.formation_confidence:
            return None, members, confidence
        return Context(label), members, confidence

    def _activity_zones(self, obs: Mapping[str, np.ndarray], people: np.ndarray
                        ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(zone polygon, object point, person point) for every tracked object someone attends to."""
        if "detections" not in obs or "scan" not in obs:
            return []
        objects = self.objects.update_from_observation(obs)
        if not objects or len(people) == 0:
            return []
        points = np.array([obj.point for obj in objects])
        d = np.linalg.norm(points[:, None, :] - people[None, :, :], axis=2)  # (objects, people)
        nearest = np.argmin(d, axis=1)
        attended = d[np.arange(len(points)), nearest] <= ATTENDING_DISTANCE
        return [(activity_zone(points[i], people[nearest[i]]), points[i], people[nearest[i]])
                for i in np.flatnonzero(attended)]

    # ------------------------------------------------------------------ decision
    def _scene(self, obs: Mapping[str, np.ndarray], visual: Context, confidence: float, group_ctx: Context | None,
               members: np.ndarray | None) -> tuple[Scene, np.ndarray | None, Selection]:
        """The planner's scene, the social goal (robot frame) and the selected objectives.

        The route-level detours follow the selection like the objectives do: round activity zones only
        when ``activity_space`` is on, round O-spaces only when ``o_space`` is on, round a queue only in
        the queue context; so a context the classifiers miss costs its social behaviour.
        """
        scan = np.asarray(obs["scan"], dtype=np.float64)
        points = scan_to_points(scan, SCAN_FOV, SCAN_RANGE)
        goal = goal_point(obs["goal"])
        people, velocities = tracked_people(obs)
        social = None
        groups: list[Group] = []
        th = self.config.thresholds
        if group_ctx is Context.O_FORMATION and members is not None:
            center = members.mean(axis=0)
            groups.append(Group(center, float(np.mean(np.linalg.norm(members - center, axis=1)))))
            if np.linalg.norm(goal - center) <= th.join_goal_distance:
                social = np.asarray(group_join_pose(members), dtype=np.float64)
        elif group_ctx is Context.QUEUE and members is not None:
            near_head = np.min(np.linalg.norm(members - goal, axis=1))
            if near_head <= th.join_goal_distance:
                social = np.asarray(queue_join_point(members, goal), dtype=np.float64)
        social = self._social.update(social, self._odom)
        zones = self._activity_zones(obs, people)
        selection = self.selector.select(visual, confidence, group_ctx, has_social_goal=social is not None,
                                         has_activity_zone=bool(zones))
        on = set(selection.objectives)
        target = None if social is None else self._staged_target(social)
        if target is not None and not self._staged:
            # On the way to the staging point, go round the group's circle and its members, not through.
            waypoint = detour(target[:2], [], groups, None, points, standing=people)
            target = np.array([waypoint[0], waypoint[1], target[2]])
        queue = members if group_ctx is Context.QUEUE and social is None else None
        standing = people[np.hypot(*velocities.T) < STANDING_SPEED] if len(people) else None
        if target is not None:  # the planner drives to the social goal itself (see navigation_target)
            route = target[:2]
        else:
            route = round_obstacles(
                detour(goal, zones if "activity_space" in on else [], groups if "o_space" in on else [], queue,
                       points, standing=standing), _without_legs(points, people))
        scene = Scene(
            scan_points=points, goal=route,
            people_positions=people, people_velocities=velocities, social_goal=target,
            activity_zones=[z for z, _, _ in zones],
            corridor=estimate_corridor(points, goal) if "right_side" in on else None, groups=groups,
        )
        return scene, social, selection

    def _staged_target(self, social: np.ndarray) -> np.ndarray:
        """The staging point in front of the social goal until reached, then the social goal itself."""
        facing = np.array([np.cos(social[2]), np.sin(social[2])])
        stage = social[:2] - STAGE_DISTANCE * facing
        if not self._staged and (np.linalg.norm(stage) < STAGE_RADIUS or np.linalg.norm(social[:2]) < STAGE_DISTANCE):
            self._staged = True
        if self._staged:
            return social
        return np.array([stage[0], stage[1], social[2]])

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision: the normalized action (2,) float32 and the unchanged ``state``."""
        if episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0]) and self._step > 0:
            self.reset()
        for key in ("scan", "goal", "velocity"):
            if key not in observation:
                raise ValueError(f"UsanAgent needs the '{key}' observation (got {sorted(observation)})")
        velocity = np.asarray(observation["velocity"], dtype=np.float64)
        if self._step > 0:  # the velocity observed now is what moved the robot since the last decision
            self._odom = integrate_odometry(self._odom, float(velocity[0]), float(velocity[1]), self.limits.dt)
        visual, confidence, probs = self._visual_context(observation)
        people, _ = tracked_people(observation)
        group_ctx, members, group_conf = self._group_context(people)
        scene, social, selection = self._scene(observation, visual, confidence, group_ctx, members)
        action, plan = self._act(scene, velocity, selection.objectives, selection.weights, social)
        self._last = {
            "objectives": list(selection.objectives), "visual": selection.visual_context.value,
            "group": None if group_ctx is None else group_ctx.value, "group_confidence": group_conf,
            "probs": [float(p) for p in probs], "fallback": bool(plan is not None and plan.fallback),
        }
        self._step += 1
        return action, state

    def _act(self, scene: Scene, velocity: np.ndarray, objectives: tuple[str, ...], weights: dict[str, float],
             social: np.ndarray | None) -> tuple[np.ndarray, PlanRecord | None]:
        if social is not None and np.linalg.norm(social[:2]) < ARRIVAL_RADIUS:
            # Final approach: stand at the slot / the tail and face along the social goal's heading.
            omega = float(np.clip(ARRIVAL_TURN_GAIN * wrap_angle(social[2]), -self.limits.omega_max,
                                  self.limits.omega_max))
            return self.limits.normalize(0.0, omega), None
        if social is not None and self._escape_steps > 0:
            # Stalled facing the slot's heading with a person in the way: go for the point first.
            self._escape_steps -= 1
            scene = dataclasses.replace(scene, goal=scene.social_goal[:2], goal_yaw=None, social_goal=None)
            objectives = tuple(n for n in objectives if n != "social_goal")
        plan = self.planner.plan(scene, velocity, objectives, weights=weights, method=self.method)
        self._update_stall(float(velocity[0]), social is not None)
        return np.asarray(plan.action, dtype=np.float32), plan

    def _update_stall(self, speed: float, has_social_goal: bool) -> None:
        """Count planned steps below ``STALL_SPEED`` towards a social goal; start an escape after ``STALL_STEPS``."""
        stalled = has_social_goal and abs(speed) < STALL_SPEED and self._escape_steps == 0
        self._stalled_steps = self._stalled_steps + 1 if stalled else 0
        if self._stalled_steps >= STALL_STEPS:
            self._stalled_steps, self._escape_steps = 0, ESCAPE_STEPS


class DwaAgent:
    """The traditional local planner of DESIGN section 9.

    The same sampler and dynamic window as USAN, objectives goal + path + obstacle only, a weighted sum
    with ROS base_local_planner's biases (path 0.6, goal 0.8, obstacle 0.01). It takes the goal
    literally and knows nothing social.
    """

    def __init__(self, limits: RobotLimits | None = None) -> None:
        self.limits = limits or RobotLimits()
        self.planner = PaccetPlanner(self.limits, predict_people=False, allow_reverse=False)

    def reset(self) -> None:
        """Nothing to forget."""

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision: the normalized action (2,) float32 and the unchanged ``state``."""
        scan = np.asarray(observation["scan"], dtype=np.float64)
        scene = Scene(scan_points=scan_to_points(scan, SCAN_FOV, SCAN_RANGE), goal=goal_point(observation["goal"]))
        plan = self.planner.plan(scene, np.asarray(observation["velocity"], dtype=np.float64),
                                 DWA_OBJECTIVES, weights=DWA_WEIGHTS, method="weighted_sum")
        return np.asarray(plan.action, dtype=np.float32), state
