"""§3.1 of the paper: moving a block with minimal work (Fig. 9)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from torch import nn

from ..controllers import ClampBound, NODEC, SigmoidBound
from ..dynamics import BlockMove, Solution, solve
from ..dynamics.block_move import mechanical_work, terminal_error
from ..plotting import COLORS
from ..training import TrainResult, train

__all__ = ["Setup", "terminal_loss", "train_nodec", "sweep", "mu_sweep", "plot_solution", "plot_sweep", "plot_mu_sweep"]

ACTIVATIONS = {"ELU": nn.ELU, "ReLU": nn.ReLU}


@dataclass(frozen=True)
class Setup:
    """The paper's instance: ``(x, v)(0) = (0, 1)``, target ``(1, 1)``, ``T = 1``, ``0 <= u <= 2``
    (a clamp on the NODEC's output); ``points`` grid points for the solution, the work and the plots;
    dopri5 at ``rtol``, ``atol`` (float64)."""

    T: float = 1.0
    x0: tuple[float, float] = (0.0, 1.0)
    target: tuple[float, float] = (1.0, 1.0)
    u_bounds: tuple[float, float] = (0.0, 2.0)
    points: int = 101
    method: str = "dopri5"
    rtol: float = 1e-7
    atol: float = 1e-9

    @property
    def solver(self) -> dict:
        return {"method": self.method, "rtol": self.rtol, "atol": self.atol}

    def grid(self) -> torch.Tensor:
        return torch.linspace(0.0, self.T, self.points, dtype=torch.float64)

    def initial_state(self) -> torch.Tensor:
        return torch.tensor([self.x0], dtype=torch.float64)

    def controller(self, depth: int, width: int = 6, activation: str = "ELU", init: str = "constant",
                   init_value: float = 1e-2, bound: str = "clamp") -> NODEC:
        """``bound``: ``"clamp"`` (the identity inside ``u_bounds``, zero gradient outside) or
        ``"sigmoid"`` (``u = lower + (upper - lower) sigmoid(z)``, never a zero gradient)."""
        if bound not in ("clamp", "sigmoid"):
            raise ValueError(f"bound must be 'clamp' or 'sigmoid', got {bound!r}")
        output = ClampBound(*self.u_bounds) if bound == "clamp" else SigmoidBound(*self.u_bounds)
        return NODEC(1, hidden=(width,) * depth, activation=ACTIVATIONS[activation], init=init,
                     init_value=init_value, output=output).double()

    def solve(self, controller) -> Solution:
        return solve(BlockMove(), controller, self.initial_state(), self.grid(), **self.solver)


def terminal_loss(solution: Solution, setup: Setup) -> torch.Tensor:
    """J4 of the section's one trajectory (:func:`neuralcontrol.terminal_error` against ``setup.target``)."""
    return terminal_error(solution, setup.target)[0]


def train_nodec(setup: Setup, model: NODEC | Callable[[], NODEC], *, epochs: int = 100, lr: float = 5e-3,
                mu: float = 0.0, seed: int = 0) -> TrainResult:
    """Adam on ``J4`` (``mu = 0``) or ``J5 = J4 + mu W``; the best model is kept. ``model`` is a NODEC or a
    function that builds one: then ``seed`` is set before it is built (a random initialisation)."""

    def loss_fn(model, epoch):
        s = setup.solve(model)
        J = terminal_loss(s, setup)
        return J + mu * mechanical_work(s)[0] if mu else J

    return train(model, loss_fn, epochs=epochs, lr=lr, seed=seed, progress=False, description="block move")


def sweep(setup: Setup, depths, widths, activations=("ELU", "ReLU"), *, epochs: int = 100, lr: float = 5e-3) -> pd.DataFrame:
    """Best J4 over ``epochs`` for 6-neuron networks of each depth and single-layer networks of each
    width, every weight and bias initialised to 1e-2 (the paper's Fig. 9 (b))."""
    rows = []
    for activation in activations:
        for depth, width in [(d, 6) for d in depths] + [(1, w) for w in widths]:
            model = setup.controller(depth, width, activation)
            result = train_nodec(setup, model, epochs=epochs, lr=lr)
            rows.append({"activation": activation, "hidden layers": depth, "neurons per layer": width,
                         "neurons": depth * width, "best J4": result.best_loss, "best epoch": result.best_epoch})
    return pd.DataFrame(rows)


def mu_sweep(setup: Setup, mus, *, epochs: int = 100, lr: float = 0.1, seed: int = 0) -> pd.DataFrame:
    """J5 = J4 + mu W with 8 x 6 ELUs, Kaiming-uniform weights and biases 1e-2, Adam lr 0.1: for
    each ``mu``, the best model's terminal error J4, work W, max |u - 1| and its epoch. The bound is the sigmoid:
    a learning rate of 0.1 throws a clamped network outside [0, 2], where its gradient is zero."""
    rows = []
    for mu in mus:
        result = train_nodec(setup, lambda: setup.controller(8, 6, "ELU", init="kaiming", bound="sigmoid"),
                             epochs=epochs, lr=lr, mu=mu, seed=seed)
        with torch.no_grad():
            s = setup.solve(result.best_model)
        rows.append({"mu": mu, "J4": float(terminal_loss(s, setup)), "W": float(mechanical_work(s)[0]),
                     "max |u - 1|": float((s.u[:, 0, 0] - 1).abs().max()), "best epoch": result.best_epoch})
    return pd.DataFrame(rows)


def plot_solution(setup: Setup, solution: Solution) -> plt.Figure:
    """Fig. 9 (a): x(t) and u(t) of the NODEC against the optimum u* = 1, x*(t) = t."""
    t = solution.t.numpy()
    fig, (ax_x, ax_u) = plt.subplots(1, 2)
    ax_x.plot(t, t, color=COLORS["optimum"], lw=3, alpha=0.5, label="OC")
    ax_x.plot(t, solution.x[:, 0, 0].detach().numpy(), color=COLORS["nnc"], ls="--", label="NODEC")
    ax_u.plot(t, np.ones_like(t), color=COLORS["optimum"], lw=3, alpha=0.5, label="OC")
    ax_u.plot(t, solution.u[:, 0, 0].detach().numpy(), color=COLORS["nnc"], ls="--", label="NODEC")
    ax_x.set(xlabel="$t$", ylabel="$x(t)$", title="(a) position")
    ax_u.set(xlabel="$t$", ylabel="$u(t)$", title="(a) control")
    ax_u.legend()
    fig.tight_layout()
    return fig


def plot_sweep(table: pd.DataFrame) -> plt.Figure:
    """Fig. 9 (b): best J4 against the number of neurons."""
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    styles = {("ELU", True): ("s", COLORS["nnc"]), ("ReLU", True): ("o", COLORS["baseline"]),
              ("ELU", False): ("D", COLORS["nnc"]), ("ReLU", False): ("x", COLORS["baseline"])}
    for (activation, deep), marker_color in styles.items():
        rows = table[table["activation"] == activation]
        # a network of one layer of 6 belongs to both series: the first point of the deep one, one of the wide one
        group = rows[rows["neurons per layer"] == 6] if deep else rows[rows["hidden layers"] == 1]
        group = group.drop_duplicates(["hidden layers", "neurons per layer"]).sort_values("neurons")
        if group.empty:
            continue
        marker, color = marker_color
        label = f"{activation}, " + ("6 per layer" if deep else "one layer")
        ax.loglog(group["neurons"], group["best J4"], marker=marker, color=color, ls="-" if deep else ":",
                  mfc="none" if marker != "x" else None, label=label)
    ax.axhline(1e-7, color=COLORS["reference"], ls="--", lw=1, label="$10^{-7}$ (paper)")
    ax.set(xlabel="neurons", ylabel="best $J_4$ in 100 epochs")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_mu_sweep(table: pd.DataFrame) -> plt.Figure:
    """Terminal error and work against mu."""
    fig, (ax_j, ax_w) = plt.subplots(1, 2)
    positive = table[table["mu"] > 0]
    ax_j.loglog(positive["mu"], positive["J4"], marker="o", color=COLORS["nnc"])
    ax_j.set(xlabel=r"$\mu$", ylabel=r"$\|z(T) - z^*\|^2$", title="(a) terminal error")
    ax_w.semilogx(positive["mu"], positive["W"], marker="o", color=COLORS["nnc"])
    ax_w.axhline(1.0, color=COLORS["optimum"], ls="--", lw=1, label="$W^* = 1$")
    ax_w.set(xlabel=r"$\mu$", ylabel="$W$", title="(b) work")
    ax_w.legend()
    fig.tight_layout()
    return fig
