"""Each section module on small cases: its instance builds, its experiment glue runs and returns what its
notebook reads, and what it computes agrees with the library it assembles."""

import math

import numpy as np
import pandas as pd
import pytest
import torch

import neuralcontrol as nc
from neuralcontrol.sections import block_move as bm
from neuralcontrol.sections import conformal as cf
from neuralcontrol.sections import inventory as inv
from neuralcontrol.sections import kuramoto as ku
from neuralcontrol.sections import microbiome as mb
from neuralcontrol.sections import mpc
from neuralcontrol.sections import predator_prey as pp


# ----------------------------------------------------------------------------- §2.2 predator–prey
def small_pp():
    return pp.Setup(L=15, initial_prey=60, initial_predators=15, free_steps=20, controlled_steps=10, last=5)


def test_predator_prey_free_run_steady_state_and_rules():
    setup = small_pp()
    state, counts = pp.free_run(setup.abm(), setup.free_steps, replicas=3, seed=0)
    assert counts.shape == (21, 3, 3) and state.replicas == 3
    means = pp.steady_state(counts, setup.last)
    assert torch.equal(means, counts[-5:, :, :2].double().mean(0))
    rules = pp.rule_comparison(setup, {"base": {}, "lattice": {"walk": "lattice"}}, replicas=2, seed=1)
    assert list(rules.index) == ["base", "lattice"] and (rules["fewest predators"] >= 0).all()
    targets = setup.targets(means.mean(0))
    assert targets.tolist() == pytest.approx([1.1 * float(means[:, 0].mean()), 0.5 * float(means[:, 1].mean())])


def test_predator_prey_training_evaluation_and_gradient_table():
    setup = small_pp()
    abm = setup.abm()
    bank, counts = pp.free_run(abm, setup.free_steps, replicas=2, seed=0)
    A = nc.fit_linear_response(counts, start=5)
    targets = torch.tensor([50.0, 10.0], dtype=torch.float64)
    fit, reached = pp.train_removal(abm, bank, A, targets, steps=setup.controlled_steps, last=setup.last,
                                    epochs=3, lr=0.05, seed=0)
    assert len(fit.history) == len(reached) == 3
    assert pp.averaged_w(reached, last=2) == pytest.approx(tuple(np.mean([r[2:] for r in reached[-2:]], axis=0)))
    evaluation = pp.evaluate(setup, abm, {"w": (0.01, 0.01)}, instances=2, seed=5)
    assert evaluation.realisation("w").shape == (31, 3) and list(evaluation.summary().index) == ["w"]
    check = nc.abm_gradient_check(abm, bank, (0.01, 0.01), {"naive, A = I": torch.eye(2, dtype=torch.float64)},
                                  targets, steps=5, last=3, h=(0.005, 0.005), seed=1)
    table = pp.gradient_table(check)
    assert list(table.index) == ["finite differences", "finite differences (s.e.)", "naive, A = I"]
    assert math.isnan(table.loc["finite differences (s.e.)", "cosine with finite differences"])
    assert table.loc["naive, A = I", "cosine with finite differences"] == check.cosine("naive, A = I")


# ----------------------------------------------------------------------------- §2.3 inventory
def test_inventory_single_sourcing_trains_and_tabulates_its_policy():
    setup = inv.SingleSourcingSetup(periods=10, paths=8, epochs=5)
    fit = inv.train_nnc(setup, seed=0)
    assert len(fit.history) == 5 and isinstance(fit.best_model, nc.InventoryNNC)
    table = inv.policy_table(fit.best_model, setup.system, range(-2, 3), level=4)
    assert list(table.index) == [-2, -1, 0, 1, 2] and table["base-stock order"].tolist() == [6, 5, 4, 3, 2]


def test_inventory_dual_sourcing_model_starts_at_its_initial_orders():
    setup = inv.DualSourcingSetup()
    model = setup.model()
    x = model.initial(3)
    assert x.shape == (3, setup.system.n_states) and float(x[0, 0].detach()) == setup.initial_inventory
    with torch.no_grad():
        orders = model(0, x)
    # the output biases are set so that the untrained orders round (2.5, 0.5) to whole numbers near them
    assert orders.shape == (3, 2) and torch.equal(orders, orders.round())
    assert setup.lr_lambda(0) == 1.0 and setup.lr_lambda(setup.epochs) == pytest.approx(0.01)


