"""The adjoint-gradient method (AGM) for a global control of Kuramoto oscillators (paper Eqs. (36)–(37), Biccari & Zuazua 2020).

The control is piecewise constant on ``intervals`` equal pieces of ``[0, T]``. One iteration:

1. forward solve of ``theta`` under the current ``u``;
2. ``lambda(T) = grad J(theta(T))`` (autograd on the terminal loss only), then the backward adjoint solve
   ``lambda' = -(K u / n) J(theta) lambda``, with ``J`` the coupling's (symmetric) Jacobian: this is the paper's Eq. (37);
3. gradient ``dJ/du(t) = mu u(t) + (K / n) lambda(t) . c(theta(t))`` (the paper's Eq. (36)), averaged over
   each piece, and the step ``u <- u - lr * gradient``.

Three integrator set-ups, so the method's cost can be separated from its solver's:

``"rk4"``: fixed-step RK4 with ``steps_per_interval`` steps per piece forward (aligned with the jumps of
    ``u``); the adjoint uses RK4 with twice that step, so every stage falls on a stored forward node and
    ``theta`` is never interpolated. The gradient integral is the trapezoidal rule on those nodes.
``"dopri5"``: torchdiffeq's adaptive dopri5 told where ``u`` jumps (``jump_t``), ``theta`` linearly
    interpolated between the pieces' ends in the backward solve.
``"reference"``: what the paper's code does: dopri5 unaware of the jumps in ``u``, and the backward solve
    taking the stored ``theta`` nearest to ``t``. The solver then resolves each discontinuity by
    shrinking its steps, which is where the reference's run time goes.

Every evaluation of a right-hand side (forward or adjoint) is counted, so wall times can be explained.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import torch

from .._checks import check_nonnegative, check_positive, check_positive_int, check_state
from ..costs import control_energy
from ..dynamics.kuramoto import Kuramoto, PhaseEvaluation, coupling, coupling_jvp, order_parameter, sync_loss

__all__ = ["AGMResult", "adjoint_gradient_method", "piecewise_forward", "agm_gradient", "evaluate_agm",
           "AGM_INTEGRATORS"]

AGM_INTEGRATORS = ("rk4", "dopri5", "reference")


@dataclass
class AGMResult:
    """``u`` ``(intervals,)`` on the pieces of ``grid`` ``(intervals + 1,)``; ``history`` one row per
    forward solve (iteration, loss, r(T), energy); ``evaluations`` the right-hand-side evaluations of
    all forward and adjoint solves; ``wall`` seconds for the whole run."""

    grid: torch.Tensor
    u: torch.Tensor
    theta_T: torch.Tensor
    loss: float
    order: float
    energy: float
    iterations: int
    history: list = field(default_factory=list)
    evaluations: dict = field(default_factory=lambda: {"forward": 0, "adjoint": 0})
    wall: float = 0.0
    settings: dict = field(default_factory=dict)


def _piece(grid: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """Index of the piece that holds ``t`` (the right end belongs to the last piece)."""
    return (torch.searchsorted(grid, t.reshape(1), right=True) - 1).clamp(0, grid.numel() - 2)[0]


class _Counter:
    def __init__(self):
        self.count = 0


def piecewise_forward(system: Kuramoto, theta0: torch.Tensor, grid: torch.Tensor, u: torch.Tensor, *,
                      integrator: str = "rk4", steps_per_interval: int = 2, rtol: float = 1e-7,
                      atol: float = 1e-9, counter: Optional[_Counter] = None):
    """Solve ``theta`` under the piecewise-constant ``u``. Returns ``(nodes, theta, c)``: the solver's
    time nodes, ``theta`` ``(len(nodes), batch, n)`` on them and the coupling ``c(theta)`` there. For
    ``"rk4"`` the nodes are every RK4 step; for the adaptive set-ups the grid itself."""
    counter = counter or _Counter()
    g, omega = system.gain, system.omega.to(theta0)
    if integrator == "rk4":
        s = steps_per_interval
        nodes = torch.cat([torch.linspace(float(a), float(b), s + 1, dtype=grid.dtype, device=grid.device)[:-1]
                           for a, b in zip(grid[:-1], grid[1:])] + [grid[-1:]])
        thetas, cs = [theta0], []
        theta = theta0
        for m in range(len(grid) - 1):
            h = float(grid[m + 1] - grid[m]) / s
            um = u[m]
            for _ in range(s):
                c1 = coupling(system.graph, theta)
                k1 = omega + g * um * c1
                k2 = omega + g * um * coupling(system.graph, theta + 0.5 * h * k1)
                k3 = omega + g * um * coupling(system.graph, theta + 0.5 * h * k2)
                k4 = omega + g * um * coupling(system.graph, theta + h * k3)
                counter.count += 4
                theta = theta + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
                cs.append(c1)
                thetas.append(theta)
        cs.append(coupling(system.graph, theta))
        counter.count += 1
        return nodes, torch.stack(thetas), torch.stack(cs)

    from torchdiffeq import odeint

    def rhs(t, theta):
        counter.count += 1
        return omega + g * u[_piece(grid, t)] * coupling(system.graph, theta)

    options = {"jump_t": grid[1:-1]} if integrator == "dopri5" else None
    theta = odeint(rhs, theta0, grid, method="dopri5", rtol=rtol, atol=atol, options=options)
    return grid, theta, torch.stack([coupling(system.graph, th) for th in theta])


def agm_gradient(system: Kuramoto, grid: torch.Tensor, u: torch.Tensor, nodes: torch.Tensor, theta: torch.Tensor,
                 c: torch.Tensor, lam_T: torch.Tensor, *, integrator: str = "rk4", mu: float = 0.0,
                 rtol: float = 1e-7, atol: float = 1e-9, counter: Optional[_Counter] = None) -> torch.Tensor:
    """The backward adjoint solve from ``lam_T`` and the gradient of ``J`` with respect to each piece's
    value divided by the piece's length (the functional gradient ``dJ/du(t)`` averaged over the piece).
    For a single initial condition (batch 1)."""
    counter = counter or _Counter()
    g = system.gain
    M = len(grid) - 1

    def adjoint_rhs(theta_t, lam, um):
        counter.count += 1
        _, Jlam = coupling_jvp(system.graph, theta_t, lam)
        return -g * um * Jlam

    if integrator == "rk4":
        steps = (len(nodes) - 1) // M  # forward steps per piece; the adjoint takes them two at a time
        lam = lam_T
        lams = [None] * len(nodes)
        lams[-1] = lam
        for m in range(M - 1, -1, -1):
            um = u[m]
            for k in range(m * steps + steps, m * steps, -2):
                H = float(nodes[k] - nodes[k - 2]) / 2
                k1 = adjoint_rhs(theta[k], lam, um)
                k2 = adjoint_rhs(theta[k - 1], lam - H * k1, um)
                k3 = adjoint_rhs(theta[k - 1], lam - H * k2, um)
                k4 = adjoint_rhs(theta[k - 2], lam - 2 * H * k3, um)
                lam = lam - (2 * H / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
                lams[k - 2] = lam
        idx = list(range(0, len(nodes), 2))
        t_nodes, lam_nodes, c_nodes = nodes[idx], torch.stack([lams[k] for k in idx]), c[idx]
    else:
        from torchdiffeq import odeint

        def theta_at(t):
            if integrator == "reference":  # the stored state nearest to t, as the paper's code does
                return theta[int(torch.argmin((grid - t).abs()))]
            m = int(_piece(grid, t))
            w = (t - grid[m]) / (grid[m + 1] - grid[m])
            return (1 - w) * theta[m] + w * theta[m + 1]

        def rhs(t, lam):
            return adjoint_rhs(theta_at(t), lam, u[_piece(grid, t)])

        jumps = grid[1:-1] if integrator == "dopri5" else None
        options = {"jump_t": jumps} if jumps is not None else None
        lam_back = odeint(rhs, lam_T, torch.flip(grid, [0]), method="dopri5", rtol=rtol, atol=atol, options=options)
        t_nodes, lam_nodes, c_nodes = grid, torch.flip(lam_back, [0]), c

    # (K/n) lambda . c on the nodes, integrated over each piece by the trapezoidal rule
    q = g * (lam_nodes * c_nodes).sum(-1).sum(-1)  # (nodes,), summed over the (single) batch row
    per_node = (len(t_nodes) - 1) // M
    dt = t_nodes[1:] - t_nodes[:-1]
    segment = 0.5 * dt * (q[1:] + q[:-1])
    integral = segment.reshape(M, per_node).sum(1)
    widths = grid[1:] - grid[:-1]
    return integral / widths + mu * u


def adjoint_gradient_method(
    system: Kuramoto,
    theta0: torch.Tensor,
    T: float,
    *,
    lr: float,
    iterations: int = 100,
    intervals: int = 100,
    u0: float | torch.Tensor = 1.0,
    mu: float = 0.0,
    terminal_loss: Optional[Callable[[torch.Tensor], torch.Tensor]] = None,
    target_order: Optional[float] = None,
    integrator: str = "rk4",
    steps_per_interval: int = 2,
    rtol: float = 1e-7,
    atol: float = 1e-9,
) -> AGMResult:
    """Gradient descent on a piecewise-constant global control by the adjoint method.

    Args:
        system: a :class:`~neuralcontrol.dynamics.kuramoto.Kuramoto` with a global control.
        theta0: initial phases ``(1, n)``.
        T: the horizon.
        lr: the AGM learning rate (``eta~`` in the paper's Eq. (36)).
        iterations: at most this many gradient steps.
        intervals: pieces of the control.
        u0: the initial control, a constant or ``(intervals,)`` values.
        mu: weight of ``(mu / 2) int u^2 dt`` in the loss.
        terminal_loss: ``J(theta(T))`` per batch row; default ``J8`` (:func:`sync_loss`, with the 1/2).
        target_order: stop as soon as a forward solve reaches ``r(T) >= target_order`` (no gradient
            step after it).
        integrator: ``"rk4"``, ``"dopri5"`` or ``"reference"`` (see the module's docstring).
        steps_per_interval: RK4 steps per piece (even: the adjoint takes them in pairs).
        rtol, atol: the adaptive set-ups' tolerances (torchdiffeq's defaults, as in the paper's code).
    """
    if not isinstance(system, Kuramoto) or system.control != "global":
        raise ValueError("system must be a Kuramoto model with a global control")
    theta0 = check_state(theta0, system.n_states, "theta0")
    if theta0.shape[0] != 1:
        raise ValueError(f"theta0 must hold one initial condition, shape (1, {system.n_states}), got {tuple(theta0.shape)}")
    T = check_positive(T, "T")
    lr = check_positive(lr, "lr")
    iterations = check_positive_int(iterations, "iterations")
    intervals = check_positive_int(intervals, "intervals")
    mu = check_nonnegative(mu, "mu")
    steps_per_interval = check_positive_int(steps_per_interval, "steps_per_interval")
    if integrator not in AGM_INTEGRATORS:
        raise ValueError(f"integrator must be one of {AGM_INTEGRATORS}, got {integrator!r}")
    if integrator == "rk4" and steps_per_interval % 2:
        raise ValueError(f"steps_per_interval must be even for the rk4 adjoint, got {steps_per_interval}")
    if target_order is not None and not 0 < target_order <= 1:
        raise ValueError(f"target_order must be in (0, 1], got {target_order!r}")
    terminal_loss = terminal_loss or (lambda th: sync_loss(system.graph, th))
    dtype, device = theta0.dtype, theta0.device
    grid = torch.linspace(0.0, T, intervals + 1, dtype=dtype, device=device)
    if torch.is_tensor(u0):
        if u0.shape != (intervals,):
            raise ValueError(f"u0 must be a number or have shape ({intervals},), got {tuple(u0.shape)}")
        u = u0.to(dtype=dtype, device=device).clone()
    else:
        u = torch.full((intervals,), float(u0), dtype=dtype, device=device)
    if not torch.isfinite(u).all():
        raise ValueError("u0 contains NaN or infinite values")
    widths = grid[1:] - grid[:-1]
    forward_count, adjoint_count = _Counter(), _Counter()
    solver = dict(integrator=integrator, rtol=rtol, atol=atol)
    history = []
    start = time.perf_counter()
    with torch.no_grad():
        for iteration in range(iterations + 1):
            nodes, theta, c = piecewise_forward(system, theta0, grid, u, steps_per_interval=steps_per_interval,
                                                counter=forward_count, **solver)
            theta_T = theta[-1]
            energy = float(control_energy(u, widths=widths))  # int u^2 dt, exact for the pieces
            loss = float(terminal_loss(theta_T).sum()) + 0.5 * mu * energy
            r = float(order_parameter(theta_T)[0])
            history.append({"iteration": iteration, "loss": loss, "r(T)": r, "energy": energy})
            if not math.isfinite(loss):
                raise FloatingPointError(f"AGM diverged at iteration {iteration}; lower lr")
            if iteration == iterations or (target_order is not None and r >= target_order):
                break
            with torch.enable_grad():
                th = theta_T.detach().requires_grad_(True)
                lam_T, = torch.autograd.grad(terminal_loss(th).sum(), th)
            grad = agm_gradient(system, grid, u, nodes, theta, c, lam_T, mu=mu, counter=adjoint_count, **solver)
            u = u - lr * grad
    wall = time.perf_counter() - start
    return AGMResult(grid=grid, u=u, theta_T=theta_T, loss=loss, order=r, energy=float(control_energy(u, widths=widths)),
                     iterations=iteration, history=history, wall=wall,
                     evaluations={"forward": forward_count.count, "adjoint": adjoint_count.count},
                     settings={**solver, "lr": lr, "intervals": intervals, "steps_per_interval": steps_per_interval,
                               "mu": mu})


def evaluate_agm(system: Kuramoto, theta0: torch.Tensor, result: AGMResult, *, steps: int = 2000,
                 points: int = 101) -> PhaseEvaluation:
    """The AGM's piecewise-constant control integrated by RK4 at ``T / steps``, piece by piece so that each jump
    falls on a step (``piecewise_forward``; ``steps`` a multiple of the number of pieces and of
    ``points - 1``), the phases kept on ``points`` equally spaced times. The control is given at both ends of
    each piece (``t_u``, ``u``: a step function to plot) and its energy ``int u^2 dt = sum_k u_k^2 w_k`` is exact.
    On the same grid as :func:`neuralcontrol.evaluate_phases` gives for a smooth control, so both compare."""
    if not isinstance(result, AGMResult):
        raise ValueError(f"result must be an AGMResult, got {type(result).__name__}")
    theta0 = check_state(theta0, system.n_states, "theta0")
    steps, points = check_positive_int(steps, "steps"), check_positive_int(points, "points")
    pieces = len(result.u)
    if steps % pieces:
        raise ValueError(f"steps must be a multiple of the control's {pieces} pieces, got {steps}")
    if points < 2 or steps % (points - 1):
        raise ValueError(f"points - 1 must divide steps = {steps}, got points = {points}")
    with torch.no_grad():
        nodes, theta, _ = piecewise_forward(system, theta0, result.grid, result.u, integrator="rk4",
                                            steps_per_interval=steps // pieces)
        stride = steps // (points - 1)
        theta, t = theta[::stride, 0], nodes[::stride]
        t_u = result.grid.repeat_interleave(2)[1:-1]
        u = result.u.repeat_interleave(2)
        energy = float(control_energy(result.u, widths=result.grid[1:] - result.grid[:-1]))
        theta_T = theta[-1:]
        return PhaseEvaluation(t=t.cpu().numpy(), theta=theta.cpu().numpy(), t_u=t_u.cpu().numpy(), u=u.cpu().numpy(),
                               order=float(order_parameter(theta_T)[0]), J8=float(sync_loss(system.graph, theta_T)[0]),
                               energy=energy)
