"""Camera poses for the image dataset: where the robot's camera stands to see a visual context.

Poses are drawn in a built world (:class:`usan_gym.envs.layout.Layout`) inside the regions of the
wanted class, facing into the room (docs/architecture.md, "Perception"):

* ``art_gallery`` / ``vending_machine``: towards one of the region's artworks / machines (the class's
  landmark), from 1.2-4.0 m in front of it, with +-20 deg of yaw jitter (it stays in the 60 deg view);
* ``hallway``: along the corridor, either way, from its central half (across), with at least 3 m of
  corridor ahead, +-10 deg (close to a side wall a corridor view is mostly wall);
* ``other``: towards a random point of the room at least 2.5 m away.

Those are the *landmark views*; *route views* are a random position of the region with a uniformly
random yaw and at least :data:`ROUTE_FREE_AHEAD` of free floor ahead, which is what the robot's camera
sees while it drives through a room (oblique artworks, machines at the side).

Candidate positions keep 0.4 m from every obstacle face and 1 m from every person, and no person
stands within 0.45 m of the line of sight to a landmark (a spectator or a queue must not hide the
artwork or machine that defines the class, else the label is not visible in the image).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usan_gym.geometry import point_segment_distance, points_in_polygon, segments_intersect
from usan_gym.types import Context
from usan_gym.views import LANDMARKS

VIEWS: tuple[str, ...] = ("landmark", "route")
OBSTACLE_CLEARANCE = 0.4  # [m] camera position to any obstacle face
PERSON_CLEARANCE = 1.0  # [m] camera position to any person centre (a closer person fills the view)
SIGHT_CLEARANCE = 0.45  # [m] person centre to the line of sight towards a landmark
YAW_JITTER = np.radians(20.0)  # [rad]
HALLWAY_YAW_JITTER = np.radians(10.0)  # [rad]
LANDMARK_DISTANCE = (1.2, 4.0)  # [m] in front of the landmark
LANDMARK_LATERAL = 2.0  # [m] +- along the landmark's wall
MIN_LOOK_DISTANCE = 2.5  # [m] "other": to the look-at point
LOOK_AHEAD = 3.0  # [m] hallway: free corridor ahead of the camera
CANDIDATES = 96
ROUTE_FREE_AHEAD = 2.5  # [m] route views: free floor in front of the camera (no wall filling the view)


def visual_contexts(layout: Any, points: np.ndarray) -> np.ndarray:
    """Visual context value (str) of each point (P, 2): vectorized :meth:`Layout.visual_context_at`.

    The last region containing a point wins; group and queue regions are skipped.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.full(len(pts), layout.default_context.value, dtype=object)
    for region in layout.regions:
        if region.context in (Context.O_FORMATION, Context.QUEUE):
            continue
        out[region.contains(pts)] = region.context.value
    return out


def _clear(layout: Any, points: np.ndarray, people_xy: np.ndarray) -> np.ndarray:
    """Bool (P,): points at least the clearances away from obstacle faces and people."""
    ok = np.ones(len(points), dtype=bool)
    segments = layout.obstacle_segments()
    if len(segments):
        ok &= point_segment_distance(points, segments).min(axis=1) >= OBSTACLE_CLEARANCE
    if len(people_xy):
        ok &= np.linalg.norm(points[:, None, :] - people_xy[None], axis=-1).min(axis=1) >= PERSON_CLEARANCE
    return ok


def _sight_clear(positions: np.ndarray, targets: np.ndarray, people_xy: np.ndarray) -> np.ndarray:
    """Bool (P,): no person within :data:`SIGHT_CLEARANCE` of the segment position -> target."""
    segments = np.stack([positions, targets], axis=1)  # (P, 2, 2)
    d = point_segment_distance(people_xy, segments)  # (people, P)
    return d.min(axis=0) >= SIGHT_CLEARANCE


def _points_in_regions(polygons: list[np.ndarray], rng: np.random.Generator, m: int,
                       across: float = 1.0) -> np.ndarray:
    """(m, 2) points drawn uniformly in the bounding boxes of randomly chosen region polygons [m].

    ``across`` < 1 keeps to the central ``across`` share of each box's shorter side (corridors).
    """
    lo = np.array([p.min(axis=0) for p in polygons])
    hi = np.array([p.max(axis=0) for p in polygons])
    if across < 1.0:
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        short = half == half.min(axis=1, keepdims=True)
        half = np.where(short, across * half, half)
        lo, hi = mid - half, mid + half
    pick = rng.integers(len(polygons), size=m)
    return rng.uniform(lo[pick], hi[pick])


