"""Exact and search baselines for the sourcing problems of paper §2.3.

* single sourcing: the optimal base-stock level from the critical fractile and its exact expected
  cost per period, both from the demand pmf (no simulation);
* dual sourcing: the capped dual index policy's parameters by a grid search on common random numbers,
  every grid point scored on the same demand trajectories in one vectorised rollout; and the bridge
  from a system and a torch controller to the exact MDP of :mod:`.dual_sourcing_dp`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import torch

from .._checks import check_device, check_nonnegative_int, check_positive_int
from ..controllers.inventory_policies import CappedDualIndexPolicy
from ..dynamics.base import rollout
from ..dynamics.inventory import (DiscreteDemand, DualSourcing, SingleSourcing, average_cost_per_period,
                                  holding_and_shortage)
from .dual_sourcing_dp import DualSourcingMDP, PolicyFn, _limit_distribution, _transition_matrix, evaluate_policy

__all__ = ["BaseStockSolution", "base_stock_cost", "optimal_base_stock", "single_sourcing_policy_cost", "CDIGridResult", "cdi_grid_search",
           "cdi_exact_grid", "dual_sourcing_mdp", "state_policy", "simulate_policy", "policy_costs"]


def dual_sourcing_mdp(system: DualSourcing, demand: DiscreteDemand, **truncation) -> DualSourcingMDP:
    """The MDP of ``system`` under ``demand``, for :func:`solve_average_cost` and :func:`evaluate_policy`
    (``truncation``: ``max_order``, ``inventory_min``, ``inventory_max``)."""
    return DualSourcingMDP(
        holding_cost=system.h, shortage_cost=system.b, regular_order_cost=system.c_r,
        expedited_order_cost=system.c_e, lead_time_regular=system.l_r, lead_time_expedited=system.l_e,
        support=np.asarray(demand.support), pmf=np.asarray(demand.pmf), **truncation)


def state_policy(system: DualSourcing, controller, dtype: torch.dtype = torch.float64) -> PolicyFn:
    """Wrap a rollout controller ``controller(k, x) -> [q^r, q^e]`` (CDI, NNC, ...) as the numpy
    policy of the exact MDP: ``policy(I (S,), regular (S, l_r), expedited (S, l_e)) -> (q_r, q_e)``.

    The controller must return whole numbers (as the straight-through estimators do); anything else
    raises, since the exact evaluation is only defined for integer orders."""
    device = None
    if isinstance(controller, torch.nn.Module):
        first = next(controller.parameters(), None)
        device = None if first is None else first.device
        dtype = dtype if first is None else first.dtype

    def policy(I: np.ndarray, regular: np.ndarray, expedited: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.concatenate([np.asarray(I).reshape(-1, 1), regular, expedited], axis=1)
        with torch.no_grad():
            u = controller(0, torch.as_tensor(x, dtype=dtype, device=device)).double().cpu().numpy()
        q = np.rint(u)
        if np.abs(u - q).max(initial=0.0) > 1e-6:
            raise ValueError("controller must return whole-number orders to be evaluated exactly")
        return q[:, 0].astype(np.int64), q[:, 1].astype(np.int64)

    return policy


@dataclass(frozen=True)
class BaseStockSolution:
    level: int  # z*
    cost: float  # exact expected cost per period
    critical_fractile: float  # b / (b + h)


def base_stock_cost(system: SingleSourcing, demand: DiscreteDemand, level: int) -> float:
    """Exact long-run cost per period of the base-stock policy with level ``z``.

    In steady state the inventory position after ordering is ``z``, so ``I_{k+l+1} = z - S`` with ``S``
    the demand over ``l + 1`` periods: the cost is ``E[h (z - S)^+ + b (S - z)^+]``.
    """
    support, pmf = demand.convolve(system.l + 1)
    excess = torch.as_tensor(level - support, dtype=torch.float64)
    return float(np.sum(pmf * holding_and_shortage(excess, system.h, system.b).numpy()))


def optimal_base_stock(system: SingleSourcing, demand: DiscreteDemand) -> BaseStockSolution:
    """``z* = min{z : P(S <= z) >= b / (b + h)}`` over the ``(l+1)``-period demand ``S`` (Arrow et al.)."""
    if system.h + system.b == 0:
        raise ValueError("holding_cost + shortage_cost must be > 0")
    fractile = system.b / (system.b + system.h)
    support, pmf = demand.convolve(system.l + 1)
    cdf = np.cumsum(pmf)
    level = int(support[np.searchsorted(cdf, fractile - 1e-12)])  # tolerate rounding in the cumsum
    return BaseStockSolution(level=level, cost=base_stock_cost(system, demand, level), critical_fractile=fractile)


def single_sourcing_policy_cost(system: SingleSourcing, demand: DiscreteDemand, policy, initial_state, *,
                                max_states: int = 200_000) -> float:
    """Exact long-run cost per period of a stationary ``policy`` (a controller ``policy(k, x)``, such as a
    trained NNC, called with ``k = 0``) from ``initial_state`` ``[I, pipeline]``.

    The states reachable from the start are found breadth first (the policy called once per state,
    vectorised), and the cost is ``sum_s pi(s) E[c | s]`` with ``pi`` the Cesàro limit of the chain from
    the start (as :func:`neuralcontrol.evaluate_policy` values a dual-sourcing policy): no simulation.
    Orders are rounded to integers, as the rollout's integer orders are.
    """
    if not isinstance(system, SingleSourcing):
        raise ValueError(f"system must be a SingleSourcing, got {type(system).__name__}")
    max_states = check_positive_int(max_states, "max_states")
    start = np.asarray(initial_state, dtype=np.float64).reshape(-1)
    if start.shape != (system.n_states,) or np.any(start != np.round(start)):
        raise ValueError(f"initial_state must hold {system.n_states} integers [I, pipeline], got {initial_state!r}")
    support = np.asarray(demand.support, dtype=np.int64)
    pmf = np.asarray(demand.pmf, dtype=np.float64)
    parameter = next(iter(policy.parameters()), None) if isinstance(policy, torch.nn.Module) else None
    dtype = parameter.dtype if parameter is not None else torch.float64
    index = {tuple(start.astype(np.int64)): 0}
    states, frontier, successors, costs = [start.astype(np.int64)], [0], {}, {}
    while frontier:
        x = torch.tensor(np.stack([states[i] for i in frontier]), dtype=torch.float64)
        with torch.no_grad():  # the policy sees the states in its own precision (integers: exact either way)
            q = torch.round(policy(0, x.to(dtype)).to(torch.float64).reshape(len(frontier), 1))
        new = []
        for d, w in zip(support.tolist(), pmf.tolist()):
            nxt = system.step(x, q, 0, w=torch.full((len(frontier), 1), float(d), dtype=torch.float64))
            cost = holding_and_shortage(nxt[:, 0], system.h, system.b).numpy()
            for row, (i, s) in enumerate(zip(frontier, nxt.numpy().astype(np.int64))):
                key = tuple(s)
                if key not in index:
                    if len(states) >= max_states:
                        raise ValueError(f"more than max_states={max_states} states are reachable: the policy's "
                                         f"orders grow without bound")
                    index[key] = len(states)
                    states.append(s)
                    new.append(index[key])
                successors.setdefault(i, []).append(index[key])
                costs[i] = costs.get(i, 0.0) + w * float(cost[row])
        frontier = new
    n = len(states)
    cols = np.array([successors[i] for i in range(n)], dtype=np.int64)
    pi, _ = _limit_distribution(_transition_matrix(cols, pmf, n), 0)
    return float(pi @ np.array([costs[i] for i in range(n)]))


def _cdi_grid(expedited_levels, regular_levels, regular_caps) -> np.ndarray:
    """Every ``(S_e, S_r, cap)`` of the grid, ``(G, 3)`` int64, checked non-empty and non-negative."""
    grid = np.array(list(itertools.product(expedited_levels, regular_levels, regular_caps)), dtype=np.int64)
    if grid.size == 0:
        raise ValueError("expedited_levels, regular_levels and regular_caps must each be non-empty")
    if grid.min() < 0:
        raise ValueError("CDI levels and caps must be non-negative")
    return grid


@dataclass(frozen=True)
class CDIGridResult:
    """The grid, each point's mean cost per period on the common trajectories, and the best point."""

    parameters: np.ndarray  # (G, 3): S_e, S_r, cap
    costs: np.ndarray  # (G,)
    best: tuple[int, int, int]
    best_cost: float
    periods: int
    warmup: int
    trajectories: int

    def ranked(self, n: int = 10) -> list[tuple[tuple[int, int, int], float]]:
        order = np.argsort(self.costs, kind="stable")[:n]
        return [(tuple(int(v) for v in self.parameters[i]), float(self.costs[i])) for i in order]


