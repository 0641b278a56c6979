from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import usan_gym
from usan_gym.agents import DwaAgent, UsanAgent
from usan_gym.agents.scene import Group
from usan_gym.agents.usan_agent import (
    DETOUR_CLEARANCE,
    ESCAPE_STEPS,
    GAP_FREE,
    ROUTE_LOOKAHEAD,
    STALL_STEPS,
    SocialGoalFilter,
    activity_zone,
    detour,
    free_lengths,
    round_obstacles,
)
from usan_gym.experiments.runner import run_episode

SHORT = {"task": {"max_episode_steps": 25}}


@pytest.mark.parametrize("env_id", [e for e in usan_gym.ENV_IDS if e != "usan/MixedContext-v0"])
def test_oracle_agent_and_dwa_run_a_short_episode_of_every_env(env_id: str) -> None:
    env = gym.make(env_id, scenario_overrides=SHORT)
    try:
        for agent in (UsanAgent(env.unwrapped.limits, context_source="oracle"), DwaAgent(env.unwrapped.limits)):
            record = run_episode(env, agent, env_id, type(agent).__name__, seed=3)
            assert record.outcome in {"success", "collision_human", "collision_obstacle", "timeout"}
            assert record.steps <= 25 and np.isfinite(record.path).all()
        trace = UsanAgent(env.unwrapped.limits, context_source="oracle")
        obs, info = env.reset(seed=3)
        trace.observe_info(info)
        action, state = trace.predict(obs)
        assert action.shape == (2,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1) and state is None
        assert "goal" in trace.step_trace()["objectives"]
    finally:
        env.close()


def test_usan_oracle_passes_on_the_right_and_keeps_clear_where_dwa_does_not() -> None:
    env = gym.make("usan/Hallway-v0")
    try:
        usan = run_episode(env, UsanAgent(env.unwrapped.limits, context_source="oracle"), "h", "usan", seed=101)
        dwa = run_episode(env, DwaAgent(env.unwrapped.limits), "h", "dwa", seed=101)
    finally:
        env.close()
    assert usan.outcome == "success"
    assert usan.metrics["right_side_ratio"] > 0.9 > dwa.metrics["right_side_ratio"]
    assert usan.metrics["min_person_distance"] > dwa.metrics["min_person_distance"]


def test_usan_oracle_joins_the_group_at_the_free_slot() -> None:
    env = gym.make("usan/JoinGroup-v0")
    try:
        record = run_episode(env, UsanAgent(env.unwrapped.limits, context_source="oracle"), "g", "usan", seed=100)
    finally:
        env.close()
    assert record.outcome == "success"
    assert record.metrics["join_slot_error"] < 0.5 and record.metrics["o_space_intrusion_time"] == 0.0


def test_detour_goes_behind_a_spectator_and_round_a_group() -> None:
    zone = np.array([[4.0, 1.5], [5.0, 1.5], [4.8, -0.2], [4.2, -0.2]])
    goal = np.array([9.0, 0.5])
    point = detour(goal, [(zone, np.array([4.5, 1.5]), np.array([4.5, -0.2]))], [], None, np.zeros((0, 2)))
    assert point[1] < -1.0  # behind the spectator, away from the artwork
    assert np.array_equal(detour(np.array([9.0, 5.0]), [], [], None, np.zeros((0, 2))), [9.0, 5.0])
    around = detour(goal, [], [Group(np.array([4.5, 0.7]), 1.0)], None, np.zeros((0, 2)))
    assert np.linalg.norm(around - [4.5, 0.7]) > 2.0
    # standing on the detour point behind the spectator: it is reached, the route goes on to the goal
    obj, person, ahead = np.array([3.1, 0.0]), np.array([1.2, 0.0]), np.array([6.0, 0.0])
    assert np.array_equal(detour(ahead, [(activity_zone(obj, person), obj, person)], [], None, np.zeros((0, 2))),
                          ahead)
    farther = [(activity_zone(obj + 1.0, person + 1.0), obj + 1.0, person + 1.0)]  # not reached yet: detour
    assert np.linalg.norm(detour(ahead + 1.0, farther, [], None, np.zeros((0, 2))) - [1.0, 1.0]) < 1e-9


