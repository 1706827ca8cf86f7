"""The predator–prey ABM: bookkeeping on tiny grids, removals, the two-node NNC and the surrogate path."""

import math

import numpy as np
import pytest
import torch

import neuralcontrol as nc
from neuralcontrol.dynamics.predator_prey import ENERGY, REPLICA


def tiny(**kwargs):
    """A 1 x 1 torus: every animal always shares the one cell, so who eats what is forced."""
    defaults = dict(initial_prey=1, initial_predators=0, rich_fraction=1.0, prey_reproduce=0.0,
                    predator_reproduce=0.0, regrowth_time=3)
    defaults.update(kwargs)
    return nc.PredatorPreyABM(1, **defaults)


def test_prey_gains_exactly_kappa1_when_it_eats():
    abm = tiny(prey_gain=4.0)
    state = abm.init(1, seed=0)
    state.prey[ENERGY] = 10.0
    abm.step(state)
    assert state.prey[ENERGY].tolist() == [10.0 - 1.0 + 4.0]  # move costs 1, the rich cell gives kappa_1
    assert state.counts()[0].tolist() == [1, 0, 0]


def test_eaten_cell_is_poor_for_exactly_tau_steps():
    tau = 3
    abm = tiny(regrowth_time=tau)
    state = abm.init(1, seed=0)
    state.prey[ENERGY] = 100.0
    energies, rich = [], []
    for _ in range(2 * (tau + 1) + 1):
        rich.append(int(state.counts()[0, 2]))
        abm.step(state)
        energies.append(float(state.prey[ENERGY, 0]))
    # eaten at steps 0, tau + 1, 2 (tau + 1): rich at the start of those steps only
    assert rich == [1, 0, 0, 0, 1, 0, 0, 0, 1]
    gains = [e - p for p, e in zip([100.0] + energies[:-1], energies)]
    assert gains == [3.0, -1.0, -1.0, -1.0, 3.0, -1.0, -1.0, -1.0, 3.0]


def test_predator_gains_kappa2_and_each_predator_eats_one_distinct_prey():
    abm = tiny(initial_prey=3, initial_predators=2, rich_fraction=0.0, predator_gain=20.0)
    state = abm.init(1, seed=1)
    state.prey[ENERGY] = 50.0
    state.predators[ENERGY] = 5.0
    abm.step(state)
    assert state.counts()[0, :2].tolist() == [1, 2]  # two predators ate two distinct prey
    assert state.predators[ENERGY].tolist() == [24.0, 24.0]


def test_only_as_many_predators_eat_as_there_are_prey():
    abm = tiny(initial_prey=1, initial_predators=3, rich_fraction=0.0)
    state = abm.init(1, seed=2)
    state.prey[ENERGY] = 50.0
    state.predators[ENERGY] = 5.0
    abm.step(state)
    assert state.counts()[0, :2].tolist() == [0, 3]
    assert sorted(state.predators[ENERGY].tolist()) == [4.0, 4.0, 24.0]


def test_reproduction_halves_energy_and_conserves_it():
    abm = tiny(rich_fraction=0.0, prey_reproduce=100.0)
    state = abm.init(1, seed=0)
    state.prey[ENERGY] = 9.0
    abm.step(state)
    assert state.prey[ENERGY].tolist() == [4.0, 4.0]  # (9 - 1) split in half between parent and offspring


def test_death_below_zero_energy_and_not_at_zero():
    abm = tiny(initial_prey=2, rich_fraction=0.0)
    state = abm.init(1, seed=0)
    state.prey[ENERGY] = torch.tensor([0.0, 1.0])
    abm.step(state)
    assert state.prey[ENERGY].tolist() == [0.0]  # energy -1 dies, energy 0 lives


def test_the_eating_prey_is_chosen_uniformly():
    # Two prey on one rich cell: the first in a random order eats. 400 seeds; binomial(400, 1/2) has
    # sd 10, so 5 sd around 200 fails a fair choice with probability under 1e-6.
    abm = tiny(initial_prey=2)
    first_ate = 0
    for seed in range(400):
        state = abm.init(1, seed=seed)
        state.prey[ENERGY] = torch.tensor([10.0, 20.0])
        abm.step(state)
        first_ate += int(state.prey[ENERGY, 0] == 13.0)
        assert sorted(state.prey[ENERGY].tolist()) in ([13.0, 19.0], [9.0, 23.0])
    assert abs(first_ate - 200) < 50


