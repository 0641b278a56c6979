"""``usan-gym report``: the study. Agents x envs x seeded episodes -> report.md with intervals and paired tests.

Every agent meets the same seeds, so USAN is compared with each other agent episode by episode
(Wilcoxon signed-rank on the paired per-episode values). Rates carry 95 % Wilson intervals and metric
means 95 % bootstrap intervals (:mod:`usan_gym.experiments.stats`). The run is resumable: finished
episodes are kept in ``episodes.csv`` (rewritten atomically after every chunk of jobs, full float
precision), and a rerun with the same output folder runs only the missing (env, agent, seed) jobs, so
an interrupted study loses at most one chunk. The report is computed from the CSV's rows, so a resumed
study and an uninterrupted one give the same report.
"""

from __future__ import annotations

import csv
import json
import math
import os
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from usan_gym.experiments.jobs import Job, check_overrides, claim_overrides, iter_local, overrides_of
from usan_gym.experiments.plots import plot_outcome_bars, plot_violation_bars
from usan_gym.experiments.ray_backend import run_ray
from usan_gym.experiments.runner import EpisodeRecord, applies
from usan_gym.experiments.stats import Interval, bootstrap_mean_interval, paired_wilcoxon, wilson_interval

#: The episode outcomes whose rates the report gives.
RATE_OUTCOMES: tuple[str, ...] = ("success", "collision", "timeout")

#: Metrics the report shows per env when they apply, with their table labels (lower is better unless noted).
REPORT_METRICS: tuple[tuple[str, str], ...] = (
    ("time_to_goal", "time [s]"),
    ("path_length", "path [m]"),
    ("min_person_distance", "min dist [m]"),
    ("intimate_space_time", "intimate [s]"),
    ("personal_space_time", "personal [s]"),
    ("right_side_ratio", "right side"),
    ("passing_margin_ratio", "pass margin"),
    ("activity_zone_time", "activity [s]"),
    ("o_space_intrusion_time", "O-space [s]"),
    ("join_slot_error", "slot err [m]"),
    ("queue_cut", "queue cut"),
    ("queue_join_error", "queue err [m]"),
)

#: The social violation metrics drawn as bars with intervals.
VIOLATION_METRICS: tuple[str, ...] = ("intimate_space_time", "personal_space_time", "activity_zone_time",
                                      "o_space_intrusion_time", "queue_cut")

#: The claim's test (docs/architecture.md "The study"): per env, its context and the violation that context's
#: objectives exist to avoid, and whether higher is better. USAN is "better" than an agent in a context when
#: the paired difference on this measure favours USAN with p < :data:`CLAIM_ALPHA`.
CLAIM_MEASURES: dict[str, tuple[str, str, bool]] = {
    "usan/Hallway-v0": ("hallway", "right_side_ratio", True),
    "usan/ArtGallery-v0": ("art gallery", "activity_zone_time", False),
    "usan/GalleryViewingLine-v0": ("art gallery", "activity_zone_time", False),
    "usan/VendingMachine-v0": ("vending machine", "activity_zone_time", False),
    "usan/VendingViewingLine-v0": ("vending machine", "activity_zone_time", False),
    "usan/JoinGroup-v0": ("O-formation", "o_space_intrusion_time", False),
    "usan/JoinQueue-v0": ("queue", "queue_cut", False),
    "usan/Other-v0": ("other", "intimate_space_time", False),
    "usan/MultiContext-v0": ("building tour", "personal_space_time", False),
}

#: The job runners a study can use.
BACKENDS: tuple[str, ...] = ("local", "ray")

#: Significance level of the claim table's verdicts.
CLAIM_ALPHA = 0.05

#: The agent the paired comparisons are made against.
REFERENCE_AGENT = "usan"

#: Seed of the bootstrap's generators (the report is a pure function of the episodes; see :func:`_cell_rng`).
BOOTSTRAP_SEED = 0

CSV_FIXED = ("env", "agent", "seed", "outcome", "steps", "total_reward")


