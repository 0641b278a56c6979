"""``usan-gym evaluate``: agents x envs x seeded episodes -> episodes.csv, summary.json, tables, plots.

Every agent meets the same episode seeds, so each comparison is paired (same layout, same people).
The local backend runs episodes in worker processes on this machine; results do not depend on the
number of workers (each episode is a pure function of env id, agent and seed).
"""

from __future__ import annotations

import csv
import json
import multiprocessing as mp
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from usan_gym.runner import EpisodeRecord

#: Columns shown in the printed table, in order, when present.
TABLE_METRICS: tuple[tuple[str, str], ...] = (
    ("time_to_goal", "time [s]"),
    ("path_length", "path [m]"),
    ("min_person_distance", "min dist [m]"),
    ("personal_space_time", "personal [s]"),
    ("right_side_ratio", "right side"),
    ("activity_zone_time", "activity [s]"),
    ("o_space_intrusion_time", "O-space [s]"),
    ("join_slot_error", "slot err [m]"),
    ("queue_cut", "queue cut"),
    ("queue_join_error", "queue err [m]"),
)


@dataclass(frozen=True)
class Job:
    """One episode to run."""

    env_id: str
    agent: str
    seed: int
    keep_view: bool = False
    keep_trace: bool = False


@dataclass
class EvaluationResult:
    """Everything an evaluation produced."""

    records: list[EpisodeRecord]
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)


# ---------------------------------------------------------------------------------------- workers

_CACHE: dict[tuple[str, str], tuple[Any, Any]] = {}


def _env_and_agent(env_id: str, agent_name: str) -> tuple[Any, Any]:
    """One env and agent per (env, agent) and process, reused across episodes (agents reset per episode)."""
    import gymnasium as gym

    from usan_gym.runner import make_agent

    key = (env_id, agent_name)
    if key not in _CACHE:
        env = gym.make(env_id, render_mode="rgb_array")
        _CACHE[key] = (env, make_agent(agent_name, env, seed=0))
    return _CACHE[key]


def run_job(job: Job) -> EpisodeRecord:
    """Run one episode (in whatever process this is called)."""
    from usan_gym.runner import run_episode

    env, agent = _env_and_agent(job.env_id, job.agent)
    if hasattr(agent, "seed"):
        agent.seed(job.seed)
    record = run_episode(env, agent, job.env_id, job.agent, job.seed, final_view=job.keep_view)
    if not job.keep_trace:
        record.trace = []
    return record


def run_local(jobs: Sequence[Job], workers: int, progress: Callable[[Iterable], Iterable] | None = None
              ) -> list[EpisodeRecord]:
    """Run jobs in ``workers`` processes (1 = in this process); results in job order."""
    wrap = progress or (lambda it: it)
    if workers <= 1:
        return [r for r in wrap(map(run_job, jobs))]
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers) as pool:
        return list(wrap(pool.imap(run_job, jobs)))


# ---------------------------------------------------------------------------------------- outputs


def summarize(records: Sequence[EpisodeRecord], config: dict[str, Any]) -> dict[str, Any]:
    """``summary.json`` (DESIGN section 11): one row per (env, agent) with means over episodes."""
    rows = []
    keys = list(dict.fromkeys((r.env_id, r.agent) for r in records))
    for env_id, agent in keys:
        group = [r for r in records if r.env_id == env_id and r.agent == agent]
        names = sorted({k for r in group for k in r.metrics})
        metrics = {n: float(np.mean([r.metrics[n] for r in group if n in r.metrics])) for n in names}
        rows.append({
            "env": env_id, "agent": agent, "episodes": len(group),
            "success_rate": float(np.mean([r.outcome == "success" for r in group])),
            "collision_rate": float(np.mean([r.outcome.startswith("collision") for r in group])),
            "metrics": metrics,
            "wall_s_mean": float(np.mean([r.wall_s for r in group])),
        })
    return {"rows": rows, "config": config}


def write_csv(records: Sequence[EpisodeRecord], path: Path) -> Path:
    """``episodes.csv``: env, agent, seed, outcome, steps, total_reward, every metric, wall_s."""
    names = sorted({k for r in records for k in r.metrics})
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["env", "agent", "seed", "outcome", "steps", "total_reward", *names, "wall_s"])
        for r in records:
            writer.writerow([r.env_id, r.agent, r.seed, r.outcome, r.steps, f"{r.total_reward:.6g}",
                             *[("" if n not in r.metrics else f"{r.metrics[n]:.6g}") for n in names],
                             f"{r.wall_s:.3f}"])
    return path


def format_table(summary: dict[str, Any]) -> str:
    """Plain-text table per env: success, collisions, then each metric that applies."""
    lines = []
    for env_id in dict.fromkeys(row["env"] for row in summary["rows"]):
        rows = [row for row in summary["rows"] if row["env"] == env_id]
        cols = [(k, label) for k, label in TABLE_METRICS if any(k in row["metrics"] for row in rows)]
        header = f"{'agent':20s} {'n':>3s} {'success':>8s} {'collide':>8s} " + " ".join(f"{lb:>13s}" for _, lb in cols)
        lines += [f"== {env_id}", header]
        for row in rows:
            cells = " ".join(f"{row['metrics'][k]:13.2f}" if k in row["metrics"] else f"{'-':>13s}" for k, _ in cols)
            lines.append(f"{row['agent']:20s} {row['episodes']:3d} {row['success_rate']:8.2f} "
                         f"{row['collision_rate']:8.2f} {cells}")
        lines.append("")
    return "\n".join(lines)


