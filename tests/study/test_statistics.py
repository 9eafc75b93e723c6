"""IQM, bootstrap intervals and steps-to-threshold on hand-computed cases."""

import numpy as np
import pytest
import scipy.stats

from ideas.study.statistics import bootstrap_interval, difference_interval, iqm, mean_band, steps_to_threshold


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
