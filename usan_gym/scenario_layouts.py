"""The scenario's ``layout`` section: one model per layout kind, a discriminated union on ``kind``.

``usan_gym.envs.layouts`` has one builder per kind that turns the section and the episode's generator
into a world (docs/architecture.md, "Environments"). Ranges are sampled once per episode; lengths in
metres, angles in degrees.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, NonNegativeFloat

from usan_gym.config import Items
from usan_gym.scenario_sections import IntRange, NonNegativeRange, PositiveRange, Range, ScenarioModel


class HallwayLayout(ScenarioModel):
    """A straight corridor; walkers come towards the robot."""

    kind: Literal["hallway"] = "hallway"
    """Layout kind."""
    length: PositiveRange = Range(12.0, 16.0)
    """Corridor length [m]."""
    width: PositiveRange = Range(2.0, 3.0)
    """Clear width between the wall faces [m]."""
    walkers: IntRange = IntRange(1, 1)
    """Number of oncoming walkers."""
    walker_start: Range = Range(6.0, 9.0)
    """Distance ahead of the robot at which walkers start [m]."""
    walker_lateral: Range = Range(-0.3, 0.3)
    """Walker's lateral offset from the centre line, as a fraction of half width."""
    doors: IntRange = IntRange(1, 3)
    """Number of door niches along the walls (visual variety)."""


class GalleryLayout(ScenarioModel):
    """A room with artworks on the walls; a spectator views one and the straight path crosses between."""

    kind: Literal["gallery"] = "gallery"
    """Layout kind."""
    length: PositiveRange = Range(9.0, 12.0)
    """Room length along the robot's path [m]."""
    width: PositiveRange = Range(6.0, 8.0)
    """Room width [m]."""
    artworks: IntRange = IntRange(3, 6)
    """Number of artworks on the walls (one is attended)."""
    spectator_distance: NonNegativeRange = Range(1.8, 2.6)
    """Spectator's distance from the attended artwork [m]."""
    attended_wall: Literal["north", "south"] = "north"
    """Wall of the attended object: ``north`` (left of the robot's route) or ``south`` (right of it, so
    that the right half of the room is the viewing line and keeping right drives through the zone)."""
    walkers: IntRange = IntRange(1, 3)
    """Visitors walking about the part of the room beyond the route, on the spectator's side (the crowd knob)."""
    activity_margin: NonNegativeFloat = 0.2
    """Margin added around the activity zone [m]."""


class VendingLayout(ScenarioModel):
    """A lobby with vending machines; a person uses one and the straight path crosses between."""

    kind: Literal["vending"] = "vending"
    """Layout kind."""
    length: PositiveRange = Range(9.0, 12.0)
    """Room length along the robot's path [m]."""
    width: PositiveRange = Range(6.0, 8.0)
    """Room width [m]."""
    machines: IntRange = IntRange(1, 3)
    """Number of vending machines along the wall (one is in use)."""
    user_distance: NonNegativeRange = Range(1.6, 2.2)
    """Machine user's distance from the machine front [m]."""
    attended_wall: Literal["north", "south"] = "north"
    """Wall of the attended object: ``north`` (left of the robot's route) or ``south`` (right of it, so
    that the right half of the room is the viewing line and keeping right drives through the zone)."""
    walkers: IntRange = IntRange(1, 3)
    """People passing the vending area beyond the route, on the machine user's side (the crowd knob)."""
    activity_margin: NonNegativeFloat = 0.2
    """Margin added around the activity zone [m]."""


class GroupLayout(ScenarioModel):
    """A room with an O-formation to join."""

    kind: Literal["group"] = "group"
    """Layout kind."""
    length: PositiveRange = Range(9.0, 11.0)
    """Room length [m]."""
    width: PositiveRange = Range(7.0, 9.0)
    """Room width [m]."""
    members: IntRange = IntRange(3, 6)
    """Group size."""
    radius: PositiveRange = Range(0.8, 1.1)
    """Radius of the members' circle [m]."""
    opening: Range = Range(80.0, 110.0)
    """Angular width of the opening left for a newcomer [deg]."""
    robot_distance: NonNegativeRange = Range(4.0, 5.5)
    """Robot start distance from the group centre [m]."""
    room_context: Literal["other", "art_gallery", "hallway", "vending_machine"] = "other"
    """Visual context of the room."""
    walkers: IntRange = IntRange(1, 2)
    """Lobby traffic round the group (never spawning within 1 m of its circle; the crowd knob)."""


