"""The book's seed studies (neuralcontrol.sections.studies) and their committed records: complete, well formed,
never better than the exact optimum, and flagged when older than their code. Seed 0 of every study but one is a
section's own run, which its notebook checks against the record; the block-move study's seed 0 is recomputed here."""

import math
import warnings

import pytest

import neuralcontrol as nc
from neuralcontrol.results import PAPER_VALUES
from neuralcontrol.sections import study_views as views
from neuralcontrol.sections.studies import STUDIES, late_gain
from neuralcontrol.studies import stale_studies

ROOT = views.FOLDER.parents[1]


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_every_study_has_its_seeds_stored_and_well_formed(name):
    study = STUDIES[name]
    records = views.records(name)  # raises on a damaged line
    assert list(records["seed"]) == list(range(study.seeds)), "seeds 0..N-1, each once"
    assert study.seeds >= 10
    assert study.headline in records and set(study.check) <= set(records.columns)
    assert (ROOT / "book" / f"{study.section}.ipynb").is_file()
    assert set(study.scorecard) <= set(PAPER_VALUES), "a scorecard key that is not a recorded result"
    k, n = views.within(name)
    assert 0 <= k <= n == study.seeds


def test_the_studies_records_come_from_the_current_code():
    # Flagged, not failed: a change to a study's code needs its seeds rerun (make studies), which takes hours, and
    # the sections' checks of seed 0 already catch a change of result.
    stale = stale_studies(STUDIES, views.FOLDER)
    for name, why in stale.items():
        warnings.warn(f"seed study {name}: {why}; rerun it with: make studies STUDY={name}", stacklevel=1)
    assert set(stale) <= set(STUDIES)


def test_no_seed_beats_an_exact_optimum():
    # The optimum is exact (a Pontryagin sweep, a closed form, a DP solved to 1e-9): a learned policy may come
    # close to it, never past it, beyond the optimum's own accuracy.
    # (a seed without a value, such as a single-sourcing policy with no finite long-run cost, beats nothing)
    assert (views.records("beverton_holt")["gap"] >= -1e-9).all()
    assert (views.records("single_sourcing")["gap"].dropna() >= -1e-12).all()
    assert (views.records("dual_sourcing")["gap"] >= -1e-9).all()


def test_block_move_seed_0_reproduces_its_record():
    study = STUDIES["block_move"]
    new = study.check_run(0)
    stored = views.records("block_move").set_index("seed").loc[0]
    for key, value in new.items():
        assert study.check[key].allows(float(stored[key]), value), (key, value, stored[key])


def test_a_book_run_that_moved_fails_its_check():
    stored = float(views.records("mpc").set_index("seed").loc[0, "J10"])
    assert views.check_book_run("mpc", {"J10": stored}).endswith("matches its stored record in\n  J10")
    with pytest.raises(AssertionError, match="does not reproduce"):
        views.check_book_run("mpc", {"J10": stored * (1 + 1e-4)})
    with pytest.raises(ValueError, match="no reproduction tolerance"):
        views.check_book_run("mpc", {"stage2_loss": 0.0})
    with pytest.raises(ValueError, match="name must be one of"):
        views.records("no_such_study")


def test_late_gain_is_zero_for_a_flat_loss_and_the_second_half_share_otherwise():
    assert late_gain([3.0, 1.0, 1.0, 1.0]) == 0.0
    assert math.isclose(late_gain([4.0, 2.0, 1.5, 1.0]), 1.0)  # the best of the first half 2, overall 1


@pytest.mark.parametrize("lead_time, level", [(0, 3), (0, 4), (0, 7), (2, 10), (2, 12)])
def test_the_exact_single_sourcing_cost_of_a_base_stock_policy_is_its_closed_form(lead_time, level):
    from neuralcontrol.sections.inventory import SingleSourcingSetup

    setup = SingleSourcingSetup(lead_time=lead_time)
    policy = nc.BaseStockPolicy(setup.system, level)
    exact = nc.single_sourcing_policy_cost(setup.system, setup.demand, policy, [0] * setup.system.n_states)
    # a linear solve on the chain against a sum over the pmf: the same number up to rounding
    assert math.isclose(exact, nc.base_stock_cost(setup.system, setup.demand, level), rel_tol=1e-12)


def test_single_sourcing_policy_cost_refuses_bad_input():
    from neuralcontrol.sections.inventory import DualSourcingSetup, SingleSourcingSetup

    setup = SingleSourcingSetup()
    policy = nc.BaseStockPolicy(setup.system, 4)
    with pytest.raises(ValueError, match="initial_state"):
        nc.single_sourcing_policy_cost(setup.system, setup.demand, policy, [0, 0])
    with pytest.raises(ValueError, match="initial_state"):
        nc.single_sourcing_policy_cost(setup.system, setup.demand, policy, [0.5])
    with pytest.raises(ValueError, match="system"):
        nc.single_sourcing_policy_cost(DualSourcingSetup().system, setup.demand, policy, [0])
    with pytest.raises(ValueError, match="max_states"):
        nc.single_sourcing_policy_cost(setup.system, setup.demand, lambda k, x: x[:, :1] * 0 + 1, [0],
                                       max_states=50)


def test_plot_seed_values_needs_one_flag_per_value():
    with pytest.raises(ValueError, match="within"):
        nc.plot_seed_values([1.0, 2.0], [True], label="x")
