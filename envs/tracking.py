"""Ground-truth sensor models: a laser people tracker and camera detections from a segmentation buffer.

Both work on numpy ground truth only (the simulator fills the inputs):

* :class:`PeopleTracker` stands in for a laser leg tracker and produces the ``people`` /
  ``people_mask`` observation (docs/architecture.md, "Environments"): range, field of view, wall
  occlusion, Gaussian noise, random misses and track ids that survive short gaps.
* :func:`detections_from_segmentation` stands in for the paper's YOLO-v3 and produces the
  ``detections`` / ``detections_mask`` observation from a PyBullet segmentation buffer.
* the pinhole bearing of a detection's column is :func:`usan_gym.geometry.column_to_bearing`.

Frames: the robot frame has x forward and y to the left; angles are in radians, positive
counter-clockwise (to the left).
"""

from __future__ import annotations

import numpy as np

from usan_gym.geometry import rotate_vectors, world_to_frame
from usan_gym.scenario import DetectionConfig, TrackerConfig

#: A track survives this many consecutive observe calls without a detection [steps].
MAX_TRACK_GAP: int = 10

#: Image-area fraction at which the noise-free detection score is 0.5 (see :func:`detection_scores`).
SCORE_HALF_AREA: float = 0.005

#: Standard deviation of the Gaussian noise added to detection scores.
SCORE_NOISE_STD: float = 0.05

#: Smallest score a detection can have after noise (scores lie in [SCORE_FLOOR, 1]).
SCORE_FLOOR: float = 1e-3

# ------------------------------------------------------------------------------------ people tracker


def _as_segments(wall_segments: np.ndarray) -> np.ndarray:
    """Wall segments as an (S, 2, 2) float array (accepts (S, 2, 2), (S, 4) or empty input)."""
    return np.asarray(wall_segments, dtype=np.float64).reshape(-1, 2, 2)


def line_of_sight(origin: np.ndarray, targets: np.ndarray, wall_segments: np.ndarray) -> np.ndarray:
    """Which targets are not hidden behind a wall as seen from ``origin``.

    A target is hidden when the segment origin -> target crosses (or touches) any wall segment: the
    orientation test of :func:`usan_gym.geometry.segments_intersect`, written with everything relative
    to the origin so that the (P, S) cross products are three matrix products: with sight vectors d,
    wall ends q0, q1 and e = q1 - q0, ``d x q0``, ``d x q1``, ``q0 x e`` and ``e x d + q0 x e``.

    Args:
        origin: (2,) viewpoint [m].
        targets: (P, 2) target points [m].
        wall_segments: (S, 2, 2) wall segments [m] (S may be 0).

    Returns:
        bool (P,): True where the line of sight is clear.

    """
    pts = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    seg = _as_segments(wall_segments)
    if len(pts) == 0 or len(seg) == 0:
        return np.ones(len(pts), dtype=bool)
    o = np.asarray(origin, dtype=np.float64)[:2]
    q0, q1 = seg[:, 0] - o, seg[:, 1] - o
    e = q1 - q0
    d = pts - o
    # a x b = a_x b_y - a_y b_x = a @ (b_y, -b_x): one product per wall point set.
    d3 = d @ np.stack([q0[:, 1], -q0[:, 0]])  # (P, S) d x q0: side of the sight line q0 is on
    d4 = d @ np.stack([q1[:, 1], -q1[:, 0]])  # (P, S) d x q1
    d1 = q0[:, 0] * e[:, 1] - q0[:, 1] * e[:, 0]  # (S,) side of the wall line the origin is on
    d2 = d @ np.stack([-e[:, 1], e[:, 0]]) + d1  # (P, S) side of the wall line the target is on
    crosses = ((d1 * d2) <= 0) & ((d3 * d4) <= 0) & ~((d1 == 0) & (d2 == 0) & (d3 == 0) & (d4 == 0))
    return ~np.any(crosses, axis=1)