def markdown_table(summary: dict[str, Any]) -> str:
    """The same table in Markdown (for the README)."""
    cols = [(k, label) for k, label in TABLE_METRICS if any(k in row["metrics"] for row in summary["rows"])]
    head = "| env | agent | n | success | collisions | " + " | ".join(lb for _, lb in cols) + " |"
    lines = [head, "|" + "---|" * (5 + len(cols))]
    for row in summary["rows"]:
        cells = " | ".join(f"{row['metrics'][k]:.2f}" if k in row["metrics"] else "-" for k, _ in cols)
        lines.append(f"| {row['env'].split('/')[1]} | {row['agent']} | {row['episodes']} | {row['success_rate']:.2f} | "
                     f"{row['collision_rate']:.2f} | {cells} |")
    return "\n".join(lines)


def _save_figure(fig: Any, path: Path) -> Path:
    """Lay out, write (PNG, 110 dpi) and close a matplotlib figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_trajectories(records: Sequence[EpisodeRecord], out: Path) -> list[Path]:
    """Per env: the top-down view at the end of the first episode of each agent, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for env_id in dict.fromkeys(r.env_id for r in records):
        views = [r for r in records if r.env_id == env_id and r.final_view is not None]
        if not views:
            continue
        fig, axes = plt.subplots(len(views), 1, figsize=(8, 3.2 * len(views)), squeeze=False)
        for ax, r in zip(axes[:, 0], views, strict=True):
            ax.imshow(r.final_view)
            ax.set_title(f"{env_id}  {r.agent}  seed {r.seed}: {r.outcome}", fontsize=9)
            ax.axis("off")
        paths.append(_save_figure(fig, out / f"trajectories_{env_id.split('/')[1]}.png"))
    return paths


def plot_timelines(records: Sequence[EpisodeRecord], out: Path) -> list[Path]:
    """The paper's Fig. 7, measured, for each traced episode.

    Active objectives over time with the true context underneath, and the perceived context
    probabilities.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for r in records:
        if not r.trace:
            continue
        t = np.array([row["t"] for row in r.trace])
        names = list(dict.fromkeys(n for row in r.trace for n in row.get("objectives", [])))
        contexts = list(dict.fromkeys(row["context"] for row in r.trace))
        has_probs = any("probs" in row for row in r.trace)
        fig, axes = plt.subplots(3 if has_probs else 2, 1, figsize=(10, 6), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 1, 2] if has_probs else [3, 1]})
        for i, name in enumerate(names):
            on = np.array([name in row.get("objectives", []) for row in r.trace])
            axes[0].fill_between(t, i - 0.4, i + 0.4, where=on, step="post", alpha=0.8)
        axes[0].set_yticks(range(len(names)), names)
        axes[0].set_title(f"{r.env_id} {r.agent} seed {r.seed}: active objectives")
        idx = np.array([contexts.index(row["context"]) for row in r.trace])
        axes[1].step(t, idx, where="post")
        axes[1].set_yticks(range(len(contexts)), contexts)
        axes[1].set_ylabel("true")
        if has_probs:
            from usan_gym.types import VISUAL_CONTEXTS

            probs = np.array([row.get("probs", [np.nan] * 4) for row in r.trace], dtype=float)
            for k, c in enumerate(VISUAL_CONTEXTS):
                axes[2].plot(t, probs[:, k], label=c.value)
            axes[2].set_ylabel("p(context)")
            axes[2].legend(fontsize=7, loc="upper right")
        axes[-1].set_xlabel("time [s]")
        paths.append(_save_figure(fig, out / f"timeline_{r.env_id.split('/')[1]}_{r.agent}_seed{r.seed}.png"))
    return paths


def evaluate(env_ids: Sequence[str], agents: Sequence[str], episodes: int, seed: int, out: Path | None,
             workers: int = 1, backend: str = "local", show_progress: bool = True,
             trace_env: str = "usan/MultiContext-v0") -> EvaluationResult:
    """Run the evaluation and write its files (when ``out`` is given).

    Args:
        env_ids: Env ids.
        agents: Agent names (``usan_gym.runner.AGENT_NAMES``).
        episodes: Episodes per (env, agent); seeds ``seed .. seed + episodes - 1``.
        seed: First episode seed.
        out: Output folder, or None for no files.
        workers: Worker processes of the local backend.
        backend: "local" (processes) or "ray".
        show_progress: tqdm progress bar.
        trace_env: The env whose first episode records the agents' decision traces for the timeline plot.
    """
    jobs = [Job(e, a, seed + k, keep_view=(k == 0), keep_trace=(k == 0 and e == trace_env))
            for e in env_ids for a in agents for k in range(episodes)]
    progress = (lambda it: tqdm(it, total=len(jobs), desc="episodes", unit="ep")) if show_progress else None
    if backend == "local":
        records = run_local(jobs, workers, progress)
    elif backend == "ray":
        from usan_gym.ray_backend import run_ray

        records = run_ray(jobs, workers, progress)
    else:
        raise ValueError(f"unknown backend {backend!r} (local, ray)")
    config = {"envs": list(env_ids), "agents": list(agents), "episodes": episodes, "seed": seed,
              "backend": backend, "wall_workers": workers}
    summary = summarize(records, config)
    result = EvaluationResult(records, summary)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        result.files.append(write_csv(records, out / "episodes.csv"))
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        result.files.append(out / "summary.json")
        (out / "table.md").write_text(markdown_table(summary) + "\n")
        result.files.append(out / "table.md")
        result.files += plot_trajectories(records, out)
        result.files += plot_timelines(records, out)
    return result
