"""SB3 hyperparameter files: strict pydantic validation, merging, what the training record stores."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

import usan_gym
from usan_gym.agents.sb3 import NO_IMAGE_KEYS
from usan_gym.config import ConfigError
from usan_gym.training.hyperparameters import algo_arguments, load_hyperparameters

SHIPPED = Path(usan_gym.__file__).resolve().parents[1] / "configs" / "baselines"


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_shipped_configs_validate_for_every_env(algo: str) -> None:
    data = yaml.safe_load((SHIPPED / f"{algo}.yaml").read_text())
    for env_id in usan_gym.ENV_IDS:
        hp = load_hyperparameters(algo, env_id)
        # What the record stores is the file's default entry with the env's own entry over it.
        own = data.get(env_id, {})
        expected = {**data["default"], **own}
        if "policy_kwargs" in own:  # policy_kwargs merge one level deep
            expected["policy_kwargs"] = {**data["default"]["policy_kwargs"], **own["policy_kwargs"]}
        assert hp.values == expected
        assert list(hp.values)[:3] == ["policy", "n_timesteps", "n_envs"]  # file order kept
        merged = {**data["default"], **data.get(env_id, {})}
        assert hp.settings.n_envs == merged["n_envs"] and hp.source == f"configs/baselines/{algo}.yaml"
    assert load_hyperparameters("ppo", "usan/Hallway-v0").settings.n_timesteps == 120_000  # the env's own entry
    assert load_hyperparameters("ppo", "usan/JoinGroup-v0").settings.n_timesteps == 200_000  # default only


def test_algorithm_arguments_and_our_keys_are_apart() -> None:
    hp = load_hyperparameters("ppo", "usan/MixedContext-v0")
    kwargs = dict(hp.algo_kwargs)
    learning_rate = kwargs.pop("learning_rate")
    assert kwargs == {"n_steps": 512, "batch_size": 256, "n_epochs": 10, "gamma": 0.99, "gae_lambda": 0.95,
                      "clip_range": 0.2, "ent_coef": 0.0, "vf_coef": 0.5, "max_grad_norm": 0.5}
    # MixedContext's rate is a linear schedule (the shipped run's second phase): 3e-4 at the start, 0 at the end
    assert hp.values["learning_rate"] == "lin_3e-4" and learning_rate(1.0) == pytest.approx(3e-4)
    assert learning_rate(0.0) == 0.0
    assert hp.settings.final_eval_episodes == 60 and hp.gamma == 0.99 and hp.settings.n_timesteps == 2_000_000
    assert "social_goal" not in hp.algo_kwargs and not hp.settings.social_goal
    assert hp.policy_kwargs["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}
    assert set(hp.algo_kwargs) <= set(algo_arguments("ppo"))
    assert "seed" not in algo_arguments("ppo") and "env" not in algo_arguments("sac")


def test_env_entry_merges_policy_kwargs_key_by_key(tmp_path: Path) -> None:
    path = tmp_path / "ppo.yaml"
    path.write_text("default:\n  n_timesteps: 1.0e+5\n  policy_kwargs: {net_arch: [8], activation_fn: relu}\n"
                    "usan/Hallway-v0:\n  policy_kwargs: {activation_fn: tanh}\n  learning_rate: 0.001\n")
    hp = load_hyperparameters("ppo", "usan/Hallway-v0", path)
    assert hp.values == {"n_timesteps": 100_000, "policy_kwargs": {"net_arch": [8], "activation_fn": "tanh"},
                         "learning_rate": 0.001}
    assert isinstance(hp.values["n_timesteps"], int)  # a whole float is a step count
    # Unset keys take the model's defaults.
    assert hp.settings.n_envs == 1 and hp.settings.normalize is False and hp.settings.final_eval_episodes == 30
    assert hp.gamma == 0.99 and load_hyperparameters("ppo", "usan/JoinQueue-v0", path).policy_kwargs == {
        "net_arch": [8], "activation_fn": "relu"}


@pytest.mark.parametrize("text, field", [
    ("default:\n  n_stepz: 64\n", "default.n_stepz"),
    ("usan/Hallway-v0:\n  policy_kwargs: {net_arch: [64], widths: 3}\n", "usan/Hallway-v0.policy_kwargs.widths"),
    ("default:\n  policy_kwargs: {features_extractor_kwargs: {features_dims: 8}}\n",
     "default.policy_kwargs.features_extractor_kwargs.features_dims"),
    ("default:\n  policy_kwargs: {features_extractor_kwargs: {row_dim: 0}}\n",
     "default.policy_kwargs.features_extractor_kwargs.row_dim"),
    ("default:\n  n_timesteps: 10.5\n", "default.n_timesteps"),
    ("default:\n  n_envs: 0\n", "default.n_envs"),
    ("default:\n  eval_freq: -1\n", "default.eval_freq"),
    ("default:\n  policy_kwargs: {activation_fn: sigmoid}\n", "default.policy_kwargs.activation_fn"),
    ("default:\n  policy_kwargs: {net_arch: wide}\n", "default.policy_kwargs.net_arch"),
    ("default:\n  policy_kwargs: {ortho_init: 1}\n", "default.policy_kwargs.ortho_init"),
    ("default:\n  learning_rate: lin_fast\n", "default.learning_rate"),
    ("default:\n  learning_rate: lin_-0.001\n", "default.learning_rate"),
    ("default:\n  clip_range: exp_0.2\n", "default.clip_range"),
    ("default:\n  gamma: lin_0.99\n", "default.gamma"),
    ("default:\n  normalize: 1\n", "default.normalize"),
    ("default:\n  observe: scan\n", "default.observe"),
    ("default:\n  policy: CnnPolicy\n", "default.policy"),
    ("default: 3\n", "default"),
])
def test_bad_config_raises_naming_field_and_file(tmp_path: Path, text: str, field: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=f"field '{field}'".replace(".", r"\.")) as info:
        load_hyperparameters("ppo", "usan/Hallway-v0", path)
    assert str(info.value).startswith(f"{path}: ")


def test_algorithm_specific_keys_and_strings(tmp_path: Path) -> None:
    path = tmp_path / "sac.yaml"
    path.write_text("default:\n  ent_coef: auto_0.1\n  target_entropy: auto\n  policy_kwargs: {n_critics: 3}\n")
    hp = load_hyperparameters("sac", "usan/Hallway-v0", path)
    assert hp.algo_kwargs == {"ent_coef": "auto_0.1", "target_entropy": "auto"}
    with pytest.raises(ConfigError, match=r"field 'default\.policy_kwargs\.n_critics': unknown key"):
        load_hyperparameters("ppo", "usan/Hallway-v0", path)  # PPO has neither SAC's critics ...
    path.write_text("default:\n  buffer_size: 100\n")
    with pytest.raises(ConfigError, match=r"field 'default\.buffer_size': unknown key"):
        load_hyperparameters("ppo", "usan/Hallway-v0", path)  # ... nor its replay buffer


def test_linear_schedules_fall_from_their_start_to_zero(tmp_path: Path) -> None:
    path = tmp_path / "ppo.yaml"
    path.write_text("default:\n  learning_rate: lin_3e-4\n  clip_range: lin_0.2\n  gamma: 0.98\n")
    hp = load_hyperparameters("ppo", "usan/Hallway-v0", path)
    assert hp.values["learning_rate"] == "lin_3e-4"  # the record keeps the file's text
    lr, clip = hp.algo_kwargs["learning_rate"], hp.algo_kwargs["clip_range"]
    assert [lr(p) for p in (1.0, 0.5, 0.0)] == pytest.approx([3e-4, 1.5e-4, 0.0])
    assert clip(0.25) == pytest.approx(0.05)
    assert set(hp.schedule_kwargs) == {"learning_rate", "clip_range"} and hp.algo_kwargs["gamma"] == 0.98


def test_unreadable_files_and_unknown_algo(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown algo"):
        load_hyperparameters("dqn", "usan/Hallway-v0")
    with pytest.raises(FileNotFoundError, match="missing.yaml"):
        load_hyperparameters("ppo", "usan/Hallway-v0", tmp_path / "missing.yaml")
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n")
    with pytest.raises(ConfigError, match="mapping of env id"):
        load_hyperparameters("ppo", "usan/Hallway-v0", path)
    path.write_text("default: [\n")
    with pytest.raises(ConfigError, match="invalid YAML") as info:
        load_hyperparameters("ppo", "usan/Hallway-v0", path)
    assert str(path) in str(info.value)


def test_observation_keys_without_the_image(tmp_path: Path) -> None:
    shipped = load_hyperparameters("ppo", "usan/Hallway-v0")
    assert shipped.observe(no_image=False) is None  # the env's keys
    assert shipped.observe(no_image=True) == list(NO_IMAGE_KEYS)
    path = tmp_path / "ppo.yaml"
    path.write_text("default:\n  observe: [image, scan, detections, detections_mask, goal]\n")
    hp = load_hyperparameters("ppo", "usan/Hallway-v0", path)
    assert hp.observe(no_image=False) == ["image", "scan", "detections", "detections_mask", "goal"]
    assert hp.observe(no_image=True) == ["scan", "goal"]
    path.write_text("default:\n  observe: [image]\n")
    assert load_hyperparameters("ppo", "usan/Hallway-v0", path).observe(no_image=True) == list(NO_IMAGE_KEYS)
