"""Continuous time: the closed loop under torchdiffeq, NODEC, the block move and the gLV equations."""

import pytest
import torch
from torch import nn

import neuralcontrol as nc


def grid(n=51, T=1.0):
    return torch.linspace(0.0, T, n, dtype=torch.float64)


def test_constant_force_reproduces_the_closed_form_block_move():
    # u = 0.5 from (0, 1): v = 0.5 + 0.5 e^{-t}, x = 0.5 t + 0.5 (1 - e^{-t}); dopri5 at rtol 1e-10.
    t = grid()
    s = nc.solve(nc.BlockMove(), lambda t, x: torch.full((x.shape[0], 1), 0.5, dtype=x.dtype),
                 torch.tensor([[0.0, 1.0]], dtype=torch.float64), t, rtol=1e-10, atol=1e-12)
    assert torch.allclose(s.x[:, 0], nc.constant_control_trajectory(t, 0.5), atol=1e-9)
    assert s.u.shape == (51, 1, 1) and s.solver["method"] == "dopri5"


def test_unit_force_is_the_optimum_with_unit_work():
    t = grid(101)
    s = nc.solve(nc.BlockMove(), lambda t, x: torch.ones(x.shape[0], 1, dtype=x.dtype),
                 torch.tensor([[0.0, 1.0]], dtype=torch.float64), t)
    W = nc.ContinuousCost(running=lambda t, x, u: u[..., 0] * x[..., 1])(s)
    assert torch.allclose(s.x[:, 0, 0], t, atol=1e-12)  # x = t, v = 1 exactly
    assert abs(float(W[0]) - 1.0) < 1e-12


def test_closed_loop_is_an_odeint_function_with_registered_parameters():
    from torchdiffeq import odeint

    model = nc.NODEC(1, hidden=(3,), activation=nn.Tanh).double()
    loop = nc.ClosedLoop(nc.BlockMove(), model)
    assert set(loop.parameters()) == set(model.parameters())
    x = odeint(loop, torch.tensor([[0.0, 1.0]], dtype=torch.float64), grid(5), method="rk4",
               options={"step_size": 0.05})
    assert x.shape == (5, 1, 2)


def test_gradcheck_of_a_terminal_loss_through_odeint():
    # d J4 / d w through a fixed-step solver: autograd against finite differences (float64).
    torch.manual_seed(0)
    model = nc.NODEC(1, hidden=(3,), activation=nn.Tanh).double()
    names = [name for name, _ in model.named_parameters()]
    params = tuple(p.detach().clone().requires_grad_(True) for p in model.parameters())

    def J4(*values):
        state = dict(zip(names, values))
        controller = lambda t, x: torch.func.functional_call(model, state, (t, x))
        s = nc.solve(nc.BlockMove(), controller, torch.tensor([[0.0, 1.0]], dtype=torch.float64), grid(11),
                     method="rk4", options={"step_size": 0.05})
        return ((s.x[-1, 0] - 1.0) ** 2).sum()

    assert torch.autograd.gradcheck(J4, params, eps=1e-6, atol=1e-6)


def test_nodec_initialisations():
    constant = nc.NODEC(1, hidden=(6, 6), activation=nn.ELU, init="constant", init_value=1e-2)
    assert all(torch.all(p == 1e-2) for p in constant.parameters())
    kaiming = nc.NODEC(1, hidden=(6, 6), activation=nn.ELU, init="kaiming", init_value=1e-2)
    biases = [m.bias for m in kaiming.net if isinstance(m, nn.Linear)]
    assert all(torch.all(b == 1e-2) for b in biases)
    with pytest.raises(ValueError, match="init"):
        nc.NODEC(1, init="xavier")
    with pytest.raises(ValueError, match="init_value"):
        nc.NODEC(1, init="constant", init_value=float("nan"))


def test_glv_right_hand_side_by_hand_on_two_species():
    system = nc.GeneralizedLotkaVolterra([1.0, 0.5], [[-1.0, 0.2], [-0.3, -0.5]], [[-2.0, 0.0], [1.0, -1.0]])
    x = torch.tensor([[0.5, 2.0]], dtype=torch.float64)
    u = torch.tensor([[0.5, 1.0]], dtype=torch.float64)
    # x1 (1 - 0.5 + 0.4 - 1.0) = 0.5 * -0.1; x2 (0.5 - 0.15 - 1.0 + 0.5 - 1.0) = 2 * -1.15
    assert torch.allclose(system.f(torch.tensor(0.0), x, u), torch.tensor([[-0.05, -2.3]], dtype=torch.float64))


