"""Tests of the one Gymnasium environment (SocialNavEnv) through every registered id."""

from __future__ import annotations

import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import usan_gym
from usan_gym.envs.builders import WALL_THICKNESS
from usan_gym.envs.social_nav_env import SocialNavEnv
from usan_gym.envs.world import World
from usan_gym.scenario import deep_merge
from usan_gym.types import OBSERVATION_KEYS, OUTCOMES, Context, RobotLimits

ENV_IDS = usan_gym.ENV_IDS
MAX_STEPS = 40
SMALL: dict[str, Any] = {
    "sensors": {"camera": {"width": 16, "height": 16}, "laser": {"beams": 31}},
    "task": {"max_episode_steps": MAX_STEPS},
}
CONTEXT_VALUES = {c.value for c in Context}


def make(env_id: str = "usan/Hallway-v0", overrides: dict[str, Any] | None = None, **kwargs: Any) -> gym.Env:
    """gym.make with the small-sensor overrides merged under ``overrides``."""
    return gym.make(env_id, scenario_overrides=deep_merge(SMALL, overrides or {}), **kwargs)


def random_actions(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, 2)).astype(np.float32)


def assert_same(a: Any, b: Any, where: str = "") -> None:
    """Exact, recursive equality of observations / infos (arrays with np.array_equal, floats with ==)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{where}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (tuple, list)):
        assert isinstance(b, type(a)) and len(a) == len(b), f"{where}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype, f"{where}: dtype differs"
        assert np.array_equal(a, b), f"{where}: arrays differ"
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


def assert_valid_context(env: gym.Env, info: dict[str, Any]) -> None:
    """The info's contexts are the layout's ground truth at the robot (one region test vs. the Layout's own)."""
    inner = env.unwrapped
    xy = inner.state.robot_pose[:2]
    assert info["context"] in CONTEXT_VALUES
    assert info["context"] == inner.layout.context_at(xy).value
    assert info["visual_context"] == inner.layout.visual_context_at(xy).value


def drive(env: gym.Env, controller, max_steps: int) -> tuple[dict, dict, int]:
    """Run ``controller(obs) -> action`` until the episode ends; returns the last obs, info and step count."""
    obs, info = env.reset(seed=0)
    for k in range(1, max_steps + 1):
        obs, _, terminated, truncated, info = env.step(controller(obs))
        if terminated or truncated:
            return obs, info, k
    raise AssertionError(f"episode did not end within {max_steps} steps")


def goal_controller(limits: RobotLimits, v_gain: float = 1.0, w_gain: float = 2.0):
    """A proportional controller on the goal observation (distance [m], bearing [rad])."""

    def act(obs: dict[str, np.ndarray]) -> np.ndarray:
        distance, bearing = float(obs["goal"][0]), float(obs["goal"][1])
        v = min(limits.v_max, v_gain * distance) * max(0.0, math.cos(bearing))
        return limits.normalize(v, float(np.clip(w_gain * bearing, -limits.omega_max, limits.omega_max)))

    return act


# ------------------------------------------------------------------------------ checkers


def test_every_design_id_is_registered():
    expected = {"usan/Hallway-v0", "usan/ArtGallery-v0", "usan/VendingMachine-v0", "usan/JoinGroup-v0",
                "usan/JoinQueue-v0", "usan/Other-v0", "usan/MultiContext-v0",
                "usan/MixedContext-v0"}  # a random context per episode, for the RL baselines
    assert set(ENV_IDS) == expected
    for env_id in ENV_IDS:
        assert env_id in gym.registry


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_and_sb3_env_checkers(env_id):
    env = make(env_id)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gym_check_env(env.unwrapped, skip_render_check=True)
            sb3_check_env(env.unwrapped, warn=True)
        serious = [str(w.message) for w in caught
                   if any(s in str(w.message).lower() for s in ("not within", "determinis", "dtype", "seed"))]
        assert not serious, serious
    finally:
        env.close()


@pytest.mark.filterwarnings("ignore:.*observation space m.* value is .*infinity")
def test_gymnasium_env_checker_with_render():
    env = make("usan/Hallway-v0", render_mode="rgb_array")
    try:
        gym_check_env(env.unwrapped, skip_render_check=False)
    finally:
        env.close()


# ------------------------------------------------------------------------------ determinism


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_trajectory(env_id):
    env_a = make(env_id, {"task": {"max_episode_steps": 200}})
    env_b = make(env_id, {"task": {"max_episode_steps": 200}})
    try:
        obs_a, info_a = env_a.reset(seed=123)
        obs_b, info_b = env_b.reset(seed=123)
        assert_same(obs_a, obs_b, "reset obs")
        assert_same(info_a, info_b, "reset info")
        for k, action in enumerate(random_actions(7, 50)):
            out_a, out_b = env_a.step(action), env_b.step(action.copy())
            obs_a, r_a, term_a, trunc_a, info_a = out_a
            obs_b, r_b, term_b, trunc_b, info_b = out_b
            assert_same(obs_a, obs_b, f"step {k} obs")
            assert r_a == r_b and (term_a, trunc_a) == (term_b, trunc_b)
            assert_same(info_a["rewards"], info_b["rewards"], f"step {k} rewards")
            assert_same(info_a["metrics"], info_b["metrics"], f"step {k} metrics")
            assert info_a["context"] == info_b["context"]
            assert_same(info_a, info_b, f"step {k} info")
            if term_a or trunc_a:
                assert_same(env_a.reset(), env_b.reset(), f"re-reset after step {k}")
    finally:
        env_a.close()
        env_b.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_robot_starts_collision_free(env_id):
    """Every reset places the robot clear of walls, furniture and people (30 seeds per id)."""
    env = make(env_id, observe=["goal"])
    try:
        bad = []
        for seed in range(30):
            _, info = env.reset(seed=seed)
            inner = env.unwrapped
            contacts = inner.world.robot_contacts()
            clearance = info["metrics"].get("min_obstacle_clearance", math.inf)
            if contacts != (False, False) or clearance <= 0.0:
                bad.append((seed, contacts, round(clearance, 3), inner._pose.round(2).tolist()))
        assert not bad, f"{env_id}: robot starts in collision for (seed, contacts, clearance, pose) {bad}"
    finally:
        env.close()


def test_different_seeds_different_observations():
    env = make("usan/Hallway-v0")
    try:
        obs_0, _ = env.reset(seed=0)
        layout_0 = env.unwrapped.layout
        obs_1, _ = env.reset(seed=1)
        layout_1 = env.unwrapped.layout
        assert not np.array_equal(obs_0["image"], obs_1["image"])
        assert not np.array_equal(obs_0["scan"], obs_1["scan"])
        assert layout_0.corridors[0].width != layout_1.corridors[0].width
        # Same seed again: back to the first episode exactly.
        obs_0b, _ = env.reset(seed=0)
        assert_same(obs_0, obs_0b)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ["usan/Hallway-v0", "usan/ArtGallery-v0"])
