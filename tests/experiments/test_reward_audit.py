"""The reward audit: its ranking rule, and the shipped weights ranking the behaviours right."""

from __future__ import annotations

import pytest

from usan_gym.experiments.reward_audit import audit_rows, markdown_table, order_ok
from usan_gym.experiments.runner import EpisodeRecord
from usan_gym.scenario import load_scenario


def _row(still: float, seeker: float, usan: float, seeker_collides: bool) -> dict:
    cell = {"episodes": 1, "return_std": 0.0, "success_rate": 1.0, "collision_rate": 0.0}
    return {"stand_still": {**cell, "return_mean": still, "success_rate": 0.0},
            "goal_seeker": {**cell, "return_mean": seeker, "collision_rate": 1.0 if seeker_collides else 0.0},
            "usan": {**cell, "return_mean": usan}}


@pytest.mark.parametrize(("row", "ok"), [
    (_row(-6.0, 15.0, 16.0, False), True),    # moving to the goal beats waiting, social beats both
    (_row(-6.0, -16.0, 11.0, True), True),    # two failures (a crash, a wait) below the social success
    (_row(-12.0, 4.7, 59.0, True), True),     # a late crash after real progress: still below USAN
    (_row(-1.0, -16.0, -2.0, True), False),   # standing still is the optimum
    (_row(-6.0, 17.0, 16.0, False), False),   # ignoring people pays more than USAN
    (_row(16.0, 15.0, 17.0, False), False),   # waiting beats a straight drive that arrives
    (_row(-6.0, 12.0, 11.0, True), False),    # a crash pays more than the social success
])
def test_order_rule(row: dict, ok: bool) -> None:
    assert order_ok(row) is ok


def test_rows_and_table_from_records() -> None:
    records = [EpisodeRecord("usan/Hallway-v0", agent, 0, 10, ret, outcome, {"people_disturbance": forced})
               for agent, ret, outcome, forced in (("stand_still", -6.0, "timeout", 0.5),
                                                   ("goal_seeker", 15.0, "success", 4.25),
                                                   ("usan", 16.0, "success", 3.0))]
    rows = audit_rows(records)
    assert rows[0]["order_ok"] and rows[0]["usan"]["success_rate"] == 1.0
    assert rows[0]["goal_seeker"]["disturbance_mean"] == 4.25
    table = markdown_table({"rows": rows})
    assert "| Hallway-v0 | -6.00 (0.00, 0.00) | 15.00 (1.00, 0.00) | 16.00 (1.00, 0.00) | yes |" in table
    assert "| Hallway-v0 | 0.50 | 4.25 | 3.00 |" in table


def test_waiting_out_an_episode_costs_less_than_a_collision_in_every_shipped_scenario() -> None:
    for name in ("hallway", "art_gallery", "vending_machine", "join_group", "join_queue", "other", "multi_context"):
        scenario = load_scenario(name)
        wait = abs(scenario.rewards.time) * scenario.task.max_episode_steps * scenario.robot.dt
        assert 0.0 < wait < abs(scenario.rewards.collision), name
