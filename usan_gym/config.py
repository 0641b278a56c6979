"""One validation mechanism for every YAML the project reads: strict pydantic v2 models.

Scenarios (:mod:`usan_gym.scenario`), the USAN objective table (``configs/agents/usan.yaml``) and the
SB3 hyperparameters (``configs/baselines/*.yaml``) are all :class:`StrictModel` subclasses: unknown keys
are errors (``extra="forbid"``), values are not coerced across types (``strict=True``: ``"3"`` is not
an integer and ``True`` is not a number), and the models are frozen. :func:`validate` turns pydantic's
errors into one :class:`ConfigError` whose message names the file and each bad field as a dotted path,
so a user reads ``configs/scenarios/hallway.yaml: field 'layout.width': ...`` instead of a traceback.
"""

from __future__ import annotations

import types
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar, Union, get_args, get_origin

import pydantic
import yaml

M = TypeVar("M", bound="StrictModel")
T = TypeVar("T")


def _list_to_tuple(value: Any) -> Any:
    """YAML has lists, the models hold tuples (strict mode alone would reject a list)."""
    return tuple(value) if isinstance(value, list) else value


#: A tuple field that also takes a YAML list; the items stay strictly typed (``Items[str]``).
Items = Annotated[tuple[T, ...], pydantic.BeforeValidator(_list_to_tuple)]


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the source file and the field (dotted path)."""


class StrictModel(pydantic.BaseModel):
    """Base of every config model: unknown keys rejected, no type coercion, frozen, docstrings as docs."""

    model_config = pydantic.ConfigDict(extra="forbid", strict=True, frozen=True, use_attribute_docstrings=True,
                                       arbitrary_types_allowed=True)


def field_error(source: str, field: str, message: str) -> ConfigError:
    """The project's error for one bad field: ``<source>: field '<dotted.path>': <message>``."""
    return ConfigError(f"{source}: field '{field or '<root>'}': {message}")


def _union_branch(annotation: Any, discriminator: str, tag: Any) -> Any:
    """The member of a discriminated union whose ``discriminator`` field defaults to ``tag`` (else None)."""
    for member in get_args(annotation) if get_origin(annotation) in (Union, types.UnionType) else ():
        fields = getattr(member, "model_fields", {})
        if discriminator in fields and fields[discriminator].default == tag:
            return member
    return None


def _without_tags(model: type[pydantic.BaseModel], location: tuple[Any, ...]) -> list[Any]:
    """An error location without the branch tags that pydantic inserts after a discriminated-union field.

    ``("layout", "hallway", "width")`` names the field ``layout.width`` of the file; the tag is found by
    walking the model's fields along the location.
    """
    kept: list[Any] = []
    current: Any = model
    items = iter(location)
    for item in items:
        kept.append(item)
        field = getattr(current, "model_fields", {}).get(item) if isinstance(item, str) else None
        if field is None:
            current = None
            continue
        current = field.annotation
        if isinstance(field.discriminator, str):
            current = _union_branch(current, field.discriminator, next(items, None))
    return kept


def _dotted(location: tuple[Any, ...] | list[Any], prefix: str) -> str:
    """A pydantic error location as a dotted path (validator labels dropped, list indices folded in)."""
    parts = [prefix] if prefix else []
    for item in location:
        if isinstance(item, int):
            parts[-1:] = [f"{parts[-1]}[{item}]"] if parts else [f"[{item}]"]
        elif isinstance(item, str) and not item.startswith(("function-", "tagged-union", "list[", "tuple[")):
            parts.append(item)
    return ".".join(parts)


def _message(error: Mapping[str, Any]) -> str:
    """A short reason for one pydantic error, in the project's words for the common kinds."""
    kind, msg = error["type"], error["msg"]
    if kind == "extra_forbidden":
        return "unknown key"
    if kind in ("missing", "union_tag_not_found"):
        return "required key is missing"
    if kind in ("value_error", "assertion_error"):
        return msg.removeprefix("Value error, ").removeprefix("Assertion failed, ")
    if kind == "union_tag_invalid":
        return f"must be one of [{error['ctx']['expected_tags']}], got {error['ctx']['tag']!r}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"must be a mapping, got {error['input']!r}"
    if kind in ("tuple_type", "list_type"):
        return f"must be a list, got {error['input']!r}"
    return f"{msg}, got {error['input']!r}" if "input" in error and not isinstance(error["input"], dict) else msg


def validate(model: type[M], data: Any, source: str, prefix: str = "") -> M:
    """Validate ``data`` (a parsed YAML mapping) into ``model``.

    Args:
        model: The :class:`StrictModel` subclass.
        data: The parsed YAML (a mapping for a model).
        source: What to name in errors (a file path, "scenario_overrides", ...).
        prefix: Dotted path of ``data`` inside its file, for models validated section by section.

    Raises:
        ConfigError: Naming the source and every invalid field.
    """
    if not isinstance(data, Mapping):
        raise field_error(source, prefix, f"must be a mapping, got {type(data).__name__}")
    try:
        return model.model_validate(dict(data))
    except pydantic.ValidationError as err:
        problems = [f"field '{_dotted(_location(model, e), prefix) or '<root>'}': {_message(e)}"
                    for e in err.errors()]
        raise ConfigError(f"{source}: " + "; ".join(problems)) from None


def _location(model: type[pydantic.BaseModel], error: Mapping[str, Any]) -> list[Any]:
    """Where an error points in the file; a bad or missing union tag points at the tag's key."""
    location = _without_tags(model, tuple(error["loc"]))
    if error["type"] in ("union_tag_invalid", "union_tag_not_found"):
        location.append(error["ctx"]["discriminator"].strip("'"))
    return location


def deep_merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Merge nested mappings: values of ``overrides`` replace those of ``base``, mappings merge key by key."""
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def read_yaml(text: str, source: str) -> Any:
    """Parse YAML text, naming the source on a syntax error."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{source}: invalid YAML: {err}") from None


def load_yaml_file(path: str | Path) -> tuple[Any, str]:
    """Read and parse a YAML file; returns (data, source name for errors)."""
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"config file not found: {file}")
    return read_yaml(file.read_text(), str(file)), str(file)
