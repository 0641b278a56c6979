"""Figures of the applications: confusion matrices, trajectories, objective timelines, result bars, learning curves.

matplotlib is imported inside each function: it costs about half a second and plain env users never
need it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from PIL import Image

from usan_gym.envs.render import TopDownPicture
from usan_gym.experiments.runner import EpisodeRecord, make_agent, run_episode
from usan_gym.types import VISUAL_CONTEXTS, Context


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
    """Lay out, write (PNG, 110 dpi, trimmed to what is drawn) and close a matplotlib figure."""
    plt = pyplot()

    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight", pad_inches=0.08)
    plt.close(fig)
    return path


#: Most seeds a trajectory figure shows (one panel each).
MAX_TRAJECTORY_PANELS: int = 6
#: Marker of a path's end per outcome (success, collisions, timeout).
OUTCOME_MARKERS: dict[str, str] = {"success": "o", "collision_human": "X", "collision_obstacle": "X", "timeout": "s"}


def _grid(panels: int, aspect: float) -> tuple[int, int]:
    """Balanced (rows, columns) of small multiples of pictures ``aspect`` = width / height (wide ones fewer a row)."""
    most = 3 if aspect < 1.6 else 2 if aspect < 3.0 else 1
    rows = -(-panels // most)
    return rows, -(-panels // rows)


def _union_extent(views: Sequence[TopDownPicture]) -> tuple[float, float, float, float]:
    """The smallest (x_left, x_right, y_bottom, y_top) [m] holding every picture's extent."""
    e = np.array([v.extent for v in views])
    return float(e[:, 0].min()), float(e[:, 1].max()), float(e[:, 2].min()), float(e[:, 3].max())


def _trajectory_panel(ax: Any, records: Sequence[EpisodeRecord], colors: dict[str, Any],
                      extent: tuple[float, float, float, float] | None) -> None:
    """One seed: the scene picture in metres, every agent's path, its end marked by outcome, a legend."""
    view = next((r.final_view for r in records if r.final_view is not None), None)
    if view is not None:
        ax.imshow(view.image, extent=view.extent, interpolation="antialiased")
    for r in records:
        if r.path is None or len(r.path) == 0:
            continue
        xy = np.asarray(r.path, dtype=np.float64)
        marker = OUTCOME_MARKERS.get(r.outcome, "o")
        ax.plot(xy[:, 0], xy[:, 1], color=colors[r.agent], lw=1.5, alpha=0.95, marker=marker, markevery=[len(xy) - 1],
                ms=6, mec="black", mew=0.6, label=f"{r.agent}: {r.outcome}")
    if records and records[0].path is not None and len(records[0].path):
        start = np.asarray(records[0].path)[0]
        ax.plot(start[0], start[1], marker="^", ms=7, color="white", mec="black", ls="none")
    if extent is not None:
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_title(f"seed {records[0].seed}", fontsize=9)
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False,
              handlelength=2.0, columnspacing=0.8, labelspacing=0.25)


