"""Straight-through estimators: integer values forward, real-valued gradients backward.

The paper's Eq. (11) removes ``floor(max(0, z))`` individuals. The floor has zero
gradient almost everywhere, so the forward pass subtracts the fractional part as a constant
(``h - frac(h).detach()``) and the backward pass sees the gradient of ``h = max(0, z)``.
"""

from __future__ import annotations

import math

import torch
from torch import nn

__all__ = ["floor_positive_part", "round_ste", "FloorPositivePart", "RoundSTE", "BoundedInteger"]


def floor_positive_part(z: torch.Tensor) -> torch.Tensor:
    """Forward ``floor(max(0, z))``; backward ``d max(0, z) / dz`` (1 where ``z > 0``, else 0)."""
    h = torch.relu(z)
    return h - torch.frac(h).detach()


def round_ste(z: torch.Tensor) -> torch.Tensor:
    """Forward ``round(z)`` (half to even, as ``torch.round``); backward the identity."""
    return z + (torch.round(z) - z).detach()


class FloorPositivePart(nn.Module):
    """Module form of :func:`floor_positive_part`, usable as an NNC output map."""

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return floor_positive_part(z)


class RoundSTE(nn.Module):
    """Module form of :func:`neuralcontrol.round_ste`."""

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return round_ste(z)


class BoundedInteger(nn.Module):
    """Integers ``0..upper``: forward ``floor((upper + 1) sigmoid(z))`` (capped at ``upper``), backward
    the gradient of ``(upper + 1) sigmoid(z)``. A bounded order keeps a closed loop from running away
    while the controller is still untrained."""

    def __init__(self, upper: int):
        super().__init__()
        if isinstance(upper, bool) or not isinstance(upper, int) or upper < 0:
            raise ValueError(f"upper must be a non-negative integer, got {upper!r}")
        self.upper = upper

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        h = (self.upper + 1) * torch.sigmoid(z)
        return h - (h - torch.clamp(torch.floor(h), max=self.upper)).detach()

    def logit(self, q: float) -> float:
        """The ``z`` at which the real-valued output ``(upper + 1) sigmoid(z)`` equals ``q``."""
        p = q / (self.upper + 1)
        if not 0 < p < 1:
            raise ValueError(f"q must lie strictly between 0 and upper + 1 = {self.upper + 1}, got {q!r}")
        return math.log(p / (1 - p))

    def extra_repr(self) -> str:
        return f"upper={self.upper}"
