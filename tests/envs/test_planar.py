"""The planar laser and footprint contacts (envs/planar.py) against exact geometry and PyBullet's ray batch."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest

import usan_gym  # noqa: F401  (registers the envs)
from usan_gym.envs.layout import Box
from usan_gym.envs.planar import NO_HIT, PlanarSection, cast_circles
from usan_gym.envs.world import LEG_RADIUS

UNIT_WALL = Box("wall", (2.0, 0.0, 1.0), (1.0, 1.0, 2.0))  # the square x in [1.5, 2.5], y in [-0.5, 0.5]
EAST, NORTH = np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])


def test_a_ray_meets_the_near_face_of_a_box():
    section = PlanarSection([UNIT_WALL], 0.35)
    assert section.cast(np.zeros(2), EAST, 0.0)[0] == pytest.approx(1.5)
    assert section.cast(np.zeros(2), -EAST, 0.0)[0] == NO_HIT
    assert section.cast(np.array([0.0, 0.6]), EAST, 0.0)[0] == NO_HIT  # passes beside it
    assert section.cast(np.array([0.0, 0.5]), EAST, 0.0)[0] == pytest.approx(1.5)  # grazes its corner


def test_a_ray_that_begins_inside_or_past_the_near_face_meets_the_far_face():
    section = PlanarSection([UNIT_WALL], 0.35)
    assert section.cast(np.array([2.0, 0.0]), EAST, 0.0)[0] == pytest.approx(0.5)  # origin inside
    assert section.cast(np.array([1.3, 0.0]), EAST, 0.26)[0] == pytest.approx(1.2)  # near face 0.2 < start
    assert section.cast(np.array([1.0, 0.0]), EAST, 0.26)[0] == pytest.approx(0.5)


def test_a_yawed_box_and_the_plane_height_count():
    diamond = Box("table", (2.0, 0.0, 0.4), (1.0, 1.0, 0.8), yaw=math.pi / 4)
    section = PlanarSection([diamond], 0.35)
    assert section.cast(np.zeros(2), EAST, 0.0)[0] == pytest.approx(2.0 - math.sqrt(0.5))
    assert section.cast(np.zeros(2), NORTH, 0.0)[0] == NO_HIT
    assert PlanarSection([diamond], 0.9).cast(np.zeros(2), EAST, 0.0)[0] == NO_HIT  # above the table
    floor = Box("floor", (2.0, 0.0, 0.4), (1.0, 1.0, 0.8))
    assert PlanarSection([floor], 0.35).cast(np.zeros(2), EAST, 0.0)[0] == NO_HIT  # floors never collide


def _brute_force_hit(box: Box, origin: np.ndarray, direction: np.ndarray) -> float:
    """Distance [m] to ``box``'s footprint along a ray, by 1 mm marching (an independent reference)."""
    rel = origin + np.arange(0.0, 10.0, 1e-3)[:, None] * direction - np.asarray(box.center[:2])
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    local = rel @ np.array([[c, -s], [s, c]])  # rows: (x, y) in the box frame
    inside = np.all(np.abs(local) <= 0.5 * np.asarray(box.size[:2]), axis=1)
    return float(np.argmax(inside) * 1e-3) if inside.any() else NO_HIT


@pytest.mark.parametrize("yaw", [0.3, -0.3, 1.2, 2.5])
def test_a_long_yawed_box_is_met_where_it_stands(yaw):
    """A 2 x 0.4 m box at a yaw of either sign (a wrong rotation sign would swap the hits)."""
    bench = Box("furniture", (3.0, 0.5, 0.4), (2.0, 0.4, 0.8), yaw=yaw)
    section = PlanarSection([bench], 0.35)
    angles = np.linspace(-0.6, 0.8, 57)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ranges = section.cast(np.zeros(2), dirs, 0.0)
    expected = np.array([_brute_force_hit(bench, np.zeros(2), d) for d in dirs])
    assert np.isfinite(expected).sum() >= 5 and (~np.isfinite(expected)).sum() >= 5
    np.testing.assert_array_equal(np.isfinite(ranges), np.isfinite(expected))
    np.testing.assert_allclose(ranges[np.isfinite(ranges)], expected[np.isfinite(expected)], atol=2e-3)
    # the footprint test agrees with the same box
    corner = bench.footprint()[0]
    outward = corner - np.asarray(bench.center[:2])
    outward /= np.linalg.norm(outward)
    assert PlanarSection([bench], 0.02, 0.26).disc_touches(corner + 0.2 * outward, 0.2)
    assert not PlanarSection([bench], 0.02, 0.26).disc_touches(corner + 0.21 * outward, 0.2)


def test_a_ray_aimed_at_a_shared_corner_does_not_slip_through():
    section = PlanarSection([UNIT_WALL], 0.35)
    origin = np.array([-1.41, -0.64])
    corner = np.array([1.5, -0.5])
    direction = (corner - origin) / np.linalg.norm(corner - origin)
    assert section.cast(origin, direction[None], 0.27)[0] == pytest.approx(np.linalg.norm(corner - origin))


