"""Sourcing dynamics bookkeeping, exact base-stock results, the CDI policy and its grid search."""

import math

import pytest
import torch

import neuralcontrol as nc
from neuralcontrol.baselines.inventory import base_stock_cost, cdi_grid_search, optimal_base_stock
from neuralcontrol.controllers.inventory_policies import BaseStockPolicy, CappedDualIndexPolicy, InitialInventory
from neuralcontrol.dynamics.inventory import DiscreteDemand, DualSourcing, SingleSourcing, average_cost_per_period

f64 = torch.float64


def test_dual_sourcing_bookkeeping_on_deterministic_demand():
    system = DualSourcing(holding_cost=5, shortage_cost=495, regular_order_cost=1, expedited_order_cost=20,
                          lead_time_regular=2, lead_time_expedited=0)
    x0 = torch.tensor([[3.0, 5.0, 7.0]], dtype=f64)  # I = 3, regular pipeline (q_{-2}, q_{-1}) = (5, 7)
    u = torch.tensor([[[1.0, 0.0]], [[2.0, 1.0]], [[0.0, 3.0]]], dtype=f64)  # (q^r, q^e) per period
    D = torch.tensor([[[2.0]], [[1.0]], [[20.0]]], dtype=f64)
    x, _ = nc.rollout(system, x0, 3, u=u, w=D)
    # I_1 = 3 + 5 + 0 - 2 = 6; I_2 = 6 + 7 + 1 - 1 = 13; I_3 = 13 + 1 + 3 - 20 = -3
    assert x[:, 0].tolist() == [[3.0, 5.0, 7.0], [6.0, 7.0, 1.0], [13.0, 1.0, 2.0], [-3.0, 2.0, 0.0]]
    c = [1 * 1 + 5 * 6, 1 * 2 + 20 * 1 + 5 * 13, 20 * 3 + 495 * 3]  # Eq. (dual_sourcing_cost)
    assert float(average_cost_per_period(system, x, u)) == sum(c) / 3


def test_dual_sourcing_with_expedited_lead_time():
    system = DualSourcing(lead_time_regular=3, lead_time_expedited=1)
    x0 = torch.tensor([[0.0, 1.0, 2.0, 3.0, 4.0]], dtype=f64)  # I, regular (1, 2, 3), expedited (4,)
    x, _ = nc.rollout(system, x0, 1, u=torch.tensor([[[5.0, 6.0]]], dtype=f64), w=torch.zeros(1, 1, 1, dtype=f64))
    assert x[1, 0].tolist() == [0.0 + 1 + 4, 2.0, 3.0, 5.0, 6.0]


@pytest.mark.parametrize("l", [0, 1, 3])
def test_single_sourcing_bookkeeping(l):
    system = SingleSourcing(lead_time=l)
    T = 6
    q = torch.arange(1.0, T + 1, dtype=f64).reshape(T, 1, 1)
    D = torch.full((T, 1, 1), 2.0, dtype=f64)
    x, _ = nc.rollout(system, torch.zeros(1, 1 + l, dtype=f64), T, u=q, w=D)
    for k in range(T + 1):  # I_k = sum of the orders that have arrived minus the demand so far
        arrived = sum(range(1, k - l + 1)) if k - l > 0 else 0
        assert float(x[k, 0, 0]) == arrived - 2 * k


def test_base_stock_exact_for_the_paper_case_and_lead_time_two():
    demand = DiscreteDemand.uniform(0, 4)
    paper = optimal_base_stock(SingleSourcing(5, 495, lead_time=0), demand)
    assert paper.level == 4 and math.isclose(paper.cost, 10.0, abs_tol=1e-12)  # h (z* - mean) = 5 * 2
    # l = 2: S = D1 + D2 + D3 on 0..12; P(S <= 10) = 1 - 4/125 < 0.99 <= P(S <= 11) = 1 - 1/125, so z* = 11
    # and the cost is h (11 - 6) + (h + b) E[(S - 11)^+] = 25 + 500 / 125 = 29.
    lead2 = optimal_base_stock(SingleSourcing(5, 495, lead_time=2), demand)
    assert lead2.level == 11 and math.isclose(lead2.cost, 29.0, rel_tol=1e-12)
    system = SingleSourcing(5, 495, lead_time=2)
    assert all(base_stock_cost(system, demand, z) > lead2.cost for z in (9, 10, 12, 13))


