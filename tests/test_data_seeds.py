"""Worlds apart: every world or generator that makes training data is a data seed, never an evaluation seed."""

from __future__ import annotations

import pytest

from usan_gym.datasets.drive_frames import DRIVE_ENVS, MAX_EPISODES, drive_seed
from usan_gym.datasets.formations import MAX_SEED as FORMATION_MAX_SEED
from usan_gym.datasets.formations import formation_seed
from usan_gym.datasets.images import MAX_SEED, RESETS_PER_SOURCE, SOURCE_SCENARIOS, SPLITS, reset_seed
from usan_gym.experiments.perception import DRIVERS
from usan_gym.seeds import DATA, DEVELOPMENT, EVALUATION


def _ranges() -> dict[str, tuple[int, int]]:
    """(first, last) seed of every data generator, by name."""
    out = {f"images/{s}": (reset_seed(s, 0, 0, 0), reset_seed(s, MAX_SEED, len(SOURCE_SCENARIOS) - 1,
                                                                 RESETS_PER_SOURCE - 1)) for s in SPLITS}
    out["drive"] = (drive_seed(0, DRIVERS[0], DRIVE_ENVS[0], 0),
                    drive_seed(999, DRIVERS[-1], DRIVE_ENVS[-1], MAX_EPISODES - 1))
    out["formations"] = (formation_seed(0), formation_seed(FORMATION_MAX_SEED))
    return out


def test_no_training_world_is_an_evaluation_or_development_seed() -> None:
    ranges = _ranges()
    for name, (lo, hi) in ranges.items():
        # Each generator's seeds increase monotonically with its indices, so its range is [lo, hi].
        assert lo in DATA and hi in DATA, name
        assert hi < EVALUATION.start or lo >= EVALUATION.stop, name
        assert hi < DEVELOPMENT.start or lo >= DEVELOPMENT.stop, name
    # ... and the generators never share a world.
    spans = sorted(ranges.values())
    assert all(a[1] < b[0] for a, b in zip(spans, spans[1:], strict=False))


def test_the_generators_refuse_indices_outside_their_range() -> None:
    with pytest.raises(ValueError):
        reset_seed("train", 0, 0, RESETS_PER_SOURCE)
    with pytest.raises(ValueError):
        drive_seed(0, "dwa", DRIVE_ENVS[0], MAX_EPISODES)
    with pytest.raises(ValueError):
        formation_seed(FORMATION_MAX_SEED + 1)
