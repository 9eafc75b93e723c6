"""Across-seed statistics of a study: interquartile mean, bootstrap intervals (of one configuration and of the
difference between two), the probability of improvement, an exact Mann-Whitney U test, steps to a success
threshold."""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

N_BOOTSTRAP = 2000
CONFIDENCE = 0.95
# Up to this many ways to split the pooled runs into the two groups, a test with ties enumerates them all (exact);
# beyond it, the p-value is estimated from MANN_WHITNEY_RESAMPLES random splits.
MANN_WHITNEY_MAX_SPLITS = 200_000
MANN_WHITNEY_RESAMPLES = 100_000


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean after dropping the lowest and highest ⌊n/4⌋ values (n values)."""
    x = np.sort(np.asarray(values, np.float64))
    k = int(0.25 * x.size)
    return float(x[k : x.size - k].mean())


def bootstrap_interval(values: np.ndarray, statistic, rng: np.random.Generator) -> tuple[float, float]:
    """Percentile bootstrap 95% interval of ``statistic`` over resamples (with replacement) of the seeds.

    Args:
        values: (n_seeds,) one value per seed.
        statistic: a function of a (n_seeds,) array returning a float.
    """
    x = np.asarray(values, np.float64)
    if x.size == 1:
        return float(x[0]), float(x[0])
    samples = x[rng.integers(0, x.size, (N_BOOTSTRAP, x.size))]
    return _percentile_interval(np.array([statistic(s) for s in samples]))


def difference_interval(
    values: np.ndarray, reference: np.ndarray, statistic, rng: np.random.Generator
) -> tuple[float, float]:
    """Percentile bootstrap 95% interval of ``statistic(values) - statistic(reference)``.

    The two groups are independent runs (one seed each), so each group's seeds are resampled on their own.

    Args:
        values: (n,) one value per seed of the configuration.
        reference: (m,) one value per seed of the configuration it is compared with.
        statistic: a function of a 1-d array returning a float (e.g. :func:`iqm`).
    """
    xs, ys = _two_sample_resamples(values, reference, rng)
    return _percentile_interval(np.array([statistic(a) - statistic(b) for a, b in zip(xs, ys, strict=True)]))


def probability_of_improvement(values: np.ndarray, reference: np.ndarray) -> float:
    """P(X > Y) + 0.5·P(X = Y) over every pair of a run X of the configuration and a run Y of the reference
    (rliable's probability of improvement on one task; the Mann-Whitney U statistic divided by n·m).

    Args:
        values: (n,) one value per seed of the configuration.
        reference: (m,) one value per seed of the configuration it is compared with.
    """
    x, y = np.asarray(values, np.float64), np.asarray(reference, np.float64)
    return float(_pairwise_improvement(x[None], y[None])[0])


def improvement_interval(values: np.ndarray, reference: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    """Percentile bootstrap 95% interval of :func:`probability_of_improvement`, each group's seeds resampled on
    their own (rliable's stratified bootstrap on one task)."""
    xs, ys = _two_sample_resamples(values, reference, rng)
    return _percentile_interval(_pairwise_improvement(xs, ys))


def _pairwise_improvement(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """(k,) probability of improvement of each of k resamples: xs (k, n) against ys (k, m)."""
    x, y = xs[:, :, None], ys[:, None, :]
    return ((x > y) + 0.5 * (x == y)).mean(axis=(1, 2))


def _two_sample_resamples(values: np.ndarray, reference: np.ndarray, rng: np.random.Generator):
    """(N_BOOTSTRAP, n) and (N_BOOTSTRAP, m) resamples with replacement of two independent groups of seeds."""
    x, y = np.asarray(values, np.float64), np.asarray(reference, np.float64)
    return x[rng.integers(0, x.size, (N_BOOTSTRAP, x.size))], y[rng.integers(0, y.size, (N_BOOTSTRAP, y.size))]


@dataclass(frozen=True)
class MannWhitney:
    """A two-sided Mann-Whitney U test of two independent groups.

    Attributes:
        u: the U statistic of the first group: the pairs (x, y) with x > y, plus half those with x = y.
        p: the two-sided p-value.
        exact: whether ``p`` is exact (every split of the pooled values enumerated) or a Monte Carlo estimate.
    """

    u: float
    p: float
    exact: bool


def mann_whitney(values: np.ndarray, reference: np.ndarray) -> MannWhitney:
    """Two-sided Mann-Whitney U test of ``values`` against ``reference`` (scipy), exact also under ties.

    Without ties, scipy's exact null distribution of U. With ties (success rates of a few evaluation episodes
    often tie), that distribution no longer holds, and the null distribution is the permutation distribution
    of U over every split of the pooled values into groups of n and m, conditional on the ties; beyond
    :data:`MANN_WHITNEY_MAX_SPLITS` splits it is estimated from random ones (``exact`` False).

    Raises:
        ValueError: a group with fewer than two values (no split of one value tests anything).
    """
    import scipy.stats

    x, y = np.asarray(values, np.float64), np.asarray(reference, np.float64)
    if min(x.size, y.size) < 2:
        raise ValueError(f"a Mann-Whitney test needs two or more values per group, not {x.size} and {y.size}")
    pooled = np.concatenate([x, y])
    method: str | scipy.stats.PermutationMethod = "exact"
    exact = True
    if np.unique(pooled).size < pooled.size:
        exact = comb(pooled.size, x.size) <= MANN_WHITNEY_MAX_SPLITS
        resamples = np.inf if exact else MANN_WHITNEY_RESAMPLES
        method = scipy.stats.PermutationMethod(n_resamples=resamples, rng=np.random.default_rng(0))
    result = scipy.stats.mannwhitneyu(x, y, alternative="two-sided", method=method)
    return MannWhitney(float(result.statistic), float(result.pvalue), exact)


def mean_band(curves: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean curve and its 95% bootstrap band over seeds.

    Args:
        curves: (n_seeds, n_points) success rates on a common step grid.

    Returns:
        mean, low, high, each (n_points,).
    """
    x = np.asarray(curves, np.float64)
    mean = x.mean(0)
    if x.shape[0] == 1:
        return mean, mean.copy(), mean.copy()
    idx = rng.integers(0, x.shape[0], (N_BOOTSTRAP, x.shape[0]))
    low, high = _percentile_interval(x[idx].mean(1))
    return mean, low, high


def _percentile_interval(resampled: np.ndarray) -> tuple:
    """The central :data:`CONFIDENCE` interval of bootstrap statistics (N_BOOTSTRAP, ...) along the first axis:
    floats for scalar statistics, arrays for curves."""
    tail = (1.0 - CONFIDENCE) / 2.0 * 100.0
    low, high = np.percentile(resampled, [tail, 100.0 - tail], axis=0)
    return (float(low), float(high)) if np.ndim(low) == 0 else (low, high)


def steps_to_threshold(steps: np.ndarray, success: np.ndarray, threshold: float) -> float | None:
    """The first env step count at which the success rate reaches ``threshold``; None if it never does."""
    reached = np.flatnonzero(np.asarray(success) >= threshold)
    return float(np.asarray(steps)[reached[0]]) if reached.size else None
