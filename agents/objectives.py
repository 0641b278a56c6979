"""Named, vectorized trajectory costs of the local planner. All are minimized.

See docs/architecture.md, "Objectives, selection and social goals".

Every objective maps a :class:`Rollout` (all sampled trajectories at once, robot frame at planning time,
the robot at the origin facing +x) and a :class:`~usan_gym.agents.scene.Scene` to one cost per
trajectory, (N,), without a Python loop over samples or poses. An objective whose inputs are absent
(no people, no corridor, no zones, no groups, no social goal) returns zeros.

Notation: poses ``x_{n,t} = (x, y, yaw)`` at times ``t_k = k dt`` (k = 1..T), end pose ``x_{n,T}``;
``r`` = robot radius; ``wrap`` maps angles to [-pi, pi).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usan_gym.agents.scene import Scene
from usan_gym.geometry import point_segment_distance, points_in_polygon, wrap_angle


@dataclass(frozen=True)
class Rollout:
    """Sampled trajectories of one planning cycle.

    Attributes:
        samples: (N, 2) commanded (v [m/s], omega [rad/s]) of each trajectory.
        poses: (N, T, 3) poses (x [m], y [m], yaw [rad]) at ``times``, robot frame at planning time.
        times: (T,) times [s] of the poses, ``dt, 2 dt, ..., T dt``.
        dt: Time step [s].
        cache: Memo of intermediate arrays shared by objectives (keyed by name, tagged with the scene).
    """

    samples: np.ndarray
    poses: np.ndarray
    times: np.ndarray
    dt: float
    cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def xy(self) -> np.ndarray:
        """(N, T, 2) positions [m]."""
        return self.poses[..., :2]

    @property
    def end(self) -> np.ndarray:
        """(N, 3) end poses."""
        return self.poses[:, -1, :]


@dataclass(frozen=True)
class ObjectiveParams:
    """Tunable constants of the objectives (SI units).

    Attributes:
        robot_radius: Footprint radius ``r`` [m].
        margin: Extra collision margin [m] (a pose closer than ``r + margin`` to a scan point collides).
        person_radius: Body radius of a person for the predicted-people collision check [m].
        person_margin: Extra collision margin to a predicted person's body [m] (a pose closer than
            ``r + person_radius + person_margin`` to a predicted person collides): beyond the scan margin
            because a tracked position carries the tracker's error.
        people_horizon: Predicted people count as obstacles up to this time [s] (constant-velocity
            predictions get unreliable beyond it; personal space still sees the whole horizon).
        heading_weight: ``k_h`` [m/rad], weight of heading errors against distances.
        heading_blend_radius: ``r_h`` [m]: below this distance to the target the heading term blends from
            "face the target" to "reach the target's yaw".
        obstacle_influence: ``d_inf`` [m]: gaps (clearance minus ``r``) beyond this cost nothing.
        obstacle_min_gap: ``g_min`` [m]: the obstacle cost's gap floor (keeps it finite).
        ps_sigma: ``sigma_0`` [m]: personal-space Gaussian's side and back standard deviation.
        ps_speed_gain: ``k_s`` [s]: the front deviation is ``sigma_0 + k_s |v_person|``.
        ps_heading_min_speed: Below this speed [m/s] a person's Gaussian is symmetric (heading unknown).
        ps_cutoff: ``c``: Gaussian values below it count as 0 (so that far people cost exactly nothing and
            PaCcET drops the objective instead of magnifying negligible differences).
        zone_margin: ``m_z`` [m]: soft margin of the activity-zone cost outside the zone.
        o_space_tolerance: ``tau`` [m]: the robot's centre may be this far inside a group's circle for free.
    """

    robot_radius: float = 0.26
    margin: float = 0.05
    person_radius: float = 0.2
    person_margin: float = 0.05
    people_horizon: float = 1.7
    heading_weight: float = 0.3
    heading_blend_radius: float = 1.0
    obstacle_influence: float = 0.6
    obstacle_min_gap: float = 0.01
    ps_sigma: float = 0.5
    ps_speed_gain: float = 0.5
    ps_heading_min_speed: float = 0.1
    ps_cutoff: float = 0.01
    zone_margin: float = 0.3
    o_space_tolerance: float = 0.15

    def __post_init__(self) -> None:
        for name in ("robot_radius", "heading_blend_radius", "obstacle_influence", "obstacle_min_gap",
                     "ps_sigma", "ps_heading_min_speed", "zone_margin"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ObjectiveParams.{name} must be positive, got {getattr(self, name)}")
        if not 0.0 <= self.ps_cutoff < 1.0:
            raise ValueError(f"ObjectiveParams.ps_cutoff must be in [0, 1), got {self.ps_cutoff}")
        for name in ("margin", "person_radius", "person_margin", "people_horizon", "heading_weight", "ps_speed_gain",
                     "o_space_tolerance"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"ObjectiveParams.{name} must be non-negative, got {getattr(self, name)}")


ObjectiveFn = Callable[[Rollout, Scene, ObjectiveParams], np.ndarray]


@dataclass(frozen=True)
class Objective:
    """A named cost (lower is better).

    Attributes:
        name: Registry key.
        fn: ``fn(rollout, scene, params) -> (N,)`` costs.
        unit: Unit of the cost.
        summary: One line of what it measures.
    """

    name: str
    fn: ObjectiveFn
    unit: str
    summary: str

    def __call__(self, rollout: Rollout, scene: Scene, params: ObjectiveParams | None = None) -> np.ndarray:
        """Evaluate the cost of every trajectory, (N,)."""
        return self.fn(rollout, scene, params or ObjectiveParams())


def _zeros(rollout: Rollout) -> np.ndarray:
    return np.zeros(rollout.poses.shape[0])


def navigation_target(scene: Scene) -> tuple[np.ndarray, float | None]:
    """The point the robot drives to: the social goal when there is one, else the goal; and its yaw."""
    if scene.social_goal is not None:
        return scene.social_goal[:2], float(scene.social_goal[2])
    return scene.goal, scene.goal_yaw


def pose_error(end: np.ndarray, target: np.ndarray, target_yaw: float | None, params: ObjectiveParams) -> np.ndarray:
    """Distance plus heading error of end poses to a target.

    ``c = d + k_h (s e_b + (1 - s) e_y)`` with ``d = |p - x_T|``, ``e_b = |wrap(atan2(p - x_T) - yaw_T)|``
    (facing the target), ``e_y = |wrap(yaw* - yaw_T)|`` (0 without a target yaw) and the blend
    ``s = min(1, d / r_h)``. Unit: m.

    Args:
        end: (N, 3) end poses.
        target: (2,) target point [m].
        target_yaw: Target yaw [rad] or None.
        params: Objective constants.

    Returns:
        (N,) costs [m].
    """
    delta = target[None, :] - end[:, :2]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    e_bearing = np.abs(wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - end[:, 2]))
    e_yaw = np.zeros_like(dist) if target_yaw is None else np.abs(wrap_angle(target_yaw - end[:, 2]))
    s = np.minimum(1.0, dist / params.heading_blend_radius)
    return dist + params.heading_weight * (s * e_bearing + (1.0 - s) * e_yaw)


def goal_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``goal``: :func:`pose_error` of the end pose to the navigation target [m].

    The target is the social goal when the scene has one (so that a goal observation pointing at a
    group's centre or a queue's machine is not taken literally), else ``Scene.goal`` with
    ``Scene.goal_yaw``; a goal with ``Scene.goal_pass_radius`` is passed through (:func:`_pass_through`).
    """
    target, yaw = navigation_target(scene)
    cost = pose_error(rollout.end, target, yaw, params)
    if scene.social_goal is None and scene.goal_pass_radius is not None:
        cost = _pass_through(rollout, target, scene.goal_pass_radius, cost)
    return cost


