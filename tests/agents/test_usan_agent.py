from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import usan_gym
from usan_gym.agents import DwaAgent, UsanAgent
from usan_gym.agents.scene import Group
from usan_gym.agents.usan_agent import SocialGoalFilter, detour
from usan_gym.runner import run_episode

SHORT = {"task": {"max_episode_steps": 25}}


@pytest.mark.parametrize("env_id", [e for e in usan_gym.ENV_IDS if e != "usan/MixedContext-v0"])
def test_oracle_agent_and_dwa_run_a_short_episode_of_every_env(env_id: str) -> None:
    env = gym.make(env_id, scenario_overrides=SHORT)
    try:
        for agent in (UsanAgent(env.unwrapped.limits, context_source="oracle"), DwaAgent(env.unwrapped.limits)):
            record = run_episode(env, agent, env_id, type(agent).__name__, seed=3)
            assert record.outcome in {"success", "collision_human", "collision_obstacle", "timeout"}
            assert record.steps <= 25 and np.isfinite(record.path).all()
        trace = UsanAgent(env.unwrapped.limits, context_source="oracle")
        obs, info = env.reset(seed=3)
        trace.observe_info(info)
        action, state = trace.predict(obs)
        assert action.shape == (2,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1) and state is None
        assert "goal" in trace.step_trace()["objectives"]
    finally:
        env.close()


def test_usan_oracle_passes_on_the_right_and_keeps_clear_where_dwa_does_not() -> None:
    env = gym.make("usan/Hallway-v0")
    try:
        usan = run_episode(env, UsanAgent(env.unwrapped.limits, context_source="oracle"), "h", "usan", seed=101)
        dwa = run_episode(env, DwaAgent(env.unwrapped.limits), "h", "dwa", seed=101)
    finally:
        env.close()
    assert usan.outcome == "success"
    assert usan.metrics["right_side_ratio"] > 0.9 > dwa.metrics["right_side_ratio"]
    assert usan.metrics["min_person_distance"] > dwa.metrics["min_person_distance"]


def test_usan_oracle_joins_the_group_at_the_free_slot() -> None:
    env = gym.make("usan/JoinGroup-v0")
    try:
        record = run_episode(env, UsanAgent(env.unwrapped.limits, context_source="oracle"), "g", "usan", seed=100)
    finally:
        env.close()
    assert record.outcome == "success"
    assert record.metrics["join_slot_error"] < 0.5 and record.metrics["o_space_intrusion_time"] == 0.0


def test_detour_goes_behind_a_spectator_and_round_a_group() -> None:
    zone = np.array([[4.0, 1.5], [5.0, 1.5], [4.8, -0.2], [4.2, -0.2]])
    goal = np.array([9.0, 0.5])
    point = detour(goal, [(zone, np.array([4.5, 1.5]), np.array([4.5, -0.2]))], [], None, np.zeros((0, 2)))
    assert point[1] < -1.0  # behind the spectator, away from the artwork
    assert np.array_equal(detour(np.array([9.0, 5.0]), [], [], None, np.zeros((0, 2))), [9.0, 5.0])
    around = detour(goal, [], [Group(np.array([4.5, 0.7]), 1.0)], None, np.zeros((0, 2)))
    assert np.linalg.norm(around - [4.5, 0.7]) > 2.0


def test_social_goal_filter_ignores_a_one_frame_jump() -> None:
    f = SocialGoalFilter()
    odom = np.zeros(3)
    first = f.update(np.array([3.0, 0.0, 0.0]), odom)
    jumped = f.update(np.array([6.0, 2.0, 1.0]), odom)
    assert np.allclose(first, jumped)
    for _ in range(SocialGoalFilter.CONFIRM):
        held = f.update(np.array([6.0, 2.0, 1.0]), odom)
    assert np.allclose(held[:2], [6.0, 2.0])


def test_usan_agent_imports_without_pybullet() -> None:
    code = ("import sys; sys.modules['pybullet'] = None; import usan_gym.agents.usan_agent, usan_gym.agents.planner;"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_bad_agent_options() -> None:
    with pytest.raises(ValueError, match="context_source"):
        UsanAgent(context_source="telepathy")
    with pytest.raises(ValueError, match="method"):
        UsanAgent(context_source="oracle", method="vote")
