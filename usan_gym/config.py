"""One validation mechanism for every YAML the project reads: strict pydantic v2 models.

Scenarios (:mod:`usan_gym.scenario`), the USAN objective table (``configs/agents/usan.yaml``) and the
SB3 hyperparameters (``configs/baselines/*.yaml``) are all :class:`StrictModel` subclasses: unknown keys
are errors (``extra="forbid"``), values are not coerced across types (``strict=True``: ``"3"`` is not
an integer and ``True`` is not a number), and the models are frozen. :func:`validate` turns pydantic's
errors into one :class:`ConfigError` whose message names the file and each bad field as a dotted path,
so a user reads ``configs/scenarios/hallway.yaml: field 'layout.width': ...`` instead of a traceback.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import pydantic
import yaml

M = TypeVar("M", bound="StrictModel")


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the source file and the field (dotted path)."""


class StrictModel(pydantic.BaseModel):
    """Base of every config model: unknown keys rejected, no type coercion, frozen, docstrings as docs."""

    model_config = pydantic.ConfigDict(extra="forbid", strict=True, frozen=True, use_attribute_docstrings=True,
                                       arbitrary_types_allowed=True)


def field_error(source: str, field: str, message: str) -> ConfigError:
    """The project's error for one bad field: ``<source>: field '<dotted.path>': <message>``."""
    return ConfigError(f"{source}: field '{field or '<root>'}': {message}")


def _dotted(location: tuple[Any, ...], prefix: str) -> str:
    """A pydantic error location as a dotted path (union branch tags and list indices folded in)."""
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
    if kind == "missing":
        return "required key is missing"
    if kind in ("value_error", "assertion_error"):
        return msg.removeprefix("Value error, ").removeprefix("Assertion failed, ")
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
        problems = [f"field '{_dotted(e['loc'], prefix) or '<root>'}': {_message(e)}" for e in err.errors()]
        raise ConfigError(f"{source}: " + "; ".join(problems)) from None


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
