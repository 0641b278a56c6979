"""Tests for the top-down renderer, side-by-side composition and animation writing."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio_v2
import imageio.v3 as iio
import numpy as np
import pytest

from usan_gym.envs.layout import ActivityZone, Box, CorridorSpec, GroupSpec, Layout, PersonSpec, QueueSpec, Region
from usan_gym.envs.render import (
    BOX_COLORS,
    CONTEXT_COLORS,
    CURRENT_WAYPOINT_COLOR,
    PATH_COLOR,
    PERSON_COLOR,
    ROBOT_COLOR,
    TopDownRenderer,
    compose_side_by_side,
    queue_tail,
)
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
    outside_ring = (2.0 + PERSON_R + 1.5, 4.0)
    assert pixel(img, renderer, inside_ring) != pixel(bg, renderer, inside_ring)
    assert pixel(img, renderer, outside_ring) == pixel(bg, renderer, outside_ring)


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
    # region floors tinted by their context, walls and artwork by kind
    assert pixel(bg, renderer, (0.5, 2.5)) == CONTEXT_COLORS[Context.ART_GALLERY]
    assert pixel(bg, renderer, (9.5, 2.5)) == CONTEXT_COLORS[Context.HALLWAY]
    assert pixel(bg, renderer, (5.0, 0.1)) == BOX_COLORS["wall"]
    assert pixel(bg, renderer, (5.0, 5.9)) == BOX_COLORS["wall"]
    assert pixel(bg, renderer, (2.0, 5.6)) == (230, 26, 26)
    assert pixel(bg, renderer, (2.0 - 0.8 + 0.5 / s, 5.6)) != (230, 26, 26)  # the frame
    # activity zone and O-space: translucent over the floor
    zone = pixel(bg, renderer, (1.5, 4.5))
    assert zone != CONTEXT_COLORS[Context.ART_GALLERY]
    assert zone[0] > zone[2]  # orange tint
    ospace = pixel(bg, renderer, (6.0, 4.2))
    assert ospace != CONTEXT_COLORS[Context.HALLWAY]
    assert ospace[0] > ospace[1]  # red tint
    # the corridor centre line is drawn (dashed) on y = 1
    row = renderer.pixel_index(np.array([7.0, 1.0]))[0]
    c0, c1 = renderer.pixel_index(np.array([[4.2, 1.0], [9.8, 1.0]]))[:, 1]
    line = bg[row, c0:c1]
    on = ~np.all(line == np.array(CONTEXT_COLORS[Context.HALLWAY], dtype=np.uint8), axis=-1)
    assert 0.3 < on.mean() < 0.9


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
    bg = renderer.background
    assert pixel(img, renderer, (8.0, 1.9)) != pixel(bg, renderer, (8.0, 1.9))
    assert pixel(img, renderer, (8.0, 1.9)) != PERSON_COLOR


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
