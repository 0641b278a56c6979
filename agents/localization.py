"""Object positions from camera detections and the laser (the paper's YOLO + laser fusion).

:func:`localize_objects` turns each artwork / vending-machine detection into a robot-frame point:
the box's centre column gives a bearing (pinhole camera looking along the robot's x axis), and the
laser gives the range at that bearing. :class:`ObjectTracker` keeps those estimates in an odometry
frame (integrating the ``velocity`` observation), merges repeated sightings and forgets objects not
seen for a while.

Frames: robot frame x forward, y left; bearings in radians, positive counter-clockwise; metres.
Works from observations only (no simulator imports).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from usan_gym.agent import SensorSpec
from usan_gym.agents.usan_config import ObjectTracking
from usan_gym.geometry import column_to_bearing as geometry_column_to_bearing
from usan_gym.geometry import frame_to_world, integrate_unicycle, scan_angles, world_to_frame
from usan_gym.types import DETECTION_CLASSES

#: Object classes localized by default (persons come from the laser people tracker instead).
OBJECT_CLASSES: tuple[str, ...] = ("artwork", "vending_machine")

#: The camera sits this far ahead of the laser / robot centre along x [m].
CAMERA_X: float = 0.1
#: Principal point (normalized column) of the simulator's camera: measured against projected ground truth,
#: its detection boxes sit half a pixel right of an ideal pinhole's (0.5 / 64 at the default 64 px width;
#: 614 artwork boxes, both edges +0.0074..+0.0096). Pass 0.5 for an ideal camera, 0.5 + 0.5 / W for width W.
PRINCIPAL_U: float = 0.5 + 0.5 / 64
#: Beams read either side of the bearing's beam (window = 2 * BEAM_WINDOW + 1 beams).
BEAM_WINDOW: int = 2
#: Laser returns this close to a tracked person are the person, not an object [m].
PERSON_RADIUS: float = 0.4
#: Largest change the ray / segment intersection may make to the median-range estimate [m].
REFINE_LIMIT: float = 1.0
#: Ranges within this of range_max count as "no return" [m].
MAX_RANGE_MARGIN: float = 1e-3

#: One localized object: class name, robot-frame point (2,) [m], detection score.
LocalizedObject = tuple[str, np.ndarray, float]


def column_to_bearing(u: np.ndarray, hfov_rad: float, principal_u: float = 0.5) -> np.ndarray:
    """Pinhole bearing of normalized columns: :func:`usan_gym.geometry.column_to_bearing`."""
    return geometry_column_to_bearing(u, hfov_rad, principal_u)


def laser_range_at(scan: np.ndarray, bearings: np.ndarray, scan_fov_rad: float, range_max: float,
                   window: int | np.ndarray = BEAM_WINDOW) -> np.ndarray:
    """Robust laser range at given bearings: the median of the beams around each one.

    Beam ``k = round((bearing + fov/2) / step)`` with ``step = fov / (n - 1)``, then beams
    ``k - window .. k + window`` inside the scan; readings at ``range_max`` (no return) or NaN (masked
    by the caller) are ignored.

    Args:
        scan: (n,) ranges [m].
        bearings: (D,) bearings [rad].
        scan_fov_rad: Scan field of view [rad].
        range_max: The scanner's maximum range [m].
        window: Beams either side, >= 0: one for all bearings or one per bearing (D,).

    Returns:
        (D,) ranges [m]; NaN where the bearing is outside the scan or no beam in the window returned.
    """
    ranges = np.asarray(scan, dtype=np.float64).reshape(-1)
    b = np.asarray(bearings, dtype=np.float64).reshape(-1)
    n = len(ranges)
    if n < 2 or len(b) == 0:
        return np.full(len(b), np.nan)
    half = np.broadcast_to(np.maximum(np.asarray(window, dtype=np.int64), 0), b.shape)
    step = scan_fov_rad / (n - 1)
    centre = np.rint((b + 0.5 * scan_fov_rad) / step).astype(np.int64)
    offsets = np.arange(-int(half.max()), int(half.max()) + 1)
    idx = centre[:, None] + offsets[None, :]
    inside = (idx >= 0) & (idx < n) & (np.abs(offsets)[None, :] <= half[:, None])
    values = ranges[np.clip(idx, 0, n - 1)]
    with np.errstate(invalid="ignore"):
        good = inside & np.isfinite(values) & (values < range_max - MAX_RANGE_MARGIN) & (values > 0.0)
    values = np.where(good, values, np.nan)
    in_fov = np.abs(b) <= 0.5 * scan_fov_rad + 0.5 * step
    out = np.full(len(b), np.nan)
    rows = in_fov & good.any(axis=1)
    if rows.any():
        out[rows] = np.nanmedian(values[rows], axis=1)
    return out


def mask_people_beams(scan: np.ndarray, people: np.ndarray, scan_fov_rad: float,
                      person_radius: float = PERSON_RADIUS) -> np.ndarray:
    """The scan with beams that end on a tracked person set to NaN.

    A beam's end point ``r (cos a, sin a)`` within ``person_radius`` of a tracked person's position
    is the person's legs, not the object behind them (a spectator stands in front of the artwork the
    camera sees above their head).

    Args:
        scan: (n,) ranges [m].
        people: (K, 2) tracked people positions, robot frame [m] (K may be 0).
        scan_fov_rad: Laser field of view [rad].
        person_radius: Radius around a person whose returns are dropped [m].

    Returns:
        (n,) float64 ranges with NaN on masked beams.
    """
    ranges = np.asarray(scan, dtype=np.float64).reshape(-1).copy()
    pts = np.asarray(people, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0 or len(ranges) < 2:
        return ranges
    a = scan_angles(len(ranges), scan_fov_rad)
    ends = ranges[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1)
    near = np.linalg.norm(ends[:, None, :] - pts[None, :, :], axis=-1).min(axis=1) <= person_radius
    ranges[near] = np.nan
    return ranges


def _ray_distance_for_range(bearing: np.ndarray, rng: np.ndarray, camera_x: float) -> np.ndarray:
    """Distance rho along the camera ray from (camera_x, 0) at ``bearing`` to the point at range ``rng``.

    Solves ``|c + rho d| = r`` with ``c = (camera_x, 0)``, ``d = (cos b, sin b)``:
    ``rho = -c_x cos b + sqrt(r^2 - c_x^2 sin^2 b)`` (NaN-free for r >= |c_x|).
    """
    cos_b, sin_b = np.cos(bearing), np.sin(bearing)
    disc = np.maximum(rng**2 - (camera_x * sin_b) ** 2, 0.0)
    return -camera_x * cos_b + np.sqrt(disc)


def _validate_detections(detections: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    det = np.asarray(detections, dtype=np.float64)
    if det.ndim != 2 or det.shape[1] != 6:
        raise ValueError(f"detections must have shape (D, 6), got {det.shape}")
    m = np.asarray(mask).reshape(-1)
    if len(m) != len(det):
        raise ValueError(f"detections_mask has {len(m)} rows, detections {len(det)}")
    valid = m.astype(bool)
    if not np.all(np.isfinite(det[valid])):
        raise ValueError("detections contain NaN or inf in valid rows")
    return det, valid


def _object_range(scan: np.ndarray, phi: np.ndarray, span_half: np.ndarray, scan_fov_rad: float, range_max: float,
                  window: int) -> np.ndarray:
    """Range at bearings ``phi``: +-window beams, or the detection's whole span where those gave none."""
    narrow = laser_range_at(scan, phi, scan_fov_rad, range_max, window)
    wide = laser_range_at(scan, phi, scan_fov_rad, range_max, np.maximum(span_half, window))
    return np.where(np.isfinite(narrow), narrow, wide)


