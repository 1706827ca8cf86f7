"""One seed reproduces a run: every public entry point that takes a seed gives the same result whatever
the generators held before the call (a notebook that ran other cells first, or none)."""

import random

import numpy as np
import pytest
import torch
from torch import nn

import neuralcontrol as nc
from neuralcontrol.book.sections import beverton_holt as bh
from neuralcontrol.book.sections import block_move as bm
from neuralcontrol.book.sections import inventory as inv
from neuralcontrol.book.sections import kuramoto as ku
from neuralcontrol.book.sections import mpc
from neuralcontrol.book.sections import predator_prey as pp


def disturbed(value: int):
    """Put every generator in a state of its own, as earlier cells of a notebook would."""
    random.seed(value)
    np.random.seed(value)
    torch.manual_seed(value)
    torch.rand(value % 7 + 1)


def parameters(model: nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in model.state_dict().values()]


def same(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
    return len(a) == len(b) and all(torch.equal(x, y) for x, y in zip(a, b))


def twice(run):
    """``run()`` after two different disturbances of the generators."""
    disturbed(11)
    first = run()
    disturbed(12345)
    return first, run()


def noisy_loss(model, epoch):
    x = torch.randn(8, 1)  # the training's own random draws
    return ((model(x) - 2 * x) ** 2).mean()


def test_train_with_a_factory_reproduces_initialisation_and_training():
    a, b = twice(lambda: nc.train(lambda: nn.Linear(1, 1), noisy_loss, epochs=5, lr=0.1, seed=3, progress=False))
    assert a.history == b.history and same(parameters(a.model), parameters(b.model))
    c = nc.train(lambda: nn.Linear(1, 1), noisy_loss, epochs=5, lr=0.1, seed=4, progress=False)
    assert c.history != a.history  # the seed matters


def test_train_with_a_built_model_keeps_its_initialisation():
    torch.manual_seed(0)
    model = nn.Linear(1, 1)
    before = parameters(model)
    result = nc.train(model, noisy_loss, epochs=1, lr=1e-9, seed=3, progress=False)
    assert result.history[0] == float(noisy_loss_at(before, seed=3).detach())


def noisy_loss_at(params, seed):
    model = nn.Linear(1, 1)
    with torch.no_grad():
        model.weight.copy_(params[0])
        model.bias.copy_(params[1])
    nc.seed_everything(seed)  # the seed of a built model governs the loss's draws only
    return noisy_loss(model, 0)


def test_train_rejects_what_is_neither_a_model_nor_a_factory():
    with pytest.raises(ValueError, match="model"):
        nc.train(3, noisy_loss, epochs=1, lr=0.1, progress=False)
    with pytest.raises(ValueError, match="model"):
        nc.train(lambda: 3, noisy_loss, epochs=1, lr=0.1, progress=False)


def test_beverton_holt_nnc():
    config = bh.NNCConfig(epochs=20, bias_init=None)  # PyTorch's random initialisation
    a, b = twice(lambda: bh.train_nnc(bh.Setup(config=config), seed=5))
    assert a.history == b.history and same(parameters(a.best_model), parameters(b.best_model))


def test_block_move_with_a_random_initialisation():
    setup = bm.Setup(points=11)
    build = lambda: setup.controller(2, 4, "ELU", init="kaiming", bound="sigmoid")  # noqa: E731
    a, b = twice(lambda: bm.train_nodec(setup, build, epochs=3, lr=0.1, seed=1))
    assert a.history == b.history and same(parameters(a.best_model), parameters(b.best_model))
    tables = twice(lambda: bm.mu_sweep(bm.Setup(points=11, mus=(1e-3,), epochs=2), seed=1))
    assert tables[0].equals(tables[1])


def test_inventory_nnc():
    setup = inv.SingleSourcingSetup(epochs=5, periods=10, paths=8)
    a, b = twice(lambda: inv.train_nnc(setup, seed=2))
    assert a.history == b.history and same(parameters(a.best_model), parameters(b.best_model))


def test_mpc_nodec():
    problem = mpc.Setup(points=11, rtol=1e-6, atol=1e-8, epochs=(2, 2))
    a, b = twice(lambda: mpc.train_nodec(problem, seed=4)[2])
    assert a.history == b.history and same(parameters(a.best_model), parameters(b.best_model))


def test_kuramoto_nodec():
    a, b = twice(lambda: ku.nodec_controller(hidden=(3,), seed=6))
    assert same(parameters(a), parameters(b))


def test_predator_prey_training():
    setup = pp.Setup(L=12, initial_prey=30, initial_predators=10, free_steps=10, controlled_steps=4, last=2,
                     train_replicas=2, fit_start=2, epochs=3, average_last=2, test_instances=2)
    a, b = twice(lambda: pp.experiment(1, setup))
    assert a.fit.history == b.fit.history and a.reached == b.reached and a.values() == b.values()