def test_inventory_exact_grid_table_is_sorted_best_first():
    result = nc.cdi_exact_grid(nc.DualSourcing(), nc.DiscreteDemand.uniform(0, 4), [3, 4], [10], [2])
    table = inv.exact_grid_table(result)
    assert list(table.columns) == ["S_e", "S_r", "cap", "exact cost"]
    assert table["exact cost"].is_monotonic_increasing and table.loc[0, "exact cost"] == result.best_cost


# ----------------------------------------------------------------------------- §3.1 block move
def test_block_move_terminal_loss_training_and_sweeps():
    setup = bm.Setup(points=21)
    solution = setup.solve(lambda t, x: torch.ones(x.shape[0], 1, dtype=x.dtype))  # the optimum u = 1
    assert float(bm.terminal_loss(solution, setup)) < 1e-12  # x(1) = 1, v(1) = 1 up to dopri5's tolerance
    assert float(nc.mechanical_work(solution)[0]) == pytest.approx(1.0, abs=1e-9)
    fit = bm.train_nodec(setup, setup.controller(2, 3), epochs=3)
    assert len(fit.history) == 3 and fit.best_loss == min(fit.history)
    table = bm.sweep(setup, depths=[2], widths=[4], activations=("ELU",), epochs=2)
    assert table[["hidden layers", "neurons per layer"]].values.tolist() == [[2, 6], [1, 4]]
    mus = bm.mu_sweep(setup, [0.0, 1.0], epochs=2)
    assert list(mus.columns) == ["mu", "J4", "W", "max |u - 1|", "best epoch"]
    with pytest.raises(ValueError, match="bound"):
        setup.controller(1, bound="tanh")


# ----------------------------------------------------------------------------- §3.2 microbiome
def test_microbiome_course_pieces_meet_and_j6_is_the_treatment_cost():
    setup = mb.load_glv(ic_number=5)
    system, x0 = setup.system(), torch.tensor(setup.x0, dtype=torch.float64)[None]
    schedule = mb.Schedule(clindamycin_until=1.0, start=2.0, stop=3.0, end=4.0, points_per_day=4)
    solver = {"rtol": 1e-6, "atol": 1e-9}
    pieces = mb.course(system, x0, lambda t: torch.full_like(t, 0.5), schedule, solver)
    assert [float(p.t[0]) for p in pieces] == [0.0, 1.0, 2.0, 3.0] and float(pieces[-1].t[-1]) == 4.0
    for before, after in zip(pieces, pieces[1:]):
        assert torch.equal(after.x[0], before.x[-1])
    assert torch.equal(pieces[2].u[:, 0, 1], torch.full((5,), 0.5, dtype=torch.float64))  # the dose of days 2-3
    reused = mb.course(system, x0, lambda t: torch.full_like(t, 0.5), schedule, solver, before=pieces[:2])
    assert torch.equal(reused[3].x, pieces[3].x)
    J6 = mb.j6(pieces, mu=0.01)
    assert J6 == nc.treatment_cost(pieces[2], pieces[3], species=mb.CDIF, mu=0.01)[0]
    t, x, u = mb.stitch(pieces)
    assert t.shape == (4 * 4 + 1,) and x.shape == (17, system.n_states) and u.shape == (17, 2)


# ----------------------------------------------------------------------------- §3.3 Kuramoto
def test_kuramoto_setup_and_nodec_training_stop_at_the_target():
    setup = ku.Setup(rows=3, cols=3, T=0.5, K_factor=0.1, seed=1)
    system, theta0, K_star = setup.build()
    assert theta0.shape == (1, 9) and K_star > 0 and setup.upper().sum() == 4
    run = ku.train_nodec(system, theta0, setup.T, ku.nodec_controller(hidden=(4,)), lr=1e-3, epochs=2,
                         method="rk4", steps=10)
    assert len(run.orders) == 3 and len(run.fit.history) == 3  # two steps and the forward solve after them
    assert run.evaluations == 3 * 10 * 4  # three RK4 solves of 10 steps, four evaluations each
    reached = ku.train_nodec(system, theta0, setup.T, ku.nodec_controller(hidden=(4,)), lr=1e-3, epochs=2,
                             target_order=0.0, method="rk4", steps=10)
    assert len(reached.orders) == 1  # r(T) >= 0 at once: stopped before any step
    untrained = ku.nodec_controller(hidden=(4,))
    assert all(torch.equal(a, b) for a, b in zip(reached.model.parameters(), untrained.parameters()))
    ev = ku.evaluate(system, theta0, setup.T, run.model, steps=100, points=11)
    assert ev.theta.shape == (11, 9) and 0 <= ev.order <= 1 and ev.energy > 0