def _pass_through(rollout: Rollout, target: np.ndarray, radius: float, end_cost: np.ndarray) -> np.ndarray:
    """Goal costs (N,) [m] for a goal that is reached on the way (``Scene.goal_pass_radius``).

    A trajectory entering the radius at time ``t`` costs ``-v_ref (T - t)`` (the distance it could still
    cover, ``v_ref`` the fastest sample's speed), the others their ``end_cost``: the earliest arrival wins,
    where the end pose error alone had the robot brake to stop at the goal's centre (about 2 s per goal,
    when the task is done on entering its radius). A goal passed through has no heading: ``Scene.goal_yaw``
    is not used. Entry is tested at the rollout's sample times only.
    """
    dist = np.hypot(*(rollout.xy - target).transpose(2, 0, 1))  # (N, T)
    inside = dist <= radius
    reached = inside.any(axis=1)
    if not reached.any():
        return end_cost
    first = rollout.times[np.argmax(inside, axis=1)]
    v_ref = max(float(np.abs(rollout.samples[:, 0]).max()), 1e-3)
    return np.where(reached, -v_ref * (rollout.times[-1] - first), end_cost)


def path_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``path``: distance [m] of the end point from the straight segment robot (origin) -> target.

    ``c = min_{u in [0, 1]} |x_T - u p|`` with ``p`` the navigation target (see :func:`goal_cost`);
    the stand-in for ROS's distance to the global path.
    """
    target, _ = navigation_target(scene)
    segment = np.stack([np.zeros(2), target])[None]
    return point_segment_distance(rollout.end[:, :2], segment)[:, 0]


#: Cell size [m] of the distance-transform screen of :func:`scan_clearance`.
_SCREEN_CELL = 0.05


def _screen_lower_bound(queries: np.ndarray, points: np.ndarray, cap: float) -> np.ndarray:
    """A lower bound (Q,) [m] of each query's distance to the nearest point, from a grid distance transform.

    Points are rasterized into ``h``-cells of a grid covering the queries plus ``cap``; ``D(c)`` is the
    Euclidean distance transform (cell centre to the nearest occupied cell centre). As a point and a
    query are each within ``h / sqrt(2)`` of their cell centres, ``|q - p| >= D(c_q) - sqrt(2) h``.
    Points outside the grid are farther than ``cap`` from every query (their bound is then >= cap).
    """
    h = _SCREEN_CELL
    lo = queries.min(axis=0) - cap - h
    shape = np.floor((queries.max(axis=0) + cap + h - lo) / h).astype(np.int64) + 1
    cells = np.floor((points - lo) / h).astype(np.int64)
    ok = np.all((cells >= 0) & (cells < shape), axis=1)
    if not np.any(ok):
        return np.full(len(queries), np.inf)
    free = np.ones(tuple(shape), dtype=bool)
    free[cells[ok, 0], cells[ok, 1]] = False
    # lazy: scipy.ndimage and scipy.spatial cost ~0.3 s to import; `usan-gym --help` never needs them
    from scipy import ndimage

    dist = ndimage.distance_transform_edt(free, sampling=h)
    q = np.floor((queries - lo) / h).astype(np.int64)
    return dist[q[:, 0], q[:, 1]] - np.sqrt(2.0) * h


def scan_clearance(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> tuple[np.ndarray, float]:
    """Exact distance of every pose to the nearest scan point, capped at ``r + d_inf``.

    A grid distance transform screens out the poses provably farther than the cap
    (:func:`_screen_lower_bound`); the others are answered exactly by a KD-tree (``scipy.spatial.cKDTree``).

    Returns:
        ((N, T) clearances [m], clearance of the current pose (the origin) [m]); all equal to the cap
        without scan points.
    """
    cap = params.robot_radius + params.obstacle_influence
    n, t = rollout.poses.shape[:2]
    queries = np.concatenate([rollout.xy.reshape(-1, 2), np.zeros((1, 2))])
    dist = np.full(len(queries), cap)
    points = scene.scan_points
    if len(points) == 0:
        return dist[:-1].reshape(n, t), cap
    need = np.flatnonzero(_screen_lower_bound(queries, points, cap) < cap)
    if need.size:
        # lazy: scipy.spatial costs ~0.1 s to import (see _screen_lower_bound)
        from scipy.spatial import cKDTree

        tree = cKDTree(points, leafsize=32)
        found, _ = tree.query(queries[need], k=1, distance_upper_bound=cap)
        dist[need] = np.minimum(found, cap)
    return dist[:-1].reshape(n, t), float(dist[-1])


def predicted_people(scene: Scene, times: np.ndarray) -> np.ndarray:
    """People at constant velocity: ``q_j(t) = p_j + v_j t``, shape (T, P, 2) [m]."""
    return scene.people_positions[None] + times[:, None, None] * scene.people_velocities[None]


def people_offsets(rollout: Rollout, scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offsets ``x_t - q_j(t)`` of every pose from every predicted person and their squared length.

    Computed in float32 (centimetre-scale geometry needs no more) and memoized on the rollout for the
    scene, so that the collision mask and the personal space share them.

    Returns:
        (dx, dy, d2): three (N, T, P) float32 arrays [m, m, m^2]; treat them as read-only.
    """
    entry = rollout.cache.get("people_offsets")
    if entry is not None and entry[0] is scene:
        return entry[1], entry[2], entry[3]
    q = predicted_people(scene, rollout.times).astype(np.float32)  # (T, P, 2)
    xy = rollout.xy.astype(np.float32)
    dx = xy[..., 0, None] - q[None, :, :, 0]
    dy = xy[..., 1, None] - q[None, :, :, 1]
    d2 = dx * dx
    d2 += dy * dy
    rollout.cache["people_offsets"] = (scene, dx, dy, d2)
    return dx, dy, d2


