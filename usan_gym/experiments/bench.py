"""Speed measurements reported by ``usan-gym bench`` (side by side in one run; docs/architecture.md, "Speed")."""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from usan_gym.agent import SensorSpec
from usan_gym.agents.context_cnn import ContextClassifier, network_class
from usan_gym.agents.objectives import OBJECTIVES
from usan_gym.agents.perception import goal_point, tracked_people
from usan_gym.agents.planner import TrajectoryPlanner
from usan_gym.agents.scene import PerceivedGroup, Scene, scan_to_points
from usan_gym.agents.selector import load_selector_config
from usan_gym.agents.usan_agent import UsanAgent, build_context_filter
from usan_gym.experiments.jobs import Job, run_local
from usan_gym.experiments.perception import cnn_filter_ms
from usan_gym.experiments.runner import AGENT_FACTORIES, applies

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


def reset_ms(env_id: str, resets: int = 20, observe: Sequence[str] | None = None, seed: int = 0) -> float:
    """Median wall time of one ``reset`` [ms] over ``resets`` seeds (after one warm-up reset).

    With the image, a reset creates the PyBullet scene; without it, the scene is created only if
    something renders (World.ensure_scene), so the reset is the layout, the people and the draws.
    """
    env = gym.make(env_id, observe=observe) if observe is not None else gym.make(env_id)
    env.reset(seed=seed)
    times = []
    for offset in range(1, resets + 1):
        t = time.perf_counter()
        env.reset(seed=seed + offset)
        times.append(time.perf_counter() - t)
    env.close()
    return float(np.median(times) * 1e3)


