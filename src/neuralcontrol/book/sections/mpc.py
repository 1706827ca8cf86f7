"""§4 of the paper: NODEC against model predictive control on ``x1' = x2^3``, ``x2' = u`` (Fig. 13).

:class:`Setup` holds every parameter of the section's NODEC experiment and :func:`experiment` runs it for one
seed (the page's run is seed 0, the seed study runs the others); :class:`Baseline` holds the page's MPC runs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
import torch
from torch import nn

from ...baselines.analytic import CUBIC_VELOCITY_PROBLEM, cubic_velocity_optimum
from ...baselines.mpc import MPC_SOLVERS, MPCResult, receding_horizon_mpc
from ...controllers import NODEC
from ...dynamics import CubicVelocity, Solution, solve
from ...dynamics.cubic import control_effort
from ...training import TrainResult, late_gain, solution_loss, train

__all__ = ["Setup", "NODECRun", "experiment", "train_nodec", "stage_cost", "J10", "Baseline", "mpc_table", "mpc_J10",
           "TARGETS"]

TARGETS = ("terminal", "trajectory")


@dataclass(frozen=True)
class Setup:
    """The section's NODEC experiment: the instance (the paper's Eq. (J10) problem), the time grid of ``points``
    points on which the NODEC is solved (dopri5, float64, at ``rtol`` and ``atol``) and ``J10`` integrated
    (Simpson's rule), the network (``hidden`` layers of ``activation`` units, PyTorch's initialisation) and its
    two training stages (Adam at ``lr``, ``epochs[0]`` and ``epochs[1]`` epochs).

    ``loss_target``: what the stage losses compare ``x`` with: ``"terminal"`` (the target state at ``T``) or
    ``"trajectory"`` (the analytic ``x*(t)`` on the whole grid). The paper's "target values of x1(t)" does not
    say which; :meth:`trajectory_reading` is the other one."""

    T: float = CUBIC_VELOCITY_PROBLEM["T"]
    x0: tuple[float, float] = CUBIC_VELOCITY_PROBLEM["x0"]
    target: tuple[float, float] = CUBIC_VELOCITY_PROBLEM["target"]
    points: int = 201
    rtol: float = 1e-9
    atol: float = 1e-11
    hidden: tuple[int, ...] = (4, 4)
    activation: str = "ELU"
    loss_target: str = "terminal"
    epochs: tuple[int, int] = (200, 200)
    lr: float = 0.1

    def __post_init__(self):
        if self.loss_target not in TARGETS:
            raise ValueError(f"loss_target must be one of {TARGETS}, got {self.loss_target!r}")
        if len(self.epochs) != 2:
            raise ValueError(f"epochs must give the two stages' epochs, got {self.epochs!r}")
        if not isinstance(getattr(nn, self.activation, None), type):
            raise ValueError(f"activation must name a torch.nn activation, got {self.activation!r}")

    def trajectory_reading(self) -> Setup:
        """The other reading of the paper's stage losses: the analytic trajectory ``x*(t)``, with a second stage
        of 300 epochs."""
        return replace(self, loss_target="trajectory", epochs=(self.epochs[0], 300))

    def grid(self) -> torch.Tensor:
        return torch.linspace(0.0, self.T, self.points, dtype=torch.float64)

    def initial_state(self) -> torch.Tensor:
        return torch.tensor([self.x0], dtype=torch.float64)

    def controller(self, seed: int = 0) -> NODEC:
        """The open-loop NODEC ``u(t)`` with PyTorch's initialisation drawn from ``seed``."""
        torch.manual_seed(seed)
        return NODEC(1, hidden=self.hidden, activation=getattr(nn, self.activation)).double()

    def solve(self, controller) -> Solution:
        return solve(CubicVelocity(), controller, self.initial_state(), self.grid(), rtol=self.rtol, atol=self.atol)


def stage_cost(setup: Setup, states: slice):
    """A stage's cost of a solution: the mean squared error of the states ``states`` (``x1``, or ``x1`` and
    ``x2``) against the target state at ``T`` or, for ``loss_target="trajectory"``, against ``x*(t)`` on the
    whole grid."""
    goal = torch.tensor(setup.target, dtype=torch.float64)
    _, x_star = cubic_velocity_optimum(setup.grid())

    def cost(solution: Solution) -> torch.Tensor:
        x = solution.x[:, 0]
        if setup.loss_target == "trajectory":
            return ((x[:, states] - x_star[:, states]) ** 2).mean()
        return ((x[-1, states] - goal[states]) ** 2).mean()

    return cost


