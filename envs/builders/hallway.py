"""The hallway kind: a straight corridor with oncoming walkers; also the corridor of the building tour."""

from __future__ import annotations

import numpy as np

from usan_gym.envs.layout import CorridorSpec, Layout, Region
from usan_gym.scenario import AppearanceConfig, HallwayLayout, Scenario
from usan_gym.types import Context

from .builder import WALL_THICKNESS, LayoutBuilder, rect

#: The robot starts this far along a corridor, so that an oncoming walker has room to pass it and
#: walk on behind it (walkers stop 0.4 m before the corridor's end wall) [m].
HALLWAY_START_X = 2.5


def build_hallway(p: HallwayLayout, rng: np.random.Generator, appearance: AppearanceConfig,
                  origin: np.ndarray | None = None, builder: LayoutBuilder | None = None) -> tuple[LayoutBuilder, dict]:
    """A corridor along +x from ``origin`` with oncoming walkers; no end walls.

    Args:
        p: The corridor's ranges (length, clear width between the wall faces, doors, walkers).
        rng: The episode's generator.
        appearance: The scenario's appearance (for a new builder).
        origin: (2,) start of the centre line [m]; the world origin by default.
        builder: Builder to add to; a new one by default.

    Returns:
        The builder and the drawn ``{"length": ..., "width": ...}`` [m].
    """
    b = builder or LayoutBuilder(rng, appearance)
    o = np.zeros(2) if origin is None else origin
    length, width = p.length.sample(rng), p.width.sample(rng)
    color, texture = b.color(), b.texture() if rng.random() < 0.5 else None
    half = width / 2 + WALL_THICKNESS / 2  # ``width`` is the clear width between the wall faces
    b.wall(o + [0, -half], o + [length, -half], color, texture)
    b.wall(o + [0, half], o + [length, half], color, texture)
    for _ in range(p.doors.sample(rng)):  # door panels and notice boards give the corridor its look
        x = rng.uniform(1.0, length - 1.0)
        side = 1.0 if rng.random() < 0.5 else -1.0
        y = o[1] + side * (width / 2 - 0.015)
        b.add_box("furniture", (o[0] + x, y, 1.05), (0.9, 0.03, 2.1), 0.0, b.color("dark"), None, "door")
    b.add_box("floor", (o[0] + length / 2, o[1], -0.005), (length, width, 0.01), color=b.color("neutral"),
              texture=b.texture() if rng.random() < 0.5 else None, name="corridor floor")
    b.regions.append(Region("hallway", Context.HALLWAY, rect(o[0], o[1] - width / 2, o[0] + length,
                                                             o[1] + width / 2)))
    b.corridors.append(CorridorSpec(o + [0.0, 0.0], o + [length, 0.0], width))
    for _ in range(p.walkers.sample(rng)):
        ahead = min(HALLWAY_START_X + p.walker_start.sample(rng), length - 0.5)
        start = o + [ahead, p.walker_lateral.sample(rng) * width / 2]
        b.walker(start, np.array([o + [0.4, start[1] - o[1]]]), rng.uniform(0.8, 1.2))
    return b, {"length": length, "width": width}


def hallway_layout(scenario: Scenario, rng: np.random.Generator) -> Layout:
    """The ``hallway`` kind: the corridor closed at both ends; the goal 1 m before the far end."""
    p: HallwayLayout = scenario.layout
    b, info = build_hallway(p, rng, scenario.appearance, builder=LayoutBuilder.for_scenario(scenario, rng))
    length, width = info["length"], info["width"]
    half = width / 2 + WALL_THICKNESS
    b.wall([0, -half], [0, half], b.boxes[0].color, b.boxes[0].texture)
    b.wall([length, -half], [length, half], b.boxes[0].color, b.boxes[0].texture)
    return b.build(np.array([0, -width, length, width]), np.array([HALLWAY_START_X, 0.0, 0.0]),
                   np.array([[length - 1.0, 0.0]]), default_context=Context.HALLWAY)
