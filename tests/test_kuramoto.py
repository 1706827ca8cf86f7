"""Kuramoto oscillators: the sparse coupling, K*, the order parameter and the adjoint-gradient method."""

import math

import numpy as np
import pytest
import torch

from neuralcontrol.baselines.adjoint_gradient import adjoint_gradient_method, agm_gradient, piecewise_forward
from neuralcontrol.dynamics.kuramoto import (
    Graph,
    Kuramoto,
    coupling,
    coupling_jvp,
    critical_coupling,
    order_parameter,
    order_parameter_pairs,
    sync_loss,
    two_phase_loss,
)
from neuralcontrol import solve


def small_graph(n=9, p=0.5, seed=1):
    g = Graph.erdos_renyi(n, p, torch.Generator().manual_seed(seed))
    assert g.n_edges > n  # connected enough to be interesting for these seeds
    return g


def dense_coupling(A, theta):
    return (A * torch.sin(theta[..., None, :] - theta[..., :, None])).sum(-1)


def test_sparse_coupling_and_its_backward_match_the_dense_formula():
    g = small_graph()
    A = g.adjacency()
    theta = torch.randn(3, g.n, dtype=torch.float64, requires_grad=True)
    assert torch.allclose(coupling(g, theta), dense_coupling(A, theta), atol=1e-14)
    v = torch.randn(3, g.n, dtype=torch.float64)
    grad, = torch.autograd.grad((coupling(g, theta) * v).sum(), theta)
    grad_dense, = torch.autograd.grad((dense_coupling(A, theta) * v).sum(), theta)
    assert torch.allclose(grad, grad_dense, atol=1e-13)
    _, Jv = coupling_jvp(g, theta.detach(), v)  # J is symmetric, so J v = J^T v
    assert torch.allclose(Jv, grad_dense, atol=1e-13)


@pytest.mark.parametrize("shape", [(1, 1), (1, 6), (6, 1), (2, 2), (5, 7), (50, 50)])
def test_open_lattice_sums_are_the_sparse_products(shape):
    # The shifted additions follow a CSR row's order: with one or two rows (one phase, sin and cos of a batch
    # of one) the CSR product's sums to the bit, and the dense product's to rounding for any batch.
    g = Graph.lattice(*shape)
    gen = torch.Generator().manual_seed(4)
    for rows in (1, 2, 3, 4):
        x = torch.randn(rows, g.n, generator=gen, dtype=torch.float64) * 10
        sums = g.neighbour_sums(x)
        assert torch.allclose(sums, x @ g.adjacency(), atol=1e-12)
        if rows <= 2:
            assert torch.equal(sums, (g.csr() @ x.T).T)
    if min(shape) >= 3:  # a periodic lattice keeps the sparse product
        torus = Graph.lattice(*shape, periodic=True)
        assert torch.equal(torus.neighbour_sums(x), (torus.csr() @ x.T).T)


def test_coupling_on_an_open_lattice_and_without_a_graph():
    g = Graph.lattice(4, 6)
    A = g.adjacency()
    theta = torch.randn(2, g.n, dtype=torch.float64, requires_grad=True)
    c = coupling(g, theta)
    assert torch.allclose(c, dense_coupling(A, theta), atol=1e-14)
    v = torch.randn(2, g.n, dtype=torch.float64)
    grad, = torch.autograd.grad((c * v).sum(), theta)
    grad_dense, = torch.autograd.grad((dense_coupling(A, theta) * v).sum(), theta)
    assert torch.allclose(grad, grad_dense, atol=1e-13)
    with torch.no_grad():  # the path without the autograd.Function computes the same values
        assert torch.equal(coupling(g, theta), c.detach())


def test_open_loop_nodec_evaluation_is_the_network():
    # The open-loop call skips the identity time map; its values are the network's, at one time or many.
    from neuralcontrol.book.sections.kuramoto import nodec_controller

    model = nodec_controller()
    t = torch.tensor(0.3, dtype=torch.float64)
    x = torch.zeros(2, 5, dtype=torch.float64)
    expected = model.output(model.net(t.reshape(1, 1))).expand(2, 1)
    assert torch.equal(model(t, x), expected)
    times = torch.linspace(0.0, 1.0, 4, dtype=torch.float64)
    assert torch.equal(model(times), model.output(model.net(times[:, None])))
    assert torch.equal(model(1), model(torch.tensor(1.0, dtype=torch.float64)))


