"""The global planner of the ROS baseline: navfn's Dijkstra over the costmap (docs/architecture.md, "Baselines").

ROS navfn (``navfn.cpp``) plans on the costmap with the cell cost ``COST_NEUTRAL + COST_FACTOR cost``
(50 + 0.8 cost) for every cell below ``INSCRIBED`` (253); inscribed and lethal cells are obstacles. Here
the search is ``scipy.sparse.csgraph.dijkstra`` on the 8-connected grid graph (built vectorized), the
edge from cell a to a neighbour b weighing ``|a - b| (c_a + c_b) / 2`` (``|a - b|`` = 1 or sqrt 2 cells;
navfn interpolates a potential on 4 neighbours, the 8-connected graph is its well-kept counterpart).

Bad requests give ``None`` ("no path"), never an exception: a start or goal outside the grid, a goal on
an obstacle (a person standing on the goal), a goal not connected to the start. The start cell itself is
cleared first, as navfn_ros's ``clearRobotCell`` does.
"""

from __future__ import annotations

import numpy as np

from usan_gym.agents.costmap import INSCRIBED_INFLATED_OBSTACLE, Costmap

#: navfn's cost of a free cell and its factor on the costmap's value.
COST_NEUTRAL = 50.0
COST_FACTOR = 0.8
_OFFSETS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2.0)), (1, -1, np.sqrt(2.0)))


def cell_costs(costs: np.ndarray) -> np.ndarray:
    """The navfn traversal cost per cell (float), +inf for inscribed / lethal cells."""
    c = COST_NEUTRAL + COST_FACTOR * costs.astype(np.float64)
    return np.where(costs >= INSCRIBED_INFLATED_OBSTACLE, np.inf, c)


def grid_graph(costs: np.ndarray):  # noqa: ANN201 - scipy.sparse is loaded lazily, so no annotation
    """The 8-connected grid graph (scipy CSR, n*n nodes, node = row * n + column) of passable cells."""
    # lazy: scipy's submodules cost ~0.2 s to import; loaded on first use
    from scipy.sparse import coo_matrix

    c = cell_costs(costs)
    h, w = c.shape
    ids = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for di, dj, length in _OFFSETS:  # four neighbour directions (the graph is undirected), not samples
        a = (slice(0, h - di), slice(max(0, -dj), w - max(0, dj)))
        b = (slice(di, h), slice(max(0, dj), w + min(0, dj)))
        weight = length * 0.5 * (c[a] + c[b])
        ok = np.isfinite(weight)
        rows.append(ids[a][ok])
        cols.append(ids[b][ok])
        weights.append(weight[ok])
    r, k, wt = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
    return coo_matrix((wt, (r, k)), shape=(h * w, h * w)).tocsr()


def plan_path(costmap: Costmap, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
    """The navfn plan from ``start`` to ``goal`` (robot-frame points [m]) as (K, 2) cell centres, or None.

    Returns:
        The path from the start cell to the goal cell (K >= 1 points [m]), or None when there is no
        path (start / goal outside the window or on an obstacle, goal unreachable).
    """
    cells, inside = costmap.world_to_cells(np.stack([np.asarray(start, float), np.asarray(goal, float)]))
    if not np.all(inside):
        return None
    n = costmap.params.cells
    (sx, sy), (gx, gy) = cells
    costs = costmap.costs.copy()
    costs[sy, sx] = 0  # navfn_ros clears the robot's own cell (clearRobotCell)
    if costs[gy, gx] >= INSCRIBED_INFLATED_OBSTACLE:
        return None
    # lazy: scipy's submodules cost ~0.2 s to import; loaded on first use
    from scipy.sparse.csgraph import dijkstra

    s, g = int(sy * n + sx), int(gy * n + gx)
    dist, pred = dijkstra(grid_graph(costs), directed=False, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    nodes = [g]
    while nodes[-1] != s:  # walk the predecessor tree back (path cells, at most n * n)
        nodes.append(int(pred[nodes[-1]]))
    nodes = np.array(nodes[::-1])
    return costmap.cells_to_world(np.stack([nodes % n, nodes // n], axis=1))