class QueueLayout(ScenarioModel):
    """A lobby with a queue at a vending machine to join."""

    kind: Literal["queue"] = "queue"
    """Layout kind."""
    length: PositiveRange = Range(9.0, 11.0)
    """Room length [m]."""
    width: PositiveRange = Range(7.0, 9.0)
    """Room width [m]."""
    members: IntRange = IntRange(3, 7)
    """Queue length."""
    spacing: PositiveRange = Range(0.7, 0.9)
    """Distance between consecutive people [m]."""
    robot_offset: Range = Range(2.5, 3.5)
    """Robot start offset across the queue axis [m] (the straight path cuts the line)."""
    machines: IntRange = IntRange(1, 2)
    """Vending machines on the wall (the first is served)."""
    walkers: IntRange = IntRange(1, 2)
    """Lobby traffic round the queue (never spawning at its tail; the crowd knob)."""
    newcomers: IntRange = IntRange(0, 2)
    """People who walk in and join the tail while the robot approaches (the tail moves back)."""
    newcomer_arrival: NonNegativeRange = Range(1.0, 8.0)
    """When each newcomer enters the room, after the start [s]."""


class HomeLayout(ScenarioModel):
    """A kitchen, living or dining room with furniture and walkers ("other" context)."""

    kind: Literal["home"] = "home"
    """Layout kind."""
    room: Annotated[Items[str], Field(min_length=1)] = ("kitchen", "living", "dining")
    """Room types to draw from (a label of the room region)."""
    length: PositiveRange = Range(8.0, 11.0)
    """Room length [m]."""
    width: PositiveRange = Range(6.0, 8.0)
    """Room width [m]."""
    furniture: IntRange = IntRange(3, 6)
    """Furniture pieces."""
    walkers: IntRange = IntRange(1, 3)
    """People walking about (the crowd knob: 8 and more fit the default room sizes)."""


class BuildingLayout(ScenarioModel):
    """One building chaining the contexts along a corridor (the paper's teleoperation route).

    The rooms are placed in this order: hallway, art gallery, lobby with an O-formation, vending area
    with a queue, kitchen. The tour's waypoints pass through each.
    """

    kind: Literal["building"] = "building"
    """Layout kind."""
    corridor_length: PositiveRange = Range(10.0, 12.0)
    """Length of the first corridor [m]."""
    corridor_width: PositiveRange = Range(2.2, 2.8)
    """Corridor width [m]."""
    room_length: PositiveRange = Range(8.0, 9.0)
    """Length of each room along the tour [m]."""
    room_width: PositiveRange = Range(7.0, 8.0)
    """Room width [m]."""
    group_members: IntRange = IntRange(3, 5)
    """O-formation size in the lobby."""
    queue_members: IntRange = IntRange(3, 5)
    """Queue length in the vending area."""
    walkers: IntRange = IntRange(4, 8)
    """People walking about the rooms (each in one room, drawn at random; the corridor has its own
    oncoming walker). The crowd knob."""


#: Any layout section, told apart by its ``kind``.
LayoutConfig = Annotated[
    HallwayLayout | GalleryLayout | VendingLayout | GroupLayout | QueueLayout | HomeLayout | BuildingLayout,
    Field(discriminator="kind"),
]

#: Layout kind -> its model.
LAYOUT_KINDS: dict[str, type[ScenarioModel]] = {
    "hallway": HallwayLayout,
    "gallery": GalleryLayout,
    "vending": VendingLayout,
    "group": GroupLayout,
    "queue": QueueLayout,
    "home": HomeLayout,
    "building": BuildingLayout,
}
