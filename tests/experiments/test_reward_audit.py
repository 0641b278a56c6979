"""The reward audit: its ranking rule, and the shipped weights ranking the behaviours right."""

from __future__ import annotations

import gymnasium as gym
import pytest

import usan_gym  # noqa: F401  (registers the envs)
from usan_gym.agents import GoalSeekingAgent
from usan_gym.experiments.reward_audit import TERM_TOLERANCE, audit_rows, dominates, markdown_table, order_ok
from usan_gym.experiments.runner import EpisodeRecord, run_episode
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


def test_a_straight_drive_above_usan_passes_only_when_no_worse_in_any_term() -> None:
    row = _row(-6.0, 13.8, 12.8, False)
    assert not order_ok(row)
    assert order_ok({**row, "dominated": True})
    assert not order_ok({**row, "dominated": False})
    assert not order_ok({**_row(1.0, -2.0, 0.5, False), "dominated": True})   # waiting still must cost


@pytest.mark.parametrize(("better", "worse", "expected"), [
    ({"time": -2.0, "intimate_space": -0.5}, {"time": -2.4, "intimate_space": -0.9}, True),
    ({"time": -2.0, "activity_zone": -3.0}, {"time": -2.8, "activity_zone": 0.0}, False),  # a trade of terms
    ({"progress": 7.86}, {"progress": 7.86 + TERM_TOLERANCE / 2}, True),                  # within the tolerance
    ({"progress": 7.0}, {"progress": 7.0 + 2 * TERM_TOLERANCE}, False),
    ({"time": -2.0}, {"time": -2.0, "queue_cut": 3.0}, False),  # a term missing on one side counts as 0
    ({}, {"time": -2.0}, False),                                # nothing to compare
    ({"time": float("nan")}, {"time": -2.0}, False),            # a NaN mean never dominates
])
def test_dominance(better: dict, worse: dict, expected: bool) -> None:
    assert dominates(better, worse) is expected


def _records(env_id: str, returns: dict, terms: dict, forced: dict) -> list[EpisodeRecord]:
    outcomes = {"stand_still": "timeout", "goal_seeker": "success", "usan": "success"}
    return [EpisodeRecord(env_id, agent, 0, 10, returns[agent], outcomes[agent], {"people_disturbance": forced[agent]},
                          reward_terms=terms[agent]) for agent in outcomes]


def test_rows_and_table_from_records() -> None:
    terms = {"stand_still": {"time": -6.0}, "goal_seeker": {"time": -2.0, "activity_zone": -3.0, "success": 20.0},
             "usan": {"time": -4.0, "success": 20.0}}
    records = _records("usan/Hallway-v0", {"stand_still": -6.0, "goal_seeker": 15.0, "usan": 16.0}, terms,
                       {"stand_still": 0.5, "goal_seeker": 4.25, "usan": 3.0})
    dominated_terms = {"stand_still": {"time": -6.0}, "goal_seeker": {"time": -2.0, "success": 10.0},
                       "usan": {"time": -3.0, "intimate_space": -0.4, "success": 10.0}}
    records += _records("usan/Other-v0", {"stand_still": -6.0, "goal_seeker": 8.0, "usan": 6.6}, dominated_terms,
                        {"stand_still": 0.0, "goal_seeker": 1.0, "usan": 1.0})
    rows = audit_rows(records)
    assert rows[0]["order_ok"] and not rows[0]["dominated"] and rows[0]["usan"]["success_rate"] == 1.0
    assert rows[0]["goal_seeker"]["disturbance_mean"] == 4.25
    assert rows[0]["goal_seeker"]["terms"] == {"activity_zone": -3.0, "success": 20.0, "time": -2.0}
    assert rows[1]["dominated"] and rows[1]["order_ok"]
    table = markdown_table({"rows": rows})
    assert "| Hallway-v0 | -6.00 (0.00, 0.00) | 15.00 (1.00, 0.00) | 16.00 (1.00, 0.00) | yes |" in table
    assert ("| Other-v0 | -6.00 (0.00, 0.00) | 8.00 (1.00, 0.00) | 6.60 (1.00, 0.00) "
            "| yes (straight drive no worse in any term) |") in table
    assert "| Hallway-v0 | 0.50 | 4.25 | 3.00 |" in table
    assert "| Other-v0 | intimate_space 0.00 / -0.40, success 10.00 / 10.00, time -2.00 / -3.00 |" in table


def test_the_table_names_dominance_only_where_the_straight_drive_earns_more() -> None:
    row = {"env": "usan/Other-v0", **_row(-6.0, 12.0, 13.0, False), "dominated": True}
    row["order_ok"] = order_ok(row)
    assert "| 13.00 (1.00, 0.00) | yes |" in markdown_table({"rows": [row]})


def test_an_episode_record_sums_each_reward_term() -> None:
    env = gym.make("usan/Hallway-v0", observe=["goal", "velocity"])
    record = run_episode(env, GoalSeekingAgent(env.unwrapped.limits), "usan/Hallway-v0", "goal_seeker", 3)
    time_per_step = env.unwrapped.scenario.rewards.time * env.unwrapped.dt
    env.close()
    assert {"progress", "time", "success", "collision"} <= set(record.reward_terms)
    assert sum(record.reward_terms.values()) == pytest.approx(record.total_reward, abs=1e-9)
    assert record.reward_terms["time"] == pytest.approx(record.steps * time_per_step)


def test_waiting_out_an_episode_costs_less_than_a_collision_in_every_shipped_scenario() -> None:
    for name in ("hallway", "art_gallery", "vending_machine", "join_group", "join_queue", "other", "multi_context"):
        scenario = load_scenario(name)
        wait = abs(scenario.rewards.time) * scenario.task.max_episode_steps * scenario.robot.dt
        assert 0.0 < wait < abs(scenario.rewards.collision), name
