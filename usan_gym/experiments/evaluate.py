"""``usan-gym evaluate``: agents x envs x seeded episodes -> episodes.csv, summary.json, tables, plots.

Every agent meets the same episode seeds, so each comparison is paired (same layout, same people).
The episodes run as :mod:`usan_gym.experiments.jobs` (local worker processes) or on Ray; results do not
depend on the number of workers (each episode is a pure function of env id, agent and seed).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from usan_gym.experiments.jobs import Job, check_overrides, claim_overrides, overrides_of, run_local
from usan_gym.experiments.plots import MAX_TRAJECTORY_PANELS, plot_timelines, plot_trajectories
from usan_gym.experiments.ray_backend import run_ray
from usan_gym.experiments.runner import EpisodeRecord, applies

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


@dataclass
class EvaluationResult:
    """Everything an evaluation produced."""

    records: list[EpisodeRecord]
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)


# ---------------------------------------------------------------------------------------- outputs


def summarize(records: Sequence[EpisodeRecord], config: dict[str, Any]) -> dict[str, Any]:
    """``summary.json`` (docs/architecture.md, "Stable outputs"): one row per (env, agent) with means over episodes."""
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


def evaluate(env_ids: Sequence[str], agents: Sequence[str], episodes: int, seed: int, out: Path | None,
             workers: int = 1, backend: str = "local", show_progress: bool = True,
             trace_env: str = "usan/MultiContext-v0",
             scenario_overrides: Mapping[str, Any] | None = None) -> EvaluationResult:
    """Run the evaluation and write its files (when ``out`` is given).

    Args:
        env_ids: Env ids.
        agents: Agent names (``usan_gym.experiments.runner.AGENT_NAMES``).
        episodes: Episodes per (env, agent); seeds ``seed .. seed + episodes - 1``.
        seed: First episode seed.
        out: Output folder, or None for no files.
        workers: Worker processes of the local backend.
        backend: "local" (processes) or "ray".
        show_progress: tqdm progress bar.
        trace_env: The env whose first episode records the agents' decision traces for the timeline plot.
        scenario_overrides: Nested mapping merged into every env's scenario (a scene variant), validated
            before anything runs and recorded in ``summary.json``'s config.
    """
    key = check_overrides(env_ids, scenario_overrides)
    # One scene picture per (env, seed) shown in the trajectory figures: the first agent's.
    jobs = [Job(e, a, seed + k, keep_view=(a == agents[0] and k < MAX_TRAJECTORY_PANELS),
                keep_trace=(k == 0 and e == trace_env), scenario_overrides=key)
            for e in env_ids for a in agents for k in range(episodes) if applies(a, e)]
    progress = (lambda it: tqdm(it, total=len(jobs), desc="episodes", unit="ep")) if show_progress else None
    if backend == "local":
        records = run_local(jobs, workers, progress)
    elif backend == "ray":

        records = run_ray(jobs, workers, progress)
    else:
        raise ValueError(f"unknown backend {backend!r} (local, ray)")
    config = {"envs": list(env_ids), "agents": list(agents), "episodes": episodes, "seed": seed,
              "backend": backend, "wall_workers": workers, "scenario_overrides": overrides_of(key)}
    summary = summarize(records, config)
    result = EvaluationResult(records, summary)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        claim_overrides(out, key, resuming=False)  # a study resumed from this folder must not mix scenes
        result.files.append(write_csv(records, out / "episodes.csv"))
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        result.files.append(out / "summary.json")
        (out / "table.md").write_text(markdown_table(summary) + "\n")
        result.files.append(out / "table.md")
        result.files += plot_trajectories(records, out)
        result.files += plot_timelines(records, out)
    return result
