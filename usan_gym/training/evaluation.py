"""Final evaluation of an exported SB3 policy: deterministic episodes on held-out seeds.

The policy is loaded back from its files (as a user would), so the evaluation also checks the export.
The social metrics are the env's ``info["episode_metrics"]`` at each episode's end, as the episode
runner records them (docs/architecture.md, "Metrics" and "Seeds").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usan_gym.agents.sb3 import Sb3Agent
from usan_gym.agents.social_goal_feature import SOCIAL_GOAL_KEY
from usan_gym.experiments.runner import EpisodeRecord, run_episode
from usan_gym.training.vec_env import make_env

#: Seeds of the final evaluation episodes: FINAL_EVAL_SEED + k (never used by training resets).
FINAL_EVAL_SEED = 100_000


def _rates(records: Sequence[EpisodeRecord]) -> dict[str, float]:
    """Success and collision fractions of some episodes."""
    outcomes = np.array([r.outcome for r in records], dtype=str)
    return {"success_rate": float(np.mean(outcomes == "success")),
            "collision_rate": float(np.mean(np.char.startswith(outcomes, "collision")))}


def _per_scenario(records: Sequence[EpisodeRecord], scenarios: Sequence[str | None]) -> dict[str, Any]:
    """Episodes, success and collision rates per scenario (the mixed env draws one per episode)."""
    names = sorted({s for s in scenarios if s})
    return {s: {"episodes": sum(x == s for x in scenarios),
                **_rates([r for r, x in zip(records, scenarios, strict=True) if x == s])} for s in names}


def evaluate_policy_file(policy_json: Path, env_id: str, episodes: int, observe: Sequence[str] | None,
                         overrides: Mapping[str, Any] | None, seed: int = FINAL_EVAL_SEED,
                         env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Deterministic episodes of an exported policy (loaded back from its files) on seeds seed .. seed+n-1.

    Args:
        policy_json: The exported ``<name>.json``.
        env_id: The env id.
        episodes: Number of episodes.
        observe: Observation keys of the env (those the policy was trained on).
        overrides: Scenario overrides (as in training).
        seed: First reset seed.
        env_kwargs: More ``gym.make`` arguments (as in training). The policy computes a ``social_goal``
            observation itself (:class:`~usan_gym.agents.sb3.Sb3Agent`), so the env is not wrapped.

    Returns:
        ``episodes``, ``seeds``, ``success_rate``, ``collision_rate``, ``timeout_rate``, ``mean_return``,
        ``metrics`` (means of ``info["episode_metrics"]``) and, for the mixed env, ``per_scenario`` rates.
    """
    agent = Sb3Agent.load(policy_json)
    env = make_env(env_id, [k for k in observe if k != SOCIAL_GOAL_KEY] if observe is not None else None, overrides,
                   monitor=False, env_kwargs=env_kwargs)
    records, scenarios = [], []
    try:
        for k in range(episodes):
            records.append(run_episode(env, agent, env_id, agent.algo, seed + k))
            scenarios.append(getattr(env.unwrapped, "scenario_name", None))
    finally:
        env.close()
    names = sorted({k for r in records for k in r.metrics})
    result: dict[str, Any] = {
        "episodes": episodes, "seeds": [seed, seed + episodes - 1], **_rates(records),
        "timeout_rate": float(np.mean([r.outcome == "timeout" for r in records])),
        "mean_return": float(np.mean([r.total_reward for r in records])),
        "metrics": {n: float(np.mean([r.metrics[n] for r in records if n in r.metrics])) for n in names},
    }
    if any(scenarios):
        result["per_scenario"] = _per_scenario(records, scenarios)
    return result