def trajectory_figure(records: Sequence[EpisodeRecord]) -> Any:
    """The figure of one env: per seed (at most :data:`MAX_TRAJECTORY_PANELS`) a panel of every agent's path.

    Each panel shows the scene (walls, people and their zones at the end of the first episode that
    kept its view; ``EpisodeRecord.final_view``) in metres, on axes shared by every panel, each
    agent's path in its colour ending in a marker of its outcome (o success, X collision, square
    timeout), the start as a white triangle, and a legend with each agent's outcome. Panels form a
    balanced grid (wide scenes fewer a row).

    Returns:
        The matplotlib figure (the caller saves and closes it).
    """
    plt = pyplot()

    env_id = records[0].env_id
    agents = list(dict.fromkeys(r.agent for r in records))
    seeds = list(dict.fromkeys(r.seed for r in records))[:MAX_TRAJECTORY_PANELS]
    colors = _agent_colors(agents)
    views = [r.final_view for r in records if r.final_view is not None and r.seed in seeds]
    extent = _union_extent(views) if views else None
    aspect = 1.0 if extent is None else (extent[1] - extent[0]) / (extent[3] - extent[2])
    rows, cols = _grid(len(seeds), aspect)
    panel_w = 3.4 if aspect < 1.6 else 6.0 if aspect < 3.0 else 10.0
    legend_h = 0.14 * ((len(agents) + 1) // 2) + 0.15
    fig, axes = plt.subplots(rows, cols, squeeze=False,
                             figsize=(panel_w * cols + 0.3, rows * ((panel_w - 0.6) / aspect + 0.2 + legend_h) + 0.4))
    for ax, seed in zip(axes.flat, seeds, strict=False):
        _trajectory_panel(ax, [r for r in records if r.seed == seed], colors, extent)
    for ax in axes.flat[len(seeds):]:
        ax.axis("off")
    first = next((r.agent for r in records if r.final_view is not None), agents[0])
    fig.suptitle(f"{env_id}: every agent's path (people and zones at the end of {first}'s episode)", fontsize=10)
    return fig


def plot_trajectories(records: Sequence[EpisodeRecord], out: Path) -> list[Path]:
    """Per env, ``trajectories_<Env>.png``: :func:`trajectory_figure` of its records."""
    paths = []
    for env_id in dict.fromkeys(r.env_id for r in records):
        in_env = [r for r in records if r.env_id == env_id]
        if not any(r.final_view is not None for r in in_env):
            continue
        paths.append(_save_figure(trajectory_figure(in_env), out / f"trajectories_{env_id.split('/')[1]}.png"))
    return paths


def _context_panel(ax: Any, t: np.ndarray, trace: Sequence[dict[str, Any]]) -> None:
    """True context (solid), the agent's visual context (dashed) and its sensed group (dots) on one axis."""
    order = [c.value for c in Context]
    seen = {row.get(key) for row in trace for key in ("context", "visual", "group")}
    contexts = [c for c in order if c in seen]
    ax.step(t, [contexts.index(row["context"]) for row in trace], where="post", color="black", lw=1.6, label="true")
    if any(row.get("visual") in contexts for row in trace):
        visual = [contexts.index(row["visual"]) if row.get("visual") in contexts else np.nan for row in trace]
        ax.step(t, np.asarray(visual, dtype=float) + 0.12, where="post", color="tab:orange", lw=1.2, ls="--",
                label="perceived (visual)")
    group = np.array([contexts.index(row["group"]) if row.get("group") in contexts else np.nan for row in trace])
    if np.isfinite(group).any():
        ax.plot(t, group - 0.12, ".", ms=2.5, color="tab:purple", label="perceived group")
    ax.set_yticks(range(len(contexts)), contexts, fontsize=8)
    ax.set_ylim(-0.6, len(contexts) - 0.4)
    ax.set_ylabel("context", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", ncol=3)


def plot_timelines(records: Sequence[EpisodeRecord], out: Path) -> list[Path]:
    """The paper's Fig. 7, measured, for each traced episode.

    Active objectives over time; the true context with the agent's perceived visual context and
    group under them; the visual classifier's probabilities.
    """
    plt = pyplot()

    paths = []
    for r in records:
        if not r.trace:
            continue
        t = np.array([row["t"] for row in r.trace])
        names = list(dict.fromkeys(n for row in r.trace for n in row.get("objectives", [])))
        has_probs = any("probs" in row for row in r.trace)
        fig, axes = plt.subplots(3 if has_probs else 2, 1, figsize=(10, 6.5), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 1.6, 1.8] if has_probs else [3, 1.6]})
        colors = plt.get_cmap("tab10")
        for i, name in enumerate(names):
            on = np.array([name in row.get("objectives", []) for row in r.trace])
            axes[0].fill_between(t, i - 0.4, i + 0.4, where=on, step="post", alpha=0.85, color=colors(i % 10))
        axes[0].set_yticks(range(len(names)), names, fontsize=8)
        axes[0].set_title(f"{r.env_id} {r.agent} seed {r.seed}: active objectives", fontsize=10)
        _context_panel(axes[1], t, r.trace)
        if has_probs:
            probs = np.array([row.get("probs", [np.nan] * 4) for row in r.trace], dtype=float)
            for k, c in enumerate(VISUAL_CONTEXTS):
                axes[2].plot(t, probs[:, k], label=c.value, lw=1.2)
            axes[2].set_ylabel("p(context)", fontsize=8)
            axes[2].set_ylim(-0.03, 1.03)
            axes[2].legend(fontsize=7, loc="upper right", ncol=2)
        for ax in axes:
            ax.tick_params(labelsize=7)
        axes[-1].set_xlabel("time [s]", fontsize=8)
        paths.append(_save_figure(fig, out / f"timeline_{r.env_id.split('/')[1]}_{r.agent}_seed{r.seed}.png"))
    return paths


