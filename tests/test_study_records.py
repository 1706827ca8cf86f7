"""The book's seed studies (neuralcontrol.book.studies) and their committed records: complete, well formed,
never better than the exact optimum, and flagged when older than their code. Seed 0 of every study but one is a
section's own run, which its notebook checks against the record; the block-move study's seed 0 is recomputed here."""

import math

import pytest

import neuralcontrol as nc
from neuralcontrol import book
from neuralcontrol.book.results import PAPER_VALUES
from neuralcontrol.book import views
from neuralcontrol.book.studies import STUDIES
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
    rows = records.to_dict("records")
    assert k == sum(bool(study.within(r)) for r in rows) and n == len(rows) == study.seeds


def test_the_studies_records_come_from_the_current_code():
    # A change to the code a study depends on leaves its records unverified: `make verify-studies` re-runs two
    # seeds of each such study (about half an hour for all) and re-stamps the records when they reproduce.
    stale = stale_studies(STUDIES, views.FOLDER)
    assert not stale, "; ".join(f"{name}: {why}" for name, why in stale.items()) + \
        " -- run `make verify-studies` (python -m neuralcontrol verify)"


def test_no_seed_beats_an_exact_optimum():
    # The optimum is exact (a Pontryagin sweep, a closed form, a DP solved to 1e-9): a learned policy may come
    # close to it, never past it, beyond the optimum's own accuracy.
    # (a seed without a value, such as a single-sourcing policy with no finite long-run cost, beats nothing)
    assert (views.records("beverton_holt")["gap"] >= -1e-9).all()
    assert (views.records("single_sourcing")["gap"].dropna() >= -1e-12).all()
    assert (views.records("dual_sourcing")["gap"] >= -1e-9).all()


def test_a_book_run_that_moved_fails_its_check():
    stored = views.records("mpc").set_index("seed").loc[0]
    values = {key: float(stored[key]) for key in ("J10", "x1(T)", "x2(T)", "stage2_loss")}
    assert views.check_book_run("mpc", values).endswith("matches its stored record in\n  J10, x1(T), x2(T)")
    with pytest.raises(AssertionError, match="x2\\(T\\) = .* does not reproduce"):
        views.check_book_run("mpc", dict(values, **{"x2(T)": values["x2(T)"] * (1 + 1e-4)}))
    # a value the study does not check may move (another CPU's stage-2 loss)
    views.check_book_run("mpc", dict(values, stage2_loss=0.0))
    with pytest.raises(ValueError, match="no value \\['x1\\(T\\)', 'x2\\(T\\)'\\]"):
        views.check_book_run("mpc", {"J10": values["J10"]})
    with pytest.raises(ValueError, match="name must be one of"):
        views.records("no_such_study")


def test_late_gain_is_zero_for_a_flat_loss_and_the_second_half_share_otherwise():
    assert nc.late_gain([3.0, 1.0, 1.0, 1.0]) == 0.0
    assert math.isclose(nc.late_gain([4.0, 2.0, 1.5, 1.0]), 1.0)  # the best of the first half 2, overall 1


@pytest.mark.parametrize("lead_time, level", [(0, 3), (0, 4), (0, 7), (2, 10), (2, 12)])
def test_the_exact_single_sourcing_cost_of_a_base_stock_policy_is_its_closed_form(lead_time, level):
    from neuralcontrol.book.sections.inventory import SingleSourcingSetup

    setup = SingleSourcingSetup(lead_time=lead_time)
    policy = nc.BaseStockPolicy(setup.system, level)
    exact = nc.single_sourcing_policy_cost(setup.system, setup.demand, policy, [0] * setup.system.n_states)
    # a linear solve on the chain against a sum over the pmf: the same number up to rounding
    assert math.isclose(exact, nc.base_stock_cost(setup.system, setup.demand, level), rel_tol=1e-12)


def test_single_sourcing_policy_cost_refuses_bad_input():
    from neuralcontrol.book.sections.inventory import DualSourcingSetup, SingleSourcingSetup

    setup = SingleSourcingSetup()
    policy = nc.BaseStockPolicy(setup.system, 4)
    with pytest.raises(ValueError, match="initial_state"):
        nc.single_sourcing_policy_cost(setup.system, setup.demand, policy, [0, 0])
    with pytest.raises(ValueError, match="initial_state"):
        nc.single_sourcing_policy_cost(setup.system, setup.demand, policy, [0.5])
    with pytest.raises(ValueError, match="system"):
        nc.single_sourcing_policy_cost(DualSourcingSetup().system, setup.demand, policy, [0])
    # orders of 1 against a mean demand of 2: the backlog drifts down, named before the state limit is reached
    with pytest.raises(ValueError, match="orders do not rise as the inventory position falls"):
        nc.single_sourcing_policy_cost(setup.system, setup.demand, lambda k, x: x[:, :1] * 0 + 1, [0],
                                       max_states=50)
    # the base-stock policy at level 4 reaches the five stock levels 0..4: more than a limit of 3
    with pytest.raises(ValueError, match="max_states=3"):
        nc.single_sourcing_policy_cost(setup.system, setup.demand, policy, [0], max_states=3)


def test_plot_seed_values_needs_one_flag_per_value():
    with pytest.raises(ValueError, match="within"):
        book.style.plot_seed_values([1.0, 2.0], [True], label="x")
