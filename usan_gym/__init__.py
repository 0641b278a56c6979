"""usan-gym: multi-context socially-aware navigation (Gymnasium on PyBullet, USAN agent, RL baselines).

Importing the package registers the environments::

    import gymnasium as gym
    import usan_gym
    env = gym.make("usan/Hallway-v0")
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from usan_gym.registration import CLAIM_SCENARIOS, SCENARIOS, register_envs
from usan_gym.types import Context, RobotLimits

if TYPE_CHECKING:
    from usan_gym.scenario import Scenario, load_scenario

__version__ = "0.1.0"

#: The paper's environment ids (every context, the building tour, the mixed-context training env).
ENV_IDS: tuple[str, ...] = register_envs()
#: The scenario families of the study's claim test (registered too; see ``registration.CLAIM_SCENARIOS``).
CLAIM_ENV_IDS: tuple[str, ...] = tuple(CLAIM_SCENARIOS)

__all__ = ["CLAIM_ENV_IDS", "ENV_IDS", "SCENARIOS", "Context", "RobotLimits", "Scenario", "__version__", "agents",
           "envs", "load_scenario"]

#: Subpackages and names loaded on first use: ``agents`` pulls in torch, and the scenario schema pulls in
#: pydantic (about 0.1 s), neither of which registering the env ids needs.
_SUBPACKAGES: tuple[str, ...] = ("agents", "envs")
_LAZY_NAMES: dict[str, str] = {"Scenario": "usan_gym.scenario", "load_scenario": "usan_gym.scenario"}


def __getattr__(name: str) -> Any:
    if name in _SUBPACKAGES:
        return importlib.import_module(f"usan_gym.{name}")
    if name in _LAZY_NAMES:
        return getattr(importlib.import_module(_LAZY_NAMES[name]), name)
    raise AttributeError(f"module 'usan_gym' has no attribute {name!r}")
