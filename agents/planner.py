"""Sampling local planner (docs/architecture.md, "PaCcET and the planner"): window -> arcs -> objectives -> rank.

The planner works from a :class:`~usan_gym.agents.scene.Scene` alone (numpy and scipy, no simulator).
One decision:

1. Window ``[v_lo, v_hi] x [w_lo, w_hi]`` = ``limits.dynamic_window(v, omega)`` around the current
   velocity, sampled on a ``v_samples x w_samples`` grid (``linspace``; the sample nearest to 0 of an
   axis whose range contains 0 is set to exactly 0, so that straight driving and stopping are candidates).
2. Each sample (v, omega) is rolled out as an exact constant-velocity arc from the origin,
   ``yaw(t) = omega t``, ``x(t) = v t sinc(omega t)``, ``y(t) = v t (omega t / 2) sinc^2(omega t / 2)``
   (``sinc(a) = sin(a) / a``), at ``t = dt, ..., T dt`` with ``T = round(horizon / dt)``: (N, T, 3).
3. The chosen objectives (plus ``obstacle``, always) are evaluated on all samples; colliding samples
   (:func:`~usan_gym.agents.objectives.collision_mask`) are dropped.
4. The valid rows are scored with :func:`~usan_gym.agents.paccet.paccet_scores` (or the min-max
   normalized weighted sum); the minimum wins; ties (within 1e-9, relative) go to Pareto-front samples
   first (PaCcET also gives 1 to dominated points on the dominated region's boundary), then to the
   larger v, then the smaller |omega|, then the lower sample index.
5. No valid sample: the fallback stops (the reachable v nearest 0) and turns towards the target
   (desired rate ``clip(bearing / limits.dt, -omega_max, omega_max)``, clipped to the window) if that
   arc is collision-free, else it also brakes the turn (the reachable omega nearest 0).

One :class:`TrajectoryPlanner` serves both local planners: the USAN agent ranks with PaCcET
(``method="paccet"``), the traditional ROS base_local_planner / DWA baseline (:mod:`usan_gym.agents.dwa`)
with ``objectives=("goal", "path", "obstacle")``, ``method="weighted_sum"`` and its weights, and
``predict_people=False`` (people are then only what the laser sees of them).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from usan_gym.agents.objectives import (
    OBJECTIVES,
    ObjectiveParams,
    Rollout,
    collision_mask,
    navigation_target,
    obstacle_cost_from_clearance,
    person_inside_threshold,
    scan_clearance,
    validate_objective_names,
)
from usan_gym.agents.paccet import paccet_rank, pareto_front_mask, weighted_sum_scores
from usan_gym.agents.scene import Scene
from usan_gym.types import RobotLimits

Method = Literal["paccet", "weighted_sum"]
_TIE_RTOL = 1e-9

#: Resolution of each objective before ranking (its unit; 0 = exact). PaCcET normalizes every
#: objective by the Pareto front's range, so a difference of a millimetre in ``right_side`` would weigh
#: as much as metres of progress; rounding down to what matters lets the next objective decide ties.
DEFAULT_RESOLUTION: dict[str, float] = {
    "goal": 0.0, "path": 0.05, "obstacle": 0.05, "personal_space": 0.01, "activity_space": 0.05,
    "right_side": 0.05, "o_space": 0.02, "social_goal": 0.0,
}


@dataclass(frozen=True)
class PlanRecord:
    """The result of one planning cycle (everything needed to plot or audit it).

    Attributes:
        v: Chosen forward speed [m/s].
        omega: Chosen angular speed [rad/s].
        action: (2,) float32 normalized action (``limits.normalize(v, omega)``).
        index: Index of the chosen sample, -1 for the fallback.
        samples: (N, 2) sampled (v, omega).
        trajectories: (N, T, 3) rolled-out poses, robot frame.
        objective_names: Names of the objective columns (``obstacle`` included).
        objectives: (N, k) objective values.
        valid: (N,) bool, True = collision-free.
        scores: (N,) scores of the valid samples, +inf for invalid ones.
        fallback: True when no sample was valid and the safe fallback was used.
    """

    v: float
    omega: float
    action: np.ndarray
    index: int
    samples: np.ndarray
    trajectories: np.ndarray
    objective_names: tuple[str, ...]
    objectives: np.ndarray
    valid: np.ndarray
    scores: np.ndarray
    fallback: bool


def rollout_arcs(samples: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Exact constant-(v, omega) arcs from the origin facing +x.

    ``yaw = omega t``, ``x = v t sinc(omega t)``, ``y = v t (omega t / 2) sinc^2(omega t / 2)``, which is
    ``(v / omega) (sin(omega t), 1 - cos(omega t))`` without the division (exact and stable at omega = 0).

    Args:
        samples: (N, 2) (v [m/s], omega [rad/s]).
        times: (T,) times [s].

    Returns:
        (N, T, 3) poses (x [m], y [m], yaw [rad]).
    """
    v, w = samples[:, 0, None], samples[:, 1, None]
    t = np.asarray(times, dtype=np.float64)[None, :]
    a = w * t
    s = v * t
    x = s * np.sinc(a / np.pi)
    y = s * (0.5 * a) * np.sinc(a / (2.0 * np.pi)) ** 2
    return np.stack([x, y, a], axis=-1)


