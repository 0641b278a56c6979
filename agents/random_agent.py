"""A uniformly random policy with the Stable-Baselines3 ``predict`` signature (a smoke-test baseline)."""

from __future__ import annotations

from typing import Any

import numpy as np

from usan_gym.agent import BaseAgent


class RandomAgent(BaseAgent):
    """Samples actions uniformly from [-1, 1]^2 with its own seeded generator.

    Args:
        seed: Seed of the agent's generator (same seed, same actions).
    """

    def __init__(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def seed(self, seed: int) -> None:
        """Reseed the generator (the evaluation reseeds per episode for reproducible rows)."""
        self.rng = np.random.default_rng(seed)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]:
        """Return a random normalized action (v, omega) and the unchanged state."""
        return self.rng.uniform(-1.0, 1.0, 2).astype(np.float32), state
