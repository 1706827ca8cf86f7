"""Each section module on small cases: its instance builds, its experiment glue runs and returns what its
notebook reads, and what it computes agrees with the library it assembles."""

import math

import numpy as np
import pandas as pd
import pytest
import torch

import neuralcontrol as nc
from neuralcontrol.book.sections import block_move as bm
from neuralcontrol.book.sections import conformal as cf
from neuralcontrol.book.sections import inventory as inv
from neuralcontrol.book.sections import kuramoto as ku
from neuralcontrol.book.sections import microbiome as mb
from neuralcontrol.book.sections import mpc
from neuralcontrol.book.sections import predator_prey as pp


# ----------------------------------------------------------------------------- §2.2 predator–prey
def small_pp():
    return pp.Setup(L=15, initial_prey=60, initial_predators=15, free_steps=20, controlled_steps=10, last=5,
                    train_replicas=2, fit_start=5, epochs=3, average_last=2, test_instances=2, test_seed=5)


def test_predator_prey_free_run_steady_state_and_rules():
    setup = small_pp()
    state, counts = setup.abm().free_run(setup.free_steps, replicas=3, seed=0)
    assert counts.shape == (21, 3, 3) and state.replicas == 3
    means = pp.steady_state(counts, setup.last)
    assert torch.equal(means, counts[-5:, :, :2].double().mean(0))
    rules = pp.rule_comparison(setup, {"base": {}, "lattice": {"walk": "lattice"}}, replicas=2, seed=1)
    assert list(rules.index) == ["base", "lattice"] and (rules["fewest predators"] >= 0).all()
    targets = setup.targets(means.mean(0))
    assert targets.tolist() == pytest.approx([1.1 * float(means[:, 0].mean()), 0.5 * float(means[:, 1].mean())])


def test_predator_prey_experiment_trains_tests_and_returns_the_study_values():
    setup = small_pp()
    run = pp.experiment(0, setup)
    free = pp.calibration(setup)
    assert pp.calibration(setup) is free and pp.unseen_instances(setup) is pp.unseen_instances(setup)  # once per setup
    assert torch.equal(free.free_mean, pp.steady_state(free.free_counts, setup.last).mean(0))
    assert torch.equal(free.targets, setup.targets(free.free_mean))
    assert len(run.fit.history) == len(run.reached) == setup.epochs and run.reached[0][2:] == pytest.approx(setup.w0)
    assert run.w == nc.averaged_w(run.reached, setup.average_last)
    values = run.values()
    assert list(values) == ["w1", "w2", "J2_best", "test_prey", "test_predators", "test_prey_ratio",
                            "test_predators_ratio"]
    assert values["test_prey_ratio"] == values["test_prey"] / float(free.free_mean[0])
    assert pp.experiment(0, setup).values() == values  # a seed is its run
    # another controller from the same unseen onset states leaves the trained one's test as it was
    evaluation = pp.evaluate(setup, {"trained NNC": run.w, "w": (0.01, 0.01)})
    assert np.array_equal(evaluation.reached["trained NNC"], run.evaluation.reached["trained NNC"])
    assert evaluation.realisation("w").shape == (31, 3) and list(evaluation.summary().index) == ["trained NNC", "w"]


def test_predator_prey_learning_rate_decays_along_a_cosine_to_its_floor():
    setup = pp.Setup()
    schedule = nc.cosine_schedule(setup.epochs, setup.lr_floor)
    factors = [schedule(e) for e in range(setup.epochs + 1)]
    # the book's schedule, written out: every seed's recorded training ran with exactly these factors
    assert factors == [0.1 + 0.45 * (1 + math.cos(math.pi * e / 30)) for e in range(31)]
    assert factors[0] == 1.0 and factors[-1] == pytest.approx(setup.lr_floor, abs=1e-15)


