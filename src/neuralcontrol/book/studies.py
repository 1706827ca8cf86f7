"""The book's seed studies: each trained headline result, at the book's own scale, over independent seeds.

Each study names its section's experiment (``neuralcontrol.book.sections.<section>:experiment``, the function the
section's page runs for seed 0 with the section's ``Setup``), the value the book counts, the paper's claim and the
reproduction tolerances of the values CI checks; every parameter of the run is the section's ``Setup``, written
once there. :data:`STUDIES` registers them for :func:`neuralcontrol.run_study` and
``python -m neuralcontrol study NAME``; :mod:`.views` reads their stored records for the book.
"""

from __future__ import annotations

from ..studies import Study
from .results import COVERAGE, NOISY_TRAINING, PAPER_VALUES, STEADY_TRAINING, trained

__all__ = ["STUDIES", "J4_BOUND"]

# what every study's records depend on besides its section (hashed with the experiment function and what it uses
# from its module, see neuralcontrol.Study.code_hash): the training stack
TRAINING = ("training", "controllers", "dynamics", "costs", "_checks")
J4_BOUND = 1e-7  # the paper: "consistently below 1e-7" from 8 layers on


def _experiment(section: str, function: str = "experiment") -> str:
    return f"neuralcontrol.book.sections.{section}:{function}"


def _paper(key: str) -> tuple[float, float]:
    value = PAPER_VALUES[key]
    return float(value.paper), float(value.tolerance)


def _pp_within(values) -> bool:
    prey, prey_tol = _paper("predator_prey.test_prey_ratio")
    predators, predators_tol = _paper("predator_prey.test_predators_ratio")
    return abs(values["test_prey_ratio"] - prey) <= prey_tol and abs(values["test_predators_ratio"] - predators) <= predators_tol


def _mpc_within(values) -> bool:
    return all(abs(values[name] - paper) <= tol for name, (paper, tol) in
               {"J10": _paper("mpc.J10_nodec"), "x1(T)": _paper("mpc.x1_nodec"), "x2(T)": _paper("mpc.x2_nodec")}.items())


def _near(key: str, value: str):
    paper, tolerance = _paper(key)
    return lambda values: abs(values[value] - paper) <= tolerance


def _band(key: str) -> tuple[float, float]:
    paper, tolerance = _paper(key)
    return paper - tolerance, paper + tolerance