def test_lattice_edges_open_and_periodic():
    open_, torus = Graph.lattice(4, 5), Graph.lattice(4, 5, periodic=True)
    assert open_.n_edges == 4 * 4 + 3 * 5 and torus.n_edges == 2 * 20
    degree = open_.adjacency().sum(1)
    assert degree.min() == 2 and degree.max() == 4  # corners and the interior
    assert (torus.adjacency().sum(1) == 4).all()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_critical_coupling_against_a_dense_pseudo_inverse(seed):
    g = small_graph(seed=seed)
    omega = torch.randn(g.n, generator=torch.Generator().manual_seed(seed), dtype=torch.float64) * 0.2
    A = g.adjacency().numpy()
    x = np.linalg.pinv(np.diag(A.sum(1)) - A) @ omega.numpy()
    i, j = g.edges.T.numpy()
    edge_max = np.abs(x[i] - x[j]).max()
    # A sparse solve and a dense SVD-based pseudo-inverse: agreement to rounding.
    assert critical_coupling(g, omega, "paper") == pytest.approx(edge_max, rel=1e-9)
    assert critical_coupling(g, omega, "dorfler") == pytest.approx(g.n * edge_max, rel=1e-9)
    assert critical_coupling(g, omega, "reference_code") == pytest.approx(g.n * (x.max() - x.min()), rel=1e-9)


def test_critical_coupling_on_a_disconnected_graph_uses_each_component():
    g = Graph(6, [(0, 1), (1, 2), (3, 4), (4, 5)])
    omega = np.array([0.1, -0.2, 0.3, 0.5, 0.0, -0.1])
    A = g.adjacency().numpy()
    x = np.linalg.pinv(np.diag(A.sum(1)) - A) @ omega
    i, j = g.edges.T.numpy()
    assert critical_coupling(g, omega, "paper") == pytest.approx(np.abs(x[i] - x[j]).max(), rel=1e-9)


def test_above_the_critical_coupling_the_phases_lock():
    g = small_graph()
    omega = torch.randn(g.n, generator=torch.Generator().manual_seed(5), dtype=torch.float64) * 0.2
    theta0 = torch.randn(1, g.n, generator=torch.Generator().manual_seed(6), dtype=torch.float64)
    K_star = critical_coupling(g, omega, "dorfler")  # the threshold for the K/n dynamics
    one = lambda t, x: torch.ones(1, 1, dtype=x.dtype)  # noqa: E731
    t = torch.linspace(0.0, 300.0, 3, dtype=torch.float64)
    locked = Kuramoto(g, omega, 3 * K_star)
    theta = solve(locked, one, theta0, t, rtol=1e-10, atol=1e-12).x[-1]
    speeds = locked.f(None, theta, torch.ones(1, 1, dtype=theta.dtype))
    # Locked: all frequencies equal (to the decay left after t = 300) and the phases bunched.
    assert float(speeds.max() - speeds.min()) < 1e-6
    assert float(order_parameter(theta)[0]) > 0.95
    drifting = Kuramoto(g, omega, 0.3 * K_star)
    theta = solve(drifting, one, theta0, t, rtol=1e-10, atol=1e-12).x[-1]
    speeds = drifting.f(None, theta, torch.ones(1, 1, dtype=theta.dtype))
    assert float(speeds.max() - speeds.min()) > 1e-2  # well below K*, no locked state


def test_order_parameter_forms_agree_and_identical_phases_give_one():
    theta = torch.randn(4, 30, dtype=torch.float64)
    assert torch.allclose(order_parameter(theta), order_parameter_pairs(theta), atol=1e-12)
    same = torch.full((2, 30), 0.7, dtype=torch.float64)
    assert torch.allclose(order_parameter(same), torch.ones(2, dtype=torch.float64), atol=1e-15)
    assert torch.allclose(order_parameter_pairs(same), torch.ones(2, dtype=torch.float64), atol=1e-14)


