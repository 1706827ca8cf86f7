"""The Pontryagin sweep against the independent direct optimum, and the direct optimum against a
closed form."""

import math

import pytest
import torch

import neuralcontrol as nc
from neuralcontrol.dynamics import DiscreteTimeSystem

f64 = torch.float64


@pytest.mark.parametrize(
    "x0, r, a, gamma, c, T",
    [(1.0, 1.5, 0.1, 1.0, 10.0, 10), (0.5, 1.5, 0.1, 1.0, 10.0, 10), (8.0, 1.5, 0.1, 1.0, 10.0, 10),
     (3.0, 2.0, 0.05, 0.9, 2.0, 15), (10.0, 1.2, 0.2, 0.95, 0.5, 6)],
)
def test_sweep_agrees_with_direct_optimum(x0, r, a, gamma, c, T):
    system = nc.BevertonHolt(r=r, a=a)
    sweep = nc.beverton_holt_sweep(system, x0, T, gamma=gamma, c=c)
    direct = nc.direct_optimum(system, nc.harvest_benefit(system, gamma, c), torch.tensor([[x0]], dtype=f64), T,
                               maximize=True)
    assert sweep.converged
    # Two independent methods on a smooth problem: L-BFGS-B stops at its gradient tolerance, which
    # leaves ~1e-7 in u and the square of that in J.
    assert abs(sweep.J - direct.J) < 1e-9 * max(1.0, abs(sweep.J))
    assert float((sweep.u - direct.u[:, 0]).abs().max()) < 1e-6


def test_sweep_satisfies_the_paper_equations_at_convergence():
    system = nc.BevertonHolt(1.5, 0.1)
    s = nc.beverton_holt_sweep(system, 1.0, 10, gamma=1.0, c=10.0)
    g = system.recruitment(s.x[:-1])
    dg = system.recruitment_derivative(s.x[:-1])
    u_pmp = torch.clamp((1.0 + s.lam) * g / (2 * 10.0), 0, 1)  # Eq. (bh_uk), gamma = 1
    assert torch.allclose(s.u, u_pmp, atol=1e-12, rtol=0)  # converged to the 1e-13 update tolerance
    lam_prev = s.lam[1:] * dg[1:] * (1 - s.u[1:]) - s.u[1:] * dg[1:]  # Eq. (bv_lambdak)
    assert torch.allclose(s.lam[:-1], lam_prev, atol=1e-15, rtol=0)  # the same recursion: rounding only
    assert float(s.lam[-1]) == 0.0
    # x follows the map under u, and J is J1 of that trajectory
    x, u = nc.rollout(system, torch.tensor([[1.0]], dtype=f64), 10, u=s.u.reshape(10, 1, 1))
    assert torch.equal(x[:, 0, 0], s.x)
    assert s.J == float(nc.harvest_benefit(system, 1.0, 10.0)(x, u))


class Integrator(DiscreteTimeSystem):
    """x_{k+1} = x_k + u_k: a test system with a closed-form optimum."""

    n_states = 1
    n_controls = 1

    def step(self, x, u, k):
        return x + u


def test_direct_optimum_matches_closed_form():
    # min sum_k u_k^2 + q (x_T - 1)^2 from x_0 = 0: all u_k equal to q / (1 + q T).
    T, q = 6, 5.0
    cost = nc.FiniteHorizonCost(running=lambda x, u, k: (u**2).sum(-1), terminal=lambda x: q * ((x - 1) ** 2).sum(-1))
    result = nc.direct_optimum(Integrator(), cost, torch.zeros(1, 1, dtype=f64), T, lower=-10, upper=10)
    u_star = q / (1 + q * T)
    assert result.success
    assert float((result.u - u_star).abs().max()) < 1e-7  # L-BFGS-B gradient tolerance
    assert math.isclose(result.J, q / (1 + q * T), rel_tol=1e-10)  # J* = q / (1 + q T)


def test_direct_optimum_respects_bounds():
    T, q = 4, 100.0
    cost = nc.FiniteHorizonCost(running=lambda x, u, k: (u**2).sum(-1), terminal=lambda x: q * ((x - 1) ** 2).sum(-1))
    result = nc.direct_optimum(Integrator(), cost, torch.zeros(1, 1, dtype=f64), T, lower=0.0, upper=0.1)
    assert torch.allclose(result.u, torch.full_like(result.u, 0.1))  # the unconstrained optimum 0.249 is cut


@pytest.mark.parametrize(
    "kwargs, match",
    [({"x0": -1.0}, "x0"), ({"x0": float("nan")}, "x0"), ({"T": 0}, "T"), ({"c": 0.0}, "c"),
     ({"relaxation": 1.5}, "relaxation"), ({"gamma": -0.1}, "gamma")],
)
def test_sweep_rejects_bad_input(kwargs, match):
    args = {"x0": 1.0, "T": 10, "gamma": 1.0, "c": 10.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        nc.beverton_holt_sweep(nc.BevertonHolt(), **args)


def test_direct_optimum_rejects_bad_input():
    system = nc.BevertonHolt()
    cost = nc.harvest_benefit(system)
    with pytest.raises(ValueError, match="lower bound"):
        nc.direct_optimum(system, cost, torch.ones(1, 1), 5, lower=1.0, upper=0.0)
    with pytest.raises(ValueError, match="x0"):
        nc.direct_optimum(system, cost, torch.ones(2, 1), 5)
    with pytest.raises(ValueError, match="T"):
        nc.direct_optimum(system, cost, torch.ones(1, 1), -1)


def test_the_best_constant_control_is_a_floor_under_the_direct_optimum():
    system = nc.BevertonHolt()
    cost = nc.harvest_benefit(system)
    u, J = nc.best_constant_control(system, cost, torch.ones(1, 1, dtype=torch.float64), 10, maximize=True)
    x, us = nc.rollout(system, torch.ones(1, 1, dtype=torch.float64), 10, u=torch.full((10, 1, 1), u, dtype=torch.float64))
    assert J == pytest.approx(float(cost(x, us)), rel=1e-15) and 0 <= u <= 1
    direct = nc.direct_optimum(system, cost, torch.ones(1, 1), 10, maximize=True)
    assert J <= direct.J + 1e-12
    for other in (max(u - 1e-3, 0.0), min(u + 1e-3, 1.0)):  # a maximum of J over constants
        x, us = nc.rollout(system, torch.ones(1, 1, dtype=torch.float64), 10,
                           u=torch.full((10, 1, 1), other, dtype=torch.float64))
        assert float(cost(x, us)) <= J + 1e-12
    with pytest.raises(ValueError, match="finite"):
        nc.best_constant_control(system, cost, torch.ones(1, 1), 10, upper=math.inf)
