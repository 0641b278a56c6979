from __future__ import annotations

import json
from pathlib import Path

import imageio.v3 as iio
import pytest

from usan_gym.cli import main


def test_run_writes_metrics_and_animation(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["run", "--env", "usan/Hallway-v0", "--agent", "random", "--episodes", "1", "--out", str(out)]) == 0
    data = json.loads((out / "metrics.json").read_text())
    (episode,) = data["episodes"]
    assert episode["env"] == "usan/Hallway-v0" and episode["outcome"] in {
        "success", "collision_human", "collision_obstacle", "timeout"}
    assert episode["metrics"]["path_length"] >= 0.0 and "spl" in episode["metrics"]
    gif = out / "usan_Hallway-v0_random_seed0.gif"
    frames = iio.imread(gif, index=None)
    assert frames.ndim == 4 and frames.shape[-1] == 3
    assert frames.shape[0] >= 2
    assert "wrote" in capsys.readouterr().out


def test_run_rejects_unknown_agent_and_env(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--env", "usan/Hallway-v0", "--agent", "nobody", "--no-video", "--out", "/tmp/x"]) == 2
    assert "unknown agent" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="unknown env"):
        main(["run", "--env", "usan/Nowhere-v0", "--out", "/tmp/x"])


def test_bench_env_json_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "env", "--json", "--seconds", "0.2"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("steps_per_s_full", "steps_per_s_no_image", "bare_sensor_per_s", "full_over_bare"):
        assert result[key] > 0
    assert result["full_over_bare"] == pytest.approx(result["bare_sensor_per_s"] / result["steps_per_s_full"])
    assert result["steps_per_s_no_image"] > result["steps_per_s_full"]


def test_bench_planner_keys() -> None:
    from usan_gym.experiments.bench import bench_planner

    result = bench_planner(repeats=3)
    assert result["planner_samples"] == 400 and len(result["planner_objectives"]) == 8
    assert result["planner_ms_median"] > 0 and result["agent_step_over_env_step"] > 0
    ratio = result["agent_step_ms_median"] / result["env_step_ms_median"]
    assert result["agent_step_over_env_step"] == pytest.approx(ratio)
