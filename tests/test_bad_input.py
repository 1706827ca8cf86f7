"""Bad input fails at once with a ValueError that names the argument, before any work is done."""

import math

import pytest
import torch
from torch import nn

import neuralcontrol as nc


def test_a_running_cost_of_the_wrong_shape_is_refused():
    # (batch, 1) against J's (batch,) would broadcast into a (batch, batch) J
    system = nc.BevertonHolt()
    x, u = nc.rollout(system, torch.ones(3, 1), 4, u=torch.full((4, 3, 1), 0.5))
    cost = nc.FiniteHorizonCost(running=lambda x, u, k: x * u)
    with pytest.raises(ValueError, match=r"running cost must return shape \(3,\), got \(3, 1\)"):
        cost(x, u)
    terminal = nc.FiniteHorizonCost(terminal=lambda x: x)
    with pytest.raises(ValueError, match=r"terminal cost must return shape \(3,\)"):
        terminal(x, u)
    vectorized = nc.FiniteHorizonCost(running=lambda x, u, k: (x * u)[..., 0].sum(0), vectorized=True)
    with pytest.raises(ValueError, match=r"running \(vectorized\) cost must return shape \(4, 3\)"):
        vectorized(x, u)


@pytest.mark.parametrize("device, match", [("gpu", "device must be a torch device"),
                                           ("cuda:7", "device='cuda:7'")])
def test_an_unknown_or_absent_device_is_named(device, match):
    if device == "cuda:7" and torch.cuda.device_count() > 7:
        pytest.skip("this machine has a cuda:7")
    calls = []
    with pytest.raises(ValueError, match=match):
        nc.train(nn.Linear(1, 1), lambda m, e: calls.append(e) or m.weight.sum(), epochs=2, lr=0.1,
                 device=device, progress=False)
    assert calls == []
    with pytest.raises(ValueError, match=match):
        nc.PredatorPreyABM(device=device)


def _block_move_args():
    return nc.BlockMove(), torch.tensor([[0.0, 0.0]], dtype=torch.float64), torch.linspace(0, 1, 5, dtype=torch.float64)


@pytest.mark.parametrize("name", ["rtol", "atol"])
@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan])
def test_a_nonpositive_solver_tolerance_is_refused(name, value):
    system, x0, t = _block_move_args()
    with pytest.raises(ValueError, match=name):
        nc.solve(system, lambda t, x: torch.zeros(1, 1, dtype=x.dtype), x0, t, **{name: value})


def test_a_complex_initial_state_is_refused():
    system, x0, t = _block_move_args()
    with pytest.raises(ValueError, match="x0 must be a real floating-point tensor"):
        nc.solve(system, lambda t, x: torch.zeros(1, 1), x0.to(torch.complex128), t)
    with pytest.raises(ValueError, match="x0 must be a real floating-point tensor"):
        nc.rollout(nc.BevertonHolt(), torch.ones(2, 1, dtype=torch.complex64), 3, u=torch.zeros(3, 2, 1))


def test_a_controller_batch_other_than_x0s_is_named():
    system, x0, t = _block_move_args()
    x0 = x0.repeat(3, 1)
    with pytest.raises(ValueError, match=r"controller: returned a control of shape \(2, 1\) for a state batch of 3"):
        nc.solve(system, lambda t, x: torch.zeros(2, 1, dtype=torch.float64), x0, t)


def test_direct_optimum_with_an_infinite_bound_asks_for_a_start():
    system = nc.BevertonHolt()
    with pytest.raises(ValueError, match="u_init"):
        nc.direct_optimum(system, nc.harvest_benefit(system), torch.ones(1, 1), 5, lower=0.0, upper=math.inf,
                          maximize=True)
    with pytest.raises(ValueError, match="u_init must be a finite number in"):
        nc.direct_optimum(system, nc.harvest_benefit(system), torch.ones(1, 1), 5, u_init=2.0, maximize=True)
