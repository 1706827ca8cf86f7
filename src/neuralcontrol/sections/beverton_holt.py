"""§2.1 of the paper: harvesting a Beverton–Holt population, Pontryagin vs direct vs NNC (Fig. 2)."""

from __future__ import annotations

from dataclasses import dataclass, field

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from torch import nn

from ..baselines import DirectResult, SweepResult, best_constant_control, beverton_holt_sweep, direct_optimum
from ..controllers import NNC, NNCEnsemble, SigmoidBound
from ..dynamics import BevertonHolt, harvest_benefit, rollout
from ..plotting import COLORS
from ..training import TrainResult, seed_everything, train, trajectory_loss

__all__ = ["Setup", "NNCConfig", "Comparison", "compare_methods", "train_nnc", "seed_study", "best_losses", "x0_sweep", "best_constant_harvest",
           "plot_population_and_control", "plot_x0_sweep"]


@dataclass(frozen=True)
class Setup:
    """The instance of Fig. 2: ``T, gamma, a, c, r`` from the paper; ``x0`` is this book's choice."""

    T: int = 10
    gamma: float = 1.0
    a: float = 0.1
    c: float = 10.0
    r: float = 1.5
    x0: float = 1.0

    @property
    def system(self) -> BevertonHolt:
        return BevertonHolt(r=self.r, a=self.a)

    @property
    def J1(self):
        return harvest_benefit(self.system, self.gamma, self.c)

    def initial_state(self, x0: float | None = None) -> torch.Tensor:
        return torch.tensor([[self.x0 if x0 is None else x0]], dtype=torch.float64)


@dataclass(frozen=True)
class NNCConfig:
    """The paper's NNC (five hidden layers of four ReLUs, open loop) and this book's training choices.

    The paper gives neither the output map, the input scaling, the initialisation, nor the optimiser
    settings; these are ours (see the section's text).
    """

    hidden: tuple[int, ...] = (4, 4, 4, 4, 4)
    epochs: int = 3000
    lr: float = 1e-2
    optimizer: str = "adam"
    bias_init: float | None = 0.1
    centered_time: bool = True

    def controller(self, T: int) -> NNC:
        return NNC(1, hidden=self.hidden, activation=nn.ReLU, output=SigmoidBound(0.0, 1.0),
                   time_range=(0, T - 1) if self.centered_time else (-(T - 1), T - 1),
                   bias_init=self.bias_init).double()


@dataclass
class Comparison:
    """The three solutions of Fig. 2: the Pontryagin sweep, the direct optimum, the trained NNC and its trajectory."""

    sweep: SweepResult
    direct: DirectResult
    nnc: TrainResult
    nnc_u: torch.Tensor = field(repr=False)
    nnc_x: torch.Tensor = field(repr=False)
    J_nnc: float = float("nan")


def train_nnc(setup: Setup, config: NNCConfig = NNCConfig(), seed: int = 0, progress: bool = False) -> TrainResult:
    """Train the open-loop NNC on ``-J1`` from ``setup.x0``; the best model is kept. ``seed`` is set before
    the network is built, so it alone reproduces the run."""
    loss = trajectory_loss(setup.system, setup.J1, setup.initial_state(), setup.T, maximize=True)
    return train(lambda: config.controller(setup.T), loss, epochs=config.epochs, lr=config.lr,
                 optimizer=config.optimizer, seed=seed, progress=progress, description="Beverton-Holt NNC")


def compare_methods(setup: Setup = Setup(), config: NNCConfig = NNCConfig(), seed: int = 0,
                    progress: bool = False) -> Comparison:
    """The three solutions of Fig. 2: Pontryagin sweep, direct L-BFGS-B optimum and the NNC."""
    sweep = beverton_holt_sweep(setup.system, setup.x0, setup.T, gamma=setup.gamma, c=setup.c)
    direct = direct_optimum(setup.system, setup.J1, setup.initial_state(), setup.T, maximize=True)
    fit = train_nnc(setup, config, seed, progress)
    with torch.no_grad():
        u = fit.best_model.schedule(setup.T)[:, None, :]
        x, u = rollout(setup.system, setup.initial_state(), setup.T, u=u)
        J = float(setup.J1(x, u))
    return Comparison(sweep=sweep, direct=direct, nnc=fit, nnc_u=u[:, 0, 0], nnc_x=x[:, 0, 0], J_nnc=J)


