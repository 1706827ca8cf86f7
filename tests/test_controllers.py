"""NNC shapes and bounds, output maps, straight-through estimators."""

import pytest
import torch
from torch import nn

import neuralcontrol as nc


def test_open_loop_nnc_shapes_and_schedule():
    model = nc.NNC(2, hidden=(4, 4, 4, 4, 4), time_range=(0, 9))
    assert model(3, torch.zeros(7, 5)).shape == (7, 2)  # broadcast over the batch, state ignored
    assert model.schedule(10).shape == (10, 2)
    assert torch.allclose(model.schedule(10)[3], model(3)[0])
    linears = [m for m in model.net if isinstance(m, nn.Linear)]
    assert [m.out_features for m in linears] == [4, 4, 4, 4, 4, 2]
    assert sum(isinstance(m, nn.ReLU) for m in model.net) == 5


def test_time_range_maps_steps_onto_minus_one_one():
    model = nc.NNC(1, hidden=(), time_range=(0, 9), output_bias=False)
    with torch.no_grad():
        model.net[0].weight.fill_(1.0)
    assert float(model(0).detach()) == -1.0 and float(model(9).detach()) == 1.0 and float(model(4.5).detach()) == 0.0


def test_closed_loop_nnc_uses_the_state():
    model = nc.NNC(1, n_states=3, closed_loop=True, hidden=(8,), activation=nn.CELU)
    x = torch.randn(5, 3)
    assert model(0, x).shape == (5, 1)
    assert torch.equal(model(0, x), model(17, x))  # time does not enter a closed-loop NNC
    assert any(isinstance(m, nn.CELU) for m in model.net)


@pytest.mark.parametrize("output, lower, upper", [(nc.SigmoidBound(0.0, 1.0), 0.0, 1.0), (nc.ClampBound(-2.0, 3.0), -2.0, 3.0)])
def test_bounded_outputs_stay_in_bounds(output, lower, upper):
    model = nc.NNC(1, n_states=1, closed_loop=True, hidden=(4,), output=output)
    with torch.no_grad():
        u = model(0, torch.linspace(-1e4, 1e4, 101).reshape(-1, 1))
    assert float(u.min()) >= lower and float(u.max()) <= upper


