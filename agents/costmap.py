"""A rolling-window costmap from the laser, as ROS costmap_2d's local costmap (docs/architecture.md, "Baselines").

What ROS navigation users run as the local costmap (``rolling_window: true``, ``width: 10``,
``height: 10``, ``resolution: 0.05``, an obstacle layer fed by the laser, an ``inflation_layer``), built
from the observations only:

* **No static map.** The env gives no ``map`` observation (the robot sees a laser scan, tracked people,
  a camera and the goal), so there is no static layer; the one costmap is the rolling window round the
  robot, rebuilt from the current scan each cycle (an obstacle layer whose observations persist for one
  cycle; ``track_unknown_space: false``, so unseen cells are free, as in costmap_2d's default).
* **Obstacle layer:** every laser return inside the window marks its cell ``LETHAL`` (254).
* **Inflation layer** (costmap_2d ``inflation_layer.cpp``, ``computeCost``): with ``d`` the Euclidean
  distance [m] of a cell to the nearest lethal cell (``scipy.ndimage.distance_transform_edt`` times the
  resolution): 254 at ``d = 0``, ``INSCRIBED`` 253 for ``d <= inscribed_radius`` (the robot radius: the
  robot's centre there means its disc touches an obstacle), ``252 exp(-cost_scaling_factor (d -
  inscribed_radius))`` up to ``inflation_radius`` (0.55 m, costmap_2d's default), 0 beyond;
  ``cost_scaling_factor`` is 10 (costmap_2d's default).

The grid is robot-centred, robot frame (x forward, y left): cell ``(i, j)`` (row i along y, column j along
x) has its centre at ``origin + resolution (j + 0.5, i + 0.5)`` with ``origin = -size / 2 (1, 1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: costmap_2d's cost values.
LETHAL_OBSTACLE = 254
INSCRIBED_INFLATED_OBSTACLE = 253
FREE_SPACE = 0


@dataclass(frozen=True)
class CostmapParams:
    """The costmap's geometry and inflation (costmap_2d's names and defaults, the robot's radius).

    Attributes:
        size: Window side [m] (the local costmap's ``width`` = ``height``).
        resolution: Cell side [m].
        inscribed_radius: Robot radius [m].
        inflation_radius: Cost is zero beyond this distance from an obstacle [m].
        cost_scaling_factor: Exponential decay rate of the inflated cost [1/m].
    """

    size: float = 10.0
    resolution: float = 0.05
    inscribed_radius: float = 0.26
    inflation_radius: float = 0.55
    cost_scaling_factor: float = 10.0

    def __post_init__(self) -> None:
        if not (self.size > 0 and self.resolution > 0 and self.size >= self.resolution):
            raise ValueError(f"need size >= resolution > 0, got size={self.size}, resolution={self.resolution}")
        if not (0 <= self.inscribed_radius <= self.inflation_radius):
            raise ValueError("need 0 <= inscribed_radius <= inflation_radius, got "
                             f"{self.inscribed_radius}, {self.inflation_radius}")

    @property
    def cells(self) -> int:
        """Cells per side."""
        return int(round(self.size / self.resolution))


def inflate(lethal: np.ndarray, params: CostmapParams) -> np.ndarray:
    """costmap_2d's inflation of a lethal mask (see the module docstring): uint8 costs, same shape.

    Args:
        lethal: (H, W) bool, True = obstacle cell.
        params: Resolution and inflation constants.
    """
    if not np.any(lethal):
        return np.zeros(lethal.shape, dtype=np.uint8)
    # lazy: scipy's submodules cost ~0.2 s to import; loaded on first use
    from scipy.ndimage import distance_transform_edt

    d = distance_transform_edt(~lethal) * params.resolution
    decay = 252.0 * np.exp(-params.cost_scaling_factor * (d - params.inscribed_radius))
    cost = np.where(d <= params.inflation_radius, np.floor(decay), 0.0)
    cost = np.where(d <= params.inscribed_radius, INSCRIBED_INFLATED_OBSTACLE, cost)
    cost = np.where(lethal, LETHAL_OBSTACLE, cost)
    return cost.astype(np.uint8)


class Costmap:
    """A robot-centred cost grid (uint8, costmap_2d's values) with world <-> cell conversions.

    Args:
        costs: (n, n) uint8 costs, row = y index, column = x index.
        params: The window's geometry.
    """

    def __init__(self, costs: np.ndarray, params: CostmapParams) -> None:
        self.costs = costs
        self.params = params
        self.origin = -0.5 * params.cells * params.resolution  # [m], both axes

    @classmethod
    def from_scan(cls, points: np.ndarray, params: CostmapParams | None = None) -> Costmap:
        """The obstacle + inflation layers from laser returns (M, 2) in the robot frame [m]."""
        params = params or CostmapParams()
        n = params.cells
        lethal = np.zeros((n, n), dtype=bool)
        cells, inside = cls._to_cells(np.asarray(points, dtype=np.float64).reshape(-1, 2), params)
        lethal[cells[inside, 1], cells[inside, 0]] = True
        return cls(inflate(lethal, params), params)

    @staticmethod
    def _to_cells(points: np.ndarray, params: CostmapParams) -> tuple[np.ndarray, np.ndarray]:
        origin = -0.5 * params.cells * params.resolution
        cells = np.floor((points - origin) / params.resolution).astype(np.int64)
        inside = np.all((cells >= 0) & (cells < params.cells), axis=-1)
        return cells, inside

    def world_to_cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cells (..., 2) as (column x, row y) of robot-frame points (..., 2) [m], and the inside mask (...)."""
        return self._to_cells(np.asarray(points, dtype=np.float64), self.params)

    def cells_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Centres (..., 2) [m] of cells (..., 2) given as (column x, row y)."""
        return self.origin + (np.asarray(cells, dtype=np.float64) + 0.5) * self.params.resolution

    def cost_at(self, points: np.ndarray) -> np.ndarray:
        """Costs (...) at robot-frame points (..., 2) [m]; points outside the window cost 0 (unknown = free)."""
        cells, inside = self.world_to_cells(points)
        clipped = np.clip(cells, 0, self.params.cells - 1)
        return np.where(inside, self.costs[clipped[..., 1], clipped[..., 0]], FREE_SPACE)

    def contains(self, point: np.ndarray) -> bool:
        """True when the robot-frame point (2,) [m] lies inside the window."""
        return bool(self.world_to_cells(np.asarray(point).reshape(1, 2))[1][0])

    def add(self, layer: np.ndarray) -> None:
        """Combine a layer of costs (n, n) in: costmap_2d's ``updateWithMax`` (lethal cells stay lethal)."""
        layer = np.clip(np.asarray(layer, dtype=np.float64), 0, LETHAL_OBSTACLE).astype(np.uint8)
        self.costs = np.maximum(self.costs, layer)

    def cell_centres(self) -> np.ndarray:
        """(n, n, 2) robot-frame centres [m] of every cell (x, y), indexed [row y, column x]."""
        axis = self.origin + (np.arange(self.params.cells) + 0.5) * self.params.resolution
        gx, gy = np.meshgrid(axis, axis, indexing="xy")
        return np.stack([gx, gy], axis=-1)
