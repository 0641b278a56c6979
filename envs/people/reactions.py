"""Standing people who react to the robot: spectators and machine users step back, groups make room.

Parameters are the scenario's ``people.reactions`` (:class:`usan_gym.scenario.ReactionConfig`).
World-frame metres, seconds, radians.

* **Stepping back.** A spectator or machine user whose body-surface distance to the robot is below
  ``notice_distance`` while the robot closes in (closing speed above :data:`CLOSING_SPEED`) steps
  straight away from the robot at ``step_aside_speed``, never further than ``step_aside_max`` from
  their spot, and never into a wall or piece of furniture (a step that would bring the body within its
  radius of a box is not taken). Once the robot is further than ``return_distance`` they walk back.
* **Making room.** When the robot's centre comes within ``make_room_distance`` of an O-formation's free
  slot, the group makes room as F-formations do for a newcomer (Kendon): the members' circle grows by
  ``w = make_room_widen`` and re-centres :data:`RECENTRE` ``w`` towards the slot (u: unit vector from the
  centre to the slot). Every member steps radially out by w and along u by ``RECENTRE w``:
  ``p' = c + RECENTRE w u + (R + w) / R (p - c)``, so the gap widens in proportion and the free slot
  moves ``(1 + RECENTRE) w`` out towards the robot. The group's :class:`GroupSpec` (centre, radius,
  O-space radius, social goal) is updated in place with the members, so the ground-truth slot, the
  success test and the metrics follow it. Once started, making room completes (a newcomer is
  expected) at a pace where the member that moves most walks ``make_room_speed``, except that nobody
  steps towards a robot within ``notice_distance`` of their body: the group then waits.
"""

from __future__ import annotations

import numpy as np

from usan_gym.envs.layout import GroupSpec, Layout
from usan_gym.scenario import PeopleConfig

from .forces import ObstacleField, as_complex

#: Closing speed of the robot towards a person above which the person notices it [m/s].
CLOSING_SPEED: float = 0.05
#: How far a group making room moves its centre towards the free slot, as a fraction of the widening.
RECENTRE: float = 0.5


def steps_towards_robot(now: np.ndarray, then: np.ndarray, touch: float, notice_distance: float) -> np.ndarray:
    """(M,) bool: the steps that bring a body closer to the robot while within ``notice_distance`` of it.

    The one rule by which reacting people hold still for the robot (a group making room, a queue member
    walking up): the step takes the centre distance from ``now`` to ``then`` (M,) [m] and the body surfaces,
    ``touch`` = robot radius + person radius [m] apart at contact, end closer than ``notice_distance`` [m].
    """
    return (then < now) & (then - touch < notice_distance)


