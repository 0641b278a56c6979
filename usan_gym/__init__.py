"""usan-gym: multi-context socially-aware navigation (Gymnasium on PyBullet, USAN agent, RL baselines).

Importing the package registers the environments::

    import gymnasium as gym
    import usan_gym
    env = gym.make("usan/Hallway-v0")
"""

from __future__ import annotations

import importlib
from typing import Any

from usan_gym.registration import SCENARIOS, register_envs
from usan_gym.scenario import Scenario, load_scenario
from usan_gym.types import Context, RobotLimits

__version__ = "0.1.0"

#: Every registered environment id.
ENV_IDS: tuple[str, ...] = register_envs()

__all__ = ["ENV_IDS", "SCENARIOS", "Context", "RobotLimits", "Scenario", "__version__", "agents", "envs",
           "load_scenario"]


def __getattr__(name: str) -> Any:
    # Subpackages load on first use: `usan_gym.agents` pulls in torch, which plain env users don't need.
    if name in ("agents", "envs"):
        return importlib.import_module(f"usan_gym.{name}")
    raise AttributeError(f"module 'usan_gym' has no attribute {name!r}")
