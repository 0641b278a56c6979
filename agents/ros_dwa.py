"""The ROS navigation stack baseline (docs/architecture.md, "Baselines"): costmap + navfn + dwa_local_planner.

What ROS users run as ``move_base`` with ``navfn`` and ``dwa_local_planner``, from observations only:

1. the rolling costmap from the laser with costmap_2d's inflation (:mod:`usan_gym.agents.costmap`; no
   static map: the env gives no ``map`` observation), plus, for ``social_dwa``, the proxemic and passing
   layers of ``social_navigation_layers`` (:mod:`usan_gym.agents.social_layers`);
2. the global plan: navfn's Dijkstra (:mod:`usan_gym.agents.navfn`), replanned every ``replan_every``
   control steps (1 s) and held in the odometry frame in between; a goal outside the window is planned
   to (the window being the only map) through the window's point on the straight line to it, 0.3 m in
   (:func:`window_goal`);
3. DWA with dwa_local_planner's critics and defaults (``dwa_planner.cpp``: each map-grid critic's
   scale is ``resolution * bias`` on a distance counted in cells, i.e. ``bias`` per metre):
   ``path_distance_bias`` 32 x (distance of the trajectory's end to the plan) + the same bias x
   (distance of its forward point, ``forward_point_distance`` 0.325 m ahead along the end heading, to
   the plan shifted as far forward along its own heading: the alignment critic, off within that
   distance of the goal) + ``goal_distance_bias`` 24 x (distance of the end to the local goal along
   the plan, and of the forward point to the shifted plan's end: the goal and goal-front critics)
   + ``occdist_scale`` 0.01 x (the maximum costmap cost along the trajectory; ``obstacle_cost_function``:
   trajectories through inscribed / lethal cells are dropped);
   ``sim_time`` 1.7 s; the sampler and arcs are :class:`~usan_gym.agents.planner.TrajectoryPlanner`'s.
   MapGrid's 4-connected cell distances are taken as Euclidean distances to the plan's cells.

Defined behaviour on bad input (``step_trace()["status"]``): ``"no_path"`` (the goal on an obstacle,
e.g. a person standing on it, or unreachable): stop; ``"no_valid_trajectory"``: stop and turn towards
the plan (move_base's rotate recovery); ``"goal_reached"`` (within ``xy_goal_tolerance``): stop.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from usan_gym.agent import BaseAgent, SensorSpec
from usan_gym.agents.costmap import INSCRIBED_INFLATED_OBSTACLE, Costmap, CostmapParams
from usan_gym.agents.dwa import JoinGoal, LiteralGoal
from usan_gym.agents.localization import integrate_odometry
from usan_gym.agents.navfn import plan_path
from usan_gym.agents.perception import tracked_people
from usan_gym.agents.planner import TrajectoryPlanner
from usan_gym.agents.scene import scan_to_points
from usan_gym.geometry import frame_to_world, world_to_frame
from usan_gym.types import RobotLimits

#: A costmap layer: (costmap, people positions (P, 2), velocities (P, 2)) -> costs (n, n).
Layer = Callable[[Costmap, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class DwaParams:
    """dwa_local_planner's defaults (and move_base's replanning, 1 Hz as ``planner_frequency``).

    Attributes:
        path_distance_bias: Weight per metre of distance to the plan.
        goal_distance_bias: Weight per metre of distance to the local goal.
        occdist_scale: Weight per unit of costmap cost.
        forward_point_distance: The alignment point ahead of the robot [m].
        sim_time: Rollout horizon [s].
        xy_goal_tolerance: Goal reached within this [m].
        replan_every: Control steps between global plans.
    """

    path_distance_bias: float = 32.0
    goal_distance_bias: float = 24.0
    occdist_scale: float = 0.01
    forward_point_distance: float = 0.325
    sim_time: float = 1.7
    xy_goal_tolerance: float = 0.1
    replan_every: int = 10


def distance_along(points: np.ndarray, plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances of points (N, 2) to the plan (K, 2): to its nearest cell, and to its end along it [m]."""
    d = np.linalg.norm(points[:, None, :] - plan[None, :, :], axis=2)
    nearest = np.argmin(d, axis=1)
    step = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(plan, axis=0), axis=1))])
    to_plan = d[np.arange(len(points)), nearest]
    return to_plan, to_plan + step[-1] - step[nearest]


