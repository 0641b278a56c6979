"""Tests for the one config mechanism (usan_gym/config.py): strict models, dotted error paths, YAML helpers."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import pydantic
import pytest
from pydantic import Field

from usan_gym.config import (
    ConfigError,
    Items,
    StrictModel,
    deep_merge,
    field_error,
    load_yaml_file,
    read_yaml,
    validate,
)


class Leaf(StrictModel):
    kind: Literal["leaf"] = "leaf"
    size: int = Field(1, gt=0)
    names: Items[str] = ()


class Twig(StrictModel):
    kind: Literal["twig"] = "twig"
    leaves: Items[Leaf] = ()


class Tree(StrictModel):
    name: str
    part: Annotated[Leaf | Twig, Field(discriminator="kind")] = Leaf()
    weight: float = 1.0


def _error(data: object, prefix: str = "") -> str:
    with pytest.raises(ConfigError) as err:
        validate(Tree, data, "tree.yaml", prefix)
    return str(err.value)


def test_valid_data_builds_a_frozen_model() -> None:
    tree = validate(Tree, {"name": "oak", "part": {"kind": "leaf", "names": ["a", "b"]}, "weight": 2}, "tree.yaml")
    assert tree.part == Leaf(names=("a", "b")) and tree.weight == 2.0 and isinstance(tree.weight, float)
    with pytest.raises(pydantic.ValidationError, match="frozen"):
        tree.name = "elm"  # type: ignore[misc]


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({"name": "oak", "leaf": 1}, "tree.yaml: field 'leaf': unknown key"),
        ({}, "tree.yaml: field 'name': required key is missing"),
        ({"name": 3}, "tree.yaml: field 'name': Input should be a valid string, got 3"),
        ({"name": "oak", "weight": True}, "field 'weight': Input should be a valid number, got True"),
        ({"name": "oak", "weight": "2"}, "field 'weight': Input should be a valid number, got '2'"),
        ({"name": "oak", "part": {"kind": "leaf", "size": 0}}, "field 'part.size': Input should be greater than 0"),
        ({"name": "oak", "part": {"kind": "root"}}, "field 'part.kind': must be one of ['leaf', 'twig'], got 'root'"),
        ({"name": "oak", "part": {"size": 2}}, "field 'part.kind': required key is missing"),
        ({"name": "oak", "part": 5}, "field 'part': must be a mapping"),
        ({"name": "oak", "part": {"kind": "leaf", "names": "ab"}}, "field 'part.names': must be a list, got 'ab'"),
        ({"name": "oak", "part": {"kind": "leaf", "names": ["a", 1]}}, "field 'part.names[1]': Input should be a"),
        ({"name": "oak", "part": {"kind": "twig", "leaves": [{}, {"size": -1}]}},
         "field 'part.leaves[1].size': Input should be greater than 0"),
    ],
)
def test_errors_name_the_file_and_the_dotted_field(data: dict, expected: str) -> None:
    assert expected in _error(data)


def test_union_branch_tags_are_not_part_of_the_path() -> None:
    message = _error({"name": "oak", "part": {"kind": "twig", "leaves": [{"colour": "red"}]}})
    assert "'part.leaves[0].colour'" in message and "twig" not in message


def test_prefix_and_non_mapping_input() -> None:
    assert "tree.yaml: field 'forest.tree.name': required key is missing" in _error({}, prefix="forest.tree")
    assert _error(["oak"], prefix="forest") == "tree.yaml: field 'forest': must be a mapping, got list"


def test_field_error_has_the_same_form() -> None:
    assert str(field_error("a.yaml", "x.y", "bad")) == "a.yaml: field 'x.y': bad"
    assert str(field_error("a.yaml", "", "bad")) == "a.yaml: field '<root>': bad"
    assert isinstance(field_error("a.yaml", "x", "bad"), ValueError)


def test_yaml_helpers(tmp_path: Path) -> None:
    assert read_yaml("a: [1, 2]", "s") == {"a": [1, 2]}
    with pytest.raises(ConfigError, match="^s: invalid YAML"):
        read_yaml("a: [1", "s")
    path = tmp_path / "c.yaml"
    path.write_text("name: oak\n")
    assert load_yaml_file(path) == ({"name": "oak"}, str(path))
    with pytest.raises(FileNotFoundError, match="missing.yaml"):
        load_yaml_file(tmp_path / "missing.yaml")


def test_deep_merge_merges_mappings_and_replaces_the_rest() -> None:
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 1}
    merged = deep_merge(base, {"a": {"c": [3], "e": 2}, "d": {"x": 1}})
    assert merged == {"a": {"b": 1, "c": [3], "e": 2}, "d": {"x": 1}}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 1}  # inputs are not modified