def test_bias_init_sets_hidden_biases_only():
    model = nc.NNC(1, hidden=(4, 4), bias_init=0.1)
    linears = [m for m in model.net if isinstance(m, nn.Linear)]
    assert all(torch.all(m.bias == 0.1) for m in linears[:-1])
    assert not torch.all(linears[-1].bias == 0.1)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: nc.NNC(1, closed_loop=True), "n_states"),
        (lambda: nc.NNC(0), "n_controls"),
        (lambda: nc.NNC(1, hidden=(4, 0)), r"hidden\[1\]"),
        (lambda: nc.NNC(1, time_range=(5, 5)), "time_range"),
        (lambda: nc.NNC(1, time_range=(9, 0)), "time_range"),
        (lambda: nc.SigmoidBound(1.0, 0.0), "lower bound"),
        (lambda: nc.ClampBound(0.0, float("nan")), "upper"),
    ],
)
def test_bad_controller_arguments_raise(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_closed_loop_nnc_rejects_wrong_state_shape():
    model = nc.NNC(1, n_states=2, closed_loop=True, hidden=(4,))
    with pytest.raises(ValueError, match="x must have shape"):
        model(0, torch.zeros(3, 5))
    with pytest.raises(ValueError, match="closed-loop"):
        model.schedule(4)


def test_floor_positive_part_forward_and_backward():
    z = torch.tensor([-1.5, -0.2, 0.3, 0.999, 2.7, 5.0], requires_grad=True)
    y = nc.floor_positive_part(z)
    assert y.tolist() == [0.0, 0.0, 0.0, 0.0, 2.0, 5.0]  # floor(max(0, z)), exact integers
    (grad,) = torch.autograd.grad(y.sum(), z)
    assert grad.tolist() == [0.0, 0.0, 1.0, 1.0, 1.0, 1.0]  # d max(0, z)/dz: straight through


def test_floor_positive_part_gradient_through_a_parameter():
    # The paper's u = -floor(max(0, b w)): d u / d w = -b where b w > 0, the real-valued gradient.
    b = torch.tensor([4573.0, 10.0])
    w = torch.tensor(0.0083, requires_grad=True)
    u = -nc.floor_positive_part(b * w)
    assert u.tolist() == [-37.0, -0.0]
    (grad,) = torch.autograd.grad(u.sum(), w)
    assert float(grad) == pytest.approx(-(4573.0 + 10.0))  # both active: b w > 0 for both


def test_round_ste_forward_and_backward():
    z = torch.tensor([-1.6, -0.4, 0.5, 1.5, 2.49], requires_grad=True)
    y = nc.round_ste(z)
    assert y.tolist() == [-2.0, -0.0, 0.0, 2.0, 2.0]  # torch.round: half to even
    (grad,) = torch.autograd.grad((3 * y).sum(), z)
    assert grad.tolist() == [3.0] * 5


def test_ste_modules_match_functions():
    z = torch.randn(10) * 5
    assert torch.equal(nc.FloorPositivePart()(z), nc.floor_positive_part(z))
    assert torch.equal(nc.controllers.RoundSTE()(z), nc.round_ste(z))


def test_bounded_integer_forward_and_backward():
    z = torch.tensor([-50.0, 0.0, 50.0], requires_grad=True)
    y = nc.BoundedInteger(8)(z)
    assert y.tolist() == [0.0, 4.0, 8.0]  # floor(9 sigmoid(z)), capped at 8
    (grad,) = torch.autograd.grad(y.sum(), z)
    assert torch.allclose(grad, 9 * torch.sigmoid(z) * (1 - torch.sigmoid(z)))  # straight through
    with pytest.raises(ValueError, match="upper"):
        nc.BoundedInteger(-1)


def test_state_scale_divides_the_closed_loop_input():
    model = nc.NNC(1, n_states=2, closed_loop=True, hidden=(), state_scale=(2.0, 4.0), output_bias=False)
    with torch.no_grad():
        model.net[0].weight.fill_(1.0)
    assert float(model(0, torch.tensor([[2.0, 8.0]])).detach()) == 1.0 + 2.0
    with pytest.raises(ValueError, match="state_scale"):
        nc.NNC(1, n_states=2, closed_loop=True, state_scale=(1.0, 0.0))


# ----------------------------------------------------------------------------- NNCEnsemble
def test_ensemble_members_compute_what_each_network_computes_alone():
    from torch import nn

    members = []
    for seed in range(3):
        torch.manual_seed(seed)
        members.append(nc.NNC(1, hidden=(4, 3), activation=nn.ReLU, output=nc.SigmoidBound(0, 1),
                              time_range=(0, 9)).double())
    ensemble = nc.NNCEnsemble(members)
    schedule = ensemble.schedule(10)
    assert schedule.shape == (10, 3, 1)
    for e, member in enumerate(members):
        # float64 batched and single products of 4-term sums: equal to rounding
        assert torch.allclose(schedule[:, e], member.schedule(10), rtol=0, atol=1e-15)
        assert torch.allclose(ensemble.member(e).schedule(10), member.schedule(10), rtol=0, atol=0)


def test_a_closed_loop_ensemble_takes_one_batch_per_member():
    from torch import nn

    members = [nc.NNC(2, n_states=3, closed_loop=True, hidden=(5,), activation=nn.Tanh, output_bias=False)
               for _ in range(2)]
    ensemble = nc.NNCEnsemble(members)
    x = torch.randn(2, 7, 3)
    u = ensemble(0, x)
    assert u.shape == (2, 7, 2)
    assert torch.allclose(u[1], members[1](0, x[1]), atol=1e-6)
    with pytest.raises(ValueError, match="shape"):
        ensemble(0, x[0])


def test_an_ensemble_needs_members_of_one_architecture():
    with pytest.raises(ValueError, match="members"):
        nc.NNCEnsemble([])
    with pytest.raises(ValueError, match="architecture"):
        nc.NNCEnsemble([nc.NNC(1, hidden=(4,)), nc.NNC(1, hidden=(5,))])