# ----------------------------------------------------------------------------- §2.3 inventory
def test_inventory_single_sourcing_trains_and_tabulates_its_policy():
    setup = inv.SingleSourcingSetup(periods=10, paths=8, epochs=5)
    fit = inv.train_nnc(setup, seed=0)
    assert len(fit.history) == 5 and isinstance(fit.best_model, nc.InventoryNNC)
    table = inv.policy_table(fit.best_model, setup.system, range(-2, 3), level=4)
    assert list(table.index) == [-2, -1, 0, 1, 2] and table["base-stock order"].tolist() == [6, 5, 4, 3, 2]


def test_inventory_single_sourcing_experiment_values_its_policy_exactly():
    setup = inv.SingleSourcingSetup(periods=10, paths=8, epochs=5)
    run = inv.single_sourcing(1, setup)
    # the same seed trained again by hand and valued as the seed study valued it: the same numbers, bit for bit
    fit = inv.train_nnc(setup, seed=1)
    assert fit.history == run.fit.history and fit.best_epoch == run.fit.best_epoch
    start = fit.best_model.initial(1).detach()[0].round()
    assert torch.equal(start, run.start)
    optimum = nc.optimal_base_stock(setup.system, setup.demand).cost
    try:
        cost = nc.single_sourcing_policy_cost(setup.system, setup.demand, fit.best_model, start)
    except ValueError:
        assert run.values() == {"bounded": 0.0, "best_epoch": fit.best_epoch}
    else:
        assert run.values() == {"exact_cost": cost, "gap": (cost - optimum) / optimum, "bounded": 1.0,
                                "best_epoch": fit.best_epoch}
        assert cost >= optimum - 1e-12  # no policy beats the base-stock optimum
    # an unbounded policy (no finite long-run cost) keeps only the flag and the epoch
    unbounded = inv.SingleSourcingRun(setup, run.fit, run.start, None, optimum)
    assert unbounded.values() == {"bounded": 0.0, "best_epoch": run.fit.best_epoch}
    assert inv.single_sourcing_optimum(setup) is inv.single_sourcing_optimum(setup)  # once per setup


def test_inventory_dual_sourcing_model_starts_at_its_initial_orders():
    setup = inv.DualSourcingSetup()
    model = setup.model()
    x = model.initial(3)
    assert x.shape == (3, setup.system.n_states) and float(x[0, 0].detach()) == setup.initial_inventory
    with torch.no_grad():
        orders = model(0, x)
    # the output biases are set so that the untrained orders round (2.5, 0.5) to whole numbers near them
    assert orders.shape == (3, 2) and torch.equal(orders, orders.round())
    # the book's schedule, written out: every seed's recorded training ran with exactly these factors
    schedule = nc.cosine_schedule(setup.epochs, setup.lr_floor)
    assert [schedule(e) for e in range(setup.epochs + 1)] == [
        0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * e / 4000)) for e in range(4001)]


def test_inventory_dual_sourcing_experiment_keeps_the_exactly_best_policy():
    setup = inv.DualSourcingSetup(hidden=(4,), periods=5, paths=4, epochs=3, validate_every=1)
    run = inv.dual_sourcing(0, setup)
    # every epoch validated by its exact cost, and the kept policy is the lowest of them
    assert [epoch for epoch, _ in run.fit.validation][:3] == [0, 1, 2]
    assert run.fit.best_loss == min(cost for _, cost in run.fit.validation)
    g = nc.solve_average_cost(nc.dual_sourcing_mdp(setup.system, setup.demand, max_order=setup.max_order))
    assert run.optimum == g.average_cost and inv.dual_sourcing_optimum(setup) is inv.dual_sourcing_optimum(setup)
    cost = run.fit.best_loss
    assert run.values() == {"exact_cost": cost, "gap": (cost - g.average_cost) / g.average_cost,
                            "best_epoch": run.fit.best_epoch}
    assert run.fit.best_loss >= g.lower_bound - 1e-9  # no policy beats the DP optimum
    exact = nc.evaluate_policy(setup.mdp(), nc.state_policy(setup.system, run.policy)).average_cost
    assert exact == run.fit.best_loss  # the kept model is the validated one


