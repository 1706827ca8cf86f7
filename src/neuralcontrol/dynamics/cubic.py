"""The nonlinear test problem of the paper's §4–5 (adapted from Gong et al. 2006):
``x1' = x2^3``, ``x2' = u``, from ``(0, 1)`` to ``(0.3875, 0.25)`` at ``T = 2``, minimising
``J10 = 4 int_0^2 u^2 dt``. The analytic optimum is
:func:`neuralcontrol.baselines.analytic.cubic_velocity_optimum`."""

from __future__ import annotations

import torch

from .continuous import ControlledVectorField

__all__ = ["CubicVelocity"]


class CubicVelocity(ControlledVectorField):
    """State ``(x1, x2)``, control ``u``: ``x1' = x2^3``, ``x2' = u``."""

    n_states = 2
    n_controls = 1

    def f(self, t: torch.Tensor, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        return torch.cat([x[:, 1:2] ** 3, u], dim=1)
