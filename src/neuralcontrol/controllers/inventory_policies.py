"""Ordering policies for the sourcing systems of :mod:`neuralcontrol.dynamics.inventory`.

Each policy is a controller ``policy(k, x) -> u`` for :func:`neuralcontrol.rollout`, batched over the
rows of ``x``; parameters may be tensors of shape ``(M, 1)`` so that one rollout scores a whole grid
of parameters on common random numbers.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import torch
from torch import nn

from .._checks import check_nonnegative_int
from ..dynamics.inventory import DualSourcing, SingleSourcing
from .ste import round_ste

__all__ = ["BaseStockPolicy", "CappedDualIndexPolicy", "InitialInventory", "InventoryNNC"]


class BaseStockPolicy:
    """``q_k = max(0, z - (I_k + q_{k-l} + ... + q_{k-1}))``, the paper's Eq. (18)."""

    def __init__(self, system: SingleSourcing, level):
        self.system = system
        self.level = level

    def __call__(self, k: int, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.level - self.system.inventory_position(x).unsqueeze(1))


class CappedDualIndexPolicy:
    """The capped dual index policy of Sun and Van Mieghem (2019), their Eq. (3).

    With the lead-time difference ``l = l_r - l_e`` and the inventory positions

        IP^e_k = I_k + (all orders arriving within the next l_e periods, this one included)
        IP^r_k = I_k + (all outstanding orders, regular and expedited)

    the orders are ``q^e_k = max(0, S_e - IP^e_k)`` and ``q^r_k = min(max(0, S_r - IP^r_k), cap)``.
    For ``l_e = 0`` this is the authors' (IJOC) implementation: ``IP^e = I_k + q^r_{k-l_r}`` and
    ``IP^r = I_k + q^r_{k-l_r} + ... + q^r_{k-1}``. (idinn 0.2 sums an empty slice of the regular
    pipeline for ``IP^r`` when ``l_e = 0``, i.e. uses ``I_k`` alone.) ``S_e``, ``S_r`` and ``cap`` may
    be numbers or tensors of shape ``(M, 1)``, one parameter set per row of ``x``.
    """

    def __init__(self, system: DualSourcing, expedited_level, regular_level, regular_cap):
        self.system = system
        self.s_e, self.s_r, self.cap = expedited_level, regular_level, regular_cap

    def inventory_positions(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(IP^e, IP^r)``, each of shape ``(M, 1)``."""
        I, regular, expedited = self.system.split(x)
        l_e = self.system.l_e
        ip_e = I + regular[:, : l_e + 1].sum(dim=1) + expedited.sum(dim=1)
        ip_r = I + regular.sum(dim=1) + expedited.sum(dim=1)
        return ip_e.unsqueeze(1), ip_r.unsqueeze(1)

    def __call__(self, k: int, x: torch.Tensor) -> torch.Tensor:
        ip_e, ip_r = self.inventory_positions(x)
        q_e = torch.relu(self.s_e - ip_e)
        q_r = torch.minimum(torch.relu(self.s_r - ip_r), torch.as_tensor(self.cap, dtype=x.dtype, device=x.device))
        return torch.cat([q_r, q_e], dim=1)

    def state_orders(self, inventory: np.ndarray, regular: np.ndarray, expedited: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The same orders ``(q^r, q^e)`` on numpy arrays of full states, the policy signature of the exact
        MDP (:func:`neuralcontrol.evaluate_policy`): ``inventory`` (S,), ``regular`` (S, l_r), ``expedited``
        (S, l_e). For whole-number parameters; no torch call, so an exact evaluation spends no time on
        small tensors."""
        l_e = self.system.l_e
        ip_e = inventory + regular[:, : l_e + 1].sum(axis=1) + expedited.sum(axis=1)
        ip_r = inventory + regular.sum(axis=1) + expedited.sum(axis=1)
        return np.minimum(np.maximum(self.s_r - ip_r, 0), self.cap), np.maximum(self.s_e - ip_e, 0)


class InitialInventory(nn.Module):
    """The initial state ``x_0 = [I_0, 0, ..., 0]`` with a learnable (or fixed) initial inventory.

    ``I_0`` is rounded to an integer by the straight-through estimator, so it trains like the orders.
    """

    def __init__(self, n_states: int, value: float = 0.0, learnable: bool = True):
        super().__init__()
        self.n_states = check_nonnegative_int(n_states, "n_states")
        if self.n_states == 0:
            raise ValueError("n_states must be at least 1")
        value = torch.tensor(float(value))
        self.value = nn.Parameter(value) if learnable else nn.Buffer(value)

    def forward(self, batch: int, dtype: Optional[torch.dtype] = None) -> torch.Tensor:
        I0 = round_ste(self.value).to(dtype or self.value.dtype)
        rest = torch.zeros(batch, self.n_states - 1, dtype=I0.dtype, device=I0.device)
        return torch.cat([I0.expand(batch, 1), rest], dim=1)


class InventoryNNC(nn.Module):
    """An ordering NNC with its learned initial inventory: ``model(k, x)`` orders as ``policy`` does,
    ``model.initial(M)`` is the start state ``[I_0, 0, ..., 0]`` of ``M`` paths. Training both at once lets
    the start state settle where the policy's steady state is, instead of paying a transient each epoch."""

    def __init__(self, policy: nn.Module, initial: InitialInventory):
        super().__init__()
        self.policy = policy
        self.initial = initial

    def forward(self, k: int, x: torch.Tensor) -> torch.Tensor:
        return self.policy(k, x)
