"""Every registered id works under the standard wrappers and in an async vector env.

The env reports its end-of-episode metrics in ``info["episode_metrics"]``: ``info["episode"]`` belongs
to Gymnasium's ``RecordEpisodeStatistics`` (which asserts the key is absent) and SB3's ``Monitor``.
The episodes are cut to a few steps and observe no camera image, so that every id stays cheap.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import usan_gym
from usan_gym.envs.metrics import CANONICAL_METRICS, SUPPLEMENTARY_METRICS
from usan_gym.types import RobotLimits

STEPS = 5
#: Constructor arguments of every id: no camera, an episode of ``STEPS`` control steps.
FAST = {"observe": ["scan", "goal", "velocity"], "scenario_overrides": {"task": {"max_episode_steps": STEPS}}}
#: The action that commands v = 0 and omega = 0 (0 is not standstill: v's range is asymmetric).
STAND_STILL = RobotLimits().normalize(0.0, 0.0)


def _run_episode(env: gym.Env, seed: int) -> tuple[int, float, bool, bool, dict]:
    """Stand still from ``reset(seed)`` to the episode's end: (steps, return, terminated, truncated, last info)."""
    env.reset(seed=seed)
    steps, total = 0, 0.0
    while True:
        _, reward, terminated, truncated, info = env.step(STAND_STILL)
        steps += 1
        total += float(reward)
        if terminated or truncated or steps > 10 * STEPS:
            return steps, total, terminated, truncated, info


def _check_episode_metrics(metrics: dict[str, float]) -> None:
    """A standing robot's episode: a timeout after ``STEPS`` steps with no path and no outcome but timeout."""
    assert set(metrics) <= set(CANONICAL_METRICS) | set(SUPPLEMENTARY_METRICS)
    assert metrics["timeout"] == 1.0
    assert metrics["success"] == metrics["collision_human"] == metrics["collision_obstacle"] == 0.0
    assert metrics["path_length"] < 1e-6
    assert metrics["stalled_time"] == pytest.approx(STEPS * 0.1)
    assert "time_to_goal" not in metrics and metrics["spl"] == 0.0


@pytest.mark.parametrize("env_id", usan_gym.ENV_IDS)
def test_record_episode_statistics_sees_every_episode_end(env_id: str) -> None:
    env = gym.wrappers.RecordEpisodeStatistics(gym.make(env_id, **FAST))
    try:
        steps, total, terminated, truncated, info = _run_episode(env, seed=3)
        assert (steps, terminated, truncated) == (STEPS, False, True)
        assert info["outcome"] == "timeout"
        assert info["episode"]["l"] == STEPS
        assert info["episode"]["r"] == pytest.approx(total)
        _check_episode_metrics(info["episode_metrics"])
        # A second episode: the wrapper's counters restart and it asserts again that "episode" is free.
        steps, _, _, truncated, info = _run_episode(env, seed=4)
        assert steps == STEPS and truncated and info["episode"]["l"] == STEPS
        assert env.episode_count == 2
    finally:
        env.close()


@pytest.mark.parametrize("env_id", usan_gym.ENV_IDS)
def test_sb3_monitor_keeps_the_episode_metrics_beside_its_own(env_id: str) -> None:
    monitor = pytest.importorskip("stable_baselines3.common.monitor")
    env = monitor.Monitor(gym.make(env_id, **FAST), info_keywords=("outcome",))
    try:
        steps, total, _, truncated, info = _run_episode(env, seed=3)
        assert steps == STEPS and truncated
        assert info["episode"]["l"] == STEPS and info["episode"]["outcome"] == "timeout"
        assert info["episode"]["r"] == pytest.approx(total, abs=1e-6)
        _check_episode_metrics(info["episode_metrics"])
    finally:
        env.close()


@pytest.mark.parametrize("env_id", usan_gym.ENV_IDS)
def test_async_vector_env_steps_every_id(env_id: str) -> None:
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="async", **FAST)
    try:
        obs, _ = envs.reset(seed=11)
        beams = envs.single_observation_space["scan"].shape[0]
        assert obs["scan"].shape == (2, beams) and obs["goal"].shape == (2, 2)
        assert not np.array_equal(obs["goal"][0], obs["goal"][1])  # seeds 11 and 12: different episodes
        actions = np.stack([STAND_STILL, STAND_STILL])
        for step in range(1, STEPS + 1):
            obs, rewards, terminated, truncated, infos = envs.step(actions)
            assert rewards.shape == (2,) and np.all(np.isfinite(rewards))
            assert not terminated.any()
            assert truncated.all() == (step == STEPS)
        assert envs.single_observation_space.contains({k: v[0] for k, v in obs.items()})
        assert infos["_episode_metrics"].all()
        np.testing.assert_array_equal(infos["episode_metrics"]["timeout"], [1.0, 1.0])
        assert np.all(infos["episode_metrics"]["path_length"] < 1e-6)
        # The next step autoresets both (Gymnasium's next-step mode): a fresh episode, no metrics.
        _, _, terminated, truncated, infos = envs.step(actions)
        assert not terminated.any() and not truncated.any() and "episode_metrics" not in infos
    finally:
        envs.close()
