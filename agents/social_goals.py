"""Social goals (docs/architecture.md, "Objectives, selection and social goals"): where to stand to join a group.

Two layers. The geometry: :func:`group_join_pose` (a free slot on an O-formation's circle) and
:func:`queue_join_point` (one spacing behind a queue's tail), in any common 2D frame (the planner uses the
robot frame, robot at the origin), returning ``(x [m], y [m], yaw [rad])`` in that frame. The stage of the
USAN agent: :func:`join_goal` picks the one to pursue from the perceived group and the goal, and
:class:`SocialGoalFilter` holds it steady in the odometry frame; :class:`SocialGoals` is the two together,
its output a :class:`SocialGoal`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usan_gym.agents.usan_config import SocialGoalFilterConfig
from usan_gym.geometry import frame_to_world, world_to_frame, wrap_angle
from usan_gym.types import Context

#: Gaps (or ends) within this tolerance count as equal and the one nearest the robot wins [rad or m].
_TIE = 1e-6


def _members(member_positions: np.ndarray, minimum: int) -> np.ndarray:
    """Validate (n, 2) finite positions with n >= minimum."""
    p = np.asarray(member_positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < minimum:
        raise ValueError(f"member_positions must have shape (n >= {minimum}, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("member_positions contain NaN or infinite values")
    return p


def group_circle(member_positions: np.ndarray) -> tuple[np.ndarray, float]:
    """O-space circle of a group: centre ``c = mean_j p_j`` [m], radius ``R = mean_j |p_j - c|`` [m]."""
    p = _members(member_positions, 2)
    center = p.mean(axis=0)
    return center, float(np.linalg.norm(p - center, axis=1).mean())


def group_join_pose(member_positions: np.ndarray,
                    robot_position: np.ndarray | None = None) -> tuple[float, float, float]:
    """Free slot on a group's circle, facing the centre.

    With ``c``, ``R`` from :func:`group_circle` and the members' angles ``a_j = atan2(p_j - c)`` sorted
    counter-clockwise, the gaps are ``g_j = a_{j+1} - a_j`` (the last one wraps by 2 pi). The slot is at
    the bisector ``b = a_j + g_j / 2`` of the largest gap: ``(c + R (cos b, sin b))``, with yaw
    ``b + pi`` (facing the centre). Equal gaps (within 1e-6 rad, e.g. two members) are resolved by the
    slot nearest ``robot_position``.

    Args:
        member_positions: (n, 2) member positions [m], n >= 2.
        robot_position: (2,) robot position [m] for tie-breaking (default the origin).

    Returns:
        (x [m], y [m], yaw [rad]) of the join pose, yaw in [-pi, pi).

    Raises:
        ValueError: With fewer than 2 members, NaN, or all members at one point.
    """
    center, radius = group_circle(member_positions)
    if radius <= 1e-9:
        raise ValueError("group_join_pose: all members stand at one point")
    rel = _members(member_positions, 2) - center
    angles = np.sort(np.arctan2(rel[:, 1], rel[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2.0 * np.pi]))
    bisectors = angles + 0.5 * gaps
    slots = center + radius * np.stack([np.cos(bisectors), np.sin(bisectors)], axis=1)
    robot = np.zeros(2) if robot_position is None else np.asarray(robot_position, dtype=np.float64).reshape(2)
    candidates = gaps >= gaps.max() - _TIE
    distance = np.where(candidates, np.linalg.norm(slots - robot, axis=1), np.inf)
    k = int(np.argmin(distance))
    yaw = (bisectors[k] + 2.0 * np.pi) % (2.0 * np.pi) - np.pi  # = wrap(b + pi)
    return float(slots[k, 0]), float(slots[k, 1]), float(yaw)


def queue_axis(member_positions: np.ndarray) -> np.ndarray:
    """Unit principal axis (2,) of the members' positions (PCA: top eigenvector of the 2x2 covariance)."""
    p = _members(member_positions, 2)
    centred = p - p.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred)
    return vecs[:, -1]


