"""The Ray backend of ``usan-gym evaluate --backend ray``: episodes sharded over Ray workers.

Each :class:`usan_gym.experiments.jobs.Job` becomes one Ray task calling
:func:`usan_gym.experiments.jobs.run_job`, so a row is the same pure function of (env id, agent, seed,
scenario overrides) as in the local backend and the results equal the local backend's for the same jobs
(apart from the ``wall_*`` timings). Ray worker processes are reused, so each keeps its (env, agent,
overrides) cache across the episodes it runs.

Where Ray runs: an already initialized Ray is used as is; else ``RAY_ADDRESS`` (e.g.
``ray://head:10001`` or ``auto``) connects to an existing cluster, whose nodes must have usan-gym
installed; else a local Ray with ``num_cpus=workers`` is started (and shut down at the end).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from usan_gym.experiments.jobs import Job, run_job
from usan_gym.experiments.runner import EpisodeRecord

#: What to install when Ray is missing.
INSTALL_HINT = 'pip install "usan-gym[ray]"'


class RayUnavailableError(ImportError, ValueError):
    """Ray is not installed (install the ``ray`` extra); a ``ValueError`` too, so the CLI reports it cleanly."""


def _import_ray() -> Any:
    try:
        # lazy: ray is an optional extra (usan-gym[ray])
        import ray
    except ImportError as err:
        raise RayUnavailableError(f"the ray backend needs Ray, which is not installed: {INSTALL_HINT}") from err
    return ray


def _init(ray: Any, workers: int) -> bool:
    """Connect to or start Ray; returns True when this call started it (and so should shut it down)."""
    if ray.is_initialized():
        return False
    if os.environ.get("RAY_ADDRESS"):
        ray.init(address=os.environ["RAY_ADDRESS"], log_to_driver=False)
    else:
        ray.init(num_cpus=max(1, int(workers)), include_dashboard=False, log_to_driver=False)
    return True


def _as_completed(ray: Any, refs: Sequence[Any]) -> Iterator[Any]:
    """Yield each object ref as its task finishes (for the progress bar)."""
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield from done


def run_ray(jobs: Sequence[Job], workers: int, progress: Callable[[Iterable], Iterable] | None = None
            ) -> list[EpisodeRecord]:
    """Run ``jobs`` as Ray tasks (one CPU each); results in job order.

    Args:
        jobs: Episodes to run.
        workers: CPUs of the local Ray started when none is running and ``RAY_ADDRESS`` is unset.
        progress: Wraps an iterable of finished tasks (e.g. a tqdm bar of ``len(jobs)``).

    Raises:
        RayUnavailableError: (an ``ImportError`` and ``ValueError``) when Ray is not installed, telling to
            ``pip install "usan-gym[ray]"``.
        ValueError: ``workers`` below 1.
    """
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    ray = _import_ray()
    if not jobs:
        return []
    started = _init(ray, workers)
    try:
        remote_run = ray.remote(num_cpus=1)(run_job)
        refs = [remote_run.remote(job) for job in jobs]
        wrap = progress or (lambda it: it)
        for _ in wrap(_as_completed(ray, refs)):
            pass
        return list(ray.get(refs))
    finally:
        if started:
            ray.shutdown()