@dataclass
class StudyResult:
    """What a study run produced."""

    records: list[EpisodeRecord]
    report: dict[str, Any]
    files: list[Path] = field(default_factory=list)
    ran: int = 0


# ---------------------------------------------------------------------------------------- episodes.csv


def _number(text: str) -> float:
    return float(text) if text != "" else math.nan


def read_episodes(path: Path) -> list[EpisodeRecord]:
    """Records of an ``episodes.csv`` (the evaluation's or the report's format); [] when the file is absent.

    Raises:
        ValueError: Naming the file when its header lacks a required column or a row is malformed.
    """
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        missing = [c for c in (*CSV_FIXED, "wall_s") if c not in header]
        if missing:
            raise ValueError(f"{path}: not an episodes.csv (missing columns {missing})")
        names = [c for c in header if c not in (*CSV_FIXED, "wall_s")]
        records = []
        for line, row in enumerate(reader, start=2):
            try:
                metrics = {n: float(row[n]) for n in names if row[n] != ""}
                records.append(EpisodeRecord(row["env"], row["agent"], int(row["seed"]), int(row["steps"]),
                                             float(row["total_reward"]), row["outcome"], metrics,
                                             wall_s=_number(row["wall_s"])))
            except (TypeError, ValueError) as err:
                raise ValueError(f"{path}: line {line}: malformed row ({err})") from None
    return records


def write_episodes(records: Sequence[EpisodeRecord], path: Path) -> Path:
    """Write ``episodes.csv`` atomically (temp file + rename) with every float at full precision."""
    names = sorted({k for r in records for k in r.metrics})
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*CSV_FIXED, *names, "wall_s"])
        for r in records:
            writer.writerow([r.env_id, r.agent, r.seed, r.outcome, r.steps, repr(float(r.total_reward)),
                             *[repr(float(r.metrics[n])) if n in r.metrics else "" for n in names],
                             repr(float(r.wall_s))])
    os.replace(tmp, path)
    return path


# ---------------------------------------------------------------------------------------- running


def missing_jobs(env_ids: Sequence[str], agents: Sequence[str], seeds: Sequence[int],
                 done: Iterable[EpisodeRecord], key: str = "") -> list[Job]:
    """The (env, agent, seed) jobs of the study that ``done`` does not hold yet, in a fixed order.

    ``key`` (:func:`usan_gym.experiments.jobs.overrides_key` of the scenario overrides) goes to every job.
    """
    have = {(r.env_id, r.agent, r.seed) for r in done}
    return [Job(e, a, s, scenario_overrides=key) for e in env_ids for a in agents for s in seeds
            if (e, a, s) not in have and applies(a, e)]


def _batches(jobs: Sequence[Job], workers: int, backend: str, chunk: int) -> Iterator[list[EpisodeRecord]]:
    """The jobs' records in job order, ``chunk`` at a time (the last batch may be shorter).

    Locally one worker pool runs every job (:func:`iter_local`: workers start once and are never idle
    between batches); Ray runs each batch as tasks on its reused workers.
    """
    if backend == "local":
        batch: list[EpisodeRecord] = []
        for record in iter_local(jobs, workers):
            batch.append(record)
            if len(batch) == chunk:
                yield batch
                batch = []
        if batch:
            yield batch
    elif backend == "ray":
        for start in range(0, len(jobs), chunk):
            yield run_ray(jobs[start:start + chunk], workers)
    else:
        raise ValueError(f"unknown backend {backend!r} {BACKENDS}")