def test_sync_loss_counts_each_edge_once_with_the_half():
    g = small_graph()
    theta = torch.randn(2, g.n, dtype=torch.float64)
    A = g.adjacency()
    d = theta[:, None, :] - theta[:, :, None]
    paper = 0.5 * (A * torch.sin(d) ** 2).sum((-1, -2))
    assert torch.allclose(sync_loss(g, theta), paper, atol=1e-13)
    assert torch.allclose(sync_loss(g, theta, half=False), 2 * paper, atol=1e-13)


def test_two_phase_losses():
    upper = torch.tensor([True, True, False, False])
    at_targets = torch.tensor([[math.pi / 4, math.pi / 4, -math.pi / 4, -math.pi / 4]], dtype=torch.float64)
    assert float(two_phase_loss(at_targets, upper)) == pytest.approx(0, abs=1e-15)
    assert float(two_phase_loss(at_targets, upper, convention="reference_code")) == pytest.approx(0, abs=1e-15)
    swapped = -at_targets  # the paper's |theta| form does not care which half goes where; the code's does
    assert float(two_phase_loss(swapped, upper)) == pytest.approx(0, abs=1e-15)
    assert float(two_phase_loss(swapped, upper, convention="reference_code")) == pytest.approx(2 * (math.pi / 2) ** 2)


def tiny_problem():
    g = small_graph(8, 0.5, seed=1)
    omega = torch.randn(8, generator=torch.Generator().manual_seed(2), dtype=torch.float64) * 0.2
    theta0 = torch.randn(1, 8, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    return Kuramoto(g, omega, 5.0), theta0


@pytest.mark.parametrize("steps", [8, 32])
def test_agm_adjoint_gradient_matches_autograd_of_the_discretised_loss(steps):
    # The continuous adjoint (Eq. AGM) against autograd through the same RK4 forward solve of J8. They
    # differ by the discretisation only: O(h^2) from the trapezoidal gradient integral, measured here
    # as 4.7e-5 (8 steps per piece) and 2.9e-6 (32): the tolerance is 2x those.
    system, theta0 = tiny_problem()
    T, M = 0.5, 10
    grid = torch.linspace(0, T, M + 1, dtype=torch.float64)
    u = (1 + torch.rand(M, generator=torch.Generator().manual_seed(4), dtype=torch.float64)).requires_grad_(True)
    nodes, theta, c = piecewise_forward(system, theta0, grid, u, steps_per_interval=steps)
    autograd_grad, = torch.autograd.grad(sync_loss(system.graph, theta[-1]).sum(), u)
    theta_T = theta[-1].detach().requires_grad_(True)
    lam_T, = torch.autograd.grad(sync_loss(system.graph, theta_T).sum(), theta_T)
    with torch.no_grad():
        adjoint = agm_gradient(system, grid, u.detach(), nodes, theta.detach(), c.detach(), lam_T) * (T / M)
    error = float((adjoint - autograd_grad).abs().max() / autograd_grad.abs().max())
    assert error < {8: 1e-4, 32: 6e-6}[steps]


@pytest.mark.parametrize("integrator", ["dopri5", "reference"])
def test_agm_adaptive_gradients_are_close_to_autograd(integrator):
    # The adaptive set-ups store theta on the control grid only (10 pieces here), so their gradient is
    # first order in the grid spacing: measured 1.0e-3 (interpolated) and 1.8e-3 (nearest); bound 5e-3.
    system, theta0 = tiny_problem()
    T, M = 0.5, 10
    grid = torch.linspace(0, T, M + 1, dtype=torch.float64)
    u = (1 + torch.rand(M, generator=torch.Generator().manual_seed(4), dtype=torch.float64)).requires_grad_(True)
    _, theta, _ = piecewise_forward(system, theta0, grid, u, steps_per_interval=64)
    reference, = torch.autograd.grad(sync_loss(system.graph, theta[-1]).sum(), u)
    with torch.no_grad():
        nodes, theta, c = piecewise_forward(system, theta0, grid, u, integrator=integrator)
    theta_T = theta[-1].clone().requires_grad_(True)
    lam_T, = torch.autograd.grad(sync_loss(system.graph, theta_T).sum(), theta_T)
    with torch.no_grad():
        adjoint = agm_gradient(system, grid, u.detach(), nodes, theta, c, lam_T, integrator=integrator) * (T / M)
    assert float((adjoint - reference).abs().max() / reference.abs().max()) < 5e-3


def test_agm_lowers_the_loss_and_stops_at_the_target_order():
    system, theta0 = tiny_problem()
    result = adjoint_gradient_method(system, theta0, 0.5, lr=0.05, iterations=50, intervals=10,
                                     steps_per_interval=4, target_order=0.99)
    losses = [row["loss"] for row in result.history]
    assert losses[-1] < losses[0]
    assert result.order >= 0.99 and result.iterations < 50
    assert result.evaluations["forward"] == (result.iterations + 1) * (10 * 4 * 4 + 1)
    assert result.evaluations["adjoint"] == result.iterations * 10 * 2 * 4


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="symmetric"):
        Graph.from_adjacency(np.array([[0, 1], [0, 0]]))
    with pytest.raises(ValueError, match="diagonal"):
        Graph.from_adjacency(np.eye(2))
    g = small_graph()
    with pytest.raises(ValueError, match="K"):
        Kuramoto(g, torch.zeros(g.n), -1.0)
    with pytest.raises(ValueError, match="omega"):
        Kuramoto(g, torch.zeros(g.n + 1), 1.0)
    with pytest.raises(ValueError, match="omega"):
        critical_coupling(g, np.zeros(g.n - 1), "paper")
    with pytest.raises(ValueError, match="convention"):
        critical_coupling(g, np.zeros(g.n), "edges")
    with pytest.raises(ValueError, match="edges"):
        Graph(3, [(0, 3)])
    with pytest.raises(ValueError, match="twice"):
        Graph(3, [(0, 1), (1, 0)])
    system, theta0 = tiny_problem()
    with pytest.raises(ValueError, match="theta0"):
        adjoint_gradient_method(system, torch.zeros(1, 7, dtype=torch.float64), 0.5, lr=0.1)
    with pytest.raises(ValueError, match="theta0"):
        adjoint_gradient_method(system, torch.full((1, 8), float("nan"), dtype=torch.float64), 0.5, lr=0.1)
    with pytest.raises(ValueError, match="steps_per_interval"):
        adjoint_gradient_method(system, theta0, 0.5, lr=0.1, steps_per_interval=3)
    with pytest.raises(ValueError, match="u0"):
        adjoint_gradient_method(system, theta0, 0.5, lr=0.1, intervals=10, u0=torch.ones(9, dtype=torch.float64))
    with pytest.raises(ValueError, match="upper"):
        two_phase_loss(theta0, torch.ones(7, dtype=torch.bool))