def window_goal(goal: np.ndarray, costmap: Costmap, inset: float = 0.3) -> np.ndarray:
    """What navfn is asked for: the goal itself when inside the window, else a free point near the border.

    A goal beyond the window is projected along the straight line onto the window, ``inset`` [m] inside
    its border; when that cell is inscribed / lethal (a wall), the nearest passable cell to it is taken.
    A goal inside the window is returned as it is (on an obstacle, navfn then reports no path).
    """
    half = 0.5 * costmap.params.size - inset
    scale = float(np.max(np.abs(goal))) / half
    if scale <= 1.0:
        return goal
    target = goal / scale
    if costmap.cost_at(target) < INSCRIBED_INFLATED_OBSTACLE:
        return target
    centres = costmap.cell_centres()
    free = costmap.costs < INSCRIBED_INFLATED_OBSTACLE
    if not np.any(free):
        return target
    candidates = centres[free]
    return candidates[int(np.argmin(np.linalg.norm(candidates - target, axis=1)))]


class RosDwaAgent(BaseAgent):
    """The ROS stack baseline (see the module docstring).

    Args:
        limits: The robot's limits (shared with the env).
        sensors: The robot's sensor geometry.
        goal_source: Where to go (default: :class:`~usan_gym.agents.dwa.LiteralGoal`; the runner's
            ``ros_dwa`` and ``social_dwa`` rows use :class:`~usan_gym.agents.dwa.JoinGoal`).
        layers: Extra costmap layers (``social_dwa``: the proxemic and passing layers).
        params: dwa_local_planner's constants.
        costmap: The costmap's geometry (default: 10 x 10 m at 0.05 m, the robot's radius inscribed).
    """

    def __init__(self, limits: RobotLimits | None = None, sensors: SensorSpec | None = None,
                 goal_source: LiteralGoal | JoinGoal | None = None, layers: tuple[Layer, ...] = (),
                 params: DwaParams | None = None, costmap: CostmapParams | None = None) -> None:
        self.limits = limits or RobotLimits()
        self.sensors = sensors or SensorSpec()
        self.params = params or DwaParams()
        self.costmap_params = costmap or CostmapParams(inscribed_radius=self.limits.radius)
        self.goal_source = goal_source or LiteralGoal()
        self.layers = tuple(layers)
        self.planner = TrajectoryPlanner(self.limits, horizon=self.params.sim_time, allow_reverse=False)
        self.reset()

    def reset(self) -> None:
        """Forget the episode: odometry, the held plan, the goal source's held goal, the trace."""
        self.goal_source.reset()
        self._odom = np.zeros(3)
        self._plan_odom: np.ndarray | None = None
        self._step = 0
        self._last: dict[str, Any] = {}

    def step_trace(self) -> dict[str, Any]:
        """The last decision: ``status`` ("ok", "no_path", "no_valid_trajectory", "goal_reached"), ms."""
        return dict(self._last)

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision: the normalized action (2,) float32 and the unchanged ``state``."""
        velocity = np.asarray(observation["velocity"], dtype=np.float64)
        if self._step > 0:
            self._odom = integrate_odometry(self._odom, float(velocity[0]), float(velocity[1]), self.sensors.dt)
        goal = np.asarray(self.goal_source(observation, self._odom), dtype=np.float64)
        costmap = self._costmap(observation)
        v, omega, status = self._decide(costmap, goal, velocity)
        self._last = {"status": status}
        self._step += 1
        return np.asarray(self.limits.normalize(v, omega), dtype=np.float32), state

    def _costmap(self, observation: Mapping[str, np.ndarray]) -> Costmap:
        scan = np.asarray(observation["scan"], dtype=np.float64)
        costmap = Costmap.from_scan(scan_to_points(scan, self.sensors.scan_fov, self.sensors.scan_range),
                                    self.costmap_params)
        if self.layers:
            people, velocities = tracked_people(observation)
            for layer in self.layers:  # a handful of costmap layers, not samples
                costmap.add(layer(costmap, people, velocities))
        return costmap

    def _global_plan(self, costmap: Costmap, goal: np.ndarray) -> np.ndarray | None:
        """The plan in the robot frame: replanned every ``replan_every`` steps, else the held one."""
        if self._plan_odom is None or self._step % self.params.replan_every == 0:
            plan = plan_path(costmap, np.zeros(2), window_goal(goal, costmap))
            self._plan_odom = None if plan is None else frame_to_world(plan, self._odom)
        if self._plan_odom is None:
            return None
        plan = world_to_frame(self._plan_odom, self._odom)
        ahead = int(np.argmin(np.linalg.norm(plan, axis=1)))  # prune what the robot has passed
        return plan[ahead:]

    def _decide(self, costmap: Costmap, goal: np.ndarray, velocity: np.ndarray) -> tuple[float, float, str]:
        """(v, omega, status) for this cycle."""
        v_lo, v_hi, w_lo, w_hi = self.limits.dynamic_window(float(velocity[0]), float(velocity[1]))
        stop = float(np.clip(0.0, v_lo, v_hi))
        if np.hypot(*goal) <= self.params.xy_goal_tolerance:
            return stop, float(np.clip(0.0, w_lo, w_hi)), "goal_reached"
        plan = self._global_plan(costmap, goal)
        if plan is None or len(plan) < 2:
            self._plan_odom = None
            return stop, float(np.clip(0.0, w_lo, w_hi)), "no_path"
        samples = self.planner.sample_window(float(velocity[0]), float(velocity[1]))
        costs = self.trajectory_costs(costmap, plan, self.planner.rollout(samples).poses, np.hypot(*goal))
        if not np.any(np.isfinite(costs)):
            ahead = plan[min(len(plan) - 1, 10)]
            turn = np.clip(np.arctan2(ahead[1], ahead[0]) / self.limits.dt, -self.limits.omega_max,
                           self.limits.omega_max)
            return stop, float(np.clip(turn, w_lo, w_hi)), "no_valid_trajectory"
        best = int(np.argmin(costs))
        return float(samples[best, 0]), float(samples[best, 1]), "ok"

    def trajectory_costs(self, costmap: Costmap, plan: np.ndarray, poses: np.ndarray,
                         goal_distance: float) -> np.ndarray:
        """dwa_local_planner's total cost (N,) of rolled-out poses (N, T, 3); +inf = through an obstacle."""
        p = self.params
        along = costmap.cost_at(poses[..., :2]).astype(np.float64)
        end = poses[:, -1, :2]
        nose = end + p.forward_point_distance * np.stack([np.cos(poses[:, -1, 2]), np.sin(poses[:, -1, 2])], axis=1)
        tangent = np.gradient(plan, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
        path_end, goal_end = distance_along(end, plan)
        # The forward point is scored against the plan shifted forward_point_distance along its heading
        # (dwa_planner.cpp's front_global_plan), its end then lying that far beyond the goal.
        path_nose, goal_nose = distance_along(nose, plan + p.forward_point_distance * tangent)
        align = 0.0 if goal_distance <= p.forward_point_distance else 1.0
        cost = (p.path_distance_bias * (path_end + align * path_nose) + p.goal_distance_bias * (goal_end + goal_nose)
                + p.occdist_scale * along.max(axis=1))
        return np.where(np.all(along < INSCRIBED_INFLATED_OBSTACLE, axis=1), cost, np.inf)
