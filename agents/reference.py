"""Reference policies that bound what a reward must rank: standing still and driving straight at the goal.

The reward audit (:mod:`usan_gym.experiments.reward_audit`) runs them beside the USAN agent: under sound
reward weights, standing still returns least, and a policy that reaches the goal without social
violations returns most.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from usan_gym.agent import BaseAgent
from usan_gym.types import RobotLimits


class StandStillAgent(BaseAgent):
    """Commands v = 0, omega = 0 at every step.

    Args:
        limits: The robot's limits (the action is normalized with them: 0 m/s is not action 0).
    """

    def __init__(self, limits: RobotLimits) -> None:
        self.action = limits.normalize(0.0, 0.0)

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """Return the standstill action."""
        return self.action.copy(), state


class GoalSeekingAgent(BaseAgent):
    """Turns towards ``observation["goal"]`` and drives at it, blind to obstacles and people.

    A proportional heading controller: omega = ``gain`` * bearing (clipped to the limits); full speed
    when the goal is within ``cone`` of the heading, slowing with the cosine of the bearing outside
    it, and stopping once within ``stop_distance``.

    Args:
        limits: The robot's limits.
        gain: Heading gain [1/s].
        cone: Bearing within which it drives at full speed [rad].
        stop_distance: Distance at which it stops [m].
    """

    def __init__(self, limits: RobotLimits, gain: float = 2.0, cone: float = math.radians(20.0),
                 stop_distance: float = 0.05) -> None:
        self.limits, self.gain, self.cone, self.stop_distance = limits, gain, cone, stop_distance

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """Return the normalized (v, omega) that heads for the goal."""
        distance, bearing = (float(x) for x in observation["goal"])
        omega = float(np.clip(self.gain * bearing, -self.limits.omega_max, self.limits.omega_max))
        speed = self.limits.v_max if abs(bearing) <= self.cone else self.limits.v_max * max(0.0, math.cos(bearing))
        v = 0.0 if distance <= self.stop_distance else min(speed, distance / self.limits.dt)
        return self.limits.normalize(v, omega), state
