"""People standing together: O-formations and queues at a machine, with the ground truth the metrics use.

Shared by the layout kinds (group, queue, building) and by the formation dataset
(``usan_gym.datasets.formations``). Distances in metres, angles in radians.
"""

from __future__ import annotations

import numpy as np

from usan_gym.envs.layout import GroupSpec, QueueSpec, Region
from usan_gym.geometry import segments_intersect
from usan_gym.types import Context

from .builder import LayoutBuilder, circle_polygon

#: Centre-to-centre clearance a robot needs beside a standing person at a join slot [m].
SLOT_CLEARANCE = 0.81


def o_formation(builder: LayoutBuilder, center: np.ndarray, members: int, radius: float, opening_deg: float,
                opening_direction: float, region_margin: float = 2.5) -> GroupSpec:
    """Place an O-formation and return its :class:`GroupSpec` (also appended to the builder).

    Members stand on a circle of ``radius`` facing its centre, evenly spaced outside an opening whose
    bisector points along ``opening_direction`` [rad]. The opening is widened where needed so that it is
    the largest gap and a robot fits into the slot (``SLOT_CLEARANCE`` to each neighbour). The O-space
    is the circle inside the members' bodies (``radius - builder.person_radius``); the ``o_formation``
    region reaches ``region_margin`` beyond the members' circle.
    """
    min_fit = np.degrees(4.0 * np.arcsin(min(1.0, SLOT_CLEARANCE / (2.0 * radius))))
    opening = np.radians(max(opening_deg, 1.3 * 360.0 / members, min_fit))
    gap = (2 * np.pi - opening) / max(members - 1, 1)
    angles = opening_direction + opening / 2 + gap * np.arange(members)
    indices = []
    for a in angles:
        pos = center + radius * np.array([np.cos(a), np.sin(a)])
        indices.append(builder.person("o_formation", pos, float(a + np.pi), group=len(builder.groups)))
    slot = center + radius * np.array([np.cos(opening_direction), np.sin(opening_direction)])
    goal_yaw = opening_direction + np.pi
    group = GroupSpec(center=np.asarray(center, float), radius=float(radius), members=indices,
                      o_space_radius=float(radius - builder.person_radius),
                      social_goal=np.array([slot[0], slot[1], goal_yaw]))
    group.social_goal[2] = float(np.arctan2(np.sin(group.social_goal[2]), np.cos(group.social_goal[2])))
    builder.groups.append(group)
    builder.regions.append(Region("group", Context.O_FORMATION, circle_polygon(center, radius + region_margin)))
    return group


def queue_at_machine(builder: LayoutBuilder, machine: int, members: int, spacing: float, tilt: float,
                     region_margin: float = 1.8) -> QueueSpec:
    """A straight queue in front of a machine, leaning by ``tilt`` [rad] from the machine's normal.

    The ``queue`` region reaches ``region_margin`` [m] either side of the line and beyond its ends.
    """
    b = builder.boxes[machine]
    facing = b.yaw - np.pi / 2
    normal = np.array([np.cos(facing), np.sin(facing)])
    service = np.asarray(b.center[:2]) + normal * (b.size[1] / 2 + 0.6)
    axis = np.array([np.cos(facing + tilt), np.sin(facing + tilt)])
    q_index = len(builder.queues)
    idx = []
    for k in range(members):
        pos = service + k * spacing * axis
        toward = service - pos if k else -normal
        idx.append(builder.person("queue", pos, float(np.arctan2(toward[1], toward[0])), queue=q_index,
                                  queue_index=k))
    queue = QueueSpec(members=idx, service_point=service, axis=axis, spacing=float(spacing), machine=machine)
    builder.queues.append(queue)
    line = np.array([service - 0.5 * axis, service + (members * spacing + region_margin) * axis])
    perp = np.array([-axis[1], axis[0]]) * region_margin
    builder.regions.append(Region("queue", Context.QUEUE, np.array(
        [line[0] - perp, line[1] - perp, line[1] + perp, line[0] + perp])))
    return queue


def path_cuts_queue(start: np.ndarray, goal: np.ndarray, queue: QueueSpec, positions: np.ndarray) -> bool:
    """Whether the straight segment ``start -> goal`` crosses the line through the queue's members.

    Args:
        start: (2,) segment start [m].
        goal: (2,) segment end [m].
        queue: The queue (its ``members`` index ``positions``).
        positions: (P, 2) every person's position [m].
    """
    line = positions[queue.members]
    p0, p1 = line[:-1], line[1:]
    return bool(np.any(segments_intersect(start[None], goal[None], p0, p1)))
