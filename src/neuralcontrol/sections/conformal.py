"""§5 of the paper: conformal prediction intervals for NODEC-controlled trajectories under noise (Fig. 14)."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import torch

from ..conformal import conformal_intervals, conformal_rank, coverage
from ..dynamics import CubicVelocity
from ..dynamics.continuous import euler_maruyama
from ..plotting import COLORS

__all__ = ["noisy_trajectories", "repeated_coverage", "plot_figure14", "binomial_band"]


def noisy_trajectories(controller, n: int, *, T: float = 2.0, steps: int = 200, x0=(0.0, 1.0),
                       sigma0: float = 0.02, sigma: float = 0.1, generator: torch.Generator) -> np.ndarray:
    """The section's noisy system: ``n`` Euler–Maruyama paths (:func:`neuralcontrol.euler_maruyama`) of
    ``dx1 = x2^3 dt + sigma dW1``, ``dx2 = u(t) dt + sigma dW2`` from ``x0 + N(0, sigma0^2)``. The NODEC is
    open loop, so ``u`` is evaluated once on the grid and held over each step. Returns ``(n, steps + 1, 2)``."""
    t = torch.linspace(0.0, T, steps + 1, dtype=torch.float64)
    with torch.no_grad():
        u = controller(t[:-1], None).to(torch.float64)[:, None, :]
    start = torch.tensor(x0, dtype=torch.float64) + sigma0 * torch.randn(n, 2, generator=generator, dtype=torch.float64)
    paths = euler_maruyama(CubicVelocity(), start, t, sigma=sigma, generator=generator, u=u)
    return paths.transpose(0, 1).numpy()


def repeated_coverage(predictor: np.ndarray, draw, alpha: float, *, repeats: int, calibration: int, test: int):
    """Coverage of fresh test paths by intervals from fresh calibration sets, ``repeats`` times: the
    per-entry coverage averaged over repetitions, and each repetition's overall and simultaneous
    coverage. ``draw(n)`` returns ``n`` new paths."""
    per_entry, overall, simultaneous = [], [], []
    for _ in range(repeats):
        lower, upper = conformal_intervals(predictor, draw(calibration), alpha)
        entry, whole = coverage(draw(test), lower, upper)
        per_entry.append(entry)
        overall.append(float(entry.mean()))
        simultaneous.append(whole)
    return np.mean(per_entry, axis=0), np.array(overall), np.array(simultaneous)


def binomial_band(n_calibration: int, alpha: float, n_test: int, repeats: int, z: float = 4.0) -> tuple[float, float, float]:
    """Expected coverage ``k / (n + 1)`` (``k`` the conformal rank) and a ``z``-standard-deviation band for
    a coverage estimate averaged over ``repeats`` calibration sets of ``n`` with ``n_test`` test points
    each: given its calibration set an interval covers with probability ``Beta(k, n + 1 - k)``, and the
    test points add binomial noise."""
    k = conformal_rank(n_calibration, alpha)
    mean = k / (n_calibration + 1)
    beta_var = k * (n_calibration + 1 - k) / ((n_calibration + 1) ** 2 * (n_calibration + 2))
    sd = math.sqrt((beta_var + mean * (1 - mean) / n_test) / repeats)
    return mean, mean - z * sd, mean + z * sd


def plot_figure14(t: np.ndarray, predictor: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  test_paths: np.ndarray) -> plt.Figure:
    """Fig. 14: the mean path, the 90 % bands and test paths, one panel per state."""
    fig, axes = plt.subplots(1, 2)
    for i, ax in enumerate(axes):
        ax.plot(t, test_paths[:, :, i].T, color=COLORS["reference"], lw=0.5, alpha=0.5)
        ax.fill_between(t, lower[:, i], upper[:, i], color=COLORS["baseline"], alpha=0.25, label="90 % interval")
        ax.plot(t, predictor[:, i], color=COLORS["baseline"], lw=2, label="mean of $M$ paths")
        ax.set(xlabel="$t$", ylabel=f"$x_{i + 1}(t)$", title=f"({'ab'[i]}) $x_{i + 1}$")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig
