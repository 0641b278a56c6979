"""Speed measurements reported by ``usan-gym bench`` (side by side in one run, DESIGN section 10)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

NO_IMAGE_KEYS = ("scan", "people", "people_mask", "goal", "velocity")


def pin_to_one_core() -> int | None:
    """Pin this process to one CPU core (the benchmark's unit); returns the core or None if unsupported."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return core


def _time_per_call(fn: Callable[[], object], seconds: float, min_calls: int = 20) -> float:
    """Mean wall time of one call [s], repeating for at least ``seconds``."""
    fn()
    calls, start = 0, time.perf_counter()
    while calls < min_calls or time.perf_counter() - start < seconds:
        fn()
        calls += 1
    return (time.perf_counter() - start) / calls


def steps_per_second(env_id: str, seconds: float, observe: Sequence[str] | None = None, seed: int = 0) -> float:
    """Env steps per second with random actions, resets excluded from the timing."""
    env = gym.make(env_id, observe=observe) if observe is not None else gym.make(env_id)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    steps, elapsed = 0, 0.0
    while elapsed < seconds or steps < 50:
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        t = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        elapsed += time.perf_counter() - t
        steps += 1
        if terminated or truncated:
            env.reset(seed=int(rng.integers(1 << 31)))
    env.close()
    return steps / elapsed


def bare_sensor_rate(env_id: str, seconds: float, seed: int = 0) -> float:
    """Calls per second of the bare PyBullet camera render + ray batch the env's step makes."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    world, pose = env.unwrapped.world, env.unwrapped.state.robot_pose
    call = world.bare_sensor_call(pose)
    rate = 1.0 / _time_per_call(call, seconds)
    env.close()
    return rate


def bench_env(env_ids: Sequence[str], seconds: float = 3.0) -> dict[str, object]:
    """``bench env``: steps/s with the full observation and without the image, the bare sensor cost."""
    core = pin_to_one_core()
    per_env = {}
    for env_id in env_ids:
        full = steps_per_second(env_id, seconds)
        no_image = steps_per_second(env_id, seconds, observe=NO_IMAGE_KEYS)
        bare = bare_sensor_rate(env_id, seconds)
        per_env[env_id] = {
            "steps_per_s_full": full,
            "steps_per_s_no_image": no_image,
            "bare_sensor_per_s": bare,
            "full_over_bare": bare / full,
        }
    first = per_env[env_ids[0]]
    return {**first, "env": env_ids[0], "per_env": per_env, "pinned_core": core, "seconds_per_measure": seconds}