def test_an_episode_does_not_depend_on_the_episodes_before_it(env_id):
    """Same seed, same first observation, whether the env is fresh or has run other episodes.

    PyBullet keeps textures by file name over ``resetSimulation``: with the same names every episode,
    the second episode of an env was rendered with the first one's textures.
    """
    fresh, used = make(env_id), make(env_id)
    try:
        used.reset(seed=3)
        assert_same(fresh.reset(seed=7)[0], used.reset(seed=7)[0], "first observation")
    finally:
        fresh.close()
        used.close()


# ------------------------------------------------------------------------------ rollouts


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_rollout_contract(env_id):
    """Obs in space, valid context, rewards sum, and the end of episode within max_episode_steps."""
    env = make(env_id)
    try:
        for episode in range(2):
            check_random_episode(env, seed=3 + episode, action_seed=11 + episode)
    finally:
        env.close()


def check_random_episode(env: gym.Env, seed: int, action_seed: int) -> None:
    space = env.observation_space
    obs, info = env.reset(seed=seed)
    assert space.contains(obs), {k: (v.dtype, v.shape) for k, v in obs.items()}
    assert set(obs) == set(OBSERVATION_KEYS)
    assert_valid_context(env, info)
    assert "episode_metrics" not in info and "outcome" not in info
    ended_at, terminated, truncated = None, False, False
    for k, action in enumerate(random_actions(action_seed, MAX_STEPS + 1), start=1):
        obs, reward, terminated, truncated, info = env.step(action)
        assert space.contains(obs), f"step {k}: observation outside the space"
        assert_valid_context(env, info)
        assert isinstance(reward, float) and math.isfinite(reward)
        assert math.isclose(sum(info["rewards"].values()), reward, rel_tol=1e-12, abs_tol=1e-12)
        assert all(math.isfinite(v) for v in info["rewards"].values())
        assert all(isinstance(v, float) and math.isfinite(v) for v in info["metrics"].values())
        assert isinstance(terminated, bool) and isinstance(truncated, bool)
        assert not (terminated and truncated)
        if terminated or truncated:
            ended_at = k
            break
        assert "episode_metrics" not in info and "outcome" not in info
    assert ended_at is not None and ended_at <= MAX_STEPS
    if truncated:
        assert ended_at == MAX_STEPS and info["outcome"] == "timeout"
    else:
        assert info["outcome"] != "timeout"
    assert info["outcome"] in OUTCOMES
    episode = info["episode_metrics"]
    assert all(isinstance(v, float) and math.isfinite(v) for v in episode.values()), episode
    assert episode[info["outcome"]] == 1.0
    assert sum(episode[o] for o in OUTCOMES) == 1.0
    for key in ("path_length", "spl", "stalled_time", "mean_abs_acceleration"):
        assert key in episode


