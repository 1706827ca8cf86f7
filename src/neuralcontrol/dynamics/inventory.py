"""Single- and dual-sourcing inventory dynamics (paper §2.3), batched over demand trajectories.

State layout (time-major trajectories ``(T+1, M, n)`` as everywhere in the library):

* single sourcing, lead time ``l``: ``x = [I, q_{k-l}, ..., q_{k-1}]`` (``n = 1 + l``); control ``[q_k]``;
* dual sourcing, lead times ``l_e < l_r``: ``x = [I, q^r_{k-l_r}, ..., q^r_{k-1}, q^e_{k-l_e}, ...,
  q^e_{k-1}]`` (``n = 1 + l_r + l_e``); control ``[q^r_k, q^e_k]``.

Pipelines are oldest first: column 1 of each pipeline is the order that arrives in period ``k``. With a
lead time of 0 the order placed in period ``k`` arrives at once. The demand ``D_k`` is the rollout's
exogenous input ``w_k`` (shape ``(M, 1)``). Per period (paper Eqs. inv_update, dual_sourcing_cost):

    I_{k+1} = I_k + q^r_{k-l_r} + q^e_{k-l_e} - D_k
    c_k = c_r q^r_k + c_e q^e_k + h max(0, I_{k+1}) + b max(0, -I_{k+1})

and the loss is the average cost per period J3 (the paper's Eq. (20), with the paper's gamma = 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch

from .._checks import check_device, check_nonnegative, check_nonnegative_int, check_positive_int
from ..costs import FiniteHorizonCost
from .base import DiscreteTimeSystem

__all__ = ["DiscreteDemand", "SingleSourcing", "DualSourcing", "average_cost_per_period", "holding_and_shortage"]


@dataclass(frozen=True)
class DiscreteDemand:
    """A demand distribution on the integers ``support`` with probabilities ``pmf``."""

    support: tuple[int, ...]
    pmf: tuple[float, ...]

    def __post_init__(self):
        support = np.asarray(self.support)
        pmf = np.asarray(self.pmf, dtype=np.float64)
        if support.ndim != 1 or support.size == 0:
            raise ValueError("support must be a non-empty sequence of integers")
        if not np.all(np.equal(np.mod(support, 1), 0)) or support.min() < 0:
            raise ValueError(f"support must hold non-negative integers, got {self.support!r}")
        if np.unique(support).size != support.size:
            raise ValueError("support must not repeat a value")
        if pmf.shape != support.shape:
            raise ValueError(f"pmf must have one probability per support point ({support.size}), got {pmf.size}")
        if not np.all(np.isfinite(pmf)) or pmf.min() < 0:
            raise ValueError("pmf must hold finite non-negative probabilities")
        if abs(pmf.sum() - 1.0) > 1e-9:
            raise ValueError(f"pmf must sum to one, got {pmf.sum()!r}")
        order = np.argsort(support)
        object.__setattr__(self, "support", tuple(int(v) for v in support[order]))
        object.__setattr__(self, "pmf", tuple(float(v) for v in pmf[order]))

    @classmethod
    def uniform(cls, low: int, high: int) -> "DiscreteDemand":
        """The discrete uniform distribution U{low, ..., high}."""
        low = check_nonnegative_int(low, "low")
        high = check_nonnegative_int(high, "high")
        if high < low:
            raise ValueError(f"high ({high}) must be >= low ({low})")
        n = high - low + 1
        return cls(tuple(range(low, high + 1)), (1.0 / n,) * n)

    @property
    def mean(self) -> float:
        return float(np.dot(self.support, self.pmf))

    @property
    def max(self) -> int:
        return self.support[-1]

    def convolve(self, periods: int) -> tuple[np.ndarray, np.ndarray]:
        """Support and pmf of the total demand over ``periods`` independent periods."""
        periods = check_positive_int(periods, "periods")
        lo, hi = self.support[0], self.support[-1]
        base = np.zeros(hi - lo + 1)
        base[np.asarray(self.support) - lo] = self.pmf
        pmf = np.array([1.0])
        for _ in range(periods):
            pmf = np.convolve(pmf, base)
        return np.arange(periods * lo, periods * lo + pmf.size), pmf

    def sample(self, shape: tuple[int, ...], generator: Optional[torch.Generator] = None,
               dtype: torch.dtype = torch.float32, device=None) -> torch.Tensor:
        """Independent draws of the given shape (inverse-CDF sampling, so one uniform per draw)."""
        device = check_device(device)
        cdf = torch.tensor(np.cumsum(self.pmf), dtype=torch.float64, device=device)
        cdf[-1] = 1.0
        uniform = torch.rand(shape, generator=generator, dtype=torch.float64, device=device)
        index = torch.searchsorted(cdf, uniform, right=True).clamp_(max=len(self.support) - 1)
        values = torch.tensor(self.support, dtype=dtype, device=device)
        return values[index]


def holding_and_shortage(I: torch.Tensor, h: float, b: float) -> torch.Tensor:
    """The period cost of the paper's Eq. (20) on the inventory ``I`` after demand:
    ``h max(0, I) + b max(0, -I)``, elementwise. The single place J3's stage cost is written (the exact MDP
    of :func:`neuralcontrol.solve_average_cost` takes its expectation from it)."""
    return h * torch.relu(I) + b * torch.relu(-I)


class SingleSourcing(DiscreteTimeSystem):
    """Single sourcing with lead time ``l >= 0`` (paper §2.3.1); state ``[I, q_{k-l}, ..., q_{k-1}]``."""

    n_controls = 1

    def __init__(self, holding_cost: float = 5.0, shortage_cost: float = 495.0, lead_time: int = 0):
        self.h = check_nonnegative(holding_cost, "holding_cost")
        self.b = check_nonnegative(shortage_cost, "shortage_cost")
        self.l = check_nonnegative_int(lead_time, "lead_time")
        self.n_states = 1 + self.l

    def step(self, x: torch.Tensor, u: torch.Tensor, k: int, w: Optional[torch.Tensor] = None) -> torch.Tensor:
        if w is None:
            raise ValueError("w (the demand D_k, shape (M, 1)) is required by an inventory system")
        I, pipeline = x[:, :1], x[:, 1:]
        if self.l == 0:
            return I + u - w  # the order arrives at once
        return torch.cat([I + pipeline[:, :1] - w, pipeline[:, 1:], u], dim=1)

    def inventory_position(self, x: torch.Tensor) -> torch.Tensor:
        """``I_k + q_{k-l} + ... + q_{k-1}``, the paper's inventory position, shape ``(M,)``."""
        return x.sum(dim=1)

    def cost(self) -> FiniteHorizonCost:
        """The total cost sum_k c_k of the paper's Eq. (15), written as Eq. (2).

        ``c_k`` charges ``I_{k+1}``: with the state at the start of each period, the holding and
        shortage cost of ``I_k`` is a running cost for ``k >= 1`` and that of ``I_T`` is terminal.
        """
        return _sourcing_cost(self, order_costs=None)


