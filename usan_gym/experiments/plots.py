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


def save_confusion_png(report: dict[str, Any], path: str | Path, title: str = "") -> Path:
    """Confusion matrix as row percentages (C_ij = % of class i predicted as j), like the paper's figure."""
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib.pyplot as plt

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
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_trajectories(records: Sequence[EpisodeRecord], out: Path) -> list[Path]:
    """Per env: the top-down view at the end of the first episode of each agent, side by side."""
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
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
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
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

            probs = np.array([row.get("probs", [np.nan] * 4) for row in r.trace], dtype=float)
            for k, c in enumerate(VISUAL_CONTEXTS):
                axes[2].plot(t, probs[:, k], label=c.value)
            axes[2].set_ylabel("p(context)")
            axes[2].legend(fontsize=7, loc="upper right")
        axes[-1].set_xlabel("time [s]")
        paths.append(_save_figure(fig, out / f"timeline_{r.env_id.split('/')[1]}_{r.agent}_seed{r.seed}.png"))
    return paths