def test_a_ray_meets_a_circle_at_its_near_side_or_where_it_begins():
    centers = np.array([[3.0, 0.0], [1.0, 5.0]])
    assert cast_circles(np.zeros(2), EAST, 0.0, centers, 0.1)[0] == pytest.approx(2.9)
    assert cast_circles(np.zeros(2), -EAST, 0.0, centers, 0.1)[0] == NO_HIT
    # beginning inside the circle, the ray is blocked where it begins
    assert cast_circles(np.array([2.8, 0.0]), EAST, 0.15, centers, 0.1)[0] == pytest.approx(0.15)
    # a circle wholly nearer than the rays' start is not seen
    assert cast_circles(np.zeros(2), EAST, 0.5, np.array([[0.2, 0.0]]), 0.1)[0] == NO_HIT
    # off-centre: distance to the circle along the chord
    hit = cast_circles(np.zeros(2), EAST, 0.0, np.array([[3.0, 0.06]]), 0.1)[0]
    assert hit == pytest.approx(3.0 - math.sqrt(0.1**2 - 0.06**2))


def test_the_footprint_touches_a_box_within_its_radius_or_from_inside():
    section = PlanarSection([UNIT_WALL], 0.02, 0.26)
    assert not section.disc_touches(np.array([1.0, 0.0]), 0.49)
    assert section.disc_touches(np.array([1.0, 0.0]), 0.5)
    assert section.disc_touches(np.array([2.0, 0.2]), 0.1)  # centre inside
    corner_gap = math.hypot(0.3, 0.3)
    assert not section.disc_touches(np.array([2.8, 0.8]), corner_gap - 0.01)
    assert section.disc_touches(np.array([2.8, 0.8]), corner_gap)
    high = Box("artwork", (2.0, 0.0, 1.5), (1.0, 1.0, 1.0))  # hangs above the robot's body
    assert not PlanarSection([high], 0.02, 0.26).disc_touches(np.array([2.0, 0.0]), 0.25)


def _pybullet_ranges(world, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PyBullet's ray batch over the laser's beams from ``pose``: ranges [m] and hit body ids."""
    world.sync_bodies()
    cfg = world.laser_config
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dirs = world._beam_dirs @ np.array([[c, s], [-s, c]])
    z = np.full((len(dirs), 1), cfg.mount_height)
    froms = np.hstack([pose[:2] + world._beam_start * dirs, z])
    tos = np.hstack([pose[:2] + cfg.range_max * dirs, z])
    hits = p.rayTestBatch(froms, tos, physicsClientId=world.client)
    fraction = np.array([h[2] for h in hits])
    return world._beam_start + fraction * (cfg.range_max - world._beam_start), np.array([h[0] for h in hits])


@pytest.mark.parametrize("env_id", ["usan/Hallway-v0", "usan/JoinQueue-v0", "usan/MultiContext-v0"])
def test_the_planar_scan_agrees_with_pybullets_ray_batch(env_id):
    """Over a seeded random drive: walls to 1e-6 m, legs to a few millimetres.

    PyBullet's ray test against a cylinder is a convex cast with a margin: on the beams both see a
    leg, its range differs by 0.1-0.2 mm (median), 1 mm (90th percentile) and 3-5 mm (99th), and it
    hits a few beams that pass just outside a leg (left out here); walls are a triangle mesh and agree
    exactly.
    """
    env = gym.make(env_id, observe=["goal"])
    try:
        env.reset(seed=5)
        inner, rng = env.unwrapped, np.random.default_rng(0)
        wall_errors, leg_errors = [], []
        for _ in range(30):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2))
            if terminated or truncated:
                env.reset(seed=int(rng.integers(100)))
            world = inner.world
            reference, body = _pybullet_ranges(world, inner._pose)
            ranges = world._cast(inner._pose)
            error = np.abs(ranges - reference)
            wall_errors.append(error[body == world.static_id])
            c, s = math.cos(inner._pose[2]), math.sin(inner._pose[2])
            dirs = world._beam_dirs @ np.array([[c, s], [-s, c]])
            legs = cast_circles(inner._pose, dirs, world._beam_start, world.leg_centers(), LEG_RADIUS)
            on_leg = np.isin(body, world.person_ids) & (legs < NO_HIT)  # both see a leg
            leg_errors.append(error[on_leg])
        walls, legs_seen = np.concatenate(wall_errors), np.concatenate(leg_errors)
        assert len(walls) > 1000 and len(legs_seen) > 20
        assert np.mean(walls < 1e-6) > 0.999
        assert np.median(legs_seen) < 5e-4 and np.mean(legs_seen < 3e-3) > 0.95
    finally:
        env.close()
