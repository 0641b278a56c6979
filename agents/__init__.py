"""Agents that act on usan-gym observations with an SB3-like ``predict`` interface.

Names load on first use, so that ``import usan_gym.agents`` stays light (torch only when the CNN is used).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "RandomAgent": "usan_gym.agents.random_agent",
    "FormationClassifier": "usan_gym.agents.formation",
    "group_people": "usan_gym.agents.formation",
    "circularity": "usan_gym.agents.formation",
    "linearity": "usan_gym.agents.formation",
    "ObjectTracker": "usan_gym.agents.localization",
    "localize_objects": "usan_gym.agents.localization",
    "ObjectiveSelector": "usan_gym.agents.selector",
    "load_selector_config": "usan_gym.agents.selector",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'usan_gym.agents' has no attribute {name!r}")