@pytest.mark.parametrize("device", ["cpu", pytest.param("cuda", marks=pytest.mark.skipif(
    not torch.cuda.is_available(), reason="no GPU here"))])
def test_kuramoto_and_agm_run_on_the_given_device(device):
    system, theta0 = tiny_problem()
    system = Kuramoto(system.graph, system.omega.to(device), system.K)
    theta0 = theta0.to(device)
    c = coupling(system.graph, theta0)
    assert c.device.type == device
    result = adjoint_gradient_method(system, theta0, 0.5, lr=0.05, iterations=1, intervals=4, steps_per_interval=2)
    assert result.u.device.type == device and math.isfinite(result.loss)


def test_per_node_control_and_batched_initial_conditions():
    g = small_graph()
    omega = torch.randn(g.n, generator=torch.Generator().manual_seed(7), dtype=torch.float64)
    theta = torch.randn(4, g.n, generator=torch.Generator().manual_seed(8), dtype=torch.float64)
    global_ = Kuramoto(g, omega, 2.0)
    node = Kuramoto(g, omega, 2.0, control="node")
    assert node.n_controls == g.n and global_.n_controls == 1
    ones = torch.ones(4, g.n, dtype=torch.float64)
    # u_i = 1 everywhere is the global control u = 1, row by row of the batch.
    assert torch.allclose(node.f(None, theta, ones), global_.f(None, theta, torch.ones(4, 1, dtype=torch.float64)))
    # A node whose control is 0 is uncoupled: it turns at its own frequency.
    u = ones.clone()
    u[:, 0] = 0
    assert torch.allclose(node.f(None, theta, u)[:, 0], omega[0].expand(4))


