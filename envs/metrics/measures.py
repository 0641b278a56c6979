"""Pure measures the episode metrics are made of: body-surface distances, zones, path length, jerk.

World frame, metres, seconds, radians. Queue, group and corridor geometry is in
:mod:`usan_gym.envs.metrics.social_geometry`.
"""

from __future__ import annotations

import math

import numpy as np

from usan_gym.geometry import points_in_polygon


def surface_distances(
    robot_xy: np.ndarray,
    people_xy: np.ndarray,
    active: np.ndarray,
    robot_radius: float,
    person_radius: float,
) -> np.ndarray:
    """Distance between the robot's and each person's body surface.

    ``d_i = |r - p_i| - robot_radius - person_radius`` [m]; negative when the discs overlap;
    ``+inf`` for inactive people. This body-surface distance is what every proxemic metric uses.

    Args:
        robot_xy: (2,) robot centre [m].
        people_xy: (P, 2) person centres [m].
        active: (P,) bool, False for people who left the scene.
        robot_radius: Robot footprint radius [m].
        person_radius: Person body radius [m].

    Returns:
        (P,) float64 distances [m].

    """
    d = np.asarray(people_xy, dtype=np.float64).reshape(-1, 2) - np.asarray(robot_xy, dtype=np.float64)[:2]
    dist = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) - (robot_radius + person_radius)
    return np.where(np.asarray(active, dtype=bool), dist, np.inf)


def in_any_polygon(point: np.ndarray, polygons: list[np.ndarray]) -> bool:
    """Whether ``point`` (2,) lies inside at least one of ``polygons`` (each (n, 2) [m]), even-odd rule.

    Used for activity zones (robot centre point). An empty list gives False.
    """
    p = np.asarray(point, dtype=np.float64)[:2]
    return any(bool(points_in_polygon(p, poly)) for poly in polygons)


def accelerations(speeds: np.ndarray, dt: float) -> np.ndarray:
    """Forward accelerations by forward differences, ``a_k = (v_{k+1} - v_k) / dt`` [m/s^2].

    Args:
        speeds: (N,) forward speeds [m/s] sampled every ``dt`` [s].
        dt: Sample period [s].

    Returns:
        (max(N - 1, 0),) accelerations [m/s^2].

    """
    return np.diff(np.asarray(speeds, dtype=np.float64)) / dt


def jerks(speeds: np.ndarray, dt: float) -> np.ndarray:
    """Forward jerks, ``j_k = (a_{k+1} - a_k) / dt = (v_{k+2} - 2 v_{k+1} + v_k) / dt^2`` [m/s^3].

    Args:
        speeds: (N,) forward speeds [m/s] sampled every ``dt`` [s].
        dt: Sample period [s].

    Returns:
        (max(N - 2, 0),) jerks [m/s^3].

    """
    return np.diff(np.asarray(speeds, dtype=np.float64), n=2) / (dt * dt)


def reference_path_length(start_xy: np.ndarray, waypoints: np.ndarray) -> float:
    """Straight-line length ``|w_0 - s| + sum_k |w_{k+1} - w_k|`` [m] of the tour from the start.

    A lower bound of any feasible path through the waypoints (the SPL reference ``L_ref``).
    """
    start = np.asarray(start_xy, dtype=np.float64)[:2]
    pts = np.vstack([start, np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)])
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


class PolygonSet:
    """Several polygons flattened to one edge list, for a one-shot vectorized even-odd test of a point."""

    def __init__(self, polygons: list[np.ndarray]) -> None:
        """Flatten ``polygons`` (each (n_i, 2) [m]) into one edge table.

        Args:
            polygons: The polygons; may be empty (then nothing contains any point).
        """
        polys = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in polygons]
        self.count = len(polys)
        if not polys:
            polys = [np.zeros((0, 2))]
        a = np.concatenate(polys, axis=0)
        b = np.concatenate([np.roll(p, -1, axis=0) for p in polys], axis=0)
        self.owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(polys)]).astype(np.intp)
        self.x0, self.y0, self.y1 = a[:, 0], a[:, 1], b[:, 1]
        dy = b[:, 1] - a[:, 1]
        safe = np.where(dy == 0.0, 1.0, dy)
        self.inv_slope = np.where(dy == 0.0, 0.0, (b[:, 0] - a[:, 0]) / safe)

    def contains(self, x: float, y: float) -> np.ndarray:
        """(count,) bool: which polygons contain (x, y) (even-odd rule, same as ``points_in_polygon``)."""
        crosses = (self.y0 > y) != (self.y1 > y)
        hit = crosses & (x < self.x0 + (y - self.y0) * self.inv_slope)
        return np.bincount(self.owner[hit], minlength=self.count) % 2 == 1


class SegmentDistance:
    """Distance from a point to the nearest of many fixed segments (the layout's obstacle edges)."""

    def __init__(self, segments: np.ndarray) -> None:
        """Precompute the segments' directions.

        Args:
            segments: (S, 2, 2) segment end points [m]; may be empty.
        """
        self._a = segments[:, 0].copy()
        self._ab = segments[:, 1] - segments[:, 0]
        self._inv_den = 1.0 / np.maximum(np.einsum("sd,sd->s", self._ab, self._ab), 1e-12)

    def __call__(self, xy: np.ndarray) -> float:
        """Distance [m] from ``xy`` (2,) to the nearest segment, +inf without segments.

        Per segment a + t (b - a): ``t = clip((x - a) . (b - a) / |b - a|^2, 0, 1)``, distance
        ``|x - a - t (b - a)|``.
        """
        if len(self._a) == 0:
            return math.inf
        ap = xy - self._a
        t = np.einsum("sd,sd->s", ap, self._ab) * self._inv_den
        np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
        d = ap - t[:, None] * self._ab
        return math.sqrt(float(np.einsum("sd,sd->s", d, d).min()))
