"""The predator–prey NNC (paper §2.2): its training loss J2 through the surrogate path and the averaging of its
last iterates, and the baselines it is measured against: J2 on a grid of the two removal rates, and the gradient
of J2 by finite differences of the ABM itself, against which the surrogate gradient is checked."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral

import numpy as np
import pandas as pd
import torch

from .._checks import check_nonnegative_int, check_positive_int
from ..controllers.removal import RemovalNNC, removal_control
from ..dynamics.abm_rollout import controlled_rollout
from ..dynamics.predator_prey import ABMState, PredatorPreyABM, j2_loss, reached_means

__all__ = ["RemovalLoss", "averaged_w", "RemovalGridResult", "removal_grid_search", "ABMGradientCheck",
           "abm_gradient_check", "RemovalEvaluation", "evaluate_removal"]

#: one epoch's record of :class:`RemovalLoss`: the reached prey and predators (averaged over the replicas) and the
#: ``w = (w1, w2)`` that reached them
Reached = tuple[float, float, float, float]


class RemovalLoss:
    """The training loss of a :class:`~neuralcontrol.RemovalNNC`, ``loss(model, epoch)`` for
    :func:`neuralcontrol.train`: the paper's Eq. (8) through the surrogate gradient.

    Epoch ``e`` forks every state of ``bank`` (``R`` realisations at the control onset) under the fresh seed
    ``10_000 * seed + e``, runs ``steps`` controlled steps of :func:`neuralcontrol.controlled_rollout` with the
    response matrix ``A`` (``(2, 2)``), takes each replica's reached means over the last ``last`` steps,
    ``m_r = (1/T') sum_k x_{T-T'+k, r}`` (``(R, 2)``), and returns

        J2 = || (1/R) sum_r m_r - (b*, c*) ||^2        (``targets`` = ``(b*, c*)``, shape ``(2,)``),

    a scalar with the surrogate gradient in ``w``. Every call also records ``(prey, predators, w1, w2)``: the
    replica-averaged reached state and the ``w`` that reached it (:meth:`record`).
    """

    def __init__(self, abm: PredatorPreyABM, bank: ABMState, A: torch.Tensor, targets: torch.Tensor, *, steps: int,
                 last: int, seed: int):
        if not isinstance(abm, PredatorPreyABM):
            raise ValueError(f"abm must be a PredatorPreyABM, got {type(abm).__name__}")
        if not isinstance(bank, ABMState):
            raise ValueError(f"bank must be an ABMState, got {type(bank).__name__}")
        if not torch.is_tensor(A) or A.shape != (2, 2) or not bool(torch.isfinite(A).all()):
            raise ValueError(f"A must be a finite (2, 2) tensor, got {tuple(A.shape) if torch.is_tensor(A) else A!r}")
        if not torch.is_tensor(targets) or targets.shape != (2,):
            shape = tuple(targets.shape) if torch.is_tensor(targets) else type(targets).__name__
            raise ValueError(f"targets must be a tensor of shape (2,), (b*, c*), got {shape}")
        self.steps = check_positive_int(steps, "steps")
        self.last = check_positive_int(last, "last")
        if self.last > self.steps:
            raise ValueError(f"last={last} exceeds the {steps} controlled steps")
        self.seed = check_nonnegative_int(seed, "seed")
        self.abm, self.bank, self.A, self.targets = abm, bank, A, targets
        self.reached: dict[int, Reached] = {}

    def __call__(self, model: RemovalNNC, epoch: int) -> torch.Tensor:
        state = self.bank.tile(1, seed=10_000 * self.seed + epoch)
        run = controlled_rollout(self.abm, state, model, self.steps, A=self.A)
        means = reached_means(run.x, self.last)
        self.reached[epoch] = tuple(float(v) for v in means.mean(0).detach()) + tuple(float(v) for v in model.w.detach())
        return j2_loss(means, self.targets)

    def record(self, epochs: int) -> list[Reached]:
        """The record of epochs ``0 .. epochs - 1`` (``nan`` for an epoch not run in this process, e.g. one before a
        training run resumed from its checkpoint)."""
        epochs = check_nonnegative_int(epochs, "epochs")
        nan = (float("nan"),) * 4
        return [self.reached.get(epoch, nan) for epoch in range(epochs)]


def averaged_w(reached: list[Reached], last: int) -> tuple[float, float]:
    """Iterate averaging: ``w = (1/n) sum_{e > E - n} w_e``, the mean ``w`` over the last ``n = last`` of ``E``
    epochs of a :class:`RemovalLoss` record (each entry ``(prey, predators, w1, w2)``). With a noisy loss the
    epoch with the lowest loss is partly a lucky draw; the average of the last iterates is not."""
    if isinstance(last, bool) or not isinstance(last, Integral) or not 1 <= last <= len(reached):
        raise ValueError(f"last must be an integer in [1, {len(reached)}] (the epochs of reached), got {last!r}")
    if any(len(r) != 4 for r in reached[-last:]):
        raise ValueError("reached must hold (prey, predators, w1, w2) per epoch")
    w = np.asarray([r[2:] for r in reached[-last:]], dtype=float)
    if not np.isfinite(w).all():
        raise ValueError(f"reached has no w for some of its last {last} epochs (run before a resume)")
    return float(w[:, 0].mean()), float(w[:, 1].mean())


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

    def table(self) -> pd.DataFrame:
        """One row per estimate: its two components and, for a surrogate, its cosine with the finite differences;
        ``attrs`` holds the ``response`` of the reached state and its s.e. (``"response s.e."``)."""
        rows = {"finite differences": self.finite_differences.tolist(),
                "finite differences (s.e.)": self.finite_differences_se.tolist()}
        rows.update({name: g.tolist() for name, g in self.surrogate.items()})
        table = pd.DataFrame(rows, index=["dJ2/dw1", "dJ2/dw2"]).T
        table["cosine with finite differences"] = [self.cosine(name) if name in self.surrogate else float("nan")
                                                   for name in table.index]
        index, columns = ["d/dw1", "d/dw2"], ["prey", "predators"]
        table.attrs["response"] = pd.DataFrame(self.response, index=index, columns=columns)
        table.attrs["response s.e."] = pd.DataFrame(self.response_se, index=index, columns=columns)
        return table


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


@dataclass
class RemovalEvaluation:
    """Removal controllers on the same realisations: their free counts (steps ``0..onset``) and states at the
    onset, and for each controller its controlled counts (the ``steps`` after the onset), its reached means
    ``(replicas, 2)`` and the individuals it removed per step over the last steps ``(replicas, 2)``."""

    free_counts: torch.Tensor
    onset: ABMState
    controlled: dict[str, torch.Tensor]
    reached: dict[str, np.ndarray]
    removed: dict[str, np.ndarray]

    def summary(self) -> pd.DataFrame:
        """One row per controller: the reached prey and predators (mean and s.d. over the realisations) and the
        mean number of each removed per step."""
        rows = []
        for name, m in self.reached.items():
            rows.append({"controller": name, "prey": m[:, 0].mean(), "prey sd": m[:, 0].std(ddof=1),
                         "predators": m[:, 1].mean(), "predators sd": m[:, 1].std(ddof=1),
                         "prey removed per step": self.removed[name][:, 0].mean(),
                         "predators removed per step": self.removed[name][:, 1].mean()})
        return pd.DataFrame(rows).set_index("controller")

    def realisation(self, name: str, replica: int = 0) -> np.ndarray:
        """One replica's counts over the free and the controlled steps, ``(free + controlled + 1, 3)``."""
        return torch.cat([self.free_counts[:, replica], self.controlled[name][1:, replica]]).numpy()


def evaluate_removal(abm: PredatorPreyABM, onset: ABMState, free_counts: torch.Tensor,
                     controllers: dict[str, tuple[float, float]], *, steps: int, last: int,
                     seed: int) -> RemovalEvaluation:
    """Each removal controller ``w`` (:func:`neuralcontrol.removal_control`) for ``steps`` steps from the states
    ``onset`` (reached after the free run ``free_counts``), every controller under the same ``seed``; the reached
    means and removals over the ``last`` steps."""
    steps, last = check_positive_int(steps, "steps"), check_positive_int(last, "last")
    if last > steps:
        raise ValueError(f"last={last} exceeds steps={steps}")
    controlled, reached, removed = {}, {}, {}
    for name, w in controllers.items():
        w = torch.tensor(w, dtype=torch.float64)
        run = controlled_rollout(abm, onset.tile(1, seed=seed), lambda x: removal_control(x, w), steps)
        controlled[name] = run.counts
        reached[name] = reached_means(run.x, last).numpy()
        removed[name] = run.removed[-last:].double().mean(0).numpy()
    return RemovalEvaluation(free_counts, onset, controlled, reached, removed)