def _axis_samples(lo: float, hi: float, n: int) -> np.ndarray:
    """``linspace(lo, hi, n)`` with the sample nearest to 0 snapped to 0 when ``lo <= 0 <= hi``."""
    values = np.linspace(lo, hi, n)
    if lo <= 0.0 <= hi:
        values[np.argmin(np.abs(values))] = 0.0
    return values


class TrajectoryPlanner:
    """Dynamic-window sampling planner; the samples are ranked by PaCcET or a weighted sum (``plan``'s ``method``).

    Args:
        limits: Robot velocity / acceleration limits (shared with the env).
        v_samples: Number of forward speed samples.
        w_samples: Number of angular speed samples.
        horizon: Simulated time [s].
        dt: Simulation step [s].
        margin: Collision margin [m] beyond the robot radius.
        params: Objective constants (robot radius and margin are taken from ``limits`` and ``margin``).
        predict_people: Also treat people predicted at constant velocity as obstacles in the collision
            mask (the laser already sees their current legs).
        allow_reverse: Sample negative speeds too. With False the window's lower speed becomes
            ``max(v_lo, min(0, v_hi))`` (the laser does not see behind the robot).
    """

    def __init__(self, limits: RobotLimits | None = None, v_samples: int = 20, w_samples: int = 20,
                 horizon: float = 1.7, dt: float = 0.1, margin: float = 0.05,
                 params: ObjectiveParams | None = None, predict_people: bool = True,
                 allow_reverse: bool = True, resolution: Mapping[str, float] | None = None) -> None:
        if v_samples < 1 or w_samples < 1:
            raise ValueError(f"need at least one sample per axis, got {v_samples} x {w_samples}")
        if not (dt > 0 and horizon >= dt):
            raise ValueError(f"need dt > 0 and horizon >= dt, got dt={dt}, horizon={horizon}")
        if not margin >= 0:
            raise ValueError(f"margin must be non-negative, got {margin}")
        self.limits = limits or RobotLimits()
        self.v_samples, self.w_samples = int(v_samples), int(w_samples)
        self.horizon, self.dt, self.margin = float(horizon), float(dt), float(margin)
        self.params = replace(params or ObjectiveParams(), robot_radius=self.limits.radius, margin=self.margin)
        self.predict_people = bool(predict_people)
        self.allow_reverse = bool(allow_reverse)
        self.resolution = {**DEFAULT_RESOLUTION, **(resolution or {})}
        if any(not r >= 0 for r in self.resolution.values()):
            raise ValueError(f"resolutions must be non-negative, got {self.resolution}")
        self.times = self.dt * np.arange(1, int(round(self.horizon / self.dt)) + 1)

    def window(self, v: float, omega: float) -> tuple[float, float, float, float]:
        """The sampled window (v_lo, v_hi, w_lo, w_hi): the dynamic window, without reverse if so configured."""
        v_lo, v_hi, w_lo, w_hi = self.limits.dynamic_window(v, omega)
        if not self.allow_reverse:
            v_lo = max(v_lo, min(0.0, v_hi))
        return v_lo, v_hi, w_lo, w_hi

    def sample_window(self, v: float, omega: float) -> np.ndarray:
        """Grid samples (N, 2) of (v [m/s], omega [rad/s]) in the dynamic window, v-major order."""
        v_lo, v_hi, w_lo, w_hi = self.window(v, omega)
        vs = _axis_samples(v_lo, v_hi, self.v_samples)
        ws = _axis_samples(w_lo, w_hi, self.w_samples)
        grid_v, grid_w = np.meshgrid(vs, ws, indexing="ij")
        return np.stack([grid_v.ravel(), grid_w.ravel()], axis=1)

    def rollout(self, samples: np.ndarray) -> Rollout:
        """Roll out samples (N, 2) as exact arcs over the horizon."""
        return Rollout(samples=samples, poses=rollout_arcs(samples, self.times), times=self.times, dt=self.dt)

    def _current_velocity(self, velocity: Sequence[float] | np.ndarray) -> tuple[float, float]:
        vel = np.asarray(velocity, dtype=np.float64).reshape(-1)
        if vel.shape != (2,) or not np.all(np.isfinite(vel)):
            raise ValueError(f"velocity must be two finite numbers (v, omega), got {velocity!r}")
        lim = self.limits
        return float(np.clip(vel[0], lim.v_min, lim.v_max)), float(np.clip(vel[1], -lim.omega_max, lim.omega_max))

    def plan(self, scene: Scene, velocity: Sequence[float] | np.ndarray, objectives: Sequence[str] = ("goal",),
             weights: Mapping[str, float] | None = None, method: Method = "paccet") -> PlanRecord:
        """Choose (v, omega) for the next control period.

        Args:
            scene: What the planner knows (robot frame).
            velocity: Current (v [m/s], omega [rad/s]).
            objectives: Objective names from :data:`~usan_gym.agents.objectives.OBJECTIVES`;
                ``obstacle`` is added when missing (collision avoidance is always on).
            weights: Per-objective weights (missing names weigh 1).
            method: ``"paccet"`` or ``"weighted_sum"`` (min-max normalized).

        Returns:
            The :class:`PlanRecord` (never NaN).

        Raises:
            ValueError: On unknown objectives / method, bad weights or a bad velocity.
        """
        if method not in ("paccet", "weighted_sum"):
            raise ValueError(f"method must be 'paccet' or 'weighted_sum', got {method!r}")
        names = validate_objective_names(objectives)
        if "obstacle" not in names:
            names = (*names, "obstacle")
        weights = dict(weights or {})
        unknown = sorted(set(weights) - set(OBJECTIVES))
        if unknown:
            raise ValueError(f"weights for unknown objectives {unknown}")
        w = np.array([float(weights.get(n, 1.0)) for n in names])

        v0, w0 = self._current_velocity(velocity)
        samples = self.sample_window(v0, w0)
        rollout = self.rollout(samples)
        clearance = scan_clearance(rollout, scene, self.params)
        valid = ~collision_mask(rollout, scene, self.params, self.predict_people, clearance)
        columns = [
            obstacle_cost_from_clearance(clearance[0].min(axis=1), self.params) if n == "obstacle"
            else OBJECTIVES[n](rollout, scene, self.params)
            for n in names
        ]
        matrix = np.nan_to_num(np.stack(columns, axis=1), nan=1e12, posinf=1e12, neginf=-1e12)
        scores = np.full(len(samples), np.inf)
        if not np.any(valid):
            v, omega = self._fallback(scene, rollout, v0, w0)
            return self._record(v, omega, -1, rollout, names, matrix, valid, scores, True)
        rows = np.flatnonzero(valid)
        ranked = self._quantize(matrix[rows], names)
        if method == "paccet":
            scores[rows], on_front = paccet_rank(ranked, w)
        else:
            scores[rows] = weighted_sum_scores(ranked, w)
            on_front = pareto_front_mask(ranked)
        index = self._pick(samples, scores, rows, on_front)
        v, omega = float(samples[index, 0]), float(samples[index, 1])
        return self._record(v, omega, index, rollout, names, matrix, valid, scores, False)

    def _quantize(self, matrix: np.ndarray, names: Sequence[str]) -> np.ndarray:
        """Round each column down to its resolution (``floor(x / r) r``; exact where r = 0)."""
        res = np.array([self.resolution.get(n, 0.0) for n in names])
        coarse = res > 0
        out = matrix.copy()
        out[:, coarse] = np.floor(matrix[:, coarse] / res[coarse] + 1e-9) * res[coarse]
        return out

    @staticmethod
    def _pick(samples: np.ndarray, scores: np.ndarray, rows: np.ndarray, on_front: np.ndarray) -> int:
        """Lowest score among the Pareto-front samples; ties (1e-9 relative) -> larger v, smaller |omega|, index.

        A dominated sample is never chosen: with unequal weights PaCcET can score a dominated point
        below every front point (its transformed vector leans on low-weight objectives), and picking
        it would give up something for nothing.
        """
        rows = rows[on_front] if np.any(on_front) else rows
        best = float(np.min(scores[rows]))
        tied = rows[scores[rows] <= best + _TIE_RTOL * max(1.0, abs(best))]
        order = np.lexsort((tied, np.abs(samples[tied, 1]), -samples[tied, 0]))
        return int(tied[order[0]])

    def _fallback(self, scene: Scene, rollout: Rollout, v0: float, w0: float) -> tuple[float, float]:
        """Stop (reachable v nearest 0) and turn if that arc is free, else brake.

        The turn faces the target, or, when the robot already is inside a person's collision threshold,
        away from the nearest person, so that the next cycle can drive clear (only moving away is
        allowed there, :func:`~usan_gym.agents.objectives.collision_mask`). A turn on the spot cannot
        touch a person (the footprint is a disc), so people are checked only while the robot still rolls.
        """
        v_lo, v_hi, w_lo, w_hi = self.limits.dynamic_window(v0, w0)
        v = float(np.clip(0.0, v_lo, v_hi))  # braking is always allowed, whatever allow_reverse says
        target, _ = navigation_target(scene)
        bearing = float(np.arctan2(target[1], target[0])) if np.hypot(*target) > 1e-9 else 0.0
        inside = person_inside_threshold(scene, self.params) if self.predict_people else None
        if inside is not None:
            nearest = scene.people_positions[inside]
            bearing = float(np.arctan2(-nearest[1], -nearest[0]))
        turn = float(np.clip(np.clip(bearing / self.limits.dt, -self.limits.omega_max, self.limits.omega_max),
                             w_lo, w_hi))
        brake = float(np.clip(0.0, w_lo, w_hi))
        candidates = np.array([[v, turn], [v, brake]])
        free = ~collision_mask(self.rollout(candidates), scene, self.params, self.predict_people and abs(v) > 1e-9)
        return (v, turn) if free[0] and turn != brake else (v, brake)

    def _record(self, v: float, omega: float, index: int, rollout: Rollout, names: tuple[str, ...],
                matrix: np.ndarray, valid: np.ndarray, scores: np.ndarray, fallback: bool) -> PlanRecord:
        return PlanRecord(
            v=v, omega=omega, action=self.limits.normalize(v, omega), index=index, samples=rollout.samples,
            trajectories=rollout.poses, objective_names=names, objectives=matrix, valid=valid, scores=scores,
            fallback=fallback,
        )
