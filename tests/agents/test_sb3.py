"""SB3 baselines: features extractor, training / export / load round trip, the agent, shipped policies."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from usan_gym.agent import Agent, BaseAgent
from usan_gym.agents.sb3 import (
    MIXED_ENV_ID,
    NO_IMAGE_KEYS,
    Sb3Agent,
    UsanFeaturesExtractor,
    masked_pool,
    model_name,
    models_dir,
    space_from_json,
    space_to_json,
    subsample_scan,
)
from usan_gym.experiments.runner import make_agent, run_episode
from usan_gym.training.evaluation import evaluate_policy_file
from usan_gym.training.sb3 import TrainConfig, train
from usan_gym.training.vec_env import make_env

SMALL = {"sensors": {"camera": {"width": 16, "height": 16}, "laser": {"beams": 31}},
         "task": {"max_episode_steps": 40}}
NO_IMAGE = list(NO_IMAGE_KEYS)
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


def test_model_names() -> None:
    assert model_name("ppo", "usan/MixedContext-v0") == "ppo_mixed_context"
    assert model_name("sac", "usan/Hallway-v0") == "sac_hallway"


# ------------------------------------------------------------------------------ training round trip


@pytest.mark.parametrize("algo, observe_image", [("ppo", True), ("sac", False)])
def test_train_save_load_predict_same_actions(tmp_path: Path, algo: str, observe_image: bool) -> None:
    result = train(TrainConfig(algo, "usan/Hallway-v0", config=tiny_config(tmp_path, algo), out=tmp_path / "run",
                               no_image=not observe_image, scenario_overrides=SMALL, progress_bar=False,
                               vec_env="dummy"))
    names = {p.name for p in result.files}
    assert {f"{algo}_hallway.json", f"{algo}_hallway.pt", f"{algo}_hallway.png", f"{algo}_hallway.md"} <= names
    record = json.loads((tmp_path / "run" / f"{algo}_hallway.json").read_text())
    assert record["algo"] == algo and record["env_id"] == "usan/Hallway-v0"
    assert record["training"]["timesteps"] == 256 and record["training"]["seed"] == 0
    assert record["training"]["command"].startswith(f"usan-gym train --algo {algo} --env usan/Hallway-v0")
    assert len(record["learning_curve"]["timesteps"]) == len(record["learning_curve"]["success_rate"]) > 0
    assert record == result.record and record["training"]["scenario_overrides"] == SMALL
    # The final evaluation ran the exported files: running them again gives the same numbers.
    observe = None if observe_image else NO_IMAGE
    assert record["evaluation"]["episodes"] == 1 and record["evaluation"]["seeds"] == [100_000, 100_000]
    assert evaluate_policy_file(tmp_path / "run" / f"{algo}_hallway.json", "usan/Hallway-v0", 1, observe,
                                SMALL) == record["evaluation"]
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
    common = {"config": config, "no_image": True, "scenario_overrides": SMALL, "progress_bar": False,
              "vec_env": "dummy", "final_eval_episodes": 0}
    first = train(TrainConfig("ppo", "usan/Hallway-v0", out=tmp_path / "a", **common))
    (checkpoint,) = sorted((tmp_path / "a" / "checkpoints").glob("*.zip"))
    assert checkpoint.with_suffix(".vecnormalize.npz").is_file()
    result = train(TrainConfig("ppo", "usan/Hallway-v0", timesteps=256, out=tmp_path / "b", resume=checkpoint,
                               **common))
    assert first.model.num_timesteps == 128 and result.model.num_timesteps == 256
    # The checkpoint's VecNormalize statistics came back: each run counts 2 reset and 128 step observations,
    # the resumed statistics hold both runs' (a fresh VecNormalize would hold one run's).
    assert first.model.get_vec_normalize_env().obs_rms["scan"].count == pytest.approx(130, abs=0.01)
    assert result.model.get_vec_normalize_env().obs_rms["scan"].count == pytest.approx(260, abs=0.01)
    assert result.record["training"]["timesteps"] == 256
    assert result.record["training"]["resumed_from"] == str(checkpoint)
    assert "evaluation" not in result.record
    # The card covers the whole run: the checkpoint's episodes and wall-clock come back with it.
    history = json.loads(checkpoint.with_suffix(".episodes.json").read_text())
    assert history["episodes"] == first.episodes[:len(history["episodes"])] and history["wall_clock_s"] > 0
    assert result.episodes[:len(history["episodes"])] == history["episodes"]
    assert result.record["training"]["wall_clock_s_before_resume"] == history["wall_clock_s"]
    # A zero-step resume (export a stopped run's checkpoint) keeps the curve and the speed of the run.
    export = train(TrainConfig("ppo", "usan/Hallway-v0", timesteps=128, out=tmp_path / "c", resume=checkpoint,
                               **common))
    assert export.episodes == history["episodes"] and export.record["training"]["steps_per_s"] > 0


def test_resume_trains_under_the_configs_schedule(tmp_path: Path) -> None:
    """A run stopped under a constant rate continues under the config's ``lin_`` decay from where it stopped."""
    common = {"no_image": True, "scenario_overrides": SMALL, "progress_bar": False, "vec_env": "dummy",
              "final_eval_episodes": 0}
    first = train(TrainConfig("ppo", "usan/Hallway-v0", out=tmp_path / "a",
                              config=tiny_config(tmp_path, "ppo", timesteps=128), **common))
    assert first.model.lr_schedule(0.5) == pytest.approx(3e-4)
    (checkpoint,) = sorted((tmp_path / "a" / "checkpoints").glob("*.zip"))
    decaying = tmp_path / "decay.yaml"
    decaying.write_text(tiny_config(tmp_path, "ppo").read_text() + "  learning_rate: lin_1e-3\n")
    result = train(TrainConfig("ppo", "usan/Hallway-v0", timesteps=512, out=tmp_path / "b", resume=checkpoint,
                               config=decaying, **common))
    assert result.model.num_timesteps == 512
    # SB3's progress is 1 - steps / total: the resumed run ends at 0 and began at 1 - 128 / 512.
    assert result.model.lr_schedule(1.0 - 128 / 512) == pytest.approx(7.5e-4)
    assert result.model._current_progress_remaining == pytest.approx(0.0, abs=1e-9)
    assert result.record["training"]["hyperparameters"]["learning_rate"] == "lin_1e-3"


