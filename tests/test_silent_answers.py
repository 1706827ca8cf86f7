"""Inputs that used to give a wrong answer without a word: each now raises a ValueError naming the argument, and
the valid input next to it still gives the right answer."""

import math

import pytest
import torch
from torch import nn

import neuralcontrol as nc


class Growth(nc.ControlledVectorField):
    """x1' = x2, x2' = x1 + u: from (0, 1) under u = 1, x1 = e^t - 1 and x2 = e^t."""

    n_states, n_controls = 2, 1

    def f(self, t, x, u):
        return torch.cat([x[:, 1:], x[:, :1] + u], dim=1)


def one(t, x):
    return torch.ones(x.shape[0], 1, dtype=x.dtype)


X0 = torch.tensor([[0.0, 1.0]], dtype=torch.float64)
GRID = torch.linspace(0.0, 2.0, 21, dtype=torch.float64)  # the book's pendulum grid: 20 intervals of 0.1


# ----------------------------------------------------------------------------- solver options against the grid
@pytest.mark.parametrize("step", [5.0, 0.15])
def test_a_step_longer_than_the_grid_interval_is_refused(step):
    # torchdiffeq would take one RK4 step of 2 for step 5 and interpolate linearly onto the 21 points
    with pytest.raises(ValueError, match=rf"options\['step_size'\] = {step} is longer than the smallest interval "
                                         r"of the time grid \(0\.0999"):
        nc.solve(Growth(), one, X0, GRID, method="rk4", options={"step_size": step})


@pytest.mark.parametrize("step", [-0.1, 0.0, math.nan, math.inf, "0.1"])
def test_a_step_that_is_not_a_positive_number_is_refused(step):
    with pytest.raises(ValueError, match=r"options\['step_size'\] must be a finite number > 0"):
        nc.solve(Growth(), one, X0, GRID, method="rk4", options={"step_size": step})


def test_a_step_for_an_adaptive_method_and_an_unknown_method_are_refused():
    # dopri5 would ignore the step (torchdiffeq only warns) and choose its own
    with pytest.raises(ValueError, match=r"options\['step_size'\] = 0.1 is for the fixed-step methods"):
        nc.solve(Growth(), one, X0, GRID, method="dopri5", options={"step_size": 0.1})
    with pytest.raises(ValueError, match=r"method must be one of torchdiffeq's .*'rk4'.*; got 'rk5'"):
        nc.solve(Growth(), one, X0, GRID, method="rk5")
    with pytest.raises(ValueError, match="options must be a dict"):
        nc.solve(Growth(), one, X0, GRID, method="rk4", options=[("step_size", 0.1)])


def test_rk4_at_the_grid_interval_agrees_with_dopri5_and_the_closed_form():
    # step 0.1 on linspace(0, 2, 21), whose smallest interval is 0.09999999999999987: equal up to rounding
    rk4 = nc.solve(Growth(), one, X0, GRID, method="rk4", options={"step_size": 0.1})
    dopri5 = nc.solve(Growth(), one, X0, GRID, rtol=1e-10, atol=1e-12)
    exact = torch.stack([torch.exp(GRID) - 1, torch.exp(GRID)], dim=1)
    # RK4's global error on y' = y at h = 0.1 over [0, 2] is about T h^4 / 120 e^T = 1.2e-5; dopri5's at
    # rtol 1e-10 is far below it
    assert torch.allclose(rk4.x[:, 0], exact, rtol=0, atol=3e-5)
    assert torch.allclose(rk4.x[:, 0], dopri5.x[:, 0], rtol=0, atol=3e-5)
    assert torch.allclose(dopri5.x[:, 0], exact, rtol=0, atol=1e-8)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("T, steps", [(2.0, 20), (1.0, 10), (10.0, 1000), (150.0, 300)])
def test_the_books_step_of_T_over_steps_on_steps_plus_one_points_passes(T, steps, dtype):
    # the book's calls: step T / steps on a grid of steps + 1 points (the pendulum), or on a coarser one (Kuramoto)
    x0 = torch.tensor([[0.0, 1.0]], dtype=dtype)
    zero = lambda t, x: torch.zeros(x.shape[0], 1, dtype=x.dtype)  # noqa: E731
    for points in (steps + 1, 2):
        t = torch.linspace(0.0, T, points, dtype=torch.float64)
        s = nc.solve(nc.BlockMove(), zero, x0, t, method="rk4", options={"step_size": T / steps})
        assert s.evaluations == 4 * steps  # the steps asked for, none more
    shifted = 0.5 + torch.linspace(0.0, T, steps + 1, dtype=torch.float64)  # a later piece of a piecewise solve
    nc.solve(nc.BlockMove(), zero, x0, shifted, method="rk4", options={"step_size": T / steps})


# ----------------------------------------------------------------------------- one cost per trajectory
def test_a_continuous_terminal_cost_of_shape_batch_by_one_is_refused():
    x0 = torch.tensor([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]], dtype=torch.float64)
    s = nc.solve(Growth(), one, x0, GRID)
    energy = lambda t, x, u: (u ** 2).sum(-1)  # noqa: E731
    with pytest.raises(ValueError, match=r"terminal cost must return shape \(3,\), got \(3, 1\)"):
        nc.ContinuousCost(running=energy, terminal=lambda x: (x ** 2).sum(-1, keepdim=True))(s)
    with pytest.raises(ValueError, match=r"terminal cost must return shape \(3,\), got float"):
        nc.ContinuousCost(terminal=lambda x: 1.0)(s)
    with pytest.raises(ValueError, match=r"running cost must return shape \(21, 3\), got \(21, 3, 1\)"):
        nc.ContinuousCost(running=lambda t, x, u: u ** 2)(s)
    # one value per trajectory: int_0^2 1 dt + ||x(2)||^2, trajectory by trajectory
    J = nc.ContinuousCost(running=energy, terminal=lambda x: (x ** 2).sum(-1))(s)
    assert J.shape == (3,)
    assert torch.allclose(J, 2.0 + (s.x[-1] ** 2).sum(-1), rtol=1e-14, atol=0)