def test_bookkeeping_invariants_on_a_small_batch():
    abm = nc.PredatorPreyABM(15, initial_prey=40, initial_predators=20, regrowth_time=5)
    state = abm.init(3, seed=4)
    for _ in range(60):
        abm.step(state)
        counts = state.counts()
        # the rich-cell counter, kept without scanning the grid, equals a scan of the grid
        scan = (state.rich_from.view(3, -1) <= state.t).sum(1)
        assert torch.equal(counts[:, 2], scan)
        assert (state.prey[ENERGY] >= 0).all() and (state.predators[ENERGY] >= 0).all()
        assert (counts >= 0).all()
        for pool in (state.prey, state.predators):
            x, y = abm.positions(pool)
            assert ((x >= 0) & (x < 15) & (y >= 0) & (y < 15)).all()
            assert torch.equal(pool[:2], pool[:2].round())  # positions stay on the fixed-point grid


def test_per_replica_sizes_kept_by_the_step_equal_a_recount():
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=30, regrowth_time=5)
    state = abm.init(3, seed=2)
    for k in range(60):
        removal = torch.tensor([k % 3, 0, 2]) if k % 2 else None
        abm.step(state, removal, removal)
        kept = state.counts()[:, :2]
        for column, pool in enumerate((state.prey, state.predators)):
            assert torch.equal(kept[:, column], torch.bincount(pool[REPLICA].long(), minlength=3))


def test_a_single_realisation_runs_to_the_counts_of_its_states():
    abm = nc.PredatorPreyABM(20, initial_prey=60, initial_predators=30)
    a, b = abm.init(1, seed=3), abm.init(1, seed=3)
    history = [b.counts()]
    for _ in range(40):
        abm.step(b)
        history.append(b.counts())
    assert torch.equal(abm.run(a, 40), torch.stack(history))


@pytest.mark.parametrize("L", [1, 3, 20, 255, 1000])
def test_wrapping_by_a_multiplication_equals_the_float_remainder(L):
    abm = nc.PredatorPreyABM(L)
    scale, extent = abm.position_scale, abm._extent
    a = torch.arange(-scale, int(extent) + 2 * scale, dtype=torch.float64).float()  # every reachable position
    wrapped = a.clone()
    abm._wrap(wrapped)
    assert torch.equal(wrapped, a.remainder(extent))


def test_scratch_grids_refilled_when_their_stamps_run_out_give_the_same_run():
    abm = nc.PredatorPreyABM(10, initial_prey=80, initial_predators=40)
    reference = abm.run(abm.init(2, seed=5), 50)
    state = abm.init(2, seed=5)
    scratch = abm._scratch_for(state)
    scratch.floor = torch.iinfo(torch.int32).min + 50  # the priorities' offsets run out within a step
    scratch.stamp = 250  # and so do the marks' stamps
    assert torch.equal(abm.run(state, 50), reference)


def test_same_seed_same_run_and_select_keeps_a_replica():
    abm = nc.PredatorPreyABM(20, initial_prey=60, initial_predators=30)
    a, b = abm.init(2, seed=7), abm.init(2, seed=7)
    assert torch.equal(abm.run(a, 30), abm.run(b, 30))
    one = a.select([1], seed=0)
    assert torch.equal(one.counts()[0], a.counts()[1])
    assert torch.equal(one.rich_from, a.rich_from.view(2, -1)[1])
    tiled = a.tile(3, seed=0)
    assert torch.equal(tiled.counts(), a.counts().repeat_interleave(3, dim=0))


def test_removal_takes_exact_counts_and_never_more_than_exist():
    abm = nc.PredatorPreyABM(20, initial_prey=50, initial_predators=10, rich_fraction=0.0)
    state = abm.init(3, seed=0)
    state.prey[ENERGY] = 100.0
    state.predators[ENERGY] = 100.0
    before = state.counts()
    state.prey = abm._remove(state.prey, torch.tensor([5, 0, 80]), state)
    after = torch.bincount(state.prey[REPLICA].long(), minlength=3)
    assert after.tolist() == [45, 50, 0]
    abm.step(state, remove_prey=torch.tensor([1, 2, 3]), remove_predators=torch.tensor([10, 11, 0]))
    assert state.counts()[:, 1].tolist()[:2] == [0, 0]


