"""Exact average-cost dynamic programming for dual sourcing (paper §2.3.2), the baseline the learned
dual-sourcing controllers are measured against.

Model (paper Eqs. inv_update, dual_sourcing_cost). In period ``k`` the manager sees the net inventory
``I_k`` and the pipelines ``(q^r_{k-l_r}, ..., q^r_{k-1})``, ``(q^e_{k-l_e}, ..., q^e_{k-1})``, orders
``q^r_k, q^e_k`` in ``0..max_order``, then the iid demand ``D_k ~ pmf`` on ``support`` occurs::

    I_{k+1} = I_k + q^r_{k-l_r} + q^e_{k-l_e} - D_k            (l_e = 0: q^e_{k-l_e} = q^e_k)
    c_k     = c_r q^r_k + c_e q^e_k + h max(0, I_{k+1}) + b max(0, -I_{k+1})

and the goal is the least long-run average cost ``g* = min lim (1/n) sum_{k<n} E c_k``.

Reduced state. The orders arriving in period ``k`` are committed, so the DP works on
``x_k = I_k + q^r_{k-l_r} + [l_e >= 1] q^e_{k-l_e}`` (stock after this period's receipts, not counting
an ``l_e = 0`` order) with the remaining pipelines ``r = (q^r_{k-l_r+1}, ..., q^r_{k-1})`` and
``e = (q^e_{k-l_e+1}, ..., q^e_{k-1})``. Then ``I_{k+1} = x_k + [l_e = 0] q^e_k - D_k`` and
``x_{k+1} = I_{k+1} + r_1 + e_1`` (``r_1 = q^r_k`` when ``l_r = 1``, ``e_1 = q^e_k`` when ``l_e = 1``).

Truncation (shared by the DP and :func:`evaluate_policy`, so both solve the same finite model):
``x`` lives in ``[inventory_min, inventory_max]``; a transition whose ``x_{k+1}`` falls outside is
clipped back to the bound (surplus discarded / backlog forgiven on receipt), while the period's cost is
charged on the unclipped ``I_{k+1}``. Both solvers report ``boundary_mass``, the stationary probability
that a period's transition is clipped: when it is 0 the truncation does not touch the average.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from numbers import Integral
from typing import Callable

import numpy as np
import torch
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .._checks import check_nonnegative, check_nonnegative_int, check_positive_int
from ..dynamics.inventory import DiscreteDemand, holding_and_shortage

__all__ = ["DualSourcingMDP", "DualSourcingPolicy", "DPResult", "PolicyEvaluation",
           "solve_average_cost", "evaluate_policy"]

#: ``policy(I (S,), regular_pipeline (S, l_r), expedited_pipeline (S, l_e)) -> (q_r (S,), q_e (S,))``
PolicyFn = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _check_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    return int(value)


@dataclass(frozen=True, eq=False)
class DualSourcingMDP:
    """A dual-sourcing instance and its truncation.

    ``max_order`` (default ``2 * max(support)``, the authors' action set) caps each order. The default
    range of ``x`` is ``[-(l_r+1) d_max - max_order, (l_r+1) d_max + 2 max_order]``: the backlog of
    ``l_r + 1`` periods of maximal demand plus one order, and an order-up-to level that covers
    ``l_r + 1`` periods of maximal demand plus two full orders in transit. Check ``boundary_mass``.
    """

    holding_cost: float
    shortage_cost: float
    regular_order_cost: float
    expedited_order_cost: float
    lead_time_regular: int
    lead_time_expedited: int
    support: np.ndarray
    pmf: np.ndarray
    max_order: int | None = None
    inventory_min: int | None = None
    inventory_max: int | None = None

    def __post_init__(self):
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        for name in ("holding_cost", "shortage_cost", "regular_order_cost", "expedited_order_cost"):
            put(name, check_nonnegative(getattr(self, name), name))
        l_r = check_nonnegative_int(self.lead_time_regular, "lead_time_regular")
        l_e = check_nonnegative_int(self.lead_time_expedited, "lead_time_expedited")
        if l_e >= l_r:
            raise ValueError(f"lead_time_expedited must be < lead_time_regular, got {l_e} >= {l_r}")
        if np.ndim(self.support) != 1 or np.ndim(self.pmf) != 1:
            raise ValueError("support and pmf must be 1-D sequences")
        demand = DiscreteDemand(tuple(np.asarray(self.support).tolist()), tuple(np.asarray(self.pmf).tolist()))
        support = np.asarray(demand.support, dtype=np.int64)
        pmf = np.asarray(demand.pmf, dtype=np.float64)
        d_max = int(support[pmf > 0].max())
        m = 2 * d_max if self.max_order is None else check_nonnegative_int(self.max_order, "max_order")
        lo, hi = self.inventory_min, self.inventory_max
        lo = -(l_r + 1) * d_max - m if lo is None else _check_int(lo, "inventory_min")
        hi = (l_r + 1) * d_max + 2 * m if hi is None else _check_int(hi, "inventory_max")
        if not lo <= 0 <= hi:
            raise ValueError(f"inventory_min/inventory_max must bracket 0 (the default start), "
                             f"got [{lo}, {hi}]")
        support.setflags(write=False)
        pmf.setflags(write=False)
        for name, value in (("lead_time_regular", l_r), ("lead_time_expedited", l_e), ("support", support),
                            ("pmf", pmf), ("max_order", m), ("inventory_min", lo), ("inventory_max", hi)):
            put(name, value)

    def expected_period_cost(self, y: np.ndarray) -> np.ndarray:
        """``G(y) = E[h max(0, y - D) + b max(0, D - y)]``, elementwise (y: stock available before demand)."""
        after = torch.as_tensor(np.asarray(y, dtype=np.float64)[..., None] - self.support)
        return holding_and_shortage(after, self.holding_cost, self.shortage_cost).numpy() @ self.pmf


def _digits(n_digits: int, radix: int) -> np.ndarray:
    """All ``radix**n_digits`` digit vectors in C order, shape ``(n_digits, radix**n_digits)``."""
    if n_digits == 0:
        return np.zeros((0, 1), dtype=np.int64)
    return np.indices((radix,) * n_digits, dtype=np.int64).reshape(n_digits, -1)


def _horner(columns, radix: int, like: np.ndarray) -> np.ndarray:
    """Mixed-radix index of the digit arrays ``columns`` (first most significant); 0 if there are none."""
    index = np.zeros_like(like, dtype=np.int64)
    for column in columns:
        index = index * radix + column
    return index


@dataclass(frozen=True, eq=False)
class _Layout:
    """Index arrays of the reduced state ``(x, p)``: ``x`` on the grid ``inventory_min..inventory_max``
    and ``p`` the C-order index of ``(r_1..r_{l_r-1}, e_1..e_{l_e-1})`` in radix ``max_order + 1``."""

    nx: int
    nz: int                   # z-grid inventory_min .. inventory_max + 2 max_order (x plus all additions)
    npipe: int
    nrest: int                # pipelines without their first entries r_1, e_1
    arrive: np.ndarray        # (npipe,) r_1 + e_1: what the pipelines deliver next period
    rest: np.ndarray          # (npipe,) index of (r_2.., e_2..)
    next_pipe: np.ndarray     # (nrest, Ar, Ae): next pipeline given the rest and the orders that enter it
    pipe_orders: tuple[int, int]  # (Ar, Ae): max_order + 1 where q^r / q^e enters the pipeline, else 1
    z_orders: tuple[int, int]     # (Ar, Ae): max_order + 1 where q^r / q^e enters z directly, else 1

    @classmethod
    def of(cls, mdp: DualSourcingMDP) -> "_Layout":
        nq, l_r, l_e = mdp.max_order + 1, mdp.lead_time_regular, mdp.lead_time_expedited
        pr, pe = l_r - 1, max(l_e - 1, 0)
        digits = _digits(pr + pe, nq)
        reg, exp = digits[:pr], digits[pr:]
        arrive = (reg[0] if pr else 0) + (exp[0] if pe else 0) + np.zeros(digits.shape[1], np.int64)
        rest = _horner(list(reg[1:]) + list(exp[1:]), nq, arrive)
        ar, ae = (nq if pr else 1), (nq if pe else 1)
        rdig = _digits(max(pr - 1, 0) + max(pe - 1, 0), nq)
        k, qr, qe = np.meshgrid(np.arange(rdig.shape[1]), np.arange(ar), np.arange(ae), indexing="ij")
        rr, re = rdig[: max(pr - 1, 0)], rdig[max(pr - 1, 0):]
        cols = [row[k] for row in rr] + ([qr] if pr else []) + [row[k] for row in re] + ([qe] if pe else [])
        return cls(nx=mdp.inventory_max - mdp.inventory_min + 1,
                   nz=mdp.inventory_max - mdp.inventory_min + 1 + 2 * mdp.max_order,
                   npipe=digits.shape[1], nrest=rdig.shape[1], arrive=arrive, rest=rest,
                   next_pipe=_horner(cols, nq, k), pipe_orders=(ar, ae),
                   z_orders=(nq if l_r == 1 else 1, nq if l_e <= 1 else 1))


@dataclass(frozen=True, eq=False)
class DualSourcingPolicy:
    """A stationary policy tabulated on the reduced state: ``regular``/``expedited`` have shape
    ``(nx, npipe)`` (see :class:`_Layout`). Call it on full states, see :meth:`__call__`. In the DP's
    greedy policy ties go to the smaller order (numpy's argmin)."""

    mdp: DualSourcingMDP
    regular: np.ndarray
    expedited: np.ndarray

    def __call__(self, inventory, regular_pipeline, expedited_pipeline) -> tuple[np.ndarray, np.ndarray]:
        """Orders ``(q_r, q_e)``, int64 ``(S,)``, at the full states ``I`` (S,), ``regular_pipeline``
        (S, l_r), ``expedited_pipeline`` (S, l_e), pipelines oldest first (column 0 arrives now).

        ``x`` outside the truncated range is clipped to it (the boundary rule extends outward);
        pipeline entries must lie in ``0..max_order``."""
        mdp = self.mdp
        inventory = np.asarray(inventory, dtype=np.int64)
        reg = np.asarray(regular_pipeline, dtype=np.int64)
        exp = np.asarray(expedited_pipeline, dtype=np.int64)
        S = inventory.shape[0] if inventory.ndim == 1 else -1
        if (inventory.ndim != 1 or reg.shape != (S, mdp.lead_time_regular)
                or exp.shape != (S, mdp.lead_time_expedited)):
            raise ValueError(f"expected shapes (S,), (S, {mdp.lead_time_regular}), (S, "
                             f"{mdp.lead_time_expedited}); got {inventory.shape}, {reg.shape}, {exp.shape}")
        if reg.size + exp.size and (min(reg.min(initial=0), exp.min(initial=0)) < 0
                                    or max(reg.max(initial=0), exp.max(initial=0)) > mdp.max_order):
            raise ValueError(f"pipeline entries must lie in 0..max_order={mdp.max_order}")
        x = inventory + reg[:, 0] + (exp[:, 0] if mdp.lead_time_expedited else 0)
        xi = np.clip(x, mdp.inventory_min, mdp.inventory_max) - mdp.inventory_min
        p = _horner(list(reg[:, 1:].T) + list(exp[:, 1:].T), mdp.max_order + 1, xi)
        return self.regular[xi, p].copy(), self.expedited[xi, p].copy()


@dataclass(frozen=True, eq=False)
class DPResult:
    """Relative value iteration result. ``lower_bound <= g* <= upper_bound`` (Odoni bounds) and
    ``average_cost`` is their midpoint; ``wall_time`` in seconds; ``n_states`` counts reduced states.
    ``policy`` is greedy for ``relative_values`` (shape ``(nx, npipe)``); ``policy_cost`` is its exact
    average cost from ``x = 0``, empty pipelines (it lies in ``[g*, upper_bound]``), and
    ``boundary_mass`` the stationary probability that its transitions are clipped, ``order_cap_mass`` that it
    orders ``max_order`` (either source): where that is positive the cap may bind and ``g*`` is the optimum
    of the capped problem only."""

    average_cost: float
    lower_bound: float
    upper_bound: float
    span: float
    iterations: int
    converged: bool
    wall_time: float
    n_states: int
    policy: DualSourcingPolicy
    policy_cost: float
    boundary_mass: float
    relative_values: np.ndarray
    order_cap_mass: float = 0.0
    aperiodicity: float = 1.0  # the tau the iteration ended with


@dataclass(frozen=True, eq=False)
class PolicyEvaluation:
    """Exact long-run average cost of a policy on the full states reachable from the initial state
    (index 0). ``distribution`` (S,) is the Cesàro-limit distribution over ``inventory`` (S,),
    ``regular_pipeline`` (S, l_r), ``expedited_pipeline`` (S, l_e)."""

    average_cost: float
    distribution: np.ndarray
    inventory: np.ndarray
    regular_pipeline: np.ndarray
    expedited_pipeline: np.ndarray
    n_states: int
    n_recurrent_classes: int
    boundary_mass: float
    wall_time: float


def _bellman(mdp: DualSourcingMDP, lay: _Layout):
    """Return ``T(V, greedy=False)`` for V of shape ``(nx, npipe)``:

        TV(x, p) = min over (q^r, q^e) of c_r q^r + c_e q^e + G(x + [l_e=0] q^e) + E V(x', p').

    It splits in two minimisations. With z = x + [l_e=0] q^e + r_1 + e_1 (next-period stock before
    demand and clipping) ``EV(z, p') = sum_d p_d V(clip(z - d), p')``; the orders that only enter the next
    pipeline p' are minimised first, ``H(z, rest) = min [c q + EV(z, p'(rest, q))]``, then those that
    enter z: ``TV(x, p) = min [c q + G(..) + H(x + arrive(p) + q, rest(p))]``. With ``greedy=True`` it
    also returns the minimisers ``(q_r, q_e)`` and the z-grid index ``z`` chosen, each ``(nx, npipe)``.
    """
    lo, hi = mdp.inventory_min, mdp.inventory_max
    cr, ce = mdp.regular_order_cost, mdp.expedited_order_cost
    z = np.arange(lay.nz) + lo
    cols = np.clip(z[:, None] - mdp.support, lo, hi) - lo
    conv = _transition_matrix(cols, mdp.pmf, lay.nx)                  # (nz, nx): EV = conv @ V
    (ar2, ae2), (ar3, ae3) = lay.pipe_orders, lay.z_orders
    cost2 = (cr * np.arange(ar2)[:, None] + ce * np.arange(ae2)[None, :]).ravel()
    take2 = lay.next_pipe.reshape(-1)
    qe3, qr3 = np.arange(ae3)[None, None, :, None], np.arange(ar3)[None, None, None, :]
    zidx = np.arange(lay.nx)[:, None, None, None] + lay.arrive[None, :, None, None] + qe3 + qr3
    flat3 = (zidx * lay.nrest + lay.rest[None, :, None, None]).reshape(lay.nx, lay.npipe, -1)
    y = np.arange(lo, hi + 1)[:, None] + (np.arange(ae3)[None, :] if mdp.lead_time_expedited == 0 else 0)
    base3 = (mdp.expected_period_cost(y)[:, None, :, None] + ce * qe3 + cr * qr3).reshape(lay.nx, 1, -1)

    def T(V: np.ndarray, greedy: bool = False):
        q2 = (conv @ V)[:, take2].reshape(lay.nz, lay.nrest, -1) + cost2   # (nz, nrest, Ar*Ae)
        H = q2.min(axis=2)
        q3 = base3 + H.ravel()[flat3]                                     # (nx, npipe, Ae*Ar)
        if not greedy:
            return q3.min(axis=2)
        k3 = q3.argmin(axis=2)
        zc = np.take_along_axis(zidx.reshape(lay.nx, lay.npipe, -1), k3[..., None], 2)[..., 0]
        k2 = q2.argmin(axis=2)[zc, lay.rest[None, :]]
        q_r = np.where(ar3 > 1, k3 % ar3, k2 // ae2)
        q_e = np.where(ae3 > 1, k3 // ar3, k2 % ae2)
        return np.take_along_axis(q3, k3[..., None], 2)[..., 0], q_r, q_e, zc

    return T


def _transition_matrix(cols: np.ndarray, pmf: np.ndarray, n_cols: int) -> sp.csr_matrix:
    """Sparse ``A[i, cols[i, d]] += pmf[d]``: row i's successor under demand ``support[d]``."""
    rows = np.repeat(np.arange(cols.shape[0]), cols.shape[1])
    A = sp.csr_matrix((np.broadcast_to(pmf, cols.shape).ravel(), (rows, cols.ravel())),
                      shape=(cols.shape[0], n_cols))
    A.eliminate_zeros()
    return A


def _limit_distribution(P: sp.csr_matrix, start: int) -> tuple[np.ndarray, int]:
    """Cesàro limit ``lim (1/n) sum_{k<n} e_start P^k`` of a finite chain, exactly: the stationary law of
    each closed class reachable from ``start``, weighted by its absorption probability. Returns the
    distribution (n,) and the number of closed classes reached."""
    n = P.shape[0]
    reach = np.sort(breadth_first_order(P, start, directed=True, return_predecessors=False))
    sub = P if reach.size == n else P[reach][:, reach].tocsr()  # evaluate_policy's states are all reachable
    n_comp, label = connected_components(sub, directed=True, connection="strong")
    row, col = np.repeat(np.arange(sub.shape[0]), np.diff(sub.indptr)), sub.indices  # the entries, as COO has them
    is_open = np.zeros(n_comp, dtype=bool)
    is_open[label[row[label[row] != label[col]]]] = True
    closed = np.flatnonzero(~is_open)
    s0 = int(np.searchsorted(reach, start))
    if closed.size == 1:
        weights = np.ones(1)
    else:  # absorption probabilities from the (necessarily transient) start: (I - Q) A = B
        trans = np.flatnonzero(is_open[label])
        B = np.column_stack([np.asarray(sub[trans][:, label == c].sum(axis=1)).ravel() for c in closed])
        A = spla.spsolve((sp.identity(trans.size) - sub[trans][:, trans]).tocsc(), B)
        weights = np.atleast_2d(A.reshape(trans.size, -1))[int(np.searchsorted(trans, s0))]
    pi = np.zeros(n)
    for c, w in zip(closed, weights):
        members = np.flatnonzero(label == c)
        m = members.size
        if m == 1:
            local = np.ones(1)
        else:  # pi (P_C - I) = 0 with the last equation replaced by sum(pi) = 1, built from P's entries at once
            index = np.cumsum(label == c) - 1  # a member's place in the class
            inside = (label[row] == c) & (label[col] == c)
            i, j, value = index[col[inside]], index[row[inside]], sub.data[inside]  # transposed
            keep = i < m - 1
            diagonal = np.arange(m - 1)
            A = sp.csc_matrix((np.r_[value[keep], -np.ones(m - 1), np.ones(m)],
                               (np.r_[i[keep], diagonal, np.full(m, m - 1)], np.r_[j[keep], diagonal, np.arange(m)])),
                              shape=(m, m))
            local = spla.spsolve(A, np.r_[np.zeros(m - 1), 1.0])
        pi[reach[members]] += w * local
    return pi, int(closed.size)


def _check_residual(pi: np.ndarray, P: sp.csr_matrix, tol: float) -> None:
    residual = float(np.abs(P.T @ pi - pi).sum() + abs(pi.sum() - 1.0))
    if residual > tol:
        raise RuntimeError(f"stationary equations solved only to residual {residual:.3e} > tol={tol:.1e}")


#: A stationary probability above this (the stationary solve's residual scale) means a truncation is reached.
_BINDING_MASS = 1e-9


#: Undamped relative value iteration falls back to ``aperiodicity = 0.5`` when its span has not halved in this
#: many iterations: it converges geometrically when it converges at all, and cycles on a periodic chain.
_STALL_ITERATIONS = 100


def solve_average_cost(mdp: DualSourcingMDP, *, tol: float = 1e-9, max_iter: int = 100_000,
                       aperiodicity: float | None = None, max_states: int = 1_000_000) -> DPResult:
    """Relative value iteration for ``g*`` on the reduced state ``(x, r, e)`` (module docstring).

    Iterates ``V <- V + tau (TV - V)``, renormalised to ``V(x=0, empty) = 0``. ``tau = aperiodicity``; by
    default ``tau = 1`` (plain relative value iteration, about 40 iterations on the paper's instance), switching
    to ``tau = 0.5`` if the span stalls: the aperiodicity transform ``P_tau = tau P + (1 - tau) I`` keeps the
    iteration convergent for periodic chains without changing ``g*``. Stops when ``span(TV - V) < tol``; then
    ``min(TV - V) <= g* <= max(TV - V)`` (Odoni bounds for the undamped T, whatever ``tau``). ``average_cost`` is
    their midpoint. The reduced state count ``(nx) (max_order+1)^(l_r-1+max(l_e-1,0))`` must not exceed
    ``max_states``.
    """
    tol = check_nonnegative(tol, "tol")
    max_iter = check_positive_int(max_iter, "max_iter")
    adaptive = aperiodicity is None
    tau = 1.0 if adaptive else check_nonnegative(aperiodicity, "aperiodicity")
    if not 0 < tau <= 1:
        raise ValueError(f"aperiodicity must lie in (0, 1], got {aperiodicity!r}")
    max_states = check_positive_int(max_states, "max_states")
    nq, l_r, l_e = mdp.max_order + 1, mdp.lead_time_regular, mdp.lead_time_expedited
    n_states = (mdp.inventory_max - mdp.inventory_min + 1) * nq ** (l_r - 1 + max(l_e - 1, 0))
    if n_states > max_states:
        raise ValueError(f"the reduced state space has {n_states} states (x grid times (max_order+1)^"
                         f"{l_r - 1 + max(l_e - 1, 0)} pipelines), more than max_states={max_states}")
    t0 = time.perf_counter()
    lay = _Layout.of(mdp)
    T = _bellman(mdp, lay)
    ref = -mdp.inventory_min * lay.npipe      # x = 0, empty pipelines
    V = np.zeros((lay.nx, lay.npipe))
    checkpoint = float("inf")  # the span _STALL_ITERATIONS iterations ago
    for iteration in range(1, max_iter + 1):
        diff = T(V) - V
        lower, upper = float(diff.min()), float(diff.max())
        if upper - lower < tol:
            break
        if adaptive and iteration % _STALL_ITERATIONS == 0:
            if tau == 1.0 and upper - lower > checkpoint / 2:
                tau = 0.5
            checkpoint = upper - lower
        V = V + tau * diff
        V -= V.flat[ref]
    _, q_r, q_e, zc = T(V, greedy=True)

    # The greedy policy's reduced chain: x' = clip(z - d), p' = next pipeline; its exact cost and clipping.
    zval = (zc + mdp.inventory_min)[..., None] - mdp.support                        # (nx, npipe, nd)
    clipped = (zval < mdp.inventory_min) | (zval > mdp.inventory_max)
    xn = np.clip(zval, mdp.inventory_min, mdp.inventory_max) - mdp.inventory_min
    pn = lay.next_pipe[lay.rest[None, :], np.minimum(q_r, lay.pipe_orders[0] - 1),
                       np.minimum(q_e, lay.pipe_orders[1] - 1)]
    cols = xn * lay.npipe + pn[..., None]
    P = _transition_matrix(cols.reshape(n_states, -1), mdp.pmf, n_states)
    pi, _ = _limit_distribution(P, ref)
    _check_residual(pi, P, 1e-9)
    x = np.arange(mdp.inventory_min, mdp.inventory_max + 1)[:, None]
    cost = (mdp.regular_order_cost * q_r + mdp.expedited_order_cost * q_e
            + mdp.expected_period_cost(x + (q_e if l_e == 0 else 0)))
    at_cap = float(pi @ ((q_r == mdp.max_order) | (q_e == mdp.max_order)).ravel())
    boundary_mass = float(pi @ (clipped @ mdp.pmf).ravel())
    for mass, what, fix in ((at_cap, f"orders max_order={mdp.max_order}", "raise max_order"),
                            (boundary_mass, "clips the inventory at its grid's ends", "widen inventory_min/max")):
        if mass > _BINDING_MASS:
            warnings.warn(f"solve_average_cost: the optimal policy {what} with stationary probability {mass:.3g}; "
                          f"the truncation may bind, so g* is that of the truncated problem ({fix})", stacklevel=2)
    return DPResult(average_cost=(lower + upper) / 2, lower_bound=lower, upper_bound=upper,
                    span=upper - lower, iterations=iteration, converged=upper - lower < tol,
                    wall_time=time.perf_counter() - t0, n_states=n_states,
                    policy=DualSourcingPolicy(mdp, q_r, q_e), policy_cost=float(pi @ cost.ravel()),
                    boundary_mass=boundary_mass, relative_values=V, order_cap_mass=at_cap, aperiodicity=tau)


def _orders(policy: PolicyFn, I, R, E, max_order: int) -> tuple[np.ndarray, np.ndarray]:
    """Call ``policy`` and check its orders: integer-valued (any dtype), in ``0..max_order``; a scalar
    is broadcast. Anything else raises ValueError (round and clip in the policy, not here)."""
    try:
        out = tuple(policy(I.copy(), R.copy(), E.copy()))
    except TypeError:
        out = ()
    if len(out) != 2:
        raise ValueError("policy must return a pair (q_r, q_e)")
    checked = []
    for name, q in zip(("q_r", "q_e"), out):
        q = np.asarray(q)
        try:
            q = np.broadcast_to(q, I.shape)
        except ValueError:
            raise ValueError(f"policy returned {name} of shape {q.shape}, expected {I.shape}") from None
        if q.dtype.kind not in "iu" and (not np.issubdtype(q.dtype, np.number) or not np.all(np.isfinite(q))
                                         or np.any(q != np.round(q))):  # integer arrays are whole already
            raise ValueError(f"policy returned non-integer {name}; round it inside the policy")
        if q.size and (q.min() < 0 or q.max() > max_order):
            raise ValueError(f"policy returned {name} outside 0..max_order={max_order}")
        checked.append(q.astype(np.int64))
    return checked[0], checked[1]


def evaluate_policy(mdp: DualSourcingMDP, policy: PolicyFn, *, initial_inventory: int = 0,
                    initial_regular=None, initial_expedited=None, tol: float = 1e-9,
                    max_states: int = 2_000_000) -> PolicyEvaluation:
    """Exact long-run average cost of a stationary deterministic ``policy`` (signature ``policy(I, regular, expedited) -> (q_r, q_e)``)
    from the full state ``(initial_inventory, initial_regular (l_r,), initial_expedited (l_e,))``
    (default: 0 and empty pipelines), in the truncated model of the module docstring.

    The chain on full states reachable from the start is built breadth first (the policy is called once
    per state, vectorised). ``average_cost = sum_s pi(s) E[c_k | s]`` with ``pi`` the Cesàro limit
    ``lim (1/n) sum_{k<n} P(state_k = s)``, computed exactly (sparse solves): the stationary law of each
    reachable closed class weighted by its absorption probability, so a multichain policy is valued
    from this start. ``tol`` bounds the residual of the stationary equations (else RuntimeError).
    """
    t0 = time.perf_counter()
    tol = check_nonnegative(tol, "tol")
    max_states = check_positive_int(max_states, "max_states")
    if not callable(policy):
        raise ValueError("policy must be callable")
    l_r, l_e, m, lo, hi = (mdp.lead_time_regular, mdp.lead_time_expedited, mdp.max_order,
                           mdp.inventory_min, mdp.inventory_max)
    nq, support, pmf = m + 1, mdp.support, mdp.pmf
    I0 = _check_int(initial_inventory, "initial_inventory")
    start = []
    for name, given, length in (("initial_regular", initial_regular, l_r),
                                ("initial_expedited", initial_expedited, l_e)):
        arr = np.zeros(length, np.int64) if given is None else np.asarray(given)
        if arr.shape != (length,) or np.any(arr != np.round(arr)) or np.any(arr < 0) or np.any(arr > m):
            raise ValueError(f"{name} must hold {length} integers in 0..max_order={m}, got {given!r}")
        start.append(arr.astype(np.int64))
    x0 = I0 + start[0][0] + (start[1][0] if l_e else 0)
    if not lo <= x0 <= hi:
        raise ValueError(f"initial state has x = {x0} outside [inventory_min, inventory_max] = [{lo}, {hi}]")
    i_lo = lo - 2 * m                       # I = clip(x) - arrivals >= inventory_min - 2 max_order
    radix = nq ** (l_r + l_e)
    if (hi - i_lo + 1) * radix >= 2 ** 62:
        raise ValueError(f"the full state space ({hi - i_lo + 1} x {nq}^{l_r + l_e}) is too large to index")

    def pipe(R, E):                         # C-order index of the pipelines (R, E), radix max_order + 1
        return _horner(list(R.T) + list(E.T), nq, R[:, 0])

    def key(I, R, E):
        return (I - i_lo) * radix + pipe(R, E)

    I, R, E = np.array([I0]), start[0][None, :], start[1][None, :]
    keys = key(I, R, E)                     # of this layer's states
    known = keys                            # sorted keys of every state found so far
    layers = []                             # per BFS layer: states, keys, orders, arrivals, next keys
    while I.size:
        q_r, q_e = _orders(policy, I, R, E, m)
        R2 = np.column_stack([R[:, 1:], q_r])
        E2 = np.column_stack([E[:, 1:], q_e]) if l_e else E
        arrive = R2[:, 0] + (E2[:, 0] if l_e else 0)
        x_next = (I + R[:, 0] + (E[:, 0] if l_e else q_e) + arrive)[:, None] - support    # (F, nd), unclipped
        nkeys = (np.clip(x_next, lo, hi) - arrive[:, None] - i_lo) * radix + pipe(R2, E2)[:, None]
        layers.append((I, R, E, keys, q_r, q_e, arrive, nkeys))
        candidates = np.unique(nkeys)
        at = np.searchsorted(known, candidates)
        new = known[np.minimum(at, known.size - 1)] != candidates
        keys = candidates[new]
        known = np.insert(known, at[new], keys)  # stays sorted
        if known.size > max_states:
            raise ValueError(f"more than max_states={max_states} states are reachable under this policy")
        I = keys // radix + i_lo
        digits = np.array(np.unravel_index(keys % radix, (nq,) * (l_r + l_e)), np.int64).reshape(l_r + l_e, -1)
        R, E = digits[:l_r].T, digits[l_r:].T
    # the period's cost and clipping, for every state at once
    I, R, E, keys, q_r, q_e, arrive, nkeys = (np.concatenate(a) for a in zip(*layers))
    I_next = (I + R[:, 0] + (E[:, 0] if l_e else q_e))[:, None] - support            # (S, nd), unclipped
    x_next = I_next + arrive[:, None]
    clip = ((x_next < lo) | (x_next > hi)) @ pmf
    loss = mdp.holding_cost * np.maximum(I_next, 0) + mdp.shortage_cost * np.maximum(-I_next, 0)
    cost = mdp.regular_order_cost * q_r + mdp.expedited_order_cost * q_e + loss @ pmf
    order = np.argsort(keys)
    cols = order[np.searchsorted(keys, nkeys, sorter=order)]
    n = I.size
    P = _transition_matrix(cols, pmf, n)
    pi, n_classes = _limit_distribution(P, 0)
    _check_residual(pi, P, tol)
    return PolicyEvaluation(average_cost=float(pi @ cost), distribution=pi, inventory=I, regular_pipeline=R,
                            expedited_pipeline=E, n_states=n, n_recurrent_classes=n_classes,
                            boundary_mass=float(pi @ clip), wall_time=time.perf_counter() - t0)