def test_bad_inputs_raise():
    block = nc.BlockMove()
    ones = lambda t, x: torch.ones(x.shape[0], 1, dtype=x.dtype)
    with pytest.raises(ValueError, match="x0"):
        nc.solve(block, ones, torch.zeros(1, 3, dtype=torch.float64), grid())
    with pytest.raises(ValueError, match="increasing"):
        nc.solve(block, ones, torch.zeros(1, 2, dtype=torch.float64), torch.tensor([0.0, 0.5, 0.4]))
    with pytest.raises(ValueError, match="t"):
        nc.solve(block, ones, torch.zeros(1, 2, dtype=torch.float64), torch.tensor([0.0]))
    with pytest.raises(ValueError, match="x0"):
        nc.solve(block, ones, torch.tensor([[float("nan"), 1.0]]), grid())
    with pytest.raises(ValueError, match="growth"):
        nc.GeneralizedLotkaVolterra([1.0, float("inf")], [[-1.0, 0.0], [0.0, -1.0]], [0.0, 0.0])
    with pytest.raises(ValueError, match="interactions"):
        nc.GeneralizedLotkaVolterra([1.0, 1.0], [[-1.0, 0.0]], [0.0, 0.0])
    with pytest.raises(ValueError, match="susceptibility"):
        nc.GeneralizedLotkaVolterra([1.0, 1.0], [[-1.0, 0.0], [0.0, -1.0]], [0.0, 0.0, 1.0])


def test_adjoint_and_direct_gradients_agree():
    # odeint_adjoint takes the ClosedLoop unchanged; its gradient matches backpropagation through the
    # steps up to the solvers' tolerances (1e-10 here).
    torch.manual_seed(1)
    model = nc.NODEC(1, hidden=(4,), activation=nn.Tanh).double()
    grads = []
    for adjoint in (False, True):
        model.zero_grad()
        s = nc.solve(nc.BlockMove(), model, torch.tensor([[0.0, 1.0]], dtype=torch.float64), grid(6),
                     rtol=1e-10, atol=1e-12, adjoint=adjoint)
        ((s.x[-1, 0] - 1.0) ** 2).sum().backward()
        grads.append(torch.cat([p.grad.reshape(-1) for p in model.parameters()]))
    assert torch.allclose(grads[0], grads[1], rtol=1e-6, atol=1e-9)


def test_a_piecewise_solve_restarts_at_each_switch_and_matches_the_closed_form():
    # u = 0 on [0, 0.5], then u = 1 on [0.5, 1]: each piece has a closed form from the state the last one left.
    x0 = torch.tensor([[0.0, 1.0]], dtype=torch.float64)
    pieces = [(lambda t, x: torch.zeros(x.shape[0], 1, dtype=x.dtype), grid(11, 0.5)),
              (lambda t, x: torch.ones(x.shape[0], 1, dtype=x.dtype), 0.5 + grid(11, 0.5))]
    first, second = nc.solve_piecewise(nc.BlockMove(), x0, pieces, rtol=1e-10, atol=1e-12)
    assert torch.equal(second.x[0], first.x[-1])
    x_half, v_half = (float(v) for v in nc.constant_control_trajectory(torch.tensor([0.5], dtype=torch.float64), 0.0)[0])
    expected = nc.constant_control_trajectory(grid(11, 0.5), 1.0, x0=x_half, v0=v_half)
    assert torch.allclose(second.x[:, 0], expected, atol=1e-9)
    with pytest.raises(ValueError, match=r"pieces\[1\] starts at t = 0.6"):
        nc.solve_piecewise(nc.BlockMove(), x0, [pieces[0], (pieces[1][0], 0.6 + grid(11, 0.4))])


def test_a_solution_counts_its_vector_field_evaluations():
    # fixed-step RK4: four evaluations per step, 10 steps
    s = nc.solve(nc.BlockMove(), lambda t, x: torch.zeros(x.shape[0], 1, dtype=x.dtype),
                 torch.tensor([[0.0, 1.0]], dtype=torch.float64), grid(2), method="rk4", options={"step_size": 0.1})
    assert s.evaluations == 40


def test_euler_maruyama_without_noise_is_the_explicit_euler_scheme_and_its_noise_has_the_right_scale():
    system, t = nc.BlockMove(), grid(11)
    x0 = torch.tensor([[0.0, 1.0]], dtype=torch.float64).repeat(2000, 1)
    u = torch.full((10, 1, 1), 0.5, dtype=torch.float64)
    quiet = nc.euler_maruyama(system, x0, t, sigma=0.0, generator=torch.Generator().manual_seed(0), u=u)
    x = x0[:1]
    for k in range(10):
        x = x + system.f(t[k], x, u[k]) * (t[k + 1] - t[k])
    assert quiet.shape == (11, 2000, 2) and torch.allclose(quiet[-1, :1], x, rtol=0, atol=1e-15)
    noisy = nc.euler_maruyama(system, x0, t, sigma=0.3, generator=torch.Generator().manual_seed(0),
                              controller=lambda tk, xk: torch.full((xk.shape[0], 1), 0.5, dtype=xk.dtype))
    # one step from the same state: the increments' spread is sigma sqrt(dt) = 0.3 sqrt(0.1); 2000 draws put the
    # sample standard deviation within 5 % of it (4 standard errors of about 1.6 %)
    step = noisy[1] - quiet[1]
    assert torch.allclose(step.std(0), torch.full((2,), 0.3 * 0.1 ** 0.5, dtype=torch.float64), rtol=0.05)
    with pytest.raises(ValueError, match="exactly one of controller and u"):
        nc.euler_maruyama(system, x0, t, sigma=0.1, generator=torch.Generator(), u=u,
                          controller=lambda tk, xk: xk[:, :1])
    with pytest.raises(ValueError, match="u must have shape"):
        nc.euler_maruyama(system, x0, t, sigma=0.1, generator=torch.Generator(), u=u[:5])
