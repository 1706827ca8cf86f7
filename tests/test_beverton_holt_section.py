"""The Beverton–Holt section's pieces: a learned controller comes close to the optimum from below."""

import torch

import neuralcontrol as nc
from neuralcontrol.sections import beverton_holt as bh


def test_nnc_comes_close_to_the_optimum_and_never_beats_it():
    setup = bh.Setup()
    J_star = nc.beverton_holt_sweep(setup.system, setup.x0, setup.T, gamma=setup.gamma, c=setup.c).J
    fit = bh.train_nnc(setup, bh.NNCConfig(epochs=1500), seed=0)
    J_nnc = -fit.best_loss
    assert J_nnc <= J_star + 1e-12  # above the optimum would be a bug in the cost or the rollout
    assert J_nnc >= 0.99 * J_star  # within 1 % of the optimum, reached well within 1500 epochs


def test_best_constant_harvest_is_below_the_optimum():
    setup = bh.Setup()
    J_star = nc.beverton_holt_sweep(setup.system, setup.x0, setup.T, gamma=setup.gamma, c=setup.c).J
    J_const = bh.best_constant_harvest(setup)
    assert 0 < J_const < J_star


def test_training_runs_on_the_default_device():
    device = nc.default_device()  # CUDA when a GPU is there, else the CPU
    system = nc.BevertonHolt()
    x0 = torch.ones(3, 1, device=device)
    model = nc.NNC(1, hidden=(4, 4), output=nc.SigmoidBound(0, 1), time_range=(0, 4))
    loss = nc.trajectory_loss(system, nc.harvest_benefit(system), x0, 5, maximize=True)
    result = nc.train(model, loss, epochs=5, lr=1e-2, device=device, progress=False)
    assert next(result.best_model.parameters()).device.type == device.type
    assert len(result.history) == 5
