"""The envs of SB3 training: one env in SB3's ``Monitor``, the vectorized envs, VecNormalize.

The env reports its end-of-episode social metrics in ``info["episode_metrics"]``; SB3's plain
``Monitor`` adds its own ``info["episode"]`` (``r`` return, ``l`` length, ``t`` time [s]) beside them, so
no wrapper needs to move either (docs/architecture.md, "Metrics").
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.preprocessing import is_image_space, is_image_space_channels_first
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize, VecTransposeImage

import usan_gym  # noqa: F401 - registers the ids in a fresh subprocess
from usan_gym.agents.social_goal_feature import SocialGoalObservation
from usan_gym.training.hyperparameters import Hyperparameters

#: ``--vec-env`` choices: all envs in subprocesses, or all in this process.
VEC_ENVS: tuple[str, ...] = ("subproc", "dummy")


def make_env(env_id: str, observe: Sequence[str] | None = None,
             scenario_overrides: Mapping[str, Any] | None = None, monitor: bool = True,
             env_kwargs: Mapping[str, Any] | None = None, social_goal: bool = False) -> gym.Env:
    """One training env: ``gym.make`` with the observation keys and overrides, in SB3's ``Monitor``.

    Args:
        env_id: A registered usan-gym id.
        observe: Observation keys (default: the env's).
        scenario_overrides: Merged over the env's scenario.
        monitor: Wrap in ``Monitor`` (episode return, length and time in ``info["episode"]``).
        env_kwargs: More ``gym.make`` arguments (e.g. ``scenarios`` of the mixed env).
        social_goal: Add USAN's perceived social goal to the observations
            (:class:`~usan_gym.agents.social_goal_feature.SocialGoalObservation`).
    """
    kwargs: dict[str, Any] = dict(env_kwargs or {})
    if observe is not None:
        kwargs["observe"] = list(observe)
    if scenario_overrides:
        kwargs["scenario_overrides"] = dict(scenario_overrides)
    env = gym.make(env_id, **kwargs)
    if social_goal:
        env = SocialGoalObservation(env)
    return Monitor(env) if monitor else env


def _env_factory(env_id: str, observe: Sequence[str] | None, overrides: Mapping[str, Any] | None,
                 env_kwargs: Mapping[str, Any] | None, social_goal: bool) -> Callable[[], gym.Env]:
    """A picklable maker of one monitored env (for ``SubprocVecEnv``)."""
    return functools.partial(make_env, env_id, None if observe is None else tuple(observe),
                             None if not overrides else dict(overrides), True, dict(env_kwargs or {}), social_goal)


def vec_env_name(vec_env: str, n_envs: int) -> str:
    """The SB3 class ``make_vec_env`` uses: ``SubprocVecEnv`` for ``subproc`` with several envs."""
    return "SubprocVecEnv" if vec_env == "subproc" and n_envs > 1 else "DummyVecEnv"


def make_vec_env(env_id: str, n_envs: int, observe: Sequence[str] | None, overrides: Mapping[str, Any] | None,
                 vec_env: str = "subproc", env_kwargs: Mapping[str, Any] | None = None,
                 social_goal: bool = False) -> VecEnv:
    """``n_envs`` monitored envs: in subprocesses (``subproc``, more than one env) or in this process.

    Args:
        env_id: A registered usan-gym id.
        n_envs: Number of envs.
        observe: Observation keys (default: the env's).
        overrides: Scenario overrides.
        vec_env: One of :data:`VEC_ENVS`.
        env_kwargs: More ``gym.make`` arguments.
        social_goal: Add the perceived social goal to the observations (see :func:`make_env`).
    """
    if vec_env not in VEC_ENVS:
        raise ValueError(f"unknown vec_env {vec_env!r}; choose one of {list(VEC_ENVS)}")
    fns = [_env_factory(env_id, observe, overrides, env_kwargs, social_goal) for _ in range(n_envs)]
    return SubprocVecEnv(fns) if vec_env_name(vec_env, n_envs) == "SubprocVecEnv" else DummyVecEnv(fns)


def wrap_normalize(venv: VecEnv, hp: Hyperparameters, training: bool) -> VecEnv:
    """``VecNormalize`` over ``venv`` when the config asks for it (rewards only outside training).

    Args:
        venv: The vectorized envs.
        hp: The run's hyperparameters (``normalize``, ``norm_obs_keys``, ``norm_reward``, ``clip_obs``, and
            ``gamma``, the discount of the return whose scale normalizes the rewards).
        training: Training env (statistics updated, rewards normalized) or evaluation env.
    """
    settings = hp.settings
    if not settings.normalize:
        return venv
    keys = list(settings.norm_obs_keys)
    return VecNormalize(venv, training=training, norm_obs=bool(keys), norm_reward=training and settings.norm_reward,
                        norm_obs_keys=keys or None, clip_obs=float(settings.clip_obs), gamma=hp.gamma)


def transpose_images(venv: VecEnv) -> VecEnv:
    """``VecTransposeImage`` over ``venv`` when it has a channel-last image, as SB3 wraps the training env.

    The evaluation env must be wrapped the same way to sync VecNormalize statistics.
    """
    subspaces = venv.observation_space.spaces.values()
    if any(is_image_space(s) and not is_image_space_channels_first(s) for s in subspaces):
        return VecTransposeImage(venv)
    return venv


def restore_vecnormalize(arrays: Mapping[str, np.ndarray], vecnormalize: VecNormalize) -> None:
    """Put statistics read by :func:`usan_gym.agents.sb3.load_vecnormalize_npz` back into ``vecnormalize``."""
    vecnormalize.ret_rms.mean, vecnormalize.ret_rms.var = arrays["ret_mean"], arrays["ret_var"]
    vecnormalize.ret_rms.count = float(arrays["ret_count"])
    for key in [str(k) for k in arrays["obs_keys"]]:
        rms = vecnormalize.obs_rms[key]
        rms.mean, rms.var = arrays[f"obs_{key}_mean"], arrays[f"obs_{key}_var"]
        rms.count = float(arrays[f"obs_{key}_count"])
