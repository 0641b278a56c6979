"""SB3's plain Monitor on every env, and the social metrics reaching the TensorBoard callback."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import usan_gym
from usan_gym.agents.sb3 import NO_IMAGE_KEYS, policy_kwargs_for_sb3
from usan_gym.training.callbacks import SocialMetricsCallback, StopAfterSeconds
from usan_gym.training.model_card import learning_curve
from usan_gym.training.vec_env import make_env

SHORT = {"task": {"max_episode_steps": 5}}
OUTCOMES = ("success", "collision_human", "collision_obstacle", "timeout")


def run_to_the_end(env: Any, seed: int = 0) -> tuple[int, dict]:
    env.reset(seed=seed)
    for step in range(1, 50):
        *_, terminated, truncated, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
        if terminated or truncated:
            return step, info
    raise AssertionError("no episode end within 50 steps")


@pytest.mark.parametrize("env_id", usan_gym.ENV_IDS)
def test_monitor_runs_every_env_to_an_episode_end(env_id: str) -> None:
    env = make_env(env_id, NO_IMAGE_KEYS, SHORT)
    try:
        assert isinstance(env, Monitor)
        steps, info = run_to_the_end(env)
        assert steps <= 5
        # Monitor's own keys and the env's metrics sit side by side.
        assert set(info["episode"]) == {"r", "l", "t"} and info["episode"]["l"] == steps
        metrics = info["episode_metrics"]
        assert {"path_length", "spl", *OUTCOMES} <= set(metrics)
        assert [metrics[k] for k in OUTCOMES] == [float(info["outcome"] == k) for k in OUTCOMES]  # one-hot
        assert all(isinstance(v, float) and math.isfinite(v) for v in metrics.values())
        # A second episode after reset: Monitor counts from zero again.
        steps, info = run_to_the_end(env, seed=1)
        assert info["episode"]["l"] == steps
    finally:
        env.close()


class Capture(KVWriter):
    """Keeps every dump of the SB3 logger."""

    def __init__(self) -> None:
        self.dumps: list[dict[str, Any]] = []

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0) -> None:
        self.dumps.append(dict(key_values))


def test_social_metrics_reach_the_callback_and_tensorboard_keys() -> None:
    venv = DummyVecEnv([lambda: make_env("usan/Hallway-v0", NO_IMAGE_KEYS, SHORT)])
    try:
        model = PPO("MultiInputPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu",
                    policy_kwargs=policy_kwargs_for_sb3({"features_extractor_kwargs": {"features_dim": 8,
                                                                                       "row_dim": 4}}))
        capture = Capture()
        model.set_logger(Logger(None, [capture]))
        social = SocialMetricsCallback()
        model.learn(total_timesteps=32, callback=[social])
    finally:
        venv.close()
    # 32 steps of at most 5-step episodes: at least 6 finished, in order, each with its return and length.
    assert len(social.episodes) >= 6
    steps = [e["timesteps"] for e in social.episodes]
    assert steps == sorted(steps) and steps[-1] <= 32
    assert all(1 <= e["l"] <= 5 for e in social.episodes) and sum(e["l"] for e in social.episodes) <= 32
    assert {e["outcome"] for e in social.episodes} == {"timeout"}  # 5 steps reach neither goal nor wall
    logged = {k for dump in capture.dumps for k in dump}
    assert {f"social/{k}" for k in ("path_length", "spl", *OUTCOMES)} <= logged
    assert not any(k in logged for k in ("social/r", "social/l", "social/t"))  # Monitor's keys are not metrics
    first = next(d for d in capture.dumps if "social/path_length" in d)
    assert first["social/timeout"] == 1.0 and first["social/success"] == 0.0


def test_stop_after_seconds_counts_the_steps() -> None:
    venv = DummyVecEnv([lambda: make_env("usan/Hallway-v0", ["goal", "velocity"], SHORT)])
    try:
        model = PPO("MultiInputPolicy", venv, n_steps=8, batch_size=8, n_epochs=1, seed=0, device="cpu")
        stop = StopAfterSeconds(0.3)
        model.learn(total_timesteps=10**7, callback=stop)
    finally:
        venv.close()
    assert 0.3 <= stop.elapsed < 30.0 and stop.start_steps == 0
    assert 0 < model.num_timesteps < 10**7


def test_learning_curve_windows() -> None:
    eps = [{"timesteps": 10 * k, "r": float(k), "outcome": "success" if k % 2 else "collision_human"}
           for k in range(1, 9)]
    curve = learning_curve(eps, points=4)
    assert curve["timesteps"] == [20, 40, 60, 80] and curve["episode_return"] == [1.5, 3.5, 5.5, 7.5]
    assert curve["success_rate"] == [0.5] * 4 and curve["collision_rate"] == [0.5] * 4
    assert curve["episodes"] == [2, 2, 2, 2]
    assert learning_curve(eps, points=40)["episodes"] == [1] * 8  # fewer episodes than points
    assert learning_curve([])["timesteps"] == []
