"""The rolling costmap: costmap_2d's obstacle and inflation layers from laser returns."""

from __future__ import annotations

import numpy as np
import pytest

from usan_gym.agents.costmap import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, Costmap, CostmapParams


def test_inflation_follows_costmap_2d_s_formula() -> None:
    params = CostmapParams(inscribed_radius=0.26)
    cm = Costmap.from_scan(np.array([[2.025, 0.025]]), params)  # one return at a cell centre
    assert cm.cost_at(np.array([2.025, 0.025])) == LETHAL_OBSTACLE
    assert cm.cost_at(np.array([2.025 - 0.25, 0.025])) == INSCRIBED_INFLATED_OBSTACLE
    d = 0.40
    expected = np.floor(252.0 * np.exp(-10.0 * (d - 0.26)))
    assert cm.cost_at(np.array([2.025 - d, 0.025])) == expected
    assert cm.cost_at(np.array([2.025 - 0.60, 0.025])) == 0  # past inflation_radius 0.55 m
    assert cm.costs.shape == (200, 200)  # 10 x 10 m at 0.05 m


def test_points_outside_the_window_are_dropped_and_cost_nothing() -> None:
    cm = Costmap.from_scan(np.array([[7.0, 0.0], [0.0, -9.0]]))
    assert not cm.costs.any()
    assert cm.cost_at(np.array([7.0, 0.0])) == 0 and not cm.contains(np.array([7.0, 0.0]))
    assert cm.contains(np.array([4.9, -4.9]))


def test_layers_combine_by_maximum() -> None:
    cm = Costmap.from_scan(np.array([[1.0, 1.0]]))
    before = cm.costs.copy()
    cm.add(np.full(before.shape, 100.0))
    assert np.all(cm.costs == np.maximum(before, 100))


def test_bad_geometry_is_refused() -> None:
    with pytest.raises(ValueError, match="inflation_radius"):
        CostmapParams(inscribed_radius=0.6)