def run_study(env_ids: Sequence[str], agents: Sequence[str], episodes: int, seed: int, out: Path,
              workers: int = 2, backend: str = "local", show_progress: bool = True,
              reference: str = REFERENCE_AGENT, scenario_overrides: Mapping[str, Any] | None = None) -> StudyResult:
    """Run (or resume) the study and write ``episodes.csv``, ``report.json``, ``report.md`` and plots into ``out``.

    Args:
        env_ids: Env ids.
        agents: Agent names (``usan_gym.experiments.runner.AGENT_FACTORIES``); the paired comparisons use
            ``usan`` as the reference when it is among them.
        episodes: Episodes per (env, agent); seeds ``seed .. seed + episodes - 1``.
        seed: First episode seed.
        out: Output folder (created; an ``episodes.csv`` already there is resumed).
        workers: Worker processes (local) or CPUs (Ray).
        backend: "local" or "ray".
        show_progress: tqdm progress bar over the episodes still to run.
        reference: The agent every other agent is compared with, episode by episode.
        scenario_overrides: Nested mapping merged into every env's scenario (a scene variant, e.g.
            ``{"people": {"visit_time": [5, 20]}}``); recorded in ``scenario_overrides.json``, the report's
            config and ``report.md``. A folder is resumed only with the overrides its episodes ran with.

    Raises:
        ValueError: For no episodes, an unknown backend, bad overrides or overrides other than the folder's.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if backend not in BACKENDS:  # before anything is written
        raise ValueError(f"unknown backend {backend!r} {BACKENDS}")
    key = check_overrides(env_ids, scenario_overrides)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "episodes.csv"
    claim_overrides(out, key, resuming=csv_path.exists())
    seeds = list(range(seed, seed + episodes))
    records = read_episodes(csv_path)
    todo = missing_jobs(env_ids, agents, seeds, records, key)
    chunk = max(4, 4 * workers)
    with tqdm(total=len(todo), desc="study episodes", unit="ep", disable=not show_progress) as bar:
        for batch in _batches(todo, workers, backend, chunk):
            records += batch
            write_episodes(records, csv_path)
            bar.update(len(batch))
    wanted = {(e, a, s) for e in env_ids for a in agents for s in seeds}
    used = [r for r in read_episodes(csv_path) if (r.env_id, r.agent, r.seed) in wanted]
    config = {"envs": list(env_ids), "agents": list(agents), "episodes": episodes, "seed": seed, "backend": backend,
              "reference": reference, "scenario_overrides": overrides_of(key)}
    report = build_report(used, config)
    files = [csv_path, *write_report(report, out)]
    return StudyResult(used, report, files, ran=len(todo))


# ---------------------------------------------------------------------------------------- statistics


def _interval_json(iv: Interval) -> dict[str, float]:
    return {"mean": iv.estimate, "low": iv.low, "high": iv.high}


def _outcome_counts(group: Sequence[EpisodeRecord]) -> dict[str, int]:
    return {"success": sum(r.outcome == "success" for r in group),
            "collision": sum(r.outcome.startswith("collision") for r in group),
            "timeout": sum(r.outcome == "timeout" for r in group)}


def _cell_rng(env_id: str, agent: str, metric: str) -> np.random.Generator:
    """The bootstrap generator of one (env, agent, metric) cell, seeded by :data:`BOOTSTRAP_SEED` and its names.

    A cell's interval then depends on its own episodes only, not on which other agents, envs or metrics
    the report holds (one shared stream moved every later interval when an agent was added).
    """
    return np.random.default_rng([BOOTSTRAP_SEED, zlib.crc32(f"{env_id}|{agent}|{metric}".encode())])


def _row(group: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """Rates with Wilson intervals and metric means with bootstrap intervals for one (env, agent)."""
    n = len(group)
    counts = _outcome_counts(group)
    rates = {k: _interval_json(wilson_interval(counts[k], n)) for k in RATE_OUTCOMES}
    metrics = {}
    for name in sorted({k for r in group for k in r.metrics}):
        values = [r.metrics[name] for r in group if name in r.metrics and math.isfinite(r.metrics[name])]
        if values:
            rng = _cell_rng(group[0].env_id, group[0].agent, name)
            metrics[name] = {**_interval_json(bootstrap_mean_interval(values, rng)), "n": len(values)}
    return {"episodes": n, "rates": rates, "metrics": metrics}


def _paired(reference: Sequence[EpisodeRecord], other: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """Per metric: reference - other on the seeds both ran (metric present in both), Wilcoxon p."""
    ref = {r.seed: r for r in reference}
    oth = {r.seed: r for r in other}
    seeds = sorted(set(ref) & set(oth))
    result: dict[str, Any] = {}
    success = paired_wilcoxon([ref[s].outcome == "success" for s in seeds],
                              [oth[s].outcome == "success" for s in seeds])
    result["success"] = {"mean_difference": success.mean_difference, "pairs": success.pairs,
                         "p_value": success.p_value}
    for name, _ in REPORT_METRICS:
        both = [s for s in seeds if name in ref[s].metrics and name in oth[s].metrics]
        if both:
            c = paired_wilcoxon([ref[s].metrics[name] for s in both], [oth[s].metrics[name] for s in both])
            result[name] = {"mean_difference": c.mean_difference, "pairs": c.pairs, "p_value": c.p_value}
    return result


def _ordered(names: Iterable[str], preferred: Sequence[str]) -> list[str]:
    """The distinct ``names``: those in ``preferred`` in its order, then the rest in order of appearance."""
    present = dict.fromkeys(names)
    return [n for n in preferred if n in present] + [n for n in present if n not in preferred]


def build_report(records: Sequence[EpisodeRecord], config: dict[str, Any]) -> dict[str, Any]:
    """``report.json``: per env and agent the intervals, and the paired comparisons with the reference agent.

    Envs and agents come in ``config``'s order (``envs``, ``agents``), then any others in the order they first
    appear: a resumed study's report, whose CSV holds rows in the order they ran, reads as a fresh one's.
    """
    envs: dict[str, Any] = {}
    for env_id in _ordered((r.env_id for r in records), config.get("envs", ())):
        in_env = [r for r in records if r.env_id == env_id]
        agents = _ordered((r.agent for r in in_env), config.get("agents", ()))
        groups = {a: sorted((r for r in in_env if r.agent == a), key=lambda r: r.seed) for a in agents}
        entry: dict[str, Any] = {"agents": {a: _row(g) for a, g in groups.items()}}
        reference = config.get("reference", REFERENCE_AGENT)
        if reference in groups:
            entry["paired"] = {a: _paired(groups[reference], g) for a, g in groups.items() if a != reference}
        envs[env_id] = entry
    return {"config": config, "envs": envs}


# ---------------------------------------------------------------------------------------- writing


def _fmt(entry: dict[str, float] | None) -> str:
    if entry is None:
        return "-"
    return f"{entry['mean']:.2f} [{entry['low']:.2f}, {entry['high']:.2f}]"


def _p_text(p: float) -> str:
    return "<0.001" if p < 1e-3 else f"{p:.3f}"


def _env_section(env_id: str, entry: dict[str, Any], reference: str) -> list[str]:
    rows = entry["agents"]
    cols = [(k, lb) for k, lb in REPORT_METRICS if any(k in r["metrics"] for r in rows.values())]
    lines = [f"### {env_id}", "", "| agent | n | success | collision | timeout | "
             + " | ".join(lb for _, lb in cols) + " |", "|" + "---|" * (5 + len(cols))]
    for agent, r in rows.items():
        rates = " | ".join(_fmt(r["rates"][k]) for k in RATE_OUTCOMES)
        cells = " | ".join(_fmt(r["metrics"].get(k)) for k, _ in cols)
        lines.append(f"| {agent} | {r['episodes']} | {rates} | {cells} |")
    paired = entry.get("paired")
    if paired:
        names = [("success", "success"), *cols]
        lines += ["", f"Paired with `{reference}` (same seeds): mean of {reference} - agent, Wilcoxon p.", "",
                  "| agent | " + " | ".join(lb for _, lb in names) + " |", "|" + "---|" * (1 + len(names))]
        for agent, comp in paired.items():
            cells = " | ".join(f"{comp[k]['mean_difference']:+.2f} (p {_p_text(comp[k]['p_value'])})"
                               if k in comp else "-" for k, _ in names)
            lines.append(f"| {agent} | {cells} |")
    return [*lines, ""]


def claim_verdict(comparison: dict[str, Any] | None, higher_is_better: bool, alpha: float = CLAIM_ALPHA) -> str:
    """"better", "worse" or "no difference shown" for USAN from one paired comparison of the claim's measure.

    Args:
        comparison: ``{"mean_difference", "p_value", "pairs"}`` of reference - agent, or None when no
            episode pair had the measure.
        higher_is_better: Whether a larger value of the measure is the better behaviour.
        alpha: The significance level.
    """
    if comparison is None or not comparison["pairs"] or not comparison["p_value"] < alpha:
        return "no difference shown"
    favours_reference = (comparison["mean_difference"] > 0) == higher_is_better
    return "better" if favours_reference else "worse"


def claim_rows(report: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per (env with a claim measure, agent paired with the reference): measure, difference, p, verdict.

    The success rate gets its own verdict (a selection that stalls in a conflict of objectives shows as
    timeouts, not as a larger violation).
    """
    rows = []
    for env_id, entry in report["envs"].items():
        if env_id not in CLAIM_MEASURES or "paired" not in entry:
            continue
        context, metric, higher = CLAIM_MEASURES[env_id]
        for agent, comp in entry["paired"].items():
            measure = comp.get(metric)
            rows.append({"env": env_id, "context": context, "metric": metric, "agent": agent,
                         "mean_difference": None if measure is None else measure["mean_difference"],
                         "p_value": None if measure is None else measure["p_value"],
                         "pairs": 0 if measure is None else measure["pairs"],
                         "success_difference": comp["success"]["mean_difference"],
                         "success_p_value": comp["success"]["p_value"],
                         "verdict": claim_verdict(measure, higher),
                         "success_verdict": claim_verdict(comp["success"], True)})
    return rows