class DualSourcing(DiscreteTimeSystem):
    """Dual sourcing with lead times ``0 <= l_e < l_r`` (paper §2.3.2).

    State ``[I, regular pipeline (l_r), expedited pipeline (l_e)]``, control ``[q^r, q^e]``.
    """

    n_controls = 2

    def __init__(self, holding_cost: float = 5.0, shortage_cost: float = 495.0, regular_order_cost: float = 0.0,
                 expedited_order_cost: float = 20.0, lead_time_regular: int = 2, lead_time_expedited: int = 0):
        self.h = check_nonnegative(holding_cost, "holding_cost")
        self.b = check_nonnegative(shortage_cost, "shortage_cost")
        self.c_r = check_nonnegative(regular_order_cost, "regular_order_cost")
        self.c_e = check_nonnegative(expedited_order_cost, "expedited_order_cost")
        self.l_r = check_nonnegative_int(lead_time_regular, "lead_time_regular")
        self.l_e = check_nonnegative_int(lead_time_expedited, "lead_time_expedited")
        if self.l_e >= self.l_r:
            raise ValueError(f"lead_time_expedited ({self.l_e}) must be smaller than lead_time_regular ({self.l_r})")
        self.n_states = 1 + self.l_r + self.l_e

    def split(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(I (M,), regular pipeline (M, l_r), expedited pipeline (M, l_e))`` from states ``x``."""
        return x[:, 0], x[:, 1 : 1 + self.l_r], x[:, 1 + self.l_r :]

    def step(self, x: torch.Tensor, u: torch.Tensor, k: int, w: Optional[torch.Tensor] = None) -> torch.Tensor:
        if w is None:
            raise ValueError("w (the demand D_k, shape (M, 1)) is required by an inventory system")
        I = x[:, :1]
        regular = x[:, 1 : 1 + self.l_r]
        expedited = x[:, 1 + self.l_r :]
        q_r, q_e = u[:, :1], u[:, 1:]
        arriving = regular[:, :1] + (expedited[:, :1] if self.l_e > 0 else q_e)
        parts = [I + arriving - w, regular[:, 1:], q_r]
        if self.l_e > 0:
            parts += [expedited[:, 1:], q_e]
        return torch.cat(parts, dim=1)

    def cost(self) -> FiniteHorizonCost:
        """The total cost sum_k c_k of the paper's Eq. (22), written as Eq. (2) (see
        :meth:`SingleSourcing.cost` for how the charge of ``c_k`` on ``I_{k+1}`` is placed)."""
        return _sourcing_cost(self, order_costs=(self.c_r, self.c_e))


def _sourcing_cost(system, order_costs: Optional[tuple[float, float]]) -> FiniteHorizonCost:
    # The paper sets the discount gamma of the paper's Eq. (20) to 1; so does this cost.
    def running(x: torch.Tensor, u: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
        # x: (T, M, n) states at the start of periods 0..T-1; u: (T, M, m); k: (T, 1)
        stock = holding_and_shortage(x[..., 0], system.h, system.b) * (k >= 1)
        if order_costs is None:
            return stock
        return stock + order_costs[0] * u[..., 0] + order_costs[1] * u[..., 1]

    def terminal(x_T: torch.Tensor) -> torch.Tensor:
        return holding_and_shortage(x_T[:, 0], system.h, system.b)

    return FiniteHorizonCost(running=running, terminal=terminal, vectorized=True)


def average_cost_per_period(system, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """J3 of the paper's Eq. (20) for each trajectory: the total cost divided by ``T``, shape ``(M,)``."""
    return system.cost()(x, u) / u.shape[0]