@pytest.mark.parametrize("kwargs, name", [
    (dict(initial_prey=-1), "initial_prey"),
    (dict(initial_predators=-5), "initial_predators"),
    (dict(prey_reproduce=101.0), "prey_reproduce"),
    (dict(predator_reproduce=-1.0), "predator_reproduce"),
    (dict(walk="levy"), "walk"),
    (dict(drift=1.5), "drift"),
    (dict(rich_fraction=1.5), "rich_fraction"),
])
def test_bad_parameters_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        nc.PredatorPreyABM(10, **kwargs)


def test_bad_grid_and_removals_raise():
    with pytest.raises(ValueError, match="L"):
        nc.PredatorPreyABM(0)
    abm = nc.PredatorPreyABM(10, initial_prey=5, initial_predators=5)
    state = abm.init(2, seed=0)
    with pytest.raises(ValueError, match="remove_prey"):
        abm.step(state, remove_prey=torch.tensor([1, -1]))
    with pytest.raises(ValueError, match="remove_predators"):
        abm.step(state, remove_predators=torch.tensor([1, 2, 3]))
    with pytest.raises(ValueError, match="replicas"):
        state.select([2], seed=0)


def test_two_node_control_is_an_integer_forward_and_the_positive_slope_backward():
    x = torch.tensor([[100.0, 50.0]], dtype=torch.float64)
    model = nc.RemovalNNC((0.0123, 0.05))
    u = model(x)
    assert u.tolist() == [[-1.0, -2.0]]  # -floor(1.23), -floor(2.5)
    u.sum().backward()
    # d u / d w = -x where b w > 0; w = theta * scale
    assert torch.allclose(model.theta.grad, -x[0] * model.scale)
    off = nc.RemovalNNC((-0.01, 0.01))
    off(x).sum().backward()
    assert off.theta.grad[0] == 0.0 and off(x)[0, 0] == 0.0
    with pytest.raises(ValueError, match="x"):
        nc.removal_control(torch.ones(3), torch.ones(2))
    with pytest.raises(ValueError, match="w"):
        nc.removal_control(torch.ones(4, 2), torch.ones(3, 2))


def test_fit_linear_response_recovers_a_known_matrix():
    g = torch.Generator().manual_seed(0)
    A = torch.tensor([[0.9, -0.1], [0.05, 0.95]], dtype=torch.float64)
    x = [torch.zeros(4, 2, dtype=torch.float64)]
    for _ in range(5000):
        x.append(x[-1] @ A.T + torch.randn(4, 2, generator=g, dtype=torch.float64))
    fitted = nc.fit_linear_response(torch.stack(x) + 1000.0, start=100)
    # 20 000 transitions: the least-squares error is of order 1 / sqrt(20 000) ~ 0.007
    assert torch.allclose(fitted, A, atol=0.03)


def test_surrogate_gradient_follows_the_linear_response():
    # With A = 0 the reached state depends on w only through the last step's removal: x_T = v_T + A(..)
    # carries no gradient, so dJ/dw = 0; with A = I the gradient is that of summed removals.
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=15)
    state = abm.init(2, seed=0)
    abm.run(state, 5)
    model = nc.RemovalNNC((0.05, 0.05))
    run = nc.controlled_rollout(abm, state.tile(1, seed=1), model, 4, A=torch.eye(2, dtype=torch.float64))
    x = run.x
    loss = x[-1].sum()
    (grad,) = torch.autograd.grad(loss, model.theta)
    # d x_T / d w_i = sum_k d u_k,i / d w_i propagated by I, with u_k,i = -floor(x_k,i w_i) and
    # d u_k,i / d w_i = -x_k,i - w_i d x_k,i / d w_i: the recursion y_{k+1} = (1 - w) y_k - x_k.
    y = torch.zeros(2, 2, dtype=torch.float64)
    for k in range(4):
        y = (1 - 0.05) * y - x[k].detach()
    assert torch.allclose(grad, y.sum(0) * model.scale, rtol=1e-12)
    run0 = nc.controlled_rollout(abm, state.tile(1, seed=1), model, 4)
    assert not run0.x.requires_grad
    assert run0.removed.shape == (4, 2, 2) and (run0.removed >= 0).all()