def test_kuramoto_comparison_tunes_both_methods_to_the_same_order():
    setup = ku.Setup(rows=3, cols=3, T=0.5, K_factor=0.1, seed=1, theta_std=0.5)  # r(T) = 0.943 uncontrolled
    comparison = ku.compare_methods(setup, target_order=0.95, steps=20, intervals=10, repeats=1,
                                    setups=(("NODEC", "rk4"), ("AGM", "rk4")), nodecs={"NODEC": {}}, lr_tol=1e-2)
    table = comparison.table.set_index(["method", "set-up"])
    # each method at its smallest sufficient rate, r(T) re-measured on a grid 10 times finer: the same target
    # to the grid's error
    assert np.allclose(table["r(T)"], 0.95, atol=1e-3)
    assert set(comparison.controls) == {("NODEC", "rk4"), ("AGM", "rk4")}


# ----------------------------------------------------------------------------- §4 MPC
def test_mpc_j10_of_a_solution_and_of_an_mpc_run():
    setup = mpc.Setup(points=21)
    solution = setup.solve(lambda t, x: torch.ones(x.shape[0], 1, dtype=x.dtype))
    assert mpc.J10(solution) == pytest.approx(4 * setup.T, rel=1e-14)
    table, runs = mpc.mpc_table(setup, horizons=(5,), dt=0.2, solver="slsqp")
    run = runs[5]
    assert table.loc[0, "J10"] == mpc.mpc_J10(run) == nc.control_effort(run.u[:, 0], dt=0.2)
    with pytest.raises(ValueError, match="target"):
        mpc.train_nodec(setup, target="midway")


# ----------------------------------------------------------------------------- §5 conformal prediction
def test_conformal_noisy_paths_reduce_to_euler_without_noise():
    control = lambda t, x: torch.full((t.shape[0], 1), -0.5, dtype=torch.float64)  # noqa: E731
    paths = cf.noisy_trajectories(control, 3, T=1.0, steps=10, sigma0=0.0, sigma=0.0,
                                  generator=torch.Generator().manual_seed(0))
    x = torch.tensor([[0.0, 1.0]], dtype=torch.float64)
    for k in range(10):
        x = x + torch.cat([x[:, 1:] ** 3, torch.full((1, 1), -0.5, dtype=torch.float64)], dim=1) * 0.1
    assert paths.shape == (3, 11, 2) and np.allclose(paths[:, -1], x.numpy(), rtol=0, atol=1e-15)
    mean, low, high = cf.binomial_band(100, 0.1, 1000, 10)
    assert low < mean < high and mean == math.ceil(0.9 * 101) / 101
    draw = lambda n: np.random.default_rng(n).normal(size=(n, 4))  # noqa: E731
    per_entry, overall, simultaneous = cf.repeated_coverage(np.zeros(4), draw, 0.1, repeats=3, calibration=50,
                                                            test=200)
    assert per_entry.shape == (4,) and overall.shape == simultaneous.shape == (3,)


def test_block_move_sweep_plot_draws_each_series_in_order_of_size():
    # a line drawn back from the largest network to the smallest would cross the figure
    rows = [{"activation": a, "hidden layers": d, "neurons per layer": w, "neurons": d * w, "best J4": 1.0 / (d * w)}
            for a in ("ELU", "ReLU") for d, w in [(1, 6), (2, 6), (64, 6), (1, 6), (1, 48), (1, 384)]]
    fig = bm.plot_sweep(pd.DataFrame(rows))
    series = {line.get_label(): list(line.get_xdata()) for line in fig.axes[0].lines if "," in line.get_label()}
    assert series["ELU, 6 per layer"] == [6, 12, 384] and series["ELU, one layer"] == [6, 48, 384]
    assert all(x == sorted(set(x)) for x in series.values())
