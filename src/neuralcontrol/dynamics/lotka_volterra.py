"""The generalised Lotka–Volterra equations with antibiotic inputs (paper §3.2, Eq. glv).

    dx_i/dt = x_i (b_i + sum_j m_ij x_j + sum_c eps_ic u_c)

``u`` holds one dose per drug (for the section: clindamycin and the targeted antibiotic), and
``susceptibility`` one column ``eps_c`` per drug.
"""

from __future__ import annotations

import numpy as np
import torch

from ..costs import ContinuousCost
from .continuous import ControlledVectorField, Solution

__all__ = ["GeneralizedLotkaVolterra", "treatment_cost"]


def _finite(name: str, value, shape=None) -> torch.Tensor:
    value = torch.tensor(np.array(value, dtype=np.float64)) if not torch.is_tensor(value) else value.to(torch.float64)
    if shape is not None and tuple(value.shape) != shape:
        raise ValueError(f"{name} must have shape {shape}, got {tuple(value.shape)}")
    if not torch.isfinite(value).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return value


class GeneralizedLotkaVolterra(ControlledVectorField):
    """``growth`` ``b`` ``(n,)``, ``interactions`` ``M`` ``(n, n)`` (``m_ij``: effect of ``j`` on ``i``),
    ``susceptibility`` ``(n,)`` for one drug or ``(n, drugs)``. Float64 throughout: abundances span
    ten orders of magnitude."""

    def __init__(self, growth, interactions, susceptibility):
        b = _finite("growth", growth)
        if b.dim() != 1:
            raise ValueError(f"growth must be a vector, got shape {tuple(b.shape)}")
        n = b.numel()
        self.b = b
        self.M = _finite("interactions", interactions, (n, n))
        eps = _finite("susceptibility", susceptibility)
        if eps.dim() == 1:
            eps = eps[:, None]
        if eps.dim() != 2 or eps.shape[0] != n:
            raise ValueError(f"susceptibility must have shape ({n},) or ({n}, drugs), got {tuple(eps.shape)}")
        self.eps = eps
        self.n_states, self.n_controls = n, eps.shape[1]

    def f(self, t: torch.Tensor, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        b, M, eps = (a.to(x) for a in (self.b, self.M, self.eps))
        return x * (b + x @ M.T + u @ eps.T)


def treatment_cost(treatment: Solution, after: Solution, *, species: int, mu: float, drug: int = 1) -> torch.Tensor:
    """The paper's J6 (Eq. J6) for one treatment: the mean abundance of ``species`` from the start of
    ``treatment`` to the end of ``after`` (the course that follows it), plus ``mu`` times the mean squared dose
    of ``drug`` over the treatment, each by the trapezoidal rule on the solutions' grids. One value per
    trajectory of the batch."""
    abundance = ContinuousCost(running=lambda t, x, u: x[..., species])
    dose = ContinuousCost(running=lambda t, x, u: u[..., drug] ** 2)
    span, treated = after.t[-1] - treatment.t[0], treatment.t[-1] - treatment.t[0]
    return (abundance(treatment) + abundance(after)) / span + mu * dose(treatment) / treated