# ------------------------------------------------------------------------------ actions


@pytest.mark.parametrize("bad, message", [
    ([np.nan, 0.0], "finite"),
    ([0.0, np.inf], "finite"),
    ([-np.inf, 0.5], "finite"),
    ([0.0, 0.0, 0.0], "shape"),
    ([[0.1], [0.2], [0.3]], "shape"),
    ([], "shape"),
    ("fast", "action"),
])
def test_invalid_action_raises_and_env_survives(bad, message):
    env = make("usan/Hallway-v0")
    try:
        env.reset(seed=0)
        env.step(np.array([0.5, 0.0], dtype=np.float32))
        inner = env.unwrapped
        pose, steps = inner._pose.copy(), inner._steps
        with pytest.raises(ValueError, match=message):
            env.step(bad)
        assert inner._steps == steps and np.array_equal(inner._pose, pose)
        obs, reward, terminated, truncated, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
        assert env.observation_space.contains(obs) and math.isfinite(reward)
        assert inner._steps == steps + 1
    finally:
        env.close()


def test_out_of_range_action_is_clipped_not_rejected():
    env_a, env_b = make(), make()
    try:
        env_a.reset(seed=5)
        env_b.reset(seed=5)
        obs_a, *_ = env_a.step(np.array([7.0, -3.0], dtype=np.float32))
        obs_b, *_ = env_b.step(np.array([1.0, -1.0], dtype=np.float32))
        assert_same(obs_a, obs_b)
    finally:
        env_a.close()
        env_b.close()


# ------------------------------------------------------------------------------ observe


@pytest.mark.parametrize("observe, expected", [
    (["scan"], ["scan"]),
    (["goal", "velocity"], ["goal", "velocity"]),
    (["people"], ["people", "people_mask"]),
    (["people_mask", "goal"], ["people", "people_mask", "goal"]),
    (["detections"], ["detections", "detections_mask"]),
    (["velocity", "image"], ["image", "velocity"]),
])
def test_observe_subsets(observe, expected):
    env = make("usan/Hallway-v0", observe=observe)
    try:
        assert set(env.observation_space.spaces) == set(expected)  # spaces.Dict sorts its keys
        assert env.unwrapped.observe == tuple(expected)
        obs, _ = env.reset(seed=0)
        assert list(obs) == expected  # observations come in OBSERVATION_KEYS order
        assert env.observation_space.contains(obs)
        obs, *_ = env.step(env.action_space.sample())
        assert list(obs) == expected and env.observation_space.contains(obs)
    finally:
        env.close()


