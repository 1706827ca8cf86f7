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
from numbers import Integral
from typing import Optional, Sequence

import numpy as np
import pandas as pd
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
    raises, since the exact evaluation is only defined for integer orders. A capped dual index policy with
    whole-number parameters is evaluated by its numpy twin, ``CappedDualIndexPolicy.state_orders``."""
    if isinstance(controller, CappedDualIndexPolicy) and all(
            isinstance(v, Integral) and not isinstance(v, bool) for v in (controller.s_e, controller.s_r, controller.cap)):
        return controller.state_orders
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
                                max_states: int = 200_000, position_bound: int | None = None) -> float:
    """Exact long-run cost per period of a stationary ``policy`` (a controller ``policy(k, x)``, such as a
    trained NNC, called with ``k = 0``) from ``initial_state`` ``[I, pipeline]``.

    The states reachable from the start are found breadth first (the policy called once per state,
    vectorised), and the cost is ``sum_s pi(s) E[c | s]`` with ``pi`` the Cesàro limit of the chain from
    the start (as :func:`neuralcontrol.evaluate_policy` values a dual-sourcing policy): no simulation.
    Orders are rounded to integers, as the rollout's integer orders are.

    The reachable set is finite exactly when the inventory position ``IP = I + sum(pipeline)``, which moves by
    ``q - d`` each period, stays bounded (its pipeline then holds orders placed at a bounded ``IP``). A policy
    whose orders do not fall as ``IP`` rises (or rise as it falls), such as one that ignores the inventory,
    drifts away a few units a period, and the search would add a handful of states per level for tens of
    thousands of levels. So the paths of the smallest demand every period and of the largest are followed
    first (where such a drift shows soonest, one policy call a period), and a state on them or in the search
    whose ``IP`` lies more than ``position_bound`` from the start's raises ``ValueError`` at once, saying what
    the policy orders there. The default, ``20 (l + 1) max(D)``, is twenty of the largest lead-time demands: the
    optimal base-stock level is at most one (the lead-time demand never exceeds it), so a policy that starts
    near its level moves a few units. What the test proves is that a state that far from the start is
    reachable, not that the chain is unbounded: no test on finitely many states can (a policy that turns back
    beyond them is bounded), so a bounded policy that holds that much more stock or backlog than it starts
    with is refused too, and the message says to raise ``position_bound``. The search also stops at more than
    ``max_states`` states. Neither limit changes the value of a policy that stays within them.
    """
    if not isinstance(system, SingleSourcing):
        raise ValueError(f"system must be a SingleSourcing, got {type(system).__name__}")
    if not isinstance(demand, DiscreteDemand):
        raise ValueError(f"demand must be a DiscreteDemand, got {type(demand).__name__}")
    max_states = check_positive_int(max_states, "max_states")
    if position_bound is None:
        position_bound = 20 * (system.l + 1) * max(demand.max, 1)  # max(D) = 0: still a unit
    position_bound = check_positive_int(position_bound, "position_bound")
    start = np.asarray(initial_state, dtype=np.float64).reshape(-1)
    if start.shape != (system.n_states,) or np.any(start != np.round(start)):
        raise ValueError(f"initial_state must hold {system.n_states} integers [I, pipeline], got {initial_state!r}")
    support = np.asarray(demand.support, dtype=np.int64)
    pmf = np.asarray(demand.pmf, dtype=np.float64)
    parameter = next(iter(policy.parameters()), None) if isinstance(policy, torch.nn.Module) else None
    dtype = parameter.dtype if parameter is not None else torch.float64

    def orders(x: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():  # the policy sees the states in its own precision (integers: exact either way)
            return torch.round(policy(0, x.to(dtype)).to(torch.float64).reshape(len(x), 1))

    start_position = int(start.sum())

    def within_bound(nxt: torch.Tensor) -> None:  # raises at the first reachable state beyond position_bound
        drift = (system.inventory_position(nxt) - start_position).abs()
        if float(drift.max()) > position_bound:
            row = int(drift.argmax())
            raise ValueError(_drift_message(demand, nxt[row], float(orders(nxt[row : row + 1])[0, 0]),
                                            start_position, position_bound))

    # A drift shows first on the path of the smallest demand every period (up) and of the largest (down): both
    # are followed, one policy call a period, until each repeats a state (a bounded policy: within a few periods).
    x = torch.tensor(np.stack([start, start]), dtype=torch.float64)
    extremes = torch.tensor([[demand.support[0]], [demand.max]], dtype=torch.float64)
    seen, cycled = ({tuple(start.astype(np.int64))}, {tuple(start.astype(np.int64))}), [False, False]
    for _ in range(max_states):
        x = system.step(x, orders(x), 0, w=extremes)
        within_bound(x)
        for path, state in enumerate(map(tuple, x.numpy().astype(np.int64))):
            cycled[path] = cycled[path] or state in seen[path]
            seen[path].add(state)
        if all(cycled):
            break
    else:  # the start and max_states states after it on a path that has not repeated: all reachable, all new
        raise ValueError(f"more than max_states={max_states} states are reachable, all within "
                         f"position_bound={position_bound} of the start's inventory position {start_position}: "
                         f"raise max_states to value this policy")

    index = {tuple(start.astype(np.int64)): 0}
    states, frontier, successors, costs = [start.astype(np.int64)], [0], {}, {}
    while frontier:
        x = torch.tensor(np.stack([states[i] for i in frontier]), dtype=torch.float64)
        q = orders(x)
        new = []
        for d, w in zip(support.tolist(), pmf.tolist()):
            nxt = system.step(x, q, 0, w=torch.full((len(frontier), 1), float(d), dtype=torch.float64))
            within_bound(nxt)
            cost = holding_and_shortage(nxt[:, 0], system.h, system.b).numpy()
            for row, (i, s) in enumerate(zip(frontier, nxt.numpy().astype(np.int64))):
                key = tuple(s)
                if key not in index:
                    if len(states) >= max_states:
                        raise ValueError(f"more than max_states={max_states} states are reachable, all within "
                                         f"position_bound={position_bound} of the start's inventory position "
                                         f"{start_position}: raise max_states to value this policy")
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


def _drift_message(demand: DiscreteDemand, state: torch.Tensor, order: float, start_position: int,
                   position_bound: int) -> str:
    """Why a state beyond ``position_bound`` ends the exact evaluation: where it is and what the policy orders."""
    position, order = int(state.sum()), int(order)
    where = (f"a state with inventory position {position} is reachable, more than position_bound={position_bound} "
             f"from the start's {start_position} (state {[int(v) for v in state.tolist()]})")
    if position > start_position and order > demand.support[0]:
        why = (f"; the policy still orders {order} there, more than the smallest demand {demand.support[0]} "
               f"(mean {demand.mean:.4g}): its orders do not fall as the inventory position rises, so the stock can "
               f"grow without bound")
    elif position < start_position and order < demand.max:
        why = (f"; the policy still orders only {order} there, less than the largest demand {demand.max} "
               f"(mean {demand.mean:.4g}): its orders do not rise as the inventory position falls, so the backlog "
               f"can grow without bound")
    else:
        why = ""
    return (f"{where}{why}; no finite long-run cost is computed (a policy that really holds this much more stock "
            f"or backlog than it starts with needs a larger position_bound)")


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
    """The grid, each point's mean cost per period on the common trajectories with its standard error over
    them, and the best point."""

    parameters: np.ndarray  # (G, 3): S_e, S_r, cap
    costs: np.ndarray  # (G,) mean cost per period
    best: tuple[int, int, int]
    best_cost: float
    periods: int
    warmup: int
    trajectories: int
    standard_errors: np.ndarray  # (G,) of each mean over the trajectories (0 for an exact grid)

    def ranked(self, n: int = 10) -> list[tuple[tuple[int, int, int], float]]:
        order = np.argsort(self.costs, kind="stable")[:n]
        return [(tuple(int(v) for v in self.parameters[i]), float(self.costs[i])) for i in order]

    def table(self) -> pd.DataFrame:
        """The grid as a table, best point first: ``S_e``, ``S_r``, ``cap`` and each point's cost (``"exact cost"``
        for :func:`neuralcontrol.cdi_exact_grid`, else ``"cost"`` with its ``"standard error"``)."""
        table = pd.DataFrame(self.parameters, columns=["S_e", "S_r", "cap"])
        if self.trajectories:
            table["cost"], table["standard error"] = self.costs, self.standard_errors
        else:
            table["exact cost"] = self.costs
        return table.sort_values(table.columns[3], kind="stable").reset_index(drop=True)


def _cdi_path_costs(system: DualSourcing, params: torch.Tensor, demand: torch.Tensor, warmup: int,
                    initial_inventory: Optional[int], use_numpy: Optional[bool] = None) -> torch.Tensor:
    """Cost per period of each CDI point ``params`` (G, 3) on each demand path ``demand`` (T, M), integer
    tensors: ``(G, M)`` float64, averaged over periods ``warmup .. T-1``.

    The same policy and dynamics as :class:`~neuralcontrol.CappedDualIndexPolicy` in
    :func:`neuralcontrol.rollout`, written for speed, since a period's work is a few operations on small
    arrays and their fixed cost dominates: everything is an integer, so the recursion runs in integers,
    in place on a few ``(G, M)`` buffers (the pipelines rotate their buffers, nothing is copied), and the
    period costs are kept as running integer sums of the stock above and below zero and of the orders,
    weighted by ``h``, ``b``, ``c_r``, ``c_e`` once at the end (exact). On the CPU it runs on numpy arrays
    (``use_numpy``, default: on the CPU): numpy's call overhead on small arrays is about half torch's."""
    T, (G, M), l_r, l_e = demand.shape[0], (params.shape[0], demand.shape[1]), system.l_r, system.l_e
    cpu = demand.device.type == "cpu" if use_numpy is None else use_numpy
    if cpu:
        xp, D, params = np, demand.numpy(), params.numpy()
        zeros = lambda dtype=D.dtype: np.zeros((G, M), dtype=dtype)  # noqa: E731
        zero, int64 = 0, np.int64
    else:
        xp, D = torch, demand
        zeros = lambda dtype=D.dtype: torch.zeros(G, M, dtype=dtype, device=D.device)  # noqa: E731
        zero, int64 = torch.zeros((), dtype=D.dtype, device=D.device), torch.int64
    s_e, s_r, cap = (params[:, i : i + 1] + zeros() for i in range(3))  # (G, M) each, contiguous
    I = s_e.copy() if cpu else s_e.clone()
    if initial_inventory is not None:
        I[...] = initial_inventory
    regular = [zeros() for _ in range(l_r)]  # q^r_{k-l_r}, ..., q^r_{k-1}
    expedited = [zeros() for _ in range(l_e)]
    up_e, gap, scratch = zeros(), zeros(), zeros()
    held, stock, ordered_r, ordered_e = (zeros(int64) for _ in range(4))  # sums over periods warmup .. T-1
    for k in range(T):
        # IP^e = I + the regular orders due within l_e periods + the expedited pipeline; IP^r adds the rest
        ip_e = I + regular[0]
        for q in regular[1 : l_e + 1] + expedited:
            ip_e += q
        xp.maximum(ip_e, s_e, out=up_e)  # IP^e + q^e
        xp.subtract(s_r, ip_e, out=gap)
        for q in regular[l_e + 1 :]:
            gap -= q
        arriving = regular.pop(0)
        I += arriving
        q_r = xp.clip(gap, zero, cap, out=arriving)  # min(max(0, S_r - IP^r), cap), in the freed buffer
        regular.append(q_r)
        if l_e == 0:  # the expedited order arrives at once
            q_e = xp.subtract(up_e, ip_e, out=scratch)
            I += q_e
        else:
            q_e = expedited.pop(0)
            I += q_e
            xp.subtract(up_e, ip_e, out=q_e)
            expedited.append(q_e)
        I -= D[k]
        if k >= warmup:
            stock += I
            held += xp.maximum(I, zero, out=gap)
            ordered_r += q_r
            ordered_e += q_e
    total = (system.h * held + system.b * (held - stock) + system.c_r * ordered_r + system.c_e * ordered_e)
    total = torch.from_numpy(total) if cpu else total
    return total.to(torch.float64) / (T - warmup)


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
    of each point) does not bias the ranking. Each point's standard error is that of its mean over the
    trajectories (the spread of a difference between two points is smaller: the paths are shared).
    Rollouts run ``chunk`` grid points at a time.
    """
    if not isinstance(system, DualSourcing):
        raise ValueError(f"system must be a DualSourcing, got {type(system).__name__}")
    periods = check_positive_int(periods, "periods")
    warmup = check_nonnegative_int(warmup, "warmup")
    if warmup >= periods:
        raise ValueError(f"warmup ({warmup}) must be smaller than periods ({periods})")
    trajectories = check_positive_int(trajectories, "trajectories")
    chunk = check_positive_int(chunk, "chunk")
    if initial_inventory is not None and (isinstance(initial_inventory, bool) or not isinstance(initial_inventory, Integral)):
        raise ValueError(f"initial_inventory must be an integer or None, got {initial_inventory!r}")
    device = check_device(device)
    grid = _cdi_grid(expedited_levels, regular_levels, regular_caps)
    generator = torch.Generator().manual_seed(seed)
    D = demand.sample((periods, trajectories, 1), generator=generator, dtype=torch.float64)[..., 0]
    # int32 holds every inventory and order unless the horizon's total demand or the levels come near 2^31
    reach = (periods + 1) * demand.max + 2 * int(grid.max()) + abs(initial_inventory or 0)
    dtype = torch.int32 if reach < 2**31 - 1 else torch.int64
    D = D.to(dtype=dtype, device=device)
    per_path = torch.cat([_cdi_path_costs(system, torch.as_tensor(grid[start : start + chunk], dtype=dtype,
                                                                  device=device), D, warmup, initial_inventory)
                          for start in range(0, len(grid), chunk)]).cpu()
    costs = per_path.mean(dim=1).numpy()
    errors = (per_path.std(dim=1) / trajectories**0.5).numpy() if trajectories > 1 else np.full(len(grid), np.nan)
    best = int(np.argmin(costs))
    return CDIGridResult(parameters=grid, costs=costs, best=tuple(int(v) for v in grid[best]),
                         best_cost=float(costs[best]), periods=periods, warmup=warmup, trajectories=trajectories,
                         standard_errors=errors)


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
                         best_cost=float(costs[best]), periods=0, warmup=0, trajectories=0,
                         standard_errors=np.zeros(len(grid)))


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
