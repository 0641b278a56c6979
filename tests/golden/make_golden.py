"""Write the golden files that pin behaviour across refactors.

``summary.json``: a 1-episode evaluation of every agent on every env (seed 7, a development seed),
without the wall-clock fields. ``rollouts.json``: per env, a SHA-256 over 50 steps of a seeded random
action sequence (observations, rewards, flags). ``machine.json``: the floating-point fingerprint of the
machine that made them (the golden tests skip on a machine that computes differently). Rerun only when
behaviour is meant to change::

    python tests/golden/make_golden.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from golden import GOLDEN_SEED, MACHINE_FILE, golden_agents, golden_summary, machine_record, rollout_hashes  # noqa: E402


def main() -> None:
    """Write both golden files next to this script."""
    import usan_gym

    MACHINE_FILE.write_text(json.dumps(machine_record(), indent=2) + "\n")
    (HERE / "rollouts.json").write_text(json.dumps(rollout_hashes(list(usan_gym.ENV_IDS)), indent=2) + "\n")
    summary = golden_summary(list(usan_gym.ENV_IDS), golden_agents(), GOLDEN_SEED, workers=1)
    (HERE / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
