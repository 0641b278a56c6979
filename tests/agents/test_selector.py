from __future__ import annotations

from importlib import resources

import pytest
import yaml

from usan_gym.agents.selector import ObjectiveSelector, load_selector_config, selector_config_from_mapping
from usan_gym.agents.usan_config import UsanConfig
from usan_gym.config import ConfigError
from usan_gym.types import VISUAL_CONTEXTS, Context

KNOWN = ("goal", "path", "obstacle", "personal_space", "activity_space", "right_side", "o_space", "social_goal")


def _shipped() -> dict:
    return yaml.safe_load(resources.files("usan_gym.configs.agents").joinpath("usan.yaml").read_text())


def _selector(**kw) -> ObjectiveSelector:
    return ObjectiveSelector(selector_config_from_mapping(_shipped(), KNOWN, "usan.yaml"), **kw)


def test_design_table() -> None:
    sel = _selector()
    assert sel.select(Context.HALLWAY, 0.9).objectives == ("goal", "path", "obstacle", "personal_space", "right_side")
    assert set(sel.select(Context.ART_GALLERY, 0.9).objectives) >= {"personal_space", "activity_space"}
    assert "activity_space" in sel.select(Context.VENDING_MACHINE, 0.9).objectives
    group = sel.select(Context.OTHER, 0.9, Context.O_FORMATION, has_social_goal=True).objectives
    assert {"o_space", "social_goal", "personal_space"} <= set(group)
    queue = sel.select(Context.VENDING_MACHINE, 0.9, Context.QUEUE, has_social_goal=True)
    assert {"social_goal", "activity_space"} <= set(queue.objectives)


def test_low_confidence_falls_back_to_other_and_no_social_goal_without_one() -> None:
    sel = _selector()
    s = sel.select(Context.HALLWAY, 0.3)
    assert s.visual_context is Context.OTHER and "right_side" not in s.objectives
    assert "social_goal" not in sel.select(Context.OTHER, 0.9, Context.O_FORMATION).objectives


def test_the_selector_keeps_no_context_of_its_own() -> None:
    """Holding a room's context is the context filter's job: the selector follows the (filtered) input."""
    sel = _selector()
    assert sel.select(Context.ART_GALLERY, 0.9).visual_context is Context.ART_GALLERY
    assert sel.select(Context.OTHER, 0.9).visual_context is Context.OTHER
    assert sel.select(Context.HALLWAY, 0.2).visual_context is Context.OTHER
    data = _shipped()
    data["thresholds"]["fallback_hold"] = 3  # the old mechanism is gone: a clear error, not a silent no-op
    with pytest.raises(ConfigError, match="fallback_hold"):
        selector_config_from_mapping(data, KNOWN, "usan.yaml")


def test_a_sensed_activity_zone_adds_its_objectives_in_any_room() -> None:
    sel = _selector()
    assert "activity_space" not in sel.select(Context.HALLWAY, 0.9).objectives
    with_zone = sel.select(Context.HALLWAY, 0.9, has_activity_zone=True).objectives
    assert {"activity_space", "right_side"} <= set(with_zone)
    assert with_zone.count("activity_space") == 1
    assert sel.select(Context.ART_GALLERY, 0.9, has_activity_zone=True).objectives.count("activity_space") == 1
    data = _shipped()
    data["activity_zone"] = ["no_such_objective"]
    with pytest.raises(ValueError, match="activity_zone"):
        selector_config_from_mapping(data, KNOWN, "usan.yaml")


def test_all_objectives_ablation() -> None:
    s = _selector(mode="all_objectives").select(Context.OTHER, 0.9, has_social_goal=True)
    assert set(s.objectives) == set(KNOWN)


def test_no_social_ablation_keeps_only_the_always_row() -> None:
    sel = _selector(mode="no_social")
    for visual in VISUAL_CONTEXTS:
        s = sel.select(visual, 0.9, Context.QUEUE, has_social_goal=True, has_activity_zone=True)
        assert s.objectives == ("goal", "path", "obstacle")


def test_fixed_ablation_is_the_other_row_whatever_is_sensed() -> None:
    sel, paper = _selector(mode="fixed"), _selector()
    other = paper.select(Context.OTHER, 0.9).objectives
    for visual in VISUAL_CONTEXTS:
        s = sel.select(visual, 0.9, Context.O_FORMATION, has_social_goal=True, has_activity_zone=True)
        assert s.objectives == other and s.group_context is None
    assert paper.select(Context.HALLWAY, 0.9).objectives != other  # the fixed set does differ somewhere


def test_shuffled_ablation_selects_for_a_wrong_context_drawn_per_episode() -> None:
    sel, paper = _selector(mode="shuffled"), _selector()
    maps = []
    for seed in range(12):
        sel.seed(seed)
        used = {v: sel.select(v, 0.9).visual_context for v in VISUAL_CONTEXTS}
        assert all(used[v] is not v for v in VISUAL_CONTEXTS)  # every context wrong
        assert sorted(c.value for c in used.values()) == sorted(c.value for c in VISUAL_CONTEXTS)  # a permutation
        got = sel.select(Context.HALLWAY, 0.9, Context.QUEUE, has_social_goal=True)
        assert got.group_context is Context.O_FORMATION
        assert got.objectives == paper.select(used[Context.HALLWAY], 0.9, Context.O_FORMATION,
                                              has_social_goal=True).objectives
        maps.append(tuple(used.values()))
    sel.seed(3)
    assert tuple(sel.select(v, 0.9).visual_context for v in VISUAL_CONTEXTS) == maps[3]  # same seed, same draw
    assert len(set(maps)) > 1  # episodes differ


def test_unknown_selection_mode_is_refused() -> None:
    with pytest.raises(ValueError, match="selection mode"):
        _selector(mode="random")


