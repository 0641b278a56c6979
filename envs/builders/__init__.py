"""Layout builders: a scenario's ``layout`` section + the episode's generator -> :class:`Layout`.

One builder per layout kind (``usan_gym.scenario.LAYOUT_KINDS``), each in the module of its family:
``hallway`` (:mod:`.hallway`), ``gallery`` and ``vending`` (:mod:`.attended`), ``group`` and
``queue`` (:mod:`.join`), ``home`` (:mod:`.home`), ``building`` (:mod:`.building`). Builders place
walls, furniture, artworks and machines, the people with their behaviours, the robot's start and its
tour, and the ground truth that the metrics need (regions with context labels, activity zones,
O-formations, queues, corridors). Appearance (colours, texture styles) is drawn here too, from the
scenario's palettes, so that one generator draw fixes the whole episode. Distances in metres, angles
in radians.

Public API: :func:`build_layout` (what the env calls), :data:`BUILDERS` (kind -> builder), and the
toolkit the kinds are written with, which other code may use to lay out its own scenes
(``usan_gym.datasets.formations`` does): :class:`LayoutBuilder`, :func:`o_formation`,
:func:`queue_at_machine`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from usan_gym.envs.layout import Layout
from usan_gym.scenario import Scenario

from .attended import gallery_layout, vending_layout
from .builder import DOOR_WIDTH, WALL_HEIGHT, WALL_THICKNESS, LayoutBuilder, add_walkers
from .building import building_layout
from .formations import SLOT_CLEARANCE, o_formation, path_cuts_queue, queue_at_machine
from .hallway import HALLWAY_START_X, build_hallway, hallway_layout
from .home import furnish_home, home_layout
from .join import group_layout, queue_layout

#: Layout kind -> the function that samples it.
BUILDERS: dict[str, Callable[[Scenario, np.random.Generator], Layout]] = {
    "hallway": hallway_layout,
    "gallery": gallery_layout,
    "vending": vending_layout,
    "group": group_layout,
    "queue": queue_layout,
    "home": home_layout,
    "building": building_layout,
}


def build_layout(scenario: Scenario, rng: np.random.Generator) -> Layout:
    """Sample the episode's :class:`Layout` for ``scenario`` from ``rng``."""
    return BUILDERS[scenario.layout.kind](scenario, rng)


__all__ = [
    "BUILDERS", "DOOR_WIDTH", "HALLWAY_START_X", "SLOT_CLEARANCE", "WALL_HEIGHT", "WALL_THICKNESS", "LayoutBuilder",
    "add_walkers", "build_hallway", "build_layout", "furnish_home", "o_formation", "path_cuts_queue",
    "queue_at_machine",
]
