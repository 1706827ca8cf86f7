"""The dual-sourcing DP against the paper's value, brute force, hand computations and simulation."""

import itertools
import warnings

import numpy as np
import pytest

import neuralcontrol as nc
from neuralcontrol.baselines.dual_sourcing_dp import DualSourcingMDP, evaluate_policy, solve_average_cost

PAPER = dict(holding_cost=5.0, shortage_cost=495.0, regular_order_cost=0.0, expedited_order_cost=20.0,
             lead_time_regular=2, lead_time_expedited=0, support=np.arange(5), pmf=np.full(5, 0.2))


@pytest.fixture(scope="module")
def paper():
    mdp = DualSourcingMDP(**PAPER)
    return mdp, solve_average_cost(mdp)


def test_paper_instance(paper):
    mdp, res = paper
    assert res.converged and res.span < 1e-9
    # The paper reports 23.07; the authors' archived RVI stopped at 23.0735, a running average V_n/n
    # with O(1/n) bias, so only the two decimals are a target: 23.07 +- 0.005.
    assert abs(res.average_cost - 23.07) < 0.005
    assert res.lower_bound <= res.average_cost <= res.upper_bound
    # Odoni bounds are rigorous: the greedy policy's exact cost lies in [g*, upper]; 1e-12 is rounding.
    assert res.lower_bound - 1e-12 <= res.policy_cost <= res.upper_bound + 1e-12
    assert res.boundary_mass == 0.0  # the truncation is never touched in stationarity
    wider = solve_average_cost(DualSourcingMDP(**PAPER, inventory_min=-40, inventory_max=60))
    assert abs(wider.average_cost - res.average_cost) < 1e-9  # both within tol/2 of the same g*


def test_plain_relative_value_iteration_by_default_damped_when_it_stalls(paper):
    mdp, res = paper
    damped = solve_average_cost(mdp, aperiodicity=0.5)
    # undamped it needs well under half the iterations of tau = 0.5 on this aperiodic chain (37 against 98)
    assert res.aperiodicity == 1.0 and res.iterations < damped.iterations / 2
    # both bracket the same g* and pick policies of the same exact cost (rounding only)
    assert max(res.lower_bound, damped.lower_bound) <= min(res.upper_bound, damped.upper_bound)
    assert abs(res.policy_cost - damped.policy_cost) < 1e-12
    # an unreachable tol makes the span stall at rounding level: the iteration switches to tau = 0.5
    stalled = solve_average_cost(mdp, tol=1e-300, max_iter=450)
    assert not stalled.converged and stalled.aperiodicity == 0.5
    assert solve_average_cost(mdp, tol=1e-300, max_iter=450, aperiodicity=1.0).aperiodicity == 1.0  # as given


def test_evaluate_policy_of_dp_policy_equals_optimum(paper):
    mdp, res = paper
    ev = evaluate_policy(mdp, res.policy)
    assert abs(ev.average_cost - res.average_cost) < 1e-6  # the brief's target; really <= span ~ 1e-9
    # Same truncated chain built twice (reduced state in the DP, full state here): rounding only.
    assert abs(ev.average_cost - res.policy_cost) < 1e-10
    assert ev.boundary_mass == 0.0 and ev.n_recurrent_classes == 1
    assert abs(ev.distribution.sum() - 1) < 1e-12  # a probability vector up to rounding
    assert ev.regular_pipeline.shape == (ev.n_states, 2) and ev.expedited_pipeline.shape == (ev.n_states, 0)


def _simulate(mdp, policy, n_chains, n_periods, burn_in, seed=0):
    """Plain simulation of the untruncated model (paper Eqs. inv_update, dual_sourcing_cost) from
    I = 0 and empty pipelines; returns the per-chain average cost after burn_in and the min/max of x."""
    rng = np.random.default_rng(seed)
    l_r, l_e = mdp.lead_time_regular, mdp.lead_time_expedited
    I = np.zeros(n_chains, np.int64)
    R, E = np.zeros((n_chains, l_r), np.int64), np.zeros((n_chains, l_e), np.int64)
    total, x_seen = np.zeros(n_chains), []
    for k in range(n_periods):
        q_r, q_e = policy(I, R, E)
        x_seen.append(I + R[:, 0] + (E[:, 0] if l_e else 0))
        D = rng.choice(mdp.support, size=n_chains, p=mdp.pmf)
        I = I + R[:, 0] + (E[:, 0] if l_e else q_e) - D
        R = np.column_stack([R[:, 1:], q_r])
        if l_e:
            E = np.column_stack([E[:, 1:], q_e])
        cost = (mdp.regular_order_cost * q_r + mdp.expedited_order_cost * q_e
                + mdp.holding_cost * np.maximum(I, 0) + mdp.shortage_cost * np.maximum(-I, 0))
        if k >= burn_in:
            total += cost
    x_seen = np.concatenate(x_seen)
    return total / (n_periods - burn_in), x_seen.min(), x_seen.max()