def people_sq_distance(rollout: Rollout, scene: Scene) -> np.ndarray:
    """Squared centre distances ``|x_t - q_j(t)|^2`` (N, T, P) [m^2] of every pose to every predicted person."""
    return people_offsets(rollout, scene)[2]


def obstacle_cost_from_clearance(clearance: np.ndarray, params: ObjectiveParams) -> np.ndarray:
    """``c = max(0, 1 / max(d - r, g_min) - 1 / d_inf)`` [1/m] from each trajectory's minimum clearance ``d``."""
    gap = np.maximum(clearance - params.robot_radius, params.obstacle_min_gap)
    return np.maximum(0.0, 1.0 / gap - 1.0 / params.obstacle_influence)


def _escape_threshold(threshold: float, current: float) -> float:
    """Collision threshold relaxed when the robot already is inside it: never closer than now (minus 1 mm)."""
    return min(threshold, current - 1e-3)


#: [m] Inside a person's threshold, a trajectory must end at least this much farther from them than now.
#: Keeping the distance is not enough: each step's "now" carries the tracker's noise (several cm), and
#: trajectories that keep a noisy distance let the robot creep into a standing person (development seeds:
#: the robot held 0.52-0.59 m from a group member for 6 s and touched them).
PERSON_ESCAPE_GAIN: float = 0.02