def test_base_stock_policy_simulated_cost_matches_the_exact_one():
    system, demand = SingleSourcing(5, 495, lead_time=2), DiscreteDemand.uniform(0, 4)
    z = optimal_base_stock(system, demand)
    D = demand.sample((4000, 64, 1), generator=torch.Generator().manual_seed(1), dtype=f64)
    x0 = torch.tensor([[float(z.level), 0.0, 0.0]], dtype=f64).expand(64, 3)
    x, u = nc.rollout(system, x0, 4000, controller=BaseStockPolicy(system, z.level), w=D)
    cost = average_cost_per_period(system, x[10:], u[10:])
    # 64 x 3990 periods: the standard error of the mean is about 0.1; allow 4 of them
    assert abs(float(cost.mean()) - z.cost) < 4 * float(cost.std()) / 8 + 1e-9


def test_cdi_inventory_positions_count_the_regular_pipeline():
    system = DualSourcing(lead_time_regular=2, lead_time_expedited=0)
    policy = CappedDualIndexPolicy(system, expedited_level=4, regular_level=20, regular_cap=3)
    x = torch.tensor([[3.0, 5.0, 7.0]])  # I = 3, pipeline (q_{k-2}, q_{k-1}) = (5, 7)
    ip_e, ip_r = policy.inventory_positions(x)
    assert float(ip_e) == 3 + 5  # what arrives now
    assert float(ip_r) == 3 + 5 + 7  # the whole pipeline (idinn 0.2 counts only I = 3 here)
    assert policy(0, x).tolist() == [[3.0, 0.0]]  # q^r = min(20 - 15, 3) = 3; q^e = max(0, 4 - 8) = 0
    low = torch.tensor([[-4.0, 1.0, 0.0]])
    assert policy(0, low).tolist() == [[3.0, 7.0]]  # q^e = 4 - (-3) = 7


def test_cdi_inventory_positions_with_expedited_lead_time():
    system = DualSourcing(lead_time_regular=3, lead_time_expedited=1)
    policy = CappedDualIndexPolicy(system, 0, 0, 0)
    ip_e, ip_r = policy.inventory_positions(torch.tensor([[1.0, 2.0, 3.0, 4.0, 5.0]]))
    assert float(ip_e) == 1 + 2 + 3 + 5  # arriving within l_e = 1 period: regular q_{k-3}, q_{k-2}, expedited q_{k-1}
    assert float(ip_r) == 1 + 2 + 3 + 4 + 5


def test_cdi_grid_search_uses_common_random_numbers():
    system, demand = DualSourcing(), DiscreteDemand.uniform(0, 4)
    a = cdi_grid_search(system, demand, [3, 4], [9, 10], [2, 3], periods=300, warmup=50, trajectories=4, seed=3)
    b = cdi_grid_search(system, demand, [4], [9, 10], [3], periods=300, warmup=50, trajectories=4, seed=3, chunk=1)
    # the same point gets the same score whatever else is on the grid or how it is chunked
    for params, cost in zip(b.parameters, b.costs):
        i = [tuple(p) for p in a.parameters].index(tuple(params))
        assert a.costs[i] == cost
    assert a.best_cost == min(a.costs)


@pytest.mark.parametrize("use_numpy", [True, False])
@pytest.mark.parametrize("lead_times", [(2, 0), (3, 1)])
def test_cdi_grid_search_kernel_equals_the_policy_in_the_generic_rollout(lead_times, use_numpy):
    # The grid search's integer kernel against CappedDualIndexPolicy in nc.rollout on the same paths: whole
    # numbers throughout, so the costs agree to the rounding of the float sums (1e-12 of costs near 25).
    from neuralcontrol.baselines.inventory import _cdi_grid, _cdi_path_costs

    system = DualSourcing(regular_order_cost=1.0, lead_time_regular=lead_times[0], lead_time_expedited=lead_times[1])
    demand, periods, warmup, M = DiscreteDemand.uniform(0, 4), 120, 20, 3
    grid = _cdi_grid([2, 4], [9, 11], [0, 2, 5])
    D = demand.sample((periods, M, 1), generator=torch.Generator().manual_seed(5), dtype=f64)
    for initial in (None, -2):
        fast = _cdi_path_costs(system, torch.as_tensor(grid, dtype=torch.int32), D[..., 0].int(), warmup, initial,
                               use_numpy=use_numpy)
        for g, (s_e, s_r, cap) in enumerate(grid.tolist()):
            x0 = torch.zeros(M, system.n_states, dtype=f64)
            x0[:, 0] = s_e if initial is None else initial
            x, u = nc.rollout(system, x0, periods, controller=CappedDualIndexPolicy(system, s_e, s_r, cap), w=D)
            slow = average_cost_per_period(system, x[warmup:], u[warmup:])
            assert torch.allclose(fast[g], slow, rtol=0, atol=1e-12)


