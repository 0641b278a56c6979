"""Behaviour pinned by golden files (``tests/golden``): a refactor must reproduce them to the last digit.

Regenerate with ``python tests/golden/make_golden.py`` only in a commit that means to change behaviour,
and say so in that commit. Bit-exact results are only comparable on a machine that computes as the one that
made the files (``golden.float_fingerprint``); elsewhere these tests skip and say why.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

import usan_gym

GOLDEN = Path(__file__).resolve().parent / "golden"
sys.path.insert(0, str(GOLDEN))

from golden import GOLDEN_SEED, golden_agents, golden_machine_matches, golden_summary, rollout_hash  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def _same_floating_point_as_the_golden_machine() -> None:
    same, why = golden_machine_matches()
    if not same:
        pytest.skip(why)


def test_fingerprint_is_reproducible() -> None:
    from golden import float_fingerprint

    fingerprint = float_fingerprint()
    assert fingerprint == float_fingerprint()
    assert len(fingerprint) == 64


@pytest.mark.parametrize("env_id", usan_gym.ENV_IDS)
def test_rollout_matches_the_golden_hash(env_id: str) -> None:
    expected = json.loads((GOLDEN / "rollouts.json").read_text())
    assert rollout_hash(env_id) == expected[env_id]


@pytest.mark.slow
@pytest.mark.timeout(1200)  # 64 episodes: about 7 minutes on one idle core
def test_evaluation_summary_matches_the_golden_file() -> None:
    # One worker, in this process: the episodes run in a fixed order, and the runner's env cache may hold
    # envs that earlier tests used (an episode must not depend on the episodes before it: test_env.py).
    expected = json.loads((GOLDEN / "summary.json").read_text())
    assert expected["seed"] == GOLDEN_SEED
    got = golden_summary(list(usan_gym.ENV_IDS), golden_agents(), GOLDEN_SEED, workers=1)
    assert [(r["env"], r["agent"]) for r in got["rows"]] == [(r["env"], r["agent"]) for r in expected["rows"]]
    for mine, theirs in zip(got["rows"], expected["rows"], strict=True):
        assert mine == theirs, f"{mine['env']} {mine['agent']} differs"
