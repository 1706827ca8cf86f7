"""Split conformal prediction for controlled trajectories (paper §5, the paper's Eq. (51)).

The predictor is the mean of ``M`` trajectories; the scores are ``|mean - calibration trajectory|`` for each
time step and state, and each (step, state) gets its own quantile (per-step bands: they promise coverage at
each step, not for whole trajectories). The quantile is the ``ceil((n + 1)(1 - alpha))``-th smallest of the
``n`` scores, i.e. the ``(1 - alpha)`` quantile of the scores with a point mass ``1/(n + 1)`` each and one at
``+inf``.

Two implementations that must agree: :func:`puncc_intervals` goes through PUNCC's calibrator (one
quantile per output: PUNCC's multi-output default would pool every step into one), and
:func:`conformal_intervals` is one vectorised sort, the library's fast path. The weighted variant for a
single time series (Barber et al. 2023) is :func:`weighted_conformal_quantile`, with the paper's
geometric weights from :func:`geometric_weights`. Coverage: :func:`coverage` of one set of intervals,
:func:`repeated_coverage` over fresh calibration and test sets, and :func:`binomial_band`, the spread that
coverage estimate has when the guarantee holds.
"""

from __future__ import annotations

import math
import warnings
from numbers import Real

import numpy as np

from ._checks import check_positive, check_positive_int

__all__ = ["conformal_rank", "conformal_quantile", "conformal_intervals", "puncc_intervals",
           "geometric_weights", "barber_normalise", "weighted_conformal_quantile", "coverage",
           "repeated_coverage", "binomial_band"]


def _check_alpha(alpha) -> float:
    if isinstance(alpha, bool) or not isinstance(alpha, Real) or not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    return float(alpha)


def conformal_rank(n: int, alpha: float) -> int:
    """``ceil((n + 1)(1 - alpha))``: the rank (1-based) of the score that bounds the interval. A rank
    above ``n`` means the level needs the point at infinity: too few calibration samples."""
    alpha = _check_alpha(alpha)
    check_positive_int(n, "n")
    # round first: (n + 1)(1 - alpha) is often an integer up to rounding (e.g. 19 * 0.95)
    return math.ceil(round((n + 1) * (1 - alpha), 9))


def conformal_quantile(scores, alpha: float, axis: int = 0) -> np.ndarray:
    """The split-conformal quantile of ``scores`` along ``axis``: an array with one value per remaining index,
    or a ``np.float64`` for 1-D ``scores``, in both cases ``inf`` (with a warning) when ``n`` is too small
    for the level (``alpha < 1 / (n + 1)``)."""
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim == 0 or scores.shape[axis] == 0:
        raise ValueError(f"scores must hold at least one calibration sample along axis {axis}, got shape {scores.shape}")
    if np.isnan(scores).any():
        raise ValueError("scores contains NaN")
    n = scores.shape[axis]
    k = conformal_rank(n, alpha)
    if k > n:
        warnings.warn(f"{n} calibration samples cannot give a {1 - alpha:.3g} interval (needs n >= "
                      f"{math.ceil(1 / alpha - 1)}): the interval is infinite", RuntimeWarning, stacklevel=2)
        shape = list(scores.shape)
        del shape[axis]
        return np.full(shape, np.inf) if shape else np.float64(np.inf)  # the type np.take gives below
    return np.take(np.partition(scores, k - 1, axis=axis), k - 1, axis=axis)


def _check_pair(prediction, calibration):
    prediction = np.asarray(prediction, dtype=np.float64)
    calibration = np.asarray(calibration, dtype=np.float64)
    if calibration.shape[1:] != prediction.shape:
        raise ValueError(f"calibration must have shape (samples, *{prediction.shape}), got {calibration.shape}")
    return prediction, calibration


