"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import usan_gym


def env_ids(value: str | None) -> list[str]:
    """Env ids from a comma-separated list, or every registered id for None, "" or "all"."""
    if not value or value == "all":
        return list(usan_gym.ENV_IDS)
    ids = [v.strip() for v in value.split(",") if v.strip()]
    unknown = [i for i in ids if i not in usan_gym.ENV_IDS]
    if unknown:
        raise SystemExit(f"usan-gym: unknown env id(s) {unknown}; known: {list(usan_gym.ENV_IDS)}")
    return ids
