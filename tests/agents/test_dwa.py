from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import usan_gym
from usan_gym.agent import BaseAgent, SensorSpec
from usan_gym.agents.dwa import DWA_OBJECTIVES, DWA_WEIGHTS, DwaAgent
from usan_gym.experiments.runner import run_episode

SHORT = {"task": {"max_episode_steps": 25}}


@pytest.mark.parametrize("env_id", [e for e in usan_gym.ENV_IDS if e != "usan/MixedContext-v0"])
def test_dwa_drives_a_short_episode_of_every_env(env_id: str) -> None:
    env = gym.make(env_id, scenario_overrides=SHORT)
    try:
        agent = DwaAgent(env.unwrapped.limits, SensorSpec.from_scenario(env.unwrapped.scenario))
        record = run_episode(env, agent, env_id, "dwa", seed=3)
    finally:
        env.close()
    assert record.outcome == "timeout" and record.steps == 25  # no collision in 2.5 s
    assert np.linalg.norm(record.path[-1] - record.path[0]) > 1.0
    assert record.trace == []  # nothing to trace: the base agent's empty step trace


def test_dwa_heads_for_the_goal_in_the_open() -> None:
    agent = DwaAgent()
    assert isinstance(agent, BaseAgent)
    obs = {"scan": np.full(271, 10.0, dtype=np.float32), "goal": np.array([5.0, 0.0], dtype=np.float32),
           "velocity": np.array([0.4, 0.0], dtype=np.float32)}
    action, state = agent.predict(obs, state="kept")
    assert state == "kept" and action.dtype == np.float32
    v, omega = agent.limits.denormalize(action)
    assert v == pytest.approx(0.4 + agent.limits.accel_max * agent.limits.dt) and omega == 0.0  # straight, faster
    _, left = agent.limits.denormalize(agent.predict({**obs, "goal": np.array([5.0, 1.2], dtype=np.float32)})[0])
    assert left > 0.1  # turns towards a goal on the left


def test_dwa_constants_are_base_local_planner_s() -> None:
    assert DWA_OBJECTIVES == ("goal", "path", "obstacle")
    assert DWA_WEIGHTS == {"path": 0.6, "goal": 0.8, "obstacle": 0.01}