# ----------------------------------------------------------------------------- §3.1 block move
def test_block_move_terminal_loss_training_and_sweeps():
    setup = bm.Setup(points=21, epochs=2, depths=(2, 8), widths=(4,), sweep_depths=(2,), activations=("ELU",),
                     mus=(0.0, 1.0))
    solution = setup.solve(lambda t, x: torch.ones(x.shape[0], 1, dtype=x.dtype))  # the optimum u = 1
    assert float(nc.terminal_error(solution, setup.target)[0]) < 1e-12  # x(1) = 1, v(1) = 1 up to dopri5's tolerance
    assert float(nc.mechanical_work(solution)[0]) == pytest.approx(1.0, abs=1e-9)
    model = setup.controller(2, 3, "ELU", "constant")
    with torch.no_grad():  # the training loss is J4 of the solution under the model, J5 adds mu W
        s = setup.solve(model)
        J4, W = nc.terminal_error(s, setup.target)[0], nc.mechanical_work(s)[0]
        assert bm.training_loss(setup)(model, 0) == J4
        assert bm.training_loss(setup, mu=0.5)(model, 0) == J4 + 0.5 * W
    fit = bm.train_nodec(setup, model)
    assert len(fit.history) == 2 and fit.best_loss == min(fit.history) and fit.history[0] == J4
    values = bm.experiment(0, setup).values()
    assert list(values) == ["J4 2x6", "J4 8x6", "J4 1x4", "J4 1x4 constant", "J4 deep max"]
    assert values["J4 deep max"] == values["J4 8x6"]  # the one depth from deep_from = 8 on
    assert values["J4 1x4 constant"] == bm.constant_start(setup, 1, 4, "ELU").best_loss
    table = bm.sweep(setup)
    assert table[["hidden layers", "neurons per layer"]].values.tolist() == [[2, 6], [1, 4]]
    mus = bm.mu_sweep(setup)
    assert list(mus.columns) == ["mu", "J4", "W", "max |u - 1|", "best epoch"] and list(mus["mu"]) == [0.0, 1.0]
    with pytest.raises(ValueError, match="bound"):
        setup.controller(1, 6, "ELU", "constant", bound="tanh")


# ----------------------------------------------------------------------------- §3.2 microbiome
def test_microbiome_course_pieces_meet_and_j6_is_the_treatment_cost():
    setup = mb.Setup(schedule=mb.Schedule(clindamycin_until=1.0, start=2.0, stop=3.0, end=4.0, points_per_day=4),
                     rtol=1e-6, atol=1e-9, epochs=2)
    problem = mb.instance(setup)
    system, x0 = problem.system, problem.x0
    pieces = mb.course(system, x0, lambda t: torch.full_like(t, 0.5), setup)
    assert [float(p.t[0]) for p in pieces] == [0.0, 1.0, 2.0, 3.0] and float(pieces[-1].t[-1]) == 4.0
    for before, after in zip(pieces, pieces[1:]):
        assert torch.equal(after.x[0], before.x[-1])
    assert torch.equal(pieces[2].u[:, 0, 1], torch.full((5,), 0.5, dtype=torch.float64))  # the dose of days 2-3
    reused = mb.course(system, x0, lambda t: torch.full_like(t, 0.5), setup, before=pieces[:2])
    assert torch.equal(reused[3].x, pieces[3].x)
    J6 = mb.j6(pieces, setup.mu)
    assert J6 == nc.treatment_cost(pieces[2], pieces[3], species=mb.CDIF, mu=setup.mu)[0]
    whole = nc.stitch(pieces)
    assert whole.t.shape == (4 * 4 + 1,) and whole.x.shape == (17, 1, system.n_states) and whole.u.shape == (17, 1, 2)
    untreated = mb.untreated_course(setup)
    assert float(untreated[2].u[:, 0, 1].abs().max()) == 0.0 and mb.untreated_course(setup) is untreated