def _agent_colors(agents: Sequence[str]) -> dict[str, Any]:
    """One colour per agent, the same in every panel (tab10 order)."""
    plt = pyplot()

    cmap = plt.get_cmap("tab10")
    return {a: cmap(i % 10) for i, a in enumerate(agents)}


def _all_agents(report: dict[str, Any]) -> list[str]:
    return list(dict.fromkeys(a for entry in report["envs"].values() for a in entry["agents"]))


#: Axis labels (with units) of the metrics the result plots show.
METRIC_LABELS: dict[str, str] = {
    "intimate_space_time": "intimate space [s]",
    "personal_space_time": "personal space [s]",
    "activity_zone_time": "activity zone [s]",
    "o_space_intrusion_time": "O-space [s]",
    "queue_cut": "queue cuts",
    "time_to_goal": "time to goal [s]",
    "path_length": "path [m]",
    "min_person_distance": "min distance [m]",
}

#: Outcome colours of the stacked bars.
OUTCOME_COLORS: dict[str, str] = {"success": "#4c9a2a", "collision": "#c0392b", "timeout": "#b0b0b0"}


def plot_outcome_bars(report: dict[str, Any], path: Path) -> Path:
    """Per env, stacked bars of success / collision / timeout rates per agent (the study's report.json).

    The success segment carries its 95 % Wilson interval; one legend for the figure.
    """
    plt = pyplot()

    envs = list(report["envs"])
    agents = _all_agents(report)
    cols = min(4, len(envs))
    rows = int(np.ceil(len(envs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(0.42 * len(agents) * cols + 1.2, 2.5 * rows + 0.6),
                             squeeze=False, sharey=True)
    for ax, env_id in zip(axes.flat, envs, strict=False):
        entry = report["envs"][env_id]["agents"]
        names = [a for a in agents if a in entry]
        x = np.arange(len(names))
        bottom = np.zeros(len(names))
        for outcome, color in OUTCOME_COLORS.items():
            heights = np.array([entry[a]["rates"][outcome]["mean"] for a in names])
            ax.bar(x, heights, bottom=bottom, color=color, width=0.75, label=outcome, edgecolor="white", lw=0.5)
            bottom += heights
        success = [entry[a]["rates"]["success"] for a in names]
        err = np.array([[r["mean"] - r["low"] for r in success], [r["high"] - r["mean"] for r in success]])
        ax.errorbar(x, [r["mean"] for r in success], yerr=np.clip(err, 0, None), fmt="none", ecolor="black",
                    elinewidth=0.8, capsize=2)
        ax.set_xticks(x, names, rotation=55, ha="right", fontsize=7)
        ax.set_title(env_id.split("/")[-1], fontsize=9)
        ax.set_ylim(0, 1)
        ax.grid(axis="y", alpha=0.3)
        ax.tick_params(axis="y", labelsize=7)
    for ax in axes.flat[len(envs):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("share of episodes", fontsize=8)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(" ", fontsize=4)  # room for the legend
    return _save_figure(fig, path)


def plot_violation_bars(report: dict[str, Any], metrics: Sequence[str], path: Path) -> Path:
    """Per env (rows) and violation metric (columns, where it applies): bars per agent with 95 % intervals.

    Rows where no shown metric applies are left out; one colour legend of the agents for the figure.
    """
    plt = pyplot()

    agents = _all_agents(report)
    colors = _agent_colors(agents)
    applies = {env_id: {m for r in e["agents"].values() for m in r["metrics"]} for env_id, e in report["envs"].items()}
    shown = [m for m in metrics if any(m in names for names in applies.values())]
    envs = [e for e in report["envs"] if any(m in applies[e] for m in shown)] or list(report["envs"])[:1]
    ncols = max(1, len(shown))
    fig, axes = plt.subplots(len(envs), ncols, figsize=(2.3 * ncols + 0.6, 1.9 * len(envs) + 0.7), squeeze=False)
    for i, env_id in enumerate(envs):
        entry = report["envs"][env_id]["agents"]
        for j, metric in enumerate(shown):
            _violation_panel(axes[i, j], entry, agents, metric, colors)
            if i == 0:
                axes[i, j].set_title(METRIC_LABELS.get(metric, metric), fontsize=8)
        axes[i, 0].set_ylabel(env_id.split("/")[-1], fontsize=8)
    handles = [plt.Rectangle((0, 0), 1, 1, color=colors[a]) for a in agents]
    fig.legend(handles, agents, loc="upper center", ncol=min(len(agents), 7), fontsize=7, frameon=False)
    fig.suptitle(" ", fontsize=10)  # room for the legend
    return _save_figure(fig, path)


def _violation_panel(ax: Any, entry: dict[str, Any], agents: Sequence[str], metric: str,
                     colors: dict[str, Any]) -> None:
    """Bars of one metric, one per agent it applies to, with the 95 % bootstrap interval."""
    names = [a for a in agents if a in entry and metric in entry[a]["metrics"]]
    if not names:
        ax.axis("off")
        return
    stats = [entry[a]["metrics"][metric] for a in names]
    means = np.array([s["mean"] for s in stats])
    err = np.clip(np.array([[s["mean"] - s["low"] for s in stats], [s["high"] - s["mean"] for s in stats]]), 0, None)
    x = np.array([agents.index(a) for a in names])
    ax.bar(x, means, yerr=err, capsize=2, color=[colors[a] for a in names], width=0.75,
           error_kw={"elinewidth": 0.8})
    ax.set_xticks([])
    ax.set_xlim(-0.6, len(agents) - 0.4)
    ax.set_ylim(bottom=0)
    ax.grid(axis="y", alpha=0.3)
    ax.tick_params(axis="y", labelsize=7)


# ---------------------------------------------------------------------------------------- learning curves


#: Package holding the shipped policies and their JSON records (package data; importing it loads no torch).
MODELS_PACKAGE = "usan_gym.agents.models"


def shipped_learning_curves() -> dict[str, dict[str, Any]]:
    """The records of the shipped RL policies (``agents/models/<algo>_<env>.json`` with a learning curve) by stem."""
    out = {}
    for path in sorted(Path(str(resources.files(MODELS_PACKAGE))).glob("*.json")):
        record = json.loads(path.read_text())
        if isinstance(record, dict) and "learning_curve" in record and "algo" in record:
            out[path.stem] = record
    return out


def learning_curve_figure(records: dict[str, dict[str, Any]]) -> Any:
    """Learning curves of several policies on one figure: return, success and collision rate against env steps.

    Args:
        records: Name -> policy record with ``learning_curve`` (``timesteps``, ``episode_return``,
            ``success_rate``, ``collision_rate``: means over consecutive windows of training
            episodes), ``algo`` and ``env_id`` (:func:`shipped_learning_curves`).

    Returns:
        The matplotlib figure (the caller saves and closes it).
    """
    plt = pyplot()

    panels = (("episode_return", "mean episode return"), ("success_rate", "success rate"),
              ("collision_rate", "collision rate"))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    colors = _agent_colors(list(records))
    for name, record in records.items():
        curve = record["learning_curve"]
        steps = np.asarray(curve["timesteps"], dtype=np.float64) / 1000.0
        label = f"{record['algo'].upper()} on {record['env_id'].split('/')[-1]}"
        if record.get("training", {}).get("hyperparameters", {}).get("social_goal"):
            label += " (join tasks, social goal)"
        for ax, (key, _) in zip(axes, panels, strict=True):
            ax.plot(steps, curve[key], color=colors[name], lw=1.5, marker=".", ms=3, label=label)
    for ax, (key, title) in zip(axes, panels, strict=True):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("env steps [thousands]", fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
        if key != "episode_return":
            ax.set_ylim(-0.03, 1.03)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Shipped RL policies: training episodes averaged in consecutive windows", fontsize=10)
    return fig


def plot_learning_curves(records: dict[str, dict[str, Any]], path: Path) -> Path:
    """Write :func:`learning_curve_figure` of ``records`` as a PNG (folders made)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    return _save_figure(learning_curve_figure(records), out)


# ---------------------------------------------------------------------------------------- stills


def save_episode_still(env_id: str, agent: str, seed: int, step: int, path: Path) -> tuple[Path, EpisodeRecord]:
    """Run one episode with its animation and write the frame of ``step`` as a PNG.

    Args:
        env_id: The env.
        agent: Agent name (``usan_gym.experiments.runner.AGENT_FACTORIES``).
        seed: Episode seed.
        step: Control step whose frame is written (0 = after reset); past the end, the last frame.
        path: PNG to write (folders made).

    Returns:
        The path written and the episode's record (frames included).
    """
    env = gym.make(env_id)
    try:
        record = run_episode(env, make_agent(agent, env, seed), env_id, agent, seed, record_frames=True)
    finally:
        env.close()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(record.frames[min(max(step, 0), len(record.frames) - 1)]).save(out, optimize=True)
    return out, record
