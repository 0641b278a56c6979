"""Queue bookkeeping of the crowd: slots, and the way a served head leaves the scene.

World-frame metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..planar import PlanarSection

#: A leaving queue head first walks this far perpendicular to the queue axis [m].
LEAVE_SIDESTEP: float = 2.5
#: A leaving queue head's final point stays this far inside the layout bounds and off obstacles [m].
LEAVE_MARGIN: float = 0.5


@dataclass
class QueueState:
    """The changing part of one queue.

    Attributes:
        members: Indices of the people still waiting, head first.
        service_point: (2,) where the head stands [m].
        axis: (2,) unit vector from the head towards the tail.
        spacing: Distance between consecutive slots [m].
        service_left: Remaining service time of the head [s] (counts down once it stands at its slot).
    """

    members: list[int]
    service_point: np.ndarray
    axis: np.ndarray
    spacing: float
    service_left: float

    def slots(self) -> np.ndarray:
        """Slot positions (M, 2) of the members: ``service_point + k spacing axis`` [m]."""
        k = np.arange(len(self.members), dtype=np.float64)
        return self.service_point[None, :] + (k * self.spacing)[:, None] * self.axis[None, :]


Bounds = tuple[float, float, float, float]


def ray_exit_distance(point: np.ndarray, direction: np.ndarray, bounds: Bounds) -> float:
    """Distance t >= 0 along ``point + t direction`` to the edge of the rectangle ``bounds``.

    ``t = min over axes of (edge - p) / d`` with the edge on the side the direction points to
    (0 when the point is already outside).

    Args:
        point: (2,) start [m].
        direction: (2,) unit direction.
        bounds: (xmin, ymin, xmax, ymax) [m].
    """
    lo, hi = np.asarray(bounds[:2], dtype=np.float64), np.asarray(bounds[2:], dtype=np.float64)
    edge = np.where(direction > 0, hi, lo)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(direction != 0, (edge - point) / direction, np.inf)
    return float(max(np.min(t), 0.0))


def leave_waypoints(head: np.ndarray, axis: np.ndarray, bounds: Bounds,
                    obstacles: PlanarSection | None = None) -> np.ndarray:
    """Waypoints (2, 2) of a leaving queue head: a side step, then a point across the free room.

    Of the two perpendiculars ``+-(-a_y, a_x)`` to the axis a, the one with the longer free run is taken:
    the run ``t_free`` ends where the ray leaves the bounds or meets an obstacle's footprint, whichever
    comes first. The final point is at ``t_far = max(t_free - LEAVE_MARGIN, 0)`` along it and the side step
    at ``min(LEAVE_SIDESTEP, t_far)``. A queue's head stands at a machine against a wall, and the layout's
    bounds are its regions' extent, not the room: the side nearer the bounds' edge often led into the wall,
    where served people stood pressed until their leave timeout (20 s) beside the robot that came to join.

    Args:
        head: (2,) the head's position [m].
        axis: (2,) the queue axis (unit).
        bounds: Layout bounds (xmin, ymin, xmax, ymax) [m].
        obstacles: The cross-section of the boxes people bump into (None: the bounds only).
    """
    perp = np.array([-axis[1], axis[0]])
    return exit_waypoints(head, np.array([perp, -perp]), bounds, obstacles)


def exit_waypoints(start: np.ndarray, directions: np.ndarray, bounds: Bounds,
                   obstacles: PlanarSection | None = None) -> np.ndarray:
    """Waypoints (2, 2) out of the room from ``start`` along the freest of ``directions`` (D, 2) (unit).

    The free run of a direction ends where its ray leaves the bounds or meets an obstacle's footprint; the
    final point lies :data:`LEAVE_MARGIN` short of that end and the first one at most :data:`LEAVE_SIDESTEP`
    out (both at ``start`` when there is no room).
    """
    free = np.array([ray_exit_distance(start, d, bounds) for d in directions])
    if obstacles is not None:
        free = np.minimum(free, obstacles.cast(start, directions, 0.0))  # a miss reads NO_HIT = inf
    side = int(np.argmax(free))
    t_far = max(float(free[side]) - LEAVE_MARGIN, 0.0)
    t_side = min(LEAVE_SIDESTEP, t_far)
    return start[None, :] + np.array([[t_side], [t_far]]) * directions[side][None, :]
