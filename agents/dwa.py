"""The traditional local planner baseline (docs/architecture.md, "Baselines"): ROS base_local_planner's DWA.

The same sampler and dynamic window as USAN (:class:`~usan_gym.agents.planner.TrajectoryPlanner`),
objectives goal + path + obstacle only, ranked by a weighted sum with base_local_planner's biases
(path 0.6, goal 0.8, obstacle 0.01). It takes the goal literally and knows nothing social: people are
only what the laser sees of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from usan_gym.agent import BaseAgent, SensorSpec
from usan_gym.agents.perception import goal_point
from usan_gym.agents.planner import TrajectoryPlanner
from usan_gym.agents.scene import Scene, scan_to_points
from usan_gym.types import RobotLimits

#: ROS base_local_planner-like biases for the traditional DWA baseline.
DWA_WEIGHTS: dict[str, float] = {"path": 0.6, "goal": 0.8, "obstacle": 0.01}
#: The DWA baseline's objectives.
DWA_OBJECTIVES: tuple[str, ...] = ("goal", "path", "obstacle")


class DwaAgent(BaseAgent):
    """The DWA baseline (see the module docstring).

    Args:
        limits: The robot's limits (shared with the env).
        sensors: The robot's sensor geometry (default: the robot's defaults).
    """

    def __init__(self, limits: RobotLimits | None = None, sensors: SensorSpec | None = None) -> None:
        self.limits = limits or RobotLimits()
        self.sensors = sensors or SensorSpec()
        # No reversing (the laser does not see behind the robot); people are not predicted.
        self.planner = TrajectoryPlanner(self.limits, predict_people=False, allow_reverse=False)

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision: the normalized action (2,) float32 and the unchanged ``state``."""
        scan = np.asarray(observation["scan"], dtype=np.float64)
        points = scan_to_points(scan, self.sensors.scan_fov, self.sensors.scan_range)
        scene = Scene(scan_points=points, goal=goal_point(observation["goal"]))
        plan = self.planner.plan(scene, np.asarray(observation["velocity"], dtype=np.float64),
                                 DWA_OBJECTIVES, weights=DWA_WEIGHTS, method="weighted_sum")
        return np.asarray(plan.action, dtype=np.float32), state
