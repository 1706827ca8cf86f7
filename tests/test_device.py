"""The library runs where its tensors are: each path once on the CPU, and on a GPU when one is there."""

import pytest
import torch

import neuralcontrol as nc

DEVICES = ["cpu", pytest.param("cuda", marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="no GPU here"))]


@pytest.mark.parametrize("device", DEVICES)
def test_discrete_nnc_trains_on_the_device(device):
    system = nc.BevertonHolt()
    x0 = torch.ones(3, 1, device=device)
    model = nc.NNC(1, hidden=(4, 4), output=nc.SigmoidBound(0, 1), time_range=(0, 4))
    loss = nc.trajectory_loss(system, nc.harvest_benefit(system), x0, 5, maximize=True)
    result = nc.train(model, loss, epochs=3, lr=1e-2, device=device, progress=False)
    assert next(result.best_model.parameters()).device.type == device
    x, u = nc.rollout(system, x0, 5, controller=result.best_model)
    assert x.device.type == device and u.device.type == device and torch.isfinite(x).all()


@pytest.mark.parametrize("device", DEVICES)
def test_nodec_solves_and_backpropagates_on_the_device(device):
    nodec = nc.NODEC(1, hidden=(6, 6), init="constant", init_value=1e-2).to(device=device, dtype=torch.float64)
    x0 = torch.tensor([[0.0, 1.0]], dtype=torch.float64, device=device)
    t = torch.linspace(0, 1, 11, dtype=torch.float64)  # solve moves the grid to x0's device
    solution = nc.solve(nc.BlockMove(), nodec, x0, t, method="rk4", options={"step_size": 0.05})
    assert solution.x.device.type == device
    loss = ((solution.x[-1] - torch.tensor([1.0, 1.0], dtype=torch.float64, device=device)) ** 2).sum()
    loss.backward()
    grads = [p.grad for p in nodec.parameters()]
    assert all(g is not None and g.device.type == device and torch.isfinite(g).all() for g in grads)


@pytest.mark.parametrize("device", DEVICES)
def test_default_device_is_a_gpu_exactly_when_one_is_there(device):
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert nc.default_device().type == expected
