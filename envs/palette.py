"""Colours and sizes of the pictures: the top-down renderer's palette and its legend's (envs/render.py).

RGB tuples of 8-bit values; an RGBA tuple's alpha is its opacity over what lies under it.
"""

from __future__ import annotations

from usan_gym.envs.drawing import RGB, RGBA
from usan_gym.types import Context

#: Outline colour of each context's region (and its label).
CONTEXT_COLORS: dict[Context, RGB] = {
    Context.HALLWAY: (70, 110, 170),
    Context.ART_GALLERY: (140, 80, 170),
    Context.VENDING_MACHINE: (50, 140, 70),
    Context.O_FORMATION: (190, 60, 60),
    Context.QUEUE: (160, 130, 20),
    Context.OTHER: (120, 110, 90),
}

#: Image colour of the floor (the whole picture under the boxes).
FLOOR_COLOR: RGB = (244, 242, 236)
#: Opacity of a floor box's (rug, tile) own colour over :data:`FLOOR_COLOR`.
FLOOR_BOX_ALPHA: float = 0.2
#: Fixed fill colour per box kind ("artwork" and "floor" use the box's own colour).
BOX_COLORS: dict[str, RGB] = {
    "wall": (70, 70, 70),
    "furniture": (139, 94, 52),
    "vending_machine": (96, 112, 134),
}
ARTWORK_FRAME_COLOR: RGB = (112, 82, 30)
ACTIVITY_ZONE_COLOR: RGBA = (255, 150, 30, 70)
CORRIDOR_LINE_COLOR: RGB = (120, 130, 150)
O_SPACE_COLOR: RGBA = (220, 40, 40, 80)
SOCIAL_GOAL_COLOR: RGB = (170, 20, 20)
QUEUE_LINE_COLOR: RGB = (120, 40, 150)
QUEUE_TAIL_COLOR: RGB = (120, 40, 150)
WAYPOINT_COLOR: RGB = (90, 90, 90)
CURRENT_WAYPOINT_COLOR: RGB = (230, 0, 0)
GOAL_COLOR: RGB = (230, 0, 0)
#: Personal / intimate space: fill colour, its opacity, outline colour.
PERSONAL_SPACE_COLOR: RGB = (245, 195, 50)
PERSONAL_SPACE_ALPHA: float = 0.22
PERSONAL_SPACE_OUTLINE: RGB = (205, 150, 20)
INTIMATE_SPACE_COLOR: RGB = (235, 105, 45)
INTIMATE_SPACE_ALPHA: float = 0.3
INTIMATE_SPACE_OUTLINE: RGB = (195, 75, 25)
PERSON_COLOR: RGB = (30, 100, 210)
PERSON_HEADING_COLOR: RGB = (10, 30, 80)
ROBOT_COLOR: RGB = (0, 170, 70)
ROBOT_OUTLINE_COLOR: RGB = (0, 70, 30)
ROBOT_HEADING_COLOR: RGB = (0, 0, 0)
PATH_COLOR: RGB = (200, 0, 200)
PLAN_COLOR: RGB = (255, 120, 0)
SCALE_BAR_COLOR: RGB = (20, 20, 20)

#: Corridor centre-line dash length and period [m].
DASH_LENGTH: float = 0.3
DASH_PERIOD: float = 0.5

#: Half-size of a tour-waypoint cross [m] and of the social-goal triangle [m].
WAYPOINT_SIZE: float = 0.15
SOCIAL_GOAL_SIZE: float = 0.25

#: Text size of the region labels and the scale bar [px].
LABEL_SIZE: int = 12