def queue_join_point(member_positions: np.ndarray, service_point: np.ndarray | None = None,
                     robot_position: np.ndarray | None = None,
                     min_spacing: float = 0.5) -> tuple[float, float, float]:
    """Where to join a queue: one spacing behind its last person, facing the head.

    1. Axis ``a`` by PCA (:func:`queue_axis`); members are ordered by ``s_j = (p_j - mean) . a``.
    2. Head: with a ``service_point``, the end member nearest to it. Without one, the end *farthest*
       from the robot is the head (the robot joins the end it reaches first, never walking along the
       queue; a tie picks the member with the larger ``s``). ``a`` is oriented from the head to the tail.
    3. Spacing ``s_bar`` = mean distance between consecutive members (at least ``min_spacing``).
    4. Goal = tail member's position ``+ s_bar a``; yaw = ``atan2(-a)`` (facing the head).

    Args:
        member_positions: (n, 2) positions [m], n >= 2.
        service_point: (2,) the point the queue faces (a machine, a counter) [m], or None.
        robot_position: (2,) robot position [m] (default the origin), used without a service point.
        min_spacing: Lower bound of the spacing [m].

    Returns:
        (x [m], y [m], yaw [rad]) of the join pose.

    Raises:
        ValueError: With fewer than 2 members, NaN, or all members at one point.
    """
    p = _members(member_positions, 2)
    axis = queue_axis(p)
    order = np.argsort((p - p.mean(axis=0)) @ axis, kind="stable")
    ordered = p[order]
    steps = np.linalg.norm(np.diff(ordered, axis=0), axis=1)
    if steps.sum() <= 1e-9:
        raise ValueError("queue_join_point: all members stand at one point")
    first, last = ordered[0], ordered[-1]
    if service_point is not None:
        ref = np.asarray(service_point, dtype=np.float64).reshape(2)
        d_first, d_last = np.linalg.norm(first - ref), np.linalg.norm(last - ref)
        head_is_first = bool(d_first < d_last - _TIE)
    else:
        ref = np.zeros(2) if robot_position is None else np.asarray(robot_position, dtype=np.float64).reshape(2)
        d_first, d_last = np.linalg.norm(first - ref), np.linalg.norm(last - ref)
        head_is_first = bool(d_first > d_last + _TIE)
    if not head_is_first:
        axis, ordered = -axis, ordered[::-1]
    spacing = max(float(steps.mean()), float(min_spacing))
    goal = ordered[-1] + spacing * axis
    return float(goal[0]), float(goal[1]), float(np.arctan2(-axis[1], -axis[0]))


def join_goal(group: Context | None, members: np.ndarray | None, goal: np.ndarray,
              join_goal_distance: float) -> np.ndarray | None:
    """This step's social goal (3,) in the robot frame, or None: the group is joined when the goal is at it.

    An O-formation whose centre lies within ``join_goal_distance`` [m] of the goal: its free slot
    (:func:`group_join_pose`). A queue with a member within that distance of the goal (the goal is its
    service point): its tail (:func:`queue_join_point`, the goal as service point).
    """
    if members is None:
        return None
    if group is Context.O_FORMATION and np.linalg.norm(goal - members.mean(axis=0)) <= join_goal_distance:
        return np.asarray(group_join_pose(members), dtype=np.float64)
    if group is Context.QUEUE and np.min(np.linalg.norm(members - goal, axis=1)) <= join_goal_distance:
        return np.asarray(queue_join_point(members, goal), dtype=np.float64)
    return None


