"""Tests of the PyBullet facade (usan_gym.envs.world.World) in hand-made scenes, and client/memory leaks."""

from __future__ import annotations

import gc
import math

import gymnasium as gym
import numpy as np
import psutil
import pybullet as p
import pytest

import usan_gym  # noqa: F401 - registers the ids
from usan_gym.envs.layout import Box, Layout, PersonSpec
from usan_gym.envs.tracking import detections_from_segmentation
from usan_gym.envs.world import PARKED_Z, World
from usan_gym.scenario import AppearanceConfig, CameraConfig, DetectionConfig, LaserConfig
from usan_gym.types import DETECTION_CLASSES

HALF_X, HALF_Y = 3.0, 2.0  # inner faces of the 6 x 4 m room [m]
THICK = 0.1
ROBOT_R = 0.26
SMALL = {"sensors": {"camera": {"width": 16, "height": 16}, "laser": {"beams": 31}},
         "task": {"max_episode_steps": 40}}


def box_room(extra: list[Box] | None = None, people: list[PersonSpec] | None = None) -> Layout:
    """A closed 6 x 4 m room centred on the origin: inner wall faces at x = +-3, y = +-2."""
    walls = [
        Box("wall", (HALF_X + THICK / 2, 0.0, 1.0), (THICK, 2 * HALF_Y + 2 * THICK, 2.0)),
        Box("wall", (-HALF_X - THICK / 2, 0.0, 1.0), (THICK, 2 * HALF_Y + 2 * THICK, 2.0)),
        Box("wall", (0.0, HALF_Y + THICK / 2, 1.0), (2 * HALF_X + 2 * THICK, THICK, 2.0)),
        Box("wall", (0.0, -HALF_Y - THICK / 2, 1.0), (2 * HALF_X + 2 * THICK, THICK, 2.0)),
    ]
    return Layout(bounds=(-3.5, -2.5, 3.5, 2.5), boxes=walls + (extra or []), regions=[], people=people or [],
                  robot_start=np.zeros(3), waypoints=np.zeros((1, 2)))


def make_world(layout: Layout, laser: LaserConfig, camera: CameraConfig | None = None) -> World:
    world = World(camera or CameraConfig(width=16, height=16), laser, ROBOT_R)
    world.build(layout, np.random.default_rng(0), AppearanceConfig())
    return world


