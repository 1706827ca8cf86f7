"""The Beverton–Holt section's pieces: a learned controller comes close to the optimum from below."""

from dataclasses import replace

import pytest
import torch

import neuralcontrol as nc
from neuralcontrol.book.sections import beverton_holt as bh


def test_beverton_holt_nnc_comes_close_to_the_optimum_and_never_beats_it():
    setup = bh.Setup(config=bh.NNCConfig(epochs=1500))
    run = bh.experiment(0, setup)
    J_star = nc.beverton_holt_sweep(setup.system, setup.x0, setup.T, gamma=setup.gamma, c=setup.c).J
    values = run.values()
    assert sorted(values) == ["J1", "best_epoch", "gap", "late_gain"]  # what the seed study records
    assert values["J1"] == -run.fit.best_loss and values["gap"] == (J_star - values["J1"]) / J_star
    assert values["J1"] <= J_star + 1e-12  # above the optimum would be a bug in the cost or the rollout
    assert values["J1"] >= 0.99 * J_star  # within 1 % of the optimum, reached well within 1500 epochs
    # the re-rolled-out best model earns what its training loss said, and the direct optimum agrees with the sweep
    assert run.J_nnc == pytest.approx(values["J1"], rel=1e-12)
    assert run.sweep.J == J_star and abs(run.direct.J - J_star) < 1e-9


def test_beverton_holt_ensemble_gives_each_seed_its_own_run():
    setup = bh.Setup(config=bh.NNCConfig(epochs=20), ensemble_seeds=(0, 1))
    together = bh.best_losses(setup, setup.ensemble_seeds)
    alone = [bh.train_nnc(setup, seed=seed).best_loss for seed in setup.ensemble_seeds]
    assert together == pytest.approx(alone, rel=1e-9)
    assert bh.best_losses(setup, iter(setup.ensemble_seeds)) == together  # any iterable of seeds
    table = bh.initialisation_study(replace(setup, default_config=replace(setup.config, bias_init=None)))
    J_star = bh.optimal_harvest(setup).J
    assert table.loc["ours", 0] == pytest.approx((J_star + alone[0]) / J_star, rel=1e-9)
    assert list(table.index) == ["default", "ours"] and table["seeds within 1%"].between(0, 2).all()


def test_beverton_holt_best_constant_harvest_is_below_the_optimum():
    setup = bh.Setup()
    J_const = bh.best_constant_harvest(setup)
    assert 0 < J_const < bh.optimal_harvest(setup).J


def test_beverton_holt_x0_sweep_solves_each_initial_population():
    setup = bh.Setup(x0s=(1.0, 5.0))
    table, sweeps = bh.x0_sweep(setup)
    assert list(table.index) == [1.0, 5.0] and table.loc[1.0, "J1 sweep"] == bh.optimal_harvest(setup).J
    assert sweeps[5.0].J == nc.beverton_holt_sweep(setup.system, 5.0, setup.T, gamma=setup.gamma, c=setup.c).J


def test_beverton_holt_training_runs_on_the_default_device():
    device = nc.default_device()  # CUDA when a GPU is there, else the CPU
    system = nc.BevertonHolt()
    x0 = torch.ones(3, 1, device=device)
    model = nc.NNC(1, hidden=(4, 4), output=nc.SigmoidBound(0, 1), time_range=(0, 4))
    loss = nc.trajectory_loss(system, nc.harvest_benefit(system), x0, 5, maximize=True)
    result = nc.train(model, loss, epochs=5, lr=1e-2, device=device, progress=False)
    assert next(result.best_model.parameters()).device.type == device.type
    assert len(result.history) == 5