class Reactions:
    """The reacting standing people of one episode; :meth:`step` moves their anchors each period.

    Attributes:
        groups: The layout's groups, whose geometry is updated in place while they make room.
    """

    def __init__(self, layout: Layout, config: PeopleConfig, robot_radius: float, anchor: np.ndarray,
                 obstacles: ObstacleField) -> None:
        """Record the spots of the people who may react.

        Args:
            layout: The episode's layout (people's behaviours, groups).
            config: People parameters (``radius`` and ``reactions``).
            robot_radius: The robot's body radius [m].
            anchor: (P, 2) the people's start anchors [m].
            obstacles: The layout's colliding boxes.
        """
        self.config = config.reactions
        self._person_r = float(config.radius)
        self._touch = float(robot_radius) + self._person_r
        self._obstacles = obstacles
        behaviours = np.array([p.behaviour for p in layout.people], dtype=object)
        attends = np.isin(behaviours, ("spectator", "machine_user")) if len(behaviours) else np.zeros(0, bool)
        self._attendees = np.flatnonzero(attends) if self.config.step_aside else np.zeros(0, dtype=np.int64)
        self._home = anchor[self._attendees].copy()
        self.groups: list[GroupSpec] = list(layout.groups) if self.config.make_room else []
        self._init_groups(anchor)

    def _init_groups(self, anchor: np.ndarray) -> None:
        """Flat member arrays and each group's start and made-room geometry."""
        w = float(self.config.make_room_widen)
        members = [np.asarray(g.members, dtype=np.int64) for g in self.groups]
        self._members = np.concatenate(members) if members else np.zeros(0, dtype=np.int64)
        self._member_group = np.concatenate(
            [np.full(len(m), k, dtype=np.int64) for k, m in enumerate(members)]) if members else self._members
        self._start = [(g.center.copy(), float(g.radius), float(g.o_space_radius), g.social_goal.copy())
                       for g in self.groups]
        if not self.groups:
            self._member_home = np.zeros((0, 2))
            self._member_shift = np.zeros((0, 2))
            self._pace = np.zeros(0)
            self._progress = np.zeros(0)
            return
        center = np.array([s[0] for s in self._start], dtype=np.float64)
        radius = np.array([s[1] for s in self._start], dtype=np.float64)
        slot = np.array([s[3][:2] for s in self._start], dtype=np.float64)
        to_slot = slot - center
        self._unit = to_slot / np.maximum(np.hypot(to_slot[:, 0], to_slot[:, 1]), 1e-12)[:, None]
        g = self._member_group
        self._member_home = anchor[self._members].copy()
        outward = (w / radius)[g, None] * (self._member_home - center[g])
        self._member_shift = outward + RECENTRE * w * self._unit[g]
        reach = np.hypot(self._member_shift[:, 0], self._member_shift[:, 1])
        furthest = np.zeros(len(self.groups))
        np.maximum.at(furthest, g, reach)
        self._pace = np.where(furthest > 0, self.config.make_room_speed / np.maximum(furthest, 1e-12), np.inf)
        self._progress = np.zeros(len(self.groups))

    def step(self, anchor: np.ndarray, headings: np.ndarray, active: np.ndarray, robot_xy: np.ndarray,
             robot_velocity: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Move the anchors of reacting people by one period ``dt`` (in place).

        Args:
            anchor: (P, 2) anchors [m], updated in place.
            headings: (P,) headings [rad]; group members keep facing the (moving) centre.
            active: (P,) bool.
            robot_xy: (2,) robot position [m].
            robot_velocity: (2,) robot velocity in the world frame [m/s].
            dt: Control period [s].

        Returns:
            The indices (K,) of the people who moved and their velocities (K, 2) [m/s].
        """
        moved_a, vel_a = self._step_attendees(anchor, active, robot_xy, robot_velocity, dt)
        moved_g, vel_g = self._step_groups(anchor, headings, robot_xy, dt)
        return np.concatenate([moved_a, moved_g]), np.concatenate([vel_a, vel_g])

    def _step_attendees(self, anchor: np.ndarray, active: np.ndarray, robot_xy: np.ndarray,
                        robot_velocity: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Step back from a closing robot, or walk back to the spot once it has gone (module docstring)."""
        idx = self._attendees
        if len(idx) == 0:
            return idx, np.zeros((0, 2))
        cfg = self.config
        pos = anchor[idx]
        rel = pos - np.asarray(robot_xy, dtype=np.float64)[:2]
        dist = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)
        away = rel / dist[:, None]
        surface = dist - self._touch
        closing = away @ np.asarray(robot_velocity, dtype=np.float64)[:2] > CLOSING_SPEED
        retreat = (surface < cfg.notice_distance) & closing & active[idx]
        home_vec = self._home - pos
        home_dist = np.hypot(home_vec[:, 0], home_vec[:, 1])
        back = (surface > cfg.return_distance) & (home_dist > 0.0) & active[idx]
        step_len = cfg.step_aside_speed * dt
        move = np.where(retreat[:, None], away * step_len, 0.0)
        homeward = home_vec * (np.minimum(home_dist, step_len) / np.maximum(home_dist, 1e-12))[:, None]
        move += np.where(back[:, None], homeward, 0.0)
        new = self._clamp_to_spot(pos + move)
        ok = self._clear_of_boxes(new) | ~retreat
        # only people at their spot react: one who has finished and walks away keeps its walker position
        new = np.where((ok & active[idx])[:, None], new, pos)
        changed = np.any(new != pos, axis=1)
        anchor[idx] = new
        return idx[changed], (new[changed] - pos[changed]) / dt

    def _clamp_to_spot(self, points: np.ndarray) -> np.ndarray:
        """Points no further than ``step_aside_max`` from each attendee's spot."""
        off = points - self._home
        r = np.hypot(off[:, 0], off[:, 1])
        limit = float(self.config.step_aside_max)
        scale = np.where(r > limit, limit / np.maximum(r, 1e-12), 1.0)
        return self._home + off * scale[:, None]

    def _clear_of_boxes(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: the body disc at each point stays out of every colliding box."""
        if self._obstacles.count == 0:
            return np.ones(len(points), dtype=bool)
        _, dist = self._obstacles.geometry(as_complex(np.ascontiguousarray(points)))
        return dist.min(axis=1) >= self._person_r

    def _step_groups(self, anchor: np.ndarray, headings: np.ndarray, robot_xy: np.ndarray,
                     dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance each group's making-room progress and move its members and geometry (module docstring)."""
        if not self.groups:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
        slots = np.array([s[3][:2] for s in self._start])
        near = np.hypot(*(slots - np.asarray(robot_xy, dtype=np.float64)[:2]).T) < self.config.make_room_distance
        started = near | (self._progress > 0.0)
        g = self._member_group
        proposed = np.where(started, np.minimum(self._progress + self._pace * dt, 1.0), self._progress)
        target = self._member_home + proposed[g, None] * self._member_shift
        blocked = np.zeros(len(self.groups), dtype=bool)
        np.logical_or.at(blocked, g, self._towards_robot(anchor[self._members], target, robot_xy))
        proposed = np.where(blocked, self._progress, proposed)
        changed_groups = proposed != self._progress
        self._progress = proposed
        if not changed_groups.any():
            return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
        moving = changed_groups[g]
        idx = self._members[moving]
        old = anchor[idx].copy()
        anchor[idx] = target[moving]
        for k in np.flatnonzero(changed_groups):
            self._update_geometry(int(k))
        centers = np.array([grp.center for grp in self.groups])[g[moving]]
        to_center = centers - anchor[idx]
        headings[idx] = np.arctan2(to_center[:, 1], to_center[:, 0])
        return idx, (anchor[idx] - old) / dt

    def _towards_robot(self, current: np.ndarray, target: np.ndarray, robot_xy: np.ndarray) -> np.ndarray:
        """(M,) bool: the step current -> target brings a body closer to a robot within ``notice_distance``."""
        xy = np.asarray(robot_xy, dtype=np.float64)[:2]
        return steps_towards_robot(np.hypot(*(current - xy).T), np.hypot(*(target - xy).T), self._touch,
                                   self.config.notice_distance)

    def _update_geometry(self, k: int) -> None:
        """Group ``k``'s centre, radius, O-space radius and free slot at its current progress."""
        center0, radius0, o_space0, goal0 = self._start[k]
        grow = self._progress[k] * float(self.config.make_room_widen)
        group = self.groups[k]
        group.center = center0 + RECENTRE * grow * self._unit[k]
        group.radius = radius0 + grow
        group.o_space_radius = o_space0 + grow
        goal = goal0.copy()
        goal[:2] = goal0[:2] + (1.0 + RECENTRE) * grow * self._unit[k]
        group.social_goal = goal
