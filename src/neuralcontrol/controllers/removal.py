"""The two-node NNC of the paper's Eq. (11): integer removals of prey and predators."""

from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from .._checks import check_positive
from .ste import floor_positive_part

__all__ = ["removal_control", "RemovalNNC"]


def removal_control(x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """``u = -(floor(max(0, b w_1)), floor(max(0, c w_2)))`` for states ``x = (b, c)``.

    ``x``: ``(batch, 2)`` prey and predator counts; ``w``: ``(2,)`` or ``(batch, 2)`` (one parameter
    pair per batch member, as in a grid search). The floor goes through the straight-through
    estimator: forward an integer, backward the slope of ``max(0, .)``.
    """
    if not torch.is_tensor(x) or x.dim() != 2 or x.shape[1] != 2:
        shape = tuple(x.shape) if torch.is_tensor(x) else type(x).__name__
        raise ValueError(f"x must have shape (batch, 2), got {shape}")
    if not torch.is_tensor(w) or w.shape not in ((2,), (x.shape[0], 2)):
        shape = tuple(w.shape) if torch.is_tensor(w) else type(w).__name__
        raise ValueError(f"w must have shape (2,) or ({x.shape[0]}, 2), got {shape}")
    return -floor_positive_part(x * w.to(x.device))


class RemovalNNC(nn.Module):
    """The paper's Eq. (11) with its two parameters ``w = (w_1, w_2)``.

    ``w`` is stored as ``theta * scale`` so that an optimiser's step is of the size of ``w`` itself
    (the paper's ``w`` is of order 1e-2); ``model(x)`` returns the (negative) integer control.
    """

    def __init__(self, w: Sequence[float] = (0.005, 0.005), scale: float = 0.01):
        super().__init__()
        self.scale = check_positive(scale, "scale")
        w = torch.as_tensor(w, dtype=torch.float64)
        if w.shape != (2,) or not torch.isfinite(w).all():
            raise ValueError(f"w must hold two finite numbers, got {w.tolist()}")
        self.theta = nn.Parameter(w / self.scale)

    @property
    def w(self) -> torch.Tensor:
        return self.theta * self.scale

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return removal_control(x.to(self.theta.dtype), self.w)

    def extra_repr(self) -> str:
        w = self.w.detach().tolist()
        return f"w=({w[0]:.5f}, {w[1]:.5f})"
