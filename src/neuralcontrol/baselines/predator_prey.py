"""Baselines for the predator–prey NNC (paper §2.2): J2 on a grid of the two removal rates, and the gradient of
J2 by finite differences of the ABM itself, against which the surrogate gradient is checked."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

from ..controllers.removal import RemovalNNC, removal_control
from ..dynamics.abm_rollout import controlled_rollout
from ..dynamics.predator_prey import ABMState, PredatorPreyABM, j2_loss, reached_means

__all__ = ["RemovalGridResult", "removal_grid_search", "ABMGradientCheck", "abm_gradient_check"]


@dataclass
class RemovalGridResult:
    """J2 and the reached means ``(len(w1s), len(w2s), 2)`` on a grid of ``w``, for ``targets``.

    ``best`` is the grid point with the lowest J2. ``response`` and ``fitted_optimum`` come from a
    least-squares plane ``m(w) = m_0 + S w`` through all grid points' reached means: the ``w`` where the
    plane meets the targets, far less noisy than the arg-min of a few realisations per point.
    """

    w1s: np.ndarray
    w2s: np.ndarray
    J: np.ndarray
    means: np.ndarray
    targets: np.ndarray
    best: tuple[float, float] = field(init=False)
    response: np.ndarray = field(init=False)
    fitted_optimum: tuple[float, float] = field(init=False)

    def __post_init__(self):
        i, j = np.unravel_index(np.argmin(self.J), self.J.shape)
        self.best = (float(self.w1s[i]), float(self.w2s[j]))
        W1, W2 = np.meshgrid(self.w1s, self.w2s, indexing="ij")
        design = np.column_stack([np.ones(W1.size), W1.ravel(), W2.ravel()])
        coef, *_ = np.linalg.lstsq(design, self.means.reshape(-1, 2), rcond=None)
        self.response = coef[1:].T  # S[species, i] = d m_species / d w_i
        w = np.linalg.solve(self.response, np.asarray(self.targets, dtype=float) - coef[0])
        self.fitted_optimum = (float(w[0]), float(w[1]))


def removal_grid_search(abm: PredatorPreyABM, bank: ABMState, w1s, w2s, targets: torch.Tensor, *, steps: int,
                        last: int, seed: int) -> RemovalGridResult:
    """J2 on a grid: every grid point controls a copy of every bank state, all in one batch (one
    tensor program, each replica with its own ``w``)."""
    w1s, w2s = np.asarray(w1s, dtype=float), np.asarray(w2s, dtype=float)
    if w1s.ndim != 1 or w2s.ndim != 1 or w1s.size < 2 or w2s.size < 2:
        raise ValueError("w1s and w2s must each hold at least two grid values (the fitted plane needs them)")
    grid = torch.tensor([(a, b) for a in w1s for b in w2s], dtype=torch.float64)
    G, R = grid.shape[0], bank.replicas
    state = bank.tile(G, seed=seed)  # replica r * G + g is bank state r under grid point g
    w = grid.repeat(R, 1)
    run = controlled_rollout(abm, state, lambda x: removal_control(x, w), steps)
    means = reached_means(run.x, last).view(R, G, 2).mean(0)
    J = j2_loss(means[:, None, :], targets)  # each grid point's replica-averaged state, already averaged
    shape = (len(w1s), len(w2s))
    return RemovalGridResult(w1s, w2s, J.view(shape).numpy(), means.view(*shape, 2).numpy(), targets.numpy())


@dataclass
class ABMGradientCheck:
    """dJ2/dw at ``w``: central finite differences of the ABM with their standard errors, and the
    surrogate gradient for each response matrix tried (name -> gradient). ``response`` ``(i, species)``:
    d reached mean / d w_i by the finite differences, with ``response_se``."""

    finite_differences: np.ndarray
    finite_differences_se: np.ndarray
    surrogate: dict[str, np.ndarray]
    response: np.ndarray
    response_se: np.ndarray

    def cosine(self, name: str) -> float:
        """The cosine between the surrogate gradient ``name`` and the finite differences."""
        g, fd = torch.from_numpy(self.surrogate[name]), torch.from_numpy(self.finite_differences)
        return float(g @ (fd / fd.norm()) / g.norm())


def abm_gradient_check(abm: PredatorPreyABM, bank: ABMState, w, surrogates: dict[str, torch.Tensor],
                       targets: torch.Tensor, *, steps: int, last: int, h, seed: int) -> ABMGradientCheck:
    """dJ2/dw at ``w`` by central finite differences of the ABM (``w_i +- h_i``, each side on copies of
    the bank states, in one batch; standard errors from the spread over the bank's replicas) and by the
    surrogate gradient of :func:`neuralcontrol.controlled_rollout` with each matrix of ``surrogates``."""
    w = torch.as_tensor(w, dtype=torch.float64)
    h = torch.as_tensor(h, dtype=torch.float64)
    if w.shape != (2,) or h.shape != (2,) or not bool((h > 0).all()):
        raise ValueError(f"w and h must hold two numbers each, h > 0; got w={w.tolist()}, h={h.tolist()}")
    R = bank.replicas
    sides = torch.stack([w + torch.tensor([h[0], 0.0]), w - torch.tensor([h[0], 0.0]),
                         w + torch.tensor([0.0, h[1]]), w - torch.tensor([0.0, h[1]])])
    state = bank.tile(4, seed=seed)
    run = controlled_rollout(abm, state, lambda x: removal_control(x, sides.repeat(R, 1)), steps)
    m = reached_means(run.x, last).view(R, 4, 2)  # (replica, side, species)
    mean, se = m.mean(0), m.std(0) / math.sqrt(R)
    # response of the reached state to w_i, and the chain rule through J2 at the centre
    dm = torch.stack([(mean[0] - mean[1]) / (2 * h[0]), (mean[2] - mean[3]) / (2 * h[1])])  # (i, species)
    dm_se = torch.stack([(se[0] ** 2 + se[1] ** 2).sqrt() / (2 * h[0]), (se[2] ** 2 + se[3] ** 2).sqrt() / (2 * h[1])])
    centre = (mean[0] + mean[1] + mean[2] + mean[3]) / 4
    fd = 2 * (dm * (centre - targets)).sum(1)
    fd_se = 2 * ((dm_se * (centre - targets)) ** 2).sum(1).sqrt()
    surrogate = {}
    for name, matrix in surrogates.items():
        model = RemovalNNC(w.tolist())
        run = controlled_rollout(abm, bank.tile(1, seed=seed + 1), model, steps, A=matrix)
        J = j2_loss(reached_means(run.x, last), targets)
        (grad,) = torch.autograd.grad(J, model.theta)
        surrogate[name] = (grad / model.scale).numpy()
    return ABMGradientCheck(fd.numpy(), fd_se.numpy(), surrogate, dm.numpy(), dm_se.numpy())
