"""SB3 callbacks of the training loop: social metrics to TensorBoard, NPZ checkpoints, a wall-clock stop.

Imports stable-baselines3 at its top: only training code imports this module (docs/architecture.md,
"Baselines").
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from usan_gym.agents.sb3 import save_vecnormalize_npz


class SocialMetricsCallback(BaseCallback):
    """Logs the social metrics of each finished episode to TensorBoard and keeps one row per episode.

    An episode ends where SB3's ``Monitor`` writes ``info["episode"]`` (``r`` return, ``l`` length); the
    env's social metrics are beside it in ``info["episode_metrics"]``. Each finite metric goes to
    ``social/<metric>`` (means over the episodes of each logging interval).

    Attributes:
        episodes: One row per finished episode: ``timesteps`` (env steps so far), ``r``, ``l``,
            ``outcome``, ``scenario``.
    """

    def __init__(self) -> None:
        super().__init__()
        self.episodes: list[dict[str, Any]] = []

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            monitor = info.get("episode")
            if not monitor:
                continue
            for key, value in info.get("episode_metrics", {}).items():
                if isinstance(value, (int, float)) and math.isfinite(value):
                    self.logger.record_mean(f"social/{key}", float(value))
            self.episodes.append({"timesteps": int(self.num_timesteps), "r": float(monitor["r"]),
                                  "l": int(monitor["l"]), "outcome": info.get("outcome", ""),
                                  "scenario": info.get("scenario", "")})
        return True


class NpzCheckpointCallback(CheckpointCallback):
    """``CheckpointCallback`` that writes VecNormalize statistics as NPZ (no pickle) beside each zip."""

    def _on_step(self) -> bool:
        keep = super()._on_step()
        vecnormalize = self.model.get_vec_normalize_env()
        if self.n_calls % self.save_freq == 0 and vecnormalize is not None:
            zip_path = Path(self._checkpoint_path(extension="zip"))
            save_vecnormalize_npz(vecnormalize, zip_path.with_suffix(".vecnormalize.npz"))
        return keep


class StopAfterSeconds(BaseCallback):
    """Stops training after ``seconds`` of wall-clock; counts the env steps taken meanwhile.

    Args:
        seconds: Wall-clock budget from the start of ``learn`` [s].

    Attributes:
        start_steps: ``model.num_timesteps`` when training started.
        elapsed: Wall-clock seconds from the start to the last step [s].
    """

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds
        self.start = 0.0
        self.start_steps = 0
        self.elapsed = 0.0

    def _on_training_start(self) -> None:
        self.start, self.start_steps = time.perf_counter(), int(self.model.num_timesteps)

    def _on_step(self) -> bool:
        self.elapsed = time.perf_counter() - self.start
        return self.elapsed < self.seconds
