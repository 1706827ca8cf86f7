"""The plain numpy/scipy solutions a reader would write for four of the book's baselines: the anchors that
``run.py`` times the library against. numpy and scipy only, no neuralcontrol; each is short on purpose.

* ``cdi_grid_search``: capped dual index policies scored by Monte Carlo on common demand paths;
* ``beverton_holt_sweep``: the Pontryagin forward-backward sweep of paper §2.1 (Eqs. (6) and (7));
* ``cubic_velocity_solve``: the §4 system x1' = x2^3, x2' = u(t) under a given control, by scipy's RK45;
* ``cdi_exact_cost``: the exact long-run cost of one CDI policy, from its Markov chain's stationary law.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.integrate import solve_ivp


def cdi_grid_search(grid, demand, h=5.0, b=495.0, c_r=0.0, c_e=20.0, warmup=100):
    """Mean cost per period and its standard error of each CDI point ``grid`` (G, 3) = (S_e, S_r, cap) on the
    demand paths ``demand`` (T, M), for l_r = 2, l_e = 0, each path starting at I = S_e, empty pipeline."""
    s_e, s_r, cap = (grid[:, i : i + 1].astype(float) for i in range(3))
    T, M = demand.shape
    I = np.repeat(s_e, M, axis=1)
    older, newer = np.zeros_like(I), np.zeros_like(I)  # the regular orders due in one and in two periods
    total = np.zeros_like(I)
    for k in range(T):
        ip_e = I + older
        q_e = np.maximum(0, s_e - ip_e)
        q_r = np.minimum(np.maximum(0, s_r - ip_e - newer), cap)
        I = ip_e + q_e - demand[k]
        older, newer = newer, q_r
        if k >= warmup:
            total += c_r * q_r + c_e * q_e + h * np.maximum(I, 0) + b * np.maximum(-I, 0)
    per_path = total / (T - warmup)
    return per_path.mean(axis=1), per_path.std(axis=1, ddof=1) / np.sqrt(M)


def beverton_holt_sweep(x0, T=10, r=1.5, a=0.1, gamma=1.0, c=10.0, relaxation=0.5, tol=1e-13, max_iter=10_000):
    """Forward-backward sweep with relaxation for the harvested Beverton-Holt map; returns (u, x, J)."""
    g = lambda x: r * x / (1 + a * x)  # noqa: E731
    dg = lambda x: r / (1 + a * x) ** 2  # noqa: E731
    discount = gamma ** np.arange(T)
    u = np.zeros(T)
    previous = np.inf
    for _ in range(max_iter):
        x = np.empty(T + 1)
        x[0] = x0
        for k in range(T):
            x[k + 1] = g(x[k]) * (1 - u[k])
        lam = np.zeros(T)
        for k in range(T - 1, 0, -1):
            lam[k - 1] = lam[k] * dg(x[k]) * (1 - u[k]) - discount[k] * u[k] * dg(x[k])
        u_new = np.clip((discount + lam) * g(x[:T]) / (2 * c), 0, 1)
        update = np.abs(u_new - u).max()
        if update < tol:
            break
        if update > previous:
            relaxation = max(relaxation / 2, 1e-3)
        previous = update
        u = (1 - relaxation) * u + relaxation * u_new
    x = np.empty(T + 1)
    x[0] = x0
    for k in range(T):
        x[k + 1] = g(x[k]) * (1 - u[k])
    return u, x, float(np.sum(discount * u * g(x[:T]) - c * u**2))


def cubic_velocity_solve(control, t, x0=(0.0, 1.0), rtol=1e-12, atol=1e-12):
    """States of x1' = x2^3, x2' = control(t) on the grid ``t`` (scipy's RK45); returns (len(t), 2)."""
    solution = solve_ivp(lambda s, x: [x[1] ** 3, control(s)], (t[0], t[-1]), list(x0), t_eval=t, rtol=rtol,
                         atol=atol)
    return solution.y.T


def cdi_exact_cost(s_e, s_r, cap, h=5.0, b=495.0, c_r=0.0, c_e=20.0, d_max=4):
    """Exact long-run cost per period of CDI (S_e, S_r, cap) for l_r = 2, l_e = 0 and demand U{0, d_max}: the
    chain on (I, q_{k-2}, q_{k-1}) reachable from (S_e, 0, 0), its stationary law pi, and sum pi E[c]."""
    demands, p = np.arange(d_max + 1), 1.0 / (d_max + 1)
    start = (s_e, 0, 0)
    index, states, frontier, rows, cols, costs = {start: 0}, [start], [start], [], [], []
    while frontier:
        following = []
        for I, older, newer in frontier:
            ip_e = I + older
            q_e = max(0, s_e - ip_e)
            q_r = min(max(0, s_r - ip_e - newer), cap)
            stock = ip_e + q_e - demands
            costs.append(c_r * q_r + c_e * q_e + p * np.sum(h * np.maximum(stock, 0) + b * np.maximum(-stock, 0)))
            for level in stock.tolist():
                state = (level, newer, q_r)
                if state not in index:
                    index[state] = len(states)
                    states.append(state)
                    following.append(state)
                rows.append(index[(I, older, newer)])
                cols.append(index[state])
        frontier = following
    n = len(states)
    P = sp.csr_matrix((np.full(len(rows), p), (rows, cols)), shape=(n, n))
    A = (P.T - sp.identity(n)).tolil()
    A[-1, :] = 1.0  # replace one balance equation by sum(pi) = 1
    pi = spla.spsolve(A.tocsc(), np.r_[np.zeros(n - 1), 1.0])
    return float(pi @ np.array(costs))
