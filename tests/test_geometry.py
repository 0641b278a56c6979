from __future__ import annotations

import numpy as np
import pytest

from usan_gym.geometry import (
    box_corners,
    closest_point_on_segments,
    frame_to_world,
    point_segment_distance,
    points_in_polygon,
    segments_intersect,
    world_to_frame,
    wrap_angle,
)
from usan_gym.types import RobotLimits


def test_wrap_angle() -> None:
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert wrap_angle(-np.pi) == pytest.approx(-np.pi)


def test_frames_round_trip() -> None:
    pose = np.array([1.0, 2.0, np.pi / 2])
    assert np.allclose(world_to_frame(np.array([1.0, 4.0]), pose), [2.0, 0.0])
    pts = np.random.default_rng(0).normal(size=(5, 2))
    assert np.allclose(frame_to_world(world_to_frame(pts, pose), pose), pts)


def test_box_corners_and_polygon() -> None:
    corners = box_corners(np.array([1.0, 1.0]), np.array([2.0, 1.0]), np.pi / 2)
    assert np.allclose(np.sort(corners[:, 0]), [0.5, 0.5, 1.5, 1.5])
    inside = points_in_polygon(np.array([[1.0, 1.0], [1.0, 1.9], [1.6, 1.0]]), corners)
    assert inside.tolist() == [True, True, False]


def test_segment_helpers() -> None:
    seg = np.array([[[0.0, 0.0], [2.0, 0.0]]])
    assert point_segment_distance(np.array([[1.0, 1.0], [3.0, 0.0]]), seg)[:, 0] == pytest.approx([1.0, 1.0])
    point, dist = closest_point_on_segments(np.array([[1.0, -2.0]]), seg)
    assert np.allclose(point, [[1.0, 0.0]]) and dist[0] == pytest.approx(2.0)
    assert bool(segments_intersect(np.array([1.0, -1.0]), np.array([1.0, 1.0]), seg[0, 0], seg[0, 1]))
    assert not bool(segments_intersect(np.array([3.0, -1.0]), np.array([3.0, 1.0]), seg[0, 0], seg[0, 1]))


def test_robot_limits() -> None:
    lim = RobotLimits()
    assert lim.denormalize(np.array([-1.0, 1.0])) == pytest.approx((-0.2, 1.5))
    assert lim.denormalize(np.array([1.0, -1.0])) == pytest.approx((0.8, -1.5))
    assert np.allclose(lim.normalize(*lim.denormalize(np.array([0.3, -0.4]))), [0.3, -0.4])
    # acceleration limits: 1.0 m/s^2 and 3.0 rad/s^2 over 0.1 s
    assert lim.apply_acceleration_limits(0.8, 1.5, 0.0, 0.0) == pytest.approx((0.1, 0.3))
    with pytest.raises(ValueError, match="v_min"):
        RobotLimits(v_min=1.0, v_max=0.5)