def expected_ranges(pose: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Distance from (x, y) along yaw + angle to the inner faces of the box room [m] (ray/rectangle)."""
    theta = pose[2] + angles
    c, s = np.cos(theta), np.sin(theta)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (HALF_X - pose[0]) / c, np.where(c < 0, (-HALF_X - pose[0]) / c, np.inf))
        ty = np.where(s > 0, (HALF_Y - pose[1]) / s, np.where(s < 0, (-HALF_Y - pose[1]) / s, np.inf))
    return np.minimum(tx, ty)


@pytest.fixture
def world_360():
    """The box room with a noiseless 360 deg laser, one beam per degree (index i = angle i - 180 deg)."""
    world = make_world(box_room(), LaserConfig(beams=361, fov=360.0, noise_std=0.0))
    yield world
    world.close()


# ------------------------------------------------------------------------------ laser


def test_laser_reads_wall_distances_at_an_offset_pose(world_360):
    pose = np.array([0.7, -0.4, 0.3])
    world_360.set_robot_pose(pose)
    scan = world_360.scan(pose, np.random.default_rng(0))
    assert scan.shape == (361,) and scan.dtype == np.float32
    angles = np.radians(np.arange(-180, 181))
    expected = expected_ranges(pose, angles)
    np.testing.assert_allclose(scan, expected, atol=0.02)
    # Named beams, by hand: the robot faces 0.3 rad; distances along its front/left/back/right.
    front, left, back, right = scan[180], scan[270], scan[0], scan[90]
    assert front == pytest.approx(min((3.0 - 0.7) / math.cos(0.3), (2.0 + 0.4) / math.sin(0.3)), abs=0.02)
    assert left == pytest.approx(min((2.0 + 0.4) / math.cos(0.3), (0.7 + 3.0) / math.sin(0.3)), abs=0.02)
    assert back == pytest.approx((0.7 + 3.0) / math.cos(0.3), abs=0.02)
    assert right == pytest.approx((2.0 - 0.4) / math.cos(0.3), abs=0.02)
    assert scan[0] == pytest.approx(scan[360], abs=1e-6)  # -180 and +180 deg are the same beam
    diagonal = scan[180 + 45]
    assert diagonal == pytest.approx(float(expected_ranges(pose, np.array([np.pi / 4]))[0]), abs=0.02)


def test_laser_axis_aligned_at_centre_of_room(world_360):
    pose = np.array([0.0, 0.0, 0.0])
    world_360.set_robot_pose(pose)
    scan = world_360.scan(pose, np.random.default_rng(0))
    assert scan[180] == pytest.approx(3.0, abs=0.02)  # front: +x face
    assert scan[270] == pytest.approx(2.0, abs=0.02)  # left: +y face
    assert scan[0] == pytest.approx(3.0, abs=0.02)  # back
    assert scan[90] == pytest.approx(2.0, abs=0.02)  # right
    assert scan[180 + 45] == pytest.approx(2.0 * math.sqrt(2.0), abs=0.02)
    # Beams rotate with the robot: at yaw pi/2 the front beam sees the +y face.
    turned = np.array([0.0, 0.0, np.pi / 2])
    world_360.set_robot_pose(turned)
    scan = world_360.scan(turned, np.random.default_rng(0))
    assert scan[180] == pytest.approx(2.0, abs=0.02)
    assert scan[270] == pytest.approx(3.0, abs=0.02)


def test_default_270_laser_is_counter_clockwise_from_minus_fov_half():
    world = make_world(box_room(), LaserConfig(beams=271, fov=270.0, noise_std=0.0))
    try:
        pose = np.array([-1.0, 0.5, -0.6])
        world.set_robot_pose(pose)
        scan = world.scan(pose, np.random.default_rng(0))
        angles = np.radians(np.linspace(-135.0, 135.0, 271))
        np.testing.assert_allclose(scan, expected_ranges(pose, angles), atol=0.02)
    finally:
        world.close()


def test_beams_beyond_range_read_range_max():
    world = make_world(box_room(), LaserConfig(beams=361, fov=360.0, noise_std=0.0, range_max=2.5))
    try:
        pose = np.array([0.7, -0.4, 0.3])
        world.set_robot_pose(pose)
        scan = world.scan(pose, np.random.default_rng(0))
        expected = expected_ranges(pose, np.radians(np.arange(-180, 181)))
        far, near = expected > 2.5 + 0.03, expected < 2.5 - 0.03
        assert far.sum() > 50 and near.sum() > 50
        assert np.all(scan[far] == np.float32(2.5))
        np.testing.assert_allclose(scan[near], expected[near], atol=0.02)
        assert scan.max() <= 2.5
    finally:
        world.close()


def test_laser_noise_is_seeded():
    world = make_world(box_room(), LaserConfig(beams=61, fov=360.0, noise_std=0.05))
    try:
        pose = np.array([0.2, 0.1, 0.0])
        world.set_robot_pose(pose)
        a = world.scan(pose, np.random.default_rng(3))
        b = world.scan(pose, np.random.default_rng(3))
        c = world.scan(pose, np.random.default_rng(4))
        assert np.array_equal(a, b) and not np.array_equal(a, c)
        expected = expected_ranges(pose, np.radians(np.linspace(-180, 180, 61)))
        assert 0.01 < np.std(a - expected) < 0.1
    finally:
        world.close()


def test_laser_sees_a_persons_legs_and_not_a_parked_person():
    person = PersonSpec("static", np.array([1.5, 0.0]), np.pi)
    world = make_world(box_room(people=[person]), LaserConfig(beams=361, fov=360.0, noise_std=0.0))
    try:
        pose = np.array([0.0, 0.0, 0.0])
        world.set_robot_pose(pose)
        world.set_people(np.array([[1.5, 0.0]]), np.array([0.0]), np.array([True]))
        scan = world.scan(pose, np.random.default_rng(0))
        # Legs at (1.5, +-0.11) in the person's frame (heading 0 -> y offsets), radius 0.07.
        leg_bearing = math.atan2(0.11, 1.5)
        beam = 180 + round(math.degrees(leg_bearing))
        assert scan[beam] == pytest.approx(math.hypot(1.5, 0.11) - 0.07, abs=0.04)
        assert scan[180 - round(math.degrees(leg_bearing))] < 2.0
        world.set_people(np.array([[1.5, 0.0]]), np.array([0.0]), np.array([False]))
        parked = world.person_pose(0)[0]
        assert parked[2] == PARKED_Z
        scan = world.scan(pose, np.random.default_rng(0))
        assert scan[180] == pytest.approx(3.0, abs=0.02)
    finally:
        world.close()


# ------------------------------------------------------------------------------ camera


def test_camera_image_and_segmentation_ids_map_through_body_class():
    world = make_world(box_room(), LaserConfig(beams=31, noise_std=0.0),
                       CameraConfig(width=16, height=12))
    try:
        pose = np.array([0.0, 0.0, 0.0])
        world.set_robot_pose(pose)
        rgb, seg = world.camera_image(pose, segmentation=True)
        assert rgb.shape == (12, 16, 3) and rgb.dtype == np.uint8 and rgb.flags.c_contiguous
        assert seg.shape == (12, 16) and np.issubdtype(seg.dtype, np.integer)
        ids = np.unique(seg)
        assert np.all((ids == -1) | ((ids >= 0) & (ids < len(world.body_class))))
        assert np.all(world.body_class[ids[ids >= 0]] == -1)  # walls only: nothing detectable
        assert world.robot_id not in ids  # the camera does not see the robot's own body
        rgb_only, none = world.camera_image(pose, segmentation=False)
        assert none is None and np.array_equal(rgb_only, rgb)
    finally:
        world.close()


def test_artwork_in_front_of_the_camera_is_detected():
    artwork = Box("artwork", (2.0, 0.0, 1.0), (1.4, 0.05, 1.0), yaw=np.pi / 2, color=(0.9, 0.1, 0.1, 1.0),
                  texture="painting")
    world = make_world(box_room(extra=[artwork]), LaserConfig(beams=31, noise_std=0.0),
                       CameraConfig(width=32, height=32))
    try:
        pose = np.array([0.0, 0.0, 0.0])
        world.set_robot_pose(pose)
        rgb, seg = world.camera_image(pose, segmentation=True)
        art_class = DETECTION_CLASSES.index("artwork")
        classes = np.where(seg >= 0, world.body_class[np.clip(seg, 0, None)], -1)
        art_pixels = classes == art_class
        assert art_pixels[16, 16] and 100 < art_pixels.sum() < 32 * 32
        cfg = DetectionConfig(box_noise_std=0.0, miss_prob=0.0)
        dets, mask = detections_from_segmentation(seg, world.body_class, cfg, np.random.default_rng(0))
        assert mask.sum() == 1
        cls, u_min, u_max, v_min, v_max, score = dets[np.argmax(mask)]
        assert cls == art_class and 0 < score <= 1
        assert u_min < 0.5 < u_max and v_min < 0.5 < v_max
        # The artwork is 1.4 m wide at 1.9 m (its face): about 2 atan(0.7 / 1.9) of the 60 deg HFOV.
        expected_width = 2 * math.degrees(math.atan(0.7 / 1.9)) / 60.0
        assert u_max - u_min == pytest.approx(expected_width, abs=0.08)
        # Turned away, it is out of view.
        back = np.array([0.0, 0.0, np.pi])
        world.set_robot_pose(back)
        _, seg = world.camera_image(back, segmentation=True)
        dets, mask = detections_from_segmentation(seg, world.body_class, cfg, np.random.default_rng(0))
        assert mask.sum() == 0
    finally:
        world.close()


# ------------------------------------------------------------------------------ contacts


def test_robot_contacts():
    person = PersonSpec("static", np.array([-1.5, 0.5]), 0.0)
    world = make_world(box_room(people=[person]), LaserConfig(beams=31, noise_std=0.0))
    try:
        world.set_people(np.array([[-1.5, 0.5]]), np.array([0.0]), np.array([True]))
        world.set_robot_pose(np.array([0.5, 0.0, 0.0]))
        assert world.robot_contacts() == (False, False)
        world.set_robot_pose(np.array([HALF_X - ROBOT_R - 0.05, 0.0, 0.0]))  # 5 cm from the face
        assert world.robot_contacts() == (False, False)
        world.set_robot_pose(np.array([HALF_X - ROBOT_R + 0.05, 0.0, 1.0]))  # 5 cm into the wall
        assert world.robot_contacts() == (False, True)
        world.set_robot_pose(np.array([2.9, 1.9, 0.0]))  # in a corner: two walls
        assert world.robot_contacts() == (False, True)
        world.set_robot_pose(np.array([-1.5, 0.5 - 0.3, 0.0]))  # overlapping the person's leg
        assert world.robot_contacts() == (True, False)
        world.set_people(np.array([[-1.5, 0.5]]), np.array([0.0]), np.array([False]))  # the person left
        assert world.robot_contacts() == (False, False)
    finally:
        world.close()


def test_close_twice_disconnects():
    art = Box("artwork", (1.0, 0.0, 1.0), (0.5, 0.02, 0.5), texture="painting")
    world = make_world(box_room(extra=[art]), LaserConfig(beams=31))
    client, textures = world.client, world._texture_dir
    assert p.getConnectionInfo(client)["isConnected"] == 1
    assert textures.is_dir()
    world.close()
    world.close()
    assert p.getConnectionInfo(client)["isConnected"] == 0
    assert not textures.exists()


def test_an_env_without_the_camera_creates_no_bodies_and_a_late_render_matches_the_camera_env():
    """The PyBullet scene is built on first use; the random draws of a build do not depend on that.

    An env observing without the image never creates a body; rendering its camera late (after 15
    steps) gives exactly the frame the image-observing env of the same seed and actions observed.
    """
    no_image = gym.make("usan/ArtGallery-v0", observe=["scan", "goal", "velocity"])
    full = gym.make("usan/ArtGallery-v0", observe=["image", "scan", "goal", "velocity"])  # same random draws
    try:
        no_image.reset(seed=3)
        full.reset(seed=3)
        client = no_image.unwrapped.world.client
        actions = np.random.default_rng(0).uniform(-1, 1, (15, 2)).astype(np.float32)
        for action in actions:
            obs_n, *_ = no_image.step(action)
            obs_f, *_ = full.step(action)
            np.testing.assert_array_equal(obs_n["scan"], obs_f["scan"])
        assert p.getNumBodies(physicsClientId=client) == 0
        late = no_image.unwrapped.robot_camera()
        assert p.getNumBodies(physicsClientId=client) > 0
        np.testing.assert_array_equal(late, obs_f["image"])
        world_n, world_f = no_image.unwrapped.world, full.unwrapped.world
        np.testing.assert_array_equal(world_n.body_class, world_f.body_class)
        assert world_n.person_ids == world_f.person_ids
    finally:
        no_image.close()
        full.close()


def test_scene_queries_before_any_build_say_so():
    world = World(CameraConfig(width=16, height=16), LaserConfig(beams=31), ROBOT_R)
    try:
        with pytest.raises(RuntimeError, match="build"):
            world.ensure_scene()
    finally:
        world.close()


# ------------------------------------------------------------------------------ leaks


def test_make_close_cycles_leak_no_clients_and_no_memory():
    process = psutil.Process()
    clients: list[int] = []
    rss: dict[int, int] = {}
    for cycle in range(1, 101):
        env = gym.make("usan/Hallway-v0", scenario_overrides=SMALL)
        env.reset(seed=cycle)
        client, textures = env.unwrapped.world.client, env.unwrapped.world._texture_dir
        clients.append(client)
        env.close()
        assert not textures.exists()
        assert p.getConnectionInfo(client)["isConnected"] == 0, f"cycle {cycle}: client {client} still open"
        if cycle in (20, 100):
            gc.collect()
            rss[cycle] = process.memory_info().rss
    # Client slots are reused: the ids do not pile up over the cycles.
    assert max(clients) <= clients[0] + 1, clients
    fresh = p.connect(p.DIRECT)
    try:
        assert 0 <= fresh <= clients[0] + 1
    finally:
        p.disconnect(physicsClientId=fresh)
    growth_mb = (rss[100] - rss[20]) / 2**20
    assert growth_mb < 30.0, f"RSS grew by {growth_mb:.1f} MB over cycles 20..100"
