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

ENTRY_POINT = "usan_gym.envs.social_nav_env:SocialNavEnv"

#: Env ids built from several scenarios: id -> entry point (``usan_gym.envs.mixed``).
COMPOSITE: dict[str, str] = {
    "usan/MixedContext-v0": "usan_gym.envs.mixed:MixedContextEnv",
}


def _registrations() -> list[tuple[str, str, dict[str, Any]]]:
    """(id, entry point, kwargs) of every env: the single-scenario ids, then the composite ones."""
    single = [(env_id, ENTRY_POINT, {"scenario": scenario}) for env_id, scenario in SCENARIOS.items()]
    return single + [(env_id, entry_point, {}) for env_id, entry_point in COMPOSITE.items()]


def register_envs() -> tuple[str, ...]:
    """Register every id (idempotent) and return the ids."""
    registrations = _registrations()
    for env_id, entry_point, kwargs in registrations:
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, kwargs=kwargs, disable_env_checker=False)
    return tuple(env_id for env_id, _, _ in registrations)
