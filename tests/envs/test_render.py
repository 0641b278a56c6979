"""Tests for the top-down renderer, the display camera, the human window, composition and animation writing."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio_v2
import imageio.v3 as iio
import numpy as np
import pytest

import usan_gym  # noqa: F401  (registers the envs)
from usan_gym.envs import display
from usan_gym.envs.display import DisplayUnavailableError, NoDisplayWarning, TkWindow
from usan_gym.envs.layout import ActivityZone, Box, CorridorSpec, GroupSpec, Layout, PersonSpec, QueueSpec, Region
from usan_gym.envs.palette import (
    BOX_COLORS,
    CONTEXT_COLORS,
    CURRENT_WAYPOINT_COLOR,
    FLOOR_COLOR,
    GOAL_COLOR,
    PATH_COLOR,
    PERSON_COLOR,
    PLAN_COLOR,
    QUEUE_LINE_COLOR,
    ROBOT_COLOR,
    SCALE_BAR_COLOR,
)
from usan_gym.envs.render import MARGIN, TopDownRenderer, compose_side_by_side, queue_tail, scene_bounds
from usan_gym.envs.state import WorldState
from usan_gym.experiments.video import save_animation
from usan_gym.types import Context

ROBOT_R = 0.26
PERSON_R = 0.25
ARTWORK_COLOR = (0.9, 0.1, 0.1, 1.0)


def make_layout() -> Layout:
    """10 x 6 m room: walls along y = 0 and y = 6, an artwork, a spectator, a group of 3, a queue of 3."""
    people = [
        PersonSpec("spectator", np.array([2.0, 4.0]), np.pi / 2, attends=2),  # 0
        PersonSpec("o_formation", np.array([6.0, 4.8]), -np.pi / 2, group=0),  # 1
        PersonSpec("o_formation", np.array([5.3, 3.6]), 0.5, group=0),  # 2
        PersonSpec("o_formation", np.array([6.7, 3.6]), 2.6, group=0),  # 3
        PersonSpec("queue", np.array([8.0, 1.5]), 0.0, queue=0, queue_index=0),  # 4
        PersonSpec("queue", np.array([8.0, 2.3]), -np.pi / 2, queue=0, queue_index=1),  # 5
        PersonSpec("queue", np.array([8.0, 3.1]), -np.pi / 2, queue=0, queue_index=2),  # 6
    ]
    return Layout(
        bounds=(0.0, 0.0, 10.0, 6.0),
        boxes=[
            Box("wall", (5.0, 0.1, 1.0), (10.0, 0.2, 2.0)),
            Box("wall", (5.0, 5.9, 1.0), (10.0, 0.2, 2.0)),
            Box("artwork", (2.0, 5.6, 1.5), (1.6, 0.3, 0.8), color=ARTWORK_COLOR),
        ],
        regions=[
            Region("gallery", Context.ART_GALLERY, np.array([[0.0, 0.0], [4, 0], [4, 6], [0, 6]])),
            Region("hall", Context.HALLWAY, np.array([[4.0, 0.0], [10, 0], [10, 6], [4, 6]])),
        ],
        people=people,
        robot_start=np.array([1.0, 1.0, 0.0]),
        waypoints=np.array([[3.0, 1.0], [9.0, 5.0]]),
        groups=[GroupSpec(np.array([6.0, 4.0]), 0.8, [1, 2, 3], 0.5, np.array([6.0, 3.2, np.pi / 2]))],
        queues=[QueueSpec([4, 5, 6], np.array([8.0, 1.0]), np.array([0.0, 1.0]), 0.8)],
        activity_zones=[ActivityZone(0, 2, np.array([[1.2, 3.8], [2.8, 3.8], [2.8, 5.45], [1.2, 5.45]]))],
        corridors=[CorridorSpec(np.array([4.0, 1.0]), np.array([10.0, 1.0]), 2.0)],
    )


def make_state(layout: Layout, robot_pose: tuple[float, float, float] = (1.0, 1.5, 0.0),
               waypoint_index: int = 0) -> WorldState:
    """People at their layout positions, all active."""
    pos = np.stack([p.position for p in layout.people])
    n = len(pos)
    return WorldState(
        time=0.0,
        robot_pose=np.array(robot_pose, dtype=float),
        robot_velocity=np.zeros(2),
        people_positions=pos,
        people_velocities=np.zeros((n, 2)),
        people_headings=np.array([p.heading for p in layout.people]),
        people_active=np.ones(n, dtype=bool),
        waypoint_index=waypoint_index,
    )


@pytest.fixture(scope="module")
def layout() -> Layout:
    return make_layout()


@pytest.fixture(scope="module")
def renderer(layout: Layout) -> TopDownRenderer:
    return TopDownRenderer(layout, ROBOT_R, PERSON_R)


def pixel(image: np.ndarray, r: TopDownRenderer, point: tuple[float, float]) -> tuple[int, ...]:
    row, col = r.pixel_index(np.array(point))
    return tuple(int(c) for c in image[row, col])


def color_mask(image: np.ndarray, color: tuple[int, int, int]) -> np.ndarray:
    return np.all(image == np.array(color, dtype=np.uint8), axis=-1)


def test_shape_and_scale(layout: Layout, renderer: TopDownRenderer) -> None:
    # spans with the 0.5 m margin on each side: 11 x 7 m; the larger side fits 480 px.
    assert renderer.pixels_per_metre == pytest.approx(480 / 11)
    assert renderer.shape == (round(7 * 480 / 11), 480, 3)
    img = renderer.render(make_state(layout))
    assert img.dtype == np.uint8
    assert img.shape == renderer.shape
    fixed = TopDownRenderer(layout, ROBOT_R, PERSON_R, pixels_per_metre=20.0)
    assert fixed.render(make_state(layout)).shape == (140, 220, 3)
    small = TopDownRenderer(layout, ROBOT_R, PERSON_R, max_size=110)
    assert small.render(make_state(layout)).shape == (70, 110, 3)


def test_world_to_pixel_is_y_up(renderer: TopDownRenderer) -> None:
    s = renderer.pixels_per_metre
    uv = renderer.world_to_pixel(np.array([[-0.5, 6.5], [10.5, -0.5], [0.0, 6.0]]))
    np.testing.assert_allclose(uv, [[0.0, 0.0], [11 * s, 7 * s], [0.5 * s, 0.5 * s]])


def test_robot_colour_at_robot_pixel(layout: Layout, renderer: TopDownRenderer) -> None:
    img = renderer.render(make_state(layout, robot_pose=(1.0, 1.5, 0.0)))
    # off the heading line (which runs along +x from the centre)
    assert pixel(img, renderer, (0.9, 1.4)) == ROBOT_COLOR
    assert pixel(img, renderer, (0.9, 1.6)) == ROBOT_COLOR
    # outside the robot's disc it is not the robot colour
    assert pixel(img, renderer, (1.0, 1.5 + ROBOT_R + 0.1)) != ROBOT_COLOR


def test_person_drawn_and_inactive_person_not(layout: Layout, renderer: TopDownRenderer) -> None:
    state = make_state(layout)
    img = renderer.render(state)
    bg = renderer.background
    person = (2.0 - 0.1, 4.0 - 0.1)  # spectator, heading +y: off the heading tick
    assert pixel(img, renderer, person) != pixel(bg, renderer, person)
    assert pixel(img, renderer, person) == PERSON_COLOR
    state.people_active[0] = False
    img2 = renderer.render(state)
    assert pixel(img2, renderer, person) == pixel(bg, renderer, person)


def test_personal_space_ring_tints_floor(layout: Layout, renderer: TopDownRenderer) -> None:
    img = renderer.render(make_state(layout))
    bg = renderer.background
    inside_ring = (2.0 + PERSON_R + 1.0, 4.0)  # 1.0 m beyond the spectator's body: inside the 1.2 m ring
    outside_ring = (2.0 + PERSON_R + 1.3, 4.0)
    intimate = (2.0 + PERSON_R + 0.3, 4.0)  # inside the 0.45 m ring
    assert pixel(img, renderer, inside_ring) != pixel(bg, renderer, inside_ring)
    assert pixel(img, renderer, outside_ring) == pixel(bg, renderer, outside_ring)
    assert pixel(img, renderer, intimate) not in (pixel(bg, renderer, intimate), pixel(img, renderer, inside_ring))


@pytest.mark.parametrize(("y", "upper"), [(5.3, True), (0.7, False)])
def test_y_axis_points_up(layout: Layout, renderer: TopDownRenderer, y: float, upper: bool) -> None:
    img = renderer.render(make_state(layout, robot_pose=(9.3, y, np.pi)))
    rows, cols = np.nonzero(color_mask(img, ROBOT_COLOR))
    assert rows.size > 50
    assert (rows.mean() < img.shape[0] / 2) == upper
    assert cols.mean() > img.shape[1] / 2  # x grows to the right


def test_static_background(layout: Layout, renderer: TopDownRenderer) -> None:
    bg = renderer.background
    s = renderer.pixels_per_metre
    # a plain floor; walls and artwork by kind
    assert pixel(bg, renderer, (2.0, 2.5)) == FLOOR_COLOR
    assert pixel(bg, renderer, (7.0, 3.0)) == FLOOR_COLOR
    assert pixel(bg, renderer, (5.0, 0.1)) == BOX_COLORS["wall"]
    assert pixel(bg, renderer, (5.0, 5.9)) == BOX_COLORS["wall"]
    assert pixel(bg, renderer, (2.0, 5.6)) == (230, 26, 26)
    assert pixel(bg, renderer, (2.0 - 0.8 + 0.5 / s, 5.6)) != (230, 26, 26)  # the frame
    # the regions are thin outlines only: the hall's left edge x = 4 is a line of its colour, 1-2 px wide
    row = renderer.pixel_index(np.array([4.0, 2.5]))[0]
    c0, c1 = renderer.pixel_index(np.array([[3.8, 2.5], [4.2, 2.5]]))[:, 1]
    outline = color_mask(bg[row : row + 1, c0:c1], CONTEXT_COLORS[Context.HALLWAY])
    assert 1 <= outline.sum() <= 2
    # the corridor centre line is drawn (dashed) on y = 1
    row = renderer.pixel_index(np.array([7.0, 1.0]))[0]
    c0, c1 = renderer.pixel_index(np.array([[4.2, 1.0], [9.8, 1.0]]))[:, 1]
    line = bg[row, c0:c1]
    on = ~np.all(line == np.array(FLOOR_COLOR, dtype=np.uint8), axis=-1)
    assert 0.3 < on.mean() < 0.9


def test_picture_is_cropped_to_the_walls_not_the_regions(layout: Layout) -> None:
    huge = Region("far", Context.QUEUE, np.array([[-30.0, -30.0], [40, -30], [40, 40], [-30, 40]]))
    wide = Layout(**{**layout.__dict__, "regions": [*layout.regions, huge]})
    wide_bounds = Layout(**{**wide.__dict__, "bounds": (-30.5, -30.5, 40.5, 40.5)})
    assert scene_bounds(wide_bounds) == (0.0, 0.0, 10.0, 6.0)  # walls, people, waypoints: not the regions
    r = TopDownRenderer(wide_bounds, ROBOT_R, PERSON_R)
    assert r.shape == TopDownRenderer(layout, ROBOT_R, PERSON_R).shape
    # extent: the image's outer edges in metres (whole pixels), the margin round the scene
    assert r.extent == pytest.approx((-MARGIN, 10 + MARGIN, -MARGIN, 6 + MARGIN), abs=1.0 / r.pixels_per_metre)
    x_left, x_right, y_bottom, y_top = r.extent
    np.testing.assert_allclose(r.world_to_pixel(np.array([[x_left, y_top], [x_right, y_bottom]])),
                               [[0.0, 0.0], [r.width, r.height]], atol=1e-9)


def test_scale_bar(renderer: TopDownRenderer) -> None:
    bg = renderer.background
    s = renderer.pixels_per_metre
    assert renderer.scale_bar_length == 2.0  # the longest of 0.5, 1, 2, 5, ... m within a fifth of 11 m
    c0, r0, c1, r1 = renderer.scale_bar_box
    bar = color_mask(bg[(r0 + r1) // 2], SCALE_BAR_COLOR)
    assert bar[c0:c1].all() and not bar[c1 + 1 : c1 + 20].any() and not bar[c0 - 20 : c0 - 1].any()
    assert c1 - c0 == round(2.0 * s)  # 2 m long
    assert r1 <= renderer.height and (r1 - r0) == 4
    label = bg[r0 - 16 : r0 - 1, c0:c1].max(axis=-1) < 100  # "2 m" written above the bar (anti-aliased)
    assert label.sum() > 10


def test_o_space_and_activity_zone_follow_the_metrics(layout: Layout, renderer: TopDownRenderer) -> None:
    state = make_state(layout)
    img = renderer.render(state)
    ospace = pixel(img, renderer, (6.0, 4.0))  # the O-space's centre: tinted red over the proxemic tint
    assert ospace[0] > ospace[1] + 40 and ospace[0] > ospace[2] + 40
    zone = (1.5, 5.2)  # inside the spectator's activity zone, beyond its personal space
    assert pixel(img, renderer, zone) != pixel(renderer.background, renderer, zone)
    assert pixel(img, renderer, zone)[0] > pixel(img, renderer, zone)[2]  # orange tint
    state.people_active[0] = False  # the spectator left: the metrics drop the zone, so does the picture
    assert pixel(renderer.render(state), renderer, zone) == pixel(renderer.background, renderer, zone)
    state.people_active[0] = True  # in the scene but walking out of it (people.visit_time): no zone either,
    state.people_attending = np.zeros(len(state.people_active), dtype=bool)  # only her personal space's tint
    without_zones = TopDownRenderer(Layout(**{**layout.__dict__, "activity_zones": []}), ROBOT_R, PERSON_R)
    assert pixel(renderer.render(state), renderer, zone) == pixel(without_zones.render(state), without_zones, zone)
    assert pixel(renderer.render(state), renderer, zone) != pixel(img, renderer, zone)


def test_renders_differ_only_where_things_moved(layout: Layout) -> None:
    renderer = TopDownRenderer(layout, ROBOT_R, PERSON_R)  # fresh: its cache has never been drawn on
    bg_before = renderer.background
    a_pose, b_pose = np.array([1.0, 1.5]), np.array([3.0, 2.5])
    a = renderer.render(make_state(layout, robot_pose=(*a_pose, 0.0)))
    b = renderer.render(make_state(layout, robot_pose=(*b_pose, 1.0)))
    np.testing.assert_array_equal(renderer.background, bg_before)  # rendering never touches the cache
    diff = np.any(a != b, axis=-1)
    assert diff.sum() > 100
    rows, cols = np.nonzero(diff)
    s = renderer.pixels_per_metre
    centres = renderer.world_to_pixel(np.stack([a_pose, b_pose]))
    uv = np.stack([cols + 0.5, rows + 0.5], axis=-1)
    near = np.linalg.norm(uv[:, None, :] - centres[None], axis=-1).min(axis=1)
    assert near.max() <= 1.5 * ROBOT_R * s + 3.0  # only the robot (and its heading line) changed
    # far from every dynamic element, a frame equals the cached background
    corner = renderer.pixel_index(np.array([[0.3, 0.9], [1.0, 0.5]]))
    (r0, c0), (r1, c1) = corner
    np.testing.assert_array_equal(a[r0:r1, c0:c1], bg_before[r0:r1, c0:c1])
    np.testing.assert_array_equal(b[r0:r1, c0:c1], bg_before[r0:r1, c0:c1])


def test_current_waypoint_highlighted(layout: Layout, renderer: TopDownRenderer) -> None:
    img0 = renderer.render(make_state(layout, waypoint_index=0))
    img1 = renderer.render(make_state(layout, waypoint_index=1))
    wp0, wp1 = (3.0, 1.0), (9.0, 5.0)
    assert pixel(img0, renderer, wp0) == CURRENT_WAYPOINT_COLOR
    assert pixel(img0, renderer, wp1) != CURRENT_WAYPOINT_COLOR
    assert pixel(img1, renderer, wp1) == CURRENT_WAYPOINT_COLOR
    assert pixel(img1, renderer, wp0) != CURRENT_WAYPOINT_COLOR
    # past the last waypoint nothing is highlighted
    done = renderer.render(make_state(layout, waypoint_index=2))
    assert not color_mask(done, CURRENT_WAYPOINT_COLOR).any()


def test_path_polyline(layout: Layout, renderer: TopDownRenderer) -> None:
    path = np.array([[0.5, 3.0], [3.5, 3.0], [3.5, 2.0]])
    img = renderer.render(make_state(layout), path=path)
    assert pixel(img, renderer, (1.0, 3.0)) == PATH_COLOR
    assert pixel(img, renderer, (3.5, 2.5)) == PATH_COLOR
    assert not color_mask(renderer.render(make_state(layout)), PATH_COLOR).any()


def test_queue_tail_and_line(layout: Layout, renderer: TopDownRenderer) -> None:
    q = layout.queues[0]
    state = make_state(layout)

    def tail() -> np.ndarray:
        return queue_tail(state.people_positions, state.people_active, q.members, q.service_point, q.axis,
                          q.spacing)

    np.testing.assert_allclose(tail(), [8.0, 3.9])  # last member + spacing * axis
    state.people_active[6] = False
    np.testing.assert_allclose(tail(), [8.0, 3.1])  # the last member left: behind the one before
    state.people_active[[4, 5]] = False
    np.testing.assert_allclose(tail(), [8.0, 1.0])  # empty queue: the service point
    # the queue line between members 4 and 5 is drawn over the floor (between their body discs)
    img = renderer.render(make_state(layout))
    assert pixel(img, renderer, (8.0, 1.8)) == QUEUE_LINE_COLOR
    # the line is the one the metrics test (the crowd's current members), when given
    state = make_state(layout)
    moved = [np.array([[8.0, 1.5], [9.0, 1.5]])]
    img = renderer.render(state, queue_lines=moved, goal=np.array([9.0, 3.0]))
    assert pixel(img, renderer, (8.6, 1.5)) == QUEUE_LINE_COLOR
    assert pixel(img, renderer, (8.0, 1.8)) != QUEUE_LINE_COLOR
    ring = renderer.pixel_index(np.array([9.0, 3.0]))
    r = int(round(max(3.0, 0.15 * renderer.pixels_per_metre)))
    around = color_mask(img[ring[0] - r - 2 : ring[0] + r + 3, ring[1] - r - 2 : ring[1] + r + 3], GOAL_COLOR)
    assert around.sum() > 10 and not around[r + 2, r + 2]  # a ring round the goal, open in its middle


def test_planned_trajectory(layout: Layout, renderer: TopDownRenderer) -> None:
    plan = np.array([[1.0, 1.5], [2.0, 2.0], [3.0, 2.0]])
    img = renderer.render(make_state(layout, robot_pose=(1.0, 1.5, 0.5)), plan=plan)
    assert pixel(img, renderer, (2.5, 2.0)) == PLAN_COLOR
    assert pixel(img, renderer, (3.0, 2.0)) == PLAN_COLOR  # the dot at its end
    assert not color_mask(renderer.render(make_state(layout)), PLAN_COLOR).any()


def test_scene_without_robot(layout: Layout, renderer: TopDownRenderer) -> None:
    picture = renderer.picture(make_state(layout, robot_pose=(1.0, 1.5, 0.0)), robot=False)
    assert not color_mask(picture.image, ROBOT_COLOR).any()
    assert pixel(picture.image, renderer, (2.0 - 0.1, 4.0 - 0.1)) == PERSON_COLOR
    assert picture.extent == renderer.extent


def test_compose_side_by_side_shapes() -> None:
    top = np.zeros((305, 480, 3), dtype=np.uint8)
    cam = np.full((64, 64, 3), 77, dtype=np.uint8)
    out = compose_side_by_side(top, cam)
    assert out.shape == (305, 480 + 2 + 4 * 64, 3)  # 4 * 64 = 256 <= 305 < 5 * 64
    assert out.dtype == np.uint8
    cam_part = out[:, 482:]
    rows = np.nonzero(np.all(cam_part == 77, axis=(1, 2)))[0]
    assert rows.size == 256 and rows[-1] - rows[0] == 255
    assert compose_side_by_side(top, None).shape == top.shape
    tall = compose_side_by_side(top, np.zeros((700, 350, 3), dtype=np.uint8))  # down by 3
    assert tall.shape == (305, 480 + 2 + 117, 3)
    a = compose_side_by_side(top, np.zeros((64, 64, 3), dtype=np.uint8))
    b = compose_side_by_side(top, np.full((64, 64, 3), 255, dtype=np.uint8))
    assert a.shape == b.shape
    with pytest.raises(ValueError, match="camera"):
        compose_side_by_side(top, np.zeros((64, 64, 2), dtype=np.uint8))


# ------------------------------------------------------------------------------ the env's pictures


def test_display_camera_sees_what_the_observation_camera_sees() -> None:
    env = gym.make("usan/ArtGallery-v0", observe=["image", "goal"])
    try:
        obs, _ = env.reset(seed=3)
        for _ in range(5):
            obs, *_ = env.step(np.array([0.5, 0.3]))
        cam = env.unwrapped.render_camera(320)
        assert cam.shape == (320, 320, 3) and cam.dtype == np.uint8
        assert env.unwrapped.render_camera(160).shape == (160, 160, 3)
        # 5 x 5 blocks of the display image average to the 64 x 64 observation (same pose, intrinsics, light)
        blocks = cam.reshape(64, 5, 64, 5, 3).mean(axis=(1, 3))
        same = np.abs(blocks - obs["image"]).mean()
        obs2, *_ = env.step(np.array([0.0, 1.0]))
        env.step(np.array([0.0, 1.0]))
        turned = np.abs(blocks - env.unwrapped.robot_camera()).mean()
        assert same < 8.0 < turned
    finally:
        env.close()


def test_the_display_camera_shows_people_where_they_are_without_an_image_observation() -> None:
    """Bodies reach PyBullet only before a render: the display camera must push them too."""
    import pybullet as p

    env = gym.make("usan/JoinGroup-v0", observe=["scan", "goal"])
    try:
        env.reset(seed=3)
        for _ in range(3):
            env.step(np.array([0.5, 0.0]))
        inner = env.unwrapped
        inner.render_camera(64)
        world = inner.world
        held = [p.getBasePositionAndOrientation(pid, physicsClientId=world.client)[0][:2] for pid in world.person_ids]
        np.testing.assert_allclose(np.array(held)[inner.crowd.active], inner.crowd.positions[inner.crowd.active],
                                   atol=1e-9)
        robot = p.getBasePositionAndOrientation(world.robot_id, physicsClientId=world.client)[0][:2]
        np.testing.assert_allclose(robot, inner._pose[:2], atol=1e-9)
    finally:
        env.close()


def test_pictures_never_change_observations() -> None:
    """Top-down pictures and display renders between steps leave every observation and reward as they were."""
    drawn, plain = gym.make("usan/JoinQueue-v0", render_mode="rgb_array"), gym.make("usan/JoinQueue-v0")
    try:
        (a, _), (b, _) = drawn.reset(seed=5), plain.reset(seed=5)
        for k in range(8):
            base = drawn.unwrapped
            assert drawn.render().shape == base.render_top_down(plan=np.zeros((2, 2))).shape
            base.render_camera(96)
            base.scene_picture()
            base.robot_camera()
            for key in a:
                np.testing.assert_array_equal(a[key], b[key])
            action = np.array([0.4, 0.2 * (-1) ** k])
            a, ra, *_ = drawn.step(action)
            b, rb, *_ = plain.step(action)
            assert ra == rb
    finally:
        drawn.close()
        plain.close()


def test_human_mode_without_a_display_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(display.sys, "platform", "linux")
    monkeypatch.setattr(display, "window_factory", FakeWindow)
    FakeWindow.made.clear()
    with pytest.warns(NoDisplayWarning, match="DISPLAY.*rgb_array.*No frames will be shown"):
        env = gym.make("usan/Hallway-v0", render_mode="human", observe=["goal"])
    try:
        env.reset(seed=0)
        env.step(np.array([0.5, 0.0]))  # runs; nothing is shown and no window is made
        assert env.render() is None and not FakeWindow.made
    finally:
        env.close()
    with pytest.raises(DisplayUnavailableError, match="DISPLAY"):
        TkWindow("usan-gym", 10)


def test_human_mode_with_an_unreachable_display_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DISPLAY", ":97")  # no X server answers there
    if display.tkinter is None:
        pytest.skip("no Tk in this Python")
    with pytest.raises(DisplayUnavailableError, match="DISPLAY=':97'"):
        TkWindow("usan-gym", 10)
    env = gym.make("usan/Hallway-v0", render_mode="human", observe=["goal"])  # DISPLAY is set: no warning yet
    try:
        env.reset(seed=0)
        with pytest.warns(NoDisplayWarning, match="DISPLAY=':97'"):
            env.step(np.array([0.5, 0.0]))  # the first frame finds the window cannot open
        env.step(np.array([0.5, 0.0]))  # and later ones are dropped quietly
    finally:
        env.close()


class FakeWindow:
    """Records what the env shows instead of opening a window."""

    made: list[FakeWindow] = []

    def __init__(self, title: str, fps: float) -> None:
        self.title, self.fps, self.frames, self.closed = title, fps, [], False
        FakeWindow.made.append(self)

    def show(self, frame: np.ndarray) -> None:
        self.frames.append(np.array(frame))

    def close(self) -> None:
        self.closed = True


def test_human_mode_shows_top_down_and_camera_in_a_window(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(display, "window_factory", FakeWindow)
    FakeWindow.made.clear()
    env = gym.make("usan/Hallway-v0", render_mode="human", observe=["goal"])
    try:
        env.reset(seed=0)
        env.step(np.array([0.5, 0.0]))
        assert env.render() is None
        env.step(np.array([0.5, 0.0]))
        (window,) = FakeWindow.made
        assert window.title == "usan-gym: hallway" and window.fps == 10
        assert len(window.frames) == 3  # each step and the explicit render
        top = env.unwrapped.render_top_down()
        frame = window.frames[-1]
        # caption strip, then the top-down picture at the left and the camera at its right
        caption = frame.shape[0] - max(top.shape[0], 160)
        assert caption > 10 and frame.shape[1] == top.shape[1] + 2 + 160
        np.testing.assert_array_equal(frame[caption : caption + top.shape[0], : top.shape[1]], top)
    finally:
        env.close()
    assert window.closed


# ------------------------------------------------------------------------------ animations


def frames(n: int, shape: tuple[int, int] = (33, 47)) -> list[np.ndarray]:
    out = []
    for i in range(n):
        f = np.zeros((*shape, 3), dtype=np.uint8)
        f[:, : (i + 1) * 4] = (255, 40 * i % 256, 0)
        out.append(f)
    return out


def test_save_gif(tmp_path: Path) -> None:
    path = save_animation(frames(5), tmp_path / "sub" / "dir" / "anim.gif", fps=10)
    assert path == tmp_path / "sub" / "dir" / "anim.gif"
    back = iio.imread(path, index=None)
    assert back.shape[0] == 5
    assert back.shape[1:3] == (33, 47)


# imageio's ffmpeg *reader* leaves its pipes to the garbage collector (the writer under test does not)
@pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")
def test_save_mp4(tmp_path: Path) -> None:
    path = save_animation(frames(6), tmp_path / "anim.MP4", fps=12.5)
    assert path.exists() and path.stat().st_size > 0
    reader = imageio_v2.get_reader(path, format="FFMPEG")
    try:
        fps = reader.get_meta_data()["fps"]
        n = reader.count_frames()
        first = reader.get_data(0)
    finally:
        reader.close()
    assert n == 6
    assert first.shape == (34, 48, 3)  # padded to even sizes
    assert fps == pytest.approx(12.5)
    # the content survives encoding: the left 4 columns of frame 0 are red, the rest black
    assert first[16, 1, 0] > 180 and first[16, 30].max() < 60


def test_save_animation_rejects_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="suffix"):
        save_animation(frames(2), tmp_path / "a.avi", fps=10)
    with pytest.raises(ValueError, match="no frames"):
        save_animation([], tmp_path / "a.gif", fps=10)
    with pytest.raises(ValueError, match="one shape"):
        save_animation([np.zeros((10, 10, 3), np.uint8), np.zeros((10, 12, 3), np.uint8)], tmp_path / "a.gif",
                       10)
    with pytest.raises(ValueError, match="fps"):
        save_animation(frames(2), tmp_path / "a.gif", fps=0)
    assert not any(tmp_path.iterdir())
