"""The gallery and vending kinds: a person attends an object on a wall (north by default); the path crosses between."""

from __future__ import annotations

import numpy as np

from usan_gym.envs.layout import Layout
from usan_gym.scenario import Scenario
from usan_gym.types import Context

from .builder import WALL_THICKNESS, LayoutBuilder, add_walkers


def attended_room(scenario: Scenario, rng: np.random.Generator, machine: bool) -> Layout:
    """A room with a vending machine (``machine``) or an artwork on a wall, attended by a person.

    The object hangs on the north wall, or on the south wall by ``layout.attended_wall``.
    The robot's straight route runs between the person and the attended object, through the person's
    activity zone; walkers roam the part of the room beyond the route, on the person's side.
    """
    p = scenario.layout
    b = LayoutBuilder.for_scenario(scenario, rng)
    length, width = p.length.sample(rng), p.width.sample(rng)
    side = 1.0 if p.attended_wall == "north" else -1.0  # +y (left of the route) or -y (right of it)
    context = Context.VENDING_MACHINE if machine else Context.ART_GALLERY
    b.room(0, -width / 2, length, width / 2, context, "vending area" if machine else "gallery")
    y_wall = side * width / 2
    facing = -side * np.pi / 2  # the object faces into the room
    x_attended = length / 2 + rng.uniform(-1.0, 1.0)
    if machine:
        box = b.vending_machine(x_attended, y_wall, facing)
        distance = p.user_distance.sample(rng)
        others = p.machines.sample(rng) - 1
        for k in range(others):
            step = 1.0 if k % 2 == 0 else -1.0
            b.vending_machine(x_attended + step * (1.1 + 1.1 * (k // 2)), y_wall, facing)
        front = b.boxes[box].center[1] - side * b.boxes[box].size[1] / 2
        pos = np.array([x_attended, front - side * distance])
        person = b.person("machine_user", pos, side * np.pi / 2, attends=box)
    else:
        width_art, height_art = rng.uniform(0.8, 1.4), rng.uniform(0.6, 1.1)
        box = b.artwork(x_attended, y_wall, facing, width_art, height_art)
        decorate_gallery(b, p.artworks.sample(rng) - 1, length, width, x_attended, side)
        distance = p.spectator_distance.sample(rng)
        front = y_wall - side * (WALL_THICKNESS / 2 + 0.05)
        pos = np.array([x_attended, front - side * distance])
        person = b.person("spectator", pos, side * np.pi / 2, attends=box)
    b.activity_zone(person, box, p.activity_margin)
    y_path = 0.5 * (front + pos[1])
    start = np.array([0.8, y_path])
    walk_y = (-width / 2 + 0.5, y_path - 1.0) if side > 0 else (y_path + 1.0, width / 2 - 0.5)
    add_walkers(b, p.walkers.sample(rng), (0.5, walk_y[0], length - 0.5, walk_y[1]),
                "vending" if machine else "gallery", keep_clear=[(start, 1.5)])
    return b.build(np.zeros(4), np.array([start[0], start[1], 0.0]), np.array([[length - 0.8, y_path]]),
                   default_context=context)


def decorate_gallery(b: LayoutBuilder, count: int, length: float, width: float, x_taken: float,
                     taken_side: float = 1.0) -> None:
    """Hang ``count`` more artworks on free wall slots of the north and south walls.

    Args:
        b: The builder.
        count: Artworks to hang (at most the free slots).
        length: Room length along x [m].
        width: Room width along y [m].
        x_taken: x of the attended artwork; slots of its wall within 1.5 m of it stay free [m].
        taken_side: +1 when the attended artwork hangs on the north wall, -1 on the south wall.
    """
    xs = np.arange(1.2, length - 1.0, 1.8)
    slots = [(x, side * width / 2, -side * np.pi / 2) for side in (1.0, -1.0) for x in xs
             if side != taken_side or abs(x - x_taken) > 1.5]
    order = b.rng.permutation(len(slots))[:count]
    for i in order:
        x, y, facing = slots[int(i)]
        b.artwork(float(x), y, facing, b.rng.uniform(0.6, 1.3), b.rng.uniform(0.5, 1.0))


def gallery_layout(scenario: Scenario, rng: np.random.Generator) -> Layout:
    """The ``gallery`` kind: a spectator in front of an artwork."""
    return attended_room(scenario, rng, machine=False)


def vending_layout(scenario: Scenario, rng: np.random.Generator) -> Layout:
    """The ``vending`` kind: a machine user in front of a vending machine."""
    return attended_room(scenario, rng, machine=True)