def test_detour_passes_beside_a_standing_person_on_the_route() -> None:
    goal, none = np.array([6.0, 0.0]), np.zeros((0, 2))
    beside = detour(goal, [], [], None, none, standing=np.array([[3.0, 0.3]]))
    assert abs(beside[0] - 3.0) < 1e-9 and beside[1] == pytest.approx(0.3 - DETOUR_CLEARANCE)  # the near side
    ahead = detour(goal, [], [], None, none, standing=np.array([[3.0, 0.0]]))
    assert ahead[1] == pytest.approx(-DETOUR_CLEARANCE)  # dead ahead: pass on the right
    # nobody on the route, the person behind the robot, or standing at the goal: straight on
    for person in ([3.0, 1.5], [-0.5, 0.1], [5.5, 0.2]):
        assert np.array_equal(detour(goal, [], [], None, none, standing=np.array([person])), goal)
    # two people on the route: round the nearer one first
    two = detour(goal, [], [], None, none, standing=np.array([[4.0, -0.2], [2.0, 0.2]]))
    assert two[0] == pytest.approx(2.0)


def test_free_lengths_along_headings() -> None:
    wall = np.stack([np.full(21, 2.0), np.linspace(-1.0, 1.0, 21)], axis=1)  # x = 2 m, |y| <= 1 m
    headings = np.array([0.0, np.pi / 2, np.pi, np.arctan2(1.5, 2.0), np.arctan2(1.0, 2.0)])
    free = free_lengths(wall, headings, 0.3, 5.0)
    # ahead: the wall; sideways, behind, and 0.4 m clear of its end: free; at its end: (2, 0.7), the first
    # point within 0.3 m of that heading
    np.testing.assert_allclose(free, [2.0, 5.0, 5.0, 5.0, 2.10], atol=0.01)
    assert free_lengths(np.zeros((0, 2)), np.array([0.3]), 0.3, 4.0)[0] == 4.0


def test_round_obstacles_heads_past_a_box_and_keeps_a_free_route() -> None:
    box = np.stack([np.full(11, 1.0), np.linspace(-0.5, 0.5, 11)], axis=1)  # 1 m ahead, 1 m wide
    goal = np.array([5.0, 0.0])
    way = round_obstacles(goal, box)
    assert np.linalg.norm(way) == pytest.approx(GAP_FREE)
    assert way[1] < 0  # symmetric: the right side
    # the waypoint's corridor is free of the box
    assert free_lengths(box, np.array([np.arctan2(way[1], way[0])]), 0.4, GAP_FREE)[0] >= GAP_FREE
    assert np.array_equal(round_obstacles(goal, box + [0.0, 2.0]), goal)  # box beside the route
    far = box + [ROUTE_LOOKAHEAD + 1.0, 0.0]
    assert np.array_equal(round_obstacles(goal, far), goal)  # beyond the lookahead: the planner's business


def test_stall_towards_a_social_goal_starts_an_escape() -> None:
    agent = UsanAgent(context_source="oracle")
    for _ in range(STALL_STEPS - 1):
        agent._update_stall(0.0, has_social_goal=True)
    assert agent._escape_steps == 0
    agent._update_stall(0.3, has_social_goal=True)  # moving again: the count restarts
    for _ in range(STALL_STEPS - 1):
        agent._update_stall(0.0, has_social_goal=True)
    agent._update_stall(0.0, has_social_goal=False)  # no social goal (e.g. waiting for a walker): no escape
    assert agent._escape_steps == 0
    for _ in range(STALL_STEPS):
        agent._update_stall(0.0, has_social_goal=True)
    assert agent._escape_steps == ESCAPE_STEPS
    agent.reset()
    assert agent._escape_steps == 0 and agent._stalled_steps == 0


def test_social_goal_filter_ignores_a_one_frame_jump() -> None:
    f = SocialGoalFilter()
    odom = np.zeros(3)
    first = f.update(np.array([3.0, 0.0, 0.0]), odom)
    jumped = f.update(np.array([6.0, 2.0, 1.0]), odom)
    assert np.allclose(first, jumped)
    for _ in range(SocialGoalFilter.CONFIRM):
        held = f.update(np.array([6.0, 2.0, 1.0]), odom)
    assert np.allclose(held[:2], [6.0, 2.0])


def test_social_goal_filter_forgets_a_goal_missing_for_long() -> None:
    f, odom = SocialGoalFilter(), np.zeros(3)
    f.update(np.array([3.0, 0.0, 0.0]), odom)
    for _ in range(SocialGoalFilter.MISSING - 1):
        assert f.update(None, odom) is not None  # held through a few missed frames
    assert f.update(None, odom) is None  # then forgotten
    assert np.allclose(f.update(np.array([2.0, 1.0, 0.5]), odom), [2.0, 1.0, 0.5])  # a new goal is taken at once


def test_usan_agent_imports_without_pybullet() -> None:
    code = ("import sys; sys.modules['pybullet'] = None; import usan_gym.agents.usan_agent, usan_gym.agents.planner;"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_bad_agent_options() -> None:
    with pytest.raises(ValueError, match="context_source"):
        UsanAgent(context_source="telepathy")
    with pytest.raises(ValueError, match="method"):
        UsanAgent(context_source="oracle", method="vote")