def ray_surface_distance(ranges: np.ndarray, phi: np.ndarray, laser_bearing: np.ndarray, scan_fov_rad: float,
                         range_max: float, window: int, camera_x: float) -> np.ndarray:
    """Distance along camera rays to the surface the laser traces, by ray / scan-segment intersection.

    The laser's hit points ``P_k = r_k (cos a_k, sin a_k)`` sample the surface at 1-beam spacing; reading
    the range of the nearest beam quantizes the bearing (1 deg is 0.26 m along a wall seen at 14 deg).
    Instead the ray ``c + rho d`` (c = (camera_x, 0), d = (cos phi, sin phi)) is intersected with the
    line through each consecutive pair (P_k, P_k+1) of the ``2 window + 1`` segments around its laser
    bearing: ``rho = cross(P_k - c, e) / cross(d, e)`` with ``e = P_k+1 - P_k`` and
    ``cross(u, v) = u_x v_y - u_y v_x``, exact for a flat surface. Segments with a missing end (no
    return, masked), nearly parallel to the ray (sine of the angle under 0.1) or behind the camera are
    skipped; the result is the median over the rest.

    Args:
        ranges: (n,) ranges [m] (NaN = masked).
        phi: (D,) camera ray bearings [rad].
        laser_bearing: (D,) laser bearings where the rays meet the surface (first guess) [rad].
        scan_fov_rad: Laser field of view [rad].
        range_max: Laser maximum range [m].
        window: Segments either side.
        camera_x: Camera position ahead of the laser along x [m].

    Returns:
        (D,) rho [m]; NaN where no segment qualifies.
    """
    n = len(ranges)
    step = scan_fov_rad / (n - 1)
    angles = scan_angles(n, scan_fov_rad)
    with np.errstate(invalid="ignore"):
        good = np.isfinite(ranges) & (ranges < range_max - MAX_RANGE_MARGIN) & (ranges > 0.0)
    hits = np.where(good[:, None], ranges[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1), np.nan)
    k0 = np.floor((np.asarray(laser_bearing) + 0.5 * scan_fov_rad) / step).astype(np.int64)
    k = k0[:, None] + np.arange(-window, window + 1)[None, :]
    inside = (k >= 0) & (k + 1 < n)
    a, b = hits[np.clip(k, 0, n - 1)], hits[np.clip(k + 1, 0, n - 1)]
    e = b - a
    d = np.stack([np.cos(phi), np.sin(phi)], axis=1)[:, None, :]
    rel = a - np.array([camera_x, 0.0])
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = (rel[..., 0] * e[..., 1] - rel[..., 1] * e[..., 0]) / denom
        ok = inside & np.isfinite(rho) & (np.abs(denom) >= 0.1 * np.linalg.norm(e, axis=-1)) & (rho > 0.0)
    rho = np.where(ok, rho, np.nan)
    out = np.full(len(phi), np.nan)
    rows = ok.any(axis=1)
    if rows.any():
        out[rows] = np.nanmedian(rho[rows], axis=1)
    return out