def train_nodec(setup: Setup, seed: int = 0, *, progress: bool = False) -> tuple[NODEC, TrainResult, TrainResult]:
    """The paper's two stages with Adam: ``epochs[0]`` epochs on the error in ``x1``, then ``epochs[1]`` on the
    error in ``x1`` and ``x2`` (``stage_cost``), each stage keeping its best model. Returns the trained
    NODEC and the two stages' results."""
    solver = dict(rtol=setup.rtol, atol=setup.atol)

    def loss(states: slice):
        return solution_loss(CubicVelocity(), stage_cost(setup, states), setup.initial_state(), setup.grid(), **solver)

    model = setup.controller(seed)
    first = train(model, loss(slice(0, 1)), epochs=setup.epochs[0], lr=setup.lr, seed=None, progress=progress,
                  description="NODEC stage 1")
    second = train(first.best_model, loss(slice(0, 2)), epochs=setup.epochs[1], lr=setup.lr, seed=None,
                   progress=progress, description="NODEC stage 2")
    return second.best_model, first, second


def J10(solution: Solution) -> float:
    """J10 of the section's NODEC (:func:`neuralcontrol.control_effort`, Simpson's rule on the solution's grid)."""
    return control_effort(solution.u[:, 0, 0], t=solution.t)


@dataclass
class NODECRun:
    """One seed of the experiment: the trained NODEC, its two training stages and its solution on the grid."""

    setup: Setup
    seed: int
    nodec: NODEC
    stage1: TrainResult
    stage2: TrainResult
    solution: Solution

    def values(self) -> dict[str, float]:
        """What the seed study stores: ``J10``, the terminal state, the best stage-2 loss and how much it still
        fell in the second half of stage 2 (:func:`neuralcontrol.late_gain`)."""
        x = self.solution.x
        return {"J10": J10(self.solution), "x1(T)": float(x[-1, 0, 0]), "x2(T)": float(x[-1, 0, 1]),
                "stage2_loss": self.stage2.best_loss, "late_gain": late_gain(self.stage2.history)}


def experiment(seed: int = 0, setup: Setup = Setup()) -> NODECRun:
    """Train the NODEC from ``seed`` (:func:`train_nodec`) and solve the closed loop it controls."""
    nodec, first, second = train_nodec(setup, seed)
    with torch.no_grad():
        solution = setup.solve(nodec)
    return NODECRun(setup, seed, nodec, first, second, solution)


@dataclass(frozen=True)
class Baseline:
    """The page's MPC runs (:func:`neuralcontrol.receding_horizon_mpc`, the paper's Eq. (47) with its weights
    ``terminal_weight`` and ``smoothing_weight``): steps of ``dt``, each horizon solved by Adam
    (``adam_iterations`` steps at ``adam_lr``, warm-started) for each horizon of ``adam_horizons`` or by SLSQP
    for each of ``slsqp_horizons`` (``None``: to ``T``); ``shown``: the horizon of the figure and of the
    recorded values."""

    dt: float = 0.05
    adam_horizons: tuple[int | None, ...] = (5, 10, 20, None)
    adam_lr: float = 0.5
    adam_iterations: int = 50
    slsqp_horizons: tuple[int | None, ...] = (10, None)
    terminal_weight: float = 100.0
    smoothing_weight: float = 10.0
    shown: int = 10


def mpc_J10(result: MPCResult) -> float:
    """J10 of the applied piecewise-constant control, exactly (:func:`neuralcontrol.control_effort`)."""
    return control_effort(result.u[:, 0], dt=result.settings["dt"])


def mpc_table(setup: Setup, baseline: Baseline, solver: str) -> tuple[pd.DataFrame, dict]:
    """MPC with ``solver`` (``"adam"`` or ``"slsqp"``) for each of its horizons: J10, the terminal state and
    the median time of a horizon solve; and the runs themselves, by horizon."""
    if solver not in MPC_SOLVERS:
        raise ValueError(f"solver must be one of {MPC_SOLVERS}, got {solver!r}")
    horizons = baseline.adam_horizons if solver == "adam" else baseline.slsqp_horizons
    rows, runs = [], {}
    for horizon in horizons:
        run = receding_horizon_mpc(CubicVelocity(), setup.x0, setup.target, setup.T, baseline.dt, horizon,
                                   solver=solver, lr=baseline.adam_lr, iterations=baseline.adam_iterations,
                                   terminal_weight=baseline.terminal_weight,
                                   smoothing_weight=baseline.smoothing_weight)
        runs[horizon] = run
        rows.append({"N_p": "to T" if horizon is None else horizon, "solver": solver, "J10": mpc_J10(run),
                     "x1(T)": float(run.x[-1, 0]), "x2(T)": float(run.x[-1, 1]),
                     "median solve (ms)": 1e3 * float(np.median(run.solve_seconds))})
    return pd.DataFrame(rows), runs