def person_inside_threshold(scene: Scene, params: ObjectiveParams) -> int | None:
    """The nearest person's index when the robot already is inside their collision threshold, else None.

    The threshold is ``r + person_radius + person_margin``: the escape rule's case, shared by
    :func:`collision_mask` and the planner's fallback.
    """
    if not len(scene.people_positions):
        return None
    distances = np.hypot(*scene.people_positions.T)
    nearest = int(np.argmin(distances))
    return nearest if distances[nearest] < params.robot_radius + params.person_radius + params.person_margin else None


def collision_mask(rollout: Rollout, scene: Scene, params: ObjectiveParams, include_people: bool = True,
                   clearance: tuple[np.ndarray, float] | None = None) -> np.ndarray:
    """Trajectories that collide within the horizon, bool (N,).

    A trajectory collides when any pose comes closer than ``r + margin`` to a scan point, or (with
    ``include_people``) closer than ``r + person_radius + person_margin`` to a person predicted at constant
    velocity (up to ``people_horizon``). Escape rule: when the current pose already violates a threshold,
    that threshold becomes the current distance minus 1 mm (moving away or along stays allowed, coming
    closer does not); for people, whose tracked distance is noisy, a trajectory must also end at least
    :data:`PERSON_ESCAPE_GAIN` farther from the nearest person than now (only moving away is allowed).

    Args:
        rollout: The trajectories.
        scene: The scene.
        params: Objective constants.
        include_people: Also check predicted people.
        clearance: Precomputed :func:`scan_clearance` result.

    Returns:
        bool (N,): True = collides (invalid).
    """
    per_pose, current = clearance if clearance is not None else scan_clearance(rollout, scene, params)
    threshold = _escape_threshold(params.robot_radius + params.margin, current)
    hit = np.min(per_pose, axis=1) < threshold
    if include_people and len(scene.people_positions):
        now = float(np.min(np.hypot(*scene.people_positions.T)))
        p_threshold = _escape_threshold(params.robot_radius + params.person_radius + params.person_margin, now)
        d2 = people_sq_distance(rollout, scene)[:, rollout.times <= params.people_horizon + 1e-9]
        if d2.size:
            hit |= np.min(d2, axis=(1, 2)) < np.sign(p_threshold) * p_threshold**2
        inside = person_inside_threshold(scene, params)
        if inside is not None:  # only moving away from that person is allowed
            hit |= np.hypot(*(rollout.end[:, :2] - scene.people_positions[inside]).T) < now + PERSON_ESCAPE_GAIN
    return hit