def test_j2_is_the_squared_miss_of_the_replica_average():
    means = torch.tensor([[10.0, 4.0], [14.0, 8.0]], dtype=torch.float64)  # average (12, 6)
    assert float(nc.j2_loss(means, torch.tensor([11.0, 3.0]))) == 1.0 + 9.0
    batched = torch.stack([means, means + 1])  # one J2 per leading index
    assert nc.j2_loss(batched, torch.tensor([11.0, 3.0])).tolist() == [10.0, 2.0 ** 2 + 4.0 ** 2]
    with pytest.raises(ValueError, match="means must have shape"):
        nc.j2_loss(torch.ones(3), torch.zeros(2))


def test_the_removal_grid_search_fits_the_plane_through_its_points():
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=15)
    bank = abm.init(2, seed=0)
    abm.run(bank, 20)
    targets = torch.tensor([50.0, 10.0], dtype=torch.float64)
    grid = nc.removal_grid_search(abm, bank, [0.0, 0.02], [0.0, 0.05], targets, steps=10, last=5, seed=1)
    assert grid.J.shape == (2, 2) and grid.means.shape == (2, 2, 2)
    assert np.allclose(grid.J, ((grid.means - targets.numpy()) ** 2).sum(-1), rtol=1e-15)
    assert grid.best in [(a, b) for a in (0.0, 0.02) for b in (0.0, 0.05)]
    with pytest.raises(ValueError, match="at least two grid values"):
        nc.removal_grid_search(abm, bank, [0.01], [0.0, 0.05], targets, steps=10, last=5, seed=1)


def test_the_gradient_check_compares_surrogates_with_finite_differences():
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=15)
    bank = abm.init(4, seed=0)
    abm.run(bank, 20)
    targets = torch.tensor([50.0, 10.0], dtype=torch.float64)
    eye = torch.eye(2, dtype=torch.float64)
    check = nc.abm_gradient_check(abm, bank, (0.01, 0.01), {"naive": eye}, targets, steps=8, last=4,
                                  h=(0.005, 0.005), seed=2)
    assert check.finite_differences.shape == (2,) and check.response.shape == (2, 2)
    assert (check.finite_differences_se >= 0).all() and -1 <= check.cosine("naive") <= 1
    with pytest.raises(ValueError, match="h > 0"):
        nc.abm_gradient_check(abm, bank, (0.01, 0.01), {"naive": eye}, targets, steps=8, last=4, h=(0.0, 0.1), seed=2)
    table = check.table()
    assert list(table.index) == ["finite differences", "finite differences (s.e.)", "naive"]
    assert table.loc["finite differences", "dJ2/dw1"] == check.finite_differences[0]
    assert table.loc["naive", "dJ2/dw2"] == check.surrogate["naive"][1]
    assert math.isnan(table.loc["finite differences (s.e.)", "cosine with finite differences"])
    assert table.loc["naive", "cosine with finite differences"] == check.cosine("naive")
    assert table.attrs["response"].loc["d/dw2", "predators"] == check.response[1, 1]


def test_free_run_is_init_then_run():
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=15)
    state, counts = abm.free_run(12, replicas=3, seed=4)
    by_hand = abm.init(3, seed=4)
    assert torch.equal(counts, abm.run(by_hand, 12)) and counts.shape == (13, 3, 3)
    assert torch.equal(state.counts(), by_hand.counts()) and state.t == by_hand.t == 12


