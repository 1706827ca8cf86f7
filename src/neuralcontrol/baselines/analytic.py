"""Closed-form optima, against which learned controllers are tested."""

from __future__ import annotations

import torch

__all__ = ["cubic_velocity_optimum", "J10_OPTIMUM", "CUBIC_VELOCITY_PROBLEM"]

#: The horizon, initial state, target state and weight of ``J10 = 4 int u^2 dt`` of the test problem (paper §4–5).
CUBIC_VELOCITY_PROBLEM = {"T": 2.0, "x0": (0.0, 1.0), "target": (0.3875, 0.25), "weight": 4.0}

#: ``J10*``, exactly.
J10_OPTIMUM = 1.55


def cubic_velocity_optimum(t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The analytic optimum, the paper's Eqs. (44)–(46): ``u* = -8 / (2 + t)^3``, ``x2* = 4 / (2 + t)^2``,
    ``x1* = 2/5 - 64 / (5 (2 + t)^5)``. Returns ``(u* (len(t),), x* (len(t), 2))``; its cost is
    ``J10* = 4 int_0^2 64 / (2 + t)^6 dt = (256 / 5)(1/32 - 1/1024) = 1.55`` exactly."""
    s = 2 + t
    return -8 / s ** 3, torch.stack([0.4 - 64 / (5 * s ** 5), 4 / s ** 2], dim=-1)