def obstacle_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``obstacle``: :func:`obstacle_cost_from_clearance` of ``d = min_t`` scan clearance [1/m].

    0 when the trajectory's gap to every scan point stays beyond ``d_inf``; the collision mask is
    :func:`collision_mask`.
    """
    per_pose, _ = scan_clearance(rollout, scene, params)
    return obstacle_cost_from_clearance(per_pose.min(axis=1), params)


def personal_space_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``personal_space``: mean over time of the summed asymmetric Gaussians of the predicted people.

    For person j at ``q_j(t)`` with speed ``s_j`` and heading ``h_j = atan2(v_j)``, the robot's offset
    ``x - q_j(t)`` in the person's frame is ``(a, b)`` (a along the heading). The Gaussian is
    ``exp(-(a^2 / (2 sigma_a^2) + b^2 / (2 sigma_0^2)))`` with ``sigma_a = sigma_0 + k_s s_j`` in front
    (``a > 0``) and ``sigma_0`` behind; below ``ps_heading_min_speed`` it is the symmetric ``sigma_0``
    one. With the cutoff ``G' = max(0, G - c) / (1 - c)``, ``c = (1/T) sum_t sum_j G'_j(x_t)`` (unitless, 0..P).
    """
    if len(scene.people_positions) == 0:
        return _zeros(rollout)
    vel = scene.people_velocities
    speed = np.hypot(vel[:, 0], vel[:, 1])
    moving = speed >= params.ps_heading_min_speed
    heading = np.where(moving[:, None], vel / np.maximum(speed, 1e-12)[:, None], np.array([1.0, 0.0]))  # (P, 2)
    dx, dy, d2 = people_offsets(rollout, scene)
    along = dx * heading[:, 0].astype(np.float32)
    along += dy * heading[:, 1].astype(np.float32)  # (N, T, P): a
    # a^2 / sigma_a^2 + b^2 / sigma_0^2 = d^2 / sigma_0^2 + a^2 (1 / sigma_a^2 - 1 / sigma_0^2), b^2 = d^2 - a^2
    inv0 = 1.0 / params.ps_sigma**2
    sigma_front = params.ps_sigma + params.ps_speed_gain * np.where(moving, speed, 0.0)
    front_coef = (-0.5 * (1.0 / sigma_front**2 - inv0)).astype(np.float32)  # (P,), >= 0
    front = along > 0
    along *= along
    along *= front_coef
    along *= front  # only in front of the person
    expo = d2 * np.float32(-0.5 * inv0)
    expo += along
    g = np.exp(expo, out=expo)
    g -= np.float32(params.ps_cutoff)
    np.maximum(g, 0.0, out=g)
    return g.sum(axis=2, dtype=np.float64).mean(axis=1) / (1.0 - params.ps_cutoff)


def zone_occupancy(points: np.ndarray, zones: list[np.ndarray], params: ObjectiveParams) -> np.ndarray:
    """Soft occupancy (Q,) in [0, 1] of robot centres ``points`` (Q, 2) in the union of activity zones.

    Per zone: ``s = clip(1 - (d_out - r) / m_z, 0, 1)`` with ``d_out`` the distance to the polygon
    (0 inside): 1 when the robot's body touches the zone, fading to 0 at ``m_z`` beyond; the maximum
    over zones.
    """
    occ = np.zeros(len(points))
    reach = params.robot_radius + params.zone_margin
    for zone in zones:  # a handful of polygons; every point at once per zone
        lo, hi = zone.min(axis=0) - reach, zone.max(axis=0) + reach
        near = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))  # others are farther than reach
        if near.size == 0:
            continue
        pts = points[near]
        inside = points_in_polygon(pts, zone)
        edges = np.stack([zone, np.roll(zone, -1, axis=0)], axis=1)
        d_out = np.where(inside, 0.0, point_segment_distance(pts, edges).min(axis=1))
        occ[near] = np.maximum(occ[near], np.clip(1.0 - (d_out - params.robot_radius) / params.zone_margin, 0.0, 1.0))
    return occ