def _landmark_candidates(layout: Any, cls: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Candidate positions (m, 2) in front of the class's landmarks and the points they look at (m, 2)."""
    kind = LANDMARKS[cls]
    boxes = [b for b in layout.boxes if b.kind == kind]
    if not boxes:
        return None
    centers = np.array([b.center[:2] for b in boxes], dtype=np.float64)
    boxes = [b for b, here in zip(boxes, visual_contexts(layout, centers) == cls, strict=True) if here]
    if not boxes:
        return None
    centers = np.array([b.center[:2] for b in boxes], dtype=np.float64)
    yaws = np.array([b.yaw for b in boxes])
    depth = np.array([b.size[1] / 2 for b in boxes])
    pick = rng.integers(len(boxes), size=CANDIDATES)
    # Objects face yaw - pi/2 (their width runs along yaw): the normal points into the room.
    normal = np.stack([np.cos(yaws[pick] - np.pi / 2), np.sin(yaws[pick] - np.pi / 2)], axis=1)
    tangent = np.stack([np.cos(yaws[pick]), np.sin(yaws[pick])], axis=1)
    distance = depth[pick] + rng.uniform(*LANDMARK_DISTANCE, CANDIDATES)
    lateral = rng.uniform(-LANDMARK_LATERAL, LANDMARK_LATERAL, CANDIDATES)
    positions = centers[pick] + normal * distance[:, None] + tangent * lateral[:, None]
    return positions, centers[pick]


def _room_candidates(layout: Any, cls: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Candidate positions (m, 2) in the class's regions and look-at points (m, 2).

    Hallways look along the region's long axis (either way); other rooms at a random point of the
    region at least :data:`MIN_LOOK_DISTANCE` away.
    """
    polygons = [r.polygon for r in layout.regions if r.context.value == cls]
    if not polygons:
        return None
    hallway = cls == Context.HALLWAY.value
    positions = _points_in_regions(polygons, rng, CANDIDATES, across=0.5 if hallway else 1.0)
    if hallway:
        ext = np.array([p.max(axis=0) - p.min(axis=0) for p in polygons])
        along_x = ext[:, 0] >= ext[:, 1]
        # Axis of the region each candidate falls in (the first hallway polygon containing it).
        inside = np.stack([points_in_polygon(positions, p) for p in polygons], axis=1)
        owner = np.argmax(inside, axis=1)
        axis = np.where(along_x[owner][:, None], [[1.0, 0.0]], [[0.0, 1.0]])
        sign = np.where(rng.random(CANDIDATES) < 0.5, -1.0, 1.0)[:, None]
        # Keep views down the corridor: the point LOOK_AHEAD metres ahead must still be in a hallway.
        ahead = positions + LOOK_AHEAD * sign * axis
        down = visual_contexts(layout, ahead) == cls
        return positions[down], (positions + 5.0 * sign * axis)[down]
    targets = _points_in_regions(polygons, rng, CANDIDATES)
    far = np.linalg.norm(targets - positions, axis=1) >= MIN_LOOK_DISTANCE
    return positions[far], targets[far]


def _route_candidates(layout: Any, cls: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Candidate positions (m, 2) anywhere in the class's regions, each looking a random way (look-at (m, 2)).

    Only candidates with :data:`ROUTE_FREE_AHEAD` of free floor ahead (no obstacle face crossed) are kept.
    """
    polygons = [r.polygon for r in layout.regions if r.context.value == cls]
    if not polygons:
        return None
    positions = _points_in_regions(polygons, rng, CANDIDATES)
    heading = rng.uniform(-np.pi, np.pi, CANDIDATES)
    direction = np.stack([np.cos(heading), np.sin(heading)], axis=1)
    ahead = positions + ROUTE_FREE_AHEAD * direction
    segments = np.asarray(layout.obstacle_segments(), dtype=np.float64).reshape(-1, 2, 2)
    free = ~np.any(segments_intersect(positions[:, None], ahead[:, None], segments[None, :, 0], segments[None, :, 1]),
                   axis=1) if len(segments) else np.ones(CANDIDATES, dtype=bool)
    return positions[free], (positions + 5.0 * direction)[free]


def sample_poses(layout: Any, cls: str, people_xy: np.ndarray, rng: np.random.Generator, n: int,
                 view: str = "landmark") -> np.ndarray:
    """Up to ``n`` camera poses (k, 3) = (x [m], y [m], yaw [rad]) of class ``cls`` in ``layout``.

    ``view="landmark"``: candidates from :func:`_landmark_candidates` (galleries, vending areas) or
    :func:`_room_candidates` (hallways, other rooms); ``view="route"``: from :func:`_route_candidates`.
    Those whose visual context is ``cls`` and that keep the clearances are kept; yaw = bearing to the
    look-at point + U(-20, 20) deg (U(-10, 10) deg for a hallway's landmark view).
    """
    if view not in VIEWS:
        raise ValueError(f"view must be one of {list(VIEWS)}, got {view!r}")
    if view == "route":
        make = _route_candidates
    else:
        make = _landmark_candidates if cls in LANDMARKS else _room_candidates
    found = make(layout, cls, rng)
    if found is None:
        return np.zeros((0, 3))
    positions, targets = found
    ok = (visual_contexts(layout, positions) == cls) & _clear(layout, positions, people_xy)
    if cls in LANDMARKS and view == "landmark" and len(people_xy):
        ok &= _sight_clear(positions, targets, people_xy)
    positions, targets = positions[ok][:n], targets[ok][:n]
    d = targets - positions
    jitter = HALLWAY_YAW_JITTER if view == "landmark" and cls == Context.HALLWAY.value else YAW_JITTER
    yaw = np.arctan2(d[:, 1], d[:, 0]) + rng.uniform(-jitter, jitter, len(positions))
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
    return np.concatenate([positions, yaw[:, None]], axis=1)