L_E_CASE = dict(holding_cost=2.0, shortage_cost=30.0, regular_order_cost=1.0, expedited_order_cost=4.0,
                lead_time_regular=3, lead_time_expedited=1, support=np.arange(3), pmf=[0.3, 0.4, 0.3])
L_E2_CASE = {**L_E_CASE, "lead_time_regular": 4, "lead_time_expedited": 2}


@pytest.mark.parametrize("kwargs", [PAPER, L_E_CASE, L_E2_CASE], ids=["paper", "lr3_le1", "lr4_le2"])
def test_simulation_agrees_with_dp(kwargs):
    mdp = DualSourcingMDP(**kwargs)
    res = solve_average_cost(mdp)
    # 50 chains x 4000 periods after a burn-in of 100 = 200,000 periods
    means, x_min, x_max = _simulate(mdp, res.policy, n_chains=50, n_periods=4100, burn_in=100)
    assert mdp.inventory_min < x_min and x_max < mdp.inventory_max  # truncation (and policy clipping) unused
    se = means.std(ddof=1) / np.sqrt(means.size)  # independent chains: honest SE despite autocorrelation
    assert abs(means.mean() - res.average_cost) < 4 * se  # 4 SE: a false alarm about once in 16,000 runs


def _brute_force(mdp):
    """min over all deterministic stationary policies on the reduced state of the exact average cost,
    for max_order = 1, l_r <= 2, l_e <= 1 and the truncation rule of the module docstring. Returns the
    optimal gain for every start state, via the Cesaro limit P* = lim ((I + P) / 2)^n (repeated squaring)."""
    lo, hi, l_r, l_e = mdp.inventory_min, mdp.inventory_max, mdp.lead_time_regular, mdp.lead_time_expedited
    xs = np.arange(lo, hi + 1)
    states = [(x, r1) for x in xs for r1 in ((0,) if l_r == 1 else (0, 1))]
    index = {s: i for i, s in enumerate(states)}
    actions = list(itertools.product((0, 1), (0, 1)))
    n = len(states)
    P_sa = np.zeros((n, 4, n))
    c_sa = np.zeros((n, 4))
    for i, (x, r1) in enumerate(states):
        for a, (qr, qe) in enumerate(actions):
            for d, p in zip(mdp.support, mdp.pmf):
                I_next = x + (qe if l_e == 0 else 0) - d
                arrive = (qr if l_r == 1 else r1) + (qe if l_e == 1 else 0)
                nxt = (int(np.clip(I_next + arrive, lo, hi)), 0 if l_r == 1 else qr)
                P_sa[i, a, index[nxt]] += p
                c_sa[i, a] += p * (mdp.holding_cost * max(I_next, 0) + mdp.shortage_cost * max(-I_next, 0))
            c_sa[i, a] += mdp.regular_order_cost * qr + mdp.expedited_order_cost * qe
    pols = np.array(list(itertools.product(range(4), repeat=n)))  # (4^n, n)
    rows = np.arange(n)
    P = P_sa[rows, pols]  # (4^n, n, n)
    c = c_sa[rows, pols]
    M = 0.5 * (np.eye(n) + P)
    for _ in range(40):  # (I+P)/2 is aperiodic with the same Cesaro limit; 2^40 steps, far past mixing
        M = M @ M
        M /= M.sum(axis=2, keepdims=True)  # else the row sums' rounding error doubles at every squaring
    return np.einsum("kij,kj->ki", M, c).min(axis=0)


