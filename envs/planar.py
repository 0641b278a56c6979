"""The scene's horizontal cross-sections: what the 2D laser sees and what the robot's footprint touches.

Every obstacle of a layout is a yawed box standing on the floor and every person's laser-visible
shape is two vertical leg cylinders, so a horizontal plane cuts the scene into rectangles and
circles. A laser whose beams lie in one plane therefore sees exactly the 2D ray cast against that
cross-section, and the robot's footprint cylinder touches an obstacle exactly when its disc meets a
rectangle cut from the boxes spanning its height band. Both are computed here in numpy, for all
beams and edges at once, several times cheaper than PyBullet's ``rayTestBatch`` of the same beams
(tests/envs/test_planar.py checks the ranges against that ray batch: walls to 1e-6 m; PyBullet's ray
test against a cylinder is a convex cast with a margin, off by 0.1-0.2 mm in the median and 3-5 mm at
the 99th percentile on legs, and it hits a few beams that pass just outside a leg). The camera keeps
rendering the full 3D scene in PyBullet.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from usan_gym.geometry import box_corners

from .layout import Box

#: A beam that misses everything reads this distance (then clipped to the laser's range by the caller).
NO_HIT = np.inf
#: Slack of the edge parameter u in [0, 1] (relative to the edge's length): rounding at shared corners.
CORNER_TOLERANCE = 1e-9
#: w @ _QUARTER_TURN = (-w_y, w_x): then d . (w @ _QUARTER_TURN) = cross(w, d)
_QUARTER_TURN = np.array([[0.0, 1.0], [-1.0, 0.0]])


def _cut_boxes(boxes: Sequence[Box], z_low: float, z_high: float) -> list[Box]:
    """Colliding boxes whose vertical extent meets the band [z_low, z_high] [m] (a plane when equal)."""
    return [b for b in boxes if b.collides
            and b.center[2] - 0.5 * b.size[2] <= z_high and b.center[2] + 0.5 * b.size[2] >= z_low]


def _footprints(boxes: Sequence[Box]) -> np.ndarray:
    """Footprint corners (B, 4, 2) [m] of ``boxes``, counter-clockwise."""
    if not boxes:
        return np.zeros((0, 4, 2))
    return np.stack([box_corners(np.asarray(b.center[:2]), np.asarray(b.size[:2]), b.yaw) for b in boxes])


class PlanarSection:
    """The rectangles one horizontal band of a layout cuts out of its boxes, with ray and disc queries.

    Attributes:
        footprints: (B, 4, 2) the cut boxes' corners [m], counter-clockwise.
    """

    def __init__(self, boxes: Sequence[Box], z_low: float, z_high: float | None = None) -> None:
        """Cut the colliding ``boxes`` with the band [z_low, z_high] (the plane z_low when z_high is None) [m]."""
        cut = _cut_boxes(boxes, z_low, z_low if z_high is None else z_high)
        self.footprints = _footprints(cut)
        starts = self.footprints.reshape(-1, 2)
        edges = (np.roll(self.footprints, -1, axis=1) - self.footprints).reshape(-1, 2)
        self._count = len(starts)
        self._starts = starts
        # rows (e_y, -e_x): d . row = cross(d, e) and w . row = cross(w, e); (-e_y, e_x) points into the box
        self._cross_rows = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        self._inward = -self._cross_rows
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        self._inverse_length = 1.0 / np.maximum(lengths, 1e-12)
        # box frames for the disc test: centre, axes (rows: unit x, unit y), half extents
        self._centers = np.array([b.center[:2] for b in cut], dtype=np.float64).reshape(-1, 2)
        yaws = np.array([b.yaw for b in cut], dtype=np.float64)
        # point in box frame = rel_x * _axes_x + rel_y * _axes_y (rows of the inverse rotation)
        self._axes_x = np.stack([np.cos(yaws), -np.sin(yaws)], axis=1)
        self._axes_y = np.stack([np.sin(yaws), np.cos(yaws)], axis=1)
        self._half = 0.5 * np.array([b.size[:2] for b in cut], dtype=np.float64).reshape(-1, 2)

    def cast(self, origin: np.ndarray, directions: np.ndarray, start: float) -> np.ndarray:
        """Distance [m] from ``origin`` along each unit direction to the first edge at or beyond ``start``.

        An edge is met at distance ``t = cross(a - o, e) / cross(d, e)`` where the ray crosses it
        (``0 <= cross(a - o, d) / cross(d, e) <= 1``), for every (edge, ray) pair at once. Only the edges
        a ray can meet first take part: those facing the origin, and every edge of a box nearer than
        ``start`` (a ray that begins inside a box, or beyond its near face, meets its far face first).

        Args:
            origin: (2,) ray origin [m].
            directions: (K, 2) unit ray directions.
            start: Distance from the origin where the rays begin [m] (edges nearer are ignored).

        Returns:
            (K,) distances [m]; :data:`NO_HIT` where a ray meets no edge.
        """
        if self._count == 0:
            return np.full(len(directions), NO_HIT)
        to_start = self._starts - np.asarray(origin, dtype=np.float64)[:2]
        # signed distance of the origin outside each edge's line (>= 0: the edge faces the origin)
        outside = (to_start * self._inward).sum(axis=1) * self._inverse_length
        # the largest of a box's four is a lower bound of the origin's distance to it (negative inside)
        near = outside.reshape(-1, 4).max(axis=1) < start
        edges = np.flatnonzero((outside >= 0.0) | np.repeat(near, 4))
        if len(edges) == 0:
            return np.full(len(directions), NO_HIT)
        w = to_start[edges]
        denom = self._cross_rows[edges] @ directions.T  # (E, K) cross(d, e)
        u = (w @ _QUARTER_TURN) @ directions.T  # (E, K) cross(a - o, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            inverse = 1.0 / denom
            t = (w * self._cross_rows[edges]).sum(axis=1)[:, None] * inverse
            u *= inverse
        # a ray parallel to an edge gives NaN or inf: NaN fails every comparison, inf is no hit anyway;
        # the tolerance keeps a ray aimed at a corner shared by two facing edges from slipping between them
        return np.where((np.abs(u - 0.5) <= 0.5 + CORNER_TOLERANCE) & (t >= start), t, NO_HIT).min(axis=0)

    def signed_distances(self, point: np.ndarray) -> np.ndarray:
        """Signed distance (B,) [m] from ``point`` (2,) [m] to each cut rectangle (negative inside)."""
        rel = np.asarray(point, dtype=np.float64)[:2] - self._centers
        q = np.abs(rel[:, 0:1] * self._axes_x + rel[:, 1:2] * self._axes_y) - self._half  # (B, 2) box frame
        outside = np.hypot(np.maximum(q[:, 0], 0.0), np.maximum(q[:, 1], 0.0))
        return outside + np.minimum(q.max(axis=1), 0.0)

    def disc_touches(self, center: np.ndarray, radius: float, tolerance: float = 1e-4) -> bool:
        """Whether the disc of ``radius`` [m] at ``center`` (2,) [m] meets a cut rectangle (within ``tolerance``)."""
        if len(self._centers) == 0:
            return False
        return bool(np.min(self.signed_distances(center)) <= radius + tolerance)


def cast_circles(origin: np.ndarray, directions: np.ndarray, start: float, centers: np.ndarray,
                 radius: float) -> np.ndarray:
    """Distance [m] along each unit direction from ``origin`` to the first of equal circles.

    A ray that begins (at ``start``) inside a circle is blocked there: it reads ``start``.

    Args:
        origin: (2,) ray origin [m].
        directions: (K, 2) unit ray directions.
        start: Distance from the origin where the rays begin [m].
        centers: (C, 2) circle centres [m].
        radius: Circle radius [m].

    Returns:
        (K,) distances [m]; :data:`NO_HIT` where a ray meets no circle.
    """
    if len(centers) == 0:
        return np.full(len(directions), NO_HIT)
    f = np.asarray(origin, dtype=np.float64)[:2] - centers  # (C, 2)
    b = f @ directions.T  # (C, K) d . f: the ray passes the centre at distance -b
    disc = b * b - ((f * f).sum(axis=1) - radius * radius)[:, None]
    met = disc >= 0.0
    if not met.any():
        return np.full(len(directions), NO_HIT)
    root = np.sqrt(np.where(met, disc, 0.0))
    met &= root - b >= start  # the ray leaves the circle beyond its start
    return np.where(met, np.maximum(-b - root, start), NO_HIT).min(axis=0)
