"""SB3 baselines: features extractor, strict configs, training / export / load round trip, shipped policies."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces

import usan_gym
from usan_gym.agents.sb3 import (
    MIXED_ENV_ID,
    Sb3Agent,
    UsanFeaturesExtractor,
    load_hyperparameters,
    masked_pool,
    model_name,
    models_dir,
    space_from_json,
    space_to_json,
)
from usan_gym.cli.train import register
from usan_gym.training.sb3 import learning_curve, make_env, train

SMALL = {"sensors": {"camera": {"width": 16, "height": 16}, "laser": {"beams": 31}},
         "task": {"max_episode_steps": 40}}
NO_IMAGE = ["scan", "people", "people_mask", "goal", "velocity"]
TINY = {
    "ppo": "  n_steps: 64\n  batch_size: 32\n  n_epochs: 1\n  normalize: true\n  norm_obs_keys: [scan]\n",
    "sac": "  learning_starts: 64\n  batch_size: 32\n  buffer_size: 2000\n",
}


def tiny_config(tmp_path: Path, algo: str, timesteps: int = 256) -> Path:
    path = tmp_path / f"{algo}.yaml"
    path.write_text(f"default:\n  n_timesteps: {timesteps}\n  n_envs: 2\n  eval_freq: 128\n  eval_episodes: 1\n"
                    f"  checkpoint_freq: 128\n  final_eval_episodes: 1\n" + TINY[algo])
    return path


def observations(env_id: str = "usan/Hallway-v0", n: int = 6, observe: list[str] | None = None,
                 overrides: dict | None = SMALL) -> list[dict]:
    env = make_env(env_id, observe, overrides, monitor=False)
    try:
        obs, _ = env.reset(seed=3)
        out = [obs]
        rng = np.random.default_rng(0)
        for _ in range(n - 1):
            obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            out.append(obs)
            if terminated or truncated:
                obs, _ = env.reset()
        return out
    finally:
        env.close()


# ------------------------------------------------------------------------------ features extractor


def extractor_space() -> spaces.Dict:
    return spaces.Dict({
        "image": spaces.Box(0, 255, (16, 16, 3), np.uint8),
        "scan": spaces.Box(0.0, 10.0, (31,), np.float32),
        "people": spaces.Box(-np.inf, np.inf, (10, 5), np.float32),
        "people_mask": spaces.Box(0, 1, (10,), np.int8),
        "detections": spaces.Box(-np.inf, np.inf, (8, 6), np.float32),
        "detections_mask": spaces.Box(0, 1, (8,), np.int8),
        "goal": spaces.Box(-np.inf, np.inf, (2,), np.float32),
        "velocity": spaces.Box(-np.inf, np.inf, (2,), np.float32),
    })


def batch(space: spaces.Dict, seed: int, b: int = 4) -> dict[str, th.Tensor]:
    rng = np.random.default_rng(seed)
    out = {}
    for key, s in space.spaces.items():
        if key.endswith("_mask"):
            out[key] = th.as_tensor(rng.integers(0, 2, (b, *s.shape)), dtype=th.float32)
        elif key == "image":
            out[key] = th.as_tensor(rng.uniform(0, 1, (b, *s.shape)), dtype=th.float32)
        else:
            out[key] = th.as_tensor(rng.normal(0, 2, (b, *s.shape)), dtype=th.float32)
    return out


def test_extractor_empty_people_is_finite_and_masked_rows_are_ignored() -> None:
    space = extractor_space()
    th.manual_seed(0)
    net = UsanFeaturesExtractor(space, features_dim=24)
    obs = batch(space, 0)
    obs["people_mask"][:] = 0.0
    obs["detections_mask"][:] = 0.0
    out = net(obs)
    assert out.shape == (4, 24) and th.isfinite(out).all()
    # Rows outside the mask do not matter, even huge ones ...
    changed = {k: v.clone() for k, v in obs.items()}
    changed["people"][:] = 1e6
    changed["detections"][:] = -1e6
    assert th.equal(net(changed), out)
    # ... and a valid row does.
    changed["people_mask"][:, 0] = 1.0
    changed["people"][:, 0] = th.tensor([1.0, 0.5, 0.2, 0.0, 1.0])
    assert not th.allclose(net(changed), out)


def test_masked_pool_formulas() -> None:
    rows = th.tensor([[[1.0, -2.0], [3.0, 4.0], [100.0, 100.0]]])
    mask = th.tensor([[1, 1, 0]])
    pooled = masked_pool(rows, mask)
    th.testing.assert_close(pooled, th.tensor([[2.0, 1.0, 3.0, 4.0, 2.0 / 3.0]]))
    empty = masked_pool(rows, th.zeros(1, 3))
    th.testing.assert_close(empty, th.zeros(1, 5))


def test_extractor_accepts_channel_first_images_and_subsets() -> None:
    space = spaces.Dict({"image": spaces.Box(0, 255, (3, 16, 16), np.uint8),
                         "goal": spaces.Box(-np.inf, np.inf, (2,), np.float32)})
    net = UsanFeaturesExtractor(space, features_dim=8)
    assert net(batch(space, 1)).shape == (4, 8)
    with pytest.raises(ValueError, match="people_mask"):
        UsanFeaturesExtractor(spaces.Dict({"people": space_people()}))


def space_people() -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, (10, 5), np.float32)


def test_spaces_round_trip_through_json() -> None:
    space = extractor_space()
    assert space_from_json(json.loads(json.dumps(space_to_json(space)))) == space
    with pytest.raises(ValueError, match="malformed"):
        space_from_json({"type": "Box", "shape": [2]})


# ------------------------------------------------------------------------------ configs


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_shipped_configs_validate_for_every_env(algo: str) -> None:
    for env_id in usan_gym.ENV_IDS:
        hp = load_hyperparameters(algo, env_id)
        assert hp["policy"] == "MultiInputPolicy" and hp["n_timesteps"] >= 1 and hp["n_envs"] >= 1
    assert load_hyperparameters("ppo", "usan/Hallway-v0")["n_timesteps"] == 120_000  # the env's own entry


@pytest.mark.parametrize("text, field", [
    ("default:\n  n_stepz: 64\n", "default.n_stepz"),
    ("usan/Hallway-v0:\n  policy_kwargs: {net_arch: [64], widths: 3}\n", "usan/Hallway-v0.policy_kwargs.widths"),
    ("default:\n  policy_kwargs: {features_extractor_kwargs: {features_dims: 8}}\n",
     "default.policy_kwargs.features_extractor_kwargs.features_dims"),
    ("default:\n  n_timesteps: 10.5\n", "default.n_timesteps"),
    ("default:\n  policy_kwargs: {activation_fn: sigmoid}\n", "default.policy_kwargs.activation_fn"),
    ("default:\n  learning_rate: lin_0.001\n", "default.learning_rate"),
])
def test_bad_config_raises_naming_field_and_file(tmp_path: Path, text: str, field: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")) as info:
        load_hyperparameters("ppo", "usan/Hallway-v0", path)
    assert str(path) in str(info.value)


def test_unknown_algo_and_model_names() -> None:
    with pytest.raises(ValueError, match="unknown algo"):
        load_hyperparameters("dqn", "usan/Hallway-v0")
    assert model_name("ppo", "usan/MixedContext-v0") == "ppo_mixed_context"
    assert model_name("sac", "usan/Hallway-v0") == "sac_hallway"


# ------------------------------------------------------------------------------ training round trip


@pytest.mark.parametrize("algo, observe_image", [("ppo", True), ("sac", False)])
def test_train_save_load_predict_same_actions(tmp_path: Path, algo: str, observe_image: bool) -> None:
    result = train(algo, "usan/Hallway-v0", config=tiny_config(tmp_path, algo), out=tmp_path / "run",
                   no_image=not observe_image, overrides=SMALL, progress_bar=False, subprocess=False)
    names = {p.name for p in result.files}
    assert {f"{algo}_hallway.json", f"{algo}_hallway.pt", f"{algo}_hallway.png", f"{algo}_hallway.md"} <= names
    record = json.loads((tmp_path / "run" / f"{algo}_hallway.json").read_text())
    assert record["algo"] == algo and record["env_id"] == "usan/Hallway-v0"
    assert record["training"]["timesteps"] >= 256 and record["training"]["seed"] == 0
    assert record["training"]["command"].startswith(f"usan-gym train --algo {algo} --env usan/Hallway-v0")
    assert len(record["learning_curve"]["timesteps"]) == len(record["learning_curve"]["success_rate"]) > 0
    assert record["evaluation"]["episodes"] == 1 and 0.0 <= record["evaluation"]["success_rate"] <= 1.0
    assert ("image" in record["observe"]) == observe_image
    assert ("detections" in record["observe"]) == observe_image  # --no-image drops the detections too
    assert list((tmp_path / "run" / "checkpoints").glob("*.zip"))
    assert list((tmp_path / "run" / "tb").rglob("events.out.tfevents*"))

    agent = Sb3Agent.load(tmp_path / "run" / f"{algo}_hallway.json")
    model, vecnormalize = result.model, result.model.get_vec_normalize_env()
    for obs in observations(observe=None if observe_image else NO_IMAGE):
        model_obs = {k: obs[k] for k in agent.observe}
        if vecnormalize is not None:
            model_obs = vecnormalize.normalize_obs(model_obs)
        expected, _ = model.predict(model_obs, deterministic=True)
        action, state = agent.predict(obs, deterministic=True)
        assert state is None and action.shape == (2,) and action.dtype == np.float32
        np.testing.assert_allclose(action, np.clip(expected, -1, 1), rtol=1e-5, atol=1e-6)
    if algo == "ppo":
        assert (tmp_path / "run" / "ppo_hallway.npz").is_file() and agent.obs_stats is not None
    # Stochastic predictions come from the agent's own generator: same seed, same actions.
    obs = observations(n=1, observe=None if observe_image else NO_IMAGE)[0]
    agent.seed(4)
    first = [agent.predict(obs)[0] for _ in range(3)]
    agent.seed(4)
    np.testing.assert_array_equal(first, [agent.predict(obs)[0] for _ in range(3)])


def test_resume_continues_from_a_checkpoint(tmp_path: Path) -> None:
    config = tiny_config(tmp_path, "ppo", timesteps=128)
    train("ppo", "usan/Hallway-v0", config=config, out=tmp_path / "a", no_image=True, overrides=SMALL,
          progress_bar=False, subprocess=False, final_eval_episodes=0)
    (checkpoint,) = sorted((tmp_path / "a" / "checkpoints").glob("*.zip"))
    assert checkpoint.with_suffix(".vecnormalize.npz").is_file()
    result = train("ppo", "usan/Hallway-v0", timesteps=256, config=config, out=tmp_path / "b", no_image=True,
                   overrides=SMALL, progress_bar=False, subprocess=False, resume=checkpoint, final_eval_episodes=0)
    assert result.model.num_timesteps >= 256
    assert result.record["training"]["resumed_from"] == str(checkpoint)
    assert "evaluation" not in result.record


def test_cli_train_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["train", "--algo", "ppo", "--env", "usan/Hallway-v0", "--timesteps", "64", "--config",
                              str(tiny_config(tmp_path, "ppo", 64)), "--out", str(tmp_path / "cli"), "--no-image",
                              "--vec-env", "dummy", "--no-progress", "--final-eval-episodes", "0", "--seed", "3"])
    assert args.func(args) == 0
    assert "wrote" in capsys.readouterr().out
    record = json.loads((tmp_path / "cli" / "ppo_hallway.json").read_text())
    assert record["training"]["seed"] == 3 and "--no-image" in record["training"]["command"]


def test_social_monitor_keeps_the_episode_metrics() -> None:
    env = make_env("usan/Hallway-v0", ["goal"], SMALL)
    try:
        env.reset(seed=0)
        for _ in range(50):
            _, _, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
            if terminated or truncated:
                break
        episode = info["episode"]
        assert {"r", "l", "t", "path_length", "success", "spl"} <= set(episode)
        assert episode["l"] <= 40 and "social_episode" not in info
    finally:
        env.close()


def test_learning_curve_windows() -> None:
    eps = [{"timesteps": 10 * k, "r": float(k), "outcome": "success" if k % 2 else "collision_human"}
           for k in range(1, 9)]
    curve = learning_curve(eps, points=4)
    assert curve["timesteps"] == [20, 40, 60, 80] and curve["episode_return"] == [1.5, 3.5, 5.5, 7.5]
    assert curve["success_rate"] == [0.5] * 4 and curve["collision_rate"] == [0.5] * 4
    assert learning_curve([])["timesteps"] == []


# ------------------------------------------------------------------------------ shipped policies


def shipped() -> dict[str, list[str]]:
    return Sb3Agent.shipped()


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_shipped_policy_loads_and_acts_in_space(algo: str) -> None:
    trained = shipped()[algo]
    if not trained:
        pytest.skip(f"no shipped {algo} policy")
    env = gym.make("usan/Hallway-v0")
    try:
        for env_id in ("usan/Hallway-v0", "usan/JoinGroup-v0"):
            agent = Sb3Agent.pretrained(algo, env_id, seed=0)
            expected = env_id if env_id in trained else MIXED_ENV_ID if MIXED_ENV_ID in trained else trained[0]
            assert agent.record["env_id"] == expected
            assert (models_dir() / f"{model_name(algo, expected)}.md").is_file()
            assert (models_dir() / f"{model_name(algo, expected)}.png").is_file()
            obs, _ = env.reset(seed=1)
            for _ in range(5):
                for deterministic in (True, False):
                    action, _ = agent.predict(obs, deterministic=deterministic)
                    assert action.shape == (2,) and np.all(np.isfinite(action))
                    assert env.action_space.contains(action)
                obs, *_ = env.step(action)
        size = sum(p.stat().st_size for p in models_dir().glob(f"{algo}_*"))
        assert size < 5_000_000
    finally:
        env.close()


def test_ppo_ships_hallway_and_mixed_policies() -> None:
    assert {"usan/Hallway-v0", MIXED_ENV_ID} <= set(shipped()["ppo"])


def copy_shipped(tmp_path: Path) -> Path:
    name = model_name("ppo", MIXED_ENV_ID)
    for path in models_dir().glob(f"{name}.*"):
        shutil.copy(path, tmp_path / path.name)
    return tmp_path / f"{name}.json"


def test_corrupt_or_mismatched_model_files_raise_clear_errors(tmp_path: Path) -> None:
    path = copy_shipped(tmp_path)
    record = json.loads(path.read_text())
    weights = tmp_path / record["weights"]
    good = weights.read_bytes()

    weights.write_bytes(good[: len(good) // 2])  # truncated
    with pytest.raises(ValueError, match="corrupt"):
        Sb3Agent.load(path)
    weights.write_bytes(b"not a torch file at all")
    with pytest.raises(ValueError, match="corrupt"):
        Sb3Agent.load(path)

    weights.write_bytes(good)
    state = th.load(weights, weights_only=True)
    key = next(iter(state))
    state[key] = th.zeros(3, 3)
    th.save(state, weights)
    with pytest.raises(ValueError, match="do not match"):
        Sb3Agent.load(path)
    th.save({"x": th.zeros(1)}, weights)
    with pytest.raises(ValueError, match="do not match"):
        Sb3Agent.load(path)
    weights.write_bytes(good)

    path.write_text(path.read_text()[:100])
    with pytest.raises(ValueError, match="not a policy JSON"):
        Sb3Agent.load(path)
    path.write_text(json.dumps({**record, "format_version": 99}))
    with pytest.raises(ValueError, match="format_version"):
        Sb3Agent.load(path)
    path.write_text(json.dumps({**record, "policy_kwargs": {**record["policy_kwargs"], "net_arch": "wide"}}))
    with pytest.raises(ValueError, match="rebuild"):
        Sb3Agent.load(path)
    path.write_text(json.dumps(record))
    agent = Sb3Agent.load(path)  # restored files load again
    with pytest.raises(ValueError, match="lacks"):
        agent.predict({"goal": np.zeros(2, np.float32)})
    obs = {k: np.zeros(s.shape, s.dtype) for k, s in agent.policy.observation_space.spaces.items()}
    obs["goal"] = np.array([np.nan, 0.0], np.float32)
    with pytest.raises(ValueError, match="NaN"):
        agent.predict(obs)
    with pytest.raises(FileNotFoundError):
        Sb3Agent.load(tmp_path / "missing.json")


def test_sb3_module_imports_without_the_simulator() -> None:
    import subprocess
    import sys

    code = ("import sys; sys.modules['pybullet'] = None; import usan_gym.agents.sb3 as m; "
            "print(any(k.startswith('usan_gym.envs') for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False"]


def test_training_rate_function_measures_env_steps() -> None:
    from usan_gym.training.sb3 import ppo_training_steps_per_s

    rate = ppo_training_steps_per_s(image=False, seconds=1.0, subprocess=False)
    assert 1.0 < rate < 1e5