@pytest.mark.parametrize("l_r, l_e, lo, hi", [(1, 0, -2, 2), (2, 0, -1, 2), (2, 1, -1, 2)])
def test_matches_brute_force(l_r, l_e, lo, hi):
    mdp = DualSourcingMDP(holding_cost=1.0, shortage_cost=4.0, regular_order_cost=0.5,
                          expedited_order_cost=1.5, lead_time_regular=l_r, lead_time_expedited=l_e,
                          support=[0, 1], pmf=[0.4, 0.6],
                          max_order=1, inventory_min=lo, inventory_max=hi)
    best = _brute_force(mdp)
    assert np.ptp(best) < 1e-10  # the optimal gain is the same from every start (rounding only)
    with warnings.catch_warnings():  # the brute force solves the same truncated problem: the caps bind in both
        warnings.simplefilter("ignore", UserWarning)
        res = solve_average_cost(mdp)
    assert abs(res.average_cost - best[0]) < 1e-8  # span < 1e-9 and the squaring is exact to ~1e-13
    assert abs(evaluate_policy(mdp, res.policy).average_cost - best[0]) < 1e-8  # greedy is tol-optimal


def test_hand_computed_deterministic_demand():
    # D = 1 every period, l_r = 2, start I = 0 with empty pipelines.
    mdp = DualSourcingMDP(holding_cost=5.0, shortage_cost=495.0, regular_order_cost=1.0,
                          expedited_order_cost=20.0, lead_time_regular=2, lead_time_expedited=0,
                          support=[1], pmf=[1.0])
    # Order 1 regular each period: nothing arrives in periods 0, 1, so I = -1, -2, then -2 forever:
    # average cost c_r + 2 b = 991, all mass on I = -2 with pipeline (1, 1).
    ev = evaluate_policy(mdp, lambda I, R, E: (np.ones_like(I), np.zeros_like(I)))
    assert abs(ev.average_cost - 991.0) < 1e-12  # exact arithmetic on small integers, rounding only
    top = np.argmax(ev.distribution)
    assert ev.inventory[top] == -2 and list(ev.regular_pipeline[top]) == [1, 1]
    assert ev.distribution[top] == 1.0  # a single absorbing state: the solve returns exactly 1
    # Also expedite whenever I + q^r_{k-2} < 1: then I = 0 forever and only c_r is paid.
    ev = evaluate_policy(mdp, lambda I, R, E: (np.ones_like(I), (I + R[:, 0] < 1).astype(int)))
    assert abs(ev.average_cost - 1.0) < 1e-12  # as above
    # The optimum must buy one unit a period at the cheaper price, c_r, and can avoid all other costs.
    assert abs(solve_average_cost(mdp).average_cost - 1.0) < 1e-9  # span < tol = 1e-9


def test_multichain_policy_is_valued_from_its_start():
    # D in {0, 2} w.p. 1/2, l_r = 1, l_e = 0, x in [-4, 4]. From x = -1 (q_e = 1) the chain enters
    # {0, 2} (q_e = 2 at x = 0, cost per period (2 c_e + h) and h, each half the time) or drops to
    # x = -2 and, never ordering, to x = -4 (clipped, cost 5 b). Cesaro average: ((c_e + h) + 5 b) / 2.
    mdp = DualSourcingMDP(holding_cost=1.0, shortage_cost=10.0, regular_order_cost=0.0,
                          expedited_order_cost=3.0, lead_time_regular=1, lead_time_expedited=0,
                          support=[0, 2], pmf=[0.5, 0.5],
                          inventory_min=-4, inventory_max=4)

    def policy(I, R, E):
        x = I + R[:, 0]
        return np.zeros_like(x), np.select([x == 0, x == -1], [2, 1], 0)

    ev = evaluate_policy(mdp, policy, initial_inventory=-1)
    assert ev.n_recurrent_classes == 2
    assert abs(ev.average_cost - 27.0) < 1e-12  # small exact rationals, rounding only
    assert abs(ev.boundary_mass - 0.25) < 1e-12  # class {-4} (mass 1/2) clips whenever D = 2


@pytest.mark.parametrize("kwargs", [L_E_CASE, L_E2_CASE], ids=["lr3_le1", "lr4_le2"])
def test_lead_time_expedited_positive_beats_single_sourcing(kwargs):
    mdp = DualSourcingMDP(**kwargs)
    res = solve_average_cost(mdp)
    assert res.converged and res.boundary_mass == 0.0

    def base_stock(level, expedite):
        def policy(I, R, E):
            q = np.clip(level - (I + R.sum(1) + E.sum(1)), 0, mdp.max_order)
            return (0 * q, q) if expedite else (q, 0 * q)
        return policy

    single = min(evaluate_policy(mdp, base_stock(s, e)).average_cost
                 for s in range(12) for e in (False, True))
    assert res.average_cost < single - 1e-3  # dual sourcing strictly helps here (c_r < c_e, l_r > l_e)
    assert abs(evaluate_policy(mdp, res.policy).average_cost - res.average_cost) < 1e-6  # tol-optimal greedy