# ----------------------------------------------------------------------------- controller precision
def closed(**kw):
    return nc.NNC(1, n_states=2, closed_loop=True, hidden=(16, 16), activation=nn.SiLU, state_scale=(1.0, 2.0), **kw)


def open_loop(**kw):
    return nc.NNC(1, hidden=(4,) * 5, output=nc.SigmoidBound(0.0, 1.0), time_range=(0, 9), bias_init=0.1, **kw)


@pytest.mark.parametrize("make", [
    closed, open_loop,
    lambda **kw: nc.NODEC(1, hidden=(16, 16), activation=nn.SiLU, time_range=(0.0, 2.0), **kw),
    lambda **kw: nc.NODEC(1, hidden=(6,) * 4, activation=nn.ELU, init="constant", init_value=1e-2, **kw),
    lambda **kw: nc.NODEC(1, hidden=(16, 16), activation=nn.ELU, init="kaiming", init_value=1e-3, **kw),
], ids=["closed NNC", "open NNC", "NODEC", "constant NODEC", "kaiming NODEC"])
def test_dtype_gives_exactly_the_weights_of_double_from_the_same_seed(make):
    # the book's trained results start from these weights: dtype= must not draw or round them differently
    torch.manual_seed(7)
    built = make(dtype=torch.float64)
    torch.manual_seed(7)
    converted = make().double()
    torch.manual_seed(7)
    default = make()
    torch.manual_seed(7)
    single = make(dtype=torch.float32)
    for a, b in ((built, converted), (default, single)):
        sa, sb = a.state_dict(), b.state_dict()
        assert sa.keys() == sb.keys()
        assert all(sa[k].dtype == sb[k].dtype and torch.equal(sa[k], sb[k]) for k in sa)
    assert all(v.dtype == torch.float64 for v in built.state_dict().values())
    assert all(v.dtype == torch.float32 for v in default.state_dict().values())


def test_a_state_of_another_dtype_is_refused_at_call_time():
    x64 = torch.randn(5, 2, dtype=torch.float64)
    with pytest.raises(ValueError, match=r"x is torch.float64 but the NNC's parameters are torch.float32: build the "
                                         r"NNC with dtype=torch.float64 or convert the NNC with \.double\(\)"):
        closed()(0, x64)
    with pytest.raises(ValueError, match=r"x is torch.float32 but the NNC's parameters are torch.float64"):
        closed(dtype=torch.float64)(0, x64.float())  # would compute silently in float64
    with pytest.raises(ValueError, match=r"x is torch.float32"):
        open_loop(dtype=torch.float64)(3, x64.float())  # its control would meet a float32 state
    # the same state in the controller's dtype, integer steps and integer-valued states pass
    model = closed(dtype=torch.float64)
    assert model(0, x64).dtype == torch.float64
    assert torch.equal(model(0, torch.tensor([[2, 3]])), model(0, torch.tensor([[2.0, 3.0]], dtype=torch.float64)))
    assert open_loop(dtype=torch.float64)(torch.arange(3), x64).dtype == torch.float64


def test_a_nodec_refuses_a_time_or_a_solve_of_another_dtype():
    nodec = nc.NODEC(1, hidden=(4,), dtype=torch.float64)
    with pytest.raises(ValueError, match=r"t is torch.float32 but the NODEC's parameters are torch.float64"):
        nodec(torch.tensor(0.5))
    # a float64 solve with a float32 NODEC: before, a float32 control in a float64 solution, without a word
    with pytest.raises(ValueError, match=r"x is torch.float64 but the NODEC's parameters are torch.float32"):
        nc.solve(nc.BlockMove(), nc.NODEC(1, hidden=(4,)), X0, GRID, method="rk4", options={"step_size": 0.1})
    with pytest.raises(ValueError, match=r"t is torch.float64 but the NODEC's parameters are torch.float32"):
        nc.NODEC(1, hidden=(4,)).trajectory(GRID, torch.zeros(21, 1, 2))  # the times alone of another dtype
    s = nc.solve(nc.BlockMove(), nodec, X0, GRID, method="rk4", options={"step_size": 0.1})
    assert s.x.dtype == s.u.dtype == torch.float64


def test_an_ensemble_refuses_mixed_members_and_inputs_of_another_dtype():
    with pytest.raises(ValueError, match="members must share one dtype"):
        nc.NNCEnsemble([nc.NNC(1, hidden=(3,)), nc.NNC(1, hidden=(3,), dtype=torch.float64)])
    ensemble = nc.NNCEnsemble([nc.NNC(1, n_states=2, closed_loop=True, hidden=(3,)) for _ in range(2)])
    with pytest.raises(ValueError, match=r"x is torch.float64 but the NNCEnsemble's parameters are torch.float32"):
        ensemble(0, torch.zeros(2, 4, 2, dtype=torch.float64))
    assert ensemble(0, torch.zeros(2, 4, 2)).shape == (2, 4, 1)


@pytest.mark.parametrize("dtype", [torch.int64, "float64", torch.bool])
def test_a_dtype_that_is_not_a_floating_torch_dtype_is_refused(dtype):
    with pytest.raises(ValueError, match="dtype must be a floating-point torch dtype"):
        nc.NNC(1, dtype=dtype)
    with pytest.raises(ValueError, match="dtype must be a floating-point torch dtype"):
        nc.NODEC(1, dtype=dtype)
