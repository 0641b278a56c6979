"""``usan/MixedContext-v0``: one scenario per episode, drawn from six single-context envs.

A training env for the RL baselines (docs/architecture.md, "Baselines": trained on a mixed-context
env): it holds one :class:`~usan_gym.envs.social_nav_env.SocialNavEnv` per scenario and, at every
reset, draws one of them uniformly from its own ``np_random`` (seeded by ``reset(seed=...)``); the
drawn env is reset with a seed drawn from the same generator, so the same seed gives the same scenario
and the same episode. The inner seeds are drawn from :data:`usan_gym.seeds.DATA` (the mixed env is the
RL training env: its worlds are never development or evaluation worlds). ``step``, ``render`` and
``close`` go to the drawn env; ``info["scenario"]`` names it. Every inner env must have the same
observation and action spaces (checked at construction).

Attributes of the drawn env that this class does not define (``limits``, ``state``, ``layout``,
``world``, ``robot_camera``, ...) are read from it, so code written for ``SocialNavEnv.unwrapped`` works.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from usan_gym.seeds import DATA

from .social_nav_env import SocialNavEnv

#: The scenarios of the mixed env, in the order of the draw (index = ``integers(len(...))``).
MIXED_SCENARIOS: tuple[str, ...] = ("hallway", "art_gallery", "vending_machine", "join_group", "join_queue", "other")



class MixedContextEnv(gym.Env):
    """Socially-aware navigation in a scenario drawn per episode.

    Args:
        scenarios: Shipped scenario names (or YAML paths) to draw from; at least one, no repeats.
        render_mode: None, "rgb_array" or "human" (passed to every inner env).
        observe: Observation keys (passed to every inner env).
        scenario_overrides: Nested mapping merged over every scenario (e.g. smaller sensors).

    Raises:
        ValueError: Empty or repeated ``scenarios``, or inner envs whose spaces differ.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, scenarios: Sequence[str] = MIXED_SCENARIOS, render_mode: str | None = None,
                 observe: Sequence[str] | None = None,
                 scenario_overrides: Mapping[str, Any] | None = None) -> None:
        super().__init__()
        names = tuple(scenarios)
        if not names or len(set(names)) != len(names):
            raise ValueError(f"scenarios must be a non-empty list without repeats, got {list(names)}")
        self._envs: list[SocialNavEnv] = []
        self._closed = False
        try:
            for name in names:
                self._envs.append(SocialNavEnv(name, render_mode=render_mode, observe=observe,
                                               scenario_overrides=scenario_overrides))
            self._check_spaces(names)
        except BaseException:
            self.close()
            raise
        self.scenarios = names
        self.render_mode = render_mode
        first = self._envs[0]
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        self.metadata = {**self.metadata, "render_fps": first.metadata["render_fps"]}
        self._active = 0
        self._started = False

    def _check_spaces(self, names: tuple[str, ...]) -> None:
        """Raise ``ValueError`` naming the first scenario whose spaces differ from the first one's."""
        ref = self._envs[0]
        for name, env in zip(names[1:], self._envs[1:], strict=True):
            if env.observation_space != ref.observation_space or env.action_space != ref.action_space:
                raise ValueError(f"scenario {name!r} has spaces {env.observation_space}, {env.action_space}; "
                                 f"{names[0]!r} has {ref.observation_space}, {ref.action_space}")

    # ----------------------------------------------------------------------------- episode
    @property
    def active(self) -> SocialNavEnv:
        """The inner env of the current episode (the first one before any reset)."""
        return self._envs[self._active]

    @property
    def scenario_name(self) -> str:
        """Name of the current episode's scenario."""
        return self.scenarios[self._active]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        """Draw a scenario k ~ U{0..n-1} and an inner seed ~ U(data seed set) from ``np_random``; reset it."""
        super().reset(seed=seed)
        if self._closed:
            raise RuntimeError("this environment is closed")
        self._active = int(self.np_random.integers(len(self._envs)))
        inner_seed = int(self.np_random.integers(DATA.start, DATA.stop))
        obs, info = self.active.reset(seed=inner_seed, options=options)
        self._started = True
        return obs, self._tag(info)

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        """One control period of the current scenario (see ``SocialNavEnv.step``)."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        obs, reward, terminated, truncated, info = self.active.step(action)
        return obs, reward, terminated, truncated, self._tag(info)

    def _tag(self, info: dict[str, Any]) -> dict[str, Any]:
        info["scenario"] = self.scenario_name
        return info

    def render(self) -> np.ndarray | None:
        """The current scenario's top-down picture (see ``SocialNavEnv.render``)."""
        return self.active.render()

    def close(self) -> None:
        """Close every inner env; safe to call more than once."""
        if self._closed:
            return
        self._closed = True
        for env in self._envs:
            env.close()
        super().close()

    def __getattr__(self, name: str) -> Any:
        # Only called for attributes not found normally: read them from the current scenario's env.
        envs = self.__dict__.get("_envs")
        if name.startswith("__") or not envs:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(envs[self.__dict__.get("_active", 0)], name)
