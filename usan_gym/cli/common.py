"""Argument helpers shared by the subcommands."""

from __future__ import annotations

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