def activity_space_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``activity_space``: soft time [s] spent in activity zones, ``c = dt sum_t occ(x_t)``.

    ``occ`` is :func:`zone_occupancy` (the robot's body inside a zone counts 1, a soft margin ``m_z``).
    """
    if not scene.activity_zones:
        return _zeros(rollout)
    n, t = rollout.poses.shape[:2]
    occ = zone_occupancy(rollout.xy.reshape(-1, 2), scene.activity_zones, params).reshape(n, t)
    return rollout.dt * occ.sum(axis=1)


def right_side_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``right_side``: distance [m] of the trajectory's end left of the middle of the corridor's right half.

    With corridor direction ``phi``, left normal ``n = (-sin phi, cos phi)``, robot offset ``o`` and width
    ``w``, a point's lateral position is ``l(x) = o + x . n`` (positive left of the centre line) and
    ``c = max(0, l(x_T) + s)`` with the target shift ``s = (w / 4) clip((|g| - 0.5) / 2.5, 0, 1)``: the
    middle of the right half, easing to the centre line within 3 m of the goal ``g`` (a goal on the
    centre line must stay reachable). Scoring the end pose (not the mean over the horizon) makes every
    trajectory that gets there by the end of the horizon equally good (cost 0), so that the goal decides
    among them instead of the planner turning to the right as hard as it can.
    """
    if scene.corridor is None:
        return _zeros(rollout)
    offset, phi, width = scene.corridor
    end = rollout.end
    lateral = offset - np.sin(phi) * end[:, 0] + np.cos(phi) * end[:, 1]
    shift = 0.25 * width * float(np.clip((np.linalg.norm(scene.goal) - 0.5) / 2.5, 0.0, 1.0))
    return np.maximum(0.0, lateral + shift)


def o_space_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``o_space``: penetration-time [m s] into groups' O-spaces.

    ``c = dt sum_t sum_g max(0, R_g - tau - |x_t - c_g|)``: the robot's centre may reach the circle
    (where members and the join slot are) and ``tau`` inside it for free.
    """
    if not scene.groups:
        return _zeros(rollout)
    centers = np.stack([g.center for g in scene.groups])  # (G, 2)
    radii = np.array([g.radius for g in scene.groups])
    rel = rollout.xy[:, :, None, :] - centers[None, None]
    dist = np.sqrt(np.einsum("ntgd,ntgd->ntg", rel, rel))
    return rollout.dt * np.maximum(0.0, radii - params.o_space_tolerance - dist).sum(axis=(1, 2))


def social_goal_cost(rollout: Rollout, scene: Scene, params: ObjectiveParams) -> np.ndarray:
    """``social_goal``: :func:`pose_error` of the end pose to ``Scene.social_goal`` (x, y, yaw) [m]."""
    if scene.social_goal is None:
        return _zeros(rollout)
    return pose_error(rollout.end, scene.social_goal[:2], float(scene.social_goal[2]), params)


#: Every objective the planner knows, by name.
OBJECTIVES: dict[str, Objective] = {
    o.name: o
    for o in (
        Objective("goal", goal_cost, "m",
                  "end pose distance + heading error to the (social) goal; earliest entry for a goal passed through"),
        Objective("path", path_cost, "m", "end point distance from the straight segment robot -> goal"),
        Objective("obstacle", obstacle_cost, "1/m", "inverse gap to the nearest scan point along the trajectory"),
        Objective("personal_space", personal_space_cost, "1", "asymmetric Gaussians of predicted people"),
        Objective("activity_space", activity_space_cost, "s", "soft time inside activity zones"),
        Objective("right_side", right_side_cost, "m", "distance left of the right lane's middle"),
        Objective("o_space", o_space_cost, "m s", "penetration into groups' O-space circles"),
        Objective("social_goal", social_goal_cost, "m", "end pose error to the social goal pose"),
    )
}


def validate_objective_names(names: object) -> tuple[str, ...]:
    """Check objective names against :data:`OBJECTIVES`.

    Raises:
        ValueError: On an unknown or duplicated name.
    """
    names = tuple(names)  # type: ignore[arg-type]
    unknown = [n for n in names if n not in OBJECTIVES]
    if unknown:
        raise ValueError(f"unknown objective(s) {unknown}; known: {sorted(OBJECTIVES)}")
    if len(set(names)) != len(names):
        raise ValueError(f"duplicated objective names in {names}")
    return names