class SocialGoalFilter:
    """Holds a social goal steady in the odometry frame against tracker flicker.

    A group seen partly (a missed member, an occlusion) gives a goal that jumps. New estimates within
    ``jump`` of the held goal are blended in (exponential average, rate ``alpha``); a jump, and the first
    goal, are accepted only after ``confirm`` consecutive estimates agree on them: a group perceived for
    one frame (walkers passing close, their new tracks' velocities not yet settled, read as a queue) is
    not a goal, which, held for ``missing`` updates, sent the robot 5 s off its way (Other development
    seed 6). Without an estimate the goal is held, for at most ``missing`` updates in a row: a queue
    that has dissolved (everyone served) must not keep the robot waiting at its old tail.

    Args:
        config: ``usan.yaml``'s ``social_goal_filter`` section (default: the shipped values).
    """

    def __init__(self, config: SocialGoalFilterConfig | None = None) -> None:
        self.config = config or SocialGoalFilterConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the goal (a new episode)."""
        self.goal: np.ndarray | None = None  # (x, y, yaw) in the odometry frame
        self._pending: np.ndarray | None = None
        self._count = 0
        self._missing = 0

    def update(self, estimate: np.ndarray | None, odom: np.ndarray) -> np.ndarray | None:
        """Blend ``estimate`` (robot frame, or None) in; return the held goal in the robot frame."""
        cfg = self.config
        self._missing = 0 if estimate is not None else self._missing + 1
        if self._missing >= cfg.missing:
            self.reset()
        if estimate is not None:
            new = np.array([*frame_to_world(estimate[:2], odom), float(wrap_angle(estimate[2] + odom[2]))])
            if self.goal is not None and np.linalg.norm(new[:2] - self.goal[:2]) < cfg.jump:
                self._pending, self._count = None, 0
                self.goal[:2] += cfg.alpha * (new[:2] - self.goal[:2])
                self.goal[2] = float(wrap_angle(self.goal[2] + cfg.alpha * wrap_angle(new[2] - self.goal[2])))
            else:
                same = self._pending is not None and np.linalg.norm(new[:2] - self._pending[:2]) < cfg.jump / 2
                self._pending, self._count = new, (self._count + 1 if same else 1)
                if self._count >= cfg.confirm:
                    self.goal, self._pending, self._count = new, None, 0
        return self.held(odom)

    def held(self, odom: np.ndarray) -> np.ndarray | None:
        """The held goal (3,) in the robot frame of the odometry pose ``odom`` (3,), or None; changes nothing."""
        if self.goal is None:
            return None
        local = world_to_frame(self.goal[:2], odom)
        return np.array([local[0], local[1], float(wrap_angle(self.goal[2] - odom[2]))])


@dataclass(frozen=True)
class SocialGoal:
    """The social goal stage's output for one step (robot frame).

    Attributes:
        estimate: This step's join goal (3,) x [m], y [m], yaw [rad] from the geometry, or None.
        pose: The goal pursued (3,) after :class:`SocialGoalFilter`, or None: no social goal.
    """

    estimate: np.ndarray | None
    pose: np.ndarray | None


def follow_tail(held: np.ndarray, spacing: float, people: np.ndarray, gate: float,
                max_range: float = np.inf, service_point: np.ndarray | None = None) -> np.ndarray | None:
    """A queue goal (3,) re-estimated from its tail person alone, or None.

    The held goal faces the queue, so its tail person stood ``spacing`` [m] ahead of it along its yaw.
    The queue advances as its head is served, so the tail person is looked for on the slots
    ``held + j spacing f`` (f the held facing), ``j = 1, 2, ...`` up to the ``service_point``'s slot (only
    ``j = 1`` without one): the nearest slot with a tracked person (P, 2) within ``gate`` [m] holds the
    tail, and the goal is ``spacing`` behind that person, with the held yaw (robot frame throughout).
    With a service point and nobody on any slot, the queue has emptied: the goal is the service point
    (the next customer stands there). None when the held goal is farther than ``max_range`` [m] from the
    robot, or without a service point nobody is within ``gate`` of the first slot.
    """
    if gate <= 0.0 or np.linalg.norm(held[:2]) > max_range:
        return None
    facing = np.array([np.cos(held[2]), np.sin(held[2])])
    slots = 1
    if service_point is not None:
        ahead = float((np.asarray(service_point, dtype=np.float64)[:2] - held[:2]) @ facing)
        slots = max(1, int(np.floor(ahead / spacing + 0.5)))
    places = held[:2] + spacing * np.arange(1, slots + 1)[:, None] * facing  # (slots, 2), nearest first
    people = np.asarray(people, dtype=np.float64).reshape(-1, 2)
    if len(people):
        distances = np.linalg.norm(people[None, :, :] - places[:, None, :], axis=2)  # (slots, P)
        occupied = np.flatnonzero(distances.min(axis=1) <= gate)
        if len(occupied):
            tail = people[int(np.argmin(distances[occupied[0]]))]
            point = tail - spacing * facing
            return np.array([point[0], point[1], float(held[2])])
    if service_point is None:
        return None
    return np.array([float(service_point[0]), float(service_point[1]), float(held[2])])


class SocialGoals:
    """The social goal stage: :func:`join_goal` through a :class:`SocialGoalFilter`.

    A queue goal also follows the queue's tail person while the queue is not perceived
    (:func:`follow_tail`, ``tail_gate``): standing behind the tail, the robot sees only that person (they
    hide the others from the laser), and the queue keeps moving as its head is served, down to fewer
    people than a queue needs to be perceived (``min_group_size``) and to none: then the goal (the queue's
    service point) is where to stand.

    Args:
        join_goal_distance: See :func:`join_goal` [m].
        config: The filter's constants.
    """

    def __init__(self, join_goal_distance: float, config: SocialGoalFilterConfig | None = None) -> None:
        self.join_goal_distance = float(join_goal_distance)
        self.filter = SocialGoalFilter(config)
        self.reset()

    def reset(self) -> None:
        """Forget the held goal (a new episode)."""
        self.filter.reset()
        self._queue_spacing: float | None = None  # [m] goal to tail person of the last queue estimate
        # readings of each kind since the held goal was set (a queue's goal follows its tail when unseen)
        self._votes = {Context.QUEUE: 0, Context.O_FORMATION: 0}

    def update(self, group: Context | None, members: np.ndarray | None, goal: np.ndarray,
               odom: np.ndarray, people: np.ndarray | None = None) -> SocialGoal:
        """This step's social goal from the perceived group (robot frame) and the odometry pose (3,).

        Args:
            group: The perceived group context (None: no group this step).
            members: (n, 2) its members [m], robot frame.
            goal: (2,) the navigation goal [m], robot frame.
            odom: (3,) the odometry pose x [m], y [m], yaw [rad].
            people: (P, 2) every tracked person [m], robot frame, for :func:`follow_tail` (None: not followed).
        """
        estimate = join_goal(group, members, goal, self.join_goal_distance)
        kind = None if estimate is None else group
        if kind is Context.QUEUE:
            self._queue_spacing = float(np.min(np.linalg.norm(members - estimate[:2], axis=1)))
        if kind is not None:
            self._votes[kind] += 1
        elif (people is not None and self._queue_spacing is not None and self.filter.goal is not None
              and self._votes[Context.QUEUE] > self._votes[Context.O_FORMATION]):
            # A queue of two or three plus a passer-by reads as a circle for a few frames: the held goal is a
            # queue's while most of the readings that set it were queues.
            cfg = self.filter.config
            estimate = follow_tail(self.filter.held(odom), self._queue_spacing, people, cfg.tail_gate, cfg.tail_range,
                                   service_point=goal)
        before = None if self.filter.goal is None else self.filter.goal[:2].copy()
        pose = self.filter.update(estimate, odom)
        if pose is None:
            self._queue_spacing = None
            self._votes = dict.fromkeys(self._votes, 0)
        elif kind is not None and (before is None
                                   or np.linalg.norm(self.filter.goal[:2] - before) >= self.filter.config.jump):
            self._votes = {**dict.fromkeys(self._votes, 0), kind: 1}  # a new goal: its readings start now
        return SocialGoal(estimate, pose)