@pytest.mark.parametrize(("patch", "field", "words"), [
    ({"contexts": {**_shipped()["contexts"], "hallway": ["walk_fast"]}}, "contexts.hallway", "unknown objectives"),
    ({"contexts": {**_shipped()["contexts"], "moon": ["goal"]}}, "contexts.moon", "unknown context"),
    ({"always": "goal"}, "always", "list"),
    ({"thresholds": {"visual_confidence": -1}}, "thresholds.visual_confidence", "greater than 0"),
    ({"thresholds": {"min_group_size": 2.5}}, "thresholds.min_group_size", "integer"),
    ({"perception": {"cnn_rate": 2}}, "perception.cnn_rate", "unknown key"),
    ({"weights": {"hallway": {"right_side": 0}}}, "weights.hallway.right_side", "greater than 0"),
    ({"weights": {"moon": {"goal": 1.0}}}, "weights.moon", "unknown context"),
    ({"weights": {"default": {"fly": 1.0}}}, "weights.default", "unknown objectives"),
    ({"extra": 1}, "extra", "unknown key"),
    ({"route": {"gap_headings": 7.5}}, "route.gap_headings", "integer"),
    ({"route": {"detour_clearance": True}}, "route.detour_clearance", "number"),
    ({"route": {"lookahed": 2.0}}, "route.lookahed", "unknown key"),
    ({"approach": {"stall_speed": -0.1}}, "approach.stall_speed", "greater than 0"),
    ({"social_goal_filter": {"alpha": 1.5}}, "social_goal_filter.alpha", "less than or equal to 1"),
    ({"object_tracker": {"forget_steps": -1}}, "object_tracker.forget_steps", "greater than or equal to 0"),
    ({"zones": {"attending_distance": "far"}}, "zones.attending_distance", "number"),
    ({"route": {"lookahead": float("inf")}}, "route.lookahead", "finite"),
    ({"context_filter": {"confusion": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}}, "context_filter.confusion", "4 rows of 4"),
    ({"context_filter": {"confusion": [[0, 0, 0, 0]] * 4}}, "context_filter.confusion", "positive sum"),
    ({"context_filter": {"confusion": [[1, -1, 0, 0]] * 4}}, "context_filter.confusion[0][1]", "greater than or equal"),
    ({"context_filter": {"floor": 0.5}}, "context_filter.floor", "less than 0.25"),
    ({"context_filter": {"dwell_time": 0.0}}, "context_filter.dwell_time", "greater than 0"),
    ({"context_filter": {"evidence_weight": 0.0}}, "context_filter.evidence_weight", "greater than 0"),
    ({"context_filter": {"confidence_edges": [0.9]}}, "context_filter.confusion", "need 8"),
    ({"context_filter": {"confidence_edges": [0.9, 0.5], "confusion": [[1] * 12] * 4}},
     "context_filter.confidence_edges", "strictly increasing"),
    ({"context_filter": {"confidence_edges": [1.2], "confusion": [[1] * 8] * 4}},
     "context_filter.confidence_edges", "(0, 1)"),
    ({"context_filter": {"confusion": [[1] * 6] * 4}}, "context_filter.confusion", "4 x B"),
    ({"context_filter": {"confidence_edges": [0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99], "confusion": [[1] * 32] * 4,
                         "floor": 0.05}}, "context_filter.floor", "below 1 / 32"),
    ({"context_filter": {"doorway": {"max_gap": -1.0, "hold": 1.0, "dwell_time": 3.0}}},
     "context_filter.doorway.max_gap", "greater than 0"),
    ({"context_filter": {"doorway": {"max_gap": 1.6, "dwell_time": 3.0}}}, "context_filter.doorway.hold", "required"),
    ({"perception": {"smoothing_window": 5}}, "perception.smoothing_window", "unknown key"),
    ({"planner": {"person_radius": 0.0}}, "planner.person_radius", "greater than 0"),
    ({"planner": {"person_margin": -0.1}}, "planner.person_margin", "greater than or equal to 0"),
    ({"planner": {"radius": 0.3}}, "planner.radius", "unknown key"),
])
def test_bad_table_names_field_and_file(patch: dict, field: str, words: str) -> None:
    with pytest.raises(ValueError) as err:
        selector_config_from_mapping({**_shipped(), **patch}, KNOWN, "my.yaml")
    assert f"'{field}'" in str(err.value) and "my.yaml" in str(err.value) and words in str(err.value)


def test_missing_context() -> None:
    data = _shipped()
    del data["contexts"]["queue"]
    with pytest.raises(ValueError, match="missing contexts"):
        selector_config_from_mapping(data, KNOWN, "x.yaml")


def test_shipped_tuning_sections_are_the_models_defaults() -> None:
    config = load_selector_config()
    for section in ("thresholds", "perception", "zones", "object_tracker", "social_goal_filter", "route", "approach",
                    "planner"):
        value = getattr(config, section)
        assert value == type(value)(), section
    minimal = selector_config_from_mapping({"contexts": _shipped()["contexts"]}, KNOWN, "minimal.yaml")
    assert isinstance(minimal, UsanConfig) and minimal.route == config.route and minimal.always == ()


def test_config_files_name_themselves_in_errors(tmp_path) -> None:
    bad = tmp_path / "usan.yaml"
    bad.write_text("always: [goal\n")
    with pytest.raises(ConfigError, match="usan.yaml"):
        load_selector_config(bad)
    bad.write_text(yaml.safe_dump({**_shipped(), "route": {"leg_radius": 0}}))
    with pytest.raises(ConfigError, match=r"usan.yaml: field 'route.leg_radius'"):
        load_selector_config(bad)
    with pytest.raises(FileNotFoundError):
        load_selector_config(tmp_path / "missing.yaml")
