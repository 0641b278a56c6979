"""What the local planner knows at planning time, in the robot frame (x forward, y left), plus scan helpers.

Everything here is numpy only (no simulator): the scene is built from observations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from usan_gym.geometry import scan_angles, wrap_angle

#: Number of Hough axis angles in [0, pi) (2 deg apart) and the offset bin [m] of :func:`estimate_corridor`.
_HOUGH_ANGLES = 90
_HOUGH_BIN = 0.05


class CorridorEstimate(NamedTuple):
    """A corridor estimated from two parallel walls of the scan, in the robot frame at planning time.

    Not the ground-truth corridor the env builds (:mod:`usan_gym.envs.layout`): this is what the laser shows.

    Attributes:
        offset: Signed lateral distance [m] of the robot from the corridor centre line, positive when
            the robot is left of it (seen along ``direction``).
        direction: Angle [rad] of the corridor axis in the robot frame, oriented along the direction of
            travel (towards the goal).
        width: Wall-to-wall distance [m].
    """

    offset: float
    direction: float
    width: float


class PerceivedGroup(NamedTuple):
    """An O-space as the robot perceives it: a tracked group's circle in the robot frame.

    Not the ground-truth group the env places (:mod:`usan_gym.envs.layout`): this is what the tracker shows.

    Attributes:
        center: (2,) centre [m].
        radius: Radius [m] (mean member distance from the centre).
    """

    center: np.ndarray
    radius: float


def _points(value: object, name: str, width: int = 2) -> np.ndarray:
    """Validate a (n, width) finite float array (an empty input gives (0, width))."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, width))
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"Scene.{name} must have shape (n, {width}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Scene.{name} contains NaN or infinite values")
    return arr


def _vector(value: object, name: str, size: int) -> np.ndarray:
    """Validate a (size,) finite float vector."""
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"Scene.{name} must be {size} finite numbers, got {value!r}")
    return arr


@dataclass
class Scene:
    """The planner's knowledge of the world, all in the robot frame at planning time (SI units).

    Attributes:
        scan_points: (M, 2) laser returns [m] (max-range returns dropped, see :func:`scan_to_points`).
        people_positions: (P, 2) tracked people [m].
        people_velocities: (P, 2) their velocities [m/s] (world velocity rotated into the robot frame;
            the planner predicts people at constant velocity).
        goal: (2,) navigation goal point [m].
        goal_yaw: Optional desired final heading [rad] at the goal.
        goal_pass_radius: Optional radius [m] within which the goal counts as reached on the way (a goal
            to pass through, no stop: :func:`~usan_gym.agents.objectives.goal_cost`); None: stop at it.
        social_goal: Optional (3,) social goal pose x [m], y [m], yaw [rad] (a slot on a group's circle,
            the tail of a queue).
        activity_zones: (4, 2) polygons [m] that should not be entered (person-object zones).
        corridor: Optional corridor estimate (see :class:`CorridorEstimate`).
        groups: O-spaces (see :class:`PerceivedGroup`).
    """

    scan_points: np.ndarray
    goal: np.ndarray
    people_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    people_velocities: np.ndarray | None = None
    goal_yaw: float | None = None
    goal_pass_radius: float | None = None
    social_goal: np.ndarray | None = None
    activity_zones: list[np.ndarray] = field(default_factory=list)
    corridor: CorridorEstimate | None = None
    groups: list[PerceivedGroup] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.scan_points = _points(self.scan_points, "scan_points")
        self.goal = _vector(self.goal, "goal", 2)
        self.people_positions = _points(self.people_positions, "people_positions")
        if self.people_velocities is None:
            self.people_velocities = np.zeros_like(self.people_positions)
        self.people_velocities = _points(self.people_velocities, "people_velocities")
        if self.people_velocities.shape != self.people_positions.shape:
            raise ValueError(
                f"Scene.people_velocities {self.people_velocities.shape} does not match "
                f"people_positions {self.people_positions.shape}"
            )
        if self.goal_yaw is not None:
            self.goal_yaw = float(_vector(self.goal_yaw, "goal_yaw", 1)[0])
        if self.goal_pass_radius is not None:
            self.goal_pass_radius = float(_vector(self.goal_pass_radius, "goal_pass_radius", 1)[0])
            if self.goal_pass_radius <= 0:
                raise ValueError(f"Scene.goal_pass_radius must be positive, got {self.goal_pass_radius}")
        if self.social_goal is not None:
            self.social_goal = _vector(self.social_goal, "social_goal", 3)
        zones = [_points(z, "activity_zones[i]") for z in self.activity_zones]
        if any(z.shape[0] < 3 for z in zones):
            raise ValueError("Scene.activity_zones: each polygon needs at least 3 vertices")
        self.activity_zones = zones
        if self.corridor is not None:
            c = _vector(tuple(self.corridor), "corridor", 3)
            if c[2] <= 0:
                raise ValueError(f"Scene.corridor width must be positive, got {c[2]}")
            self.corridor = CorridorEstimate(float(c[0]), float(c[1]), float(c[2]))
        groups = []
        for g in self.groups:
            center, radius = g
            r = float(_vector(radius, "groups[i].radius", 1)[0])
            if r <= 0:
                raise ValueError(f"Scene.groups radius must be positive, got {r}")
            groups.append(PerceivedGroup(_vector(center, "groups[i].center", 2), r))
        self.groups = groups


