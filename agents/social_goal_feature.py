"""USAN's perceived social goal as an observation, so that an RL policy can join without ground truth.

:class:`SocialGoalFeature` turns each observation into ``social_goal`` (4,) float32:
``[distance [m], bearing [rad], yaw [rad], valid]``. With a group or queue at the goal (the formation
SVM's reading of the tracked people, :class:`~usan_gym.agents.dwa.JoinGoal`, the same function every
planner baseline uses), it is the join pose in the robot frame: distance and bearing of the free slot
facing the centre (O-formation) or of the point behind the tail (queue), the heading to take there
relative to the robot's, and ``valid = 1``. Otherwise it repeats the observed goal with yaw 0 and
``valid = 0``. The join pose is held in the odometry frame (integrated from ``observation["velocity"]``)
exactly as the agents hold it.

:class:`SocialGoalObservation` adds the key to an env's observations (the training wrapper of the
``ppo_social_goal`` policy); :class:`~usan_gym.agents.sb3.Sb3Agent` computes the same feature when its
policy observes ``social_goal``, so training and evaluation see one definition.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from usan_gym.agents.dwa import JoinGoal
from usan_gym.agents.localization import integrate_odometry

#: The observation key the feature is stored under.
SOCIAL_GOAL_KEY = "social_goal"
#: Its space: distance [m], bearing [rad], yaw at the goal relative to the heading [rad], valid (0 / 1).
SOCIAL_GOAL_SPACE = spaces.Box(np.array([0.0, -math.pi, -math.pi, 0.0], dtype=np.float32),
                               np.array([np.inf, math.pi, math.pi, 1.0], dtype=np.float32), (4,), np.float32)


class SocialGoalFeature:
    """The ``social_goal`` observation from the other observations (see the module docstring).

    Args:
        dt: Control period [s] (the odometry integrates ``velocity`` over it).
        join_goal: The join-goal function (default: the shipped SVM and ``configs/agents/usan.yaml``).
    """

    def __init__(self, dt: float, join_goal: JoinGoal | None = None) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        self.dt = float(dt)
        self.join_goal = join_goal or JoinGoal()
        self.reset()

    def reset(self) -> None:
        """A new episode: odometry at the origin, no held goal."""
        self._odom = np.zeros(3)
        self._step = 0
        self.join_goal.reset()

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """This step's feature (4,) float32 (call once per step, in order)."""
        velocity = np.asarray(observation["velocity"], dtype=np.float64)
        if self._step > 0:  # the velocity observed now is what moved the robot since the last observation
            self._odom = integrate_odometry(self._odom, float(velocity[0]), float(velocity[1]), self.dt)
        self._step += 1
        pose = self.join_goal.pose(observation, self._odom)
        if pose is None:
            distance, bearing = (float(x) for x in observation["goal"])
            return np.array([distance, bearing, 0.0, 0.0], dtype=np.float32)
        return np.array([math.hypot(pose[0], pose[1]), math.atan2(pose[1], pose[0]), pose[2], 1.0],
                        dtype=np.float32)


class SocialGoalObservation(gym.ObservationWrapper):
    """Adds :data:`SOCIAL_GOAL_KEY` to a usan-gym env's ``Dict`` observations.

    Args:
        env: A usan-gym env (its observation must hold ``goal``, ``velocity``, ``people`` and ``people_mask``).
        join_goal: The join-goal function (default: the shipped one).
    """

    def __init__(self, env: gym.Env, join_goal: JoinGoal | None = None) -> None:
        super().__init__(env)
        space = env.observation_space
        needed = {"goal", "velocity", "people", "people_mask"}
        if not isinstance(space, spaces.Dict) or not needed <= set(space.spaces):
            raise ValueError(f"SocialGoalObservation needs a Dict observation with {sorted(needed)}, got {space}")
        self.feature = SocialGoalFeature(env.unwrapped.dt, join_goal)
        self.observation_space = spaces.Dict({**space.spaces, SOCIAL_GOAL_KEY: SOCIAL_GOAL_SPACE})

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset the env and the feature."""
        self.feature.reset()
        return super().reset(**kwargs)

    def observation(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The observation with its social goal."""
        return {**observation, SOCIAL_GOAL_KEY: self.feature(observation)}