def cdi_grid_search(
    system: DualSourcing,
    demand: DiscreteDemand,
    expedited_levels: Sequence[int],
    regular_levels: Sequence[int],
    regular_caps: Sequence[int],
    *,
    periods: int = 1000,
    warmup: int = 100,
    trajectories: int = 16,
    initial_inventory: Optional[int] = None,
    seed: int = 0,
    chunk: int = 512,
    device=None,
) -> CDIGridResult:
    """Score every ``(S_e, S_r, cap)`` of the grid on the same ``trajectories`` demand paths.

    Common random numbers make the comparison between grid points far less noisy than independent
    draws (the differences, not the levels, decide the ranking). Costs are averaged over periods
    ``warmup .. periods-1``, so the start-up transient from ``initial_inventory`` (default: ``S_e``
    of each point) does not bias the ranking. Rollouts run ``chunk`` grid points at a time.
    """
    periods = check_positive_int(periods, "periods")
    warmup = check_nonnegative_int(warmup, "warmup")
    if warmup >= periods:
        raise ValueError(f"warmup ({warmup}) must be smaller than periods ({periods})")
    trajectories = check_positive_int(trajectories, "trajectories")
    chunk = check_positive_int(chunk, "chunk")
    device = check_device(device)
    grid = _cdi_grid(expedited_levels, regular_levels, regular_caps)
    generator = torch.Generator().manual_seed(seed)
    D = demand.sample((periods, trajectories, 1), generator=generator, dtype=torch.float64).to(device)
    costs = np.empty(len(grid))
    for start in range(0, len(grid), chunk):
        block = torch.as_tensor(grid[start : start + chunk], dtype=torch.float64, device=device)
        params = block.repeat_interleave(trajectories, dim=0)  # (G*M, 3): each point on every path
        w = D.repeat(1, len(block), 1)
        I0 = params[:, :1] if initial_inventory is None else torch.full_like(params[:, :1], float(initial_inventory))
        x0 = torch.cat([I0, torch.zeros(len(params), system.n_states - 1, dtype=torch.float64, device=device)], dim=1)
        policy = CappedDualIndexPolicy(system, params[:, :1], params[:, 1:2], params[:, 2:3])
        with torch.no_grad():
            x, u = rollout(system, x0, periods, controller=policy, w=w)
            per_path = average_cost_per_period(system, x[warmup:], u[warmup:])
        costs[start : start + len(block)] = per_path.reshape(len(block), trajectories).mean(dim=1).cpu().numpy()
    best = int(np.argmin(costs))
    return CDIGridResult(parameters=grid, costs=costs, best=tuple(int(v) for v in grid[best]),
                         best_cost=float(costs[best]), periods=periods, warmup=warmup, trajectories=trajectories)


