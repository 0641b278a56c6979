"""Episodes as jobs: one (env id, agent, seed[, scenario overrides]) each, run here or in worker processes.

Every agent meets the same episode seeds, so each comparison is paired (same layout, same people).
Results do not depend on the number of workers: each episode is a pure function of env id, agent,
seed and scenario overrides. The Ray backend (:mod:`usan_gym.experiments.ray_backend`) runs the same
:func:`run_job`.
"""

from __future__ import annotations

import json
import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from usan_gym.agent import Agent
from usan_gym.envs.mixed import MIXED_SCENARIOS
from usan_gym.experiments.runner import EpisodeRecord, make_agent, run_episode
from usan_gym.registration import CLAIM_SCENARIOS, COMPOSITE, SCENARIOS
from usan_gym.scenario import load_scenario

#: The file of an output folder that records the scenario overrides its episodes ran with.
OVERRIDES_FILE = "scenario_overrides.json"


def _pruned(node: Any) -> Any:
    """``node`` without empty mappings (an override ``{"people": {}}`` changes nothing)."""
    if not isinstance(node, Mapping):
        return node
    kept = {k: _pruned(v) for k, v in node.items()}
    return {k: v for k, v in kept.items() if not (isinstance(v, Mapping) and not v)}


def overrides_key(overrides: Mapping[str, Any] | None) -> str:
    """Scenario overrides as canonical JSON ("" for none): what a :class:`Job` carries to its worker.

    Keys are sorted and empty mappings dropped; values are kept as given, so ``[5, 20]`` and ``[5.0, 20.0]``
    are different keys (a folder is then not resumed with the other: strict, never mixed).
    """
    pruned = _pruned(overrides or {})
    return json.dumps(pruned, sort_keys=True) if pruned else ""


def overrides_of(key: str) -> dict[str, Any]:
    """The nested mapping of an :func:`overrides_key` ({} for "")."""
    return json.loads(key) if key else {}


def _scenario_names(env_id: str) -> tuple[str, ...]:
    """The shipped scenarios an env id is built from (one, or the mixed-context env's six).

    Raises:
        ValueError: For an id that is neither.
    """
    single = {**SCENARIOS, **CLAIM_SCENARIOS}
    if env_id in single:
        return (single[env_id],)
    if env_id in COMPOSITE:
        return MIXED_SCENARIOS
    raise ValueError(f"no scenario known for env {env_id!r} (known: {sorted(single) + sorted(COMPOSITE)})")


def check_overrides(env_ids: Sequence[str], overrides: Mapping[str, Any] | None) -> str:
    """Validate scenario overrides against every scenario of every env before anything runs.

    Returns:
        Their :func:`overrides_key` ("" for none), what the jobs carry.

    Raises:
        ValueError: For an unknown env or a bad value (the :class:`usan_gym.scenario.ScenarioError` names the
            field and the scenario file).
    """
    key = overrides_key(overrides)
    if key:
        for env_id in env_ids:
            for name in _scenario_names(env_id):
                load_scenario(name, overrides)
    return key


def claim_overrides(out: Path, key: str, resuming: bool) -> None:
    """Record an output folder's scenario overrides (:data:`OVERRIDES_FILE`), or refuse to mix scenes.

    A folder without the file holds episodes of the registered scenarios (every output before overrides).

    Args:
        out: The output folder (exists).
        key: :func:`overrides_key` of this run's overrides.
        resuming: Whether this run adds to episodes already in the folder.

    Raises:
        ValueError: When resuming a folder whose episodes ran with other overrides.
    """
    path = out / OVERRIDES_FILE
    had = json.loads(path.read_text()) if path.exists() else {}
    if resuming and overrides_key(had) != key:
        raise ValueError(f"{out} holds episodes run with scenario overrides {had or 'none'}, not "
                         f"{overrides_of(key) or 'none'}: use another --out folder")
    if key:
        path.write_text(json.dumps(overrides_of(key), indent=2, sort_keys=True) + "\n")
    elif path.exists():  # this run's episodes are of the registered scenes
        path.unlink()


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
    """One env and agent per (env, agent, overrides key) and process, reused across episodes (agents reset)."""
    key = (env_id, agent_name, overrides)
    if key not in _CACHE:
        extra = {"scenario_overrides": overrides_of(overrides)} if overrides else {}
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
