"""Training loops: the SB3 baselines (:mod:`.sb3`), the context CNN and the formation SVM.

The SB3 names below load on first use (``training.train``), so that importing the package, and the
``usan-gym`` command line that does, do not import stable-baselines3 (about 0.2 s beside torch).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "TrainConfig": "usan_gym.training.sb3",
    "TrainResult": "usan_gym.training.sb3",
    "train": "usan_gym.training.sb3",
    "bench_train": "usan_gym.training.sb3",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'usan_gym.training' has no attribute {name!r}")
