"""Tests for the figures: trajectory small multiples, result bars, learning curves, timelines, the plot CLI."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from usan_gym.cli import main
from usan_gym.envs.layout import Box, Layout, PersonSpec
from usan_gym.envs.render import TopDownRenderer
from usan_gym.envs.state import WorldState
from usan_gym.experiments import plots
from usan_gym.experiments.plots import (
    learning_curve_figure,
    plot_learning_curves,
    plot_outcome_bars,
    plot_timelines,
    plot_trajectories,
    plot_violation_bars,
    pyplot,
    shipped_learning_curves,
    trajectory_figure,
)
from usan_gym.experiments.report import build_report
from usan_gym.experiments.runner import EpisodeRecord

ENV = "usan/JoinGroup-v0"


def scene_picture() -> Any:
    """A 6 x 4 m room with one person: a TopDownPicture as the runner keeps it."""
    walls = [Box("wall", (3.0, 0.1, 1.0), (6.0, 0.2, 2.0)), Box("wall", (3.0, 3.9, 1.0), (6.0, 0.2, 2.0))]
    layout = Layout(bounds=(0.0, 0.0, 6.0, 4.0), boxes=walls,
                    regions=[], people=[PersonSpec("static", np.array([4.0, 2.0]), 0.0)],
                    robot_start=np.array([0.5, 1.0, 0.0]), waypoints=np.array([[5.5, 3.0]]))
    state = WorldState(0.0, np.array([0.5, 1.0, 0.0]), np.zeros(2), np.array([[4.0, 2.0]]), np.zeros((1, 2)),
                       np.zeros(1), np.ones(1, dtype=bool))
    return TopDownRenderer(layout, 0.26, 0.25).picture(state, robot=False)


def records(seeds: range, agents: tuple[str, ...] = ("usan", "dwa", "ppo")) -> list[EpisodeRecord]:
    view = scene_picture()
    outcomes = ("success", "collision_human", "timeout")
    out = []
    for seed in seeds:
        for k, agent in enumerate(agents):
            path = np.stack([np.linspace(0.5, 5.0, 20), 1.0 + 0.3 * k + 0.05 * seed + np.zeros(20)], axis=1)
            out.append(EpisodeRecord(ENV, agent, seed, 20, 1.0, outcomes[k % 3], {}, path=path,
                                     final_view=view if k == 0 else None))
    return out


def test_trajectory_figure_overlays_every_agent_per_seed() -> None:
    recs = records(range(4))
    fig = trajectory_figure(recs)
    try:
        used = [ax for ax in fig.axes if ax.get_images()]
        assert len(used) == len(fig.axes) == 4
        columns = {round(ax.get_position().x0, 3) for ax in used}
        rows = {round(ax.get_position().y0, 3) for ax in used}
        assert len(columns) == len(rows) == 2  # 4 seeds of a 7 x 5 m scene: a 2 x 2 grid, not a stack
        extent = recs[0].final_view.extent
        for ax, seed in zip(used, range(4), strict=True):
            assert tuple(ax.get_images()[0].get_extent()) == pytest.approx(extent)  # the scene in metres
            assert ax.get_xlim() == pytest.approx(extent[:2]) and ax.get_xlabel() == "x [m]"
            paths = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 20]
            assert len(paths) == 3
            for line, r in zip(paths, [r for r in recs if r.seed == seed], strict=True):
                np.testing.assert_allclose(np.c_[line.get_xdata(), line.get_ydata()], r.path)
            labels = [t.get_text() for t in ax.get_legend().get_texts()]
            assert labels == ["usan: success", "dwa: collision_human", "ppo: timeout"]
    finally:
        pyplot().close(fig)


def test_plot_trajectories_writes_one_small_png_per_env_with_a_view(tmp_path: Path) -> None:
    recs = records(range(3)) + [EpisodeRecord("usan/Hallway-v0", "usan", 0, 1, 0.0, "success", {},
                                              path=np.zeros((2, 2)))]
    (path,) = plot_trajectories(recs, tmp_path)
    assert path.name == "trajectories_JoinGroup-v0.png"
    width, height = Image.open(path).size
    assert width > height and path.stat().st_size < 300_000  # one row of three panels


def small_report() -> dict[str, Any]:
    recs = []
    for seed in range(10):
        recs.append(EpisodeRecord(ENV, "usan", seed, 10, 0.0, "success", {"personal_space_time": 1.0 + 0.1 * seed}))
        recs.append(EpisodeRecord(ENV, "dwa", seed, 10, 0.0, "collision_human" if seed < 4 else "timeout",
                                  {"personal_space_time": 3.0, "o_space_intrusion_time": 2.0}))
    return build_report(recs, {"reference": "usan", "seed": 0, "episodes": 10, "agents": ["usan", "dwa"]})


@pytest.fixture
def figures(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[Any]]:
    """Figures handed to ``_save_figure``, still open for inspection (then saved as usual)."""
    kept: list[Any] = []

    def keep(fig: Any, path: Path) -> Path:
        kept.append(fig)
        fig.savefig(path)
        return path

    monkeypatch.setattr(plots, "_save_figure", keep)
    yield kept
    for fig in kept:
        pyplot().close(fig)


def test_outcome_bars_stack_the_rates_with_the_success_interval(tmp_path: Path, figures: list[Any]) -> None:
    report = small_report()
    assert plot_outcome_bars(report, tmp_path / "outcomes.png").stat().st_size > 5000
    ax = figures[0].axes[0]
    heights = [p.get_height() for p in ax.patches]
    assert heights == pytest.approx([1.0, 0.0, 0.0, 0.4, 0.0, 0.6])  # success, collision, timeout x (usan, dwa)
    (bars,) = [c for c in ax.containers if hasattr(c, "has_yerr") and c.has_yerr]
    segments = bars.lines[2][0].get_segments()
    rates = report["envs"][ENV]["agents"]
    for seg, agent in zip(segments, ["usan", "dwa"], strict=True):
        assert seg[:, 1] == pytest.approx([rates[agent]["rates"]["success"]["low"],
                                           rates[agent]["rates"]["success"]["high"]])


def test_violation_bars_show_each_metric_where_it_applies(tmp_path: Path, figures: list[Any]) -> None:
    report = small_report()
    plot_violation_bars(report, ("personal_space_time", "o_space_intrusion_time", "queue_cut"), tmp_path / "v.png")
    axes = figures[0].axes
    assert len(axes) == 2  # queue_cut applies nowhere: no column
    personal = axes[0]
    assert personal.get_title() == "personal space [s]"
    assert [p.get_height() for p in personal.patches] == pytest.approx([1.45, 3.0])
    assert [p.get_height() for p in axes[1].patches] == pytest.approx([2.0])  # only dwa has O-space time


def test_learning_curves_of_the_shipped_policies(tmp_path: Path) -> None:
    records = shipped_learning_curves()
    assert set(records) == {"ppo_hallway", "ppo_mixed_context", "ppo_social_goal", "sac_hallway"}
    fig = learning_curve_figure(records)
    try:
        ret, success, collision = fig.axes
        assert [ln.get_label() for ln in ret.get_lines()] == [
            "PPO on Hallway-v0", "PPO on MixedContext-v0", "PPO on MixedContext-v0 (join tasks, social goal)",
            "SAC on Hallway-v0"]
        curve = records["ppo_hallway"]["learning_curve"]
        line = success.get_lines()[0]
        np.testing.assert_allclose(line.get_xdata(), np.asarray(curve["timesteps"]) / 1000.0)
        np.testing.assert_allclose(line.get_ydata(), curve["success_rate"])
        np.testing.assert_allclose(collision.get_lines()[3].get_ydata(),
                                   records["sac_hallway"]["learning_curve"]["collision_rate"])
    finally:
        pyplot().close(fig)
    path = plot_learning_curves(records, tmp_path / "sub" / "curves.png")
    assert path.exists() and path.stat().st_size < 300_000


def test_plot_cli_writes_the_learning_curves(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "lc.png"
    assert main(["plot", "learning-curves", "--out", str(out)]) == 0
    assert out.exists() and "ppo_mixed_context" in capsys.readouterr().out
    assert main(["plot", "frame", "--agent", "nobody", "--out", str(tmp_path / "f.png")]) == 2


def test_timeline_of_a_traced_episode(tmp_path: Path) -> None:
    trace = [{"t": 0.1 * k, "context": "hallway" if k < 5 else "queue", "objectives": ["goal", "queue"][: 1 + k // 5],
              "probs": [0.1, 0.7, 0.1, 0.1]} for k in range(10)]
    record = EpisodeRecord("usan/MultiContext-v0", "usan", 1000, 10, 0.0, "success", {}, trace=trace)
    (path,) = plot_timelines([record], tmp_path)
    assert path.name == "timeline_MultiContext-v0_usan_seed1000.png" and path.stat().st_size < 300_000
