"""Figures of the applications: confusion matrices, trajectories, objective timelines.

matplotlib is imported inside each function: it costs about half a second and plain env users never
need it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usan_gym.experiments.runner import EpisodeRecord
from usan_gym.types import VISUAL_CONTEXTS


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (files only, no display needed)."""
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: pyplot must be imported after the backend is chosen
    import matplotlib.pyplot as plt

    return plt


def save_confusion_png(report: dict[str, Any], path: str | Path, title: str = "") -> Path:
    """Confusion matrix as row percentages (C_ij = % of class i predicted as j), like the paper's figure."""
    plt = pyplot()

    cm = np.asarray(report["confusion"], dtype=np.float64)
    pct = 100.0 * cm / np.maximum(cm.sum(axis=1, keepdims=True), 1.0)
    classes = report["classes"]
    fig, ax = plt.subplots(figsize=(5.2, 4.6), dpi=110)
    ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
    for i, j in np.ndindex(pct.shape):
        ax.text(j, i, f"{pct[i, j]:.1f}%", ha="center", va="center", color="white" if pct[i, j] > 55 else "black")
    ticks = np.arange(len(classes))
    ax.set_xticks(ticks, [c.replace("_", "\n") for c in classes])
    ax.set_yticks(ticks, [c.replace("_", "\n") for c in classes])
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(f"{title}\naccuracy {100 * report['accuracy']:.2f}%" if title else
                 f"accuracy {100 * report['accuracy']:.2f}%")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def _save_figure(fig: Any, path: Path) -> Path:
    """Lay out, write (PNG, 110 dpi) and close a matplotlib figure."""
    plt = pyplot()

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_trajectories(records: Sequence[EpisodeRecord], out: Path) -> list[Path]:
    """Per env: the top-down view at the end of the first episode of each agent, side by side."""
    plt = pyplot()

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
    plt = pyplot()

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

            probs = np.array([row.get("probs", [np.nan] * 4) for row in r.trace], dtype=float)
            for k, c in enumerate(VISUAL_CONTEXTS):
                axes[2].plot(t, probs[:, k], label=c.value)
            axes[2].set_ylabel("p(context)")
            axes[2].legend(fontsize=7, loc="upper right")
        axes[-1].set_xlabel("time [s]")
        paths.append(_save_figure(fig, out / f"timeline_{r.env_id.split('/')[1]}_{r.agent}_seed{r.seed}.png"))
    return paths


def _agent_colors(agents: Sequence[str]) -> dict[str, Any]:
    """One colour per agent, the same in every panel (tab10 order)."""
    plt = pyplot()

    cmap = plt.get_cmap("tab10")
    return {a: cmap(i % 10) for i, a in enumerate(agents)}


def _all_agents(report: dict[str, Any]) -> list[str]:
    return list(dict.fromkeys(a for entry in report["envs"].values() for a in entry["agents"]))


def plot_outcome_bars(report: dict[str, Any], path: Path) -> Path:
    """Per env, stacked bars of success / collision / timeout rates per agent (the study's report.json)."""
    plt = pyplot()

    envs = list(report["envs"])
    agents = _all_agents(report)
    cols = min(4, len(envs))
    rows = int(np.ceil(len(envs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.9 * rows), squeeze=False, sharey=True)
    colors = {"success": "#4c9a2a", "collision": "#c0392b", "timeout": "#b0b0b0"}
    for ax, env_id in zip(axes.flat, envs, strict=False):
        entry = report["envs"][env_id]["agents"]
        names = [a for a in agents if a in entry]
        bottom = np.zeros(len(names))
        for outcome, color in colors.items():
            heights = np.array([entry[a]["rates"][outcome]["mean"] for a in names])
            ax.bar(np.arange(len(names)), heights, bottom=bottom, color=color, label=outcome)
            bottom += heights
        ax.set_xticks(np.arange(len(names)), names, rotation=60, ha="right", fontsize=7)
        ax.set_title(env_id.split("/")[-1], fontsize=9)
        ax.set_ylim(0, 1)
    for ax in axes.flat[len(envs):]:
        ax.axis("off")
    axes.flat[0].set_ylabel("share of episodes")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    return _save_figure(fig, path)


def plot_violation_bars(report: dict[str, Any], metrics: Sequence[str], path: Path) -> Path:
    """Per env (rows) and violation metric (columns, where it applies): bars per agent with 95 % intervals."""
    plt = pyplot()

    envs = list(report["envs"])
    agents = _all_agents(report)
    colors = _agent_colors(agents)
    shown = [m for m in metrics if any(m in r["metrics"] for e in report["envs"].values()
                                       for r in e["agents"].values())]
    fig, axes = plt.subplots(len(envs), max(1, len(shown)), figsize=(2.6 * max(1, len(shown)), 2.3 * len(envs)),
                             squeeze=False)
    for i, env_id in enumerate(envs):
        entry = report["envs"][env_id]["agents"]
        for j, metric in enumerate(shown):
            ax = axes[i, j]
            names = [a for a in agents if a in entry and metric in entry[a]["metrics"]]
            if not names:
                ax.axis("off")
                continue
            stats = [entry[a]["metrics"][metric] for a in names]
            means = np.array([s["mean"] for s in stats])
            err = np.array([[s["mean"] - s["low"] for s in stats], [s["high"] - s["mean"] for s in stats]])
            ax.bar(np.arange(len(names)), means, yerr=err, capsize=2, color=[colors[a] for a in names])
            ax.set_xticks(np.arange(len(names)), names, rotation=60, ha="right", fontsize=6)
            ax.tick_params(axis="y", labelsize=7)
            ax.set_title(f"{env_id.split('/')[-1]}: {metric}", fontsize=7)
    return _save_figure(fig, path)
