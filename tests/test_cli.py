"""The ``usan-gym`` command line: run, train (in this process and as a fresh process), bench."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import pytest

from usan_gym.cli import main
from usan_gym.training.sb3 import TrainConfig

#: A PPO run of a few hundred steps: one in-process env, short episodes, a 31-beam laser.
TINY_PPO = """default:
  n_timesteps: 256
  n_envs: 1
  n_steps: 64
  batch_size: 32
  n_epochs: 1
  eval_freq: 0
  checkpoint_freq: 0
  final_eval_episodes: 1
  policy_kwargs: {features_extractor_kwargs: {features_dim: 16, row_dim: 8}}
  scenario_overrides: {task: {max_episode_steps: 40}, sensors: {laser: {beams: 31}}}
"""


def usan_gym_command() -> list[str]:
    """The installed console script (as a user runs it), else the same entry point through this Python."""
    script = Path(sys.executable).with_name("usan-gym")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from usan_gym.cli import main; sys.exit(main())"]


def test_run_writes_metrics_and_animation(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["run", "--env", "usan/Hallway-v0", "--agent", "random", "--episodes", "1", "--out", str(out)]) == 0
    data = json.loads((out / "metrics.json").read_text())
    (episode,) = data["episodes"]
    assert episode["env"] == "usan/Hallway-v0" and episode["agent"] == "random" and episode["seed"] == 0
    assert episode["metrics"][episode["outcome"]] == 1.0  # the outcome is the one the metrics count
    assert episode["metrics"]["path_length"] >= 0.0 and "spl" in episode["metrics"]
    gif = out / "usan_Hallway-v0_random_seed0.gif"
    frames = iio.imread(gif, index=None)
    assert frames.ndim == 4 and frames.shape[-1] == 3
    assert frames.shape[0] >= 2
    assert "wrote" in capsys.readouterr().out


@pytest.mark.slow
def test_reward_audit_writes_its_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "audit"
    assert main(["reward-audit", "--envs", "usan/Hallway-v0", "--episodes", "1", "--workers", "1",
                 "--seed", "3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| Hallway-v0 |" in printed
    audit = json.loads((out / "reward_audit.json").read_text())
    assert audit["config"] == {"envs": ["usan/Hallway-v0"], "episodes": 1, "seed": 3}
    # The verdict printed is the JSON's (the order itself is the audit's finding, README "RL baselines").
    assert ("holds in every env" in printed) == audit["order_ok"]
    assert ("FAILS" in printed) == (not audit["order_ok"])
    assert (out / "reward_audit.md").read_text().startswith("| env | stand_still")


def test_run_rejects_unknown_agent_and_env(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--env", "usan/Hallway-v0", "--agent", "nobody", "--no-video", "--out", "/tmp/x"]) == 2
    assert "unknown agent" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="unknown env"):
        main(["run", "--env", "usan/Nowhere-v0", "--out", "/tmp/x"])


def test_env_groups_expand_dedupe_and_name_the_unknown() -> None:
    import gymnasium as gym

    import usan_gym
    from usan_gym.cli.common import context_env_ids, env_ids

    claims = list(usan_gym.CLAIM_ENV_IDS)
    assert claims and not set(claims) & set(usan_gym.ENV_IDS)  # "all" keeps meaning the paper's envs
    assert all(env_id in gym.registry for env_id in claims)
    assert env_ids("claims") == claims
    assert env_ids("usan/Hallway-v0,claims," + claims[0]) == ["usan/Hallway-v0", *claims]  # order kept, no twins
    assert context_env_ids("study") == list(usan_gym.SCENARIOS) + claims
    assert "usan/MixedContext-v0" not in context_env_ids("all")  # the training env only by name
    with pytest.raises(SystemExit, match=r"unknown env id\(s\) \['claimz'\].*groups"):
        env_ids("claimz")


def test_bench_env_json_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "env", "--json", "--seconds", "0.2"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("steps_per_s_full", "steps_per_s_no_image", "bare_sensor_per_s", "full_over_bare", "reset_ms_full",
                "reset_ms_no_image"):
        assert result[key] > 0
    assert result["full_over_bare"] > 1.0  # a full step costs more than its bare render + laser cast
    assert result["steps_per_s_no_image"] > result["steps_per_s_full"]
    assert 0.0 < result["reset_ms_no_image"] < result["reset_ms_full"]  # no PyBullet bodies without the camera


def test_bench_evaluate_times_one_and_two_workers_and_refuses_an_unknown_agent() -> None:
    from usan_gym.experiments.bench import bench_evaluate

    result = bench_evaluate(episodes=2, agent="random")
    assert result["agent"] == "random" and result["wall_s_1_worker"] > 0 and result["wall_s_2_workers"] > 0
    with pytest.raises(ValueError, match="nobody"):
        bench_evaluate(agent="nobody")


def test_bench_context_times_the_cnn_and_the_shipped_cnn_with_its_filter() -> None:
    from usan_gym.experiments.bench import bench_context

    result = bench_context(repeats=3)
    assert {"cnn_ms_64", "cnn_ms_256", "cnn_filter_ms_shipped", "pinned_core"} <= set(result)
    assert result["cnn_ms_256"] > result["cnn_ms_64"] > 0  # 16 times the pixels
    assert result["cnn_filter_ms_shipped"] > 0


def test_bench_planner_keys() -> None:
    from usan_gym.experiments.bench import bench_planner

    result = bench_planner(repeats=3)
    assert result["planner_samples"] == 400 and len(result["planner_objectives"]) == 8
    assert result["planner_ms_median"] > 0 and result["agent_step_over_env_step"] > 0
    # No order between the two medians: the agent's step plans with its context's objectives only (fewer than
    # the bare decision's eight) and perceives, and 3 repeats on a loaded machine decided it either way.
    assert result["agent_step_ms_median"] > 0


def test_train_in_process_records_the_arguments_it_was_given(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "ppo.yaml"
    config.write_text(TINY_PPO.replace("256", "64").replace("final_eval_episodes: 1", "final_eval_episodes: 0"))
    out = tmp_path / "cli"
    argv = ["train", "--algo", "ppo", "--env", "usan/Hallway-v0", "--config", str(config), "--out", str(out),
            "--no-image", "--vec-env", "dummy", "--no-progress", "--seed", "3"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out / 'ppo_hallway.json'}" in printed and "final evaluation" not in printed
    record = json.loads((out / "ppo_hallway.json").read_text())
    assert record["training"]["seed"] == 3 and "evaluation" not in record
    # main() keeps the arguments it parsed (this process's argv is pytest's): the record holds them as typed.
    assert record["training"]["command"] == shlex.join(["usan-gym", *argv])
    # A Python caller of the library without the CLI gets the line that reruns its config.
    line = TrainConfig("ppo", "usan/Hallway-v0", seed=3, config=str(config), out=str(out), no_image=True,
                       vec_env="dummy", progress_bar=False).command_line(64, 1)
    assert line.startswith("usan-gym train --algo ppo --env usan/Hallway-v0") and "--seed 3" in line


def test_train_as_a_fresh_process_with_the_progress_bar(tmp_path: Path) -> None:
    config = tmp_path / "tiny ppo.yaml"  # a space: the recorded command must quote it
    config.write_text(TINY_PPO)
    out = tmp_path / "run"
    argv = ["train", "--algo", "ppo", "--env", "usan/Hallway-v0", "--timesteps", "256", "--n-envs", "1",
            "--vec-env", "dummy", "--no-image", "--config", str(config), "--out", str(out), "--name", "tiny",
            "--final-eval-episodes", "1", "--torch-threads", "1"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run([*usan_gym_command(), *argv], capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "256/256" in done.stdout  # SB3's progress bar (tqdm + rich) drew its last state
    assert "final evaluation, 1 episodes" in done.stdout
    written = {line.removeprefix("wrote ") for line in done.stdout.splitlines() if line.startswith("wrote ")}
    assert written == {str(out / f"tiny.{ext}") for ext in ("json", "pt", "png", "md")}
    record = json.loads((out / "tiny.json").read_text())
    command = "usan-gym " + shlex.join(argv)  # the real command line, every option as typed
    assert record["training"]["command"] == command and shlex.split(command)[1:] == argv
    assert record["training"]["timesteps"] == 256 and record["training"]["vec_env"] == "DummyVecEnv"
    assert record["evaluation"]["episodes"] == 1 and "image" not in record["observe"]  # --no-image
    assert f"- command: `{command}`" in (out / "tiny.md").read_text()


def test_set_builds_nested_scenario_overrides() -> None:
    from usan_gym.cli.common import scenario_overrides

    got = scenario_overrides(["people.visit_time=[5, 20]", "people.sway_std=0", "layout.walkers=3"])
    assert got == {"people": {"visit_time": [5, 20], "sway_std": 0}, "layout": {"walkers": 3}}
    assert scenario_overrides([]) == {} and scenario_overrides(None) == {}
    for bad, words in (("people.visit_time", "KEY=VALUE"), ("people..x=1", "KEY=VALUE"), ("=3", "KEY=VALUE"),
                       ("people.visit_time=[5, 20", "not YAML")):
        with pytest.raises(ValueError, match=words):
            scenario_overrides([bad])
    with pytest.raises(ValueError, match="set to a value by another"):
        scenario_overrides(["people=1", "people.sway_std=0"])
    with pytest.raises(ValueError, match="fields inside it"):
        scenario_overrides(["people.sway_std=0", "people={}"])
    with pytest.raises(ValueError, match="set twice"):
        scenario_overrides(["people.sway_std=0", "people.sway_std=0.1"])


def test_set_reaches_evaluate_and_run_and_bad_values_are_named(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    args = ["--envs", "usan/ArtGallery-v0", "--agents", "random", "--episodes", "1", "--workers", "1",
            "--set", "people.visit_time=[0.5, 1]", "--json", "--out", ""]
    assert main(["evaluate", *args]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["config"]["scenario_overrides"] == {"people": {"visit_time": [0.5, 1]}}
    bad = ["--set", "people.visit_time=[3, 1]", "--no-video", "--out", str(tmp_path)]
    assert main(["run", "--env", "usan/ArtGallery-v0", *bad]) == 2
    assert "'people.visit_time'" in capsys.readouterr().err and not any(tmp_path.iterdir())
    assert main(["run", "--env", "usan/ArtGallery-v0", "--set", "people.visit_time", "--no-video"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    good = ["--set", "people.visit_time=[0.5, 1]", "--agent", "random", "--no-video", "--out", str(tmp_path)]
    assert main(["run", "--env", "usan/ArtGallery-v0", *good]) == 0
    run = json.loads((tmp_path / "metrics.json").read_text())
    assert run["scenario_overrides"] == {"people": {"visit_time": [0.5, 1]}}
    from usan_gym.experiments.jobs import _CACHE, overrides_key

    assert ("usan/ArtGallery-v0", "random", overrides_key(run["scenario_overrides"])) in _CACHE  # evaluate's episode
