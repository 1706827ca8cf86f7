"""Split conformal prediction: the quantile's rank, coverage, PUNCC against the vectorised path, weights."""

import math

import numpy as np
import pytest

from neuralcontrol.conformal import (
    barber_normalise,
    conformal_intervals,
    conformal_quantile,
    conformal_rank,
    coverage,
    geometric_weights,
    puncc_intervals,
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
    # 30 independent Gaussian entries x 20 repetitions = 600 calibration sets of n = 100. Given its set, an
    # interval covers a new point with probability F(q) ~ Beta(k, n + 1 - k), k = 91: mean k / (n + 1) =
    # 0.901, variance k (n + 1 - k) / ((n + 1)^2 (n + 2)). Each set is tested on 500 points (binomial
    # noise on top). The mean over the 600 must lie within 4 standard deviations of 91 / 101.
    rng = np.random.default_rng(0)
    covered = []
    for _ in range(20):
        calib = rng.normal(size=(100, 30))
        test = rng.normal(size=(500, 30))
        lower, upper = conformal_intervals(np.zeros(30), calib, 0.1)
        per_entry, _ = coverage(test, lower, upper)
        covered.append(per_entry)
    covered = np.concatenate(covered)
    n, k = 100, 91
    beta_var = k * (n + 1 - k) / ((n + 1) ** 2 * (n + 2))
    sd = math.sqrt((beta_var + 0.9 * 0.1 / 500) / len(covered))
    assert abs(covered.mean() - k / (n + 1)) < 4 * sd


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


def test_conformal_quantile_returns_one_type_whether_finite_or_not():
    # a 1-D set of scores gives a np.float64 both when the interval is finite and when n is too small
    finite = conformal_quantile(np.arange(1.0, 20.0), 0.1)
    with pytest.warns(RuntimeWarning, match="infinite"):
        infinite = conformal_quantile(np.arange(1.0, 5.0), 0.1)
    assert type(finite) is type(infinite) is np.float64 and np.isinf(infinite)
    with pytest.warns(RuntimeWarning):
        per_entry = conformal_quantile(np.ones((4, 3)), 0.1)
    assert isinstance(per_entry, np.ndarray) and per_entry.shape == (3,)