def visible_people(
    robot_pose: np.ndarray,
    positions: np.ndarray,
    active: np.ndarray,
    wall_segments: np.ndarray,
    range_max: float,
    fov: float,
) -> np.ndarray:
    """Ground-truth visibility of people centres to a planar sensor on the robot.

    Visible means: active, ``||p - r|| <= range_max``, ``|atan2(y_r, x_r)| <= fov / 2`` with
    (x_r, y_r) the person in the robot frame, and a clear line of sight (:func:`line_of_sight`).

    Args:
        robot_pose: (3,) x [m], y [m], yaw [rad].
        positions: (P, 2) people centres, world frame [m].
        active: (P,) bool, False for people who have left the scene.
        wall_segments: (S, 2, 2) occluding segments [m].
        range_max: Detection range [m].
        fov: Field of view [rad], centred on the heading.

    Returns:
        bool (P,).

    """
    pose = np.asarray(robot_pose, dtype=np.float64)
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    return _visible(pose, pos, world_to_frame(pos, pose), active, wall_segments, range_max, fov)


def _visible(pose: np.ndarray, positions: np.ndarray, rel: np.ndarray, active: np.ndarray,
             wall_segments: np.ndarray, range_max: float, fov: float) -> np.ndarray:
    """:func:`visible_people` given the robot-frame positions ``rel`` (P, 2); sight lines only where needed."""
    dist = np.hypot(rel[:, 0], rel[:, 1])
    bearing = np.arctan2(rel[:, 1], rel[:, 0])
    visible = np.asarray(active, dtype=bool) & (dist <= range_max) & (np.abs(bearing) <= 0.5 * fov)
    candidates = np.flatnonzero(visible)
    if len(candidates):
        visible[candidates] = line_of_sight(pose[:2], positions[candidates], wall_segments)
    return visible


