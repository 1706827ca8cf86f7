"""§5 of the paper: conformal prediction intervals for NODEC-controlled trajectories under noise (Fig. 14).

:class:`Setup` holds every parameter of the section's experiment (§4's NODEC experiment among them) and
:func:`experiment` runs it for one seed (the page's run is seed 0, the seed study runs the others).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ...conformal import conformal_intervals, repeated_coverage
from ...dynamics import CubicVelocity
from ...dynamics.continuous import euler_maruyama
from . import mpc

__all__ = ["Setup", "ConformalRun", "experiment", "noisy_trajectories"]


@dataclass(frozen=True)
class Setup:
    """The section's experiment: §4's NODEC (``nodec``, trained from the experiment's seed), the noise
    (initial states ``x0 + N(0, sigma0^2)``, a Wiener process of intensity ``sigma`` on each state, ``steps``
    Euler–Maruyama steps to ``T``), the predictor (the mean of ``predictor_paths`` paths), the sizes of a
    calibration and a test set, the level ``alpha``, and the ``repeats`` calibration sets coverage is averaged
    over. ``rho`` and ``weighted_from``: the geometric weights of the single-path method and its first step."""

    nodec: mpc.Setup = mpc.Setup()
    sigma0: float = 0.02
    sigma: float = 0.1
    steps: int = 200
    predictor_paths: int = 100
    calibration: int = 100
    test: int = 1000
    alpha: float = 0.1
    repeats: int = 20
    rho: float = 0.95
    weighted_from: int = 20

    def grid(self) -> np.ndarray:
        """The ``steps + 1`` times of the noisy paths."""
        return np.linspace(0.0, self.nodec.T, self.steps + 1)


def noisy_trajectories(controller, n: int, setup: Setup, *, generator: torch.Generator) -> np.ndarray:
    """The section's noisy system: ``n`` Euler–Maruyama paths (:func:`neuralcontrol.euler_maruyama`) of
    ``dx1 = x2^3 dt + sigma dW1``, ``dx2 = u(t) dt + sigma dW2`` from ``x0 + N(0, sigma0^2)``. The NODEC is
    open loop, so ``u`` is evaluated once on the grid and held over each step. Returns ``(n, steps + 1, 2)``."""
    t = torch.linspace(0.0, setup.nodec.T, setup.steps + 1, dtype=torch.float64)
    with torch.no_grad():
        u = controller(t[:-1], None).to(torch.float64)[:, None, :]
    start = (torch.tensor(setup.nodec.x0, dtype=torch.float64)
             + setup.sigma0 * torch.randn(n, 2, generator=generator, dtype=torch.float64))
    paths = euler_maruyama(CubicVelocity(), start, t, sigma=setup.sigma, generator=generator, u=u)
    return paths.transpose(0, 1).numpy()


@dataclass
class ConformalRun:
    """One seed of the experiment: §4's run, the predictor ``(steps + 1, 2)``, one calibration and one test set
    with the intervals of that calibration set, and the coverage over ``repeats`` fresh pairs of sets
    (:func:`neuralcontrol.repeated_coverage`): per entry averaged over them, and each one's overall and
    simultaneous coverage."""

    setup: Setup
    seed: int
    nodec: mpc.NODECRun
    predictor: np.ndarray
    calibration: np.ndarray
    test: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    per_entry: np.ndarray
    overall: np.ndarray
    simultaneous: np.ndarray

    def values(self) -> dict[str, float]:
        """What the seed study stores: the coverage over all steps and states, the lowest step's and the share
        of whole test paths inside the intervals at every step, each averaged over the repetitions."""
        return {"coverage": float(self.overall.mean()), "min_step_coverage": float(self.per_entry.min()),
                "simultaneous_coverage": float(self.simultaneous.mean())}


def experiment(seed: int = 0, setup: Setup = Setup()) -> ConformalRun:
    """Train §4's NODEC from ``seed``, then draw its noisy paths from ``seed`` too: the predictor's, one
    calibration and one test set, then ``repeats`` fresh calibration and test sets for the coverage."""
    nodec = mpc.experiment(seed, setup.nodec)
    generator = torch.Generator().manual_seed(seed)

    def draw(n: int) -> np.ndarray:
        return noisy_trajectories(nodec.nodec, n, setup, generator=generator)

    predictor = draw(setup.predictor_paths).mean(0)
    calibration, test = draw(setup.calibration), draw(setup.test)
    lower, upper = conformal_intervals(predictor, calibration, setup.alpha)
    per_entry, overall, simultaneous = repeated_coverage(predictor, draw, setup.alpha, repeats=setup.repeats,
                                                         calibration=setup.calibration, test=setup.test)
    return ConformalRun(setup, seed, nodec, predictor, calibration, test, lower, upper, per_entry, overall,
                        simultaneous)
