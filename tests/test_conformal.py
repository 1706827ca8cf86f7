"""Split conformal prediction: the quantile's rank, coverage, PUNCC against the vectorised path, weights."""

import math

import numpy as np
import pytest

from neuralcontrol.conformal import (
    barber_normalise,
    binomial_band,
    conformal_intervals,
    conformal_quantile,
    conformal_rank,
    coverage,
    geometric_weights,
    puncc_intervals,
    repeated_coverage,
    weighted_conformal_quantile,
)


def test_rank_and_quantile_on_a_hand_made_score_list():
    scores = np.array([0.5, 0.1, 0.9, 0.3, 0.7, 0.2, 0.8, 0.4, 0.6])  # n = 9: 0.1, ..., 0.9
    assert conformal_rank(9, 0.1) == 9  # ceil(10 * 0.9) = 9: the largest score
    assert conformal_rank(9, 0.2) == 8  # ceil(10 * 0.8) = 8
    assert conformal_rank(100, 0.1) == 91  # ceil(90.9), the paper's M~ = 100 and alpha = 0.1
    assert conformal_rank(19, 0.05) == 19  # 20 * 0.95 = 19 exactly, not 19.000000000000004
    assert conformal_quantile(scores, 0.1) == 0.9
    assert conformal_quantile(scores, 0.2) == 0.8
    assert conformal_quantile(scores, 0.5) == 0.5  # ceil(5) = 5th smallest


def test_too_few_calibration_samples_give_an_infinite_interval_with_a_warning():
    with pytest.warns(RuntimeWarning, match="infinite"):
        q = conformal_quantile(np.arange(8.0), 0.1)  # ceil(9 * 0.9) = 9 > 8
    assert math.isinf(q)
    with pytest.warns(RuntimeWarning, match="infinite"):
        lower, upper = conformal_intervals(np.zeros(3), np.ones((5, 3)), 0.1)
    assert np.isinf(lower).all() and np.isinf(upper).all()


def test_coverage_on_exchangeable_data_is_within_a_binomial_tolerance():
    # 30 independent Gaussian entries x 20 repetitions = 600 independent calibration sets of n = 100, each tested
    # on 500 points: the mean coverage must lie within binomial_band's 4 standard deviations of 91 / 101.
    rng = np.random.default_rng(0)
    per_entry, overall, _ = repeated_coverage(np.zeros(30), lambda n: rng.normal(size=(n, 30)), 0.1, repeats=20,
                                              calibration=100, test=500)
    mean, low, high = binomial_band(100, 0.1, 500, 20 * 30)
    assert mean == 91 / 101 and low < per_entry.mean() < high
    assert per_entry.mean() == pytest.approx(overall.mean(), abs=1e-15)  # the same mean, in two orders


def test_repeated_coverage_on_a_hand_made_case():
    # n = 9 calibration paths at alpha = 0.1: the rank is 9, so each interval is prediction -+ the largest score.
    first = np.array([[-1, 2], [2, 4], [-3, 6], [4, 8], [-5, 10], [6, 12], [-7, 14], [8, 16], [-9, 18]], float)
    draws = [first, np.array([[0, 0], [10, 5], [-9, 19]], float),  # q = (9, 18): entries 2/3, 2/3; whole 1/3
             np.abs(first) * [0.5, 0.5], np.array([[4.5, -9], [4.6, 0], [-1, 1]], float)]  # q = (4.5, 9):
    asked = []  # entries 2/3, 1; whole 2/3

    def draw(n):
        asked.append(n)
        return draws[len(asked) - 1]

    per_entry, overall, simultaneous = repeated_coverage(np.zeros(2), draw, 0.1, repeats=2, calibration=9, test=3)
    assert asked == [9, 3, 9, 3]  # calibration, then test, in each repetition
    assert np.allclose(per_entry, [2 / 3, 5 / 6], rtol=0, atol=1e-15)
    assert np.allclose(overall, [2 / 3, 5 / 6], rtol=0, atol=1e-15)
    assert np.allclose(simultaneous, [1 / 3, 2 / 3], rtol=0, atol=1e-15)


@pytest.mark.parametrize("n, alpha, k, n_test, repeats, z", [(100, 0.1, 91, 1000, 20, 4.0), (9, 0.1, 9, 50, 3, 2.0),
                                                             (19, 0.05, 19, 1, 1, 1.0)])
def test_binomial_band_is_the_spread_of_a_beta_binomial_share(n, alpha, k, n_test, repeats, z):
    # Given the calibration set an interval covers with probability Beta(k, n + 1 - k), so one set's number of
    # covered test points is beta-binomial: scipy's moments of that distribution, averaged over the sets.
    from scipy import stats

    covered = stats.betabinom(n_test, k, n + 1 - k)
    mean, sd = covered.mean() / n_test, math.sqrt(covered.var() / n_test ** 2 / repeats)
    assert binomial_band(n, alpha, n_test, repeats, z) == pytest.approx((mean, mean - z * sd, mean + z * sd),
                                                                       rel=1e-12)
    assert mean == pytest.approx(stats.beta(k, n + 1 - k).mean(), rel=1e-14)


def test_puncc_gives_the_same_bounds_as_the_vectorised_quantile():
    rng = np.random.default_rng(1)
    prediction = rng.normal(size=(2, 201))
    calibration = prediction + rng.normal(scale=0.1, size=(100, 2, 201))
    lo_fast, hi_fast = conformal_intervals(prediction, calibration, 0.1)
    lo_puncc, hi_puncc = puncc_intervals(prediction, calibration, 0.1)
    assert np.array_equal(lo_fast, lo_puncc) and np.array_equal(hi_fast, hi_puncc)  # the same order statistic


def test_barber_weights_sum_to_one_with_the_test_point_at_one_over_W():
    w = geometric_weights(5, 0.5)
    assert np.allclose(w, [0.0625, 0.125, 0.25, 0.5, 1.0])  # rho^(N_T - k), the newest weighted 1
    normalised = barber_normalise(w)
    W = w.sum() + 1
    assert normalised.sum() == pytest.approx(1, abs=1e-15)
    assert normalised[-1] == pytest.approx(1 / W, abs=1e-15)


@pytest.mark.parametrize("rho", [0.9, 0.99, 0.999])
def test_weighted_quantile_through_puncc_matches_a_direct_computation(rho):
    scores = np.abs(np.random.default_rng(2).normal(size=200))
    w = geometric_weights(200, rho)
    direct = weighted_conformal_quantile(scores, w, 0.1, use_puncc=False)
    assert weighted_conformal_quantile(scores, w, 0.1) == direct
    # Equal weights reduce it to the unweighted split-conformal quantile.
    assert weighted_conformal_quantile(scores, np.ones(200), 0.1) == conformal_quantile(scores, 0.1)


def test_weights_too_concentrated_give_an_infinite_quantile_with_a_warning():
    # rho = 0.5: the test point's mass 1 / W = 1 / (2 + 1) > alpha, so only +inf reaches 1 - alpha.
    with pytest.warns(RuntimeWarning, match="infinite"):
        assert math.isinf(weighted_conformal_quantile(np.arange(1.0, 51.0), geometric_weights(50, 0.5), 0.1))


def test_bad_input_raises_value_error():
    for alpha in (0, 1, -0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="alpha"):
            conformal_quantile(np.arange(10.0), alpha)
    with pytest.raises(ValueError, match="calibration"):
        conformal_intervals(np.zeros((2, 5)), np.zeros((10, 2, 4)), 0.1)
    with pytest.raises(ValueError, match="calibration"):
        puncc_intervals(np.zeros((2, 5)), np.zeros((10, 5, 2)), 0.1)
    with pytest.raises(ValueError, match="rho"):
        geometric_weights(5, 1.0)
    with pytest.raises(ValueError, match="weights"):
        weighted_conformal_quantile(np.arange(3.0), np.ones(4), 0.1)
    with pytest.raises(ValueError, match="NaN"):
        conformal_quantile(np.array([1.0, float("nan")]), 0.1)
    with pytest.raises(ValueError, match="repeats"):
        repeated_coverage(np.zeros(2), lambda n: np.zeros((n, 2)), 0.1, repeats=0, calibration=9, test=3)
    with pytest.raises(ValueError, match="draw"):
        repeated_coverage(np.zeros(2), np.zeros((9, 2)), 0.1, repeats=1, calibration=9, test=3)
    with pytest.raises(ValueError, match="n_calibration"):
        binomial_band(5, 0.1, 100, 1)  # rank ceil(6 * 0.9) = 6 > 5: an infinite interval
    with pytest.raises(ValueError, match="z"):
        binomial_band(100, 0.1, 100, 1, z=0.0)


def test_conformal_quantile_returns_one_type_whether_finite_or_not():
    # a 1-D set of scores gives a np.float64 both when the interval is finite and when n is too small
    finite = conformal_quantile(np.arange(1.0, 20.0), 0.1)
    with pytest.warns(RuntimeWarning, match="infinite"):
        infinite = conformal_quantile(np.arange(1.0, 5.0), 0.1)
    assert type(finite) is type(infinite) is np.float64 and np.isinf(infinite)
    with pytest.warns(RuntimeWarning):
        per_entry = conformal_quantile(np.ones((4, 3)), 0.1)
    assert isinstance(per_entry, np.ndarray) and per_entry.shape == (3,)
