"""Registration of every usan-gym environment id with Gymnasium (one loop)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

#: Env id -> shipped scenario name (``usan_gym/configs/scenarios/<name>.yaml``).
SCENARIOS: dict[str, str] = {
    "usan/Hallway-v0": "hallway",
    "usan/ArtGallery-v0": "art_gallery",
    "usan/VendingMachine-v0": "vending_machine",
    "usan/JoinGroup-v0": "join_group",
    "usan/JoinQueue-v0": "join_queue",
    "usan/Other-v0": "other",
    "usan/MultiContext-v0": "multi_context",
}

#: Scenario families where the choice of objectives matters (the study's test of the paper's claim,
#: docs/architecture.md "The study"): env id -> scenario name. Registered like the others, but kept out of
#: ``usan_gym.ENV_IDS`` (the paper's contexts) so that "all" keeps meaning those.
CLAIM_SCENARIOS: dict[str, str] = {
    "usan/GalleryViewingLine-v0": "gallery_viewing_line",
    "usan/VendingViewingLine-v0": "vending_viewing_line",
}

ENTRY_POINT = "usan_gym.envs.social_nav_env:SocialNavEnv"

#: Env ids built from several scenarios: id -> entry point (``usan_gym.envs.mixed``).
COMPOSITE: dict[str, str] = {
    "usan/MixedContext-v0": "usan_gym.envs.mixed:MixedContextEnv",
}


def _registrations() -> list[tuple[str, str, dict[str, Any]]]:
    """(id, entry point, kwargs) of the paper's envs: the single-scenario ids, then the composite ones."""
    single = [(env_id, ENTRY_POINT, {"scenario": scenario}) for env_id, scenario in SCENARIOS.items()]
    return single + [(env_id, entry_point, {}) for env_id, entry_point in COMPOSITE.items()]


def _register(registrations: list[tuple[str, str, dict[str, Any]]]) -> tuple[str, ...]:
    """Register each (id, entry point, kwargs) not yet in the gymnasium registry; return the ids in order."""
    for env_id, entry_point, kwargs in registrations:
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, kwargs=kwargs, disable_env_checker=False)
    return tuple(env_id for env_id, _, _ in registrations)


def register_envs() -> tuple[str, ...]:
    """Register every id (idempotent), the claim families too, and return the paper's env ids."""
    _register([(env_id, ENTRY_POINT, {"scenario": scenario}) for env_id, scenario in CLAIM_SCENARIOS.items()])
    return _register(_registrations())