def test_microbiome_experiment_trains_from_its_torch_seed_on_j6():
    setup = mb.Setup(schedule=mb.Schedule(clindamycin_until=1.0, start=2.0, stop=3.0, end=4.0, points_per_day=4),
                     rtol=1e-6, atol=1e-9, epochs=2)
    run = mb.experiment(1, setup)
    problem = mb.instance(setup)
    nc.seed_everything(setup.torch_seed + 1)  # as nc.train seeds before it builds the network
    model = setup.controller()
    with torch.no_grad():
        J6 = mb.j6(mb.course(problem.system, problem.x0, lambda t: model(t)[:, 0], setup), setup.mu)
    assert run.fit.history[0] == float(J6) and len(run.fit.history) == 2
    values = run.values()
    assert list(values) == ["J6", "best_epoch", "late_gain"] and values["J6"] == min(run.fit.history)
    assert values["late_gain"] == nc.late_gain(run.fit.history)


# ----------------------------------------------------------------------------- §3.3 Kuramoto
def small_kuramoto(**fields):
    """A 3 x 3 lattice with the section's comparison at a tenth of its steps and pieces."""
    instance = nc.LatticeInstance(rows=3, cols=3, T=0.5, K_factor=0.1, seed=1, convention="reference_code",
                                  theta_std=0.5)  # r(T) = 0.943 uncontrolled
    return ku.Setup(**{"instance": instance, "target_order": 0.95, "steps": 20, "intervals": 10, "lr_tol": 1e-2,
                       "evaluation_steps": 200, "evaluation_points": 11, "repeats": 1, **fields})


def test_kuramoto_setup_and_nodec_training_stop_at_the_target():
    setup = small_kuramoto()
    system, theta0, K_star = setup.instance.build()
    assert theta0.shape == (1, 9) and K_star > 0 and setup.instance.upper().sum() == 4
    run = ku.train_nodec(setup, ku.nodec_controller(hidden=(4,)), lr=1e-3)
    assert len(run.orders) == 2 and len(run.fit.history) == 2  # one step and the forward solve after it
    assert run.evaluations == 2 * 20 * 4  # two RK4 solves of 20 steps, four evaluations each
    reached = ku.train_nodec(setup, ku.nodec_controller(hidden=(4,)), lr=1e-3, target_order=0.5)
    assert len(reached.orders) == 1  # r(T) >= 0.5 at once: stopped before any step
    untrained = ku.nodec_controller(hidden=(4,))
    assert all(torch.equal(a, b) for a, b in zip(reached.model.parameters(), untrained.parameters()))
    ev = ku.evaluate(setup, run.model)
    assert ev.theta.shape == (11, 9) and ev.u.shape == (201,) and 0 <= ev.order <= 1 and ev.energy > 0
    agm = ku.evaluate(setup, ku.train_agm(setup, ku.agm_start(setup, 0), lr=1e-3))
    assert agm.theta.shape == (11, 9) and agm.u.shape == (2 * 10,)


