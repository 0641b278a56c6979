"""The traditional local planner baseline (docs/architecture.md, "Baselines"): ROS base_local_planner's DWA.

The same sampler and dynamic window as USAN (:class:`~usan_gym.agents.planner.TrajectoryPlanner`),
objectives goal + path + obstacle only, ranked by a weighted sum with base_local_planner's biases
(path 0.6, goal 0.8, obstacle 0.01). It knows nothing social: people are only what the laser sees of them.

Where it goes is a goal source: :class:`LiteralGoal` (the observed goal; the ``dwa_literal_goal`` row) or
:class:`JoinGoal`, the social goal every planner baseline shares with USAN in JoinGroup / JoinQueue: the
formation SVM's group (:func:`~usan_gym.agents.perception.perceived_group`), its join point (the free slot
facing the centre, behind the tail) held by USAN's :class:`~usan_gym.agents.social_goals.SocialGoals`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from usan_gym.agent import BaseAgent, SensorSpec
from usan_gym.agents.formation import FormationClassifier
from usan_gym.agents.localization import integrate_odometry
from usan_gym.agents.perception import GroupMemory, goal_point, tracked_people
from usan_gym.agents.planner import TrajectoryPlanner
from usan_gym.agents.scene import Scene, scan_to_points
from usan_gym.agents.selector import load_selector_config
from usan_gym.agents.social_goals import SocialGoals
from usan_gym.agents.usan_config import UsanConfig
from usan_gym.types import RobotLimits

#: ROS base_local_planner-like biases for the traditional DWA baseline.
DWA_WEIGHTS: dict[str, float] = {"path": 0.6, "goal": 0.8, "obstacle": 0.01}
#: The DWA baseline's objectives.
DWA_OBJECTIVES: tuple[str, ...] = ("goal", "path", "obstacle")


class LiteralGoal:
    """The observed goal, taken literally (the machine, the group's centre)."""

    def reset(self) -> None:
        """Nothing to forget."""

    def __call__(self, observation: Mapping[str, np.ndarray], odom: np.ndarray) -> np.ndarray:
        """The goal point (2,) [m], robot frame."""
        return goal_point(observation["goal"])


class JoinGoal:
    """USAN's join goal from the observations, for the planner baselines (see the module docstring).

    Args:
        config: The thresholds and the goal filter's constants (default: ``configs/agents/usan.yaml``).
        formation: The formation classifier (default: the shipped SVM).
    """

    def __init__(self, config: UsanConfig | None = None, formation: FormationClassifier | None = None) -> None:
        config = config or load_selector_config()
        self.thresholds = config.thresholds
        self.formation = formation or FormationClassifier.pretrained()
        self.groups = GroupMemory(config.thresholds, self.formation)
        self.goals = SocialGoals(config.thresholds.join_goal_distance, config.social_goal_filter)

    def reset(self) -> None:
        """Forget the held goal and the remembered group (a new episode)."""
        self.groups.reset()
        self.goals.reset()

    def pose(self, observation: Mapping[str, np.ndarray], odom: np.ndarray) -> np.ndarray | None:
        """The join pose (3,) x [m], y [m], yaw [rad] in the robot frame, or None: no group / queue at the goal.

        Args:
            observation: This step's observation.
            odom: The odometry pose (3,) x [m], y [m], yaw [rad] (the held goal lives in its frame).
        """
        group, members, _ = self.groups.perceive(observation)
        people, _ = tracked_people(observation)
        return self.goals.update(group, members, goal_point(observation["goal"]), odom, people).pose

    def __call__(self, observation: Mapping[str, np.ndarray], odom: np.ndarray) -> np.ndarray:
        """The join point (2,) [m] in the robot frame when a group / queue is at the goal, else the goal."""
        social = self.pose(observation, odom)
        return goal_point(observation["goal"]) if social is None else np.asarray(social[:2], dtype=np.float64)


class DwaAgent(BaseAgent):
    """The DWA baseline (see the module docstring).

    Args:
        limits: The robot's limits (shared with the env).
        sensors: The robot's sensor geometry (default: the robot's defaults).
        goal_source: Where to go (default: :class:`LiteralGoal`).
    """

    def __init__(self, limits: RobotLimits | None = None, sensors: SensorSpec | None = None,
                 goal_source: LiteralGoal | JoinGoal | None = None) -> None:
        self.limits = limits or RobotLimits()
        self.sensors = sensors or SensorSpec()
        self.goal_source = goal_source or LiteralGoal()
        # No reversing (the laser does not see behind the robot); people are not predicted.
        self.planner = TrajectoryPlanner(self.limits, predict_people=False, allow_reverse=False)
        self.reset()

    def reset(self) -> None:
        """Forget the episode: the odometry and the goal source's held goal."""
        self._odom = np.zeros(3)
        self._step = 0
        self.goal_source.reset()

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision: the normalized action (2,) float32 and the unchanged ``state``."""
        velocity = np.asarray(observation["velocity"], dtype=np.float64)
        if self._step > 0:  # the velocity observed now is what moved the robot since the last decision
            self._odom = integrate_odometry(self._odom, float(velocity[0]), float(velocity[1]), self.sensors.dt)
        self._step += 1
        scan = np.asarray(observation["scan"], dtype=np.float64)
        points = scan_to_points(scan, self.sensors.scan_fov, self.sensors.scan_range)
        scene = Scene(scan_points=points, goal=self.goal_source(observation, self._odom))
        plan = self.planner.plan(scene, velocity, DWA_OBJECTIVES, weights=DWA_WEIGHTS, method="weighted_sum")
        return np.asarray(plan.action, dtype=np.float32), state
