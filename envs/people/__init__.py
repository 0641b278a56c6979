"""Kinematic people: positions computed in numpy each control step (docs/architecture.md, "Environments").

The PyBullet world reads :attr:`Crowd.positions`, :attr:`Crowd.headings` and :attr:`Crowd.active`
after every :meth:`Crowd.step` and pushes the poses; this module knows nothing about PyBullet.

Behaviours (:data:`usan_gym.envs.layout.BEHAVIOURS`):

* ``social_force`` walkers follow the Helbing & Molnar social force model, vectorized over walkers,
  other people, obstacle boxes and the robot (:func:`driving_acceleration`, :func:`pair_repulsion`,
  :func:`obstacle_repulsion`). They visit their waypoints in turn and, with ``people.walkers_loop``,
  start the round again after the last one (else they stand there).
* ``spectator`` / ``machine_user`` stand facing the attended box (with ``people.visit_time`` until their
  visit is over: then they walk straight away from it across the room and leave the scene),
  ``o_formation`` members stand facing the group centre, ``static`` people keep their heading. Standing people sway:
  ``position = anchor + N(0, sway_std)`` drawn afresh every step (the sway does not accumulate), with
  a reported velocity of zero.
* ``queue`` members wait at slots ``service_point + k * spacing * axis`` (k = 0 is the head). The head
  is served for a sampled service time, then leaves as a social-force walker (sideways, then across
  the room, on the side with the longer free run: :func:`.queues.leave_waypoints`) and is deactivated;
  the others move up one slot at :data:`QUEUE_WALK_SPEED`, keeping their order, facing the service
  point, and wait instead of stepping towards a robot in their way (``people.reactions.queue_yield``).

Inactive people neither move nor repel. Internally the force computations hold 2D vectors as complex
numbers ``x + i y`` (a rotation is a product, a dot product ``a . b = Re(a conj(b))``), which halves
the number of numpy calls; the public arrays are ordinary (P, 2) floats sharing that memory.
Coordinates are world-frame metres, angles radians, times seconds.

Modules: :mod:`.forces` (the social force terms), :mod:`.queues` (queue slots, leaving heads) and
:mod:`.crowd` (the :class:`Crowd` that runs the behaviours).
"""

from __future__ import annotations

from .crowd import (
    HEADING_MIN_SPEED,
    LEAVE_TIMEOUT,
    MODE_LEAVE,
    MODE_QUEUE,
    MODE_STAND,
    MODE_WALK,
    QUEUE_WALK_SPEED,
    SLOT_TOLERANCE,
    WAYPOINT_RADIUS,
    Crowd,
    facing,
)
from .forces import (
    KEEP_RIGHT_TIE,
    LOOKAHEAD,
    SIDESTEP,
    ObstacleField,
    as_complex,
    driving_acceleration,
    obstacle_repulsion,
    pair_repulsion,
)
from .queues import LEAVE_MARGIN, LEAVE_SIDESTEP, QueueState, leave_waypoints, ray_exit_distance

__all__ = [
    "HEADING_MIN_SPEED", "KEEP_RIGHT_TIE", "LEAVE_MARGIN", "LEAVE_SIDESTEP", "LEAVE_TIMEOUT", "LOOKAHEAD", "MODE_LEAVE",
    "MODE_QUEUE", "MODE_STAND", "MODE_WALK", "QUEUE_WALK_SPEED", "SIDESTEP", "SLOT_TOLERANCE", "WAYPOINT_RADIUS",
    "Crowd", "ObstacleField", "QueueState", "as_complex", "driving_acceleration", "facing", "leave_waypoints",
    "obstacle_repulsion", "pair_repulsion", "ray_exit_distance",
]
