"""The seed sets are disjoint, and whatever makes training data refuses evaluation seeds."""

from __future__ import annotations

import gymnasium as gym
import pytest

import usan_gym  # noqa: F401 - registers the envs
from usan_gym.seeds import DATA, DEVELOPMENT, EVALUATION, SEED_SETS, check_not_evaluation, seed_set_of


def test_seed_sets_are_disjoint_and_ordered() -> None:
    ranges = sorted((s.start, s.stop) for s in SEED_SETS)
    assert all(stop <= next_start for (_, stop), (next_start, _) in zip(ranges, ranges[1:], strict=False))
    assert seed_set_of(0) is DEVELOPMENT and seed_set_of(EVALUATION.start) is EVALUATION
    assert seed_set_of(DATA.start + 7) is DATA and seed_set_of(DEVELOPMENT.stop - 1) is DEVELOPMENT


def test_evaluation_seeds_are_refused_by_name() -> None:
    check_not_evaluation([0, 5, DATA.start], "a dataset")
    with pytest.raises(ValueError, match="a dataset: seed 1000003 is an evaluation seed"):
        check_not_evaluation([1, EVALUATION.start + 3], "a dataset")
    with pytest.raises(ValueError, match="outside the data seed set"):
        DATA.seed(DATA.stop - DATA.start)


def test_the_mixed_training_env_draws_its_worlds_from_the_data_set() -> None:
    env = gym.make("usan/MixedContext-v0", observe=["goal", "velocity"])
    base = env.unwrapped
    seen: list[int] = []
    for inner in base._envs:
        original = inner.reset

        def recording_reset(*, seed=None, options=None, _original=original):  # noqa: ANN001, ANN202
            seen.append(seed)
            return _original(seed=seed, options=options)

        inner.reset = recording_reset
    try:
        for seed in range(8):
            env.reset(seed=seed)
    finally:
        env.close()
    assert len(seen) == 8 and all(s in DATA for s in seen)