def cdi_exact_grid(system: DualSourcing, demand: DiscreteDemand, expedited_levels: Sequence[int],
                   regular_levels: Sequence[int], regular_caps: Sequence[int]) -> CDIGridResult:
    """The exact long-run cost (:func:`neuralcontrol.evaluate_policy`, from ``I_0 = S_e``) of every CDI point of
    the grid: no sampling error, so its best point is the grid's optimum (``periods``, ``warmup`` and
    ``trajectories`` are 0)."""
    grid = _cdi_grid(expedited_levels, regular_levels, regular_caps)
    mdp = dual_sourcing_mdp(system, demand)
    costs = np.array([evaluate_policy(mdp, state_policy(system, CappedDualIndexPolicy(system, int(s_e), int(s_r), int(cap))),
                                      initial_inventory=int(s_e)).average_cost for s_e, s_r, cap in grid])
    best = int(np.argmin(costs))
    return CDIGridResult(parameters=grid, costs=costs, best=tuple(int(v) for v in grid[best]),
                         best_cost=float(costs[best]), periods=0, warmup=0, trajectories=0)


def simulate_policy(system, policy, demands: torch.Tensor, x0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """States and orders of ``policy`` on given demand paths ``demands`` ``(T, M, 1)`` from ``x0`` ``(M, n)``,
    without gradients."""
    if not torch.is_tensor(demands) or demands.dim() != 3:
        raise ValueError(f"demands must be a tensor of shape (T, M, 1), got {tuple(getattr(demands, 'shape', ()))}")
    with torch.no_grad():
        return rollout(system, x0.to(demands.dtype), demands.shape[0], controller=policy, w=demands)


def policy_costs(system, policies: dict, demands: torch.Tensor, starts: dict) -> dict[str, dict[str, float]]:
    """Each policy's mean cost per period over the same demand paths (common random numbers), with its
    standard error over the paths: ``{name: {"mean cost per period": ..., "standard error": ...}}``."""
    if set(starts) != set(policies):
        raise ValueError(f"starts must give a start state for each of the policies {sorted(policies)}")
    scores = {}
    for name, policy in policies.items():
        x, u = simulate_policy(system, policy, demands, starts[name])
        per_path = average_cost_per_period(system, x, u)
        scores[name] = {"mean cost per period": float(per_path.mean()),
                        "standard error": float(per_path.std() / per_path.numel() ** 0.5)}
    return scores