def bare_sensor_rate(env_id: str, seconds: float, seed: int = 0) -> float:
    """Calls per second of the bare sensor computations of a step: the camera render and the laser cast."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    world, pose = env.unwrapped.world, env.unwrapped.state.robot_pose
    call = world.bare_sensor_call(pose)
    rate = 1.0 / _time_per_call(call, seconds)
    env.close()
    return rate


def bench_env(env_ids: Sequence[str], seconds: float = 3.0) -> dict[str, object]:
    """``bench env``: steps/s with the full observation and without the image, the bare sensor cost, resets."""
    core = pin_to_one_core()
    per_env = {}
    for env_id in env_ids:
        full = steps_per_second(env_id, seconds)
        no_image = steps_per_second(env_id, seconds, observe=NO_IMAGE_KEYS)
        bare = bare_sensor_rate(env_id, seconds)
        per_env[env_id] = {
            "reset_ms_full": reset_ms(env_id),
            "reset_ms_no_image": reset_ms(env_id, observe=NO_IMAGE_KEYS),
            "steps_per_s_full": full,
            "steps_per_s_no_image": no_image,
            "bare_sensor_per_s": bare,
            "full_over_bare": bare / full,
        }
    first = per_env[env_ids[0]]
    return {**first, "env": env_ids[0], "per_env": per_env, "pinned_core": core, "seconds_per_measure": seconds}


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(1000.0 * (time.perf_counter() - t))
    return float(np.median(times))


def bench_planner(repeats: int = 100, env_id: str = "usan/JoinQueue-v0") -> dict[str, object]:
    """``bench planner``: a PaCcET decision and the whole UsanAgent step against an env step.

    The decision has 400 samples and every objective; the agent step is compared with one
    full-observation env step, measured side by side on a real scene.
    """
    core = pin_to_one_core()
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    limits, sensors = env.unwrapped.limits, SensorSpec.from_scenario(env.unwrapped.scenario)
    people, velocities = tracked_people(obs)
    rng = np.random.default_rng(0)
    extra = rng.uniform([1.0, -3.0], [6.0, 3.0], (max(0, 10 - len(people)), 2))  # 10 people in all
    people = np.vstack([people, extra])[:10]
    velocities = np.vstack([velocities, rng.normal(0.0, 0.5, (len(extra), 2))])[:10]
    points = scan_to_points(obs["scan"], sensors.scan_fov, sensors.scan_range)
    scene = Scene(scan_points=points, goal=goal_point(obs["goal"]), people_positions=people,
                  people_velocities=velocities, social_goal=np.array([2.0, 0.5, 0.3]),
                  activity_zones=[np.array([[2.0, 1.0], [3.0, 1.0], [2.8, 2.5], [2.2, 2.5]])],
                  corridor=(0.1, 0.0, 2.5), groups=[PerceivedGroup(np.array([4.0, -1.0]), 1.0)])
    planner = TrajectoryPlanner(limits)
    names = tuple(OBJECTIVES)
    planner_ms = _median_ms(lambda: planner.plan(scene, np.array([0.4, 0.1]), names), repeats)

    try:
        agent = UsanAgent.pretrained(limits=limits, sensors=sensors)  # what make_agent("usan", env, 0) builds
        agent_kind = "usan (CNN + SVM + planner)"
    except (FileNotFoundError, ValueError, ImportError):
        agent = UsanAgent(limits, sensors, context_source="oracle")
        agent_kind = "usan_oracle (no shipped CNN found: SVM + planner only)"
    agent.observe_info(info)
    agent_ms = _median_ms(lambda: agent.predict(obs), repeats)
    action = np.zeros(2, dtype=np.float32)
    env.reset(seed=0)

    def env_step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=0)

    env_ms = _median_ms(env_step, repeats)
    env.close()
    return {
        "planner_ms_median": planner_ms,
        "planner_samples": int(planner.v_samples * planner.w_samples),
        "planner_objectives": list(names),
        "agent_step_ms_median": agent_ms,
        "env_step_ms_median": env_ms,
        "agent_step_over_env_step": agent_ms / env_ms,
        "agent": agent_kind,
        "cnn_every": agent.config.perception.cnn_every,
        "pinned_core": core,
        "env": env_id,
    }


def bench_context(repeats: int = 50) -> dict[str, object]:
    """``bench context``: median latency [ms] per frame, batch 1, one thread.

    Of an untrained CNN at 64x64 and 256x256 (the input-size trade-off) and of what the agent runs per
    frame: the shipped CNN and its context filter, on a doorway frame (gap 1.4 m) so that a doorway filter
    computes its hazard too.
    """
    core = pin_to_one_core()
    cnn_64 = cnn_inference_ms(64, repeats)
    cnn_256 = cnn_inference_ms(256, max(10, repeats // 5))
    classifier = ContextClassifier.pretrained(context_filter=build_context_filter(load_selector_config(),
                                                                                 SensorSpec().dt))
    frame = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    return {"cnn_ms_64": cnn_64, "cnn_ms_256": cnn_256,
            "cnn_filter_ms_shipped": cnn_filter_ms(classifier, frame, repeats, doorway_gap=1.4), "pinned_core": core}


def bench_evaluate(episodes: int = 4, agent: str = "usan", env_id: str = "usan/Hallway-v0") -> dict[str, object]:
    """``bench evaluate``: wall-clock of the same evaluation jobs with 1 and 2 local worker processes.

    The default agent is USAN, whose CNN is what oversubscribed the cores when each worker ran torch
    on one thread per core (:func:`usan_gym.experiments.jobs.iter_local` gives each worker one).
    """
    if agent not in AGENT_FACTORIES or not applies(agent, env_id):
        raise ValueError(f"agent {agent!r} has no episodes in {env_id}; available: {sorted(AGENT_FACTORIES)}")
    jobs = [Job(env_id, agent, 5000 + k) for k in range(episodes)]
    times = {}
    for workers in (1, 2):
        start = time.perf_counter()
        run_local(jobs, workers)
        times[workers] = time.perf_counter() - start
    return {"wall_s_1_worker": times[1], "wall_s_2_workers": times[2], "speedup_2_over_1": times[1] / times[2],
            "episodes": episodes, "agent": agent, "env": env_id}


# ----------------------------------------------------------------------------- measurements
def cnn_inference_ms(size: int = 64, repeats: int = 50, model: Any = None) -> float:
    """Median per-frame latency [ms] of the context CNN at batch 1 on one CPU thread.

    Args:
        size: Input side [px] (a multiple of 8); an untrained network of that size is timed unless
            ``model`` is given (the cost does not depend on the weights).
        repeats: Timed forward passes (after 5 warm-up passes).
        model: Optional :class:`usan_gym.agents.context_cnn.ContextCNN` to time instead.
    """
    # lazy: torch takes about a second to import; env-only users never load it
    import torch

    net = (model if model is not None else network_class()(size)).eval()
    x = torch.rand(1, 3, net.input_size, net.input_size, generator=torch.Generator().manual_seed(0))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        times = []
        with torch.no_grad():
            for k in range(5 + repeats):
                t0 = time.perf_counter()
                net(x)
                if k >= 5:
                    times.append(1000.0 * (time.perf_counter() - t0))
    finally:
        torch.set_num_threads(threads)
    return float(statistics.median(times))


