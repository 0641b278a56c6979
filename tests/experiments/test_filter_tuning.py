"""Choosing the context filter's edges and weight on drive frames (usan_gym.experiments.filter_tuning)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from usan_gym.agents.context_cnn import ContextCNN
from usan_gym.agents.selector import load_selector_config
from usan_gym.experiments.filter_tuning import TOUR_ENV, doorway_hazards, sweep_context_filter, tune_context_filter


def _drives(seed: int = 0) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Six episodes of random frames: four single-context rooms and two tours that change context (every
    context in both folds of two)."""
    rng = np.random.default_rng(seed)
    episodes = [{"env": "usan/Other-v0", "frames": 20}, {"env": "usan/VendingMachine-v0", "frames": 20},
                {"env": TOUR_ENV, "frames": 120}, {"env": "usan/Other-v0", "frames": 20},
                {"env": "usan/VendingMachine-v0", "frames": 20}, {"env": TOUR_ENV, "frames": 120}]
    truth = np.concatenate([np.full(20, 2), np.full(20, 3), np.repeat([1, 0], 60), np.full(20, 2), np.full(20, 3),
                            np.repeat([0, 1], 60)])
    images = rng.integers(0, 256, (len(truth), 16, 16, 3), dtype=np.uint8)
    return images, truth, episodes


def _cnn_like(truth: np.ndarray, seed: int = 1) -> np.ndarray:
    """Softmax-like outputs: the true context's share high on most frames, a wrong one sometimes, surely or not."""
    rng = np.random.default_rng(seed)
    probs = rng.dirichlet(np.ones(4), len(truth))
    wrong = rng.random(len(truth)) < 0.3
    target = np.where(wrong, rng.integers(0, 4, len(truth)), truth)
    share = np.where(wrong, 0.5, rng.uniform(0.6, 1.0, len(truth)))
    probs *= (1 - share)[:, None]
    probs[np.arange(len(truth)), target] += share
    return probs


def test_the_sweep_scores_every_pair_and_picks_the_best_within_the_change_bound() -> None:
    _, truth, episodes = _drives()
    probs = _cnn_like(truth)
    edges, weights = [(), (0.55,)], [0.1, 0.5, 1.0]
    out = sweep_context_filter(probs, truth, episodes, 0.2, load_selector_config(), edges, weights)
    assert len(out["rows"]) == 6 and out["frames"] == 320 and out["folds"] == 2
    truth_changes = out["truth_tour_changes_per_min"]
    assert truth_changes == pytest.approx(2 / (240 * 0.2 / 60))  # one change in each 24 s tour
    allowed = [r for r in out["rows"] if r["tour_changes_per_min"] <= 1.5 * truth_changes + 1e-9]
    assert allowed and out["chosen"] in allowed
    assert out["chosen"]["accuracy"] == max(r["accuracy"] for r in allowed)
    assert out["chosen"]["accuracy"] > float(np.mean(probs.argmax(axis=1) == truth))  # the filter helps
    assert set(out["chosen"]["accuracy_per_env"]) == {"usan/Other-v0", "usan/VendingMachine-v0", TOUR_ENV}
    assert sweep_context_filter(probs, truth, episodes, 0.2, load_selector_config(), edges, weights) == out


def test_the_cnn_wrapper_sweeps_the_models_outputs() -> None:
    torch.manual_seed(0)
    images, truth, episodes = _drives()
    out = tune_context_filter(ContextCNN(16), images, truth, episodes, 0.2, load_selector_config(),
                              edge_sets=[()], weights=[0.1], max_change_ratio=1e6)
    assert len(out["rows"]) == 1 and 0.0 <= out["chosen"]["accuracy"] <= 1.0


def test_the_sweep_refuses_what_it_cannot_measure() -> None:
    _, truth, episodes = _drives()
    probs = _cnn_like(truth)
    config = load_selector_config()
    with pytest.raises(ValueError, match="drive-frames set"):
        sweep_context_filter(probs[:-1], truth[:-1], episodes, 0.2, config)
    with pytest.raises(ValueError, match="folds >= 2"):
        sweep_context_filter(probs, truth, episodes, 0.2, config, folds=1)
    with pytest.raises(ValueError, match="no frames of context"):  # one fold holds the only vending frames
        sweep_context_filter(probs[:180], truth[:180], episodes[:4], 0.2, config, folds=3)
    with pytest.raises(ValueError, match="no candidate"):
        sweep_context_filter(probs, truth, episodes, 0.2, config, [()], [1.0], max_change_ratio=0.0)


def test_doorway_hazards_count_changes_near_and_away_from_doors() -> None:
    truth = np.array([0, 0, 1, 1, 1, 1, 2, 2])
    near = np.array([False, True, True, False, False, False, False, False])
    starts = np.array([0, 6])  # the 1 -> 2 step is an episode cut, not a change
    assert doorway_hazards(truth, near, starts) == pytest.approx(((1 + 1) / (2 + 2), (0 + 1) / (6 + 2)))
    rows = np.arange(8) >= 4  # the second half's frames only
    assert doorway_hazards(truth, near, starts, rows) == pytest.approx((1 / 2, 1 / 6))


def _door_gaps(truth: np.ndarray, episodes: list[dict]) -> np.ndarray:
    """Doorway gaps: a door (1.4 m) on the 3 frames either side of each tour's change, 3 m elsewhere."""
    gaps = np.full(len(truth), 3.0)
    change = np.flatnonzero(truth[1:] != truth[:-1]) + 1
    starts = np.cumsum([0] + [e["frames"] for e in episodes[:-1]])
    for c in change[~np.isin(change, starts)]:
        gaps[c - 3:c + 3] = 1.4
    return gaps


def test_the_sweep_fits_a_doorway_model_that_wins_where_changes_happen_at_doors() -> None:
    """Wrong reads come in bursts mid-room and the context changes at doors: the doorway model beats one hazard."""
    _, truth, episodes = _drives()
    probs = _cnn_like(truth)
    rng = np.random.default_rng(4)
    for lo in rng.choice(np.flatnonzero(truth == 1)[:40], 2):  # two 8-frame runs of sure 'other' reads
        probs[lo:lo + 8] = [0.01, 0.01, 0.97, 0.01]
    gaps = _door_gaps(truth, episodes)
    config = load_selector_config()
    out = sweep_context_filter(probs, truth, episodes, 0.2, config, [(0.9,)], [0.3, 0.5], gaps=gaps,
                               doorways=[None, (1.6, 1.0)], max_change_ratio=1e6)
    assert len(out["rows"]) == 4 and [r["doorway"] is None for r in out["rows"]] == [True, True, False, False]
    door = out["chosen"]["doorway"]
    assert door is not None and door["max_gap"] == 1.6 and door["hold"] == 1.0
    mean_region_time = 0.2 * len(truth) / 2  # [s] two changes in all the frames: what one hazard would fit
    assert door["dwell_time"] < mean_region_time < door["room_dwell_time"]
    best_plain = max(r["accuracy"] for r in out["rows"] if r["doorway"] is None)
    assert out["chosen"]["accuracy"] > best_plain
    without = sweep_context_filter(probs, truth, episodes, 0.2, config, [(0.9,)], [0.3], doorways=[None, (1.6, 1.0)],
                                   max_change_ratio=1e6)
    assert [r["doorway"] for r in without["rows"]] == [None]  # no gaps: no doorway model to try
    with pytest.raises(ValueError, match="one value per frame"):
        sweep_context_filter(probs, truth, episodes, 0.2, config, gaps=gaps[:-1])
