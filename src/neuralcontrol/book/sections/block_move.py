"""§3.1 of the paper: moving a block with minimal work (Fig. 9)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Optional

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from torch import nn

from ...controllers import ClampBound, NODEC, SigmoidBound
from ...dynamics import BlockMove, Solution, solve
from ...dynamics.block_move import mechanical_work, terminal_error
from ..style import COLORS
from ...training import TrainResult, solution_loss, train

__all__ = ["Setup", "BlockMoveRun", "experiment", "training_loss", "train_nodec", "constant_start", "sweep",
           "mu_sweep", "plot_sweep", "plot_mu_sweep"]

ACTIVATIONS = {"ELU": nn.ELU, "ReLU": nn.ReLU}
BOUNDS = ("clamp", "sigmoid")


@dataclass(frozen=True)
class Setup:
    """Every parameter of the section.

    The instance: ``(x, v)(0) = x0``, target ``(x, v)(T)``, ``u`` within ``u_bounds`` (``bound``: a clamp on the
    NODEC's output, the identity inside the bounds, or a sigmoid onto them); ``points`` grid points for the
    solution, the work and the plots; ``method`` at ``rtol``, ``atol`` (float64).

    The networks: ``width`` ``activation`` neurons per hidden layer, Adam at ``lr`` for ``epochs`` epochs, the
    best model kept. The paper's constant start sets every weight and bias to ``init_value``; the Kaiming start
    draws the weights (Kaiming-uniform) and sets the biases to ``init_value``.

    The seed sweep (:func:`experiment`): from an ``init`` start drawn from the seed, ``depths`` hidden layers of
    ``width``, and single hidden layers of each of ``widths``; the single layers also from the constant start;
    ``deep_from``: the depth from which the paper claims ``J4 < 1e-7``.

    The page's runs from the constant start: the paper's network of ``nodec_depth`` layers (Fig. 9 a), and
    ``sweep_depths`` layers of ``width`` and single layers of ``widths`` for each of ``activations`` (Fig. 9 b).
    ``J5 = J4 + mu W`` for each of ``mus`` (:func:`mu_sweep`): the paper's network from a ``mu_init`` start, a
    ``mu_bound`` bound, Adam at ``mu_lr``.
    """

    T: float = 1.0
    x0: tuple[float, float] = (0.0, 1.0)
    target: tuple[float, float] = (1.0, 1.0)
    u_bounds: tuple[float, float] = (0.0, 2.0)
    bound: str = "clamp"
    points: int = 101
    method: str = "dopri5"
    rtol: float = 1e-7
    atol: float = 1e-9
    width: int = 6
    activation: str = "ELU"
    init_value: float = 1e-2
    epochs: int = 100
    lr: float = 5e-3
    depths: tuple[int, ...] = (2, 4, 8, 16, 32)
    widths: tuple[int, ...] = (6, 24, 96)
    init: str = "kaiming"
    deep_from: int = 8
    nodec_depth: int = 8
    sweep_depths: tuple[int, ...] = (2, 4, 8, 16, 32, 64)
    activations: tuple[str, ...] = ("ELU", "ReLU")
    mus: tuple[float, ...] = (1e-4, 1e-3, 2e-3, 5e-3, 1e-2, 1e-1)
    mu_init: str = "kaiming"
    mu_bound: str = "sigmoid"
    mu_lr: float = 0.1

    @property
    def solver(self) -> dict:
        return {"method": self.method, "rtol": self.rtol, "atol": self.atol}

    def grid(self) -> torch.Tensor:
        return torch.linspace(0.0, self.T, self.points, dtype=torch.float64)

    def initial_state(self) -> torch.Tensor:
        return torch.tensor([self.x0], dtype=torch.float64)

    def controller(self, depth: int, width: int, activation: str, init: str, bound: Optional[str] = None) -> NODEC:
        """A NODEC of ``depth`` hidden layers of ``width`` ``activation`` neurons from an ``init`` start
        (``"constant"`` or ``"kaiming"``, with ``init_value``) and a ``bound`` (``None``: the setup's):
        ``"clamp"`` (the identity inside ``u_bounds``, zero gradient outside) or ``"sigmoid"``
        (``u = lower + (upper - lower) sigmoid(z)``, never a zero gradient)."""
        bound = self.bound if bound is None else bound
        if bound not in BOUNDS:
            raise ValueError(f"bound must be 'clamp' or 'sigmoid', got {bound!r}")
        output = ClampBound(*self.u_bounds) if bound == "clamp" else SigmoidBound(*self.u_bounds)
        return NODEC(1, hidden=(width,) * depth, activation=ACTIVATIONS[activation], init=init,
                     init_value=self.init_value, output=output).double()

    def solve(self, controller) -> Solution:
        return solve(BlockMove(), controller, self.initial_state(), self.grid(), **self.solver)


def training_loss(setup: Setup, mu: float = 0.0) -> Callable[[nn.Module, int], torch.Tensor]:
    """The loss of every run: the block moved under the NODEC on the setup's grid, then ``J4 = |z(T) - z*|^2``
    (``mu = 0``) or ``J5 = J4 + mu W`` of that solution."""

    def J4(solution: Solution) -> torch.Tensor:
        return terminal_error(solution, setup.target)

    def J5(solution: Solution) -> torch.Tensor:
        return terminal_error(solution, setup.target) + mu * mechanical_work(solution)

    return solution_loss(BlockMove(), J5 if mu else J4, setup.initial_state(), setup.grid(), **setup.solver)


def train_nodec(setup: Setup, model: NODEC | Callable[[], NODEC], *, mu: float = 0.0, seed: int = 0,
                epochs: Optional[int] = None, lr: Optional[float] = None) -> TrainResult:
    """Adam on :func:`training_loss` for ``epochs`` epochs at ``lr`` (``None``: the setup's); the best model is
    kept. ``model`` is a NODEC or a function that builds one: then ``seed`` is set before it is built (a random
    start)."""
    return train(model, training_loss(setup, mu), epochs=setup.epochs if epochs is None else epochs,
                 lr=setup.lr if lr is None else lr, seed=seed, progress=False, description="block move")


@lru_cache(maxsize=None)
def constant_start(setup: Setup, depth: int, width: int, activation: str) -> TrainResult:
    """The run of a network from the paper's constant start: no randomness, so one run serves every seed (computed
    once per process and setup)."""
    return train_nodec(setup, setup.controller(depth, width, activation, "constant"))


@dataclass
class BlockMoveRun:
    """One seed of the seed sweep: the best ``J4`` of each network from its random start, by ``(depth, width)``,
    and of the single layers from the constant start, by width."""

    setup: Setup
    random: dict[tuple[int, int], float]
    constant: dict[int, float]

    def values(self) -> dict[str, float]:
        """What the seed study records: ``"J4 {depth}x{width}"`` of each network from the random start,
        ``"J4 1x{width} constant"`` of each single layer from the constant start, and ``"J4 deep max"``, the
        largest ``J4`` of the networks of ``width`` and at least ``deep_from`` layers."""
        out = {f"J4 {depth}x{width}": J4 for (depth, width), J4 in self.random.items()}
        for width, J4 in self.constant.items():
            out[f"J4 1x{width} constant"] = J4
        s = self.setup
        out["J4 deep max"] = max(out[f"J4 {d}x{s.width}"] for d in s.depths if d >= s.deep_from)
        return out


def experiment(seed: int = 0, setup: Setup = Setup()) -> BlockMoveRun:
    """The seed sweep for one seed: networks of each of ``depths`` layers of ``width`` and single layers of each of
    ``widths``, from an ``init`` start drawn from ``seed``; the single layers also from the constant start."""
    random = {}
    for depth, width in [(d, setup.width) for d in setup.depths] + [(1, w) for w in setup.widths]:
        build = lambda: setup.controller(depth, width, setup.activation, setup.init)  # noqa: E731
        random[(depth, width)] = train_nodec(setup, build, seed=seed).best_loss
    constant = {width: constant_start(setup, 1, width, setup.activation).best_loss for width in setup.widths}
    return BlockMoveRun(setup=setup, random=random, constant=constant)


def sweep(setup: Setup) -> pd.DataFrame:
    """Fig. 9 (b): the best ``J4`` of networks of ``sweep_depths`` layers of ``width`` and of single layers of
    each of ``widths``, each of ``activations``, from the constant start."""
    rows = []
    for activation in setup.activations:
        for depth, width in [(d, setup.width) for d in setup.sweep_depths] + [(1, w) for w in setup.widths]:
            result = constant_start(setup, depth, width, activation)
            rows.append({"activation": activation, "hidden layers": depth, "neurons per layer": width,
                         "neurons": depth * width, "best J4": result.best_loss, "best epoch": result.best_epoch})
    return pd.DataFrame(rows)


def mu_sweep(setup: Setup, seed: int = 0) -> pd.DataFrame:
    """``J5 = J4 + mu W`` for each of ``mus``, the paper's network from a ``mu_init`` start drawn from ``seed``
    with a ``mu_bound`` bound and Adam at ``mu_lr``: for each ``mu``, the best model's terminal error ``J4``,
    work ``W``, ``max |u - 1|`` and its epoch."""
    rows = []
    for mu in setup.mus:
        build = lambda: setup.controller(setup.nodec_depth, setup.width, setup.activation, setup.mu_init,  # noqa: E731
                                         setup.mu_bound)
        result = train_nodec(setup, build, mu=mu, seed=seed, lr=setup.mu_lr)
        with torch.no_grad():
            s = setup.solve(result.best_model)
        rows.append({"mu": mu, "J4": float(terminal_error(s, setup.target)[0]), "W": float(mechanical_work(s)[0]),
                     "max |u - 1|": float((s.u[:, 0, 0] - 1).abs().max()), "best epoch": result.best_epoch})
    return pd.DataFrame(rows)


def plot_sweep(table: pd.DataFrame, setup: Setup, bound: float) -> plt.Figure:
    """Fig. 9 (b): best J4 against the number of neurons (the networks of ``setup.width`` per layer and the single
    layers), with the paper's ``bound`` as a dashed line."""
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    styles = {("ELU", True): ("s", COLORS["nnc"]), ("ReLU", True): ("o", COLORS["baseline"]),
              ("ELU", False): ("D", COLORS["nnc"]), ("ReLU", False): ("x", COLORS["baseline"])}
    for (activation, deep), marker_color in styles.items():
        rows = table[table["activation"] == activation]
        # a network of one layer of 6 belongs to both series: the first point of the deep one, one of the wide one
        group = rows[rows["neurons per layer"] == setup.width] if deep else rows[rows["hidden layers"] == 1]
        group = group.drop_duplicates(["hidden layers", "neurons per layer"]).sort_values("neurons")
        if group.empty:
            continue
        marker, color = marker_color
        label = f"{activation}, " + (f"{setup.width} per layer" if deep else "one layer")
        ax.loglog(group["neurons"], group["best J4"], marker=marker, color=color, ls="-" if deep else ":",
                  mfc="none" if marker != "x" else None, label=label)
    exponent = round(float(np.log10(bound)))
    name = f"$10^{{{exponent}}}$" if bound == 10.0 ** exponent else f"${bound:g}$"
    ax.axhline(bound, color=COLORS["reference"], ls="--", lw=1, label=f"{name} (paper)")
    ax.set(xlabel="neurons", ylabel=f"best $J_4$ in {setup.epochs} epochs")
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
