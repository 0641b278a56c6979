"""Worlds apart: every world or generator that makes training data is a data seed, never an evaluation seed."""

from __future__ import annotations

from pathlib import Path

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


def _manifest_folders(record: dict) -> list[dict]:
    """Every data folder a shipped CNN record names: its own run's and those of the runs it was fine-tuned from."""
    runs = [record["meta"]["data"], *(step["data"] for step in record.get("init_chain", []))]
    return [folder for data in runs for part in ("train", "val") for folder in data[part]]


def test_the_shipped_cnn_saw_only_data_worlds() -> None:
    import json

    import usan_gym.agents.models as models
    from usan_gym.agents.context_cnn import load_checkpoint

    models_dir = Path(models.__file__).parent
    record = json.loads((models_dir / "context_cnn.json").read_text())
    folders = _manifest_folders(record)
    assert len(folders) >= 4
    for folder in folders:
        lo, hi = folder["seeds"]["min"], folder["seeds"]["max"]
        assert lo in DATA and hi in DATA, folder["folder"]
        assert hi < EVALUATION.start or lo >= EVALUATION.stop, folder["folder"]
    # The record describes the weights that ship: the checkpoint carries the same manifest.
    _, meta = load_checkpoint(models_dir / record["checkpoint"])
    assert meta["data"] == record["meta"]["data"]
