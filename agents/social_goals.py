"""Social goals from the geometry of a group (DESIGN section 7): where to stand to join it.

Positions are in any common 2D frame (the planner uses the robot frame, robot at the origin); the
returned pose is ``(x [m], y [m], yaw [rad])`` in the same frame.
"""

from __future__ import annotations

import numpy as np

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