def scan_to_points(scan: np.ndarray, fov_rad: float, range_max: float, max_range_fraction: float = 0.999
                   ) -> np.ndarray:
    """Laser ranges -> robot-frame points, dropping max-range (no-hit) returns.

    Beam ``i`` of ``N`` has angle ``a_i = -fov/2 + i fov / (N - 1)`` (:func:`usan_gym.geometry.scan_angles`);
    its point is ``r_i (cos a_i, sin a_i)``.
    Returns with ``r >= max_range_fraction * range_max``, ``r <= 0`` or non-finite are dropped.

    Args:
        scan: (N,) ranges [m], counter-clockwise.
        fov_rad: Field of view [rad] (``SensorSpec.scan_fov``).
        range_max: Maximum range [m] (``SensorSpec.scan_range``).
        max_range_fraction: Returns at or beyond this fraction of ``range_max`` count as no hit.

    Returns:
        (M, 2) points [m], M <= N.
    """
    r = np.asarray(scan, dtype=np.float64).reshape(-1)
    if not range_max > 0:
        raise ValueError(f"range_max must be positive, got {range_max}")
    a = scan_angles(r.size, fov_rad)
    keep = np.isfinite(r) & (r > 0) & (r < max_range_fraction * range_max)
    r, a = r[keep], a[keep]
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)