def _claim_section(report: dict[str, Any], reference: str) -> list[str]:
    rows = claim_rows(report)
    if not rows:
        return []
    lines = ["## The claim, per context", "",
             f"Each context's own violation, `{reference}` - agent on the same seeds (Wilcoxon p); `{reference}` is "
             f"better or worse where p < {CLAIM_ALPHA}, else no difference is shown. Right side: higher is better; "
             "the others are times [s] or counts, lower is better. Success: difference of success rates, its own p "
             "and verdict.", "",
             "| env | context | measure | agent | difference | p | pairs | verdict | success diff | p "
             "| success verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        diff = "-" if r["mean_difference"] is None else f"{r['mean_difference']:+.2f}"
        p = "-" if r["p_value"] is None else _p_text(r["p_value"])
        lines.append(f"| {r['env'].removeprefix('usan/')} | {r['context']} | {r['metric']} | {r['agent']} | {diff} "
                     f"| {p} | {r['pairs']} | {r['verdict']} | {r['success_difference']:+.2f} "
                     f"| {_p_text(r['success_p_value'])} | {r['success_verdict']} |")
    return [*lines, ""]


def _short(env_id: str) -> str:
    return env_id.removeprefix("usan/").removesuffix("-v0")


def _success_cell(row: dict[str, Any]) -> str:
    """``k [low, high]`` successes of n with the Wilson interval, and the collisions with people if any."""
    n, success = row["episodes"], row["rates"]["success"]
    people = row["metrics"].get("collision_human")
    hits = round(people["mean"] * people["n"]) if people else 0
    collisions = f" ({hits} coll.)" if hits else ""
    return f"{round(success['mean'] * n)} [{success['low']:.2f}, {success['high']:.2f}]{collisions}"


def _claim_cell(report: dict[str, Any], env_id: str, agent: str, reference: str) -> str:
    """One agent's mean of the env's claim measure, with the paired p against the reference and the verdict."""
    _, metric, higher = CLAIM_MEASURES[env_id]
    entry = report["envs"][env_id]
    mean = entry["agents"][agent]["metrics"].get(metric)
    if agent == reference:
        return _fmt(mean)
    comparison = entry.get("paired", {}).get(agent, {}).get(metric)
    if mean is None or comparison is None:
        return "-"
    verdict = claim_verdict(comparison, higher)
    verdict = "tie" if verdict == "no difference shown" else verdict
    return f"{mean['mean']:.2f} (p {_p_text(comparison['p_value'])}, {verdict})"


def summary_section(report: dict[str, Any]) -> list[str]:
    """The two summary tables (the README's): successes per env and agent, and each env's claim measure.

    Successes: count of n with the 95 % Wilson interval (collisions with people in brackets). Claim
    measure (:data:`CLAIM_MEASURES`): the reference's mean [95 % bootstrap interval], every other agent's
    mean with the paired Wilcoxon p against the reference and the verdict for the reference (better /
    worse at p < :data:`CLAIM_ALPHA`, else tie).
    """
    reference = report["config"].get("reference", REFERENCE_AGENT)
    envs = list(report["envs"])
    agents = list(dict.fromkeys(a for e in envs for a in report["envs"][e]["agents"]))
    lines = ["## Summary", "", "Successes (count, 95 % Wilson interval; collisions with people in brackets):", "",
             "| agent | " + " | ".join(_short(e) for e in envs) + " |", "|---" * (len(envs) + 1) + "|"]
    for agent in agents:
        cells = [_success_cell(report["envs"][e]["agents"][agent]) if agent in report["envs"][e]["agents"] else "-"
                 for e in envs]
        lines.append(f"| {agent} | " + " | ".join(cells) + " |")
    claim_envs = [e for e in envs if e in CLAIM_MEASURES and reference in report["envs"][e]["agents"]]
    if claim_envs:
        ordered = [reference, *(a for a in agents if a != reference)]
        lines += ["", f"Each env's claim measure: `{reference}`'s mean [95 % bootstrap interval], the others' means "
                  f"(paired Wilcoxon p against `{reference}`, verdict for `{reference}` at p < {CLAIM_ALPHA}):", "",
                  "| env | measure | " + " | ".join(ordered) + " |", "|---" * (len(ordered) + 2) + "|"]
        for env_id in claim_envs:
            cells = [_claim_cell(report, env_id, a, reference) if a in report["envs"][env_id]["agents"] else "-"
                     for a in ordered]
            lines.append(f"| {_short(env_id)} | {CLAIM_MEASURES[env_id][1]} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def report_markdown(report: dict[str, Any]) -> str:
    """``report.md``: the configuration, the summary tables, the claim per context, then one section per env."""
    cfg = report["config"]
    seeds = f"{cfg['seed']}-{cfg['seed'] + cfg['episodes'] - 1}"
    lines = ["# Study report", "",
             f"{cfg['episodes']} episodes per (env, agent), seeds {seeds}; agents {', '.join(cfg['agents'])}.",
             "Rates: 95 % Wilson intervals. Metrics: mean [95 % bootstrap interval] over the episodes where they "
             "apply.", ""]
    if cfg.get("scenario_overrides"):
        lines[3:3] = [f"Scene variant: scenario overrides `{json.dumps(cfg['scenario_overrides'], sort_keys=True)}` "
                      "in every env."]
    lines += summary_section(report)
    lines += _claim_section(report, cfg.get("reference", REFERENCE_AGENT))
    lines.append("## Per env")
    lines.append("")
    for env_id, entry in report["envs"].items():
        lines += _env_section(env_id, entry, cfg.get("reference", REFERENCE_AGENT))
    return "\n".join(lines)


def write_report(report: dict[str, Any], out: Path) -> list[Path]:
    """Write ``report.json``, ``report.md`` and the result plots; return their paths."""
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    (out / "report.md").write_text(report_markdown(report) + "\n")
    files = [out / "report.json", out / "report.md"]
    files.append(plot_outcome_bars(report, out / "outcomes.png"))
    files.append(plot_violation_bars(report, VIOLATION_METRICS, out / "violations.png"))
    return files
