"""The reward audit: does the shipped reward rank standing still below reaching the goal politely?

For every env, run three reference behaviours on the same seeds and compare their mean episode
returns under the scenario's reward weights (``rewards`` in the scenario YAML):

* ``stand_still`` (v = 0 for the whole episode: what a policy learns when stopping is the safe optimum),
* ``goal_seeker`` (drives straight at ``observation["goal"]``, blind to people and obstacles),
* ``usan`` (reaches the goal and keeps the social rules).

The ranking is sound (``order_ok``) when, in every env, ``usan`` returns more than standing still,
standing still returns less than the straight drive where the straight drive reaches the goal (moving to
the goal pays more than waiting out the clock: standing still is not the safe optimum), and ``usan``
returns more than the straight drive unless the straight drive *dominates* it: at least as good in every
reward term (each episode's sum of one ``info["rewards"]`` term, averaged over the seeds; within
:data:`TERM_TOLERANCE`). Where one behaviour is no worse in any term, every rescaling of the shipped
weights by non-negative factors ranks it at least as high (the mean return is a non-negative combination
of the term means; the tolerance makes this hold up to ``tolerance`` per term), so no such weighting can
put the other first and the row says something about the agent, not about the weights: that is
``dominated`` in the row. A term whose shipped weight is 0 (``disturbance``) is 0 on both sides, so the
test does not speak for a weighting that switches it on; the audit's second table shows that measure.
Weights decide the order only where the behaviours trade terms (a detour's time against an activity
zone's), and there USAN must come first. Where the straight drive hits people in most episodes, the two
failures are not ranked against each other by the audit; that waiting out an episode costs less than a
collision (no incentive to crash) is a rule on the weights themselves (tested). The README's reward
table is :func:`markdown_table` of this audit; the weights and the two rules that keep this order are
documented in ``usan_gym.scenario_sections.RewardConfig``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usan_gym.experiments.jobs import Job, run_local
from usan_gym.experiments.runner import EpisodeRecord

#: The audited behaviours, from worst to best under a sound reward.
AUDIT_AGENTS: tuple[str, ...] = ("stand_still", "goal_seeker", "usan")

#: How much worse in one term's mean a behaviour may be and still dominate [return units]. Two drives
#: that both arrive differ in ``progress`` only by where inside the goal radius they stop (0.007 in
#: Other's audit). A larger real gap fails the test, the safe side: the row is then ranked by its returns.
TERM_TOLERANCE: float = 0.05


def dominates(better: dict[str, float], worse: dict[str, float], tolerance: float = TERM_TOLERANCE) -> bool:
    """Whether term means ``better`` are at least those of ``worse`` (within ``tolerance``) in every term.

    Args:
        better: Mean per-episode sum of each reward term of one behaviour (return units).
        worse: The same for the other behaviour; a term missing on one side counts as 0.
        tolerance: Allowed shortfall per term (return units).

    Returns:
        True when ``better[t] >= worse[t] - tolerance`` for every term t of either side (NaN compares
        False); False when either side has no terms (nothing to compare).
    """
    if not better or not worse:
        return False
    return all(better.get(t, 0.0) >= worse.get(t, 0.0) - tolerance for t in set(better) | set(worse))


def order_ok(row: dict[str, Any]) -> bool:
    """The audit's ranking rule for one env's row (see the module docstring)."""
    still, seeker, usan = (row[a]["return_mean"] for a in AUDIT_AGENTS)
    crashes = row["goal_seeker"]["collision_rate"] > 0.5
    usan_above_seeker = usan > seeker or bool(row.get("dominated"))
    return bool(usan_above_seeker and usan > still and (crashes or still < seeker))


def _term_means(group: Sequence[EpisodeRecord]) -> dict[str, float]:
    """Mean over episodes of each reward term's episode sum (terms missing in a record count as 0)."""
    names = sorted({t for r in group for t in r.reward_terms})
    return {t: float(np.mean([r.reward_terms.get(t, 0.0) for r in group])) for t in names}