def _ray_points(ranges: np.ndarray, phi: np.ndarray, span_half: np.ndarray, scan_fov_rad: float, range_max: float,
                window: int, camera_x: float) -> np.ndarray:
    """Points (D, 2) where camera rays at bearings ``phi`` meet the laser's surface; NaN rows without a return.

    First guess: the median range at ``phi`` (:func:`_object_range`), placed on the camera ray at that
    distance from the laser (:func:`_ray_distance_for_range`). Then the ray is intersected with the scan
    segments around the guess's laser bearing (:func:`ray_surface_distance`); where that fails, or lands
    more than ``REFINE_LIMIT`` from the guess, the range at the guess's laser bearing is used instead.
    """
    first = _object_range(ranges, phi, span_half, scan_fov_rad, range_max, window)
    rho0 = _ray_distance_for_range(phi, np.nan_to_num(first, nan=range_max), camera_x)
    guess_bearing = np.arctan2(rho0 * np.sin(phi), camera_x + rho0 * np.cos(phi))
    second = _object_range(ranges, guess_bearing, span_half, scan_fov_rad, range_max, window)
    rng = np.where(np.isfinite(second), second, first)
    rho = _ray_distance_for_range(phi, rng, camera_x)
    refined = ray_surface_distance(ranges, phi, guess_bearing, scan_fov_rad, range_max, window, camera_x)
    use = np.isfinite(refined) & np.isfinite(rho) & (np.abs(refined - rho) <= REFINE_LIMIT)
    rho = np.where(use, refined, rho)
    return np.stack([camera_x + rho * np.cos(phi), rho * np.sin(phi)], axis=1)