def test_observe_without_image_never_calls_the_camera(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("the camera was rendered")

    monkeypatch.setattr(World, "camera_image", boom)
    env = make("usan/Hallway-v0", observe=["scan", "people", "goal", "velocity"])
    try:
        env.reset(seed=0)
        for action in random_actions(0, 10):
            obs, *_ = env.step(action)
        assert "image" not in obs
    finally:
        env.close()
    # The patch is effective: an env that needs the camera does hit it.
    env = make("usan/Hallway-v0", observe=["image"])
    try:
        with pytest.raises(AssertionError, match="camera"):
            env.reset(seed=0)
    finally:
        env.close()


def test_bad_observe_key_raises():
    with pytest.raises(ValueError, match="observe"):
        make("usan/Hallway-v0", observe=["lidar"])
    with pytest.raises(ValueError, match="observe"):
        make("usan/Hallway-v0", observe=[])


# ------------------------------------------------------------------------------ overrides


def test_scenario_override_fixes_corridor_width():
    env = make("usan/Hallway-v0", {"layout": {"width": [2.5, 2.5]}})
    try:
        for seed in (0, 1, 2):
            env.reset(seed=seed)
            layout = env.unwrapped.layout
            assert layout.corridors[0].width == 2.5
            long_walls = [b for b in layout.boxes if b.kind == "wall" and abs(math.sin(b.yaw)) < 1e-9
                          and b.size[0] > 5.0]
            assert len(long_walls) == 2
            ys = sorted(b.center[1] for b in long_walls)
            # ``width`` is the clear width: the wall faces are 2.5 m apart.
            assert ys[1] - ys[0] == pytest.approx(2.5 + WALL_THICKNESS, abs=1e-9)
            faces = (ys[1] - long_walls[0].size[1] / 2) - (ys[0] + long_walls[0].size[1] / 2)
            assert faces == pytest.approx(2.5, abs=1e-9)
    finally:
        env.close()


def test_scenario_override_changes_time_limit():
    env = make("usan/Hallway-v0", {"task": {"max_episode_steps": 5}})
    try:
        assert env.unwrapped.scenario.task.max_episode_steps == 5
        env.reset(seed=0)
        zero = env.unwrapped.limits.normalize(0.0, 0.0)
        for _ in range(4):
            assert env.step(zero)[3] is False
        _, _, terminated, truncated, info = env.step(zero)
        assert truncated and not terminated and info["outcome"] == "timeout"
    finally:
        env.close()


def test_body_radii_reach_every_consumer_from_the_scenario():
    """robot.radius and people.radius are defined once: walkers, laser, metrics, renderer and O-space read them."""
    env = make("usan/JoinGroup-v0", {"robot": {"radius": 0.3}, "people": {"radius": 0.2}}, observe=["goal"],
               render_mode="rgb_array")
    try:
        env.reset(seed=0)
        inner = env.unwrapped
        assert inner.crowd.robot_radius == inner.metrics.robot_radius == inner.world.robot_radius == 0.3
        assert inner.metrics.person_radius == 0.2
        group = inner.layout.groups[0]
        assert group.o_space_radius == pytest.approx(group.radius - 0.2)
        env.render()
        assert (inner._renderer.robot_radius, inner._renderer.person_radius) == (0.3, 0.2)
    finally:
        env.close()


@pytest.mark.parametrize("overrides, field", [
    ({"layout": {"width": [3.0, 2.0]}}, "layout.width"),
    ({"sensors": {"camera": {"widht": 16}}}, "sensors.camera.widht"),
    ({"task": {"max_episode_steps": -5}}, "task.max_episode_steps"),
    ({"sensors": {"laser": {"beams": 3.5}}}, "sensors.laser.beams"),
    ({"layout": {"walkers": -1}}, "layout.walkers"),
])
def test_bad_override_raises_naming_the_field(overrides, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        make("usan/Hallway-v0", overrides)


# ------------------------------------------------------------------------------ render / lifecycle


def test_render_rgb_array():
    env = make("usan/Hallway-v0", render_mode="rgb_array")
    try:
        assert env.metadata["render_fps"] == 10
        assert env.unwrapped.metadata["render_fps"] == 10
        obs, _ = env.reset(seed=0)
        frame = env.render()
        assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 16 and frame.shape[1] > 16
        assert frame.std() > 0  # not a blank picture
        env.step(env.action_space.sample())
        assert env.render().shape == frame.shape
    finally:
        env.close()
    # The observation camera does not depend on the render mode.
    plain = make("usan/Hallway-v0")
    try:
        obs_plain, _ = plain.reset(seed=0)
        assert_same(obs, obs_plain)
    finally:
        plain.close()


def test_close_twice_and_step_before_reset():
    env = make("usan/Hallway-v0")
    with pytest.raises(Exception):  # noqa: B017 - the OrderEnforcing wrapper's or the env's own error
        env.step(env.action_space.sample())
    env.close()
    env.close()
    raw = SocialNavEnv("hallway", scenario_overrides=SMALL)
    with pytest.raises(RuntimeError, match="reset"):
        raw.step(np.zeros(2, dtype=np.float32))
    raw.reset(seed=0)
    raw.close()
    raw.close()
    with pytest.raises(RuntimeError, match="closed"):
        raw.step(np.zeros(2, dtype=np.float32))


# ------------------------------------------------------------------------------ scripted outcomes


def test_drive_straight_into_a_wall_is_an_obstacle_collision():
    env = make("usan/Hallway-v0", {"layout": {"walkers": 0, "width": [2.0, 2.0]},
                                   "task": {"max_episode_steps": 200}})
    limits = env.unwrapped.limits

    def turn_left_then_straight(obs):
        yaw = env.unwrapped._pose[2]
        if abs(yaw - math.pi / 2) > 0.05:  # rotate in place to face the left wall
            return limits.normalize(0.0, float(np.clip(3.0 * (math.pi / 2 - yaw), -1.5, 1.5)))
        return limits.normalize(limits.v_max, 0.0)

    try:
        _, info, steps = drive(env, turn_left_then_straight, 200)
        assert info["outcome"] == "collision_obstacle"
        assert info["episode_metrics"]["collision_obstacle"] == 1.0 and info["episode_metrics"]["success"] == 0.0
        assert info["rewards"]["collision"] < 0
        # The robot stopped touching the wall: centre within a radius (+ one step) of the wall face.
        layout = env.unwrapped.layout
        y_face = layout.corridors[0].width / 2
        assert y_face - env.unwrapped._pose[1] <= limits.radius + limits.v_max * limits.dt
    finally:
        env.close()


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_drive_at_group_centre_collides(seed):
    env = make("usan/JoinGroup-v0", {"task": {"max_episode_steps": 300}})
    limits = env.unwrapped.limits
    try:
        env.reset(seed=seed)
        inner = env.unwrapped
        center = inner.layout.groups[0].center
        # The start faces the group centre; the goal observation is the centre.
        start_yaw = inner._pose[2]
        to_center = center - inner._pose[:2]
        assert math.isclose(start_yaw, math.atan2(to_center[1], to_center[0]), abs_tol=1e-9)
        np.testing.assert_allclose(inner.layout.waypoints[-1], center)
        info = {}
        for _ in range(300):
            _, _, terminated, truncated, info = env.step(limits.normalize(limits.v_max, 0.0))
            if terminated or truncated:
                break
        assert info["outcome"] in ("collision_human", "collision_obstacle")
    finally:
        env.close()


def test_robot_touching_a_person_is_a_human_collision():
    env = make("usan/JoinGroup-v0")
    try:
        env.reset(seed=0)
        inner = env.unwrapped
        person = inner.crowd.positions[0].copy()
        inner._pose = np.array([person[0], person[1], 0.0])
        inner.world.set_robot_pose(inner._pose)
        assert inner.world.robot_contacts() == (True, False)
        _, reward, terminated, truncated, info = env.step(inner.limits.normalize(0.0, 0.0))
        assert terminated and not truncated
        assert info["outcome"] == "collision_human"
        assert info["episode_metrics"]["collision_human"] == 1.0
        assert info["rewards"]["collision"] == inner.scenario.rewards.collision
    finally:
        env.close()


def test_goal_controller_reaches_the_goal_in_an_empty_hallway():
    env = make("usan/Hallway-v0", {"layout": {"walkers": 0, "length": [12.0, 12.0]},
                                   "task": {"max_episode_steps": 300}}, observe=["goal", "scan"])
    try:
        assert env.unwrapped.scenario.layout.walkers.hi == 0
        _, info, steps = drive(env, goal_controller(env.unwrapped.limits), 300)
        assert len(env.unwrapped.layout.people) == 0
        assert info["outcome"] == "success", info
        assert info["episode_metrics"]["success"] == 1.0
        assert all(isinstance(v, float) and math.isfinite(v) for v in info["episode_metrics"].values())
        assert "min_person_distance" not in info["episode_metrics"]  # nobody there: absent, not inf
        assert "people_disturbance" not in info["episode_metrics"]
        assert info["episode_metrics"]["time_to_goal"] == pytest.approx(steps * 0.1)
        assert info["episode_metrics"]["spl"] > 0.95  # a nearly straight drive: path close to L_ref
        assert info["rewards"]["success"] > 0
        goal = env.unwrapped.layout.waypoints[-1]
        assert np.linalg.norm(env.unwrapped._pose[:2] - goal) <= env.unwrapped.scenario.task.goal_radius
    finally:
        env.close()


def test_the_disturbance_reward_and_metric_sum_what_the_robot_forced_on_people():
    """A robot standing in Other's walkers' way: each step's ``disturbance`` reward is the weight times the
    crowd's forced velocity changes, and the episode metric is their sum."""
    env = make("usan/Other-v0", {"task": {"max_episode_steps": 120}, "rewards": {"disturbance": -0.1}},
               observe=["goal", "scan"])
    try:
        env.reset(seed=3)
        inner = env.unwrapped
        weight, forced = inner.scenario.rewards.disturbance, []
        assert weight == -0.1
        for _ in range(120):
            _, _, terminated, truncated, info = env.step(inner.limits.normalize(0.0, 0.0))
            forced.append(float(inner.state.people_disturbance.sum()))
            assert info["rewards"]["disturbance"] == pytest.approx(weight * forced[-1], rel=1e-12, abs=1e-15)
            if terminated or truncated:
                break
        assert truncated
        assert info["episode_metrics"]["people_disturbance"] == pytest.approx(sum(forced), rel=1e-9)
        assert sum(forced) > 0.3  # its walkers had to keep clear of the robot standing in their way
    finally:
        env.close()
