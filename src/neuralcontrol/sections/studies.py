"""The book's seed studies: each trained headline result, at the book's own scale, over independent seeds.

Each ``run_...(seed)`` is the section's training with that seed and everything else as the section has it
(the instance, the data the controller is trained on, the evaluation), so the spread over seeds is the spread of
the method. What is the same for every seed (an optimum, a free run, a fitted surrogate) is computed once per
worker process. :data:`STUDIES` registers them for :func:`neuralcontrol.run_study` and
``python -m neuralcontrol study NAME``; :mod:`.study_views` reads their stored records for the book.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import torch

from ..baselines import (beverton_holt_sweep, dual_sourcing_mdp, optimal_base_stock, single_sourcing_policy_cost,
                         solve_average_cost)
from ..dynamics import fit_linear_response
from ..results import COVERAGE, NOISY_TRAINING, PAPER_VALUES, STEADY_TRAINING, trained
from ..studies import Study
from . import beverton_holt as bh
from . import block_move as bm
from . import conformal as cp
from . import inventory as inv
from . import kuramoto as ku
from . import microbiome as mb
from . import mpc
from . import predator_prey as pp

__all__ = ["STUDIES", "late_gain", "DEPTHS", "ONE_LAYER_WIDTHS", "MICROBIOME_EPOCHS", "MICROBIOME_SEED"]

# what every study's records depend on besides its section and its run function (hashed with the helpers and
# constants it uses from this module, see neuralcontrol.Study.code_hash): the training stack
TRAINING = ("training", "controllers", "dynamics", "costs", "_checks")


def late_gain(history: list[float]) -> float:
    """How much the best loss still fell in the second half of training, relative to it: a loss that has
    flattened gives ~0, one still falling gives its last half's share of the progress."""
    h = np.asarray(history, dtype=float)
    best = h.min()
    return float((h[: len(h) // 2].min() - best) / abs(best)) if best else 0.0


def _paper(key: str) -> tuple[float, float]:
    value = PAPER_VALUES[key]
    return float(value.paper), float(value.tolerance)


# --- §2.1 Beverton-Holt ---------------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _bh_optimum() -> float:
    setup = bh.Setup()
    return beverton_holt_sweep(setup.system, setup.x0, setup.T, gamma=setup.gamma, c=setup.c).J


def run_beverton_holt(seed: int) -> dict:
    fit = bh.train_nnc(bh.Setup(), bh.NNCConfig(), seed)
    J_star, J = _bh_optimum(), -fit.best_loss
    return {"gap": (J_star - J) / J_star, "J1": J, "best_epoch": fit.best_epoch, "late_gain": late_gain(fit.history)}


# --- §2.3 single and dual sourcing ----------------------------------------------------------------------------

def run_single_sourcing(seed: int) -> dict:
    setup = inv.SingleSourcingSetup()
    fit = inv.train_nnc(setup, seed)
    model = fit.best_model
    start = model.initial(1).detach()[0].round()
    try:
        cost = single_sourcing_policy_cost(setup.system, setup.demand, model, start)
    except ValueError:  # the learned orders let the inventory grow without bound: no finite long-run cost
        return {"bounded": 0.0, "best_epoch": fit.best_epoch}
    optimum = optimal_base_stock(setup.system, setup.demand).cost
    return {"exact_cost": cost, "gap": (cost - optimum) / optimum, "bounded": 1.0, "best_epoch": fit.best_epoch}


@lru_cache(maxsize=None)
def _dual_optimum() -> float:
    setup = inv.DualSourcingSetup()
    return solve_average_cost(dual_sourcing_mdp(setup.system, setup.demand, max_order=setup.max_order)).average_cost


def run_dual_sourcing(seed: int) -> dict:
    fit = inv.train_nnc(inv.DualSourcingSetup(), seed)  # the kept policy is the one with the lowest exact cost
    optimum = _dual_optimum()
    return {"exact_cost": fit.best_loss, "gap": (fit.best_loss - optimum) / optimum, "best_epoch": fit.best_epoch}


# --- §2.2 predator-prey ABM -----------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _pp_fixed():
    """The section's free run (8 replicas, seed 0), its fitted surrogate A and its targets: fixed for every seed."""
    setup = pp.Setup()
    abm = setup.abm()
    bank, free_counts = pp.free_run(abm, setup.free_steps, replicas=8, seed=0)
    A = fit_linear_response(free_counts, start=300)
    free_mean = pp.steady_state(free_counts, setup.last).mean(0)
    return setup, abm, bank, A, setup.targets(free_mean), free_mean


def run_predator_prey(seed: int) -> dict:
    setup, abm, bank, A, targets, free_mean = _pp_fixed()
    fit, reached = pp.train_removal(abm, bank, A, targets, steps=setup.controlled_steps, last=setup.last, epochs=30,
                                    lr=0.05, w0=(0.005, 0.005), seed=seed)
    w = pp.averaged_w(reached, last=10)
    test = pp.evaluate(setup, abm, {"NNC": w}, instances=50, seed=2025).summary().loc["NNC"]
    return {"w1": w[0], "w2": w[1], "J2_best": fit.best_loss, "test_prey": float(test["prey"]),
            "test_predators": float(test["predators"]), "test_prey_ratio": float(test["prey"]) / float(free_mean[0]),
            "test_predators_ratio": float(test["predators"]) / float(free_mean[1])}


def _pp_within(values) -> bool:
    prey, prey_tol = _paper("predator_prey.test_prey_ratio")
    predators, predators_tol = _paper("predator_prey.test_predators_ratio")
    return abs(values["test_prey_ratio"] - prey) <= prey_tol and abs(values["test_predators_ratio"] - predators) <= predators_tol


# --- §3.1 block move ------------------------------------------------------------------------------------------

DEPTHS = (2, 4, 8, 16, 32)  # hidden layers of 6 ELUs
ONE_LAYER_WIDTHS = (6, 24, 96)
J4_BOUND = 1e-7  # the paper: "consistently below 1e-7" from 8 layers on


@lru_cache(maxsize=None)
def _one_layer_constant(width: int) -> float:
    """The paper's symmetric start (every weight and bias 1e-2) has no randomness: one run serves every seed."""
    setup = bm.Setup()
    return bm.train_nodec(setup, setup.controller(1, width, "ELU", init="constant"), epochs=100, lr=5e-3).best_loss


def run_block_move(seed: int) -> dict:
    """Best J4 of 100 Adam epochs (lr 5e-3) by depth and, for one hidden layer, by width, with Kaiming-uniform
    weights (biases 1e-2) drawn from ``seed``; the one-layer runs also with the paper's constant start."""
    setup = bm.Setup()
    out = {}
    for depth, width in [(d, 6) for d in DEPTHS] + [(1, w) for w in ONE_LAYER_WIDTHS]:
        fit = bm.train_nodec(setup, lambda: setup.controller(depth, width, "ELU", init="kaiming"), epochs=100,
                             lr=5e-3, seed=seed)
        out[f"J4 {depth}x{width}"] = fit.best_loss
    for width in ONE_LAYER_WIDTHS:
        out[f"J4 1x{width} constant"] = _one_layer_constant(width)
    out["J4 deep max"] = max(out[f"J4 {d}x6"] for d in DEPTHS if d >= 8)
    return out


# --- §3.2 microbiome ------------------------------------------------------------------------------------------

MICROBIOME_EPOCHS = 200  # the paper's; the loss has flattened by then (late_gain)
MICROBIOME_SEED = 42  # the section's (the authors' notebook's) seed: study seed s trains with 42 + s


@lru_cache(maxsize=None)
def _microbiome_problem():
    data = mb.load_glv(ic_number=5, cdif_seed=1e-10)
    system = data.system()
    x0 = torch.tensor(data.x0, dtype=torch.float64)[None]
    schedule = mb.Schedule(clindamycin_until=1.0, start=100.0, stop=110.0, end=150.0, points_per_day=10)
    untreated = mb.course(system, x0, None, schedule, mb.SOLVER)
    return system, x0, schedule, untreated


def run_microbiome(seed: int) -> dict:
    """The section's NODEC trained from torch seed ``42 + seed``: seed 0 is the section's own run."""
    system, x0, schedule, untreated = _microbiome_problem()
    fit = mb.train_nodec(system, x0, schedule, untreated, epochs=MICROBIOME_EPOCHS, seed=MICROBIOME_SEED + seed)
    return {"J6": fit.best_loss, "best_epoch": fit.best_epoch, "late_gain": late_gain(fit.history)}


# --- §3.3 Kuramoto --------------------------------------------------------------------------------------------

def run_kuramoto(seed: int) -> dict:
    """The section's 50 x 50 comparison (fixed-step RK4 for both methods), with the NODEC's Kaiming weights drawn
    from ``seed`` and the AGM's random initial control from ``seed + 1`` (seed 0 is the section's own run)."""
    instance = ku.Setup(rows=50, cols=50, T=0.5, K_factor=0.1, seed=1, periodic=False, theta_std=0.2,
                        omega_std=0.2)
    try:
        table = ku.compare_methods(instance, setups=(("NODEC", "rk4"), ("AGM", "rk4")), repeats=1,
                                   nodecs={"NODEC": {"seed": seed}}, agm_seed=seed + 1).table.set_index("method")
    except ValueError:  # no learning rate takes this start to r(T) >= 0.9999 in one gradient step
        return {"reached": 0.0}
    return {"energy_ratio": table.loc["NODEC", "energy"] / table.loc["AGM", "energy"],
            "order_ratio": table.loc["NODEC", "r(T)"] / table.loc["AGM", "r(T)"],
            "lr_nodec": table.loc["NODEC", "lr"], "lr_agm": table.loc["AGM", "lr"], "reached": 1.0}


# --- §4 and §5: the NODEC of the cubic system and its conformal intervals --------------------------------------

MPC_PROBLEM = mpc.Setup(T=2.0, x0=(0.0, 1.0), target=(0.3875, 0.25), points=201, rtol=1e-9, atol=1e-11)


def run_mpc(seed: int) -> dict:
    nodec, _, stage2 = mpc.train_nodec(MPC_PROBLEM, target="terminal", epochs=(200, 200), lr=0.1, seed=seed)
    with torch.no_grad():
        solution = MPC_PROBLEM.solve(nodec)
    return {"J10": mpc.J10(solution), "x1(T)": float(solution.x[-1, 0, 0]), "x2(T)": float(solution.x[-1, 0, 1]),
            "stage2_loss": stage2.best_loss, "late_gain": late_gain(stage2.history)}


def _mpc_within(values) -> bool:
    return all(abs(values[name] - paper) <= tol for name, (paper, tol) in
               {"J10": _paper("mpc.J10_nodec"), "x1(T)": _paper("mpc.x1_nodec"), "x2(T)": _paper("mpc.x2_nodec")}.items())


def run_conformal(seed: int) -> dict:
    """The section's NODEC trained with ``seed``, then its 90 % intervals from 20 calibration sets of 100 paths,
    each scored on 1000 test paths, the noise drawn from ``seed`` too."""
    nodec, _, _ = mpc.train_nodec(MPC_PROBLEM, target="terminal", epochs=(200, 200), lr=0.1, seed=seed)
    generator = torch.Generator().manual_seed(seed)

    def draw(n):
        return cp.noisy_trajectories(nodec, n, T=2.0, steps=200, x0=(0.0, 1.0), sigma0=0.02, sigma=0.1,
                                     generator=generator)

    predictor = draw(100).mean(0)
    draw(100), draw(1000)  # the section's single calibration and test set, drawn before the 20 repetitions
    per_entry, overall, simultaneous = cp.repeated_coverage(predictor, draw, 0.1, repeats=20, calibration=100,
                                                            test=1000)
    return {"coverage": float(overall.mean()), "min_step_coverage": float(per_entry.min()),
            "simultaneous_coverage": float(simultaneous.mean())}


# --- the registry ---------------------------------------------------------------------------------------------

def _near(key: str, value: str):
    paper, tolerance = _paper(key)
    return lambda values: abs(values[value] - paper) <= tolerance


def _band(key: str) -> tuple[float, float]:
    paper, tolerance = _paper(key)
    return paper - tolerance, paper + tolerance


def _block_move_check(seed: int) -> dict:
    setup = bm.Setup()
    fit = bm.train_nodec(setup, lambda: setup.controller(8, 6, "ELU", init="kaiming"), epochs=100, lr=5e-3, seed=seed)
    return {"J4 8x6": fit.best_loss}


#: The book's seed studies, by name.
STUDIES = {study.name: study for study in [
    Study("beverton_holt", run_beverton_holt, seeds=20, section="beverton_holt",
          depends=("sections.beverton_holt", "baselines.pontryagin", *TRAINING),
          headline="gap", within=lambda v: v["gap"] <= 0.01, log=True,
          claim="J1 within 1 % of the optimum (the paper: close to it)",
          check={"gap": trained(0.0, "as beverton_holt.nnc_gap", abs=2e-6), "J1": STEADY_TRAINING},
          scorecard=("beverton_holt.J1_nnc", "beverton_holt.nnc_gap")),
    Study("single_sourcing", run_single_sourcing, seeds=20, section="inventory",
          depends=("sections.inventory", "baselines.inventory", "baselines.dual_sourcing_dp", *TRAINING),
          headline="exact_cost", paper=_paper("inventory.single_nnc_cost")[0], band=_band("inventory.single_nnc_cost"),
          within=lambda v: v["bounded"] == 1 and v["gap"] <= 0.01,
          claim="exact cost within 1 % of the optimum 10 (the paper: approaches 10)",
          check={"exact_cost": trained(1e-9, "an exact policy value: a policy that moved is another result")},
          scorecard=("inventory.single_nnc_cost",)),
    Study("dual_sourcing", run_dual_sourcing, seeds=10, section="inventory",
          depends=("sections.inventory", "baselines.inventory", "baselines.dual_sourcing_dp", *TRAINING),
          headline="exact_cost", paper=_paper("inventory.dual_nnc")[0], band=_band("inventory.dual_nnc"),
          within=lambda v: v["exact_cost"] <= sum(_paper("inventory.dual_nnc")),
          claim="exact cost at most the paper's 23.13 + 0.05",
          check={"exact_cost": NOISY_TRAINING}, scorecard=("inventory.dual_nnc", "inventory.dual_nnc_simulated")),
    Study("predator_prey", run_predator_prey, seeds=10, section="predator_prey",
          depends=("sections.predator_prey", "baselines.predator_prey", *TRAINING),
          headline="test_predators_ratio", paper=_paper("predator_prey.test_predators_ratio")[0],
          band=_band("predator_prey.test_predators_ratio"), within=_pp_within,
          claim="unseen instances at 1.1 x free prey (± 0.022) and 0.5 x free predators (± 0.01)",
          check={"w1": STEADY_TRAINING, "w2": STEADY_TRAINING, "test_prey_ratio": STEADY_TRAINING,
                 "test_predators_ratio": STEADY_TRAINING},
          scorecard=("predator_prey.w1", "predator_prey.w2", "predator_prey.test_prey", "predator_prey.test_predators",
                     "predator_prey.test_prey_ratio", "predator_prey.test_predators_ratio")),
    Study("block_move", run_block_move, seeds=10, section="block_move",
          depends=("sections.block_move", *TRAINING),
          headline="J4 deep max", paper=J4_BOUND, within=lambda v: v["J4 deep max"] < J4_BOUND, log=True,
          claim="J4 below 1e-7 at every depth from 8 layers on (Kaiming start)",
          check={"J4 8x6": STEADY_TRAINING}, check_run=_block_move_check,
          scorecard=("block_move.J4_deep", "block_move.deep_below_bound")),
    Study("microbiome", run_microbiome, seeds=10, section="microbiome",
          depends=("sections.microbiome", *TRAINING),
          headline="J6", paper=_paper("microbiome.best_loss")[0], band=_band("microbiome.best_loss"),
          within=_near("microbiome.best_loss", "J6"), claim="J6 within 0.003 of the paper's 0.061",
          check={"J6": STEADY_TRAINING}, scorecard=("microbiome.best_loss", "microbiome.loss_ratio")),
    Study("kuramoto", run_kuramoto, seeds=10, section="kuramoto",
          depends=("sections.kuramoto", "baselines.adjoint_gradient", *TRAINING),
          headline="energy_ratio", paper=_paper("kuramoto.energy_ratio")[0], band=_band("kuramoto.energy_ratio"),
          within=lambda v: v["reached"] == 1 and abs(v["energy_ratio"] - 1) <= 0.02 and abs(v["order_ratio"] - 1) <= 1e-3,
          claim="one step reaches r(T) = 0.9999, with the NODEC's energy within 2 % of the AGM's",
          check={"energy_ratio": trained(1e-3, "as kuramoto.energy_ratio (bisected learning rates)"),
                 "order_ratio": STEADY_TRAINING},
          scorecard=("kuramoto.energy_ratio", "kuramoto.order_ratio")),
    Study("mpc", run_mpc, seeds=10, section="mpc", depends=("sections.mpc", "baselines.analytic", *TRAINING),
          headline="J10", paper=_paper("mpc.J10_nodec")[0], band=_band("mpc.J10_nodec"), within=_mpc_within,
          claim="J10 within 0.031 of 1.56 and x(T) within 0.005 of (0.39, 0.25)",
          check={"J10": STEADY_TRAINING, "x1(T)": STEADY_TRAINING, "x2(T)": STEADY_TRAINING},
          scorecard=("mpc.J10_nodec", "mpc.x1_nodec", "mpc.x2_nodec")),
    Study("conformal", run_conformal, seeds=10, section="conformal",
          depends=("sections.conformal", "sections.mpc", "conformal", *TRAINING),
          headline="coverage", paper=_paper("conformal.coverage")[0], band=_band("conformal.coverage"),
          within=_near("conformal.coverage", "coverage"), claim="coverage within 0.03 of 0.9 (20 calibration sets)",
          check={"coverage": COVERAGE}, scorecard=("conformal.coverage",)),
]}
