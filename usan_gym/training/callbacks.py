"""SB3 callbacks of the training loop: social metrics to TensorBoard, NPZ checkpoints, a wall-clock stop.

Imports stable-baselines3 at its top: only training code imports this module (docs/architecture.md,
"Baselines").
"""

from __future__ import annotations

import json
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
    """``CheckpointCallback`` that also writes, beside each zip, what a resumed run needs to continue.

    * ``<zip stem>.vecnormalize.npz``: the VecNormalize statistics (no pickle), when there are any;
    * ``<zip stem>.episodes.json``: the training episodes so far (``social.episodes``, with those of the
      runs it resumed) and the wall-clock seconds spent, so that the final card's learning curve and
      speed cover the whole run, not only its last part (:func:`read_run_history`).

    Args:
        save_freq: As ``CheckpointCallback`` (calls of the callback).
        save_path: Folder of the checkpoints.
        name_prefix: Stem prefix of the files.
        social: The run's social-metrics callback (its episodes are saved).
        history: The episodes and wall-clock of the runs before this one (a resumed run), or None.
    """

    def __init__(self, save_freq: int, save_path: str, name_prefix: str, social: SocialMetricsCallback,
                 history: dict[str, Any] | None = None) -> None:
        super().__init__(save_freq, save_path, name_prefix=name_prefix)
        self.social = social
        self.history = history or {"episodes": [], "wall_clock_s": 0.0}
        self.started = time.perf_counter()

    def _on_step(self) -> bool:
        keep = super()._on_step()
        if self.n_calls % self.save_freq == 0:
            zip_path = Path(self._checkpoint_path(extension="zip"))
            vecnormalize = self.model.get_vec_normalize_env()
            if vecnormalize is not None:
                save_vecnormalize_npz(vecnormalize, zip_path.with_suffix(".vecnormalize.npz"))
            record = {"episodes": self.social.episodes,
                      "wall_clock_s": round(time.perf_counter() - self.started, 1)}
            zip_path.with_suffix(".episodes.json").write_text(json.dumps(record) + "\n")
        return keep


def read_run_history(checkpoint: Path) -> dict[str, Any]:
    """The episodes and wall-clock saved beside a checkpoint zip (empty when the file is missing).

    Raises:
        ValueError: A history file that is not the JSON :class:`NpzCheckpointCallback` writes.
    """
    path = Path(checkpoint).with_suffix(".episodes.json")
    if not path.is_file():
        return {"episodes": [], "wall_clock_s": 0.0}
    try:
        data = json.loads(path.read_text())
        episodes, wall = list(data["episodes"]), float(data["wall_clock_s"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{path}: not a run history written by the trainer: {err}") from err
    return {"episodes": episodes, "wall_clock_s": wall}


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
