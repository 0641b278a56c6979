"""Confidence intervals and paired tests for the evaluation's numbers.

- Rates (success, collision, timeout) get the Wilson score interval, which stays inside [0, 1] and
  is honest at 0 or n successes, where the normal approximation collapses to a point.
- Metric means get a percentile bootstrap interval (resampling episodes with replacement; vectorized:
  one (resamples x n) index matrix); a ratio of sums (frame accuracy over episodes of different lengths)
  gets the same by cluster (:func:`bootstrap_ratio_interval`).
- Two agents on the same seeds are compared per episode with the Wilcoxon signed-rank test on the
  paired differences (zero differences dropped, as scipy's default ``zero_method="wilcox"``; a pair
  with no non-zero difference has p = 1: the data show no difference).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: z of a two-sided 95 % interval.
Z_95: float = 1.959963984540054


@dataclass(frozen=True)
class Interval:
    """A point estimate with a two-sided confidence interval."""

    estimate: float
    low: float
    high: float

    def as_text(self, digits: int = 2) -> str:
        """``estimate [low, high]`` rounded to ``digits``."""
        return f"{self.estimate:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def wilson_interval(successes: int, n: int, z: float = Z_95) -> Interval:
    """Wilson score interval of a binomial proportion.

    Args:
        successes: Number of positive episodes.
        n: Number of episodes (> 0).
        z: Normal quantile of the interval (1.96 for 95 %).

    Raises:
        ValueError: For n <= 0 or successes outside [0, n].
    """
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got successes={successes}, n={n}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return Interval(p, max(0.0, centre - half), min(1.0, centre + half))


def bootstrap_mean_interval(values: Sequence[float] | np.ndarray, rng: np.random.Generator, resamples: int = 2000,
                            level: float = 0.95) -> Interval:
    """Mean with a percentile bootstrap interval.

    Args:
        values: Per-episode values (NaN entries are dropped: a metric absent in an episode).
        rng: The generator (explicit, so a report is reproducible).
        resamples: Bootstrap resamples.
        level: Coverage of the interval.

    Raises:
        ValueError: When no finite value is given.
    """
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        raise ValueError("bootstrap of an empty sample")
    means = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    alpha = 0.5 * (1.0 - level)
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return Interval(float(x.mean()), float(low), float(high))


def bootstrap_ratio_interval(numerators: Sequence[float] | np.ndarray, denominators: Sequence[float] | np.ndarray,
                             rng: np.random.Generator, resamples: int = 2000, level: float = 0.95) -> Interval:
    """Ratio of sums with a percentile bootstrap interval over clusters (e.g. frames right / frames, by episode).

    Frames of one episode are not independent (a misread wall stays misread for seconds), so the clusters,
    not the frames, are resampled: each resample draws clusters with replacement and takes
    sum(numerators) / sum(denominators) of the draw.

    Args:
        numerators: Per-cluster counts (K,), e.g. frames read right in each episode.
        denominators: Per-cluster totals (K,) >= 0 with a positive sum, e.g. frames in each episode.
        rng: The generator (explicit, so a result is reproducible).
        resamples: Bootstrap resamples.
        level: Coverage of the interval.

    Raises:
        ValueError: For samples of different lengths, or totals that are negative or sum to 0.
    """
    num, den = np.asarray(numerators, dtype=np.float64), np.asarray(denominators, dtype=np.float64)
    if num.shape != den.shape or num.ndim != 1:
        raise ValueError(f"numerators and denominators must be two (K,) arrays, got {num.shape} and {den.shape}")
    if np.any(den < 0) or den.sum() <= 0:
        raise ValueError("denominators must be >= 0 with a positive sum")
    draw = rng.integers(0, num.size, size=(resamples, num.size))
    totals = den[draw].sum(axis=1)
    ratios = num[draw].sum(axis=1)[totals > 0] / totals[totals > 0]  # a draw of empty clusters has no ratio
    alpha = 0.5 * (1.0 - level)
    low, high = np.quantile(ratios, [alpha, 1.0 - alpha])
    return Interval(float(num.sum() / den.sum()), float(low), float(high))


@dataclass(frozen=True)
class PairedComparison:
    """Agent a vs agent b on the same seeds: mean difference (a - b), pairs used, Wilcoxon p-value."""

    mean_difference: float
    pairs: int
    nonzero_pairs: int
    p_value: float


def paired_wilcoxon(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> PairedComparison:
    """Wilcoxon signed-rank test of paired per-episode values (pairs with a NaN on either side dropped).

    Raises:
        ValueError: For samples of different lengths.
    """
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        raise ValueError(f"paired samples differ in length: {x.shape} vs {y.shape}")
    keep = np.isfinite(x) & np.isfinite(y)
    d = x[keep] - y[keep]
    nonzero = int(np.count_nonzero(d))
    if nonzero == 0:
        return PairedComparison(0.0, int(d.size), 0, 1.0)
    # lazy: scipy.stats costs ~0.3 s to import; only reports need it
    from scipy.stats import wilcoxon

    p = float(wilcoxon(d, zero_method="wilcox").pvalue)
    return PairedComparison(float(d.mean()), int(d.size), nonzero, p)
