"""The reference policies of the reward audit: standing still and driving straight at the goal."""

from __future__ import annotations

import math

import numpy as np

from usan_gym.agents import GoalSeekingAgent, StandStillAgent
from usan_gym.types import RobotLimits


def _obs(distance: float, bearing: float) -> dict[str, np.ndarray]:
    return {"goal": np.array([distance, bearing], dtype=np.float32), "velocity": np.zeros(2, dtype=np.float32)}


def test_stand_still_commands_zero_velocity() -> None:
    limits = RobotLimits()
    action, _ = StandStillAgent(limits).predict(_obs(5.0, 1.0))
    v, omega = limits.denormalize(action)
    assert abs(v) < 1e-6 and omega == 0.0  # float32 actions: within 1 um/s of standstill


def test_goal_seeker_turns_towards_the_goal_and_drives_when_facing_it() -> None:
    limits = RobotLimits()
    agent = GoalSeekingAgent(limits)
    v, omega = limits.denormalize(agent.predict(_obs(5.0, 0.0))[0])
    assert math.isclose(v, limits.v_max, abs_tol=1e-6) and abs(omega) < 1e-6
    v, omega = limits.denormalize(agent.predict(_obs(5.0, 2.0))[0])
    assert abs(v) < 1e-6 and math.isclose(omega, limits.omega_max, abs_tol=1e-6)
    v, omega = limits.denormalize(agent.predict(_obs(5.0, -0.8))[0])
    assert 0.0 < v < limits.v_max and omega < 0.0
    v, _ = limits.denormalize(agent.predict(_obs(0.01, 0.0))[0])
    assert abs(v) < 1e-6
