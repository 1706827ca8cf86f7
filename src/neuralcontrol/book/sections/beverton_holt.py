"""§2.1 of the paper: harvesting a Beverton–Holt population, Pontryagin vs direct vs NNC (Fig. 2)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import pandas as pd
import torch
from torch import nn

from ...baselines import DirectResult, SweepResult, best_constant_control, beverton_holt_sweep, direct_optimum
from ...controllers import NNC, SigmoidBound
from ...dynamics import BevertonHolt, harvest_benefit, rollout
from ...training import TrainResult, late_gain, train, train_members, trajectory_loss

__all__ = ["NNCConfig", "Setup", "BevertonHoltRun", "experiment", "train_nnc", "optimal_harvest", "direct_harvest",
           "best_losses", "initialisation_study", "best_constant_harvest", "x0_sweep"]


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


@dataclass(frozen=True)
class Setup:
    """Every parameter of the section: the instance of Fig. 2 (``T, gamma, a, c, r`` from the paper, ``x0``
    this book's choice), the NNC and its training (``config``), and the page's two side studies: the
    initialisations compared on ``ensemble_seeds`` (``default_config``: PyTorch's initialisation with the step
    fed on ``[0, 1]``, against ``config``), and the initial populations ``x0s`` of the ``x0`` sweep."""

    T: int = 10
    gamma: float = 1.0
    a: float = 0.1
    c: float = 10.0
    r: float = 1.5
    x0: float = 1.0
    config: NNCConfig = NNCConfig()
    default_config: NNCConfig = NNCConfig(bias_init=None, centered_time=False)
    ensemble_seeds: tuple[int, ...] = tuple(range(8))
    x0s: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0, 5.0, 8.0)

    @property
    def system(self) -> BevertonHolt:
        return BevertonHolt(r=self.r, a=self.a)

    @property
    def J1(self):
        return harvest_benefit(self.system, self.gamma, self.c)

    def initial_state(self) -> torch.Tensor:
        return torch.tensor([[self.x0]], dtype=torch.float64)


@lru_cache(maxsize=None)
def optimal_harvest(setup: Setup) -> SweepResult:
    """The optimal control from ``setup.x0`` by Pontryagin's forward–backward sweep (the same for every seed)."""
    return beverton_holt_sweep(setup.system, setup.x0, setup.T, gamma=setup.gamma, c=setup.c)


@lru_cache(maxsize=None)
def direct_harvest(setup: Setup) -> DirectResult:
    """The direct optimum: L-BFGS-B on ``J1`` over the ``T`` controls in ``[0, 1]``."""
    return direct_optimum(setup.system, setup.J1, setup.initial_state(), setup.T, maximize=True)


def train_nnc(setup: Setup, seed: int = 0, progress: bool = False) -> TrainResult:
    """Train the open-loop NNC ``setup.config`` on ``-J1`` from ``setup.x0``; the best model is kept. ``seed`` is
    set before the network is built, so it alone reproduces the run."""
    config = setup.config
    loss = trajectory_loss(setup.system, setup.J1, setup.initial_state(), setup.T, maximize=True)
    return train(lambda: config.controller(setup.T), loss, epochs=config.epochs, lr=config.lr,
                 optimizer=config.optimizer, seed=seed, progress=progress, description="Beverton-Holt NNC")


@dataclass
class BevertonHoltRun:
    """The three solutions of Fig. 2 for one seed: the Pontryagin sweep, the direct optimum, the trained NNC
    (``fit``) and the NNC's control ``u`` and population ``x`` re-rolled out, with their ``J_nnc``."""

    setup: Setup = field(repr=False)
    sweep: SweepResult
    direct: DirectResult
    fit: TrainResult
    u: torch.Tensor = field(repr=False)
    x: torch.Tensor = field(repr=False)
    J_nnc: float = float("nan")

    def values(self) -> dict[str, float]:
        """What the seed study records: the relative gap of the best training loss to the optimum ``J1*``,
        that ``J1``, the epoch it was reached at and the late gain of the training history."""
        J_star, J = optimal_harvest(self.setup).J, -self.fit.best_loss
        return {"gap": (J_star - J) / J_star, "J1": J, "best_epoch": self.fit.best_epoch,
                "late_gain": late_gain(self.fit.history)}


def experiment(seed: int = 0, setup: Setup = Setup()) -> BevertonHoltRun:
    """Fig. 2 for one seed: the sweep and the direct optimum, the NNC trained from ``seed`` and its rollout."""
    sweep, direct = optimal_harvest(setup), direct_harvest(setup)
    fit = train_nnc(setup, seed=seed)
    with torch.no_grad():
        u = fit.best_model.schedule(setup.T)[:, None, :]
        x, u = rollout(setup.system, setup.initial_state(), setup.T, u=u)
        J = float(setup.J1(x, u))
    return BevertonHoltRun(setup=setup, sweep=sweep, direct=direct, fit=fit, u=u[:, 0, 0], x=x[:, 0, 0], J_nnc=J)


def best_losses(setup: Setup, seeds) -> list[float]:
    """The best training loss ``-J1`` of :func:`train_nnc` for each seed, every seed trained at once
    (:func:`neuralcontrol.train_members`)."""
    config, seeds = setup.config, tuple(seeds)
    x0 = setup.initial_state().expand(len(seeds), 1)

    def loss_fn(model, epoch: int) -> torch.Tensor:  # one loss per member
        x, u = rollout(setup.system, x0, setup.T, u=model.schedule(setup.T))
        return -setup.J1(x, u)

    return train_members(lambda: config.controller(setup.T), seeds, loss_fn, epochs=config.epochs, lr=config.lr,
                         optimizer=config.optimizer, description="Beverton-Holt NNC seeds")


def initialisation_study(setup: Setup) -> pd.DataFrame:
    """Relative gap ``(J* - J_nnc) / J*`` of the best model for each seed of ``setup.ensemble_seeds``, with
    PyTorch's initialisation (``default_config``) and with this book's (``config``)."""
    J_star = optimal_harvest(setup).J
    configs = {"default": setup.default_config, "ours": setup.config}
    rows = {name: [(J_star + best) / J_star for best in best_losses(replace(setup, config=config),
                                                                     setup.ensemble_seeds)]
            for name, config in configs.items()}
    table = pd.DataFrame(rows, index=pd.Index(list(setup.ensemble_seeds), name="seed")).T
    table.insert(0, "median", table.median(axis=1))
    table.insert(1, "seeds within 1%", (table.iloc[:, 1:] <= 0.01).sum(axis=1))
    return table


def best_constant_harvest(setup: Setup) -> float:
    """The largest J1 reachable with one harvest fraction for all k: what a collapsed NNC can reach."""

    return best_constant_control(setup.system, setup.J1, setup.initial_state(), setup.T, maximize=True)[1]


def x0_sweep(setup: Setup) -> tuple[pd.DataFrame, dict[float, SweepResult]]:
    """Sweep and direct optimum for each initial population of ``setup.x0s``; their J1 must agree."""
    rows, sweeps = [], {}
    for x0 in setup.x0s:
        sweep, direct = optimal_harvest(replace(setup, x0=x0)), direct_harvest(replace(setup, x0=x0))
        sweeps[x0] = sweep
        rows.append({"x0": x0, "J1 sweep": sweep.J, "J1 direct": direct.J,
                     "max |u_sweep - u_direct|": float((sweep.u - direct.u[:, 0]).abs().max()),
                     "u_0": float(sweep.u[0]), "u_T-1": float(sweep.u[-1]),
                     "x grows first": bool(sweep.x[1] > sweep.x[0])})
    return pd.DataFrame(rows).set_index("x0"), sweeps
