"""Episodes as jobs: one (env id, agent, seed) each, run in this process or in a pool of worker processes.

Every agent meets the same episode seeds, so each comparison is paired (same layout, same people).
Results do not depend on the number of workers: each episode is a pure function of env id, agent
and seed. The Ray backend (:mod:`usan_gym.experiments.ray_backend`) runs the same :func:`run_job`.
"""

from __future__ import annotations

import json
import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from usan_gym.agent import Agent
from usan_gym.experiments.runner import EpisodeRecord, make_agent, run_episode
from usan_gym.registration import CLAIM_SCENARIOS, SCENARIOS
from usan_gym.scenario import load_scenario


def overrides_key(overrides: Mapping[str, Any] | None) -> str:
    """Scenario overrides as canonical JSON ("" for none): what a :class:`Job` carries to its worker."""
    return json.dumps(overrides, sort_keys=True) if overrides else ""


def check_overrides(env_ids: Sequence[str], overrides: Mapping[str, Any] | None) -> None:
    """Validate scenario overrides against every env's scenario before anything runs.

    Raises:
        ValueError: For an env built from several scenarios (no single scenario to override) or a bad
            value (the :class:`usan_gym.scenario.ScenarioError` names the field).
    """
    if not overrides:
        return
    names = {**SCENARIOS, **CLAIM_SCENARIOS}
    composite = [e for e in env_ids if e not in names]
    if composite:
        raise ValueError(f"scenario overrides apply to single-scenario envs; {composite} are built from several "
                         f"scenarios (single-scenario envs: {sorted(names)})")
    for env_id in env_ids:
        load_scenario(names[env_id], overrides)



@dataclass(frozen=True)
class Job:
    """One episode to run.

    ``scenario_overrides`` is :func:`overrides_key` of a nested mapping merged into the env's scenario
    (``gym.make(env_id, scenario_overrides=...)``, e.g. ``{"people": {"visit_time": [5, 20]}}``); "" runs
    the registered scenario.
    """

    env_id: str
    agent: str
    seed: int
    keep_view: bool = False
    keep_trace: bool = False
    scenario_overrides: str = ""


_CACHE: dict[tuple[str, str, str], tuple[gym.Env, Agent]] = {}


def _env_and_agent(env_id: str, agent_name: str, overrides: str = "") -> tuple[gym.Env, Agent]:
    """One env and agent per (env, agent, overrides) and process, reused across episodes (agents reset per episode)."""
    key = (env_id, agent_name, overrides)
    if key not in _CACHE:
        extra = {"scenario_overrides": json.loads(overrides)} if overrides else {}
        env = gym.make(env_id, render_mode="rgb_array", **extra)
        _CACHE[key] = (env, make_agent(agent_name, env, seed=0))
    return _CACHE[key]


def run_job(job: Job) -> EpisodeRecord:
    """Run one episode (in whatever process this is called)."""
    env, agent = _env_and_agent(job.env_id, job.agent, job.scenario_overrides)
    agent.seed(job.seed)
    record = run_episode(env, agent, job.env_id, job.agent, job.seed, final_view=job.keep_view)
    if not job.keep_trace:
        record.trace = []
    return record


def _one_thread_per_worker() -> None:
    """Pool initializer: one torch intra-op thread per worker process.

    torch's default (one thread per core) in each of ``workers`` processes oversubscribes the cores:
    with 2 workers on 2 cores the CNN's batch-1 forward pass took 50-185 ms instead of 8 ms, spinning
    threads waiting for each other. The CNN's outputs are the same with 1 or 2 threads (bit for bit,
    tests/test_evaluate.py compares the workers' episodes with the in-process ones).
    """
    try:
        import torch  # lazy: torch comes with the optional agents extra
    except ImportError:
        return
    torch.set_num_threads(1)


def iter_local(jobs: Sequence[Job], workers: int) -> Iterator[EpisodeRecord]:
    """Run jobs in ``workers`` processes (1 = in this process), yielding each record in job order.

    One pool serves every job, so each worker starts (imports, CNN, envs) once and keeps its (env, agent)
    cache, and a slow episode holds up only the results queued behind it, not an idle worker.
    """
    if workers <= 1:
        yield from map(run_job, jobs)
        return
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_one_thread_per_worker) as pool:
        yield from pool.imap(run_job, jobs)


def run_local(jobs: Sequence[Job], workers: int, progress: Callable[[Iterable], Iterable] | None = None
              ) -> list[EpisodeRecord]:
    """Run jobs in ``workers`` processes (1 = in this process); results in job order."""
    wrap = progress or (lambda it: it)
    return list(wrap(iter_local(jobs, workers)))
