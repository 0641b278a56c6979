"""The ROS stack baseline in synthetic worlds: round a U-shaped obstacle and through a door, where ``dwa`` stalls."""

from __future__ import annotations

import numpy as np
import pytest

from usan_gym.agent import SensorSpec
from usan_gym.agents.costmap import Costmap
from usan_gym.agents.dwa import DwaAgent
from usan_gym.agents.ros_dwa import RosDwaAgent, window_goal
from usan_gym.agents.social_layers import SOCIAL_LAYERS, passing_layer, proxemic_layer
from usan_gym.geometry import integrate_unicycle, world_to_frame
from usan_gym.types import RobotLimits

SENSORS = SensorSpec()


def scan(pose: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Ray-cast the robot's laser at ``pose`` against wall segments (S, 2, 2) [m]: ranges (beams,)."""
    n = 271
    angles = pose[2] + np.linspace(-SENSORS.scan_fov / 2, SENSORS.scan_fov / 2, n)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)[:, None, :]  # (B, 1, 2)
    a, b = segments[None, :, 0, :], segments[None, :, 1, :]
    e = b - a
    cross = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    w = a - pose[:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / cross
        u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / cross
    hit = (np.abs(cross) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    return np.minimum(np.where(hit, t, np.inf).min(axis=1), SENSORS.scan_range).astype(np.float32)


def drive(agent, segments: np.ndarray, goal: np.ndarray, steps: int = 300) -> tuple[float, bool]:
    """Run the agent in the wall world; (final distance to the goal [m], collided)."""
    limits = RobotLimits()
    pose, vel = np.zeros(3), np.zeros(2)
    agent.reset()
    for _ in range(steps):
        rel = world_to_frame(goal.reshape(1, 2), pose)[0]
        obs = {"scan": scan(pose, segments), "velocity": vel.astype(np.float32),
               "goal": np.array([np.hypot(*rel), np.arctan2(rel[1], rel[0])], dtype=np.float32)}
        action, _ = agent.predict(obs)
        vel = np.array(limits.denormalize(action))
        pose = integrate_unicycle(pose, vel[0], vel[1], limits.dt)
        if np.linalg.norm(pose[:2] - goal) < 0.3:
            return float(np.linalg.norm(pose[:2] - goal)), False
        if scan(pose, segments).min() < limits.radius:
            return float(np.linalg.norm(pose[:2] - goal)), True
    return float(np.linalg.norm(pose[:2] - goal)), False


U_SHAPE = np.array([[[2.0, -1.2], [2.0, 1.2]], [[2.0, 1.2], [1.0, 1.2]], [[2.0, -1.2], [1.0, -1.2]]])
DOOR = np.array([[[2.0, -5.0], [2.0, -0.5]], [[2.0, 0.5], [2.0, 5.0]]])  # a wall at x = 2 m with a 1 m door at y = 0


@pytest.mark.parametrize("world,goal", [(U_SHAPE, np.array([4.0, 0.0])), (DOOR, np.array([4.0, 2.0]))],
                         ids=["u_shape", "door"])
def test_ros_dwa_finds_its_way_where_dwa_stalls(world: np.ndarray, goal: np.ndarray) -> None:
    ros_left, ros_hit = drive(RosDwaAgent(), world, goal)
    assert ros_left < 0.3 and not ros_hit
    dwa_left, _ = drive(DwaAgent(), world, goal)
    assert dwa_left > 1.0  # the straight-line DWA stays stuck in front of the wall


def _obs(points: np.ndarray, goal: np.ndarray) -> dict[str, np.ndarray]:
    """An observation whose scan sees the wall segments ``points`` from the origin."""
    return {"scan": points, "velocity": np.array([0.3, 0.0], dtype=np.float32),
            "goal": np.array([np.hypot(*goal), np.arctan2(goal[1], goal[0])], dtype=np.float32)}


@pytest.mark.parametrize("world,goal", [
    (np.array([[[2.9, 0.0], [3.1, 0.0]], [[3.0, -0.1], [3.0, 0.1]]]), np.array([3.0, 0.0])),  # a person on the goal
    (np.array([[[2.0, -8.0], [2.0, 8.0]]]), np.array([3.0, 0.0])),  # behind a wall across the whole window
], ids=["person_on_goal", "unreachable"])
def test_no_path_stops_and_says_so(world: np.ndarray, goal: np.ndarray) -> None:
    agent = RosDwaAgent()
    action, _ = agent.predict(_obs(scan(np.zeros(3), world), goal))
    v, _ = agent.limits.denormalize(action)
    assert agent.step_trace() == {"status": "no_path"}
    assert v == pytest.approx(max(0.0, 0.3 - agent.limits.accel_max * agent.limits.dt))  # braking


def test_a_goal_beyond_the_window_is_planned_to_through_it() -> None:
    agent = RosDwaAgent()
    action, _ = agent.predict(_obs(scan(np.zeros(3), DOOR), np.array([30.0, 0.0])))
    assert agent.step_trace() == {"status": "ok"}
    assert agent.limits.denormalize(action)[0] > 0.3  # drives on towards the door


def test_social_layers_follow_social_navigation_layers() -> None:
    cm = Costmap.from_scan(np.zeros((0, 2)))
    person, walking_at_robot = np.array([[3.025, 0.025]]), np.array([[-1.0, 0.0]])  # at a cell centre
    cm.add(proxemic_layer(cm, person, walking_at_robot))
    ahead, behind, side = cm.cost_at(person + np.array([[-0.5, 0.0], [0.5, 0.0], [0.0, 0.5]]))
    assert cm.cost_at(person[0]) == 77  # the amplitude at the person
    assert ahead > behind == side  # elongated along the velocity (factor 1 + 5 |v|), round behind
    assert behind == np.floor(77 * np.exp(-(0.5**2) / (2 * 0.25)))
    passing = Costmap.from_scan(np.zeros((0, 2)))
    passing.add(passing_layer(passing, person, walking_at_robot))
    their_right, their_left = passing.cost_at(person + np.array([[0.0, 0.5], [0.0, -0.5]]))
    assert their_right > 0 and their_left == 0  # the robot is pushed to its own right (y < 0)
    assert np.all(proxemic_layer(cm, np.zeros((0, 2)), np.zeros((0, 2))) == 0)


def test_social_dwa_keeps_right_of_an_oncoming_person() -> None:
    person = np.array([3.0, 0.0, -0.8, 0.0, 0.3])  # x, y, vx, vy, ...: walking at the robot
    obs = _obs(np.full(271, SENSORS.scan_range, dtype=np.float32), np.array([6.0, 0.0]))  # open space
    obs["people"] = person[None, :].astype(np.float32)
    obs["people_mask"] = np.array([1], dtype=np.int8)
    social = RosDwaAgent(layers=SOCIAL_LAYERS)
    _, omega = social.limits.denormalize(social.predict(obs)[0])
    assert social.step_trace() == {"status": "ok"} and omega < 0  # turns right


def test_a_far_goal_behind_a_wall_at_the_window_border_is_planned_to_a_free_cell_near_it() -> None:
    wall = np.stack([np.full(200, 4.7), np.linspace(-1.0, 1.0, 200)], axis=1)  # across the projection
    cm = Costmap.from_scan(wall)
    target = window_goal(np.array([20.0, 0.0]), cm)
    assert cm.cost_at(target) < 253 and np.linalg.norm(target - [4.7, 0.0]) < 1.5
    assert window_goal(np.array([3.0, 1.0]), cm) == pytest.approx([3.0, 1.0])  # inside: the goal itself
