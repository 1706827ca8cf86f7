"""The finite-horizon cost of the paper's Eq. (2), defined once for every discrete-time section.

    J[{x_k}, {u_k}] = sum_{k=0}^{T-1} L(x_k, u_k, k) + V(x_T)

Trajectories are time-major: ``x`` has shape ``(T+1, batch, n)`` and ``u`` has ``(T, batch, m)``.
"""

from __future__ import annotations

from typing import Callable, Optional

import torch

from ._checks import check_positive_int

__all__ = ["FiniteHorizonCost", "ContinuousCost"]

RunningCost = Callable[[torch.Tensor, torch.Tensor, int], torch.Tensor]
TerminalCost = Callable[[torch.Tensor], torch.Tensor]


class FiniteHorizonCost:
    """``J = sum_k L(x_k, u_k, k) + V(x_T)``, one value per trajectory of the batch.

    Args:
        running: ``L(x_k, u_k, k) -> (batch,)`` with ``x_k`` of shape ``(batch, n)`` and ``u_k`` of
            shape ``(batch, m)``; ``None`` for no running cost.
        terminal: ``V(x_T) -> (batch,)``; ``None`` for no terminal cost.
        vectorized: ``running`` takes all steps at once: ``L(x[:-1], u, k) -> (T, batch)`` with
            ``k`` a tensor of shape ``(T, 1)``. One call instead of ``T`` for long horizons.
    """

    def __init__(self, running: Optional[RunningCost] = None, terminal: Optional[TerminalCost] = None,
                 *, vectorized: bool = False):
        if running is None and terminal is None:
            raise ValueError("running and terminal: give at least one of the two costs")
        self.running = running
        self.terminal = terminal
        self.vectorized = bool(vectorized)

    def __call__(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        if x.dim() != 3:
            raise ValueError(f"x must have shape (T+1, batch, n), got {tuple(x.shape)}")
        if u.dim() != 3:
            raise ValueError(f"u must have shape (T, batch, m), got {tuple(u.shape)}")
        T = check_positive_int(u.shape[0], "u.shape[0] (T)")
        if x.shape[0] != T + 1 or x.shape[1] != u.shape[1]:
            raise ValueError(
                f"x of shape {tuple(x.shape)} does not match u of shape {tuple(u.shape)}: "
                "need x.shape[0] == u.shape[0] + 1 and the same batch size"
            )
        batch = x.shape[1]
        J = x.new_zeros(batch)
        if self.running is not None and self.vectorized:
            k = torch.arange(T, device=x.device).reshape(T, 1)
            J = J + _checked(self.running(x[:-1], u, k), (T, batch), "running (vectorized)").sum(dim=0)
        elif self.running is not None:
            for k in range(T):
                J = J + _checked(self.running(x[k], u[k], k), (batch,), "running")
        if self.terminal is not None:
            J = J + _checked(self.terminal(x[T]), (batch,), "terminal")
        return J


def _checked(value: torch.Tensor, shape: tuple, name: str) -> torch.Tensor:
    # a (batch, 1) cost would broadcast against (batch,) into a (batch, batch) J without a word
    if not torch.is_tensor(value) or tuple(value.shape) != shape:
        got = tuple(value.shape) if torch.is_tensor(value) else type(value).__name__
        raise ValueError(f"{name} cost must return shape {shape}, got {got}")
    return value


class ContinuousCost:
    """``J = int_{t_0}^{t_N} L(t, x, u) dt + V(x(t_N))``, the paper's Eq. (24), one value per
    trajectory, on a :class:`neuralcontrol.Solution` (or ``t``, ``x``, ``u``).

    The running cost is integrated by the trapezoidal rule on the solution's own time grid (error
    ``O(h^2)`` in the grid step, not the solver's step: choose the grid fine enough).

    Args:
        running: ``L(t, x, u) -> (len(t), batch)`` for all grid points at once, with ``t`` of shape
            ``(len(t), 1)``, ``x`` ``(len(t), batch, n)``, ``u`` ``(len(t), batch, m)``; or ``None``.
        terminal: ``V(x_N) -> (batch,)``; or ``None``.
    """

    def __init__(self, running=None, terminal=None):
        if running is None and terminal is None:
            raise ValueError("running and terminal: give at least one of the two costs")
        self.running = running
        self.terminal = terminal

    def __call__(self, solution=None, *, t=None, x=None, u=None) -> torch.Tensor:
        if solution is not None:
            t, x, u = solution.t, solution.x, solution.u
        if x is None or x.dim() != 3 or t is None or t.shape[0] != x.shape[0]:
            raise ValueError("need t (N,) and x (N, batch, n) on the same grid")
        J = x.new_zeros(x.shape[1])
        if self.running is not None:
            L = self.running(t.reshape(-1, 1), x, u)
            if L.shape != x.shape[:2]:
                raise ValueError(f"running cost must return shape {tuple(x.shape[:2])}, got {tuple(L.shape)}")
            J = J + torch.trapezoid(L, t.to(L), dim=0)
        if self.terminal is not None:
            J = J + self.terminal(x[-1])
        return J
