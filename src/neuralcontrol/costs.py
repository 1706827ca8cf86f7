"""The costs every section shares: the finite-horizon cost of the paper's Eq. (2) for discrete time, its
continuous-time form (Eq. 24), and the control energy ``int u^2 dt`` that several of the paper's costs contain.

    J[{x_k}, {u_k}] = sum_{k=0}^{T-1} L(x_k, u_k, k) + V(x_T)

Trajectories are time-major: ``x`` has shape ``(T+1, batch, n)`` and ``u`` has ``(T, batch, m)``.
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np
import torch

from ._checks import check_positive_int

__all__ = ["FiniteHorizonCost", "ContinuousCost", "control_energy"]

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
    r""":math:`J = \int_{t_0}^{t_N} L(t, x, u)\,\mathrm{d}t + V(x(t_N))`, the paper's Eq. (24), one value per
    trajectory, on a :class:`neuralcontrol.Solution` (or ``t``, ``x``, ``u``).

    The running cost is integrated by the trapezoidal rule on the solution's own time grid (error
    ``O(h^2)`` in the grid step, not the solver's step: choose the grid fine enough).

    Args:
        running: ``L(t, x, u) -> (len(t), batch)`` for all grid points at once, with ``t`` of shape
            ``(len(t), 1)``, ``x`` ``(len(t), batch, n)``, ``u`` ``(len(t), batch, m)``; or ``None``.
        terminal: ``V(x_N) -> (batch,)``, one value per trajectory; or ``None``.

    A cost of another shape raises ``ValueError`` (a ``(batch, 1)`` terminal cost would broadcast into a
    ``(batch, batch)`` J).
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
        batch = x.shape[1]
        J = x.new_zeros(batch)
        if self.running is not None:
            L = _checked(self.running(t.reshape(-1, 1), x, u), (x.shape[0], batch), "running")
            J = J + torch.trapezoid(L, t.to(L), dim=0)
        if self.terminal is not None:
            J = J + _checked(self.terminal(x[-1]), (batch,), "terminal")
        return J


def control_energy(u, t=None, *, dt: Optional[float] = None, widths=None, rule: str = "trapezoid", dim: int = 0):
    """The control energy ``int u^2 dt`` of a control ``u`` (a tensor or an array), in one of three forms:

    - ``dt``: a piecewise-constant control, ``u_k`` held for ``dt`` on every step: ``dt * sum u_k^2`` (exact);
    - ``widths``: the same with its own width per step (broadcast against ``u``): ``sum u_k^2 w_k`` (exact);
    - ``t``: a control sampled on the grid ``t`` along ``dim``, integrated by the trapezoidal rule (error
      ``O(h^2)``) or, with ``rule="simpson"``, Simpson's rule (``O(h^4)``, through scipy).

    Every element is summed (all controls, all members of a batch). A tensor gives a 0-d tensor that
    carries gradients (Simpson's rule: a float); an array gives a float. The paper's ``J10 = 4 int u^2 dt``
    and the Kuramoto and MPC energies are this with their factors.
    """
    given = [name for name, value in (("t", t), ("dt", dt), ("widths", widths)) if value is not None]
    if len(given) != 1:
        raise ValueError(f"give exactly one of t (a sampled control), dt or widths (a piecewise-constant one), "
                         f"got {given or 'none'}")
    if rule not in ("trapezoid", "simpson"):
        raise ValueError(f"rule must be 'trapezoid' or 'simpson', got {rule!r}")
    tensor = torch.is_tensor(u)
    if not tensor:
        u = np.asarray(u, dtype=float)
    if dt is not None:
        energy = (u ** 2).sum() * dt
    elif widths is not None:
        energy = (u ** 2 * widths).sum()
    elif rule == "simpson":
        from scipy.integrate import simpson

        values = (u.detach().cpu().numpy() if tensor else u) ** 2
        grid = t.detach().cpu().numpy() if torch.is_tensor(t) else np.asarray(t, dtype=float)
        if grid.ndim != 1 or grid.shape[0] != values.shape[dim]:
            raise ValueError(f"t must be 1-D with one point per sample of u along dim {dim}, got {grid.shape} "
                             f"for u {values.shape}")
        energy = simpson(values, x=grid, axis=dim)
        return float(np.sum(energy))
    else:
        if tensor:
            grid = t if torch.is_tensor(t) else torch.as_tensor(t, dtype=u.dtype)
            if grid.dim() != 1 or grid.shape[0] != u.shape[dim]:
                raise ValueError(f"t must be 1-D with one point per sample of u along dim {dim}, got "
                                 f"{tuple(grid.shape)} for u {tuple(u.shape)}")
            energy = torch.trapezoid(u ** 2, grid.to(u), dim=dim)
        else:
            grid = np.asarray(t, dtype=float)
            if grid.ndim != 1 or grid.shape[0] != u.shape[dim]:
                raise ValueError(f"t must be 1-D with one point per sample of u along dim {dim}, got {grid.shape} "
                                 f"for u {u.shape}")
            energy = np.trapezoid(u ** 2, grid, axis=dim) if hasattr(np, "trapezoid") else np.trapz(u ** 2, grid, axis=dim)
        energy = energy.sum() if energy.ndim else energy
    return energy if tensor else float(energy)

