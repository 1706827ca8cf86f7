"""Continuous-time systems ``dx/dt = f(t, x, u)`` under a controller, solved with torchdiffeq.

A controlled vector field is not something ``torchdiffeq.odeint`` can take: it wants ``func(t, x)``.
:class:`ClosedLoop` is that function: an ``nn.Module`` holding the system and the controller, with
``forward(t, x) = f(t, x, controller(t, x))``, so ``odeint`` and ``odeint_adjoint`` (which needs the
controller's parameters registered on the module it differentiates) take it unchanged. An open-loop
controller ignores ``x``; a closed-loop one ignores ``t``.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Callable, Optional

import torch
from torch import nn

from .._checks import check_positive, check_state

__all__ = ["ControlledVectorField", "ClosedLoop", "Solution", "solve", "check_time_grid"]

Controller = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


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


@dataclass
class Solution:
    """``x``: ``(len(t), batch, n)``; ``u``: the control on the same grid, ``(len(t), batch, m)``;
    ``solver``: the method and tolerances that produced it (print it with the result: the paper
    warns that solver choices change results)."""

    t: torch.Tensor
    x: torch.Tensor
    u: torch.Tensor
    solver: dict = field(default_factory=dict)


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
    """
    from torchdiffeq import odeint, odeint_adjoint

    x0 = check_state(x0, system.n_states, "x0")
    t = check_time_grid(t).to(dtype=x0.dtype, device=x0.device)
    rtol, atol = check_positive(rtol, "rtol"), check_positive(atol, "atol")
    loop = ClosedLoop(system, controller)
    integrate = odeint_adjoint if adjoint else odeint
    kwargs = dict(method=method, rtol=rtol, atol=atol, options=options)
    if adjoint:
        kwargs["adjoint_params"] = tuple(loop.parameters())
    x = integrate(loop, x0, t, **kwargs)
    u = loop.control_trajectory(t, x)
    return Solution(t=t, x=x, u=u, solver={"method": method, "rtol": rtol, "atol": atol,
                                           "options": options or {}, "adjoint": adjoint})
