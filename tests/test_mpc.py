"""The §4 test problem: its analytic optimum, and receding-horizon MPC on it."""

import numpy as np
import pytest
import torch

import neuralcontrol as nc
from neuralcontrol import rk4_step
from neuralcontrol.baselines.mpc import horizon_cost, horizon_rollout, receding_horizon_mpc


def test_analytic_optimum_solves_the_ode_and_meets_both_ends():
    t = torch.linspace(0.0, 2.0, 401, dtype=torch.float64)
    u_star, x_star = nc.cubic_velocity_optimum(t)
    # Integrate x' = (x2^3, u*) from (0, 1) with dopri5 at rtol 1e-12: the closed form must agree to
    # solver precision, and it must start at (0, 1) and end at (0.3875, 0.25) exactly.
    s = nc.solve(nc.CubicVelocity(), lambda tk, x: -8 / (2 + tk) ** 3 * torch.ones(x.shape[0], 1, dtype=x.dtype),
                 torch.tensor([[0.0, 1.0]], dtype=torch.float64), t, rtol=1e-12, atol=1e-14)
    assert torch.allclose(s.x[:, 0], x_star, atol=1e-10)
    assert torch.allclose(x_star[0], torch.tensor([0.0, 1.0], dtype=torch.float64), atol=1e-15)
    assert torch.allclose(x_star[-1], torch.tensor([0.3875, 0.25], dtype=torch.float64), atol=1e-15)
    # J10* = 4 int u*^2 dt = 1.55 exactly: adaptive quadrature of the closed form agrees to rounding.
    from scipy.integrate import quad

    J10 = quad(lambda tk: 4 * float(nc.cubic_velocity_optimum(torch.tensor(tk, dtype=torch.float64))[0]) ** 2, 0, 2,
               epsabs=1e-14, epsrel=1e-14)[0]
    assert J10 == pytest.approx(nc.J10_OPTIMUM, abs=1e-12)
    assert nc.J10_OPTIMUM == 1.55


def test_rk4_step_is_fourth_order():
    system = nc.CubicVelocity()
    x0 = torch.tensor([[0.0, 1.0]], dtype=torch.float64)
    u = torch.tensor([[-0.5]], dtype=torch.float64)
    # With u constant, x2 = 1 - 0.5 t and x1 = (1 - (1 - 0.5 t)^4) / 2 exactly.
    exact = lambda t: torch.tensor([[(1 - (1 - 0.5 * t) ** 4) / 2, 1 - 0.5 * t]], dtype=torch.float64)  # noqa: E731
    errors = []
    for steps in (10, 20):
        x, dt = x0, 1.0 / steps
        for k in range(steps):
            x = rk4_step(system, k * dt, x, u, dt)
        errors.append(float((x - exact(1.0)).abs().max()))
    # x1 is a quartic in t, which RK4 integrates exactly up to rounding.
    assert max(errors) < 1e-14


def test_horizon_cost_matches_the_formula():
    system = nc.CubicVelocity()
    u = torch.tensor([[[0.1]], [[-0.2]], [[0.3]]], dtype=torch.float64)
    states = horizon_rollout(system, 0.0, torch.tensor([[0.0, 1.0]], dtype=torch.float64), u, 0.1)
    target = torch.tensor([[0.3875, 0.25]], dtype=torch.float64)
    expected = 100 * float(((states[-1] - target) ** 2).sum()) + 10 * (0.3 ** 2 + 0.5 ** 2) + 0.1 * (0.01 + 0.04 + 0.09)
    assert float(horizon_cost(states, u, target, 0.1)) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("solver", ["adam", "slsqp"])
def test_mpc_runs_to_the_end_and_approaches_the_target(solver):
    r = receding_horizon_mpc(nc.CubicVelocity(), (0.0, 1.0), (0.3875, 0.25), 2.0, 0.1, None, solver=solver,
                             iterations=50)
    assert r.x.shape == (21, 2) and r.u.shape == (20, 1) and len(r.solve_seconds) == 20
    # The full horizon gets within 0.1 of the target in both states (the loss trades the terminal error
    # against the smoothing and energy terms, so it does not hit it exactly).
    assert np.abs(r.x[-1] - np.array([0.3875, 0.25])).max() < 0.1


def test_adam_and_slsqp_agree_on_one_horizon_problem():
    # One shrinking-horizon MPC step is one horizon problem; Adam's 300 steps must get close to SLSQP's optimum.
    kwargs = dict(T=0.5, dt=0.1, horizon=None)
    adam = receding_horizon_mpc(nc.CubicVelocity(), (0.0, 1.0), (0.2, 0.5), solver="adam", iterations=300, **kwargs)
    slsqp = receding_horizon_mpc(nc.CubicVelocity(), (0.0, 1.0), (0.2, 0.5), solver="slsqp", **kwargs)
    assert abs(float(adam.u[0, 0]) - float(slsqp.u[0, 0])) < 1e-3


def test_bad_input_raises_value_error():
    system = nc.CubicVelocity()
    with pytest.raises(ValueError, match="integer"):
        receding_horizon_mpc(system, (0.0, 1.0), (0.3875, 0.25), 2.0, 0.3)
    with pytest.raises(ValueError, match="horizon"):
        receding_horizon_mpc(system, (0.0, 1.0), (0.3875, 0.25), 2.0, 0.1, 0)
    with pytest.raises(ValueError, match="solver"):
        receding_horizon_mpc(system, (0.0, 1.0), (0.3875, 0.25), 2.0, 0.1, solver="ipopt")
    with pytest.raises(ValueError, match="x0"):
        receding_horizon_mpc(system, (0.0, float("nan")), (0.3875, 0.25), 2.0, 0.1)
    with pytest.raises(ValueError, match="target"):
        receding_horizon_mpc(system, (0.0, 1.0), (0.3875,), 2.0, 0.1)
    with pytest.raises(ValueError, match="dt"):
        receding_horizon_mpc(system, (0.0, 1.0), (0.3875, 0.25), 2.0, -0.1)


def test_control_effort_is_exact_where_the_rule_is():
    # J10 = 4 int u^2: u = 1 + t on [0, 2] gives 4 (3^3 - 1) / 3 = 104 / 3; Simpson's rule is exact for the
    # quadratic u^2; a piecewise-constant control held for dt gives 4 dt sum u_k^2 exactly.
    t = torch.linspace(0.0, 2.0, 21, dtype=torch.float64)
    assert nc.control_effort(1 + t, t=t) == pytest.approx(104 / 3, rel=1e-14)
    assert nc.control_effort(np.array([1.0, 2.0, 3.0]), dt=0.5) == 4 * 0.5 * 14
    with pytest.raises(ValueError, match="exactly one of t"):
        nc.control_effort(t, t=t, dt=0.1)
    with pytest.raises(ValueError, match="same length"):
        nc.control_effort(t[:-1], t=t)


def test_rk4_discretisation_is_the_rk4_step_with_the_control_held():
    system = nc.CubicVelocity()
    sampled = nc.RK4Discretisation(system, 0.1)
    x0 = torch.tensor([[0.0, 1.0]], dtype=torch.float64)
    u = torch.full((5, 1, 1), -0.5, dtype=torch.float64)
    x, _ = nc.rollout(sampled, x0, 5, u=u)
    by_hand = x0
    for k in range(5):
        by_hand = rk4_step(system, k * 0.1, by_hand, u[k], 0.1)
    assert torch.equal(x[-1], by_hand)
    with pytest.raises(ValueError, match="dt"):
        nc.RK4Discretisation(system, 0.0)
