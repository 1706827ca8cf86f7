"""Pontryagin forward–backward sweeps for discrete-time problems (paper §2.1).

For the harvested Beverton–Holt map with ``g(x) = r x / (1 + a x)``, the paper's Hamiltonian
(sign convention ``+ lambda_k (x_{k+1} - g(x_k)(1 - u_k))``) gives, with ``lambda_{T-1} = 0``:

    u_k        = (gamma^k + lambda_k) g(x_k) / (2 c),   projected onto [0, 1]      the paper's Eq. (6)
    lambda_{k-1} = lambda_k g'(x_k) (1 - u_k) - gamma^k u_k g'(x_k)                the paper's Eq. (7)

The sweep alternates a forward pass for ``x``, a backward pass for ``lambda`` and a relaxed update
``u <- (1 - relaxation) u + relaxation u_new`` until ``max |u_new - u|`` is below ``tol``; the
relaxation is halved whenever that update grows, which stops the oscillation the plain sweep shows
when harvesting is cheap (small ``c``).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from .._checks import check_nonnegative, check_positive, check_positive_int
from ..dynamics.beverton_holt import BevertonHolt, harvest_benefit

__all__ = ["SweepResult", "beverton_holt_sweep"]


@dataclass(frozen=True)
class SweepResult:
    """Controls ``u`` (T,), states ``x`` (T+1,), adjoints ``lam`` (T,), objective ``J``."""

    u: torch.Tensor
    x: torch.Tensor
    lam: torch.Tensor
    J: float
    iterations: int
    converged: bool
    max_update: float


def beverton_holt_sweep(
    system: BevertonHolt,
    x0: float | torch.Tensor,
    T: int,
    *,
    gamma: float = 1.0,
    c: float = 10.0,
    relaxation: float = 0.5,
    tol: float = 1e-13,
    max_iter: int = 10_000,
) -> SweepResult:
    """Solve the Beverton–Holt harvesting problem (J1 with discount ``gamma`` and effort cost ``c``, as
    :func:`neuralcontrol.harvest_benefit`) by the forward–backward sweep (float64). ``x0``: the initial
    population, a number or a ``(1, 1)`` tensor as :func:`neuralcontrol.direct_optimum` takes it."""
    if torch.is_tensor(x0):
        if x0.shape != (1, 1):
            raise ValueError(f"x0 must be a number or a (1, 1) tensor, got shape {tuple(x0.shape)}")
        x0 = float(x0)
    x0 = check_positive(x0, "x0")
    T = check_positive_int(T, "T")
    gamma = check_nonnegative(gamma, "gamma")
    c = check_positive(c, "c")
    relaxation = check_positive(relaxation, "relaxation")
    if relaxation > 1:
        raise ValueError(f"relaxation must be in (0, 1], got {relaxation!r}")
    tol = check_positive(tol, "tol")
    max_iter = check_positive_int(max_iter, "max_iter")

    # The sweep is a scalar recursion: on Python floats each step costs tens of nanoseconds, where a torch
    # call on a 0-d tensor costs microseconds. The system's own recruitment map takes floats as it takes tensors.
    g, dg = system.recruitment, system.recruitment_derivative
    discount = [gamma**k for k in range(T)]

    def forward(u: list[float]) -> list[float]:
        x = [x0]
        for k in range(T):
            x.append(g(x[k]) * (1 - u[k]))
        return x

    def backward(x: list[float], u: list[float]) -> list[float]:
        lam = [0.0] * T  # lambda_{T-1} = 0: x_T carries no value
        for k in range(T - 1, 0, -1):
            slope = dg(x[k])
            lam[k - 1] = lam[k] * slope * (1 - u[k]) - discount[k] * u[k] * slope
        return lam

    u = [0.0] * T
    update, previous = float("inf"), float("inf")
    for iteration in range(1, max_iter + 1):
        x = forward(u)
        lam = backward(x, u)
        u_new = [min(max((d + l) * g(xk) / (2 * c), 0.0), 1.0) for d, l, xk in zip(discount, lam, x)]
        update = max(abs(a - b) for a, b in zip(u_new, u))
        if update < tol:
            break
        if update > previous:  # the plain sweep can oscillate when c is small: damp it further
            relaxation = max(relaxation / 2, 1e-3)
        previous = update
        u = [(1 - relaxation) * a + relaxation * b for a, b in zip(u, u_new)]
    x = forward(u)
    lam = backward(x, u)  # the returned x, lambda belong to the returned u
    u, x, lam = (torch.tensor(v, dtype=torch.float64) for v in (u, x, lam))
    J = harvest_benefit(system, gamma, c)(x.reshape(T + 1, 1, 1), u.reshape(T, 1, 1))
    return SweepResult(u=u, x=x, lam=lam, J=float(J), iterations=iteration,
                       converged=update < tol, max_update=update)
