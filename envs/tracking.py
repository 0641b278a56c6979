"""Sensor models: a laser people tracker and camera detections from a segmentation buffer.

Both work on numpy ground truth only (the simulator fills the inputs), in one of two modes
(``mode`` in :class:`usan_gym.scenario.TrackerConfig` / :class:`usan_gym.scenario.DetectionConfig`):

* ``realistic`` (the default): what a real leg tracker and a YOLO detector give. :class:`PeopleTracker`
  detects people the laser can see (range, field of view, walls and nearer people's bodies hide them),
  with range-dependent noise, misses and false detections on leg-like clutter, and keeps its own tracks
  (:class:`TrackSet`: nearest-neighbour association on the noisy positions, confirmation after
  consecutive hits, coasting and deletion after misses, a constant-velocity Kalman filter per track for
  the velocity), so ids can switch between people who pass close. :func:`detections_from_segmentation`
  scores each body by size and visible fill, drops the occluded and low-scoring ones and adds false
  boxes.
* ``ideal``: the oracle of earlier releases, unchanged output for the same seed (the simulator's
  identities, wall occlusion only, Gaussian noise and random misses; every body with enough pixels).

:class:`PeopleTracker` produces the ``people`` / ``people_mask`` observation (docs/architecture.md,
"Environments"), :func:`detections_from_segmentation` the ``detections`` / ``detections_mask``
observation; the pinhole bearing of a detection's column is :func:`usan_gym.geometry.column_to_bearing`.

Frames: the robot frame has x forward and y to the left; angles are in radians, positive
counter-clockwise (to the left). Realistic tracks live in the world frame, placed with the true robot
pose (a tracker on perfect odometry).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usan_gym.geometry import point_segment_distance, polygon_edges, rotate_vectors, world_to_frame
from usan_gym.scenario import DetectionConfig, TrackerConfig

from .layout import Box

#: A track survives this many consecutive observe calls without a detection [steps].
MAX_TRACK_GAP: int = 10

#: Image-area fraction at which the noise-free detection score is 0.5 (see :func:`detection_scores`).
SCORE_HALF_AREA: float = 0.005

#: Standard deviation of the Gaussian noise added to detection scores.
SCORE_NOISE_STD: float = 0.05

#: Smallest score a detection can have after noise (scores lie in [SCORE_FLOOR, 1]).
SCORE_FLOOR: float = 1e-3

#: Box kinds whose corners can look like a leg to a laser leg detector when they cut the scan plane.
CLUTTER_KINDS: tuple[str, ...] = ("furniture", "vending_machine", "artwork")

#: A clutter corner closer than this to a wall is part of the wall's outline, not leg-like [m]
#: (door panels 0.03 m proud of the wall, the backs of machines 0.02 m from it).
CLUTTER_WALL_MARGIN: float = 0.1

#: Radius of the leg-sized cluster a clutter corner shows the laser, for occlusion by people [m].
CLUTTER_RADIUS: float = 0.05

#: A new track's covariance on position [m^2] and velocity [m^2/s^2] (leg_tracker's 0.5 I).
INITIAL_VARIANCE: float = 0.5

#: A new track's covariance row (P_pp, P_pv, P_vv) and counters (hits, misses, id) in :class:`TrackSet`.
_NEW_COV = np.array([INITIAL_VARIANCE, 0.0, INITIAL_VARIANCE])
_NEW_COUNT = np.array([1, 0, 0], dtype=np.int64)

#: Columns of the gains (K_p, K_v) and of the prior covariance in :meth:`TrackSet.update`'s reduction.
_GAIN_OF_COV = np.array([0, 0, 1])
_PRIOR_OF_COV = np.array([0, 1, 1])

#: Realistic detections: side of a false box as a fraction of the image side, drawn in this range.
FALSE_BOX_SIZE: tuple[float, float] = (0.05, 0.3)

#: Realistic detections: a false box's score is drawn in [score_threshold, score_threshold + this].
FALSE_SCORE_SPAN: float = 0.25

#: Realistic detections: at most this many false boxes in one frame.
MAX_FALSE_BOXES: int = 3

#: Detectable classes (0 artwork, 1 vending_machine, 2 person); false boxes draw one uniformly.
DETECTABLE_CLASSES: int = 3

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


class WallSight:
    """:func:`line_of_sight` for one set of walls, with every origin-free product computed once.

    The realistic tracker tests sight lines from a new origin every scan against the same walls (the
    layout's, fixed for an episode). Expanding :func:`line_of_sight`'s cross products with absolute
    wall ends q0, q1 (e = q1 - q0) and origin o, for sight vectors d = t - o:
    ``d x (q0 - o) = d x q0 - d x o`` (the same for q1), ``(q0 - o) x e = q0 x e - o x e`` and
    ``e x d + (q0 - o) x e``, so the wall-only matrices are built here and a call is three matrix
    products and the sign tests. Same predicate as :func:`line_of_sight` (touching counts as
    crossing; a target collinear with a wall only when the segments overlap).
    """

    def __init__(self, wall_segments: np.ndarray) -> None:
        """Precompute the walls' parts.

        Args:
            wall_segments: (S, 2, 2) wall segments [m] (S may be 0).

        """
        seg = _as_segments(wall_segments)
        q0, q1 = seg[:, 0], seg[:, 1]
        e = q1 - q0
        self.source = wall_segments
        self.count = len(seg)
        self._ends = np.concatenate([np.stack([q0[:, 1], -q0[:, 0]]), np.stack([q1[:, 1], -q1[:, 0]])], axis=1)
        self._normal = np.stack([-e[:, 1], e[:, 0]])  # d @ normal = e x d
        self._q0_cross_e = q0[:, 0] * e[:, 1] - q0[:, 1] * e[:, 0]
        self._e_perp = np.stack([e[:, 1], -e[:, 0]])  # o @ e_perp = o x e

    def clear(self, origin: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Which ``targets`` (P, 2) [m] are not hidden behind a wall from ``origin`` (2,): bool (P,)."""
        if self.count == 0 or len(targets) == 0:
            return np.ones(len(targets), dtype=bool)
        o = origin[:2]
        d = targets - o
        d_cross_o = d[:, 0] * o[1] - d[:, 1] * o[0]
        d34 = d @ self._ends - d_cross_o[:, None]  # (P, 2S): d x (q0 - o), then d x (q1 - o)
        d3, d4 = d34[:, :self.count], d34[:, self.count:]
        d1 = self._q0_cross_e - o @ self._e_perp  # (S,) side of the wall line the origin is on
        d2 = d @ self._normal + d1  # (P, S) side of the wall line the target is on
        crosses = ((d1 * d2) <= 0) & ((d3 * d4) <= 0)
        if np.any(d1 == 0):  # the origin on a wall's line: exclude collinear, non-overlapping targets
            crosses &= ~((d1 == 0) & (d2 == 0) & (d3 == 0) & (d4 == 0))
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


def clutter_points(boxes: Sequence[Box], scan_height: float) -> np.ndarray:
    """Leg-like clutter for the realistic tracker: free-standing box corners in the scan plane.

    A corner of a box of :data:`CLUTTER_KINDS` counts when the box's vertical extent contains the scan
    plane and the corner is at least :data:`CLUTTER_WALL_MARGIN` from every wall edge (a corner on a
    wall's outline is part of a straight line to the leg detector, not a leg). Artworks hang above the
    scan plane and drop out by height.

    Args:
        boxes: The layout's boxes (:attr:`usan_gym.envs.layout.Layout.boxes`).
        scan_height: Height of the laser's scan plane [m].

    Returns:
        (C, 2) world-frame corners [m] (C may be 0).

    """
    cut = [b for b in boxes if b.kind in CLUTTER_KINDS
           and b.center[2] - 0.5 * b.size[2] <= scan_height <= b.center[2] + 0.5 * b.size[2]]
    if not cut:
        return np.zeros((0, 2))
    corners = np.concatenate([b.footprint() for b in cut], axis=0)
    walls = [b.footprint() for b in boxes if b.kind == "wall"]
    if walls:
        edges = np.concatenate([polygon_edges(w) for w in walls], axis=0)
        corners = corners[point_segment_distance(corners, edges).min(axis=1) >= CLUTTER_WALL_MARGIN]
    return corners


def occluded_by_people(targets: np.ndarray, target_radius: np.ndarray | float, occluders: np.ndarray,
                       radius: float, fraction: float) -> np.ndarray:
    """Which targets nearer people's body discs hide from the sensor at the origin (robot frame).

    Each target (a disc of ``target_radius``) spans the bearing interval ``b_t +- asin(r_t / d_t)``, each
    occluder ``b_o +- asin(radius / d_o)``. An occluder strictly nearer than the target hides the overlap
    of the two intervals; the target is hidden when the overlaps add up to at least ``fraction`` of its
    interval (overlaps of occluders that also overlap each other are counted twice, a slight excess).
    One (N, M) array operation, no loop.

    Args:
        targets: (N, 2) target centres, robot frame [m].
        target_radius: Target disc radius [m], scalar or (N,).
        occluders: (M, 2) occluding people's centres, robot frame [m].
        radius: Occluders' body radius [m].
        fraction: Hidden fraction of the angular width at which a target is not seen, in (0, 1].

    Returns:
        bool (N,): True where hidden.

    """
    tgt = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    occ = np.asarray(occluders, dtype=np.float64).reshape(-1, 2)
    if len(tgt) == 0 or len(occ) == 0:
        return np.zeros(len(tgt), dtype=bool)
    r_t = np.broadcast_to(np.asarray(target_radius, dtype=np.float64), (len(tgt),))
    return _occluded_polar(np.hypot(tgt[:, 0], tgt[:, 1]), np.arctan2(tgt[:, 1], tgt[:, 0]), r_t,
                           np.hypot(occ[:, 0], occ[:, 1]), np.arctan2(occ[:, 1], occ[:, 0]), radius, fraction)


def _occluded_polar(d_t: np.ndarray, b_t: np.ndarray, r_t: np.ndarray, d_o: np.ndarray, b_o: np.ndarray,
                    radius: float, fraction: float) -> np.ndarray:
    """:func:`occluded_by_people` on polar coordinates: distances [m], bearings [rad], target radii (N,) [m]."""
    half_t = np.arcsin(np.minimum(r_t / np.maximum(d_t, 1e-9), 1.0))[:, None]
    half_o = np.arcsin(np.minimum(radius / np.maximum(d_o, 1e-9), 1.0))
    # bearing of each occluder relative to each target, wrapped to [-pi, pi)
    delta = (b_o[None, :] - b_t[:, None] + np.pi) % (2.0 * np.pi) - np.pi
    overlap = np.minimum(half_t, delta + half_o) - np.maximum(-half_t, delta - half_o)
    overlap = np.where(d_o[None, :] < d_t[:, None], np.maximum(overlap, 0.0), 0.0)
    return overlap.sum(axis=1) >= (2.0 * fraction) * half_t[:, 0]


def associate(predicted: np.ndarray, detections: np.ndarray, gate: float) -> tuple[np.ndarray, np.ndarray]:
    """Greedy nearest-neighbour association of detections to tracks within a gate.

    Matches the closest (track, detection) pair, removes both, and so on while a pair is closer than
    ``gate`` (what a leg tracker's nearest-neighbour step does; leg_tracker solves the global assignment
    with the Hungarian method instead, which differs only when choices conflict). Written as rounds of
    mutual nearest neighbours, each one array operation: for distinct distances a mutual pair is exactly
    the pair the sorted greedy would take next, and a round takes all of them at once, so the loop runs
    a few rounds (at most min(T, N)), not once per pair.

    Args:
        predicted: (T, 2) predicted track positions [m].
        detections: (N, 2) detections [m], same frame.
        gate: Largest matching distance [m].

    Returns:
        (track indices, detection indices) of the matched pairs, int arrays of equal length.

    """
    n_t, n_d = len(predicted), len(detections)
    if n_t == 0 or n_d == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    diff = predicted[:, None, :] - detections[None, :, :]
    cost = np.hypot(diff[..., 0], diff[..., 1])
    cost[cost > gate] = np.inf
    rows = np.arange(n_t)
    tracks, dets, matched = [], [], 0
    while True:
        best_d = np.argmin(cost, axis=1)
        best_t = np.argmin(cost, axis=0)
        mutual = np.isfinite(cost[rows, best_d]) & (best_t[best_d] == rows)
        if not mutual.any():
            break
        t, d = rows[mutual], best_d[mutual]
        tracks.append(t)
        dets.append(d)
        matched += len(t)
        if matched == min(n_t, n_d):
            break  # one side is used up (the usual first-round exit)
        cost[t, :] = np.inf
        cost[:, d] = np.inf
    if not tracks:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(tracks), np.concatenate(dets)


class TrackSet:
    """The realistic tracker's tracks: world-frame constant-velocity Kalman filters, vectorized.

    Per track and axis the state is (p, v) with covariance [[P_pp, P_pv], [P_pv, P_vv]], shared by x and
    y (the noise is isotropic). Arrays: ``state`` (T, 4) = [x, y, vx, vy] [m, m/s], ``cov`` (T, 3) =
    (P_pp, P_pv, P_vv), ``count`` (T, 3) int = (consecutive hits, consecutive misses, id; id 0 =
    tentative). Predict over ``dt``: p += v dt, P_pp += 2 dt P_pv + dt^2 P_vv + q^2, P_pv += dt P_vv,
    P_vv += q^2 (leg_tracker's model: process noise q on position and velocity per scan), which is
    linear in the covariance, so one matrix product. Update with a detection z of variance R:
    S = P_pp + R, gains K_p = P_pp / S and K_v = P_pv / S, p += K_p (z - p), v += K_v (z - p),
    P_pp -= K_p P_pp, P_pv -= K_p P_pv, P_vv -= K_v P_pv. The velocity is thus the track's own finite
    differences, smoothed by the filter's gains; a new track starts at the detection with zero velocity
    and covariance :data:`INITIAL_VARIANCE` on both.

    Life cycle: a new track is tentative; ``confirm_hits`` consecutive detections confirm it and give it
    the next id (1, 2, ...; never reused); a tentative track dies at its first miss; a confirmed track
    coasts on its prediction for up to ``drop_misses`` consecutive misses and is dropped at the next.
    """

    def __init__(self) -> None:
        """An empty set; ids start at 1."""
        self.state = np.zeros((0, 4))
        self.cov = np.zeros((0, 3))
        self.count = np.zeros((0, 3), dtype=np.int64)
        self.next_id = 1
        self._dt = self._q = -1.0
        self._transition = np.eye(3)
        self._process = np.zeros(3)

    def __len__(self) -> int:
        """Number of live tracks (tentative and confirmed)."""
        return len(self.state)

    @property
    def pos(self) -> np.ndarray:
        """(T, 2) positions [m] (a view)."""
        return self.state[:, :2]

    @property
    def vel(self) -> np.ndarray:
        """(T, 2) velocities [m/s] (a view)."""
        return self.state[:, 2:]

    @property
    def ids(self) -> np.ndarray:
        """(T,) ids, 0 for tentative tracks (a view)."""
        return self.count[:, 2]

    def predict(self, dt: float, process_std: float) -> None:
        """Advance every track by ``dt`` [s] at constant velocity; ``process_std`` is q."""
        if dt != self._dt or process_std != self._q:  # the covariance map depends on these only: build it once
            self._dt, self._q = dt, process_std
            self._transition = np.array([[1.0, 0.0, 0.0], [2.0 * dt, 1.0, 0.0], [dt * dt, dt, 1.0]])
            self._process = np.array([1.0, 0.0, 1.0]) * (process_std * process_std)
        self.state[:, :2] += self.state[:, 2:] * dt
        self.cov = self.cov @ self._transition + self._process

    def update(self, tracks: np.ndarray, z: np.ndarray, variance: np.ndarray) -> None:
        """Kalman update of ``tracks`` (indices) with detections ``z`` (n, 2) [m] of ``variance`` (n,) [m^2]."""
        cov = self.cov[tracks]
        gain = cov[:, :2] / (cov[:, :1] + variance[:, None])  # (K_p, K_v)
        residual = z - self.state[tracks, :2]
        self.state[tracks] += (gain[:, :, None] * residual[:, None, :]).reshape(-1, 4)
        self.cov[tracks] = cov - gain[:, _GAIN_OF_COV] * cov[:, _PRIOR_OF_COV]  # (K_p P_pp, K_p P_pv, K_v P_pv)

    def step(self, matched: np.ndarray, new: np.ndarray, confirm_hits: int, drop_misses: int) -> None:
        """Book-keeping after an update: hits and misses, deaths, confirmations, then new tracks.

        Args:
            matched: bool (T,): which existing tracks took a detection this scan.
            new: (n, 2) unmatched detections that start tentative tracks [m].
            confirm_hits: Consecutive hits that confirm a track.
            drop_misses: Misses a confirmed track survives.

        """
        count = self.count
        count[:, :2] += 1
        count[:, 0] *= matched  # hits restart at a miss ...
        count[matched, 1] = 0  # ... misses at a hit
        alive = count[:, 1] <= (count[:, 2] > 0) * drop_misses  # tentative tracks: no miss allowed
        if not alive.all():
            self.state, self.cov, self.count = self.state[alive], self.cov[alive], count[alive]
        n = len(new)
        if n:
            self.state = np.concatenate([self.state, np.concatenate([new, np.zeros((n, 2))], axis=1)])
            self.cov = np.concatenate([self.cov, np.broadcast_to(_NEW_COV, (n, 3))])
            self.count = np.concatenate([self.count, np.broadcast_to(_NEW_COUNT, (n, 3))])
        promote = np.flatnonzero((self.count[:, 2] == 0) & (self.count[:, 0] >= confirm_hits))
        if len(promote):
            self.count[promote, 2] = self.next_id + np.arange(len(promote))
            self.next_id += len(promote)


class PeopleTracker:
    """A laser leg-tracker stand-in producing the ``people`` observation.

    ``config.mode == "realistic"`` (the default; :class:`usan_gym.scenario.TrackerConfig` documents the
    defaults' sources). Each :meth:`observe` call:

    1. detection: a person is detected when visible per :func:`visible_people` (range, field of view,
       walls), not hidden by nearer people (:func:`occluded_by_people` with ``people_radius``) and not
       missed (probability ``miss_prob``); the robot-frame position gets N(0, s^2) noise per axis with
       s = ``position_noise_std`` + ``position_noise_per_m`` x range;
    2. false detections: each clutter corner given to :meth:`reset` (:func:`clutter_points`) fires in
       bursts, a two-state Markov chain per corner with stationary probability ``false_positive_prob``
       and mean burst length ``false_positive_duration`` scans; a firing corner visible like a person
       (range, field of view, walls, people) is a detection, with the same noise;
    3. tracking (:class:`TrackSet`, world frame): predict, associate (:func:`associate`, gate
       ``association_gate``), Kalman update, confirm after ``confirm_hits`` consecutive hits, coast and
       drop after ``drop_misses`` misses.

    Output rows are the confirmed tracks, coasting ones included (as leg_tracker publishes occluded
    tracks), with the filter's position and velocity in the robot frame (``R(-yaw) v``).

    ``config.mode == "ideal"`` (the oracle of earlier releases): people are visible per
    :func:`visible_people` only; each visible person is missed independently with probability
    ``miss_prob``; detected positions (robot frame) get N(0, position_noise_std^2) noise per axis and
    velocities N(0, velocity_noise_std^2), where the velocity is the world velocity rotated into the
    robot frame, ``R(-yaw) v``. Track ids are the ground-truth association: a detected person without
    a track gets the next id (1, 2, ...; never reused, new ids handed out in person-index order). A
    track survives up to :data:`MAX_TRACK_GAP` consecutive calls without a detection; one more miss
    drops it, and the person gets a fresh id when detected again.

    Both modes: rows ``[x, y, vx, vy, track_id]`` (float32), sorted by the reported distance
    ``sqrt(x^2 + y^2)``, nearest first, at most ``max_people``; unused rows are zeros and the int8
    mask marks valid rows. Randomness comes only from the generator given to :meth:`reset`.
    """

    def __init__(self, config: TrackerConfig, laser_fov_deg: float | None = None,
                 people_radius: float = 0.25, dt: float = 0.1) -> None:
        """Create the tracker.

        Args:
            config: Tracker settings (see :class:`usan_gym.scenario.TrackerConfig`).
            laser_fov_deg: Field of view of the laser the tracker runs on [deg]; when given the
                effective field of view is ``min(config.fov, laser_fov_deg)``.
            people_radius: Body radius of people, for occlusion by people [m] (the scenario's
                ``people.radius``).
            dt: Time between :meth:`observe` calls [s] (the control period), for the track filter.

        """
        fov_deg = config.fov if laser_fov_deg is None else min(config.fov, laser_fov_deg)
        self.config = config
        self.fov: float = float(np.deg2rad(fov_deg))
        self.people_radius = float(people_radius)
        self.dt = float(dt)
        self._rng: np.random.Generator = np.random.default_rng(0)
        self._ids = np.zeros(0, dtype=np.int64)
        self._gaps = np.zeros(0, dtype=np.int64)
        self._next_id = 1
        self.tracks = TrackSet()
        self.clutter = np.zeros((0, 2))
        self._firing = np.zeros(0, dtype=bool)
        self._cos_half_fov = math.cos(min(0.5 * self.fov, math.pi))
        self.last_detections = np.zeros((0, 2))
        self._last_index, self._last_people = np.zeros(0, dtype=np.int64), 0
        self._walls: WallSight | None = None

    def reset(self, rng: np.random.Generator, clutter: np.ndarray | None = None) -> None:
        """Forget all tracks (ids restart at 1) and take ``rng`` as the source of noise and misses.

        Args:
            rng: The episode's generator (the env's ``np_random``).
            clutter: (C, 2) world-frame leg-like clutter corners [m] (:func:`clutter_points`), used in
                realistic mode; None = none. Realistic mode draws each corner's initial burst state
                from ``rng`` (the stationary probability); ideal mode draws nothing here.

        """
        self._rng = rng
        self._ids = np.zeros(0, dtype=np.int64)
        self._gaps = np.zeros(0, dtype=np.int64)
        self._next_id = 1
        self.tracks = TrackSet()
        self.clutter = np.zeros((0, 2)) if clutter is None else np.asarray(clutter, dtype=np.float64).reshape(-1, 2)
        self.last_detections = np.zeros((0, 2))
        self._last_index, self._last_people = np.zeros(0, dtype=np.int64), 0
        if self.config.mode == "realistic" and len(self.clutter):
            self._firing = rng.random(len(self.clutter)) < self.config.false_positive_prob
        else:
            self._firing = np.zeros(len(self.clutter), dtype=bool)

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

    def _observe_ideal(
        self,
        robot_pose: np.ndarray,
        positions: np.ndarray,
        velocities: np.ndarray,
        active: np.ndarray,
        wall_segments: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One ideal-mode tracker output (the oracle of earlier releases); arguments and returns as :meth:`observe`."""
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

    def observe(
        self,
        robot_pose: np.ndarray,
        positions: np.ndarray,
        velocities: np.ndarray,
        active: np.ndarray,
        wall_segments: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One tracker output (see the class docstring for both modes).

        Args:
            robot_pose: (3,) x [m], y [m], yaw [rad].
            positions: (P, 2) people centres, world frame [m].
            velocities: (P, 2) people velocities, world frame [m/s] (used by ideal mode only: the
                realistic tracker estimates velocities from its tracks).
            active: (P,) bool.
            wall_segments: (S, 2, 2) occluding wall segments [m].

        Returns:
            people: (K, 5) float32 rows [x, y, vx, vy, track_id] in the robot frame.
            mask: (K,) int8, 1 = row valid.

        """
        if self.config.mode == "ideal":
            return self._observe_ideal(robot_pose, positions, velocities, active, wall_segments)
        pose = np.asarray(robot_pose, dtype=np.float64)
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        z, variance = self._detect(pose, pos, np.asarray(active, dtype=bool).reshape(-1), wall_segments)
        self._track(z, variance)
        return self._track_rows(pose)

    def _detect(self, pose: np.ndarray, pos: np.ndarray, active: np.ndarray,
                wall_segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Realistic detections of one scan: world positions (N, 2) [m] and their noise variances (N,) [m^2].

        People and clutter corners go through one visibility test (one ray batch against the walls)
        and one occlusion test. Also records the world-frame detections and their sources (person
        index, -1 = clutter) in :attr:`last_detections` / :attr:`last_sources`, for tests and debugging.
        """
        cfg, rng = self.config, self._rng
        n_people, n_clutter = len(pos), len(self.clutter)
        # fixed-size draws every scan (misses and burst chains, then noise): the stream never depends on
        # what was seen, so a seed gives one run
        u = rng.random(n_people + n_clutter)
        noise = rng.standard_normal((n_people + n_clutter, 2))
        candidates = active & (u[:n_people] >= cfg.miss_prob)
        points = pos
        if n_clutter:
            self._advance_clutter(u[n_people:])
            points = np.concatenate([pos, self.clutter])
            candidates = np.concatenate([candidates, self._firing])
        rel = world_to_frame(points, pose)
        dist = np.hypot(rel[:, 0], rel[:, 1])
        # |bearing| <= fov / 2  <=>  x >= |p| cos(fov / 2), for a half-angle in [0, pi]
        candidates &= (dist <= cfg.range_max) & (rel[:, 0] >= dist * self._cos_half_fov)
        idx = np.flatnonzero(candidates)
        if len(idx):
            idx = idx[self._sight(wall_segments).clear(pose, points[idx])]
        n_active = int(np.count_nonzero(active))
        # someone else must be there to hide a person; anyone can hide a clutter corner
        if len(idx) and (n_active > 1 or (n_active == 1 and idx[-1] >= n_people)):
            bearing = np.arctan2(rel[:, 1], rel[:, 0])
            radius = np.where(idx < n_people, self.people_radius, CLUTTER_RADIUS)
            hidden = _occluded_polar(dist[idx], bearing[idx], radius, dist[:n_people][active],
                                     bearing[:n_people][active], self.people_radius, cfg.occlusion_fraction)
            idx = idx[~hidden]
        std = cfg.position_noise_std + cfg.position_noise_per_m * dist[idx]
        # isotropic noise has the same law in any frame: add it in the world frame, where tracks live
        detected = points[idx] + noise[idx] * std[:, None]
        self.last_detections = detected
        self._last_index, self._last_people = idx, n_people
        return detected, std * std

    @property
    def last_sources(self) -> np.ndarray:
        """Source of each of :attr:`last_detections`: the person's index, -1 for clutter (realistic mode)."""
        return np.where(self._last_index < self._last_people, self._last_index, -1)

    def _sight(self, wall_segments: np.ndarray) -> WallSight:
        """The :class:`WallSight` of ``wall_segments`` (rebuilt when the env passes another wall array)."""
        if self._walls is None or self._walls.source is not wall_segments:
            self._walls = WallSight(wall_segments)
        return self._walls

    def _advance_clutter(self, u: np.ndarray) -> None:
        """One step of each clutter corner's burst chain, given uniform draws ``u`` (C,).

        A firing corner stops with probability 1 / L (L = ``false_positive_duration``); a silent one
        starts with probability p / (L (1 - p)) (p = ``false_positive_prob``), which makes p the
        stationary firing probability (exact while that start probability is <= 1).
        """
        p, length = self.config.false_positive_prob, self.config.false_positive_duration
        if p >= 1.0:
            self._firing = np.ones(len(u), dtype=bool)
            return
        self._firing = np.where(self._firing, u >= 1.0 / length, u < min(1.0, p / (length * (1.0 - p))))

    def _track(self, z: np.ndarray, variance: np.ndarray) -> None:
        """Predict, associate, update and book-keep the tracks with one scan's detections (world frame)."""
        cfg, tracks = self.config, self.tracks
        tracks.predict(self.dt, cfg.process_noise_std)
        t_idx, d_idx = associate(tracks.pos, z, cfg.association_gate)
        if len(t_idx):
            tracks.update(t_idx, z[d_idx], variance[d_idx])
        matched = np.zeros(len(tracks), dtype=bool)
        matched[t_idx] = True
        if len(d_idx) < len(z):  # detections no track took start new tracks
            unmatched = np.ones(len(z), dtype=bool)
            unmatched[d_idx] = False
            z = z[unmatched]
        else:
            z = z[:0]
        tracks.step(matched, z, cfg.confirm_hits, cfg.drop_misses)

    def _track_rows(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The confirmed tracks as the fixed-size (K, 5) rows and (K,) mask, nearest first."""
        tracks, k = self.tracks, self.config.max_people
        show = np.flatnonzero(tracks.ids > 0)
        if len(show) == 0:
            return np.zeros((k, 5), dtype=np.float32), np.zeros(k, dtype=np.int8)
        # one rotation R(-yaw) for positions and velocities: rows (x, y), (vx, vy) of each track
        c, s = math.cos(pose[2]), math.sin(pose[2])
        turn = np.array([[c, -s], [s, c]])
        local = (tracks.state[show].reshape(-1, 2) @ turn).reshape(-1, 4)
        local[:, :2] -= pose[:2] @ turn
        ids = tracks.ids[show]
        if len(show) > 1:  # nearest first (one track needs no sort)
            order = np.argsort(local[:, 0] * local[:, 0] + local[:, 1] * local[:, 1], kind="stable")[:k]
            local, ids = local[order], ids[order]
        n = len(ids)
        people = np.zeros((k, 5), dtype=np.float32)
        people[:n, :4] = local
        people[:n, 4] = ids
        mask = np.zeros(k, dtype=np.int8)
        mask[:n] = 1
        return people, mask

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

    Vectorized over the detectable pixels (usually a small part of the buffer) with bincount and a
    body-by-column (and body-by-row) presence table: body ids are few, so this is faster than
    ``np.unique`` with ``minimum.at`` (1.3-1.6x on ArtGallery camera frames, 5x on random buffers; the
    same result).

    Returns:
        classes (B,), counts (B,), bounds (B, 4) as [col_min, col_max, row_min, row_max], body ids (B,);
        bodies ordered by id.

    """
    seg = np.asarray(segmentation)
    classes = np.asarray(body_class, dtype=np.int64).reshape(-1)
    height, width = seg.shape
    ids = seg.reshape(-1).astype(np.int64, copy=False)
    n_ids = len(classes)
    # class of every pixel's body; ids outside [0, n_ids) and the background read -1 (the appended entry)
    pixel_class = np.append(classes, -1)[np.where((ids >= 0) & (ids < n_ids), ids, n_ids)]
    pixels = np.flatnonzero(pixel_class >= 0)  # only detectable pixels go on: usually a small part
    owner = ids[pixels]
    counts = np.bincount(owner, minlength=n_ids)
    bodies = np.flatnonzero(counts)
    in_col = np.zeros((n_ids, width), dtype=bool)
    in_row = np.zeros((n_ids, height), dtype=bool)
    row, col = np.divmod(pixels, width)
    in_col[owner, col] = True
    in_row[owner, row] = True
    cols, rows = in_col[bodies], in_row[bodies]
    bounds = np.stack([cols.argmax(axis=1), width - 1 - cols[:, ::-1].argmax(axis=1),
                       rows.argmax(axis=1), height - 1 - rows[:, ::-1].argmax(axis=1)], axis=1).astype(np.int64)
    return classes[bodies], counts[bodies], bounds, bodies


def detections_from_segmentation(
    segmentation: np.ndarray,
    body_class: np.ndarray,
    config: DetectionConfig,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Object detections (a YOLO stand-in) from a PyBullet segmentation buffer.

    Boxes in normalized image coordinates: ``u_min = c_min / W``, ``u_max = (c_max + 1) / W``,
    ``v_min = r_min / H``, ``v_max = (r_max + 1) / H`` (c = column, r = row, inclusive pixel bounds of
    a body's visible pixels; bodies of the same class stay separate); noisy edges are clipped to
    [0, 1] and each pair is re-ordered so that min <= max. Rows are sorted by pixel count, largest
    first (ties: lower body id first; a false box counts its area in pixels), at most ``max_detections``.

    ``config.mode == "ideal"`` (the oracle of earlier releases): one detection per detectable body with
    at least ``min_pixels`` pixels; each edge gets N(0, box_noise_std^2) noise; score
    :func:`detection_scores` plus N(0, SCORE_NOISE_STD^2), clipped to [SCORE_FLOOR, 1]; each body is
    missed independently with probability ``miss_prob``.

    ``config.mode == "realistic"`` (the default; :class:`usan_gym.scenario.DetectionConfig` gives the
    sources): the fill f = pixels / box area measures occlusion (the segmentation buffer holds only
    the visible pixels, so a body partly hidden behind another fills less of its box); a body needs
    ``min_pixels`` pixels and f >= ``min_fill``; its score is :func:`detection_scores` x f plus
    N(0, SCORE_NOISE_STD^2), clipped to [SCORE_FLOOR, 1], so bigger and less occluded bodies score
    higher; bodies scoring below ``score_threshold`` are not reported, the rest are missed with
    probability ``miss_prob``; edge noise std is ``box_noise_std`` + ``box_noise_rel`` x the box's
    width (u edges) or height (v edges). False boxes: Poisson(``false_positive_rate``) per frame (at
    most :data:`MAX_FALSE_BOXES`), of a uniform class, sides uniform in :data:`FALSE_BOX_SIZE` of the
    image, uniformly placed inside it, scores uniform in [score_threshold, score_threshold +
    :data:`FALSE_SCORE_SPAN`] (false boxes rarely score high).

    Args:
        segmentation: (H, W) int body unique ids, -1 = background (pybullet ``getCameraImage``
            without the link-index flag).
        body_class: (N,) class index per body id (0 artwork, 1 vending_machine, 2 person, -1 = not
            detectable); ids outside [0, N) are not detectable.
        config: Detection settings.
        rng: Source of noise, misses and false boxes.

    Returns:
        detections: (D, 6) float32 rows [class, u_min, u_max, v_min, v_max, score], zeros if unused.
        mask: (D,) int8, 1 = row valid.

    """
    seg = np.asarray(segmentation)
    if seg.ndim != 2:
        raise ValueError(f"segmentation must be (H, W), got shape {seg.shape}")
    if config.mode == "realistic":
        return _realistic_detections(seg, body_class, config, rng)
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


def _realistic_detections(
    seg: np.ndarray, body_class: np.ndarray, config: DetectionConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`detections_from_segmentation` in realistic mode (see there); ``seg`` is (H, W)."""
    height, width = seg.shape
    classes, counts, bounds, _ = _body_boxes(seg, body_class)
    box_px = (bounds[:, 1] - bounds[:, 0] + 1) * (bounds[:, 3] - bounds[:, 2] + 1)
    fill = counts / np.maximum(box_px, 1)
    n = len(counts)
    # fixed-size draws for the bodies (score noise, misses, edge noise), then the false boxes
    score = detection_scores(counts, height * width) * fill + SCORE_NOISE_STD * rng.standard_normal(n)
    score = np.clip(score, SCORE_FLOOR, 1.0)
    kept = ((counts >= config.min_pixels) & (fill >= config.min_fill) & (score >= config.score_threshold)
            & (rng.random(n) >= config.miss_prob))
    scale = np.array([width, width, height, height], dtype=np.float64)
    edges = (bounds + np.array([0, 1, 0, 1])) / scale
    size = np.repeat(np.stack([edges[:, 1] - edges[:, 0], edges[:, 3] - edges[:, 2]], axis=1), 2, axis=1)
    edges = edges + (config.box_noise_std + config.box_noise_rel * size) * rng.standard_normal((n, 4))

    f_classes, f_edges, f_scores = _false_boxes(config, rng)
    classes = np.concatenate([classes[kept], f_classes])
    edges = np.concatenate([edges[kept], f_edges])
    scores = np.concatenate([score[kept], f_scores])
    area = np.concatenate([counts[kept], (f_edges[:, 1] - f_edges[:, 0]) * (f_edges[:, 3] - f_edges[:, 2])
                           * (height * width)])
    edges = np.sort(np.clip(edges, 0.0, 1.0).reshape(-1, 2, 2), axis=2).reshape(-1, 4)

    order = np.argsort(-area, kind="stable")[: config.max_detections]
    d = config.max_detections
    detections = np.zeros((d, 6), dtype=np.float32)
    mask = np.zeros(d, dtype=np.int8)
    m = len(order)
    detections[:m, 0] = classes[order]
    detections[:m, 1:5] = edges[order]
    detections[:m, 5] = scores[order]
    mask[:m] = 1
    return detections, mask


def _false_boxes(config: DetectionConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """This frame's false boxes: classes (F,), edges (F, 4) [u_min, u_max, v_min, v_max], scores (F,)."""
    count = min(int(rng.poisson(config.false_positive_rate)), MAX_FALSE_BOXES)
    if count == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 4)), np.zeros(0)
    classes = rng.integers(0, DETECTABLE_CLASSES, count)
    side = rng.uniform(*FALSE_BOX_SIZE, (count, 2))  # (width, height) as fractions of the image
    low = rng.uniform(0.0, 1.0, (count, 2)) * (1.0 - side)
    edges = np.stack([low[:, 0], low[:, 0] + side[:, 0], low[:, 1], low[:, 1] + side[:, 1]], axis=1)
    scores = config.score_threshold + FALSE_SCORE_SPAN * rng.random(count)
    return classes, edges, np.clip(scores, SCORE_FLOOR, 1.0)
