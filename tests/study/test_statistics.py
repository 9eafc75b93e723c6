"""IQM, bootstrap intervals, probability of improvement, the Mann-Whitney test and steps-to-threshold on
hand-computed cases and against scipy."""

import itertools

import numpy as np
import pytest
import scipy.stats

from ideas.study.statistics import (
    bootstrap_interval,
    difference_interval,
    improvement_interval,
    iqm,
    mann_whitney,
    mean_band,
    probability_of_improvement,
    steps_to_threshold,
)


def test_iqm_drops_the_outer_quartiles():
    assert iqm(np.array([0.0, 1.0, 2.0, 3.0, 100.0])) == pytest.approx(2.0)  # n=5: drop 1 each side
    assert iqm(np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 1000.0])) == pytest.approx(4.5)  # drop 2 each side
    assert iqm(np.array([0.3])) == pytest.approx(0.3)


def test_bootstrap_interval_contains_the_statistic_and_collapses_for_constant_data():
    rng = np.random.default_rng(0)
    x = np.array([0.2, 0.4, 0.5, 0.6, 0.9])
    low, high = bootstrap_interval(x, np.mean, rng)
    assert low < x.mean() < high
    assert low >= 0.2 and high <= 0.9
    assert bootstrap_interval(np.full(5, 0.7), np.mean, rng) == pytest.approx((0.7, 0.7))


def test_bootstrap_interval_of_the_mean_matches_its_normal_approximation():
    rng = np.random.default_rng(1)
    x = rng.normal(0.0, 1.0, 400)
    low, high = bootstrap_interval(x, np.mean, np.random.default_rng(2))
    half_width = 1.96 * x.std() / np.sqrt(x.size)
    assert (high - low) / 2 == pytest.approx(half_width, rel=0.15)


def test_mean_band_brackets_the_mean_curve():
    curves = np.array([[0.0, 0.5, 1.0], [0.0, 0.7, 1.0], [0.0, 0.3, 1.0]])
    mean, low, high = mean_band(curves, np.random.default_rng(0))
    np.testing.assert_allclose(mean, [0.0, 0.5, 1.0])
    assert low[1] < 0.5 < high[1]
    assert low[0] == high[0] == 0.0 and low[2] == high[2] == 1.0


def test_steps_to_threshold_is_the_first_crossing():
    steps = np.array([100, 200, 300, 400])
    assert steps_to_threshold(steps, np.array([0.1, 0.95, 0.8, 1.0]), 0.9) == 200
    assert steps_to_threshold(steps, np.array([0.1, 0.2, 0.9, 1.0]), 0.9) == 300
    assert steps_to_threshold(steps, np.array([0.1, 0.2, 0.3, 0.89]), 0.9) is None


@pytest.mark.parametrize("n", [3, 5, 8, 10])
def test_iqm_and_bootstrap_agree_with_scipy(n):
    """rliable's IQM is ``scipy.stats.trim_mean(x, 0.25)``; its percentile intervals match scipy's bootstrap.

    (rliable 1.2.0 itself cannot be imported for its bootstrap here: its pinned ``arch < 8`` fails with
    pandas 3, so the reference is scipy, which rliable uses for the IQM.)
    """
    x = np.random.default_rng(n).uniform(0.0, 1.0, n)
    assert iqm(x) == pytest.approx(scipy.stats.trim_mean(x, 0.25))
    reference = scipy.stats.bootstrap((x,), iqm, n_resamples=20_000, method="percentile", vectorized=False, rng=1)
    low, high = bootstrap_interval(x, iqm, np.random.default_rng(0))
    assert low == pytest.approx(reference.confidence_interval.low, abs=0.03)
    assert high == pytest.approx(reference.confidence_interval.high, abs=0.03)


def test_difference_interval_on_hand_computed_groups():
    rng = np.random.default_rng(0)
    assert difference_interval(np.full(3, 0.9), np.full(5, 0.4), np.mean, rng) == pytest.approx((0.5, 0.5))
    # two seeds: a resample's mean is 0.4, 0.675 or 0.95 with probabilities 1/4, 1/2, 1/4; the reference is 1.0
    low, high = difference_interval(np.array([0.4, 0.95]), np.ones(3), np.mean, rng)
    assert (low, high) == pytest.approx((-0.6, -0.05))


def test_difference_interval_agrees_with_scipys_two_sample_bootstrap():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0.3, 1.0, 5), rng.uniform(0.0, 0.7, 5)
    reference = scipy.stats.bootstrap(
        (x, y), lambda a, b: iqm(a) - iqm(b), n_resamples=20_000, method="percentile", vectorized=False, rng=1
    )
    low, high = difference_interval(x, y, iqm, np.random.default_rng(0))
    assert low == pytest.approx(reference.confidence_interval.low, abs=0.03)
    assert high == pytest.approx(reference.confidence_interval.high, abs=0.03)