class PeopleTracker:
    """A laser leg-tracker stand-in producing the ``people`` observation.

    Each :meth:`observe` call: people are visible per :func:`visible_people`; each visible person
    is missed independently with probability ``miss_prob``; detected positions (robot frame) get
    N(0, position_noise_std^2) noise per axis and velocities N(0, velocity_noise_std^2), where the
    velocity is the world velocity rotated into the robot frame, ``R(-yaw) v``.

    Track ids (ground-truth association): a detected person without a track gets the next id
    (1, 2, ...; never reused, new ids handed out in person-index order). A track survives up to
    :data:`MAX_TRACK_GAP` consecutive calls without a detection; one more miss drops it, and the
    person gets a fresh id when detected again.

    Output rows ``[x, y, vx, vy, track_id]`` (float32), sorted by the reported distance
    ``sqrt(x^2 + y^2)``, nearest first, at most ``max_people``; unused rows are zeros and the
    int8 mask marks valid rows.
    """

    def __init__(self, config: TrackerConfig, laser_fov_deg: float | None = None) -> None:
        """Create the tracker.

        Args:
            config: Tracker settings (range [m], fov [deg], noise, misses, K).
            laser_fov_deg: Field of view of the laser the tracker runs on [deg]; when given the
                effective field of view is ``min(config.fov, laser_fov_deg)``.

        """
        fov_deg = config.fov if laser_fov_deg is None else min(config.fov, laser_fov_deg)
        self.config = config
        self.fov: float = float(np.deg2rad(fov_deg))
        self._rng: np.random.Generator = np.random.default_rng(0)
        self._ids = np.zeros(0, dtype=np.int64)
        self._gaps = np.zeros(0, dtype=np.int64)
        self._next_id = 1

    def reset(self, rng: np.random.Generator) -> None:
        """Forget all tracks (ids restart at 1) and take ``rng`` as the source of noise and misses."""
        self._rng = rng
        self._ids = np.zeros(0, dtype=np.int64)
        self._gaps = np.zeros(0, dtype=np.int64)
        self._next_id = 1

    def _resize(self, count: int) -> None:
        """Match the per-person track arrays to ``count`` people (new people start untracked)."""
        if len(self._ids) == count:
            return
        ids = np.zeros(count, dtype=np.int64)
        gaps = np.zeros(count, dtype=np.int64)
        keep = min(count, len(self._ids))
        ids[:keep], gaps[:keep] = self._ids[:keep], self._gaps[:keep]
        self._ids, self._gaps = ids, gaps

    def _update_tracks(self, detected: np.ndarray) -> None:
        """Advance the track bookkeeping by one call given who was detected (bool (P,))."""
        self._gaps = np.where(detected, 0, self._gaps + 1)
        self._ids[self._gaps > MAX_TRACK_GAP] = 0
        new = detected & (self._ids == 0)
        count = int(np.count_nonzero(new))
        self._ids[new] = self._next_id + np.arange(count)
        self._next_id += count

    def observe(
        self,
        robot_pose: np.ndarray,
        positions: np.ndarray,
        velocities: np.ndarray,
        active: np.ndarray,
        wall_segments: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One tracker output.

        Args:
            robot_pose: (3,) x [m], y [m], yaw [rad].
            positions: (P, 2) people centres, world frame [m].
            velocities: (P, 2) people velocities, world frame [m/s].
            active: (P,) bool.
            wall_segments: (S, 2, 2) occluding wall segments [m].

        Returns:
            people: (K, 5) float32 rows [x, y, vx, vy, track_id] in the robot frame.
            mask: (K,) int8, 1 = row valid.

        """
        cfg = self.config
        pose = np.asarray(robot_pose, dtype=np.float64)
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        vel = np.asarray(velocities, dtype=np.float64).reshape(-1, 2)
        count = len(pos)
        self._resize(count)

        rel = world_to_frame(pos, pose)
        visible = _visible(pose, pos, rel, active, wall_segments, cfg.range_max, self.fov)
        detected = visible & (self._rng.random(count) >= cfg.miss_prob)
        rel = rel + self._rng.normal(0.0, cfg.position_noise_std, (count, 2))
        rel_vel = rotate_vectors(vel, -pose[2]) + self._rng.normal(0.0, cfg.velocity_noise_std, (count, 2))
        self._update_tracks(detected)
        return self._rows(detected, rel, rel_vel)

    def _rows(
        self, detected: np.ndarray, rel: np.ndarray, rel_vel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pack detected people into the fixed-size (K, 5) array and (K,) mask, nearest first."""
        k = self.config.max_people
        idx = np.flatnonzero(detected)
        idx = idx[np.argsort(np.hypot(rel[idx, 0], rel[idx, 1]), kind="stable")][:k]
        people = np.zeros((k, 5), dtype=np.float32)
        mask = np.zeros(k, dtype=np.int8)
        n = len(idx)
        people[:n, 0:2] = rel[idx]
        people[:n, 2:4] = rel_vel[idx]
        people[:n, 4] = self._ids[idx]
        mask[:n] = 1
        return people, mask


# -------------------------------------------------------------------------------- camera detections


def detection_scores(pixels: np.ndarray, image_pixels: int) -> np.ndarray:
    """Noise-free detection confidence from the visible area.

    ``a = pixels / image_pixels`` (visible fraction of the image) and
    ``score = a / (a + SCORE_HALF_AREA)``: strictly increasing in the pixel count, in (0, 1),
    0.5 at :data:`SCORE_HALF_AREA`.

    Args:
        pixels: (B,) visible pixel counts [px], > 0.
        image_pixels: H * W [px].

    Returns:
        (B,) float64 scores.

    """
    area = np.asarray(pixels, dtype=np.float64) / float(image_pixels)
    return area / (area + SCORE_HALF_AREA)


def _body_boxes(
    segmentation: np.ndarray, body_class: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per detectable body in the buffer: class, pixel count and inclusive pixel bounds.

    Returns:
        classes (B,), counts (B,), bounds (B, 4) as [col_min, col_max, row_min, row_max], body ids (B,);
        bodies ordered by id.

    """
    seg = np.asarray(segmentation)
    classes = np.asarray(body_class, dtype=np.int64).reshape(-1)
    rows, cols = np.indices(seg.shape).reshape(2, -1)
    ids = seg.reshape(-1).astype(np.int64)
    in_table = (ids >= 0) & (ids < len(classes))
    rows, cols, ids = rows[in_table], cols[in_table], ids[in_table]
    keep = classes[ids] >= 0
    rows, cols, ids = rows[keep], cols[keep], ids[keep]
    bodies, inverse, counts = np.unique(ids, return_inverse=True, return_counts=True)
    n = len(bodies)
    lo = np.full((n, 2), np.iinfo(np.int64).max, dtype=np.int64)
    hi = np.full((n, 2), -1, dtype=np.int64)
    pix = np.stack([cols, rows], axis=1)
    np.minimum.at(lo, inverse, pix)
    np.maximum.at(hi, inverse, pix)
    bounds = np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]], axis=1)
    return classes[bodies], counts, bounds, bodies


def detections_from_segmentation(
    segmentation: np.ndarray,
    body_class: np.ndarray,
    config: DetectionConfig,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Object detections (a YOLO stand-in) from a PyBullet segmentation buffer.

    One detection per visible detectable body with at least ``min_pixels`` pixels (bodies of the
    same class stay separate). Boxes in normalized image coordinates: ``u_min = c_min / W``,
    ``u_max = (c_max + 1) / W``, ``v_min = r_min / H``, ``v_max = (r_max + 1) / H`` (c = column,
    r = row, inclusive pixel bounds); each edge gets N(0, box_noise_std^2) noise, is clipped to
    [0, 1], and each pair is re-ordered so that min <= max. Score: :func:`detection_scores` plus
    N(0, SCORE_NOISE_STD^2), clipped to [SCORE_FLOOR, 1]. Each body is missed independently with
    probability ``miss_prob``. Rows are sorted by pixel count, largest first (ties: lower body id
    first), at most ``max_detections``.

    Args:
        segmentation: (H, W) int body unique ids, -1 = background (pybullet ``getCameraImage``
            without the link-index flag).
        body_class: (N,) class index per body id (0 artwork, 1 vending_machine, 2 person, -1 = not
            detectable); ids outside [0, N) are not detectable.
        config: Detection settings.
        rng: Source of noise and misses.

    Returns:
        detections: (D, 6) float32 rows [class, u_min, u_max, v_min, v_max, score], zeros if unused.
        mask: (D,) int8, 1 = row valid.

    """
    seg = np.asarray(segmentation)
    if seg.ndim != 2:
        raise ValueError(f"segmentation must be (H, W), got shape {seg.shape}")
    height, width = seg.shape
    classes, counts, bounds, _ = _body_boxes(seg, body_class)
    big = counts >= config.min_pixels
    classes, counts, bounds = classes[big], counts[big], bounds[big]
    n = len(counts)

    kept = rng.random(n) >= config.miss_prob
    scale = np.array([width, width, height, height], dtype=np.float64)
    edges = (bounds + np.array([0, 1, 0, 1])) / scale + rng.normal(0.0, config.box_noise_std, (n, 4))
    edges = np.clip(edges, 0.0, 1.0).reshape(n, 2, 2)
    edges = np.sort(edges, axis=2).reshape(n, 4)
    scores = detection_scores(counts, height * width) + rng.normal(0.0, SCORE_NOISE_STD, n)
    scores = np.clip(scores, SCORE_FLOOR, 1.0)

    order = np.argsort(-counts, kind="stable")
    order = order[kept[order]][: config.max_detections]
    d = config.max_detections
    detections = np.zeros((d, 6), dtype=np.float32)
    mask = np.zeros(d, dtype=np.int8)
    m = len(order)
    detections[:m, 0] = classes[order]
    detections[:m, 1:5] = edges[order]
    detections[:m, 5] = scores[order]
    mask[:m] = 1
    return detections, mask
