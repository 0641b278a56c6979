"""The documents beside an exported SB3 policy: learning curve (numbers and PNG) and the Markdown card.

See docs/architecture.md, "Baselines".
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Number of points of the stored learning curve (episodes are averaged in that many windows).
CURVE_POINTS = 40


def learning_curve(episodes: Sequence[Mapping[str, Any]], points: int = CURVE_POINTS) -> dict[str, list[float]]:
    """Episodes (in finishing order) averaged in ``points`` consecutive windows.

    Args:
        episodes: Rows of :class:`usan_gym.training.callbacks.SocialMetricsCallback` (``timesteps``,
            ``r``, ``outcome``).
        points: Number of windows (fewer when there are fewer episodes).

    Returns:
        ``timesteps`` (env steps at the window's last episode), ``episode_return`` (mean return),
        ``success_rate`` and ``collision_rate`` (fractions), ``episodes`` (per window).
    """
    if not episodes:
        return {"timesteps": [], "episode_return": [], "success_rate": [], "collision_rate": [], "episodes": []}
    chunks = np.array_split(np.arange(len(episodes)), min(points, len(episodes)))
    t = np.array([e["timesteps"] for e in episodes])
    r = np.array([e["r"] for e in episodes])
    s = np.array([e["outcome"] == "success" for e in episodes], dtype=float)
    c = np.array([str(e["outcome"]).startswith("collision") for e in episodes], dtype=float)
    return {"timesteps": [int(t[i[-1]]) for i in chunks],
            "episode_return": [round(float(r[i].mean()), 4) for i in chunks],
            "success_rate": [round(float(s[i].mean()), 4) for i in chunks],
            "collision_rate": [round(float(c[i].mean()), 4) for i in chunks], "episodes": [len(i) for i in chunks]}


def plot_learning_curve(curve: Mapping[str, Sequence[float]], title: str, path: Path) -> Path:
    """PNG of the mean episode return and the success / collision rates against env steps."""
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(6, 4.5), sharex=True)
    ax_r.plot(curve["timesteps"], curve["episode_return"], marker=".")
    ax_r.set_ylabel("episode return")
    ax_r.set_title(title, fontsize=9)
    ax_s.plot(curve["timesteps"], curve["success_rate"], marker=".", label="success")
    ax_s.plot(curve["timesteps"], curve["collision_rate"], marker=".", label="collision")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_ylabel("rate")
    ax_s.set_xlabel("env steps")
    ax_s.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def _header(record: Mapping[str, Any], name: str) -> list[str]:
    """Title, how the policy was trained, and its files."""
    tr = record["training"]
    return [
        f"# {name}: {record['algo'].upper()} on `{record['env_id']}`", "",
        f"- command: `{tr['command']}`",
        f"- seed {tr['seed']}, {tr['timesteps']} env steps ({tr['n_envs']} envs, {tr['vec_env']}), "
        f"wall-clock {tr['wall_clock_s']:.0f} s ({tr['steps_per_s']:.0f} env steps/s incl. updates)",
        f"- observation keys: {', '.join(record['observe'])}" + ("" if "image" in record["observe"] else
                                                                 " (trained without the camera image)"),
        f"- stable-baselines3 {tr['versions']['stable_baselines3']}, torch {tr['versions']['torch']}",
        f"- files: `{name}.json` (this record + rebuild recipe), `{name}.pt` (state_dict, "
        "`torch.load(weights_only=True)`), learning curve `" + f"{name}.png`", "",
    ]


def _evaluation(ev: Mapping[str, Any]) -> list[str]:
    """The final evaluation: rates, per-scenario table (mixed env), metric means."""
    lines = [
        "## Final evaluation (deterministic policy, held-out seeds)", "",
        f"{ev.get('episodes', 0)} episodes, seeds {ev.get('seeds')}: "
        f"success {ev.get('success_rate', float('nan')):.2f}, "
        f"collision {ev.get('collision_rate', float('nan')):.2f}, timeout {ev.get('timeout_rate', float('nan')):.2f}, "
        f"mean return {ev.get('mean_return', float('nan')):.2f}", "",
    ]
    if "per_scenario" in ev:
        lines += ["| scenario | episodes | success | collision |", "|---|---|---|---|"]
        lines += [f"| {s} | {v['episodes']} | {v['success_rate']:.2f} | {v['collision_rate']:.2f} |"
                  for s, v in ev["per_scenario"].items()]
        lines.append("")
    if ev.get("metrics"):
        lines += ["| metric | mean |", "|---|---|"] + [f"| {k} | {v:.3f} |" for k, v in ev["metrics"].items()] + [""]
    return lines


def model_card(record: Mapping[str, Any], name: str) -> str:
    """The Markdown training record beside the exported files (``<name>.md``).

    Args:
        record: The exported JSON record (``training``, ``learning_curve``, optional ``evaluation``).
        name: The file stem.
    """
    tr, curve = record["training"], record["learning_curve"]
    lines = _header(record, name) + _evaluation(record.get("evaluation", {}))
    lines += ["## Learning curve (training episodes, windowed means)", "",
              "| env steps | episodes | return | success | collision |", "|---|---|---|---|---|"]
    lines += [f"| {t} | {n} | {r:.2f} | {s:.2f} | {c:.2f} |" for t, n, r, s, c in zip(
        curve["timesteps"], curve["episodes"], curve["episode_return"], curve["success_rate"],
        curve["collision_rate"], strict=True)]
    lines += ["", "## Hyperparameters", "", "```json", json.dumps(tr["hyperparameters"], indent=2), "```", ""]
    return "\n".join(lines)