def audit_rows(records: Sequence[EpisodeRecord]) -> list[dict[str, Any]]:
    """One row per env: mean return, success and collision rate of each audited agent, and ``order_ok``."""
    rows = []
    for env_id in dict.fromkeys(r.env_id for r in records):
        row: dict[str, Any] = {"env": env_id}
        for agent in AUDIT_AGENTS:
            group = [r for r in records if r.env_id == env_id and r.agent == agent]
            returns = np.array([r.total_reward for r in group], dtype=np.float64)
            forced = [r.metrics["people_disturbance"] for r in group if "people_disturbance" in r.metrics]
            row[agent] = {"episodes": len(group), "return_mean": float(returns.mean()),
                          "return_std": float(returns.std()),
                          "success_rate": float(np.mean([r.outcome == "success" for r in group])),
                          "collision_rate": float(np.mean([r.outcome.startswith("collision") for r in group])),
                          "disturbance_mean": float(np.mean(forced)) if forced else None,
                          "terms": _term_means(group)}
        # The straight drive no worse than USAN in any term: no weighting ranks USAN first.
        row["dominated"] = dominates(row["goal_seeker"]["terms"], row["usan"]["terms"])
        row["order_ok"] = order_ok(row)
        rows.append(row)
    return rows


def reward_audit(env_ids: Sequence[str], episodes: int, seed: int, workers: int = 1,
                 progress: Callable[[Iterable], Iterable] | None = None) -> dict[str, Any]:
    """Run the audit: ``episodes`` seeds (``seed ..``) per env and audited agent.

    Returns:
        ``{"rows": audit_rows(...), "config": {...}, "order_ok": all rows ok}``.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    jobs = [Job(e, a, seed + k) for e in env_ids for a in AUDIT_AGENTS for k in range(episodes)]
    rows = audit_rows(run_local(jobs, workers, progress))
    return {"rows": rows, "order_ok": all(r["order_ok"] for r in rows),
            "config": {"envs": list(env_ids), "episodes": episodes, "seed": seed}}


def _verdict(row: dict[str, Any]) -> str:
    """The table's "order ok" cell."""
    if not row["order_ok"]:
        return "NO"
    seeker_first = row["goal_seeker"]["return_mean"] >= row["usan"]["return_mean"]
    return "yes (straight drive no worse in any term)" if seeker_first else "yes"


def markdown_table(audit: dict[str, Any]) -> str:
    """The audit as Markdown: mean return (success rate, collision rate) of each agent per env.

    A second table gives each agent's mean ``people_disturbance`` [m/s] (what the walkers and standing
    people spent making way; the weights charge it only through ``rewards.disturbance``), a third the
    straight drive's and USAN's mean sum of each non-zero reward term (what the dominance test reads).
    """
    head = "| env | " + " | ".join(f"{a} return (success, collision)" for a in AUDIT_AGENTS) + " | order ok |"
    lines = [head, "|" + "---|" * (len(AUDIT_AGENTS) + 2)]
    for row in audit["rows"]:
        cells = " | ".join(f"{row[a]['return_mean']:.2f} ({row[a]['success_rate']:.2f}, {row[a]['collision_rate']:.2f})"
                           for a in AUDIT_AGENTS)
        lines.append(f"| {row['env'].split('/')[1]} | {cells} | {_verdict(row)} |")
    lines += ["", "| env | " + " | ".join(f"{a} people_disturbance [m/s]" for a in AUDIT_AGENTS) + " |",
              "|" + "---|" * (len(AUDIT_AGENTS) + 1)]
    for row in audit["rows"]:
        cells = " | ".join("-" if row[a].get("disturbance_mean") is None else f"{row[a]['disturbance_mean']:.2f}"
                           for a in AUDIT_AGENTS)
        lines.append(f"| {row['env'].split('/')[1]} | {cells} |")
    lines += ["", "| env | reward terms, goal_seeker / usan (mean per episode) |", "|---|---|"]
    for row in audit["rows"]:
        seeker, usan = row["goal_seeker"].get("terms", {}), row["usan"].get("terms", {})
        names = [t for t in sorted(set(seeker) | set(usan)) if seeker.get(t, 0.0) or usan.get(t, 0.0)]
        cells = ", ".join(f"{t} {seeker.get(t, 0.0):.2f} / {usan.get(t, 0.0):.2f}" for t in names)
        lines.append(f"| {row['env'].split('/')[1]} | {cells or '-'} |")
    return "\n".join(lines)


def write_audit(audit: dict[str, Any], out: Path) -> list[Path]:
    """``reward_audit.json`` and ``reward_audit.md`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "reward_audit.json").write_text(json.dumps(audit, indent=2) + "\n")
    (out / "reward_audit.md").write_text(markdown_table(audit) + "\n")
    return [out / "reward_audit.json", out / "reward_audit.md"]