def localize_objects(detections: np.ndarray, mask: np.ndarray, scan: np.ndarray, sensors: SensorSpec | None = None,
                     classes: Sequence[str] = OBJECT_CLASSES, camera_x: float = CAMERA_X,
                     window: int = BEAM_WINDOW, people: np.ndarray | None = None,
                     principal_u: float = PRINCIPAL_U) -> list[LocalizedObject]:
    """Robot-frame points of detected objects: camera bearing + laser range.

    For each valid detection of a wanted class: ``u = (u_min + u_max) / 2``, the camera bearing
    ``phi = atan((c_u - u) / f)`` (:func:`column_to_bearing`). The laser sits ``camera_x`` behind the
    camera; the point is where the camera ray meets the surface the laser traces (:func:`_ray_points`:
    a median-range first guess, refined by intersecting the ray with the scan segments around it).
    Each range reading is the median of ``2 window + 1`` beams ignoring max-range returns
    (:func:`laser_range_at`); beams ending on a tracked person are ignored (:func:`mask_people_beams`),
    and where no beam of the window is left the median runs over the detection's whole column span.
    Detections without any laser return are dropped. The point is where the laser meets the object:
    its visible face (a vending machine's centre lies half its depth, 0.4 m, behind it).

    Args:
        detections: (D, 6) rows [class, u_min, u_max, v_min, v_max, score] (normalized image coords).
        mask: (D,) 1 = valid row.
        scan: (n,) laser ranges [m], counter-clockwise from -scan_fov/2.
        sensors: Camera field of view, laser field of view and range (default: the robot's defaults).
        classes: Class names to localize (from ``usan_gym.types.DETECTION_CLASSES``).
        camera_x: Camera position ahead of the laser along x [m].
        window: Beams either side of the bearing.
        people: Optional (K, 2) tracked people positions, robot frame [m] (valid rows only).
        principal_u: Camera principal point, normalized column (see :data:`PRINCIPAL_U`).

    Returns:
        ``[(class_name, point (2,), score), ...]`` in detection order.

    Raises:
        ValueError: Wrong shapes, NaN in valid rows, unknown class names.
    """
    unknown = [c for c in classes if c not in DETECTION_CLASSES]
    if unknown:
        raise ValueError(f"unknown detection class(es) {unknown}; known: {list(DETECTION_CLASSES)}")
    det, valid = _validate_detections(detections, mask)
    sensors = sensors or SensorSpec()
    hfov_rad, scan_fov_rad, range_max = sensors.camera_hfov, sensors.scan_fov, sensors.scan_range
    ranges = np.asarray(scan, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(ranges)):
        raise ValueError("scan contains NaN or inf")
    if people is not None:
        ranges = mask_people_beams(ranges, people, scan_fov_rad)
    wanted = np.array([DETECTION_CLASSES.index(c) for c in classes], dtype=np.int64)
    cls = np.rint(det[:, 0]).astype(np.int64)
    keep = np.flatnonzero(valid & np.isin(cls, wanted))
    if len(keep) == 0:
        return []
    step = scan_fov_rad / max(len(ranges) - 1, 1)
    phi = column_to_bearing(0.5 * (det[keep, 1] + det[keep, 2]), hfov_rad, principal_u)
    span = column_to_bearing(det[keep, 1], hfov_rad) - column_to_bearing(det[keep, 2], hfov_rad)
    span_half = np.ceil(0.5 * np.abs(span) / step).astype(np.int64)
    points = _ray_points(ranges, phi, span_half, scan_fov_rad, range_max, window, camera_x)
    ok = np.isfinite(points).all(axis=1)
    return [(DETECTION_CLASSES[int(cls[i])], points[j].copy(), float(det[i, 5]))
            for j, i in enumerate(keep) if ok[j]]


