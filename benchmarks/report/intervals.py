"""Confidence intervals the report puts on its rates and medians.

A success rate over a few dozen runs is uncertain by several points, and two methods at 100 %
and 97 % may not differ at all: the tables that rank methods say so with a Wilson score interval
on each rate (it stays inside [0, 1] and is sensible at 0 and n successes, where the normal
approximation collapses to a point) and a percentile bootstrap interval on each median time.
"""

from __future__ import annotations

import math

import numpy as np

#: two-sided 95 % standard-normal quantile
Z_95 = 1.959963984540054
#: bootstrap resamples and the seed they are drawn from (the report is reproducible)
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 2026


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    successes : int
        Runs that succeeded.
    n : int
        Runs in all (0 gives the uninformative interval [0, 1]).
    z : float
        Standard-normal quantile of the confidence level (95 % by default).

    Returns
    -------
    tuple of float
        The interval's lower and upper bound, inside [0, 1].
    """
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_median_interval(
    values: np.ndarray, seed: int = BOOTSTRAP_SEED, resamples: int = BOOTSTRAP_RESAMPLES, level: float = 0.95
) -> tuple[float, float]:
    """Percentile bootstrap interval of the median.

    Parameters
    ----------
    values : numpy.ndarray
        The sample (non-finite values are dropped).
    seed : int
        Seed of the resampling, so that the same runs always give the same interval.
    resamples : int
        Number of bootstrap resamples.
    level : float
        Confidence level.

    Returns
    -------
    tuple of float
        Lower and upper bound; NaN, NaN for an empty sample.
    """
    sample = np.asarray(values, dtype=float)
    sample = sample[np.isfinite(sample)]
    if sample.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    medians = np.median(rng.choice(sample, size=(resamples, sample.size), replace=True), axis=1)
    low, high = np.quantile(medians, [(1 - level) / 2, (1 + level) / 2])
    return float(low), float(high)


def rate_with_interval(successes: int, n: int) -> str:
    """ "97% [89, 99]": a success rate with its 95 % Wilson interval, in percent."""
    if n <= 0:
        return "-"
    low, high = wilson_interval(successes, n)
    return f"{successes / n:.0%} [{low:.0%}, {high:.0%}]"


def median_with_interval(values: np.ndarray, fmt: str = "{:.3g}") -> str:
    """ "0.0053 [0.0049, 0.0058]": the median of the finite values with its bootstrap 95 % interval."""
    sample = np.asarray(values, dtype=float)
    sample = sample[np.isfinite(sample)]
    if sample.size == 0:
        return "-"
    low, high = bootstrap_median_interval(sample)
    return f"{fmt.format(np.median(sample))} [{fmt.format(low)}, {fmt.format(high)}]"