def uncoupled_problem(n=6):
    # K = 0: every phase turns at its own frequency, theta(t) = theta0 + omega t, which RK4 integrates exactly
    # (to rounding): an independent answer for the phases whatever the control.
    g = Graph.lattice(2, n // 2)
    omega = torch.randn(n, generator=torch.Generator().manual_seed(11), dtype=torch.float64)
    theta0 = torch.randn(1, n, generator=torch.Generator().manual_seed(12), dtype=torch.float64)
    return Kuramoto(g, omega, 0.0), theta0, omega


def test_terminal_phase_loss_takes_the_sgd_step_of_autograd_and_then_measures():
    from neuralcontrol import NODEC, TerminalPhaseLoss, train

    system, theta0 = tiny_problem()
    T, lr, steps = 0.5, 0.05, 10
    t = torch.tensor([0.0, T], dtype=torch.float64)
    options = {"step_size": T / steps}
    torch.manual_seed(3)
    model = NODEC(1, hidden=(4,), init="kaiming").double()
    # by hand: J8(theta(T)) through the RK4 solve, its gradient and one SGD step
    by_hand = NODEC(1, hidden=(4,)).double()
    by_hand.load_state_dict(model.state_dict())
    J = sync_loss(system.graph, solve(system, by_hand, theta0, t, method="rk4", options=options).x[-1]).sum()
    grads = torch.autograd.grad(J, list(by_hand.parameters()))
    with torch.no_grad():
        for p, g in zip(by_hand.parameters(), grads):
            p -= lr * g
        r_after = float(order_parameter(solve(system, by_hand, theta0, t, method="rk4", options=options).x[-1])[0])
    loss = TerminalPhaseLoss(system, theta0, T, epochs=1, method="rk4", steps=steps)
    fit = train(model, loss, epochs=loss.epochs + 1, lr=lr, optimizer="sgd", seed=None, progress=False, stop=loss.stop)
    assert fit.history[0] == float(J.detach()) and len(fit.history) == 2  # the step's loss and the measuring solve's
    for p, q in zip(model.parameters(), by_hand.parameters()):
        assert torch.allclose(p, q, rtol=0, atol=1e-15)  # the same step (foreach SGD may round differently)
    assert loss.orders[-1] == pytest.approx(r_after, abs=1e-14)
    assert loss.evaluations == 2 * steps * 4  # two RK4 solves of 10 steps, four evaluations each
    assert not loss(model, 1).requires_grad  # the measuring epoch records no graph


def test_terminal_phase_loss_stops_before_a_step_at_the_target():
    from neuralcontrol import NODEC, TerminalPhaseLoss, train

    system, theta0 = tiny_problem()
    torch.manual_seed(3)
    model = NODEC(1, hidden=(4,), init="kaiming").double()
    start = [p.detach().clone() for p in model.parameters()]
    r0 = float(order_parameter(solve(system, model, theta0, torch.tensor([0.0, 0.5], dtype=torch.float64)).x[-1])[0])
    loss = TerminalPhaseLoss(system, theta0, 0.5, epochs=3, target_order=r0 / 2)  # dopri5; the start reaches it
    train(model, loss, epochs=loss.epochs + 1, lr=0.1, optimizer="sgd", seed=None, progress=False, stop=loss.stop)
    assert len(loss.orders) == 1 and loss.orders[0] == pytest.approx(r0, abs=1e-12)
    assert all(torch.equal(p, q) for p, q in zip(model.parameters(), start))
    with pytest.raises(ValueError, match="method"):
        TerminalPhaseLoss(system, theta0, 0.5, epochs=1, method="euler")
    with pytest.raises(ValueError, match="target_order"):
        TerminalPhaseLoss(system, theta0, 0.5, epochs=1, target_order=1.5)
    with pytest.raises(ValueError, match="epochs"):
        TerminalPhaseLoss(system, theta0, 0.5, epochs=-1)


def test_evaluate_phases_on_uncoupled_oscillators():
    from neuralcontrol import evaluate_phases

    system, theta0, omega = uncoupled_problem()
    T = 1.0
    t = torch.linspace(0.0, T, 11, dtype=torch.float64)
    exact = theta0[0] + omega * t[:, None]

    def ramp(t, x):  # u(t) = t, open loop: one value per time, or per batch row at one time
        return t.reshape(-1, 1) if x is None else t.reshape(1, 1).expand(x.shape[0], 1)

    ev = evaluate_phases(system, ramp, theta0, t, method="rk4", options={"step_size": 0.01})
    assert np.allclose(ev.theta, exact.numpy(), rtol=0, atol=1e-13)
    assert ev.order == pytest.approx(float(order_parameter(exact[-1:])[0]), abs=1e-13)
    assert ev.J8 == pytest.approx(float(sync_loss(system.graph, exact[-1:])[0]), abs=1e-12)
    # int_0^1 t^2 dt = 1/3; the trapezoidal rule on step h adds exactly h^2 / 6 for t^2
    assert ev.energy == pytest.approx(1 / 3 + 0.1 ** 2 / 6, abs=1e-14) and np.array_equal(ev.u, ev.t)
    fine = torch.linspace(0.0, T, 1001, dtype=torch.float64)
    ev = evaluate_phases(system, ramp, theta0, t, method="rk4", options={"step_size": 0.01}, t_u=fine)
    assert ev.u.shape == (1001,) and ev.energy == pytest.approx(1 / 3 + 1e-3 ** 2 / 6, abs=1e-14)
    with pytest.raises(ValueError, match="theta0"):
        evaluate_phases(system, ramp, theta0.expand(2, -1), t)
    with pytest.raises(ValueError, match="t_u"):
        evaluate_phases(system, ramp, theta0, t, t_u=torch.flip(fine, [0]))


def test_evaluate_agm_integrates_the_pieces_and_their_exact_energy():
    from neuralcontrol import evaluate_agm

    system, theta0, omega = uncoupled_problem()
    T, M = 0.5, 5
    u0 = torch.tensor([1.0, 3.0, 2.0, 0.5, 1.5], dtype=torch.float64)
    result = adjoint_gradient_method(system, theta0, T, lr=1e-3, iterations=1, intervals=M, u0=u0, steps_per_interval=2)
    ev = evaluate_agm(system, theta0, result, steps=100, points=11)
    t = torch.linspace(0.0, T, 11, dtype=torch.float64)
    assert np.allclose(ev.t, t.numpy(), rtol=0, atol=1e-15)
    assert np.allclose(ev.theta, (theta0[0] + omega * t[:, None]).numpy(), rtol=0, atol=1e-13)
    # K = 0: J8 does not depend on u, so the step leaves u as it was; the energy is sum u_k^2 T / M
    assert torch.equal(result.u, u0)
    assert ev.energy == pytest.approx(float((u0 ** 2).sum()) * T / M, rel=1e-15)
    assert ev.u.tolist() == u0.repeat_interleave(2).tolist() and ev.t_u[0] == 0 and ev.t_u[-1] == pytest.approx(T)
    with pytest.raises(ValueError, match="steps"):
        evaluate_agm(system, theta0, result, steps=102, points=11)
    with pytest.raises(ValueError, match="points"):
        evaluate_agm(system, theta0, result, steps=100, points=8)


def test_lattice_instance_draws_phases_then_frequencies_from_its_seed():
    from neuralcontrol import Graph, LatticeInstance, critical_coupling

    instance = LatticeInstance(rows=2, cols=3, T=1.0, K_factor=0.5, seed=4, convention="paper", bimodal=True)
    system, theta0, K_star = instance.build()
    gen = torch.Generator().manual_seed(4)
    noise = torch.randn(6, generator=gen, dtype=torch.float64) * 0.2
    omega = torch.randn(6, generator=gen, dtype=torch.float64) * 0.2
    # the lower row to +pi/4; the offsets are float32 (torch.where of two Python floats), as every recorded run drew them
    shift = torch.tensor([1, 1, 1, -1, -1, -1], dtype=torch.float32) * torch.tensor(math.pi / 4, dtype=torch.float32)
    assert torch.equal(theta0, (noise + shift)[None]) and torch.equal(system.omega, omega)
    assert K_star == critical_coupling(Graph.lattice(2, 3), omega, "paper") and system.K == 0.5 * K_star
    assert instance.upper().tolist() == [True] * 3 + [False] * 3 and instance.grid(5)[-1] == 1.0
    with pytest.raises(ValueError, match="convention"):
        LatticeInstance(rows=2, cols=3, T=1.0, K_factor=0.5, seed=4, convention="ours")
    with pytest.raises(ValueError, match="T"):
        LatticeInstance(rows=2, cols=3, T=0.0, K_factor=0.5, seed=4, convention="paper")
