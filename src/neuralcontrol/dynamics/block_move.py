"""Moving a block against friction (paper §3.1; Gong et al. 2006): ``x' = v``, ``v' = -v + u``."""

from __future__ import annotations

import torch

from ..costs import ContinuousCost
from .continuous import ControlledVectorField, Solution

__all__ = ["BlockMove", "constant_control_trajectory", "mechanical_work", "terminal_error"]


class BlockMove(ControlledVectorField):
    """State ``(x, v)``, control the force ``u``. With ``u >= 0`` and ``v(0) > 0`` the velocity stays
    positive (``v' >= -v`` gives ``v(t) >= v(0) e^{-t}``), so the paper's ``v >= 0`` holds by itself."""

    n_states = 2
    n_controls = 1

    def f(self, t: torch.Tensor, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        v = x[:, 1:2]
        return torch.cat([v, -v + u], dim=1)


def constant_control_trajectory(t: torch.Tensor, u: float, x0: float = 0.0, v0: float = 1.0) -> torch.Tensor:
    """The exact ``(x, v)`` under a constant force ``u``: ``v = u + (v0 - u) e^{-t}``,
    ``x = x0 + u t + (v0 - u)(1 - e^{-t})``; shape ``(len(t), 2)``."""
    decay = torch.exp(-t)
    v = u + (v0 - u) * decay
    x = x0 + u * t + (v0 - u) * (1 - decay)
    return torch.stack([x, v], dim=1)


_WORK = ContinuousCost(running=lambda t, x, u: u[..., 0] * x[..., 1])


def mechanical_work(solution: Solution) -> torch.Tensor:
    """The work of the force, ``W[u, v] = int_0^T u v dt`` (the paper's Eq. (25)), by the trapezoidal rule on the
    solution's grid (:class:`neuralcontrol.ContinuousCost`); one value per trajectory."""
    return _WORK(solution)


def terminal_error(solution: Solution, target) -> torch.Tensor:
    """``J4 = ||z(T) - z*||^2`` (the paper's Eq. (27)): the squared distance of the final state from ``target``, one value
    per trajectory."""
    target = torch.as_tensor(target, dtype=solution.x.dtype, device=solution.x.device)
    return ((solution.x[-1] - target) ** 2).sum(-1)
