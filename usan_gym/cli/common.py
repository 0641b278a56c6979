"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import argparse
from typing import Any

import yaml

import usan_gym
from usan_gym.experiments.runner import AGENT_FACTORIES, DEFAULT_AGENTS
from usan_gym.registration import CLAIM_SCENARIOS, SCENARIOS

#: Group names accepted wherever env ids are: the claim families, and the study's envs (contexts + claims).
ENV_GROUPS: dict[str, tuple[str, ...]] = {
    "claims": tuple(CLAIM_SCENARIOS),
    "study": tuple(SCENARIOS) + tuple(CLAIM_SCENARIOS),
}


def env_ids(value: str | None) -> list[str]:
    """Env ids from a comma-separated list of ids and group names (:data:`ENV_GROUPS`).

    None, "" or "all" is every id of ``usan_gym.ENV_IDS`` (the paper's envs).
    """
    if not value or value == "all":
        return list(usan_gym.ENV_IDS)
    known = list(usan_gym.ENV_IDS) + list(CLAIM_SCENARIOS)
    ids: list[str] = []
    for item in (v.strip() for v in value.split(",") if v.strip()):
        ids += list(ENV_GROUPS.get(item, (item,)))
    unknown = [i for i in ids if i not in known]
    if unknown:
        raise SystemExit(f"usan-gym: unknown env id(s) {unknown}; known: {known} and the groups {list(ENV_GROUPS)}")
    return list(dict.fromkeys(ids))


def context_env_ids(value: str | None) -> list[str]:
    """Like :func:`env_ids`, but "all" means the seven context envs (the mixed-context training env only by name)."""
    return list(SCENARIOS) if value in (None, "", "all") else env_ids(value)


def agent_names(value: str | None) -> list[str]:
    """Agent names from a comma-separated list (default: the evaluation's agents).

    Raises:
        ValueError: Naming the unknown agents and the known ones.
    """
    agents = [a.strip() for a in (value or ",".join(DEFAULT_AGENTS)).split(",") if a.strip()]
    unknown = [a for a in agents if a not in AGENT_FACTORIES]
    if unknown:
        raise ValueError(f"unknown agent(s) {unknown}; available: {sorted(AGENT_FACTORIES)}")
    return agents


#: Help text of ``--set`` (the subcommands that take scenario overrides).
SET_HELP = ("override a scenario field for every env, KEY=VALUE with a dotted KEY and a YAML VALUE, e.g. "
            "--set 'people.visit_time=[5, 20]' (repeatable; validated like the scenario files)")


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    """Add the repeatable ``--set KEY=VALUE`` scenario override to a subcommand."""
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=SET_HELP)


def scenario_overrides(items: list[str] | None) -> dict[str, Any]:
    """The nested mapping of ``--set`` items: ``people.visit_time=[5, 20]`` -> ``{"people": {"visit_time": [5, 20]}}``.

    Raises:
        ValueError: For an item without ``=``, an empty key part, a VALUE that is not YAML, a key set twice,
            or two items where one key is inside the other's value (``people=...`` and ``people.sway_std=...``).
    """
    result: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(p.strip() for p in parts):
            raise ValueError(f"--set needs KEY=VALUE with a dotted KEY (e.g. people.visit_time=[5, 20]), got {item!r}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ValueError(f"--set {key}: the value {text!r} is not YAML ({err})") from err
        node = result
        for part in parts[:-1]:
            node = node.setdefault(part.strip(), {})
            if not isinstance(node, dict):
                raise ValueError(f"--set {key}: {part.strip()!r} is set to a value by another --set")
        leaf = parts[-1].strip()
        if leaf in node:
            words = "fields inside it are set" if isinstance(node[leaf], dict) else "it is set twice"
            raise ValueError(f"--set {key}: {words} by another --set")
        node[leaf] = value
    return result