def seed_study(setup: Setup, configs: dict[str, NNCConfig], seeds: range, J_star: float) -> pd.DataFrame:
    """Relative gap ``(J* - J_nnc) / J*`` of the best model for each configuration and seed."""
    rows = {name: [(J_star + best) / J_star for best in best_losses(setup, config, seeds)]
            for name, config in configs.items()}
    table = pd.DataFrame(rows, index=pd.Index(list(seeds), name="seed")).T
    table.insert(0, "median", table.median(axis=1))
    table.insert(1, "seeds within 1%", (table.iloc[:, 1:] <= 0.01).sum(axis=1))
    return table


def best_losses(setup: Setup, config: NNCConfig, seeds) -> list[float]:
    """The best training loss ``-J1`` of :func:`train_nnc` for each seed, every seed trained at once as one
    :class:`~neuralcontrol.controllers.NNCEnsemble` (each member built after its own seed; the same losses
    as one run per seed, up to the rounding of batched products)."""
    members = []
    for seed in seeds:
        seed_everything(seed)
        members.append(config.controller(setup.T))
    x0 = setup.initial_state().expand(len(members), 1)
    losses = []

    def loss_fn(model: NNCEnsemble, epoch: int) -> torch.Tensor:
        x, u = rollout(setup.system, x0, setup.T, u=model.schedule(setup.T))
        J = -setup.J1(x, u)  # one loss per member, recorded before the step as train() records its loss
        losses.append(J.detach())
        return J.sum()

    train(NNCEnsemble(members), loss_fn, epochs=config.epochs, lr=config.lr, optimizer=config.optimizer,
          seed=None, progress=False, description="Beverton-Holt NNC seeds")
    return torch.stack(losses).min(0).values.tolist()


def best_constant_harvest(setup: Setup) -> float:
    """The largest J1 reachable with one harvest fraction for all k: what a collapsed NNC can reach."""

    return best_constant_control(setup.system, setup.J1, setup.initial_state(), setup.T, maximize=True)[1]


def x0_sweep(setup: Setup, x0s: list[float]) -> tuple[pd.DataFrame, dict[float, SweepResult]]:
    """Sweep and direct optimum for each initial population; their J1 must agree."""
    rows, sweeps = [], {}
    for x0 in x0s:
        sweep = beverton_holt_sweep(setup.system, x0, setup.T, gamma=setup.gamma, c=setup.c)
        direct = direct_optimum(setup.system, setup.J1, setup.initial_state(x0), setup.T, maximize=True)
        sweeps[x0] = sweep
        rows.append({"x0": x0, "J1 sweep": sweep.J, "J1 direct": direct.J,
                     "max |u_sweep - u_direct|": float((sweep.u - direct.u[:, 0]).abs().max()),
                     "u_0": float(sweep.u[0]), "u_T-1": float(sweep.u[-1]),
                     "x grows first": bool(sweep.x[1] > sweep.x[0])})
    return pd.DataFrame(rows).set_index("x0"), sweeps


def plot_population_and_control(solution: Comparison) -> plt.Figure:
    """Fig. 2: (a) population x_k and (b) control u_k, optimal control against the NNC."""
    fig, (ax_x, ax_u) = plt.subplots(1, 2)
    T = solution.sweep.u.shape[0]
    k = np.arange(T + 1)
    ax_x.plot(k, solution.sweep.x.numpy(), color=COLORS["optimum"], marker="o", label="OC (Pontryagin)")
    ax_x.plot(k, solution.nnc_x.numpy(), color=COLORS["nnc"], ls="--", marker="x", label="NNC")
    ax_u.plot(k[:-1], solution.sweep.u.numpy(), color=COLORS["optimum"], marker="o", label="OC (Pontryagin)")
    ax_u.plot(k[:-1], solution.nnc_u.numpy(), color=COLORS["nnc"], ls="--", marker="x", label="NNC")
    ax_x.set(xlabel="time step $k$", ylabel="population $x_k$", title="(a)")
    ax_u.set(xlabel="time step $k$", ylabel="harvest fraction $u_k$", title="(b)")
    ax_u.legend()
    fig.tight_layout()
    return fig


def plot_x0_sweep(sweeps: dict[float, SweepResult]) -> plt.Figure:
    """Optimal population and control for each initial population x0."""
    fig, (ax_x, ax_u) = plt.subplots(1, 2)
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(sweeps)))
    for color, (x0, sweep) in zip(colors, sweeps.items()):
        T = sweep.u.shape[0]
        ax_x.plot(np.arange(T + 1), sweep.x.numpy(), color=color, marker=".", label=f"$x_0 = {x0:g}$")
        ax_u.plot(np.arange(T), sweep.u.numpy(), color=color, marker=".")
    ax_x.set(xlabel="time step $k$", ylabel="population $x_k$", title="(a) optimal population")
    ax_u.set(xlabel="time step $k$", ylabel="harvest fraction $u_k$", title="(b) optimal control")
    ax_x.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig
