"""Continuous-time systems ``dx/dt = f(t, x, u)`` under a controller, solved with torchdiffeq.

A controlled vector field is not something ``torchdiffeq.odeint`` can take: it wants ``func(t, x)``.
:class:`ClosedLoop` is that function: an ``nn.Module`` holding the system and the controller, with
``forward(t, x) = f(t, x, controller(t, x))``, so ``odeint`` and ``odeint_adjoint`` (which needs the
controller's parameters registered on the module it differentiates) take it unchanged. An open-loop
controller ignores ``x``; a closed-loop one ignores ``t``.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from numbers import Real
from typing import Callable, Optional, Sequence

import torch
from torch import nn

from .._checks import check_nonnegative, check_positive, check_state
from .base import DiscreteTimeSystem

__all__ = ["ControlledVectorField", "ClosedLoop", "Solution", "solve", "check_time_grid", "solve_piecewise",
           "stitch", "rk4_step", "RK4Discretisation", "euler_maruyama"]

Controller = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]

# torchdiffeq's fixed-grid methods, the ones that take options["step_size"]; the others choose their own steps
FIXED_STEP_METHODS = ("euler", "midpoint", "heun2", "heun3", "rk4", "explicit_adams", "implicit_adams", "fixed_adams")


class ControlledVectorField(abc.ABC):
    """``f(t, x, u)`` for a batch: ``x`` of shape ``(batch, n)``, ``u`` of shape ``(batch, m)``.

    Subclasses set ``n_states`` and ``n_controls`` and implement :meth:`f`.
    """

    n_states: int
    n_controls: int

    @abc.abstractmethod
    def f(self, t: torch.Tensor, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Return ``dx/dt`` of shape ``(batch, n)``."""


class ClosedLoop(nn.Module):
    """``forward(t, x) = system.f(t, x, controller(t, x))``: the controlled system as an ODE function."""

    def __init__(self, system: ControlledVectorField, controller: Controller):
        super().__init__()
        self.system = system
        self.controller = controller  # an nn.Module controller is registered, so its parameters are found
        self.evaluations = 0  # calls of the vector field: what a solver's work is counted in

    def control(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        u = self.controller(t, x)
        if u.dim() == 1:
            u = u.reshape(-1, self.system.n_controls)
        if u.dim() != 2 or u.shape[0] not in (1, x.shape[0]) or u.shape[1] != self.system.n_controls:
            raise ValueError(f"controller: returned a control of shape {tuple(u.shape)} for a state batch of "
                             f"{x.shape[0]}; it must return (batch, {self.system.n_controls}) with the batch of x0, or "
                             f"(1, {self.system.n_controls}) for one control shared by the batch")
        return u.expand(x.shape[0], self.system.n_controls)

    def forward(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        self.evaluations += 1
        return self.system.f(t, x, self.control(t, x))

    def control_trajectory(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """The control along a solution, ``(len(t), batch, m)``: one call of the controller's
        ``trajectory(t, x)`` when it has one (an NNC evaluates all times at once), else one call per time."""
        trajectory = getattr(self.controller, "trajectory", None)
        if trajectory is not None:
            return trajectory(t, x)
        return torch.stack([self.control(tk, xk) for tk, xk in zip(t, x)])


def check_time_grid(t: torch.Tensor, name: str = "t") -> torch.Tensor:
    """A 1-D, finite, strictly increasing time grid of at least two points."""
    if not torch.is_tensor(t) or t.dim() != 1 or t.numel() < 2:
        shape = tuple(t.shape) if torch.is_tensor(t) else type(t).__name__
        raise ValueError(f"{name} must be a 1-D tensor of at least two times, got {shape}")
    if not torch.isfinite(t).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    if not bool((t[1:] > t[:-1]).all()):
        raise ValueError(f"{name} must be strictly increasing")
    return t


def _torchdiffeq_methods() -> Optional[tuple[str, ...]]:
    try:  # torchdiffeq's table of solvers is not public API: without it, torchdiffeq names a bad method itself
        from torchdiffeq._impl.odeint import SOLVERS
    except ImportError:
        return None
    return tuple(SOLVERS)


def _check_solver(method: Optional[str], options: Optional[dict], t: torch.Tensor) -> None:
    """Refuse solver settings that torchdiffeq would take without a word and answer wrongly with on the grid ``t``:
    an unknown ``method``, ``options`` that are not a dict, and a ``step_size`` that is not a finite number > 0,
    that is given to a method choosing its own steps (torchdiffeq ignores it), or that is longer than the smallest
    interval of ``t`` (torchdiffeq would step over grid points and interpolate the solution linearly there)."""
    methods = _torchdiffeq_methods()
    if method is not None and methods is not None and method not in methods:
        raise ValueError(f"method must be one of torchdiffeq's {', '.join(map(repr, methods))}; got {method!r}")
    if options is None:
        return
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict of torchdiffeq options, got {type(options).__name__}")
    h = options.get("step_size")
    if h is None:
        return
    if method not in FIXED_STEP_METHODS:
        raise ValueError(f"options['step_size'] = {h!r} is for the fixed-step methods "
                         f"({', '.join(map(repr, FIXED_STEP_METHODS))}); method {method!r} chooses its own steps and "
                         f"would ignore it (set rtol and atol instead)")
    if torch.is_tensor(h) and h.numel() == 1:
        h = h.item()
    if isinstance(h, bool) or not isinstance(h, Real) or not math.isfinite(h) or h <= 0:
        raise ValueError(f"options['step_size'] must be a finite number > 0, got {h!r}")
    smallest = float((t[1:] - t[:-1]).min())
    # The grid's times are rounded to its dtype, so the intervals of an evenly spaced grid are off by up to an ulp
    # of its largest time (linspace(0, 2, 21): 0.09999999999999987): a step of T / steps on steps + 1 points, as the
    # book takes, is the interval and must pass. A few ulps of the largest time cover that rounding.
    slack = 4 * torch.finfo(t.dtype).eps * float(t.abs().max())
    if h > smallest + slack:
        raise ValueError(f"options['step_size'] = {h!r} is longer than the smallest interval of the time grid "
                         f"({smallest!r}): torchdiffeq would step over grid points and interpolate the solution "
                         f"between its steps; give a step_size of at most {smallest!r}, or none to step on the grid")


@dataclass
class Solution:
    """``x``: ``(len(t), batch, n)``; ``u``: the control on the same grid, ``(len(t), batch, m)``;
    ``solver``: the method and tolerances that produced it (print it with the result: the paper
    warns that solver choices change results); ``evaluations``: the calls of the vector field in the
    forward solve (an adjoint solve's backward calls come later and are not counted)."""

    t: torch.Tensor
    x: torch.Tensor
    u: torch.Tensor
    solver: dict = field(default_factory=dict)
    evaluations: int = 0


def solve(
    system: ControlledVectorField,
    controller: Controller,
    x0: torch.Tensor,
    t: torch.Tensor,
    *,
    method: str = "dopri5",
    rtol: float = 1e-7,
    atol: float = 1e-9,
    options: Optional[dict] = None,
    adjoint: bool = False,
) -> Solution:
    """Integrate the closed loop from ``x0`` ``(batch, n)`` over the grid ``t`` with torchdiffeq.

    ``method``, ``rtol``, ``atol`` and ``options`` go to ``odeint`` as they are (for a fixed-step
    method such as ``"rk4"``, ``options={"step_size": h}``); ``adjoint=True`` uses
    ``odeint_adjoint`` (memory constant in the number of steps, gradients by a backward solve).

    They are validated against the grid first, since torchdiffeq takes some wrong ones without a word: ``method``
    must be one of torchdiffeq's, ``options`` a dict, and a ``step_size`` a finite number > 0, for a fixed-step
    method, and no longer than the smallest interval of ``t`` (up to the rounding of the grid's times), else
    ``ValueError``. A longer step would be interpolated between grid points, a wrong solution on the grid.
    """
    from torchdiffeq import odeint, odeint_adjoint

    x0 = check_state(x0, system.n_states, "x0")
    t = check_time_grid(t).to(dtype=x0.dtype, device=x0.device)
    rtol, atol = check_positive(rtol, "rtol"), check_positive(atol, "atol")
    _check_solver(method, options, t)
    loop = ClosedLoop(system, controller)
    integrate = odeint_adjoint if adjoint else odeint
    kwargs = dict(method=method, rtol=rtol, atol=atol, options=options)
    if adjoint:
        kwargs["adjoint_params"] = tuple(loop.parameters())
    x = integrate(loop, x0, t, **kwargs)
    evaluations = loop.evaluations
    u = loop.control_trajectory(t, x)
    return Solution(t=t, x=x, u=u, solver={"method": method, "rtol": rtol, "atol": atol,
                                           "options": options or {}, "adjoint": adjoint}, evaluations=evaluations)


def solve_piecewise(system: ControlledVectorField, x0: torch.Tensor,
                    pieces: Sequence[tuple[Controller, torch.Tensor]], **solver) -> list[Solution]:
    """Solve piece after piece, each ``(controller, t)`` on its own grid from the end state of the one
    before, so that a control switching between pieces never falls inside a solver step (an adaptive
    solver stepping over a jump loses its accuracy there). ``solver``: keyword arguments of :func:`solve`.
    Consecutive grids must meet: each piece starts where the one before ends."""
    if not pieces:
        raise ValueError("pieces: give at least one (controller, t)")
    solutions: list[Solution] = []
    x = x0
    for i, (controller, t) in enumerate(pieces):
        if solutions and float(t[0]) != float(solutions[-1].t[-1]):
            raise ValueError(f"pieces[{i}] starts at t = {float(t[0])}, not where pieces[{i - 1}] ends "
                             f"({float(solutions[-1].t[-1])})")
        solutions.append(solve(system, controller, x, t, **solver))
        x = solutions[-1].x[-1]
    return solutions


def stitch(solutions: Sequence[Solution]) -> Solution:
    """The pieces of a piecewise solve (:func:`solve_piecewise`) as one solution on the joined grid: ``t``
    ``(N,)``, ``x`` ``(N, batch, n)`` and ``u`` ``(N, batch, m)`` with ``N = len(t_0) + sum_i (len(t_i) - 1)``.
    Each piece must start where the one before ends, in time and in state; that shared point is kept once, with
    the earlier piece's control (at a switch, the control up to it). ``solver``: the first piece's;
    ``evaluations``: the sum over the pieces."""
    solutions = list(solutions)
    if not solutions:
        raise ValueError("solutions: give at least one Solution")
    for i, piece in enumerate(solutions):
        if not isinstance(piece, Solution):
            raise ValueError(f"solutions[{i}] must be a Solution, got {type(piece).__name__}")
        if i == 0:
            continue
        before = solutions[i - 1]
        if piece.x.shape[1:] != before.x.shape[1:] or piece.u.shape[1:] != before.u.shape[1:]:
            raise ValueError(f"solutions[{i}] has states {tuple(piece.x.shape[1:])} and controls "
                             f"{tuple(piece.u.shape[1:])}, solutions[{i - 1}] {tuple(before.x.shape[1:])} and "
                             f"{tuple(before.u.shape[1:])}")
        if float(piece.t[0]) != float(before.t[-1]):
            raise ValueError(f"solutions[{i}] starts at t = {float(piece.t[0])}, not where solutions[{i - 1}] ends "
                             f"({float(before.t[-1])})")
        if not torch.equal(piece.x[0], before.x[-1]):
            raise ValueError(f"solutions[{i}] does not start from the state that solutions[{i - 1}] ends in")
    first, rest = solutions[0], solutions[1:]
    return Solution(t=torch.cat([first.t] + [p.t[1:] for p in rest]),
                    x=torch.cat([first.x] + [p.x[1:] for p in rest]),
                    u=torch.cat([first.u] + [p.u[1:] for p in rest]),
                    solver=dict(first.solver), evaluations=sum(p.evaluations for p in solutions))


def rk4_step(system: ControlledVectorField, t: float, x: torch.Tensor, u: torch.Tensor, dt: float) -> torch.Tensor:
    """One classical RK4 step of length ``dt`` with ``u`` held (``x`` ``(batch, n)``, ``u`` ``(batch, m)``)."""
    k1 = system.f(t, x, u)
    k2 = system.f(t + dt / 2, x + dt / 2 * k1, u)
    k3 = system.f(t + dt / 2, x + dt / 2 * k2, u)
    k4 = system.f(t + dt, x + dt * k3, u)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


class RK4Discretisation(DiscreteTimeSystem):
    """The discrete-time system ``x_{k+1} = x_k + RK4 step of dt`` of a continuous one, the control held
    over each step (zero-order hold): what a sampled-data controller, a direct transcription and
    :func:`neuralcontrol.rollout` see of ``system``. Step ``k`` starts at ``t = k dt``."""

    def __init__(self, system: ControlledVectorField, dt: float):
        self.system, self.dt = system, check_positive(dt, "dt")
        self.n_states, self.n_controls = system.n_states, system.n_controls

    def step(self, x: torch.Tensor, u: torch.Tensor, k: int, w: Optional[torch.Tensor] = None) -> torch.Tensor:
        return rk4_step(self.system, k * self.dt, x, u, self.dt)


def euler_maruyama(system: ControlledVectorField, x0: torch.Tensor, t: torch.Tensor, *, sigma: float,
                   generator: torch.Generator, controller: Optional[Controller] = None,
                   u: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Paths of ``dx = f(t, x, u) dt + sigma dW`` on the grid ``t`` by the Euler–Maruyama scheme: the noise of
    step ``k`` has standard deviation ``sigma sqrt(t_{k+1} - t_k)``, so the paths converge to the SDE's as the
    steps shrink. The control is ``controller(t_k, x_k)`` (closed loop) or, open loop, ``u`` of shape
    ``(len(t) - 1, 1 or batch, m)`` held over each step. All the noise is drawn first, from ``generator``.
    Returns ``(len(t), batch, n)``."""
    x = check_state(x0, system.n_states, "x0")
    t = check_time_grid(t).to(dtype=x.dtype, device=x.device)
    sigma = check_nonnegative(sigma, "sigma")
    if (controller is None) == (u is None):
        raise ValueError("give exactly one of controller and u")
    steps, (batch, n) = t.numel() - 1, x.shape
    if u is not None and (u.dim() != 3 or u.shape[0] != steps or u.shape[1] not in (1, batch)
                          or u.shape[2] != system.n_controls):
        raise ValueError(f"u must have shape ({steps}, 1 or {batch}, {system.n_controls}), got {tuple(u.shape)}")
    dt = t[1:] - t[:-1]
    noise = sigma * dt.sqrt()[:, None, None] * torch.randn(steps, batch, n, generator=generator, dtype=x.dtype,
                                                            device=x.device)
    path = [x]
    for k in range(steps):
        u_k = controller(t[k], x) if controller is not None else u[k].expand(batch, system.n_controls)
        x = x + system.f(t[k], x, u_k) * dt[k] + noise[k]
        path.append(x)
    return torch.stack(path)