def test_cdi_grid_search_gives_each_point_its_standard_error():
    system, demand = DualSourcing(), DiscreteDemand.uniform(0, 4)
    result = cdi_grid_search(system, demand, [4], [9, 10], [3], periods=200, warmup=20, trajectories=6, seed=2)
    D = demand.sample((200, 6, 1), generator=torch.Generator().manual_seed(2), dtype=f64)
    for (s_e, s_r, cap), mean, error in zip(result.parameters.tolist(), result.costs, result.standard_errors):
        x0 = torch.zeros(6, system.n_states, dtype=f64)
        x0[:, 0] = s_e
        x, u = nc.rollout(system, x0, 200, controller=CappedDualIndexPolicy(system, s_e, s_r, cap), w=D)
        per_path = average_cost_per_period(system, x[20:], u[20:])
        # the sample standard deviation over the paths over sqrt(paths); 1e-12: float rounding
        assert abs(mean - float(per_path.mean())) < 1e-12
        assert abs(error - float(per_path.std() / 6**0.5)) < 1e-12 and error > 0
    table = result.table()
    assert list(table.columns) == ["S_e", "S_r", "cap", "cost", "standard error"]
    assert table.loc[0, "cost"] == result.costs.min() and table["cost"].is_monotonic_increasing
    assert table.loc[0, "standard error"] == result.standard_errors[result.costs.argmin()]
    assert math.isnan(cdi_grid_search(system, demand, [4], [9], [3], periods=50, warmup=5, trajectories=1)
                      .standard_errors[0])  # one path: no spread to estimate


def test_initial_inventory_is_an_integer_with_a_gradient():
    init = InitialInventory(3, value=4.4)
    x0 = init(5)
    assert x0.shape == (5, 3) and x0[:, 0].tolist() == [4.0] * 5 and x0[:, 1:].abs().sum() == 0
    x0[:, 0].sum().backward()
    assert float(init.value.grad) == 5.0


def test_demand_sampling_and_convolution():
    demand = DiscreteDemand((0, 2, 5), (0.5, 0.25, 0.25))
    support, pmf = demand.convolve(2)
    assert support[0] == 0 and support[-1] == 10 and math.isclose(pmf.sum(), 1.0)
    assert math.isclose(pmf[list(support).index(4)], 0.25**2)  # 2 + 2
    draws = demand.sample((200_000,), generator=torch.Generator().manual_seed(0))
    assert set(draws.unique().tolist()) == {0.0, 2.0, 5.0}
    assert abs(float(draws.mean()) - demand.mean) < 0.02  # sd 1.92 / sqrt(2e5) = 0.004: 5 sigma


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: DualSourcing(lead_time_regular=2, lead_time_expedited=2), "lead_time_expedited"),
        (lambda: DualSourcing(lead_time_regular=1, lead_time_expedited=-1), "lead_time_expedited"),
        (lambda: DualSourcing(holding_cost=-1), "holding_cost"),
        (lambda: DualSourcing(expedited_order_cost=float("nan")), "expedited_order_cost"),
        (lambda: SingleSourcing(shortage_cost=-5), "shortage_cost"),
        (lambda: SingleSourcing(lead_time=-1), "lead_time"),
        (lambda: DiscreteDemand((0, 1), (0.5, 0.6)), "sum to one"),
        (lambda: DiscreteDemand((0, 1), (1.5, -0.5)), "non-negative"),
        (lambda: DiscreteDemand((0, 1, 2), (0.5, 0.5)), "one probability"),
        (lambda: DiscreteDemand((-1, 1), (0.5, 0.5)), "non-negative integers"),
        (lambda: DiscreteDemand.uniform(4, 0), "high"),
    ],
)
def test_bad_inventory_input_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_inventory_step_needs_a_demand():
    with pytest.raises(ValueError, match="demand"):
        nc.rollout(DualSourcing(), torch.zeros(1, 3), 2, u=torch.zeros(2, 1, 2))
    with pytest.raises(ValueError, match="w must have shape"):
        nc.rollout(DualSourcing(), torch.zeros(2, 3), 2, u=torch.zeros(2, 1, 2), w=torch.zeros(3, 2, 1))