def brute_force_mann_whitney(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """U of ``x`` and its two-sided p-value from every split of the pooled values (the definition itself)."""
    pooled = np.concatenate([x, y])
    score = (pooled[:, None] > pooled[None, :]) + 0.5 * (pooled[:, None] == pooled[None, :])  # pair (i, j) -> U
    everyone = np.arange(pooled.size)

    def u_of(chosen: np.ndarray) -> float:
        return float(score[np.ix_(chosen, np.setdiff1d(everyone, chosen))].sum())

    u = u_of(np.arange(x.size))
    null = np.array([u_of(np.array(c)) for c in itertools.combinations(everyone, x.size)])
    return u, min(1.0, 2 * min(np.mean(null >= u - 1e-9), np.mean(null <= u + 1e-9)))


def test_mann_whitney_on_hand_computed_cases():
    # no ties: U = 9 (every x above every y); only 1 of the C(6,3) = 20 splits gives U = 9, two-sided p = 2/20
    test = mann_whitney(np.array([0.9, 0.8, 0.7]), np.array([0.1, 0.2, 0.3]))
    assert (test.u, test.p, test.exact) == (9.0, pytest.approx(0.1), True)
    # ties: U = 3 + 3 + 2.5 = 8.5; of the 20 splits of {1, 1, 0.5, 0.5, 0, 0}, 2 reach U ≥ 8.5: p = 2·2/20
    test = mann_whitney(np.array([1.0, 1.0, 0.5]), np.array([0.5, 0.0, 0.0]))
    assert (test.u, test.p, test.exact) == (8.5, pytest.approx(0.2), True)
    # ties decide: {1, 1} vs {1, 0} has U = 3, and of the 6 splits of {1, 1, 1, 0} three give 3 and three give 1,
    # so p = 1; the no-ties distribution (U = 0, 1, 2, 2, 3, 4) would say 2·2/6 = 0.67
    test = mann_whitney(np.array([1.0, 1.0]), np.array([1.0, 0.0]))
    assert (test.u, test.p) == (3.0, pytest.approx(1.0))
    assert scipy.stats.mannwhitneyu([1.0, 1.0], [1.0, 0.0], method="exact").pvalue == pytest.approx(2 / 3)


@pytest.mark.parametrize(("n", "m", "levels"), [(3, 3, 4), (5, 5, 6), (8, 5, 21), (4, 6, 1000), (8, 8, 5)])
def test_mann_whitney_agrees_with_scipy_and_with_every_split(n, m, levels):
    """Success rates of 20 episodes tie often: the p-value is the permutation distribution's, ties included."""
    rng = np.random.default_rng(n * 100 + m)
    x, y = rng.integers(0, levels, n) / levels, rng.integers(0, levels, m) / levels
    test = mann_whitney(x, y)
    u, p = brute_force_mann_whitney(x, y)
    assert test.exact and test.u == pytest.approx(u) and test.p == pytest.approx(p)
    assert test.u == pytest.approx(scipy.stats.mannwhitneyu(x, y).statistic)
    if np.unique(np.concatenate([x, y])).size == n + m:  # without ties, scipy's exact distribution of U
        assert test.p == pytest.approx(scipy.stats.mannwhitneyu(x, y, method="exact").pvalue)


def test_mann_whitney_estimates_p_beyond_the_enumeration_limit(monkeypatch):
    x, y = np.array([1.0, 1.0, 0.5, 0.5, 0.0]), np.array([0.5, 0.0, 0.0, 0.0, 0.25])
    exact = mann_whitney(x, y)
    monkeypatch.setattr("ideas.study.statistics.MANN_WHITNEY_MAX_SPLITS", 100)  # C(10, 5) = 252 splits
    estimated = mann_whitney(x, y)
    assert exact.exact and not estimated.exact
    assert estimated.p == pytest.approx(exact.p, abs=0.01)
    with pytest.raises(ValueError, match="two or more values per group"):
        mann_whitney(np.array([1.0]), y)


def test_probability_of_improvement_on_hand_computed_cases():
    # rliable: P(X > Y) + 0.5·P(X = Y) over the 9 pairs: 3 + 3 + (0.5 + 1 + 1) = 8.5 of 9
    assert probability_of_improvement(np.array([1.0, 1.0, 0.5]), np.array([0.5, 0.0, 0.0])) == pytest.approx(8.5 / 9)
    assert probability_of_improvement(np.array([0.2, 0.4]), np.array([0.3])) == pytest.approx(0.5)
    assert probability_of_improvement(np.full(3, 0.7), np.full(4, 0.7)) == pytest.approx(0.5)
    x, y = np.random.default_rng(4).uniform(size=(2, 7))
    assert probability_of_improvement(x, y) == pytest.approx(scipy.stats.mannwhitneyu(x, y).statistic / 49)


def test_improvement_interval_on_hand_computed_groups():
    rng = np.random.default_rng(0)
    assert improvement_interval(np.full(3, 0.9), np.full(5, 0.4), rng) == pytest.approx((1.0, 1.0))
    # a resample of {0, 1} is {0, 0}, {0, 1} or {1, 1} (1/4, 1/2, 1/4): against 0.5 that is 0, 0.5 or 1
    assert improvement_interval(np.array([0.0, 1.0]), np.array([0.5]), rng) == pytest.approx((0.0, 1.0))
    low, high = improvement_interval(np.array([0.1, 0.6, 0.9]), np.array([0.2, 0.5, 0.7]), rng)
    assert low < probability_of_improvement(np.array([0.1, 0.6, 0.9]), np.array([0.2, 0.5, 0.7])) < high