def test_kuramoto_experiment_tunes_both_methods_to_the_same_order():
    setup = small_kuramoto()
    run = ku.experiment(0, setup)
    values = run.values()
    assert list(values) == ["energy_ratio", "order_ratio", "lr_nodec", "lr_agm", "reached"] and values["reached"] == 1
    table = run.table()
    # each method at its smallest sufficient rate, r(T) re-measured on a grid 10 times finer: the same target
    # to the grid's error
    assert np.allclose(table["r(T)"], 0.95, atol=1e-3)
    assert values["energy_ratio"] == table.loc["NODEC", "energy"] / table.loc["AGM", "energy"]
    assert values["lr_agm"] == table.loc["AGM", "lr"] and values["lr_nodec"] == table.loc["NODEC", "lr"]
    # the seeds: the NODEC's weights from the seed, the AGM's start from the seed + 1
    other = ku.experiment(1, setup)
    assert other.lr["NODEC"] != run.lr["NODEC"] and other.lr["AGM"] != run.lr["AGM"]
    assert torch.equal(ku.agm_start(setup, 0), 1 + torch.rand(10, generator=torch.Generator().manual_seed(1),
                                                                dtype=torch.float64))
    # the page's timing of the set-ups keeps the run's learning rates and reproduces its controls
    comparison = ku.compare_methods(setup, run, setups=(("NODEC", "rk4"), ("AGM", "rk4")), reference_net=False)
    timed = comparison.table.set_index("method")
    assert timed.loc["NODEC", "lr"] == run.lr["NODEC"] and timed.loc["AGM", "r(T)"] == table.loc["AGM", "r(T)"]
    assert timed.loc["NODEC", "energy"] == table.loc["NODEC", "energy"]


def test_kuramoto_experiment_without_a_learning_rate_reports_unreached():
    # the start already reaches r(T) >= 0.5, so no smallest rate exists (smallest_lr raises): no value but reached
    run = ku.experiment(0, small_kuramoto(target_order=0.5))
    assert not run.reached and run.values() == {"reached": 0.0}
    with pytest.raises(ValueError, match="run"):
        ku.compare_methods(small_kuramoto(target_order=0.5), run)


# ----------------------------------------------------------------------------- §4 MPC
def test_mpc_j10_of_a_solution_and_of_an_mpc_run():
    setup = mpc.Setup(points=21)
    solution = setup.solve(lambda t, x: torch.ones(x.shape[0], 1, dtype=x.dtype))
    assert mpc.J10(solution) == pytest.approx(4 * setup.T, rel=1e-14)
    table, runs = mpc.mpc_table(setup, mpc.Baseline(dt=0.2, slsqp_horizons=(5,)), "slsqp")
    run = runs[5]
    assert table.loc[0, "J10"] == mpc.mpc_J10(run) == nc.control_effort(run.u[:, 0], dt=0.2)
    assert run.settings["solver"] == "slsqp" and run.settings["horizon"] == 5
    with pytest.raises(ValueError, match="solver"):
        mpc.mpc_table(setup, mpc.Baseline(), "ipopt")
    with pytest.raises(ValueError, match="loss_target"):
        mpc.Setup(loss_target="midway")
    with pytest.raises(ValueError, match="epochs"):
        mpc.Setup(epochs=(200,))
    with pytest.raises(ValueError, match="activation"):
        mpc.Setup(activation="Tanhh")
    other = setup.trajectory_reading()
    assert (other.loss_target, other.epochs) == ("trajectory", (200, 300)) and other.points == setup.points


def test_mpc_experiment_values_are_its_solution_and_its_training():
    setup = mpc.Setup(points=11, rtol=1e-6, atol=1e-8, epochs=(2, 3))
    run = mpc.experiment(1, setup)
    values = run.values()
    assert list(values) == ["J10", "x1(T)", "x2(T)", "stage2_loss", "late_gain"]  # the study's record
    assert len(run.stage1.history) == 2 and len(run.stage2.history) == 3
    x_T = run.solution.x[-1, 0]
    assert (values["x1(T)"], values["x2(T)"]) == (float(x_T[0]), float(x_T[1]))
    assert values["J10"] == mpc.J10(run.solution)
    # the kept NODEC is stage 2's best model: its terminal error in x1 and x2 is the best stage-2 loss (the same
    # solve, with and without gradients: equal up to rounding)
    target = torch.tensor(setup.target, dtype=torch.float64)
    assert values["stage2_loss"] == pytest.approx(float(((x_T - target) ** 2).mean()), rel=1e-12)
    assert values["late_gain"] == nc.late_gain(run.stage2.history)
    # the seed draws the initialisation: the same seed gives the same run, bit for bit
    assert mpc.experiment(1, setup).values() == values


