from __future__ import annotations

import numpy as np
import pytest

from usan_gym.experiments.perception import accuracy_interval
from usan_gym.experiments.stats import (
    bootstrap_mean_interval,
    bootstrap_ratio_interval,
    paired_wilcoxon,
    wilson_interval,
)


@pytest.mark.parametrize(("k", "n", "low", "high"), [
    (0, 10, 0.0, 0.2775), (5, 10, 0.2366, 0.7634), (10, 10, 0.7225, 1.0), (1, 50, 0.0035, 0.1050),
])
def test_wilson_interval_matches_published_values(k: int, n: int, low: float, high: float) -> None:
    iv = wilson_interval(k, n)
    assert iv.estimate == pytest.approx(k / n)
    assert iv.low == pytest.approx(low, abs=5e-4) and iv.high == pytest.approx(high, abs=5e-4)


@pytest.mark.parametrize(("k", "n"), [(-1, 5), (6, 5), (0, 0)])
def test_wilson_interval_rejects_impossible_counts(k: int, n: int) -> None:
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(k, n)


def test_bootstrap_interval_of_a_constant_is_the_constant() -> None:
    iv = bootstrap_mean_interval([2.5] * 7 + [float("nan")], np.random.default_rng(0))
    assert (iv.estimate, iv.low, iv.high) == (2.5, 2.5, 2.5)


def test_bootstrap_interval_covers_the_true_mean_about_95_percent_of_the_time() -> None:
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(200):
        sample = rng.normal(3.0, 1.0, 40)
        iv = bootstrap_mean_interval(sample, rng, resamples=500)
        hits += iv.low <= 3.0 <= iv.high
        assert iv.low < sample.mean() < iv.high
    assert 0.88 <= hits / 200 <= 0.99


def test_bootstrap_is_reproducible_with_the_same_generator() -> None:
    x = np.arange(20.0)
    assert bootstrap_mean_interval(x, np.random.default_rng(5)) == bootstrap_mean_interval(x, np.random.default_rng(5))
    with pytest.raises(ValueError, match="empty"):
        bootstrap_mean_interval([float("nan")], np.random.default_rng(0))


def test_paired_wilcoxon_sees_no_difference_between_equal_samples() -> None:
    result = paired_wilcoxon([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert result.p_value == 1.0 and result.nonzero_pairs == 0 and result.mean_difference == 0.0


def test_paired_wilcoxon_detects_a_consistent_shift_and_drops_nan_pairs() -> None:
    rng = np.random.default_rng(2)
    b = rng.normal(0.0, 1.0, 30)
    a = b + 0.5 + rng.normal(0.0, 0.1, 30)
    a[3] = np.nan
    result = paired_wilcoxon(a, b)
    assert result.pairs == 29 and result.p_value < 1e-4 and result.mean_difference == pytest.approx(0.5, abs=0.1)
    noise = paired_wilcoxon(rng.normal(0, 1, 30), rng.normal(0, 1, 30))
    assert noise.p_value > 0.01
    with pytest.raises(ValueError, match="length"):
        paired_wilcoxon([1.0], [1.0, 2.0])


def test_cluster_bootstrap_of_correlated_frames_covers_the_rate_where_frames_alone_do_not() -> None:
    """Episodes whose frames are all right or all wrong (a wall misread for the whole drive): the episode
    bootstrap covers the true accuracy about 95 % of the time, a frame-level interval far less often."""
    rng = np.random.default_rng(2)
    cluster_hits = frame_hits = 0
    for _ in range(200):
        lengths = rng.integers(10, 50, size=40)
        right = (rng.random(40) < 0.8) * lengths
        iv = bootstrap_ratio_interval(right, lengths, rng, resamples=500)
        cluster_hits += iv.low <= 0.8 <= iv.high
        naive = wilson_interval(int(right.sum()), int(lengths.sum()))
        frame_hits += naive.low <= 0.8 <= naive.high
        assert iv.estimate == pytest.approx(right.sum() / lengths.sum())
    assert 0.88 <= cluster_hits / 200 <= 0.99 and frame_hits / 200 < 0.6


def test_ratio_bootstrap_refuses_bad_clusters_and_the_drive_interval_is_seeded() -> None:
    with pytest.raises(ValueError, match="two"):
        bootstrap_ratio_interval([1, 2], [3], np.random.default_rng(0))
    with pytest.raises(ValueError, match="positive sum"):
        bootstrap_ratio_interval([0, 0], [0, 0], np.random.default_rng(0))
    right = np.array([1, 1, 1, 0, 0, 1, 1, 1, 1, 1], dtype=bool)
    starts = np.array([0, 3, 5])
    assert accuracy_interval(right, starts) == accuracy_interval(right, starts)  # same drives, same interval
    assert accuracy_interval(np.ones(9, dtype=bool), starts) == [1.0, 1.0]
    low, high = accuracy_interval(right, starts)
    assert low <= 0.8 <= high and high - low > 0.3  # three episodes say little