def test_exact_cdi_cost_agrees_with_simulation_and_the_dp_bounds_it():
    system, demand = DualSourcing(), DiscreteDemand.uniform(0, 4)
    mdp = nc.dual_sourcing_mdp(system, demand)
    dp = nc.solve_average_cost(mdp)
    cdi = CappedDualIndexPolicy(system, 4, 9, 3)
    exact = nc.evaluate_policy(mdp, nc.state_policy(system, cdi), initial_inventory=4)
    assert exact.boundary_mass == 0.0
    assert dp.lower_bound <= exact.average_cost  # no policy beats the optimum
    M, T, warmup = 64, 3000, 100
    D = demand.sample((T, M, 1), generator=torch.Generator().manual_seed(5), dtype=f64)
    x0 = torch.tensor([[4.0, 0.0, 0.0]], dtype=f64).expand(M, 3)
    with torch.no_grad():
        x, u = nc.rollout(system, x0, T, controller=cdi, w=D)
    per_path = average_cost_per_period(system, x[warmup:], u[warmup:])
    se = float(per_path.std()) / M**0.5
    assert abs(float(per_path.mean()) - exact.average_cost) < 4 * se  # 4 standard errors


def test_state_policy_rejects_fractional_orders():
    system = DualSourcing()
    mdp = nc.dual_sourcing_mdp(system, DiscreteDemand.uniform(0, 4))
    with pytest.raises(ValueError, match="whole-number"):
        nc.evaluate_policy(mdp, nc.state_policy(system, lambda k, x: torch.full((x.shape[0], 2), 0.5)))


def test_the_exact_cdi_grid_scores_each_point_by_its_exact_cost():
    system, demand = DualSourcing(), DiscreteDemand.uniform(0, 4)
    grid = nc.cdi_exact_grid(system, demand, [3, 4], [10], [2, 3])
    mdp = nc.dual_sourcing_mdp(system, demand)
    for (s_e, s_r, cap), cost in zip(grid.parameters, grid.costs):
        policy = nc.state_policy(system, CappedDualIndexPolicy(system, int(s_e), int(s_r), int(cap)))
        assert cost == nc.evaluate_policy(mdp, policy, initial_inventory=int(s_e)).average_cost
    assert grid.best_cost == grid.costs.min() and grid.best == tuple(int(v) for v in grid.parameters[grid.costs.argmin()])
    assert grid.best_cost > nc.solve_average_cost(mdp).lower_bound  # no CDI point beats the optimum
    table = grid.table()  # best point first, ties in grid order
    assert list(table.columns) == ["S_e", "S_r", "cap", "exact cost"]
    assert table["exact cost"].tolist() == sorted(grid.costs.tolist()) and table.loc[0, "exact cost"] == grid.best_cost
    assert tuple(table.loc[0, ["S_e", "S_r", "cap"]]) == grid.best


def test_policy_costs_score_every_policy_on_the_same_paths():
    system, demand = SingleSourcing(5.0, 495.0, 0), DiscreteDemand.uniform(0, 4)
    demands = demand.sample((200, 64, 1), generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    start = torch.full((64, 1), 4.0, dtype=torch.float64)
    policy = BaseStockPolicy(system, 4)
    scores = nc.policy_costs(system, {"a": policy, "b": policy}, demands, {"a": start, "b": start})
    assert scores["a"] == scores["b"]  # common random numbers: the same policy scores the same
    x, u = nc.simulate_policy(system, policy, demands, start)
    per_path = average_cost_per_period(system, x, u)
    assert scores["a"]["mean cost per period"] == float(per_path.mean())
    with pytest.raises(ValueError, match="start state for each"):
        nc.policy_costs(system, {"a": policy}, demands, {})


@pytest.mark.parametrize("lead_times", [(2, 0), (3, 1)])
def test_cdi_state_orders_are_the_policy_on_numpy_states(lead_times):
    # the numpy form the exact evaluation calls against the torch policy the rollouts call, on random states
    import numpy as np

    system = DualSourcing(lead_time_regular=lead_times[0], lead_time_expedited=lead_times[1])
    policy = CappedDualIndexPolicy(system, 4, 11, 3)
    rng = np.random.default_rng(0)
    I = rng.integers(-15, 20, size=200)
    regular, expedited = rng.integers(0, 9, size=(200, system.l_r)), rng.integers(0, 9, size=(200, system.l_e))
    q_r, q_e = policy.state_orders(I, regular, expedited)
    x = torch.as_tensor(np.column_stack([I, regular, expedited]), dtype=f64)
    u = policy(0, x)
    assert np.array_equal(q_r, u[:, 0].numpy()) and np.array_equal(q_e, u[:, 1].numpy())
    assert nc.state_policy(system, policy) == policy.state_orders  # what the exact evaluation uses
