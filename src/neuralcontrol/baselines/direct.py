"""Direct transcription: maximise or minimise J over an open-loop control sequence in a box.

An independent check on Pontryagin sweeps and learned controllers: scipy's L-BFGS-B on the
``T * m`` control values, with exact gradients of the rollout from torch autograd (float64).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import torch

from .._checks import check_bounds, check_positive_int, check_state
from ..costs import FiniteHorizonCost
from ..dynamics.base import DiscreteTimeSystem, rollout

__all__ = ["DirectResult", "direct_optimum", "best_constant_control"]


@dataclass(frozen=True)
class DirectResult:
    """Optimal controls ``u`` (T, m), states ``x`` (T+1, n), objective ``J`` and scipy's report."""

    u: torch.Tensor
    x: torch.Tensor
    J: float
    success: bool
    message: str
    iterations: int


def _single_state(x0, system: DiscreteTimeSystem) -> torch.Tensor:
    x0 = check_state(torch.as_tensor(x0, dtype=torch.float64), system.n_states, "x0")
    if x0.shape[0] != 1:
        raise ValueError(f"x0 must hold one state, shape (1, {system.n_states}), got {tuple(x0.shape)}")
    return x0


def direct_optimum(
    system: DiscreteTimeSystem,
    cost: FiniteHorizonCost,
    x0: torch.Tensor,
    T: int,
    *,
    lower: float = 0.0,
    upper: float = 1.0,
    maximize: bool = False,
    u_init: float | None = None,
    tol: float = 1e-14,
    max_iter: int = 10_000,
) -> DirectResult:
    """Optimise ``cost`` over ``u in [lower, upper]^(T x m)`` from the single state ``x0`` (1, n)."""
    T = check_positive_int(T, "T")
    lower, upper = check_bounds(lower, upper, "lower/upper")
    x0 = _single_state(x0, system)
    max_iter = check_positive_int(max_iter, "max_iter")
    if u_init is None and not (np.isfinite(lower) and np.isfinite(upper)):
        raise ValueError(f"u_init: give a starting control when a bound is infinite (lower={lower}, upper={upper}); "
                         "the default start is the box's midpoint")
    if u_init is not None and not (np.isfinite(u_init) and lower <= u_init <= upper):
        raise ValueError(f"u_init must be a finite number in [{lower}, {upper}], got {u_init!r}")
    m = system.n_controls
    sign = -1.0 if maximize else 1.0

    def objective(flat: np.ndarray) -> tuple[float, np.ndarray]:
        u = torch.tensor(flat, dtype=torch.float64).reshape(T, 1, m).requires_grad_(True)
        x, _ = rollout(system, x0, T, u=u)
        J = sign * cost(x, u).sum()
        (grad,) = torch.autograd.grad(J, u)
        return float(J.detach()), grad.reshape(-1).numpy()

    start = np.full(T * m, (lower + upper) / 2 if u_init is None else u_init, dtype=np.float64)
    result = scipy.optimize.minimize(
        objective, start, jac=True, method="L-BFGS-B", bounds=[(lower, upper)] * (T * m),
        options={"ftol": tol, "gtol": tol, "maxiter": max_iter},
    )
    u = torch.tensor(result.x, dtype=torch.float64).reshape(T, 1, m)
    with torch.no_grad():
        x, _ = rollout(system, x0, T, u=u)
        J = float(cost(x, u).sum())
    return DirectResult(u=u[:, 0], x=x[:, 0], J=J, success=bool(result.success),
                        message=str(result.message), iterations=int(result.nit))


def best_constant_control(
    system: DiscreteTimeSystem,
    cost: FiniteHorizonCost,
    x0: torch.Tensor,
    T: int,
    *,
    lower: float = 0.0,
    upper: float = 1.0,
    maximize: bool = False,
    xatol: float = 1e-12,
) -> tuple[float, float]:
    """The best control held constant over all ``T`` steps, ``u_k = u`` in ``[lower, upper]`` (one control,
    ``m = 1``), from ``x0`` ``(1, 1)``: ``(u, J)`` by bounded Brent search. What a controller that has collapsed
    to a constant can reach at best, a floor under the full optimum of :func:`direct_optimum`."""
    T = check_positive_int(T, "T")
    lower, upper = check_bounds(lower, upper, "lower/upper")
    if not (np.isfinite(lower) and np.isfinite(upper)):
        raise ValueError(f"lower and upper must be finite, got {lower} and {upper}")
    if system.n_controls != 1:
        raise ValueError(f"system must have one control, it has {system.n_controls}")
    x0 = _single_state(x0, system)
    sign = -1.0 if maximize else 1.0

    def objective(u: float) -> float:
        x, us = rollout(system, x0, T, u=torch.full((T, 1, 1), u, dtype=torch.float64))
        return sign * float(cost(x, us))

    result = scipy.optimize.minimize_scalar(objective, bounds=(lower, upper), method="bounded",
                                            options={"xatol": xatol})
    return float(result.x), sign * float(result.fun)
