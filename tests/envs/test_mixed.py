"""usan/MixedContext-v0: one scenario per episode from its own seeded generator."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import usan_gym  # noqa: F401 - registers the ids
from usan_gym.envs.mixed import MIXED_SCENARIOS, MixedContextEnv
from usan_gym.envs.social_nav_env import SocialNavEnv

SMALL = {"sensors": {"camera": {"width": 16, "height": 16}, "laser": {"beams": 31}},
         "task": {"max_episode_steps": 30}}


def make(**kwargs) -> gym.Env:
    return gym.make("usan/MixedContext-v0", scenario_overrides=SMALL, **kwargs)


def test_registered_and_every_context_is_drawn_over_seeds() -> None:
    assert "usan/MixedContext-v0" in usan_gym.ENV_IDS
    env = make(observe=["goal"])
    try:
        seen: dict[str, int] = {}
        for seed in range(60):
            _, info = env.reset(seed=seed)
            assert info["scenario"] == env.unwrapped.scenario_name
            inner = env.unwrapped
            assert info["context"] == inner.layout.context_at(inner.state.robot_pose[:2]).value
            seen.setdefault(info["scenario"], seed)
        assert set(seen) == set(MIXED_SCENARIOS), seen
        # The drawn scenario is the inner env that runs: its layout task and its step infos match.
        env.reset(seed=seen["join_group"])
        assert env.unwrapped.layout.task == "join_group"
        _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert info["scenario"] == "join_group"
        env.reset(seed=seen["hallway"])
        assert env.unwrapped.layout.task == "pass" and env.unwrapped.scenario.name == "hallway"
    finally:
        env.close()


def test_same_seed_same_episodes_and_unseeded_resets_continue_deterministically() -> None:
    a, b = make(), make()
    actions = np.random.default_rng(0).uniform(-1, 1, (12, 2)).astype(np.float32)
    try:
        for env in (a, b):
            env.reset(seed=5)
        for _ in range(3):  # unseeded resets follow the generator seeded above
            (obs_a, info_a), (obs_b, info_b) = a.reset(), b.reset()
            assert info_a["scenario"] == info_b["scenario"]
            for key in obs_a:
                np.testing.assert_array_equal(obs_a[key], obs_b[key])
            for action in actions:
                out_a, out_b = a.step(action), b.step(action.copy())
                assert out_a[1:4] == out_b[1:4]
                for key in out_a[0]:
                    np.testing.assert_array_equal(out_a[0][key], out_b[0][key])
                if out_a[2] or out_a[3]:
                    break
        scenarios = [a.reset(seed=s)[1]["scenario"] for s in range(8)]
        assert len(set(scenarios)) > 1  # different seeds, different draws
    finally:
        a.close()
        b.close()


@pytest.mark.filterwarnings("ignore:.*observation space m.* value is .*infinity")
def test_spaces_are_the_single_scenario_spaces_and_check_env_passes() -> None:
    env = MixedContextEnv(scenario_overrides=SMALL, render_mode="rgb_array")
    single = SocialNavEnv("hallway", scenario_overrides=SMALL)
    try:
        assert env.observation_space == single.observation_space
        assert env.action_space == single.action_space
        check_env(env, skip_render_check=True)
        env.reset(seed=1)
        frame = env.render()
        assert frame.dtype == np.uint8 and frame.ndim == 3
        assert env.limits == single.limits and env.metadata["render_fps"] == 10
    finally:
        env.close()
        single.close()


def test_close_closes_every_inner_env_once() -> None:
    env = MixedContextEnv(scenarios=("hallway", "other"), scenario_overrides=SMALL, observe=["goal"])
    env.reset(seed=0)
    inner = list(env._envs)
    env.close()
    env.close()
    assert all(e._closed for e in inner)
    with pytest.raises(RuntimeError, match="closed"):
        env.reset(seed=0)


def test_step_before_reset_and_bad_scenarios() -> None:
    env = MixedContextEnv(scenarios=("hallway",), scenario_overrides=SMALL, observe=["goal"])
    try:
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.zeros(2, dtype=np.float32))
    finally:
        env.close()
    with pytest.raises(ValueError, match="repeats"):
        MixedContextEnv(scenarios=("hallway", "hallway"))
    with pytest.raises(ValueError, match="non-empty"):
        MixedContextEnv(scenarios=())


def test_different_spaces_are_rejected(tmp_path) -> None:
    import importlib.resources as resources

    import yaml

    data = yaml.safe_load((resources.files("usan_gym.configs.scenarios") / "other.yaml").read_text())
    data.setdefault("sensors", {})["laser"] = {"beams": 61}
    path = tmp_path / "other_61.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match="has spaces"):
        MixedContextEnv(scenarios=("hallway", str(path)), observe=["scan"])