# ----------------------------------------------------------------------------- §5 conformal prediction
def test_conformal_noisy_paths_reduce_to_euler_without_noise():
    control = lambda t, x: torch.full((t.shape[0], 1), -0.5, dtype=torch.float64)  # noqa: E731
    setup = cf.Setup(nodec=mpc.Setup(T=1.0), steps=10, sigma0=0.0, sigma=0.0)
    paths = cf.noisy_trajectories(control, 3, setup, generator=torch.Generator().manual_seed(0))
    x = torch.tensor([[0.0, 1.0]], dtype=torch.float64)
    for k in range(10):
        x = x + torch.cat([x[:, 1:] ** 3, torch.full((1, 1), -0.5, dtype=torch.float64)], dim=1) * 0.1
    assert paths.shape == (3, 11, 2) and np.allclose(paths[:, -1], x.numpy(), rtol=0, atol=1e-15)
    assert np.array_equal(setup.grid(), np.linspace(0.0, 1.0, 11))


def test_conformal_experiment_draws_the_single_sets_before_the_repetitions():
    setup = cf.Setup(nodec=mpc.Setup(points=11, rtol=1e-6, atol=1e-8, epochs=(1, 2)), steps=10, predictor_paths=5,
                     calibration=9, test=7, repeats=2)
    run = cf.experiment(2, setup)
    assert list(run.values()) == ["coverage", "min_step_coverage", "simultaneous_coverage"]  # the study's record
    # replay the draws from the seed: the predictor's paths, the single calibration and test sets, then each
    # repetition's calibration and test sets
    generator = torch.Generator().manual_seed(2)
    draw = lambda n: cf.noisy_trajectories(run.nodec.nodec, n, setup, generator=generator)  # noqa: E731
    predictor = draw(5).mean(0)
    assert np.array_equal(run.predictor, predictor)
    assert np.array_equal(run.calibration, draw(9)) and np.array_equal(run.test, draw(7))
    lower, upper = nc.conformal_intervals(predictor, run.calibration, 0.1)
    assert np.array_equal(run.lower, lower) and np.array_equal(run.upper, upper)
    repetitions = []
    for _ in range(2):
        lower, upper = nc.conformal_intervals(predictor, draw(9), 0.1)
        repetitions.append(nc.coverage(draw(7), lower, upper))
    entries = np.array([entry for entry, _ in repetitions])
    assert np.allclose(run.per_entry, entries.mean(0), rtol=0, atol=1e-15)
    assert np.allclose(run.overall, entries.reshape(2, -1).mean(1), rtol=0, atol=1e-15)
    assert run.values()["simultaneous_coverage"] == pytest.approx(np.mean([whole for _, whole in repetitions]))
    # the NODEC is the MPC section's experiment for the same seed
    assert run.nodec.values() == mpc.experiment(2, setup.nodec).values()


def test_block_move_sweep_plot_draws_each_series_in_order_of_size():
    # a line drawn back from the largest network to the smallest would cross the figure
    rows = [{"activation": a, "hidden layers": d, "neurons per layer": w, "neurons": d * w, "best J4": 1.0 / (d * w)}
            for a in ("ELU", "ReLU") for d, w in [(1, 6), (2, 6), (64, 6), (1, 6), (1, 48), (1, 384)]]
    fig = bm.plot_sweep(pd.DataFrame(rows), bm.Setup(), 1e-7)
    series = {line.get_label(): list(line.get_xdata()) for line in fig.axes[0].lines if "," in line.get_label()}
    assert "$10^{-7}$ (paper)" in [line.get_label() for line in fig.axes[0].lines]
    assert series["ELU, 6 per layer"] == [6, 12, 384] and series["ELU, one layer"] == [6, 48, 384]
    assert all(x == sorted(set(x)) for x in series.values())
