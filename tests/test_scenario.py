from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pydantic
import pytest
import yaml

import usan_gym  # noqa: F401  (registers the env ids)
from usan_gym.registration import CLAIM_SCENARIOS, SCENARIOS
from usan_gym.scenario import (
    LAYOUT_KINDS,
    HallwayLayout,
    IntRange,
    Range,
    ScenarioError,
    load_scenario,
    scenario_from_mapping,
    scenario_names,
)
from usan_gym.types import RobotLimits


def test_every_registered_scenario_loads() -> None:
    assert sorted([*SCENARIOS.values(), *CLAIM_SCENARIOS.values()]) == scenario_names()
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
        ({"sensors": {"laser": {"beams": 0}}}, "sensors.laser.beams", "greater than 0"),
        ({"sensors": {"tracker": {"miss_prob": 1.5}}}, "sensors.tracker.miss_prob", "less than or equal to 1"),
        ({"sensors": {"observe": ["image", "lidar"]}}, "sensors.observe", "unknown observation"),
        ({"robot": {"v_min": 1.0, "v_max": 0.5}}, "robot.v_min", "below v_max"),
        ({"task": {"max_episode_steps": 0}}, "task.max_episode_steps", "greater than 0"),
        ({"rewards": {"progress": True}}, "rewards.progress", "number"),
        ({"rewards": {"disturbance": 0.1}}, "rewards.disturbance", "less than or equal to 0"),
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
    with pytest.raises(ScenarioError, match="invalid YAML"):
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
    with pytest.raises(pydantic.ValidationError, match="frozen"):
        s.name = "other"  # type: ignore[misc]


@pytest.mark.parametrize(
    ("patch", "field", "words"),
    [
        ({"layout": {"width": 2.0}}, "layout.kind", "required key is missing"),
        ({"layout": 3}, "layout", "must be a mapping"),
        ({"sensors": 3}, "sensors", "must be a mapping"),
        ({"layout": {"kind": "hallway", "width": [1.0, 2.0, 3.0]}}, "layout.width", "[lo, hi]"),
        ({"layout": {"kind": "hallway", "width": [0.0, 2.0]}}, "layout.width", "greater than 0"),
        ({"layout": {"kind": "hallway", "width": [1.0, float("nan")]}}, "layout.width.hi", "finite"),
        ({"layout": {"kind": "hallway", "walkers": 1.5}}, "layout.walkers.lo", "integer"),
        ({"layout": {"kind": "home", "room": []}}, "layout.room", "at least 1 item"),
        ({"layout": {"kind": "group", "room_context": "castle"}}, "layout.room_context", "castle"),
        ({"people": {"walker_speed": [-1.0, 1.0]}}, "people.walker_speed", "greater than or equal to 0"),
        ({"sensors": {"camera": {"near": 30.0}}}, "sensors.camera.near", "below far"),
        ({"sensors": {"observe": "image"}}, "sensors.observe", "must be a list"),
        ({"sensors": {"laser": {"fov": float("inf")}}}, "sensors.laser.fov", "finite"),
        ({"sensors": {"detections": {"min_pixels": -1}}}, "sensors.detections.min_pixels", "greater than or equal"),
        ({"people": {"social_force": {"anisotropy": -0.1}}}, "people.social_force.anisotropy", "greater than or"),
        ({"appearance": {"palette": []}}, "appearance.palette", "at least 1 item"),
        ({"appearance": {"texture_styles": ["paisley"]}}, "appearance.texture_styles", "unknown values"),
        ({"task": {"max_episode_steps": "10"}}, "task.max_episode_steps", "integer"),
        ({"physics_substeps": 0}, "physics_substeps", "greater than 0"),
    ],
)
def test_more_bad_values_name_field_and_file(patch: dict, field: str, words: str) -> None:
    with pytest.raises(ScenarioError) as err:
        scenario_from_mapping({**BASE, **patch}, "where.yaml")
    message = str(err.value)
    assert message.startswith("where.yaml: ") and f"'{field}'" in message and words in message


def test_every_error_is_reported_at_once() -> None:
    with pytest.raises(ScenarioError) as err:
        scenario_from_mapping({**BASE, "robot": {"dt": 0}, "task": {"stop_speed": -1}}, "f.yaml")
    assert "'robot.dt'" in str(err.value) and "'task.stop_speed'" in str(err.value)


def test_every_layout_kind_is_picked_by_its_kind() -> None:
    for kind, model in LAYOUT_KINDS.items():
        layout = scenario_from_mapping({**BASE, "layout": {"kind": kind}}).layout
        assert type(layout) is model and layout == model()


def test_range_yaml_forms_and_sampling() -> None:
    s = scenario_from_mapping({**BASE, "layout": {"kind": "hallway", "width": 2, "walkers": [0, 2]}})
    assert s.layout.width == Range(2.0, 2.0) and isinstance(s.layout.width.lo, float)
    assert s.layout.walkers == IntRange(0, 2)
    rng = np.random.default_rng(3)
    state = rng.bit_generator.state
    assert Range(1.5, 1.5).sample(rng) == 1.5 and IntRange(4, 4).sample(rng) == 4
    assert rng.bit_generator.state == state  # a point range draws nothing (the golden rollouts rely on it)
    draws = [Range(1.0, 2.0).sample(rng) for _ in range(200)]
    assert 1.0 <= min(draws) < 1.1 and 1.9 < max(draws) <= 2.0
    counts = {IntRange(1, 3).sample(rng) for _ in range(200)}
    assert counts == {1, 2, 3}
    assert Range(1.0, 3.0).mid == 2.0


def test_ranges_built_in_code_are_validated_too() -> None:
    with pytest.raises(pydantic.ValidationError, match="inverted"):
        Range(2.0, 1.0)
    with pytest.raises(pydantic.ValidationError, match="negative"):
        IntRange(-1, 2)
    corridor = HallwayLayout(length=Range(10.0, 11.0), width=Range(2.0, 2.5))  # as the building's builder does
    assert corridor.length == Range(10.0, 11.0) and corridor.walkers == IntRange(1, 1)


def test_a_scenario_survives_a_dump_and_a_pickle() -> None:
    s = load_scenario("multi_context")
    assert scenario_from_mapping(s.model_dump()) == s
    assert pickle.loads(pickle.dumps(s)) == s
    assert hash(s) == hash(scenario_from_mapping(s.model_dump()))


def test_robot_limits_follow_the_robot_section() -> None:
    s = scenario_from_mapping({**BASE, "robot": {"v_max": 1.2, "dt": 0.05}})
    assert s.limits == RobotLimits(v_max=1.2, dt=0.05)


def test_gym_make_overrides_go_through_the_loader() -> None:
    with pytest.raises(ScenarioError) as err:
        gym.make("usan/Hallway-v0", scenario_overrides={"layout": {"width": [3.0, 2.0]}})
    message = str(err.value)
    assert "hallway.yaml (with scenario_overrides)" in message and "'layout.width'" in message
    assert "inverted" in message


def test_importing_the_package_does_not_load_the_schema() -> None:
    code = "import sys, usan_gym; assert 'pydantic' not in sys.modules; assert usan_gym.Scenario.__name__ == 'Scenario'"
    subprocess.run([sys.executable, "-c", code], check=True)
