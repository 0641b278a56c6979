"""Registration of every usan-gym environment id with Gymnasium (one loop, one env class)."""

from __future__ import annotations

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


def register_envs() -> tuple[str, ...]:
    """Register every id (idempotent) and return the ids."""
    for env_id, scenario in SCENARIOS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=ENTRY_POINT, kwargs={"scenario": scenario},
                         disable_env_checker=False)
    return tuple(SCENARIOS)
