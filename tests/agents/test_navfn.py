"""navfn's Dijkstra over the costmap: round walls, and None (no path) on bad requests."""

from __future__ import annotations

import numpy as np

from usan_gym.agents.costmap import Costmap
from usan_gym.agents.navfn import COST_FACTOR, COST_NEUTRAL, cell_costs, plan_path

WALL = np.stack([np.full(80, 2.0), np.linspace(-2.0, 2.0, 80)], axis=1)


def test_cell_cost_is_navfn_s() -> None:
    c = cell_costs(np.array([0, 100, 252, 253, 254], dtype=np.uint8))
    assert list(c[:3]) == [COST_NEUTRAL, COST_NEUTRAL + COST_FACTOR * 100, COST_NEUTRAL + COST_FACTOR * 252]
    assert np.all(np.isinf(c[3:]))


def test_plan_goes_round_a_wall_and_keeps_clear_of_it() -> None:
    cm = Costmap.from_scan(WALL)
    path = plan_path(cm, np.zeros(2), np.array([4.0, 0.0]))
    assert path is not None
    assert np.linalg.norm(path[0]) < 0.05 and np.linalg.norm(path[-1] - [4.0, 0.0]) < 0.05
    assert np.all(cm.cost_at(path) < 253)
    assert np.abs(path[:, 1]).max() > 2.0  # round the end of the wall
    assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) < 0.08)  # neighbouring cells


def test_bad_requests_give_no_path() -> None:
    cm = Costmap.from_scan(WALL)
    assert plan_path(cm, np.zeros(2), np.array([8.0, 0.0])) is None  # outside the window
    assert plan_path(cm, np.zeros(2), np.array([2.0, 0.0])) is None  # on the wall
    box = np.concatenate([np.stack([np.full(40, 3.0), np.linspace(-1, 1, 40)], 1),
                          np.stack([np.full(40, 4.0), np.linspace(-1, 1, 40)], 1),
                          np.stack([np.linspace(3, 4, 40), np.full(40, 1.0)], 1),
                          np.stack([np.linspace(3, 4, 40), np.full(40, -1.0)], 1)])
    assert plan_path(Costmap.from_scan(box), np.zeros(2), np.array([3.5, 0.0])) is None  # walled in
