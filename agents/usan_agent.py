"""The USAN agent (docs/architecture.md, "Data flow"): five stages from an observation to an action.

``UsanAgent.predict(obs)`` has the Stable-Baselines3 signature, uses observations only, and runs the
paper's pipeline, one module per stage:

1. **perception** (:mod:`~usan_gym.agents.perception`): CNN visual context through the context filter
   (:mod:`~usan_gym.agents.context_filter`), formation groups via the
   SVM, object localization and activity zones -> a :class:`~usan_gym.agents.perception.Percept`;
2. **selection** (:mod:`~usan_gym.agents.selector`): the sensed contexts -> cardinal objectives and
   weights, a :class:`~usan_gym.agents.selector.Selection`;
3. **social goals** (:mod:`~usan_gym.agents.social_goals`): the join goal of a group or a queue at the
   goal, held by the :class:`~usan_gym.agents.social_goals.SocialGoalFilter`;
4. **route** (:mod:`~usan_gym.agents.route`): detours round social spaces, standing people and boxes,
   the staged approach to a social goal -> a :class:`~usan_gym.agents.route.Route`;
5. **planner** (:mod:`~usan_gym.agents.planner`): the dynamic window ranked by PaCcET -> (v, omega).

``context_source="oracle"`` replaces the two classifiers' labels by the ground truth that the runner
passes through :meth:`UsanAgent.observe_info` (the ablation); the geometry still comes from observations.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from typing import Any

import numpy as np

from usan_gym.agent import BaseAgent, SensorSpec
from usan_gym.types import RobotLimits

from .context_cnn import ContextClassifier
from .context_filter import ContextFilter, Doorway
from .formation import FormationClassifier
from .objectives import ObjectiveParams
from .perception import CONTEXT_SOURCES, Percept, Perception, VisualClassifier
from .planner import PlanRecord, TrajectoryPlanner
from .route import Route, RouteStage
from .scene import Scene, estimate_corridor
from .selector import ObjectiveSelector, Selection, load_selector_config
from .social_goals import SocialGoal, SocialGoals
from .usan_config import UsanConfig

#: The planner's ranking methods: PaCcET (USAN) or the weighted sum (an ablation).
METHODS: tuple[str, ...] = ("paccet", "weighted_sum")


def build_context_filter(config: UsanConfig, dt: float) -> ContextFilter:
    """The context filter of ``config.context_filter``, one frame per ``perception.cnn_every`` steps of ``dt`` [s]."""
    cf = config.context_filter
    doorway = None if cf.doorway is None else Doorway(cf.doorway.max_gap, cf.doorway.hold, cf.doorway.dwell_time)
    return ContextFilter(cf.confusion, config.perception.cnn_every * dt, cf.dwell_time, cf.floor, cf.evidence_weight,
                         cf.confidence_edges, doorway)


def build_scene(percept: Percept, route: Route, objectives: tuple[str, ...],
                goal_pass_radius: float | None = None) -> Scene:
    """The planner's scene: the percept's geometry, the route's waypoint and target.

    Every perceived activity zone and O-space is in the scene (an objective that is off ignores them);
    the corridor is estimated only when ``right_side`` is on; the waypoint is passed through within
    ``goal_pass_radius`` [m] (``route.goal_pass_radius``; None: stopped on).
    """
    return Scene(
        scan_points=percept.scan_points, goal=route.waypoint, people_positions=percept.people,
        people_velocities=percept.velocities, social_goal=route.target, goal_pass_radius=goal_pass_radius,
        activity_zones=[zone.polygon for zone in percept.zones],
        corridor=estimate_corridor(percept.scan_points, percept.goal) if "right_side" in objectives else None,
        groups=[] if percept.o_space is None else [percept.o_space],
    )


class UsanAgent(BaseAgent):
    """Unified socially-aware navigation (see the module docstring).

    Args:
        limits: The robot's limits (shared with the env).
        sensors: The robot's sensor geometry and control period (default: the robot's defaults).
        config: The objective table and tuning constants (default: ``configs/agents/usan.yaml``).
        context_source: "perceived" (CNN + SVM) or "oracle" (ground-truth labels via :meth:`observe_info`).
        method: "paccet" or "weighted_sum" (ablation).
        selection: The objective selection or one of its ablations: "context" (the paper's), "all_objectives",
            "no_social", "fixed" or "shuffled" (:class:`~usan_gym.agents.selector.ObjectiveSelector`).
        social_detours: Route-level detours round social spaces, standing people and queues (False: the
            ablation without them; obstacles are still rounded and social goals still approached).
        context_classifier: A visual classifier with ``predict(image) -> (Context, probs)`` and ``reset()``;
            default: the shipped CNN through the context filter of ``config.context_filter``.
        formation_classifier: Default: the shipped SVM.
    """

    def __init__(self, limits: RobotLimits | None = None, sensors: SensorSpec | None = None,
                 config: UsanConfig | None = None, context_source: str = "perceived", method: str = "paccet",
                 selection: str = "context", social_detours: bool = True,
                 context_classifier: VisualClassifier | None = None,
                 formation_classifier: FormationClassifier | None = None) -> None:
        if context_source not in CONTEXT_SOURCES:
            raise ValueError(f"context_source must be 'perceived' or 'oracle', got {context_source!r}")
        if method not in METHODS:
            raise ValueError(f"method must be 'paccet' or 'weighted_sum', got {method!r}")
        self.limits = limits or RobotLimits()
        self.sensors = sensors or SensorSpec()
        self.config = config or load_selector_config()
        self.context_source = context_source
        self.method = method
        if context_classifier is None and context_source == "perceived":
            context_classifier = ContextClassifier.pretrained(context_filter=build_context_filter(self.config,
                                                                                                 self.sensors.dt))
        self.perception = Perception(self.config, self.sensors, context_source, context_classifier,
                                     formation_classifier or FormationClassifier.pretrained())
        self.selector = ObjectiveSelector(self.config, mode=selection)
        self.social_goals = SocialGoals(self.config.thresholds.join_goal_distance, self.config.social_goal_filter)
        self.route = RouteStage(self.config.route, self.config.approach, social_detours=social_detours)
        # No reversing: the laser does not see behind the robot.
        safety = self.config.planner
        self.planner = TrajectoryPlanner(self.limits, margin=safety.margin, allow_reverse=False,
                                         params=ObjectiveParams(person_radius=safety.person_radius,
                                                                person_margin=safety.person_margin))
        self.reset()

    @classmethod
    def pretrained(cls, **kwargs: Any) -> UsanAgent:
        """The agent with the shipped CNN and SVM (keyword arguments as the constructor's)."""
        return cls(**kwargs)

    # ------------------------------------------------------------------ episode hooks
    def reset(self) -> None:
        """Forget the episode: every stage's state, the step counter, the oracle's labels."""
        self.perception.reset()
        self.selector.reset()
        self.social_goals.reset()
        self.route.reset()
        self._step = 0
        self._last: dict[str, Any] = {}
        self._info: Mapping[str, Any] = {}

    def seed(self, seed: int) -> None:
        """Seed the coming episode (only the shuffled-context ablation draws anything)."""
        self.selector.seed(seed)

    def observe_info(self, info: Mapping[str, Any]) -> None:
        """Ground-truth labels for the oracle ablation (ignored by the perceived agent)."""
        self._info = info

    def step_trace(self) -> dict[str, Any]:
        """The last decision, JSON-ready: objectives, perceived contexts, probabilities, fallback."""
        return dict(self._last)

    # ------------------------------------------------------------------ the pipeline
    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision: the normalized action (2,) float32 and the unchanged ``state``."""
        if episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0]) and self._step > 0:
            self.reset()
        for key in ("scan", "goal", "velocity"):
            if key not in observation:
                raise ValueError(f"UsanAgent needs the '{key}' observation (got {sorted(observation)})")
        percept = self.perception.perceive(observation, self._info)
        selection, social = self._select(percept)
        route = self.route.plan(percept, social.pose, selection.objectives)
        scene = build_scene(percept, route, selection.objectives, self._goal_pass_radius(percept, route))
        action, plan = self._act(scene, np.asarray(observation["velocity"], dtype=np.float64), selection, social.pose)
        self._last = self._trace(percept, selection, plan)
        self._step += 1
        return action, state

    def _select(self, percept: Percept) -> tuple[Selection, SocialGoal]:
        """The selection stage, then the social goal of the group context *as selected*.

        Joining is an objective like the others (``social_goal``, in the queue and O-formation rows): the
        join goal is computed only when the selection has it on, and from the group context the selection
        used. With the paper's selection that is the perceived group; in the ablations it is what they
        select: one fixed set or goal-path-obstacle only never join, a shuffled context joins a queue as
        if it were a circle (and the reverse), as a robot with those objectives would.
        """
        select = functools.partial(self.selector.select, percept.visual_context, percept.visual_confidence,
                                   percept.group_context, has_activity_zone=bool(percept.zones))
        selection = select(has_social_goal=True)
        joining = "social_goal" in selection.objectives
        social = self.social_goals.update(selection.group_context if joining else None, percept.group_members,
                                          percept.goal, percept.odom, percept.people)
        if social.pose is None and joining:
            selection = select(has_social_goal=False)
        return selection, social

    def _goal_pass_radius(self, percept: Percept, route: Route) -> float | None:
        """``route.goal_pass_radius``, or None (stop on the waypoint) with a person near it or a social target."""
        config = self.config.route
        if route.target is not None:
            return None
        people = percept.people
        if len(people) and np.hypot(*(people - route.waypoint).T).min() < config.goal_pass_clearance:
            return None
        return config.goal_pass_radius

    def _act(self, scene: Scene, velocity: np.ndarray, selection: Selection, social: np.ndarray | None
             ) -> tuple[np.ndarray, PlanRecord | None]:
        """The planner stage, with the approach's final turn on the spot and its stall escape."""
        approach = self.route.approach
        objectives = selection.objectives
        if social is not None and approach.arrived(social):
            # Final approach: stand at the slot / the tail and face along the social goal's heading.
            return self.limits.normalize(0.0, approach.arrival_turn(social, self.limits.omega_max)), None
        if social is not None and approach.take_escape_step():
            # Stalled facing the slot's heading with a person in the way: go for the point first.
            scene = dataclasses.replace(scene, goal=scene.social_goal[:2], goal_yaw=None, social_goal=None,
                                        goal_pass_radius=None)
            objectives = tuple(n for n in objectives if n != "social_goal")
        plan = self.planner.plan(scene, velocity, objectives, weights=selection.weights, method=self.method)
        approach.update_stall(float(velocity[0]), social is not None)
        return np.asarray(plan.action, dtype=np.float32), plan

    @staticmethod
    def _trace(percept: Percept, selection: Selection, plan: PlanRecord | None) -> dict[str, Any]:
        """The decision as JSON-ready data (what :meth:`step_trace` returns)."""
        return {
            "objectives": list(selection.objectives), "visual": selection.visual_context.value,
            "group": None if percept.group_context is None else percept.group_context.value,
            "group_confidence": percept.group_confidence, "probs": [float(p) for p in percept.probs],
            "fallback": bool(plan is not None and plan.fallback),
        }