def test_sb3_agent_is_an_agent_with_every_hook() -> None:
    agent = Sb3Agent.pretrained("ppo", "usan/Hallway-v0", seed=0)
    assert isinstance(agent, BaseAgent) and isinstance(agent, Agent)
    obs = observations(n=1, observe=NO_IMAGE, overrides=None)[0]
    before, _ = agent.predict(obs, deterministic=True)
    agent.reset()
    agent.observe_info({"context": "hallway"})
    assert agent.step_trace() == {}
    np.testing.assert_array_equal(agent.predict(obs, deterministic=True)[0], before)  # the hooks change nothing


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


def test_subsample_scan_reads_the_beams_of_a_coarser_laser() -> None:
    scan = np.arange(271, dtype=np.float32)
    np.testing.assert_array_equal(subsample_scan(scan, 91), scan[::3])
    assert subsample_scan(scan[None], 91).shape == (1, 91)
    assert subsample_scan(scan, 271) is scan and subsample_scan(scan, 100) is scan  # not every k-th: unchanged


def test_a_social_goal_policy_trained_on_a_coarse_laser_acts_in_the_default_env(tmp_path: Path) -> None:
    config = tmp_path / "ppo.yaml"
    config.write_text("default:\n  n_timesteps: 128\n  n_envs: 1\n  social_goal: true\n  final_eval_episodes: 1\n"
                      "  env_kwargs: {scenarios: [join_group, join_queue]}\n"
                      "  scenario_overrides: {sensors: {laser: {beams: 91}}}\n" + TINY["ppo"])
    result = train(TrainConfig("ppo", "usan/MixedContext-v0", config=config, out=tmp_path / "run", no_image=True,
                               progress_bar=False, vec_env="dummy", name="ppo_social_goal"))
    assert "social_goal" in result.record["observe"] and result.record["evaluation"]["episodes"] == 1
    agent = Sb3Agent.load(tmp_path / "run" / "ppo_social_goal.json")
    env = make_env("usan/JoinGroup-v0", NO_IMAGE, None, monitor=False)  # 271 beams, no social_goal key
    try:
        obs, _ = env.reset(seed=2)
        agent.reset()
        for _ in range(3):
            action, _ = agent.predict(obs, deterministic=True)
            assert action.shape == (2,) and np.all(np.abs(action) <= 1)
            obs, *_ = env.step(action)
    finally:
        env.close()


def test_sector_scan_branch_reads_the_nearest_return_of_each_sector() -> None:
    space = extractor_space()
    beams = space["scan"].shape[0]
    sectors = next(k for k in (13, 7, 5, 3, 1) if beams % k == 0)
    th.manual_seed(0)
    net = UsanFeaturesExtractor(space, features_dim=16, scan_sectors=sectors)
    obs = batch(space, 1)
    out = net(obs)
    assert out.shape == (4, 16) and th.isfinite(out).all()
    # Raising a beam that is not its sector's minimum changes nothing; lowering it below does.
    scan = th.full_like(obs["scan"], 5.0)
    scan[:, 0] = 1.0
    base = net({**obs, "scan": scan})
    farther = scan.clone()
    farther[:, 1] = 6.0
    assert th.equal(net({**obs, "scan": farther}), base)
    nearer = scan.clone()
    nearer[:, -1] = 0.5
    assert not th.allclose(net({**obs, "scan": nearer}), base)
    with pytest.raises(ValueError, match="scan_sectors must divide"):
        UsanFeaturesExtractor(space, scan_sectors=beams + 1)


def test_the_shipped_social_goal_policy_joins_from_observations_only() -> None:
    env = gym.make("usan/JoinQueue-v0")
    try:
        agent = make_agent("ppo_social_goal", env, seed=0)
        assert isinstance(agent, Sb3Agent) and "social_goal" in agent.observe
        record = run_episode(env, agent, "usan/JoinQueue-v0", "ppo_social_goal", seed=11)
        assert record.outcome == "success"  # its card: 0.62 of 29 held-out queue joins (seeds 100000..)
        assert record.metrics["queue_cut"] == 0.0
    finally:
        env.close()
