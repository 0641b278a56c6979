"""The training config (defaults, checks, the command it records) and the training-rate measurement."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from usan_gym.agents.sb3 import ALGOS
from usan_gym.cli.train import ALGO_CHOICES, VEC_ENV_CHOICES
from usan_gym.training.hyperparameters import load_hyperparameters
from usan_gym.training.sb3 import TrainConfig, plan_run, ppo_training_steps_per_s
from usan_gym.training.vec_env import VEC_ENVS, vec_env_name


def test_config_defaults_come_from_the_hyperparameters() -> None:
    run = plan_run(TrainConfig("ppo", "usan/Hallway-v0", no_image=True))
    assert (run.timesteps, run.n_envs) == (120_000, 2)  # the Hallway entry of configs/baselines/ppo.yaml
    assert run.name == "ppo_hallway" and run.out == Path("runs/train/ppo_hallway")
    assert run.observe == ["scan", "people", "people_mask", "goal", "velocity"] and run.scenario == {}
    assert run.hp.values == load_hyperparameters("ppo", "usan/Hallway-v0").values
    run = plan_run(TrainConfig("sac", "usan/JoinQueue-v0", timesteps=500, n_envs=1, name="mine", out="x",
                               scenario_overrides={"task": {"max_episode_steps": 5}}))
    assert (run.timesteps, run.n_envs, run.name, run.out, run.observe) == (500, 1, "mine", Path("x"), None)
    assert run.scenario == {"task": {"max_episode_steps": 5}}


def test_recorded_command_reruns_every_option() -> None:
    config = TrainConfig("ppo", "usan/Hallway-v0", seed=3, config="tiny.yaml", out="runs/a b", no_image=True,
                         name="mine", final_eval_episodes=0, vec_env="dummy", torch_threads=2, progress_bar=False)
    assert config.command_line(64, 1) == (
        "usan-gym train --algo ppo --env usan/Hallway-v0 --timesteps 64 --n-envs 1 --seed 3 --out 'runs/a b' "
        "--config tiny.yaml --name mine --final-eval-episodes 0 --no-image --vec-env dummy --torch-threads 2 "
        "--no-progress")
    plain = TrainConfig("sac", "usan/Hallway-v0").command_line(40_000, 2)
    assert plain == "usan-gym train --algo sac --env usan/Hallway-v0 --timesteps 40000 --n-envs 2 --seed 0 " \
                    "--out runs/train/sac_hallway"
    given = TrainConfig("sac", "usan/Hallway-v0", command="usan-gym train --algo sac")
    assert plan_run(given).command == "usan-gym train --algo sac"  # the CLI's own line wins


@pytest.mark.parametrize("kwargs, message", [
    ({"algo": "dqn"}, "unknown algo"),
    ({"env_id": "usan/Nowhere-v0"}, "unknown env id"),
    ({"vec_env": "ray"}, "unknown vec_env"),
    ({"timesteps": 0}, "timesteps must be at least 1"),
    ({"n_envs": 0}, "n_envs must be at least 1"),
    ({"torch_threads": 0}, "torch_threads must be at least 1"),
    ({"final_eval_episodes": -1}, "final_eval_episodes must be at least 0"),
])
def test_bad_configs_are_refused_before_any_env_starts(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrainConfig(**{"algo": "ppo", "env_id": "usan/Hallway-v0", **kwargs})


def test_cli_choices_match_the_library() -> None:
    assert ALGO_CHOICES == ALGOS and VEC_ENV_CHOICES == VEC_ENVS
    assert vec_env_name("subproc", 2) == "SubprocVecEnv" and vec_env_name("subproc", 1) == "DummyVecEnv"
    assert vec_env_name("dummy", 4) == "DummyVecEnv"


def test_training_rate_function_measures_env_steps() -> None:
    rate = ppo_training_steps_per_s(image=False, seconds=1.0, n_envs=1, vec_env="dummy")
    assert 1.0 < rate < 1e5


def test_the_training_package_loads_stable_baselines3_on_first_use() -> None:
    code = ("import sys; sys.modules['stable_baselines3'] = None; from usan_gym import training; "
            "print(sorted(training.__all__))\n"
            "try:\n    training.train\nexcept ImportError:\n    print('sb3 needed')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == [str(["TrainConfig", "TrainResult", "bench_train", "train"]), "sb3 needed"]