@pytest.mark.parametrize("override, name", [
    (dict(holding_cost=-1.0), "holding_cost"), (dict(shortage_cost=float("nan")), "shortage_cost"),
    (dict(regular_order_cost=-0.1), "regular_order_cost"),
    (dict(expedited_order_cost=-2), "expedited_order_cost"),
    (dict(lead_time_regular=-1), "lead_time_regular"), (dict(lead_time_regular=1.5), "lead_time_regular"),
    (dict(lead_time_expedited=2), "lead_time_expedited"),
    (dict(lead_time_expedited=-1), "lead_time_expedited"),
    (dict(pmf=np.full(5, 0.18)), "pmf"), (dict(pmf=[-0.1, 0.3, 0.3, 0.3, 0.2]), "pmf"),
    (dict(pmf=[0.5, 0.5]), "pmf"), (dict(pmf=[0.2, 0.2, 0.2, 0.2, 0.2 + 1e-8]), "pmf"),
    (dict(support=[0, 1, 2, 3, 4.5]), "support"), (dict(support=[-1, 0, 1, 2, 3]), "support"),
    (dict(support=[0, 1, 1, 2, 3]), "support"), (dict(max_order=-1), "max_order"),
    (dict(inventory_min=1), "inventory_min"), (dict(inventory_max=2.5), "inventory_max"),
])
def test_bad_instance_raises(override, name):
    with pytest.raises(ValueError, match=name):
        DualSourcingMDP(**{**PAPER, **override})


def test_bad_solver_and_policy_arguments_raise():
    mdp = DualSourcingMDP(**PAPER)
    for kwargs, name in [(dict(tol=-1.0), "tol"), (dict(max_iter=0), "max_iter"),
                         (dict(aperiodicity=0.0), "aperiodicity"), (dict(aperiodicity=1.5), "aperiodicity")]:
        with pytest.raises(ValueError, match=name):
            solve_average_cost(mdp, **kwargs)
    with pytest.raises(ValueError, match="max_states"):  # ~4e8 reduced states, refused before any work
        solve_average_cost(DualSourcingMDP(**{**PAPER, "lead_time_regular": 7, "lead_time_expedited": 2}))
    zero = lambda I, R, E: (np.zeros_like(I), np.zeros_like(I))  # noqa: E731
    with pytest.raises(ValueError, match="initial_regular"):
        evaluate_policy(mdp, zero, initial_regular=[1])
    with pytest.raises(ValueError, match="q_r"):
        evaluate_policy(mdp, lambda I, R, E: (-np.ones_like(I), np.zeros_like(I)))
    with pytest.raises(ValueError, match="q_e"):
        evaluate_policy(mdp, lambda I, R, E: (np.zeros_like(I), np.full(I.shape, 0.5)))
    with pytest.raises(ValueError, match="max_order"):
        evaluate_policy(mdp, lambda I, R, E: (np.full_like(I, 99), np.zeros_like(I)))


def test_a_binding_order_cap_is_reported_and_warned():
    # The paper's instance with orders capped at 2: the policy orders the cap 80 % of the time and g* rises
    # from 23.0714 to 23.4, the capped problem's optimum; that must not pass unnoticed.
    paper = nc.dual_sourcing_mdp(nc.DualSourcing(), nc.DiscreteDemand.uniform(0, 4))
    assert solve_average_cost(paper).order_cap_mass == 0.0
    capped = nc.dual_sourcing_mdp(nc.DualSourcing(), nc.DiscreteDemand.uniform(0, 4), max_order=2)
    with pytest.warns(UserWarning, match="orders max_order=2 with stationary probability 0.8"):
        res = solve_average_cost(capped)
    assert res.order_cap_mass == pytest.approx(0.8, abs=1e-9)  # stationary solve residual < 1e-9
    assert res.average_cost > solve_average_cost(paper).average_cost + 0.3
