"""§4 of the paper: NODEC against model predictive control on ``x1' = x2^3``, ``x2' = u`` (Fig. 13)."""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from torch import nn

from ..baselines.analytic import CUBIC_VELOCITY_PROBLEM, cubic_velocity_optimum
from ..baselines.mpc import MPCResult, receding_horizon_mpc
from ..controllers import NODEC
from ..dynamics import CubicVelocity, Solution, solve
from ..dynamics.cubic import control_effort
from ..plotting import COLORS
from ..training import TrainResult, train

__all__ = ["Setup", "J10", "train_nodec", "mpc_table", "mpc_J10", "plot_figure13", "TARGETS"]

TARGETS = ("trajectory", "terminal")


@dataclass(frozen=True)
class Setup:
    """The instance, the time grid of ``points`` points on which the NODEC is solved (dopri5, float64) and
    ``J10`` integrated (Simpson's rule), and the solver tolerances."""

    T: float = CUBIC_VELOCITY_PROBLEM["T"]
    x0: tuple[float, float] = CUBIC_VELOCITY_PROBLEM["x0"]
    target: tuple[float, float] = CUBIC_VELOCITY_PROBLEM["target"]
    points: int = 201
    rtol: float = 1e-9
    atol: float = 1e-11

    def grid(self) -> torch.Tensor:
        return torch.linspace(0.0, self.T, self.points, dtype=torch.float64)

    def initial_state(self) -> torch.Tensor:
        return torch.tensor([self.x0], dtype=torch.float64)

    def controller(self, seed: int = 0) -> NODEC:
        """The paper's NODEC: two hidden layers of four ELUs, PyTorch's initialisation, seeded."""
        torch.manual_seed(seed)
        return NODEC(1, hidden=(4, 4), activation=nn.ELU).double()

    def solve(self, controller) -> Solution:
        return solve(CubicVelocity(), controller, self.initial_state(), self.grid(), rtol=self.rtol, atol=self.atol)


def J10(solution: Solution) -> float:
    """J10 of the section's NODEC (:func:`neuralcontrol.control_effort`, Simpson's rule on the solution's grid)."""
    return control_effort(solution.u[:, 0, 0], t=solution.t)


def train_nodec(problem: Setup, *, target: str = "terminal", epochs: tuple[int, int] = (200, 300),
              lr: float = 0.1, seed: int = 0, progress: bool = False) -> tuple[NODEC, TrainResult, TrainResult]:
    """The paper's two stages with Adam at ``lr``: ``epochs[0]`` on the mean squared error in ``x1``, then
    ``epochs[1]`` on the error in ``x1`` and ``x2``, each stage keeping its best model.

    ``target``: ``"terminal"`` (the errors against the target state at ``T``) or ``"trajectory"`` (against
    the analytic ``x*(t)`` on the whole grid). The paper's "target values of x1(t)" does not say which.
    """
    if target not in TARGETS:
        raise ValueError(f"target must be one of {TARGETS}, got {target!r}")
    t = problem.grid()
    _, x_star = cubic_velocity_optimum(t)
    goal = torch.tensor(problem.target, dtype=torch.float64)

    def loss(states: slice):
        def loss_fn(model, epoch):
            x = problem.solve(model).x[:, 0]
            if target == "trajectory":
                return ((x[:, states] - x_star[:, states]) ** 2).mean()
            return ((x[-1, states] - goal[states]) ** 2).mean()
        return loss_fn

    model = problem.controller(seed)
    first = train(model, loss(slice(0, 1)), epochs=epochs[0], lr=lr, seed=None, progress=progress,
                  description="NODEC stage 1")
    second = train(first.best_model, loss(slice(0, 2)), epochs=epochs[1], lr=lr, seed=None, progress=progress,
                   description="NODEC stage 2")
    return second.best_model, first, second


def mpc_J10(result: MPCResult) -> float:
    """J10 of the applied piecewise-constant control, exactly (:func:`neuralcontrol.control_effort`)."""
    return control_effort(result.u[:, 0], dt=result.settings["dt"])


def mpc_table(problem: Setup, horizons, dt: float, *, solver: str = "adam", iterations: int = 50) -> tuple[pd.DataFrame, dict]:
    """MPC for each prediction horizon (``None``: to ``T``): J10, the terminal state and the median
    time of a horizon solve; and the runs themselves."""
    rows, runs = [], {}
    for horizon in horizons:
        run = receding_horizon_mpc(CubicVelocity(), problem.x0, problem.target, problem.T, dt, horizon,
                                   solver=solver, iterations=iterations)
        runs[horizon] = run
        rows.append({"N_p": "to T" if horizon is None else horizon, "solver": solver, "J10": mpc_J10(run),
                     "x1(T)": float(run.x[-1, 0]), "x2(T)": float(run.x[-1, 1]),
                     "median solve (ms)": 1e3 * float(np.median(run.solve_seconds))})
    return pd.DataFrame(rows), runs


def plot_figure13(t: np.ndarray, nodec: Solution, mpcs: dict[str, MPCResult]) -> plt.Figure:
    """Fig. 13: (a) states and (b) controls of the optimum (OC), the NODEC and each MPC."""
    u_star, x_star = cubic_velocity_optimum(torch.as_tensor(t, dtype=torch.float64))
    fig, (ax_x, ax_u) = plt.subplots(1, 2)
    ax_x.plot(t, x_star[:, 0], color="black", lw=2.5, alpha=0.6, label="OC")
    ax_x.plot(t, x_star[:, 1], color="black", lw=2.5, alpha=0.6)
    ax_u.plot(t, u_star, color="black", lw=2.5, alpha=0.6, label="OC")
    x = nodec.x[:, 0].detach().numpy()
    ax_x.plot(nodec.t.numpy(), x[:, 0], color=COLORS["nnc"], ls="--", label="NODEC")
    ax_x.plot(nodec.t.numpy(), x[:, 1], color=COLORS["nnc"], ls="--")
    ax_u.plot(nodec.t.numpy(), nodec.u[:, 0, 0].detach().numpy(), color=COLORS["nnc"], ls="--", label="NODEC")
    # the two MPCs nearly coincide: different colours, line styles and markers (on alternate samples) tell them apart
    styles = [(COLORS["baseline"], ":", "o", 0), ("#ff7f0e", "-.", "x", 2)]
    for (name, run), (color, ls, marker, offset) in zip(mpcs.items(), styles):
        marks = dict(marker=marker, markevery=(offset, 4), ms=4, mfc="none")
        ax_x.plot(run.t, run.x[:, 0], color=color, ls=ls, label=name, **marks)
        ax_x.plot(run.t, run.x[:, 1], color=color, ls=ls, **marks)
        ax_u.step(run.t[:-1], run.u[:, 0], where="post", color=color, ls=ls, label=name)
        ax_u.plot(run.t[:-1], run.u[:, 0], color=color, ls="none", **marks)
    ax_x.set(xlabel="$t$", ylabel="$x_1(t)$, $x_2(t)$", title="(a) states")
    ax_u.set(xlabel="$t$", ylabel="$u(t)$", title="(b) control")
    ax_x.legend(fontsize=7)
    ax_u.legend(fontsize=7)
    fig.tight_layout()
    return fig
