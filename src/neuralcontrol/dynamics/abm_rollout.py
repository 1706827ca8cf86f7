"""A controlled rollout of the agent-based model that carries a gradient, though the model has none of its own.

The ABM's step is a stochastic program over integers, so ``d x_{k+1} / d x_k`` does not exist. The
paper does not say which gradient it used. Here the forward pass is the ABM exactly, and the backward
pass sees a linear surrogate of the counts ``x = (b, c)`` fitted to the free run's fluctuations:

    x_{k+1} = ABM(x_k + u_k)                         (the value: the model itself)
    d x_{k+1} = A (d x_k + d u_k)                    (the gradient: the fitted response)

written as ``x_{k+1} = v_{k+1} + A [(x_k - sg(x_k)) + (u_k - sg(u_k))]`` with ``sg`` a stop-gradient,
so autograd propagates a removal through the interaction of the two species (prey respond mostly to
predator removal and the other way round). ``A = I`` is the naive path, each species responding
only to its own removal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import torch

from .._checks import check_nonnegative_int, check_positive_int
from .predator_prey import ABMState, PredatorPreyABM

__all__ = ["fit_linear_response", "ControlledRun", "controlled_rollout"]


def fit_linear_response(counts: torch.Tensor, start: int = 0) -> torch.Tensor:
    """Least-squares ``A`` (2 x 2, float64) of ``x_{k+1} - m = A (x_k - m) + noise`` over the prey and
    predator counts ``counts[start:]`` of shape ``(T+1, replicas, >= 2)``, ``m`` each replica's mean."""
    if not torch.is_tensor(counts) or counts.dim() != 3 or counts.shape[2] < 2:
        raise ValueError("counts must have shape (T+1, replicas, >= 2)")
    start = check_nonnegative_int(start, "start")
    if counts.shape[0] - start < 3:
        raise ValueError(f"start={start} leaves fewer than 3 steps of counts")
    x = counts[start:, :, :2].double()
    d = x - x.mean(0, keepdim=True)
    past, future = d[:-1].reshape(-1, 2), d[1:].reshape(-1, 2)
    # The normal equations of a 2 x 2 problem, by sums and the closed-form inverse: LAPACK's least squares
    # (MKL) changed its last bits from one run to the next on the same machine.
    S = (past[:, :, None] * past[:, None, :]).sum(0)  # past^T past
    C = (past[:, :, None] * future[:, None, :]).sum(0)  # past^T future
    inverse = torch.stack([torch.stack([S[1, 1], -S[0, 1]]), torch.stack([-S[1, 0], S[0, 0]])])
    inverse = inverse / (S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0])
    return (inverse @ C).T.contiguous()


@dataclass
class ControlledRun:
    """``x``: ``(steps+1, replicas, 2)`` float64 prey and predator counts, carrying the surrogate
    gradient when the rollout had ``A``; ``counts``: ``(steps+1, replicas, 3)`` int64 with the rich
    cells; ``removed``: ``(steps, replicas, 2)`` int64 removals."""

    x: torch.Tensor
    counts: torch.Tensor
    removed: torch.Tensor


def controlled_rollout(
    abm: PredatorPreyABM,
    state: ABMState,
    control: Callable[[torch.Tensor], torch.Tensor],
    steps: int,
    A: Optional[torch.Tensor] = None,
    progress: bool = False,
) -> ControlledRun:
    """Run ``steps`` controlled steps from ``state`` (in place): at step ``k`` the controller sees
    ``x_k = (b_k, c_k)`` and returns ``u_k <= 0`` of shape ``(replicas, 2)``; ``-u_k`` prey and
    predators are removed at random, then the ABM steps. With ``A`` the returned ``x`` carries the
    surrogate gradient of the module docstring; without it, none."""
    steps = check_positive_int(steps, "steps")
    if A is not None:
        if not torch.is_tensor(A) or A.shape != (2, 2) or not torch.isfinite(A).all():
            raise ValueError("A must be a finite (2, 2) tensor")
    first = state.counts()
    if A is not None:
        A = A.to(device=first.device, dtype=torch.float64)
    x = first[:, :2].double()
    xs, counts, removed = [x], [first], []
    iterator = range(steps)
    if progress:
        from tqdm import tqdm
        iterator = tqdm(iterator, desc="controlled ABM", leave=False)
    for _ in iterator:
        u = control(x)
        if u.shape != x.shape:
            raise ValueError(f"control must return shape {tuple(x.shape)}, got {tuple(u.shape)}")
        r = (-u.detach()).round().clamp_(min=0).long()
        abm.step(state, r[:, 0], r[:, 1])
        c = state.counts()
        v = c[:, :2].double()
        x = v if A is None else v + ((x - x.detach()) + (u - u.detach())) @ A.T
        xs.append(x)
        counts.append(c)
        removed.append(r)
    return ControlledRun(x=torch.stack(xs), counts=torch.stack(counts), removed=torch.stack(removed))
