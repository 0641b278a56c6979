from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import usan_gym
from usan_gym.agent import BaseAgent, SensorSpec
from usan_gym.agents.dwa import DWA_OBJECTIVES, DWA_WEIGHTS, DwaAgent, JoinGoal, LiteralGoal
from usan_gym.agents.social_goals import queue_join_point
from usan_gym.agents.usan_config import SocialGoalFilterConfig
from usan_gym.experiments.runner import run_episode

SHORT = {"task": {"max_episode_steps": 25}}
#: Agreeing estimates before a social goal is taken (``social_goal_filter.confirm``).
CONFIRM = SocialGoalFilterConfig().confirm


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


class _Says:
    """A formation classifier stub that labels every group."""

    def __init__(self, label: str) -> None:
        self.label = label

    def decision(self, members: np.ndarray) -> tuple[str, float]:
        return self.label, 1.0


def _queue_obs() -> dict[str, np.ndarray]:
    people = np.zeros((4, 5), dtype=np.float32)
    people[:, 0] = [4.0, 4.6, 5.2, 5.8]  # a queue along x, its head at the machine (the goal, 6.5 m ahead)
    return {"scan": np.full(271, 10.0, dtype=np.float32), "goal": np.array([6.5, 0.0], dtype=np.float32),
            "velocity": np.zeros(2, dtype=np.float32), "people": people, "people_mask": np.ones(4, dtype=np.int8)}


def test_join_goal_is_usan_s_queue_tail_and_literal_goal_the_machine() -> None:
    obs = _queue_obs()
    join = JoinGoal(formation=_Says("queue"))
    assert join(obs, np.zeros(3)) == pytest.approx([6.5, 0.0])  # a queue seen once is not joined yet
    for _ in range(CONFIRM - 1):  # social_goal_filter.confirm agreeing estimates
        tail = join(obs, np.zeros(3))
    assert tail == pytest.approx(queue_join_point(obs["people"][:, :2].astype(np.float64), np.array([6.5, 0.0]))[:2])
    assert tail[0] == pytest.approx(3.4)  # one spacing behind the tail
    assert LiteralGoal()(obs, np.zeros(3)) == pytest.approx([6.5, 0.0])
    far = {**obs, "goal": np.array([9.0, 0.0], dtype=np.float32)}  # the group's centre 4.1 m from the goal
    assert JoinGoal(formation=_Says("o_formation"))(far, np.zeros(3)) == pytest.approx([9.0, 0.0])


def test_dwa_holds_the_join_goal_for_the_episode_and_forgets_it_at_reset() -> None:
    agent = DwaAgent(goal_source=JoinGoal(formation=_Says("queue")))
    for _ in range(CONFIRM):
        agent.predict(_queue_obs())
    held = agent.goal_source.goals.filter.goal
    assert held is not None and held[0] == pytest.approx(3.4)  # the tail, in the odometry frame
    agent.reset()
    assert agent.goal_source.goals.filter.goal is None
