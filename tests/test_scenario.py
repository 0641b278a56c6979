from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from usan_gym.registration import SCENARIOS
from usan_gym.scenario import (
    HallwayLayout,
    IntRange,
    Range,
    ScenarioError,
    load_scenario,
    scenario_from_mapping,
    scenario_names,
)


def test_every_registered_scenario_loads() -> None:
    assert sorted(SCENARIOS.values()) == scenario_names()
    for name in scenario_names():
        s = load_scenario(name)
        assert s.name == name


def test_ranges_and_defaults() -> None:
    s = load_scenario("hallway")
    assert isinstance(s.layout, HallwayLayout)
    assert s.layout.width == Range(2.0, 3.0)
    assert s.layout.walkers == IntRange(1, 1)
    assert s.sensors.laser.beams == 271 and s.sensors.camera.width == 64


def _write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


BASE = {"name": "t", "description": "d", "layout": {"kind": "hallway"}}


@pytest.mark.parametrize(
    ("patch", "field", "words"),
    [
        ({"layout": {"kind": "hallway", "lenght": [1, 2]}}, "layout.lenght", "unknown key"),
        ({"layout": {"kind": "hallway", "width": "wide"}}, "layout.width", "range"),
        ({"layout": {"kind": "hallway", "walkers": -1}}, "layout.walkers", "negative"),
        ({"layout": {"kind": "hallway", "width": [3.0, 2.0]}}, "layout.width", "inverted"),
        ({"layout": {"kind": "hallway", "walkers": [3, 1]}}, "layout.walkers", "inverted"),
        ({"layout": {"kind": "castle"}}, "layout.kind", "must be one of"),
        ({"sensors": {"laser": {"beams": 2.5}}}, "sensors.laser.beams", "integer"),
        ({"sensors": {"laser": {"beams": 0}}}, "sensors.laser.beams", "positive"),
        ({"sensors": {"tracker": {"miss_prob": 1.5}}}, "sensors.tracker.miss_prob", "probability"),
        ({"sensors": {"observe": ["image", "lidar"]}}, "sensors.observe", "unknown observation"),
        ({"robot": {"v_min": 1.0, "v_max": 0.5}}, "robot.v_min", "below v_max"),
        ({"task": {"max_episode_steps": 0}}, "task.max_episode_steps", "positive"),
        ({"rewards": {"progress": True}}, "rewards.progress", "number"),
        ({"appearance": {"palette": ["sepia"]}}, "appearance.palette", "unknown values"),
        ({"wat": 1}, "wat", "unknown key"),
    ],
)
def test_bad_values_name_field_and_file(tmp_path: Path, patch: dict, field: str, words: str) -> None:
    path = _write(tmp_path, {**BASE, **patch})
    with pytest.raises(ValueError) as err:
        load_scenario(path)
    message = str(err.value)
    assert f"'{field}'" in message and str(path) in message and words in message


def test_missing_required_field_and_bad_yaml(tmp_path: Path) -> None:
    path = _write(tmp_path, {"name": "x"})
    with pytest.raises(ScenarioError, match="description|layout"):
        load_scenario(path)
    path.write_text("name: [unclosed")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(path)


def test_overrides_go_through_the_same_validation() -> None:
    s = load_scenario("hallway", {"layout": {"width": [2.5, 2.5]}, "task": {"max_episode_steps": 10}})
    assert s.layout.width == Range(2.5, 2.5) and s.task.max_episode_steps == 10
    assert s.layout.length == Range(12.0, 16.0)  # untouched keys survive the nested merge
    with pytest.raises(ValueError, match=r"scenario_overrides.*'layout.width'.*inverted"):
        load_scenario("hallway", {"layout": {"width": [3, 2]}})


def test_unknown_scenario_name() -> None:
    with pytest.raises(FileNotFoundError, match="hallway"):
        load_scenario("no_such_scenario")


def test_scenario_is_frozen() -> None:
    s = scenario_from_mapping(BASE)
    with pytest.raises(AttributeError):
        s.name = "other"  # type: ignore[misc]
