"""Receding-horizon model predictive control (paper §4, the paper's Eq. (47)).

At each step ``t_k = k dt`` the controls ``u_0 .. u_{N-1}`` of the horizon minimise

    100 ||z_N - z*||^2 + 10 sum_{j=1}^{N-1} (u_j - u_{j-1})^2 + dt sum_{j=0}^{N-1} u_j^2

over the discretised dynamics ``z_{j+1} = f_d(z_j, u_j)`` (one RK4 step of ``dt`` with ``u_j`` held,
:func:`neuralcontrol.rk4_step`), from
the current state; only ``u_0`` is applied. The horizon is ``N = min(N_p, steps left)``: it never reaches
past ``T``, so it shrinks over the last ``N_p`` steps (the paper does not say; a horizon past ``T`` would
aim at ``z*`` after the end). Two inner solvers, so that MPC's gap can be told from its optimiser's:

``"adam"``: the paper's, Adam with learning rate 0.5 for ``iterations`` steps, warm-started from the
    previous solution shifted by one step.
``"slsqp"``: SciPy's SLSQP with the exact gradient (autograd through the rollout), run to convergence.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import torch

from .._checks import check_positive, check_positive_int, check_state
from ..costs import control_energy
from ..dynamics.continuous import ControlledVectorField, rk4_step

__all__ = ["MPCResult", "horizon_rollout", "horizon_cost", "receding_horizon_mpc", "MPC_SOLVERS"]

MPC_SOLVERS = ("adam", "slsqp")


def horizon_rollout(system: ControlledVectorField, t0: float, x0: torch.Tensor, u: torch.Tensor, dt: float) -> torch.Tensor:
    """States ``z_0 .. z_N`` ``(N + 1, batch, n)`` under the controls ``u`` ``(N, batch, m)``."""
    states = [x0]
    for j in range(u.shape[0]):
        states.append(rk4_step(system, t0 + j * dt, states[-1], u[j], dt))
    return torch.stack(states)


def horizon_cost(states: torch.Tensor, u: torch.Tensor, target: torch.Tensor, dt: float,
                 terminal_weight: float = 100.0, smoothing_weight: float = 10.0) -> torch.Tensor:
    """The paper's Eq. (47) for one horizon: ``states`` ``(N + 1, 1, n)``, ``u`` ``(N, 1, m)``; the last term is
    the energy of the piecewise-constant plan, :func:`neuralcontrol.control_energy` with ``dt``."""
    terminal = terminal_weight * ((states[-1] - target) ** 2).sum()
    smooth = smoothing_weight * ((u[1:] - u[:-1]) ** 2).sum()
    return terminal + smooth + control_energy(u, dt=dt)


@dataclass
class MPCResult:
    """The closed-loop run: ``t`` ``(steps + 1,)``, states ``x`` ``(steps + 1, n)``, applied controls ``u``
    ``(steps, m)``, wall time of each horizon solve, and the settings."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    solve_seconds: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)


def receding_horizon_mpc(
    system: ControlledVectorField,
    x0,
    target,
    T: float,
    dt: float,
    horizon: Optional[int] = None,
    *,
    solver: str = "adam",
    lr: float = 0.5,
    iterations: int = 100,
    terminal_weight: float = 100.0,
    smoothing_weight: float = 10.0,
    slsqp_tol: float = 1e-10,
) -> MPCResult:
    """Run MPC from ``x0`` ``(n,)`` to ``T`` in steps of ``dt`` (``T / dt`` must be an integer).

    Args:
        horizon: ``N_p`` in steps (``None``: all the steps left, i.e. a shrinking horizon to ``T``).
        solver: ``"adam"`` (``iterations`` steps at ``lr``, warm-started) or ``"slsqp"``.
    """
    T, dt = check_positive(T, "T"), check_positive(dt, "dt")
    steps = round(T / dt)
    if abs(steps * dt - T) > 1e-9 * T:
        raise ValueError(f"T / dt must be an integer, got T = {T}, dt = {dt}")
    if horizon is not None:
        horizon = check_positive_int(horizon, "horizon")
    if solver not in MPC_SOLVERS:
        raise ValueError(f"solver must be one of {MPC_SOLVERS}, got {solver!r}")
    lr = check_positive(lr, "lr")
    iterations = check_positive_int(iterations, "iterations")
    x = check_state(torch.as_tensor(x0, dtype=torch.float64).reshape(1, -1), system.n_states, "x0")
    target = torch.as_tensor(target, dtype=torch.float64).reshape(1, -1)
    if target.shape[1] != system.n_states or not torch.isfinite(target).all():
        raise ValueError(f"target must be {system.n_states} finite numbers, got {tuple(target.shape)}")
    m = system.n_controls
    plan = torch.zeros(horizon or steps, 1, m, dtype=torch.float64)
    xs, us, seconds = [x[0].clone()], [], []

    def cost(u_plan, t0, x_now):
        states = horizon_rollout(system, t0, x_now, u_plan, dt)
        return horizon_cost(states, u_plan, target, dt, terminal_weight, smoothing_weight)

    for k in range(steps):
        N = min(horizon or steps, steps - k)
        t0 = k * dt
        guess = torch.cat([plan[1:], plan[-1:]])[:N].clone() if k else plan[:N].clone()
        start = time.perf_counter()
        if solver == "adam":
            u_plan = guess.requires_grad_(True)
            opt = torch.optim.Adam([u_plan], lr=lr)
            for _ in range(iterations):
                opt.zero_grad(set_to_none=True)
                cost(u_plan, t0, x).backward()
                opt.step()
            u_plan = u_plan.detach()
        else:
            from scipy.optimize import minimize

            def value_and_grad(flat):
                u_plan = torch.tensor(flat, dtype=torch.float64).reshape(N, 1, m).requires_grad_(True)
                J = cost(u_plan, t0, x)
                J.backward()
                return float(J.detach()), u_plan.grad.reshape(-1).numpy().copy()

            res = minimize(value_and_grad, guess.reshape(-1).numpy(), jac=True, method="SLSQP",
                           options={"ftol": slsqp_tol, "maxiter": 1000})
            u_plan = torch.tensor(res.x, dtype=torch.float64).reshape(N, 1, m)
        seconds.append(time.perf_counter() - start)
        plan = u_plan
        with torch.no_grad():
            x = rk4_step(system, t0, x, u_plan[0], dt)
        xs.append(x[0].clone())
        us.append(u_plan[0, 0].clone())
    return MPCResult(t=np.linspace(0.0, T, steps + 1), x=torch.stack(xs).numpy(), u=torch.stack(us).numpy(),
                     solve_seconds=seconds,
                     settings={"dt": dt, "horizon": horizon, "solver": solver, "lr": lr, "iterations": iterations,
                               "weights": (terminal_weight, smoothing_weight, dt)})
