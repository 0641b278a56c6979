"""Tests for the animation frames: planned arcs, the camera pane, the text, the layout, one short episode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import usan_gym  # noqa: F401  (registers the envs)
from usan_gym.agent import SensorSpec
from usan_gym.agents import DwaAgent, RandomAgent
from usan_gym.envs.palette import PERSON_COLOR, PLAN_COLOR, SCALE_BAR_COLOR
from usan_gym.experiments.animation import (
    CAMERA_HEIGHT,
    DETECTION_COLORS,
    INSET_SCALE,
    arc,
    camera_pane,
    compose_frame,
    frame_text,
    planned_path,
    planner_horizon,
)
from usan_gym.experiments.runner import run_episode
from usan_gym.geometry import integrate_unicycle
from usan_gym.types import RobotLimits


@pytest.mark.parametrize(("v", "omega"), [(0.6, 0.0), (0.5, 0.8), (0.3, -1.2), (0.0, 1.0)])
def test_arc_is_the_unicycle_held_constant(v: float, omega: float) -> None:
    pose = np.array([1.0, -2.0, 0.7])
    times = np.arange(1, 18) * 0.1
    expected, p = [], pose
    for _ in times:
        p = integrate_unicycle(p, v, omega, 0.1)
        expected.append(p[:2])
    np.testing.assert_allclose(arc(pose, v, omega, times), expected, atol=1e-12)


def test_planned_path_prefers_the_traced_trajectory() -> None:
    limits = RobotLimits()
    pose = np.array([2.0, 1.0, np.pi / 2])
    traced = {"trajectory": [[0.5, 0.0, 0.0], [1.0, 0.2, 0.1]]}  # robot frame: ahead is world +y
    np.testing.assert_allclose(planned_path(pose, traced, None, limits, None), [[2.0, 1.5], [1.8, 2.0]], atol=1e-12)
    action = limits.normalize(0.5, 0.0)
    path = planned_path(pose, {"objectives": ["goal"]}, action, limits, 1.7)
    np.testing.assert_allclose(path[-1], [2.0, 1.0 + 0.5 * 1.7], atol=1e-6)  # straight ahead for 1.7 s
    assert planned_path(pose, {}, action, limits, None) is None  # no planner, no planned trajectory


def test_planner_horizon_of_agents() -> None:
    assert planner_horizon(DwaAgent(RobotLimits(), SensorSpec())) == pytest.approx(1.7)
    assert planner_horizon(RandomAgent(0)) is None


def test_camera_pane_draws_detections_and_the_observation_inset() -> None:
    camera = np.full((320, 320, 3), 90, dtype=np.uint8)
    observation = np.zeros((64, 64, 3), dtype=np.uint8)
    observation[:, :32] = (250, 0, 0)
    detections = np.array([[2, 0.25, 0.5, 0.5, 0.75, 0.9], [0, 0.0, 0.1, 0.0, 0.1, 0.5]], dtype=np.float32)
    pane = camera_pane(camera, observation, detections, np.array([1, 0], dtype=np.int8))
    assert pane.shape == camera.shape
    person = DETECTION_COLORS[2]
    assert tuple(pane[200, 80]) == person  # the left edge of the box u in [0.25, 0.5], v in [0.5, 0.75]
    assert tuple(pane[200, 120]) == (90, 90, 90)  # its inside is left alone
    assert not np.all(pane[10:20, 2:20] == DETECTION_COLORS[0], axis=-1).any()  # the masked row is not drawn
    # the inset: the observation at twice its size in the bottom right corner
    size = 64 * INSET_SCALE
    inset = pane[320 - size - 6 : 320 - 6, 320 - size - 6 : 320 - 6]
    np.testing.assert_array_equal(inset[:, : size // 2], np.broadcast_to([250, 0, 0], (size, size // 2, 3)))


def test_frame_text_says_contexts_objectives_and_violations() -> None:
    decision = {"visual": "vending_machine", "probs": [0.1, 0.1, 0.1, 0.7], "group": "queue",
                "group_confidence": 0.93, "objectives": ["goal", "queue"], "fallback": False}
    info = {"context": "queue", "metrics": {"personal_space_time": 1.25, "queue_cut": 1.0}}
    lines = frame_text("usan on usan/JoinQueue-v0, seed 0", info, decision, np.array([0.42, -0.1]), 3.0)
    text = "\n".join(lines)
    assert "t   3.0 s" in text and "v +0.42 m/s" in text and "omega -0.10 rad/s" in text
    assert "true context: queue" in text and "perceived: vending_machine 70 %, group queue 93 %" in text
    assert "objectives: goal, queue" in text and "personal 1.2 s" in text and "queue cuts 1" in text
    held = frame_text("x", info, {**decision, "probs": [0.6, 0.2, 0.1, 0.1]}, np.zeros(2), 0.0)
    assert "vending_machine (CNN: art_gallery 60 %)" in held[1]
    blind = frame_text("x", {"context": "hallway", "outcome": "success"}, {}, np.zeros(2), 0.0)
    assert "no perception" in blind[1] and "outcome: success" in blind[0] and "objectives: -" in blind[2]


def test_compose_frame_layouts() -> None:
    camera = np.zeros((CAMERA_HEIGHT, CAMERA_HEIGHT, 3), dtype=np.uint8)
    tall = compose_frame(np.zeros((480, 430, 3), dtype=np.uint8), camera, ["a", "b"])
    assert tall.shape[1] == 430 + 2 + CAMERA_HEIGHT and tall.shape[0] > 480  # text strip under the row
    wide = compose_frame(np.zeros((216, 1100, 3), dtype=np.uint8), camera, ["a", "b"])
    assert wide.shape[1] == 1100 and wide.shape[0] == 216 + 2 + CAMERA_HEIGHT  # camera and text under the scene


def test_short_episode_frames_show_the_scene() -> None:
    env = gym.make("usan/JoinQueue-v0", scenario_overrides={"task": {"max_episode_steps": 6}})
    try:
        base = env.unwrapped
        agent = DwaAgent(base.limits, SensorSpec.from_scenario(base.scenario))
        record = run_episode(env, agent, "usan/JoinQueue-v0", "dwa", 3, record_frames=True)
        assert len(record.frames) == record.steps + 1 == 7
        assert len({f.shape for f in record.frames}) == 1
        renderer = base._renderer
        last = record.frames[-1]
        top = last[: renderer.height, : renderer.width]  # a tall scene: the top-down pane at the top left
        # every person is drawn where the world has them (off the heading tick)
        state = base.state
        for xy, heading in zip(state.people_positions[state.people_active], state.people_headings[state.people_active],
                               strict=True):
            back = xy - 0.12 * np.array([np.cos(heading), np.sin(heading)])
            row, col = renderer.pixel_index(back)
            assert tuple(top[row, col]) == PERSON_COLOR
        c0, r0, c1, r1 = renderer.scale_bar_box
        assert np.all(top[(r0 + r1) // 2, c0:c1] == SCALE_BAR_COLOR)
        # the planner's chosen arc is drawn in the frames where DWA decided (not in the last one)
        assert np.all(record.frames[3][: renderer.height, : renderer.width] == PLAN_COLOR, axis=-1).sum() > 20
        assert not np.all(top == PLAN_COLOR, axis=-1).any()
        # the camera pane at display resolution beside it
        cam = last[:CAMERA_HEIGHT, renderer.width + 2 : renderer.width + 2 + CAMERA_HEIGHT]
        assert cam.std() > 5
    finally:
        env.close()