def conformal_intervals(prediction, calibration, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-entry intervals ``prediction -+ q`` from calibration samples ``(n, *prediction.shape)``,
    with absolute-residual scores and :func:`conformal_quantile` along the samples."""
    prediction, calibration = _check_pair(prediction, calibration)
    q = conformal_quantile(np.abs(calibration - prediction), alpha, axis=0)
    return prediction - q, prediction + q


def puncc_intervals(prediction, calibration, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """The same intervals through PUNCC's ``BaseCalibrator`` (absolute-difference scores, constant
    intervals), with one quantile per output: ``correction`` gives every output the level ``alpha``
    (PUNCC's default is a Bonferroni split over the outputs, and its multi-output ``SplitCP`` pools them)."""
    from deel.puncc.api.calibration import BaseCalibrator
    from deel.puncc.api.nonconformity_scores import absolute_difference
    from deel.puncc.api.prediction_sets import constant_interval

    alpha = _check_alpha(alpha)
    prediction, calibration = _check_pair(prediction, calibration)
    n, shape = calibration.shape[0], prediction.shape
    flat = prediction.reshape(1, -1)
    calibrator = BaseCalibrator(nonconf_score_func=absolute_difference, pred_set_func=constant_interval)
    calibrator.fit(y_true=calibration.reshape(n, -1), y_pred=np.repeat(flat, n, axis=0))
    per_output = lambda a: np.full(flat.shape[1], a)  # noqa: E731
    lower, upper = calibrator.calibrate(y_pred=flat, alpha=alpha, correction=per_output)
    return np.asarray(lower).reshape(shape), np.asarray(upper).reshape(shape)


def geometric_weights(n: int, rho: float) -> np.ndarray:
    """``w_k = rho^(n - 1 - k)`` for ``k = 0 .. n - 1``: the paper's ``rho^(N_T - k)``, the newest
    observation weighted 1."""
    n = check_positive_int(n, "n")
    if isinstance(rho, bool) or not isinstance(rho, Real) or not 0 < rho < 1:
        raise ValueError(f"rho must be in (0, 1), got {rho!r}")
    return float(rho) ** np.arange(n - 1, -1, -1, dtype=np.float64)


def barber_normalise(weights) -> np.ndarray:
    """``(w_1 / W, ..., w_n / W, 1 / W)`` with ``W = sum(w) + 1``: the calibration points' weights and,
    last, the test point's (Barber et al. 2023; the paper's normalisation). Sums to one."""
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or len(w) == 0 or not np.isfinite(w).all() or (w < 0).any():
        raise ValueError("weights must be a non-empty vector of finite values >= 0")
    W = w.sum() + 1
    return np.append(w / W, 1 / W)


def weighted_conformal_quantile(scores, weights, alpha: float, *, use_puncc: bool = True) -> float:
    """The ``(1 - alpha)`` quantile of ``sum_j w~_j delta_{s_j} + w~_{n+1} delta_{+inf}`` with the
    normalised weights of :func:`barber_normalise`: the smallest score whose cumulative weight reaches
    ``1 - alpha`` (``inf``, with a warning, when only the point at infinity does). ``use_puncc``: through
    ``deel.puncc.api.utils.quantile``; otherwise a direct sort and cumulative sum."""
    alpha = _check_alpha(alpha)
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim != 1 or len(scores) == 0 or np.isnan(scores).any():
        raise ValueError("scores must be a non-empty vector without NaN")
    w = barber_normalise(weights)
    if len(w) != len(scores) + 1:
        raise ValueError(f"weights must have one entry per score ({len(scores)}), got {len(w) - 1}")
    augmented = np.append(scores, np.inf)
    if use_puncc:
        from deel.puncc.api.utils import quantile

        q = float(quantile(augmented, 1 - alpha, w=w))
    else:
        order = np.argsort(augmented, kind="stable")
        reached = np.cumsum(w[order]) >= 1 - alpha
        q = float(augmented[order][np.argmax(reached)])
    if math.isinf(q):
        warnings.warn("the weights leave less than 1 - alpha on the calibration scores: the interval is infinite",
                      RuntimeWarning, stacklevel=2)
    return q


def coverage(samples, lower, upper) -> tuple[np.ndarray, float]:
    """Per-entry coverage (share of ``samples`` ``(n, *shape)`` inside ``[lower, upper]``) and the share of
    samples inside at every entry at once (the simultaneous coverage of whole trajectories)."""
    samples = np.asarray(samples, dtype=np.float64)
    inside = (samples >= lower) & (samples <= upper)
    return inside.mean(0), float(inside.reshape(len(samples), -1).all(1).mean())


def repeated_coverage(prediction, draw, alpha: float, *, repeats: int, calibration: int, test: int):
    """Coverage of fresh test samples by intervals from fresh calibration sets, ``repeats`` times: in each
    repetition ``draw(calibration)`` samples give the intervals (:func:`conformal_intervals` around
    ``prediction``), then ``draw(test)`` samples are scored (:func:`coverage`). ``draw(n)`` returns ``n`` new
    samples ``(n, *prediction.shape)``.

    Returns the per-entry coverage averaged over the repetitions (``prediction.shape``), and each repetition's
    coverage over all entries and its simultaneous coverage (both ``(repeats,)``)."""
    alpha = _check_alpha(alpha)
    repeats = check_positive_int(repeats, "repeats")
    calibration = check_positive_int(calibration, "calibration")
    test = check_positive_int(test, "test")
    if not callable(draw):
        raise ValueError(f"draw must be a function of the number of samples, got {type(draw).__name__}")
    per_entry, overall, simultaneous = [], [], []
    for _ in range(repeats):
        lower, upper = conformal_intervals(prediction, draw(calibration), alpha)
        entry, whole = coverage(draw(test), lower, upper)
        per_entry.append(entry)
        overall.append(float(entry.mean()))
        simultaneous.append(whole)
    return np.mean(per_entry, axis=0), np.array(overall), np.array(simultaneous)


def binomial_band(n_calibration: int, alpha: float, n_test: int, repeats: int, z: float = 4.0) -> tuple[float, float, float]:
    """The expected coverage of a split-conformal interval and a ``z``-standard-deviation band for its estimate
    from :func:`repeated_coverage` at one entry: the share of ``n_test`` test points covered, averaged over
    ``repeats`` independent calibration sets of ``n_calibration`` exchangeable samples.

    Given its calibration set an interval covers a new point with probability ``C ~ Beta(k, n + 1 - k)``
    (``k`` the :func:`neuralcontrol.conformal.conformal_rank`, ``n = n_calibration``), mean ``m = k / (n + 1)``, and the covered test
    points are ``Binomial(n_test, C)``: one set's share has variance
    ``Var C + (m (1 - m) - Var C) / n_test`` (a beta-binomial share), the average over the sets that over
    ``repeats``. Returns ``(m, m - z sd, m + z sd)``."""
    alpha = _check_alpha(alpha)
    n = check_positive_int(n_calibration, "n_calibration")
    n_test = check_positive_int(n_test, "n_test")
    repeats = check_positive_int(repeats, "repeats")
    z = check_positive(z, "z")
    k = conformal_rank(n, alpha)
    if k > n:
        raise ValueError(f"n_calibration = {n} cannot give a {1 - alpha:.3g} interval (needs n >= "
                         f"{math.ceil(1 / alpha - 1)}): it is infinite and covers every point")
    mean = k / (n + 1)
    beta_var = k * (n + 1 - k) / ((n + 1) ** 2 * (n + 2))
    sd = math.sqrt((beta_var + (mean * (1 - mean) - beta_var) / n_test) / repeats)
    return mean, mean - z * sd, mean + z * sd
