"""The envs work in child processes: multiprocessing "spawn" and Stable-Baselines3's SubprocVecEnv."""

from __future__ import annotations

import functools
import multiprocessing as mp
import queue as queue_module

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import SubprocVecEnv

import usan_gym  # noqa: F401 - registers the ids in this process (the children register their own)

SMALL = {"sensors": {"camera": {"width": 16, "height": 16}, "laser": {"beams": 31}},
         "task": {"max_episode_steps": 40}}

# Run by ``exec`` in a fresh spawned interpreter. This test module itself is not importable by name
# there (pytest's importlib mode), so the child gets plain source text; ``results`` is its Queue.
CHILD_SOURCE = """
import gymnasium as gym
import sys
already = "usan_gym" in sys.modules
env = gym.make("usan_gym:usan/Hallway-v0", scenario_overrides=overrides)
obs, info = env.reset(seed=0)
obs2, reward, terminated, truncated, info2 = env.step(env.action_space.sample())
results.put({
    "usan_gym_preloaded": already,
    "reset_keys": sorted(obs),
    "step_keys": sorted(obs2),
    "shapes": {k: tuple(v.shape) for k, v in obs2.items()},
    "in_space": bool(env.observation_space.contains(obs2)),
    "reward": float(reward),
    "context": info2["context"],
})
env.close()
"""


def test_gym_make_in_a_spawned_process():
    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    proc = ctx.Process(target=exec, args=(CHILD_SOURCE, {"overrides": SMALL, "results": results}))
    proc.start()
    try:
        out = results.get(timeout=120)
    except queue_module.Empty:
        pytest.fail("the spawned child returned nothing")
    finally:
        proc.join(timeout=60)
        if proc.is_alive():
            proc.terminate()
    assert proc.exitcode == 0
    assert out["usan_gym_preloaded"] is False  # the "usan_gym:" prefix imported and registered it
    expected = sorted(usan_gym.types.OBSERVATION_KEYS)
    assert out["reset_keys"] == expected and out["step_keys"] == expected
    assert out["shapes"]["image"] == (16, 16, 3) and out["shapes"]["scan"] == (31,)
    assert out["in_space"] is True
    assert np.isfinite(out["reward"])
    assert out["context"] == "hallway"


@pytest.mark.parametrize("start_method", ["spawn", "forkserver"])
def test_sb3_subproc_vec_env(start_method):
    if start_method not in mp.get_all_start_methods():
        pytest.skip(f"{start_method} is not available here")
    factory = functools.partial(gym.make, "usan_gym:usan/Hallway-v0", scenario_overrides=SMALL)
    vec = SubprocVecEnv([factory, factory], start_method=start_method)
    try:
        assert vec.num_envs == 2
        space = vec.observation_space
        assert isinstance(space, gym.spaces.Dict)
        vec.seed(0)
        obs = vec.reset()
        assert set(obs) == set(space.spaces)
        for key, sub in space.spaces.items():
            assert obs[key].shape == (2, *sub.shape), key
            assert obs[key].dtype == sub.dtype, key
        assert obs["image"].shape == (2, 16, 16, 3)
        # Different seeds per worker (seed, seed + 1): different episodes.
        assert not np.array_equal(obs["scan"][0], obs["scan"][1])
        actions = np.random.default_rng(0).uniform(-1, 1, (5, 2, 2)).astype(np.float32)
        for action in actions:
            obs, rewards, dones, infos = vec.step(action)
            assert rewards.shape == (2,) and dones.shape == (2,) and len(infos) == 2
            assert np.all(np.isfinite(rewards))
            for key, sub in space.spaces.items():
                assert obs[key].shape == (2, *sub.shape), key
            assert all("context" in info and "rewards" in info for info in infos)
    finally:
        vec.close()
    assert vec.closed