#: The book's seed studies, by name.
STUDIES = {study.name: study for study in [
    Study("beverton_holt", _experiment("beverton_holt"), seeds=20, section="beverton_holt",
          depends=("book.sections.beverton_holt", "baselines.pontryagin", *TRAINING),
          headline="gap", within=lambda v: v["gap"] <= 0.01, log=True,
          claim="J1 within 1 % of the optimum (the paper: close to it)",
          check={"gap": trained(0.0, "as the section's relative gap", abs=2e-6), "J1": STEADY_TRAINING},
          scorecard=("beverton_holt.J1_nnc", "beverton_holt.nnc_gap")),
    Study("single_sourcing", _experiment("inventory", "single_sourcing"), seeds=20, section="inventory",
          depends=("book.sections.inventory", "baselines.inventory", "baselines.dual_sourcing_dp", *TRAINING),
          headline="exact_cost", paper=_paper("inventory.single_nnc_cost")[0], band=_band("inventory.single_nnc_cost"),
          within=lambda v: v["bounded"] == 1 and v["gap"] <= 0.01,
          claim="exact cost within 1 % of the optimum 10 (the paper: approaches 10)",
          check={"exact_cost": trained(1e-9, "an exact policy value: a policy that moved is another result")},
          scorecard=("inventory.single_nnc_cost",)),
    Study("dual_sourcing", _experiment("inventory", "dual_sourcing"), seeds=10, section="inventory",
          depends=("book.sections.inventory", "baselines.inventory", "baselines.dual_sourcing_dp", *TRAINING),
          headline="exact_cost", paper=_paper("inventory.dual_nnc")[0], band=_band("inventory.dual_nnc"),
          within=lambda v: v["exact_cost"] <= sum(_paper("inventory.dual_nnc")),
          claim="exact cost at most the paper's 23.13 + 0.05",
          check={"exact_cost": NOISY_TRAINING}, scorecard=("inventory.dual_nnc", "inventory.dual_nnc_simulated")),
    Study("predator_prey", _experiment("predator_prey"), seeds=10, section="predator_prey",
          depends=("book.sections.predator_prey", "baselines.predator_prey", *TRAINING),
          headline="test_predators_ratio", paper=_paper("predator_prey.test_predators_ratio")[0],
          band=_band("predator_prey.test_predators_ratio"), within=_pp_within,
          claim="unseen instances at 1.1 x free prey (± 0.022) and 0.5 x free predators (± 0.01)",
          check={"w1": STEADY_TRAINING, "w2": STEADY_TRAINING, "test_prey_ratio": STEADY_TRAINING,
                 "test_predators_ratio": STEADY_TRAINING},
          scorecard=("predator_prey.w1", "predator_prey.w2", "predator_prey.test_prey", "predator_prey.test_predators",
                     "predator_prey.test_prey_ratio", "predator_prey.test_predators_ratio")),
    Study("block_move", _experiment("block_move"), seeds=10, section="block_move",
          depends=("book.sections.block_move", *TRAINING),
          headline="J4 deep max", paper=J4_BOUND, within=lambda v: v["J4 deep max"] < J4_BOUND, log=True,
          claim="J4 below 1e-7 at every depth from 8 layers on, from Kaiming starts (not the paper's)",
          check={"J4 8x6": STEADY_TRAINING},
          scorecard=("block_move.J4_deep", "block_move.deep_below_bound")),
    Study("microbiome", _experiment("microbiome"), seeds=10, section="microbiome",
          depends=("book.sections.microbiome", *TRAINING),
          headline="J6", paper=_paper("microbiome.best_loss")[0], band=_band("microbiome.best_loss"),
          within=_near("microbiome.best_loss", "J6"), claim="J6 within 0.003 of the paper's 0.061",
          check={"J6": STEADY_TRAINING}, scorecard=("microbiome.best_loss", "microbiome.loss_ratio")),
    Study("kuramoto", _experiment("kuramoto"), seeds=10, section="kuramoto",
          depends=("book.sections.kuramoto", "baselines.adjoint_gradient", *TRAINING),
          headline="energy_ratio", paper=_paper("kuramoto.energy_ratio")[0], band=_band("kuramoto.energy_ratio"),
          within=lambda v: v["reached"] == 1 and abs(v["energy_ratio"] - 1) <= 0.02 and abs(v["order_ratio"] - 1) <= 1e-3,
          claim="one step reaches r(T) = 0.9999, with the NODEC's energy within 2 % of the AGM's",
          check={"energy_ratio": trained(1e-3, "as the section's E_NODEC / E_AGM (bisected learning rates)"),
                 "order_ratio": STEADY_TRAINING},
          scorecard=("kuramoto.energy_ratio", "kuramoto.order_ratio")),
    Study("mpc", _experiment("mpc"), seeds=10, section="mpc", depends=("book.sections.mpc", "baselines.analytic", *TRAINING),
          headline="J10", paper=_paper("mpc.J10_nodec")[0], band=_band("mpc.J10_nodec"), within=_mpc_within,
          claim="J10 within 0.031 of 1.56 and x(T) within 0.005 of (0.39, 0.25)",
          check={"J10": STEADY_TRAINING, "x1(T)": STEADY_TRAINING, "x2(T)": STEADY_TRAINING},
          scorecard=("mpc.J10_nodec", "mpc.x1_nodec", "mpc.x2_nodec")),
    Study("conformal", _experiment("conformal"), seeds=10, section="conformal",
          depends=("book.sections.conformal", "book.sections.mpc", "conformal", "baselines.analytic", *TRAINING),
          headline="coverage", paper=_paper("conformal.coverage")[0], band=_band("conformal.coverage"),
          within=_near("conformal.coverage", "coverage"), claim="coverage within 0.03 of 0.9 (20 calibration sets)",
          check={"coverage": COVERAGE}, scorecard=("conformal.coverage",)),
]}
