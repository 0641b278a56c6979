"""Objective selection: sensed context -> the planner's cardinal objectives (DESIGN section 7).

The table lives in ``usan_gym/configs/agents/usan.yaml``; :func:`load_selector_config` validates it
strictly (unknown keys, unknown contexts and objective names not in the planner's registry are
errors naming the field and the file).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from usan_gym.agents.objectives import OBJECTIVES
from usan_gym.types import Context

_TOP_KEYS = {"always", "contexts", "activity_zone", "weights", "thresholds", "perception"}


@dataclass(frozen=True)
class Thresholds:
    """Confidence thresholds and geometry of the selector.

    Attributes:
        visual_confidence: Smoothed CNN probability needed to trust the visual context.
        formation_confidence: SVM confidence needed to add a group context.
        min_group_size: Tracked people clustered together before the SVM is asked.
        group_link_distance: Single-linkage distance for grouping tracked people [m].
        join_goal_distance: A group/queue whose centre/tail lies within this of the goal is joined [m].
        fallback_hold: Control steps a room context (art gallery, hallway, vending machine) is kept while
            the perceived context says "other" (or is not confident), before the selector falls back to
            the default objectives (1 = at once). Entering a room context is never delayed.
    """

    visual_confidence: float = 0.55
    formation_confidence: float = 0.7
    min_group_size: int = 3
    group_link_distance: float = 2.0
    join_goal_distance: float = 2.0
    fallback_hold: int = 1


@dataclass(frozen=True)
class PerceptionRates:
    """How often perception runs.

    Attributes:
        cnn_every: Run the CNN every N control steps (the context changes slowly).
        smoothing_window: Rolling-mean window over the CNN's class probabilities [frames].
        label_hold: CNN frames a new leading class must persist before the visual context switches.
    """

    cnn_every: int = 2
    smoothing_window: int = 5
    label_hold: int = 1


@dataclass(frozen=True)
class SelectorConfig:
    """The validated objective table."""

    always: tuple[str, ...]
    contexts: dict[Context, tuple[str, ...]]
    activity_zone: tuple[str, ...] = ()  # added while an activity zone is sensed, whatever the room
    weights: dict[Context | None, dict[str, float]] = field(default_factory=dict)  # None: the default row
    thresholds: Thresholds = field(default_factory=Thresholds)
    perception: PerceptionRates = field(default_factory=PerceptionRates)


def _fail(source: str, where: str, message: str) -> ValueError:
    return ValueError(f"{source}: field '{where}': {message}")


def _names(value: Any, known: Iterable[str], source: str, where: str) -> tuple[str, ...]:
    known = set(known)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _fail(source, where, f"must be a list of objective names, got {value!r}")
    bad = [v for v in value if v not in known]
    if bad:
        raise _fail(source, where, f"unknown objectives {bad} (known: {sorted(known)})")
    return tuple(value)


def _context(key: Any, source: str, where: str) -> Context:
    try:
        return Context(key)
    except ValueError:
        raise _fail(source, where, f"unknown context {key!r} (known: {[c.value for c in Context]})") from None


def _dataclass_section(cls: type, data: Any, source: str, where: str) -> Any:
    if data is None:
        return cls()
    if not isinstance(data, Mapping):
        raise _fail(source, where, "must be a mapping")
    fields = cls.__dataclass_fields__
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise _fail(source, f"{where}.{unknown[0]}", f"unknown key (allowed: {sorted(fields)})")
    values = {}
    for key, value in data.items():
        want = int if fields[key].type in ("int", int) else float
        wrong_type = isinstance(value, bool) or not isinstance(value, (int, float))
        if wrong_type or (want is int and not isinstance(value, int)):
            kind = "an integer" if want is int else "a number"
            raise _fail(source, f"{where}.{key}", f"must be {kind}, got {value!r}")
        if value <= 0:
            raise _fail(source, f"{where}.{key}", f"must be positive, got {value!r}")
        values[key] = want(value)
    return cls(**values)


def selector_config_from_mapping(data: Any, known_objectives: Iterable[str],
                                 source: str = "<mapping>") -> SelectorConfig:
    """Validate a parsed objective table.

    Raises:
        ValueError: Naming the field and ``source``.
    """
    known = tuple(known_objectives)
    if not isinstance(data, Mapping):
        raise _fail(source, "<root>", "must be a mapping")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise _fail(source, unknown[0], f"unknown key (allowed: {sorted(_TOP_KEYS)})")
    always = _names(data.get("always", []), known, source, "always")
    activity_zone = _names(data.get("activity_zone", []), known, source, "activity_zone")
    raw_contexts = data.get("contexts")
    if not isinstance(raw_contexts, Mapping):
        raise _fail(source, "contexts", "must map every context to a list of objectives")
    contexts = {_context(k, source, f"contexts.{k}"): _names(v, known, source, f"contexts.{k}")
                for k, v in raw_contexts.items()}
    missing = [c.value for c in Context if c not in contexts]
    if missing:
        raise _fail(source, "contexts", f"missing contexts {missing}")
    weights: dict[Context | None, dict[str, float]] = {}
    for key, table in (data.get("weights") or {}).items():
        ctx = None if key == "default" else _context(key, source, f"weights.{key}")
        if not isinstance(table, Mapping):
            raise _fail(source, f"weights.{key}", "must map objective names to weights")
        _names(list(table), known, source, f"weights.{key}")
        for name, w in table.items():
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not w > 0:
                raise _fail(source, f"weights.{key}.{name}", f"must be a positive number, got {w!r}")
        weights[ctx] = {str(k): float(v) for k, v in table.items()}
    return SelectorConfig(
        always=always, contexts=contexts, activity_zone=activity_zone, weights=weights,
        thresholds=_dataclass_section(Thresholds, data.get("thresholds"), source, "thresholds"),
        perception=_dataclass_section(PerceptionRates, data.get("perception"), source, "perception"),
    )


def load_selector_config(path: str | Path | None = None) -> SelectorConfig:
    """Load the shipped table (``usan_gym/configs/agents/usan.yaml``) or a YAML file."""
    if path is None:
        source = "usan_gym/configs/agents/usan.yaml"
        text = resources.files("usan_gym.configs.agents").joinpath("usan.yaml").read_text()
    else:
        source, text = str(path), Path(path).read_text()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(f"{source}: not valid YAML: {err}") from None
    return selector_config_from_mapping(data, OBJECTIVES, source)


@dataclass(frozen=True)
class Selection:
    """The objectives chosen for one control cycle.

    Attributes:
        visual_context: The visual context used (after the confidence fallback).
        group_context: ``Context.O_FORMATION`` / ``Context.QUEUE`` when a group was sensed, else None.
        objectives: Objective names for the planner, in a stable order.
        weights: PaCcET weights per objective.
    """

    visual_context: Context
    group_context: Context | None
    objectives: tuple[str, ...]
    weights: dict[str, float]


class ObjectiveSelector:
    """Context -> cardinal objectives, from a :class:`SelectorConfig`.

    The visual context's objectives are always on; a sensed group (queue or O-formation) adds its
    own, and so does a sensed activity zone (a tracked person attending a tracked artwork or machine:
    the table's ``activity_zone`` row). ``all_objectives=True`` switches every objective on in every
    context (an ablation).

    "other" is the fallback, not a room one recognizes: a camera that faces a bare wall of a gallery
    for a second says "other" (or nothing with confidence), and the gallery's spectators are still
    there. So the selector keeps the last room context for ``thresholds.fallback_hold`` control steps
    of "other" before it falls back; the selector is stateful and :meth:`reset` starts an episode.
    """

    def __init__(self, config: SelectorConfig | None = None, all_objectives: bool = False) -> None:
        self.config = config or load_selector_config()
        self.all_objectives = all_objectives
        self.reset()

    def reset(self) -> None:
        """Forget the kept room context (call at every episode start)."""
        self._kept: Context | None = None
        self._fallback_steps = 0

    def _held_visual(self, visual: Context, confident: bool) -> Context:
        """The visual context after the confidence fallback and the fallback hold."""
        if confident and visual is not Context.OTHER:
            self._kept, self._fallback_steps = visual, 0
            return visual
        self._fallback_steps += 1
        if self._kept is None or self._fallback_steps >= self.config.thresholds.fallback_hold:
            self._kept = None
            return Context.OTHER
        return self._kept

    def select(self, visual: Context, visual_confidence: float, group: Context | None = None,
               has_social_goal: bool = False, has_activity_zone: bool = False) -> Selection:
        """Choose the objectives.

        Args:
            visual: The visual context (one of the CNN's four classes).
            visual_confidence: Its (smoothed) probability; below the threshold it counts as "other"
                (after the fallback hold, see the class docstring).
            group: A sensed group context (queue / o_formation) or None.
            has_social_goal: Whether a social goal is being pursued (else ``social_goal`` is left out).
            has_activity_zone: Whether an activity zone is sensed (adds the ``activity_zone`` row).
        """
        cfg = self.config
        visual = self._held_visual(visual, visual_confidence >= cfg.thresholds.visual_confidence)
        contexts = [visual] + ([group] if group is not None else [])
        if self.all_objectives:
            names = list(cfg.always) + [n for ctx in cfg.contexts.values() for n in ctx]
        else:
            names = list(cfg.always) + [n for ctx in contexts for n in cfg.contexts[ctx]]
            if has_activity_zone:
                names += list(cfg.activity_zone)
        if not has_social_goal:
            names = [n for n in names if n != "social_goal"]
        objectives = tuple(dict.fromkeys(names))
        weights = {n: 1.0 for n in objectives}
        weights.update({k: v for k, v in cfg.weights.get(None, {}).items() if k in weights})
        for ctx in contexts:
            weights.update({k: v for k, v in cfg.weights.get(ctx, {}).items() if k in weights})
        return Selection(visual, group, objectives, weights)
