"""The nonlinear test problem of the paper's §4–5 (adapted from Gong et al. 2006):
``x1' = x2^3``, ``x2' = u``, from ``(0, 1)`` to ``(0.3875, 0.25)`` at ``T = 2``, minimising
``J10 = 4 int_0^2 u^2 dt``. The analytic optimum is
:func:`neuralcontrol.baselines.analytic.cubic_velocity_optimum`."""

from __future__ import annotations

import numpy as np
import torch
from ..costs import control_energy
from .continuous import ControlledVectorField

__all__ = ["CubicVelocity", "control_effort"]


class CubicVelocity(ControlledVectorField):
    """State ``(x1, x2)``, control ``u``: ``x1' = x2^3``, ``x2' = u``."""

    n_states = 2
    n_controls = 1

    def f(self, t: torch.Tensor, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        return torch.cat([x[:, 1:2] ** 3, u], dim=1)


def control_effort(u, *, t=None, dt: float | None = None) -> float:
    """``J10 = 4 int_0^T u^2 dt`` (Eq. J10) of a scalar control, :func:`neuralcontrol.control_energy` times 4:
    sampled on the grid ``t`` (Simpson's rule, error ``O(h^4)``), or with ``dt`` a piecewise-constant control,
    ``u_k`` held for ``dt`` on each step (exact). ``u`` and ``t``: 1-D arrays or tensors."""
    if (t is None) == (dt is None):
        raise ValueError("give exactly one of t (a sampled control) and dt (a piecewise-constant one)")
    u = u.detach().cpu().numpy() if torch.is_tensor(u) else np.asarray(u, dtype=float)
    if dt is not None:
        return 4 * control_energy(u, dt=dt)  # times 4, a power of two: exact, so J10 rounds as the energy does
    t = t.detach().cpu().numpy() if torch.is_tensor(t) else np.asarray(t, dtype=float)
    if u.shape != t.shape or u.ndim != 1:
        raise ValueError(f"u and t must be 1-D of the same length, got {u.shape} and {t.shape}")
    return 4 * control_energy(u, t, rule="simpson")
