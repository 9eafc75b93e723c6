"""Across-seed statistics of a study: interquartile mean, bootstrap intervals (of one configuration and of the
difference between two), steps to a success threshold."""

from __future__ import annotations

import numpy as np

N_BOOTSTRAP = 2000
CONFIDENCE = 0.95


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
    x, y = np.asarray(values, np.float64), np.asarray(reference, np.float64)
    xs = x[rng.integers(0, x.size, (N_BOOTSTRAP, x.size))]
    ys = y[rng.integers(0, y.size, (N_BOOTSTRAP, y.size))]
    return _percentile_interval(np.array([statistic(a) - statistic(b) for a, b in zip(xs, ys, strict=True)]))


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