def _hough_peaks(points: np.ndarray, min_width: float, max_width: float, min_points: int,
                 min_wall_distance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For each axis angle, the strongest wall offset left and right of the robot.

    The axis angle ``t`` has left normal ``n = (-sin t, cos t)``; a point's offset is ``rho = p . n``.
    Offsets are histogrammed in 5 cm bins (smoothed over 3 bins); the strongest bin with
    ``rho > min_wall_distance`` is the left wall and with ``rho < -min_wall_distance`` the right wall.

    Returns:
        (angles (A,), rho_left (A,), rho_right (A,), support (A,)), support = the weaker wall's count,
        0 where the two walls are not ``min_width``-``max_width`` apart or weaker than ``min_points``.
    """
    angles = np.arange(_HOUGH_ANGLES) * (np.pi / _HOUGH_ANGLES)
    normals = np.stack([-np.sin(angles), np.cos(angles)], axis=1)  # (A, 2)
    rho = normals @ points.T  # (A, M)
    reach = float(np.max(np.abs(rho))) + _HOUGH_BIN
    n_bins = int(np.ceil(2 * reach / _HOUGH_BIN)) + 1
    bins = np.clip(np.floor((rho + reach) / _HOUGH_BIN).astype(np.int64), 0, n_bins - 1)
    flat = bins + n_bins * np.arange(_HOUGH_ANGLES)[:, None]
    hist = np.bincount(flat.ravel(), minlength=_HOUGH_ANGLES * n_bins).reshape(_HOUGH_ANGLES, n_bins)
    smooth = hist.copy()
    smooth[:, 1:] += hist[:, :-1]
    smooth[:, :-1] += hist[:, 1:]
    centers = (np.arange(n_bins) + 0.5) * _HOUGH_BIN - reach
    left_part = np.where(centers[None] > min_wall_distance, smooth, -1)
    right_part = np.where(centers[None] < -min_wall_distance, smooth, -1)
    i_left, i_right = np.argmax(left_part, axis=1), np.argmax(right_part, axis=1)
    rows = np.arange(_HOUGH_ANGLES)
    c_left, c_right = left_part[rows, i_left], right_part[rows, i_right]
    rho_left, rho_right = centers[i_left], centers[i_right]
    width = rho_left - rho_right
    support = np.minimum(c_left, c_right)
    ok = (support >= min_points) & (width >= min_width - 2 * _HOUGH_BIN) & (width <= max_width + 2 * _HOUGH_BIN)
    return angles, rho_left, rho_right, np.where(ok, support, 0)


def _refine(points: np.ndarray, angle: float, rho_left: float, rho_right: float, inlier: float,
            min_points: int) -> tuple[float, float, float, float] | None:
    """Least-squares fit of two parallel lines to the inliers of a Hough pair.

    Each wall's inliers (within ``inlier`` of its coarse line) are centred on their own mean; the common
    direction is the principal axis of the pooled centred points; each wall's offset is its mean's
    projection on the left normal.

    Returns:
        (axis angle [rad] near ``angle``, rho_left [m], rho_right [m] along its left normal, RMS distance
        [m] of the inliers to their fitted lines), or None with fewer than ``min_points`` inliers per wall.
    """
    normal = np.array([-np.sin(angle), np.cos(angle)])
    rho = points @ normal
    left = points[np.abs(rho - rho_left) < inlier]
    right = points[np.abs(rho - rho_right) < inlier]
    if len(left) < max(2, min_points) or len(right) < max(2, min_points):
        return None
    pooled = np.concatenate([left - left.mean(axis=0), right - right.mean(axis=0)])
    _, vecs = np.linalg.eigh(pooled.T @ pooled)
    axis = vecs[:, -1]
    if axis @ np.array([np.cos(angle), np.sin(angle)]) < 0:
        axis = -axis
    normal = np.array([-axis[1], axis[0]])
    theta = float(np.arctan2(axis[1], axis[0]))
    rms = float(np.sqrt(np.mean((pooled @ normal) ** 2)))
    return theta, float(left.mean(axis=0) @ normal), float(right.mean(axis=0) @ normal), rms


def estimate_corridor(scan_points: np.ndarray, goal: np.ndarray | None = None, min_width: float = 1.5,
                      max_width: float = 4.0, min_points: int = 10, inlier: float = 0.1,
                      separation_rad: float = np.deg2rad(20.0), max_rms: float = 0.04) -> CorridorEstimate | None:
    """Fit two parallel walls, one on each side of the robot, and return the corridor they bound.

    Method (vectorized Hough transform, then least squares):

    1. For 90 axis angles ``t`` in [0, pi), histogram the offsets ``rho = p . (-sin t, cos t)`` of the
       points; the strongest offset left (``rho > 0.2 m``) and right (``rho < -0.2 m``) of the robot are
       the candidate walls; a pair is kept when both have at least ``min_points`` points and lie
       ``min_width``-``max_width`` apart.
    2. Non-maximum suppression over angles (``separation_rad``) leaves distinct axes; among those with at
       least half the best support, the axis closest to the goal direction is chosen (mod pi).
    3. Both walls are refit together (common direction by PCA of the inliers, see :func:`_refine`); the
       fit is rejected when its RMS residual exceeds ``max_rms`` (scattered points are no walls).

    The axis is then oriented towards the goal (``cos(direction - goal bearing) >= 0``; without a goal,
    towards +x), so that "left" means left in the direction of travel; ``offset = -(rho_l + rho_r) / 2``
    (the robot is at ``rho = 0``) and ``width = rho_l - rho_r``.

    Args:
        scan_points: (M, 2) robot-frame scan points [m].
        goal: (2,) goal point [m] (or None).
        min_width: Narrowest corridor [m].
        max_width: Widest corridor [m].
        min_points: Minimum points per wall.
        inlier: Inlier distance of the refit [m].
        separation_rad: Distinct axes are at least this far apart [rad].
        max_rms: Largest RMS distance [m] of the inliers to the fitted walls.

    Returns:
        The :class:`CorridorEstimate`, or None when there are no two parallel walls ``min_width``-``max_width``
        apart around the robot.
    """
    points = _points(scan_points, "scan_points")
    points = points[np.einsum("md,md->m", points, points) <= (2.0 * max_width) ** 2]  # walls' near parts
    if len(points) < 2 * min_points:
        return None
    angles, rho_l, rho_r, support = _hough_peaks(points, min_width, max_width, min_points, 0.2)
    if not np.any(support > 0):
        return None
    # Non-maximum suppression on the circular angle axis.
    window = max(1, int(round(separation_rad / (np.pi / _HOUGH_ANGLES))))
    ring = np.concatenate([support[-window:], support, support[:window]])
    neighbourhood = np.lib.stride_tricks.sliding_window_view(ring, 2 * window + 1).max(axis=1)
    is_peak = (support > 0) & (support >= neighbourhood)
    is_peak &= support >= 0.5 * support.max()
    peaks = np.flatnonzero(is_peak)
    g = np.zeros(2) if goal is None else np.asarray(goal, dtype=np.float64).reshape(2)
    bearing = float(np.arctan2(g[1], g[0])) if np.hypot(*g) > 1e-9 else 0.0
    diff = np.abs(wrap_angle(2.0 * (angles[peaks] - bearing))) / 2.0  # axis angle difference mod pi
    best = peaks[np.lexsort((-support[peaks], diff))[0]]
    fit = _refine(points, float(angles[best]), float(rho_l[best]), float(rho_r[best]), inlier, min_points)
    if fit is None or fit[3] > max_rms:
        return None
    theta, r_left, r_right, _ = fit
    width = r_left - r_right
    if not (min_width <= width <= max_width) or r_left <= 0 or r_right >= 0:
        return None
    offset = -0.5 * (r_left + r_right)
    if np.cos(theta - bearing) < 0:  # flip the axis: left and right swap, offsets change sign
        theta, offset = theta - np.pi, -offset
    return CorridorEstimate(float(offset), float(wrap_angle(theta)), float(width))
