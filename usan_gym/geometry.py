"""Vectorized 2D geometry helpers (numpy only). Angles in radians, lengths in metres."""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def rotation(yaw: float) -> np.ndarray:
    """2x2 rotation matrix for a yaw angle [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def world_to_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Express world points (..., 2) in the frame of ``pose`` = (x, y, yaw)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    # (x', y') = R(-yaw) (p - t), as one matrix product on row vectors
    return (np.asarray(points, dtype=np.float64) - pose[:2]) @ np.array([[c, -s], [s, c]])


def frame_to_world(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Inverse of :func:`world_to_frame`."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.asarray(points, dtype=np.float64) @ np.array([[c, s], [-s, c]]) + pose[:2]


def rotate_vectors(vectors: np.ndarray, yaw: float) -> np.ndarray:
    """Rotate vectors (..., 2) by ``yaw`` [rad] (no translation)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.asarray(vectors, dtype=np.float64) @ np.array([[c, s], [-s, c]])


def box_corners(center: np.ndarray, size: np.ndarray, yaw: float) -> np.ndarray:
    """Corners (4, 2) of an oriented rectangle, counter-clockwise.

    Args:
        center: (2,) centre [m].
        size: (2,) full extents along the box's own x and y [m].
        yaw: Orientation [rad].
    """
    hx, hy = 0.5 * np.asarray(size[:2], dtype=np.float64)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ rotation(yaw).T + np.asarray(center[:2], dtype=np.float64)


def polygon_edges(polygon: np.ndarray) -> np.ndarray:
    """Closed edges (n, 2, 2) of a polygon given as (n, 2) vertices."""
    poly = np.asarray(polygon, dtype=np.float64)
    return np.stack([poly, np.roll(poly, -1, axis=0)], axis=1)


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule: which of ``points`` (..., 2) lie inside ``polygon`` (n, 2). Returns bool (...)."""
    pts = np.asarray(points, dtype=np.float64)
    poly = np.asarray(polygon, dtype=np.float64)
    x, y = pts[..., 0, None], pts[..., 1, None]
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(crosses & (x < x_at), axis=-1) % 2 == 1


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance from each point (P, 2) to each segment (S, 2, 2). Returns (P, S) [m]."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    denom = np.maximum(np.einsum("sd,sd->s", ab, ab), 1e-12)
    ap = pts[:, None, :] - a[None]
    t = np.clip(np.einsum("psd,sd->ps", ap, ab) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(pts[:, None, :] - closest, axis=-1)


def closest_point_on_segments(points: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point (P, 2), the closest point (P, 2) over all segments (S, 2, 2) and its distance (P,)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    denom = np.maximum(np.einsum("sd,sd->s", ab, ab), 1e-12)
    t = np.clip(np.einsum("psd,sd->ps", pts[:, None, :] - a[None], ab) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    dist = np.linalg.norm(pts[:, None, :] - closest, axis=-1)
    idx = np.argmin(dist, axis=1)
    rows = np.arange(len(pts))
    return closest[rows, idx], dist[rows, idx]


def segments_intersect(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Proper intersection test of segment batches, broadcast over leading dims.

    Args:
        p0: (..., 2) first endpoints of the first segments.
        p1: (..., 2) second endpoints of the first segments.
        q0: (..., 2) first endpoints of the second segments.
        q1: (..., 2) second endpoints of the second segments.

    Returns:
        bool (...): True where the segments cross (touching at an endpoint counts).
    """

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])

    d1, d2 = cross(q0, q1, p0), cross(q0, q1, p1)
    d3, d4 = cross(p0, p1, q0), cross(p0, p1, q1)
    return ((d1 * d2) <= 0) & ((d3 * d4) <= 0) & ~((d1 == 0) & (d2 == 0) & (d3 == 0) & (d4 == 0))


def integrate_unicycle(pose: np.ndarray, v: float, omega: float, dt: float) -> np.ndarray:
    """Exact unicycle motion of a pose (x, y, yaw) over ``dt`` [s] at constant (v [m/s], omega [rad/s]).

    ``omega ~ 0``: ``x += v dt cos(yaw)``, ``y += v dt sin(yaw)``; else with ``r = v / omega``:
    ``x += r (sin(yaw + omega dt) - sin yaw)``, ``y -= r (cos(yaw + omega dt) - cos yaw)``;
    ``yaw += omega dt`` wrapped to [-pi, pi). Used by the env (the robot) and the agents (odometry).
    """
    x, y, yaw = (float(c) for c in pose)
    if abs(omega) < 1e-9:
        x, y = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw)
    else:
        r = v / omega
        end = yaw + omega * dt
        x, y = x + r * (math.sin(end) - math.sin(yaw)), y - r * (math.cos(end) - math.cos(yaw))
    return np.array([x, y, float(wrap_angle(yaw + omega * dt))])


def column_to_bearing(u: np.ndarray, hfov_rad: float, principal_u: float = 0.5) -> np.ndarray:
    """Bearing of a normalized image column for a pinhole camera looking along +x.

    ``f = 0.5 / tan(hfov / 2)`` (focal length in image widths), ``bearing = atan((c_u - u) / f)`` with the
    principal point ``c_u`` (0.5 for an ideal camera): u = c_u gives 0, u = 0 (left edge) +hfov / 2.

    Args:
        u: Normalized columns in [0, 1], 0 = left edge, any shape.
        hfov_rad: Horizontal field of view [rad].
        principal_u: Principal point ``c_u``, normalized column.

    Returns:
        Bearings [rad], positive to the left, same shape as ``u``.
    """
    f = 0.5 / math.tan(0.5 * hfov_rad)
    return np.arctan((principal_u - np.asarray(u, dtype=np.float64)) / f)


def scan_angles(n_beams: int, fov: float) -> np.ndarray:
    """Bearings of a laser's beams [rad], counter-clockwise from -fov/2 to +fov/2 (the ``scan`` order).

    The one definition of the beam order: the env's laser, the agents' scan points and the object
    localization all use it.
    """
    return np.linspace(-0.5 * fov, 0.5 * fov, n_beams)
