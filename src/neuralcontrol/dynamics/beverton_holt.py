"""Beverton–Holt population under harvesting (paper §2.1, Eq. (3)) and its objective J1.

    x_{k+1} = r x_k / (1 + a x_k) (1 - u_k),   u_k in [0, 1] the harvested fraction.

    J1 = sum_{k=0}^{T-1} [ gamma^k u_k r x_k / (1 + a x_k) - c u_k^2 ]   (to be maximised)

The paper's Eq. (4) prints ``gamma^k x_k r x_k/(1 + a x_k)``; the harvest is ``u_k`` times the
recruitment, as in the paper's own Hamiltonian (with ``x_k`` the optimum would be ``u = 0``).
"""

from __future__ import annotations

import torch

from .._checks import check_nonnegative, check_positive
from ..costs import FiniteHorizonCost
from .base import DiscreteTimeSystem

__all__ = ["BevertonHolt", "harvest_benefit"]


class BevertonHolt(DiscreteTimeSystem):
    """Harvested Beverton–Holt map with growth rate ``r`` (> 0) and density dependence ``a`` (> 0)."""

    n_states = 1
    n_controls = 1

    def __init__(self, r: float = 1.5, a: float = 0.1):
        self.r = check_positive(r, "r")
        self.a = check_positive(a, "a")

    def recruitment(self, x: torch.Tensor) -> torch.Tensor:
        """``g(x) = r x / (1 + a x)``, the population before harvesting."""
        return self.r * x / (1 + self.a * x)

    def recruitment_derivative(self, x: torch.Tensor) -> torch.Tensor:
        """``g'(x) = r / (1 + a x)^2``."""
        return self.r / (1 + self.a * x) ** 2

    @property
    def carrying_capacity(self) -> float:
        """Fixed point ``(r - 1) / a`` of the unharvested map (for ``r > 1``)."""
        return (self.r - 1) / self.a

    def step(self, x: torch.Tensor, u: torch.Tensor, k: int, w=None) -> torch.Tensor:
        return self.recruitment(x) * (1 - u)


def harvest_benefit(system: BevertonHolt, gamma: float = 1.0, c: float = 10.0) -> FiniteHorizonCost:
    """J1, the discounted net benefit of harvesting, with discount ``gamma`` and effort cost ``c``.

    It is a benefit: controllers are trained on ``-J1``.
    """
    gamma = check_nonnegative(gamma, "gamma")
    c = check_nonnegative(c, "c")

    def running(x: torch.Tensor, u: torch.Tensor, k: int) -> torch.Tensor:
        harvest = u * system.recruitment(x)
        return (gamma**k * harvest - c * u**2).sum(dim=-1)

    return FiniteHorizonCost(running=running)