def test_evaluate_removal_runs_every_controller_from_the_same_onset_under_one_seed():
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=15)
    onset, free_counts = abm.free_run(10, replicas=3, seed=0)
    evaluation = nc.evaluate_removal(abm, onset, free_counts, {"none": (0.0, 0.0), "w": (0.05, 0.1)}, steps=6,
                                     last=3, seed=7)
    # no removal is the free ABM continued from the onset states under the same seed
    free = abm.run(onset.tile(1, seed=7), 6)
    assert torch.equal(evaluation.controlled["none"], free)
    assert np.array_equal(evaluation.reached["none"], free[-3:, :, :2].double().mean(0).numpy())
    assert (evaluation.removed["none"] == 0).all() and (evaluation.removed["w"] >= 0).all()
    # removal_control removes floor(b w1) prey and floor(c w2) predators: the mean over the last steps
    counts = evaluation.controlled["w"]
    expected = torch.stack([(counts[-4:-1, :, 0] * 0.05).floor(), (counts[-4:-1, :, 1] * 0.1).floor()], -1)
    assert np.array_equal(evaluation.removed["w"], expected.double().mean(0).numpy())
    whole = evaluation.realisation("w", 1)
    assert whole.shape == (17, 3) and np.array_equal(whole[:11], free_counts[:, 1].numpy())
    summary = evaluation.summary()
    assert list(summary.index) == ["none", "w"]
    assert summary.loc["w", "prey"] == evaluation.reached["w"][:, 0].mean()
    with pytest.raises(ValueError, match="last"):
        nc.evaluate_removal(abm, onset, free_counts, {"w": (0.1, 0.1)}, steps=3, last=4, seed=0)


def test_removal_loss_is_j2_of_the_bank_forked_under_the_epoch_seed():
    # The loss by hand, from the ABM's step alone: fork the bank under seed 10_000 * seed + epoch, remove
    # floor(b w1) prey and floor(c w2) predators before each step, average each replica's last counts, then
    # J2 of the replica average.
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=15)
    bank = abm.init(3, seed=0)
    abm.run(bank, 10)
    targets = torch.tensor([40.0, 8.0], dtype=torch.float64)
    model = nc.RemovalNNC((0.04, 0.09))
    loss = nc.RemovalLoss(abm, bank, torch.eye(2, dtype=torch.float64), targets, steps=6, last=3, seed=2)
    J = loss(model, 4)
    w = model.w.detach().numpy()
    state = bank.tile(1, seed=20_004)
    counts = [state.counts()[:, :2].numpy().astype(float)]
    for _ in range(6):
        removal = np.floor(counts[-1] * w).astype(np.int64)
        abm.step(state, torch.from_numpy(removal[:, 0]), torch.from_numpy(removal[:, 1]))
        counts.append(state.counts()[:, :2].numpy().astype(float))
    reached = np.stack(counts)[-3:].mean(0).mean(0)  # steps 4..6, then the replicas
    assert float(J.detach()) == pytest.approx(((reached - targets.numpy()) ** 2).sum(), rel=1e-12)
    assert J.requires_grad
    assert loss.reached[4] == pytest.approx((*reached, *w), rel=1e-12)
    record = loss.record(5)
    assert record[4] == loss.reached[4] and all(math.isnan(v) for v in record[0])  # epochs 0..3 never ran
    bad = dict(steps=6, last=3, seed=2)
    with pytest.raises(ValueError, match="targets"):
        nc.RemovalLoss(abm, bank, torch.eye(2, dtype=torch.float64), torch.zeros(3), **bad)
    with pytest.raises(ValueError, match="A must"):
        nc.RemovalLoss(abm, bank, torch.eye(3, dtype=torch.float64), targets, **bad)
    with pytest.raises(ValueError, match="last"):
        nc.RemovalLoss(abm, bank, torch.eye(2, dtype=torch.float64), targets, steps=2, last=3, seed=2)
    with pytest.raises(ValueError, match="seed"):
        nc.RemovalLoss(abm, bank, torch.eye(2, dtype=torch.float64), targets, steps=6, last=3, seed=-1)


def test_averaged_w_is_the_mean_w_of_the_last_epochs():
    reached = [(0.0, 0.0, 1.0, 10.0), (9.0, 9.0, 2.0, 20.0), (9.0, 9.0, 3.0, 30.0), (9.0, 9.0, 5.0, 60.0)]
    assert nc.averaged_w(reached, 2) == (4.0, 45.0)
    assert nc.averaged_w(reached, 4) == (2.75, 30.0)
    for last in (0, 5, 2.0):
        with pytest.raises(ValueError, match="last"):
            nc.averaged_w(reached, last)
    with pytest.raises(ValueError, match="no w"):
        nc.averaged_w([(math.nan,) * 4] + reached, 5)
    with pytest.raises(ValueError, match="reached"):
        nc.averaged_w([(1.0, 2.0)], 1)