def integrate_odometry(pose: np.ndarray, v: float, omega: float, dt: float) -> np.ndarray:
    """One odometry step: :func:`usan_gym.geometry.integrate_unicycle`."""
    return integrate_unicycle(pose, v, omega, dt)


@dataclass
class TrackedObject:
    """One object estimate, in the robot frame when returned by :meth:`ObjectTracker.objects_in_robot_frame`.

    Attributes:
        class_name: "artwork" or "vending_machine".
        point: (2,) position [m].
        score: Mean detection score of the sightings.
        sightings: How many detections were merged into it.
        unseen: Updates since it was last seen.
    """

    class_name: str
    point: np.ndarray
    score: float
    sightings: int
    unseen: int


class ObjectTracker:
    """Object estimates kept in an odometry frame across steps.

    Every :meth:`update`: the odometry pose advances by the observed velocity over ``dt``
    (:func:`integrate_odometry`; the env's ``velocity`` observation is the motion of the step that just
    ended), the new robot-frame points are moved into the odometry frame, and each is associated with an
    existing estimate of the same class within ``association_distance`` (optimal assignment on the
    distances, ``scipy.optimize.linear_sum_assignment``). A match updates the running mean
    ``x <- x + (p - x) / min(n + 1, max_sightings)`` (an average of the last ~``max_sightings`` sightings,
    so odometry drift cannot freeze it); an unmatched point starts a new, tentative estimate; an estimate
    unseen for more than ``forget_steps`` updates is dropped, a tentative one (fewer than
    ``confirm_sightings`` sightings) after ``tentative_forget_steps``. Only confirmed estimates are
    reported (:meth:`objects_in_robot_frame`): the detector's false boxes, independent per frame and
    scattered over the room, would otherwise each become an object for ``forget_steps`` updates, and a
    person standing near one an activity zone to go round.

    Args:
        sensors: The camera and laser geometry and the control period ``dt`` (default: the robot's defaults).
        config: Association gate, forget steps, averaging cap and confirmation (``usan.yaml`` ``object_tracker``).
    """

    def __init__(self, sensors: SensorSpec | None = None, config: ObjectTracking | None = None) -> None:
        """See the class docstring."""
        sensors = sensors or SensorSpec()
        config = config or ObjectTracking()
        self.association_distance = float(config.association_distance)
        self.forget_steps = int(config.forget_steps)
        self.max_sightings = int(config.max_sightings)
        self.confirm_sightings = int(config.confirm_sightings)
        # A tentative estimate never outlives a confirmed one.
        self.tentative_forget_steps = min(int(config.tentative_forget_steps), self.forget_steps)
        self.sensors = sensors
        self.dt = float(sensors.dt)
        self.reset()

    def reset(self) -> None:
        """Forget every estimate and restart odometry at (0, 0, 0)."""
        self.pose = np.zeros(3)
        self._cls = np.zeros(0, dtype=np.int64)
        self._xy = np.zeros((0, 2))
        self._score = np.zeros(0)
        self._count = np.zeros(0, dtype=np.int64)
        self._unseen = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        """Every estimate, tentative ones included."""
        return len(self._cls)

    def update(self, velocity: np.ndarray, objects: Sequence[LocalizedObject]) -> None:
        """Advance odometry by ``velocity`` = (v [m/s], omega [rad/s]) and merge this step's objects.

        Raises:
            ValueError: Non-finite velocity or points, unknown class names.
        """
        vel = np.asarray(velocity, dtype=np.float64).reshape(-1)
        if vel.shape != (2,) or not np.all(np.isfinite(vel)):
            raise ValueError(f"velocity must be 2 finite numbers (v, omega), got {velocity!r}")
        self.pose = integrate_odometry(self.pose, vel[0], vel[1], self.dt)
        cls, xy, score = self._as_arrays(objects)
        matched_tracks, matched_new = self._associate(cls, xy)
        seen = np.zeros(len(self._cls), dtype=bool)
        if len(matched_tracks):
            n = np.minimum(self._count[matched_tracks] + 1, self.max_sightings)
            self._xy[matched_tracks] += (xy[matched_new] - self._xy[matched_tracks]) / n[:, None]
            self._score[matched_tracks] += (score[matched_new] - self._score[matched_tracks]) / n
            self._count[matched_tracks] += 1
            seen[matched_tracks] = True
        self._unseen = np.where(seen, 0, self._unseen + 1)
        fresh = np.setdiff1d(np.arange(len(cls)), matched_new)
        self._cls = np.concatenate([self._cls, cls[fresh]])
        self._xy = np.concatenate([self._xy, xy[fresh]])
        self._score = np.concatenate([self._score, score[fresh]])
        self._count = np.concatenate([self._count, np.ones(len(fresh), dtype=np.int64)])
        self._unseen = np.concatenate([self._unseen, np.zeros(len(fresh), dtype=np.int64)])
        confirmed = self._count >= self.confirm_sightings
        alive = self._unseen <= np.where(confirmed, self.forget_steps, self.tentative_forget_steps)
        self._cls, self._xy, self._score = self._cls[alive], self._xy[alive], self._score[alive]
        self._count, self._unseen = self._count[alive], self._unseen[alive]

    def update_from_observation(self, observation: Mapping[str, np.ndarray]) -> list[TrackedObject]:
        """:func:`localize_objects` on an env observation, :meth:`update`, then the robot-frame estimates.

        Uses the keys ``detections``, ``detections_mask``, ``scan``, ``velocity`` and, when present,
        ``people`` / ``people_mask`` (their returns are masked out of the scan).
        """
        people = None
        if "people" in observation and "people_mask" in observation:
            people = np.asarray(observation["people"])[np.asarray(observation["people_mask"]).astype(bool), :2]
        objects = localize_objects(observation["detections"], observation["detections_mask"], observation["scan"],
                                   self.sensors, people=people)
        self.update(observation["velocity"], objects)
        return self.objects_in_robot_frame()

    def objects_in_robot_frame(self) -> list[TrackedObject]:
        """The confirmed estimates (``confirm_sightings`` sightings or more) in the current robot frame (odometry)."""
        keep = np.flatnonzero(self._count >= self.confirm_sightings)
        local = world_to_frame(self._xy[keep], self.pose) if len(keep) else np.zeros((0, 2))
        return [TrackedObject(DETECTION_CLASSES[int(self._cls[k])], local[i].copy(), float(self._score[k]),
                              int(self._count[k]), int(self._unseen[k])) for i, k in enumerate(keep)]

    # ------------------------------------------------------------------------------- helpers
    def _as_arrays(self, objects: Sequence[LocalizedObject]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Class indices (D,), odometry-frame points (D, 2) and scores (D,) of this step's objects."""
        if len(objects) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros(0)
        names = [o[0] for o in objects]
        unknown = sorted(set(names) - set(DETECTION_CLASSES))
        if unknown:
            raise ValueError(f"unknown object class(es) {unknown}")
        cls = np.array([DETECTION_CLASSES.index(n) for n in names], dtype=np.int64)
        local = np.array([np.asarray(o[1], dtype=np.float64).reshape(2) for o in objects])
        score = np.array([float(o[2]) for o in objects])
        if not (np.all(np.isfinite(local)) and np.all(np.isfinite(score))):
            raise ValueError("object points and scores must be finite")
        return cls, frame_to_world(local, self.pose), score

    def _associate(self, cls: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Matched (track indices, new indices): optimal assignment within the gate, same class only."""
        empty = np.zeros(0, dtype=np.int64)
        if len(cls) == 0 or len(self._cls) == 0:
            return empty, empty
        # lazy: scipy's submodules cost ~0.2 s to import; loaded on first use
        from scipy.optimize import linear_sum_assignment

        dist = np.linalg.norm(self._xy[:, None, :] - xy[None, :, :], axis=-1)
        allowed = (self._cls[:, None] == cls[None, :]) & (dist <= self.association_distance)
        cost = np.where(allowed, dist, 1e6)
        rows, cols = linear_sum_assignment(cost)
        ok = allowed[rows, cols]
        return rows[ok].astype(np.int64), cols[ok].astype(np.int64)
