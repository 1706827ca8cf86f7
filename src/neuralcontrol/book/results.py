"""The numbers the paper reports, and the record each notebook writes of its own results.

``PAPER_VALUES`` is the single registry: each entry gives the paper's value, where it appears, the
tolerance within which this book calls it reproduced, and why. A notebook records what it computed
with :class:`Results`, which writes ``results/<notebook>.json`` at the project's root: a list of records with the fields
``key, quantity, paper, value, tolerance, status, where`` (plus ``tolerance_reason`` and ``note``).
The reproduction scorecard is built from those files, never typed.

Status rule (:func:`status_of`): no paper value -> ``"no paper value"``; ``|value - paper| <=
tolerance`` -> ``"reproduced"``; otherwise ``"differs"``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..studies import Reproduction

__all__ = [
    "PaperValue",
    "PAPER_VALUES",
    "Reproduction",
    "ReproductionError",
    "compare_records",
    "read_records",
    "STATUSES",
    "RECORD_FIELDS",
    "status_of",
    "Results",
    "validate_record",
    "load_results",
    "project_root",
]

STATUSES = ("reproduced", "differs", "no paper value")
RESULTS_ENV = "NEURALCONTROL_RESULTS"
COMPARE_ENV = "NEURALCONTROL_COMPARE"  # the notebook gate: compare what is saved with these committed results
STRICT_ENV = "NEURALCONTROL_STRICT"  # "1": compare bit for bit (the machine that recorded the outputs)
RECORD_FIELDS = ("key", "quantity", "paper", "value", "tolerance", "status", "where")


ROUNDING = Reproduction(rel=1e-9, reason="float64 arithmetic (closed form, quadrature, linear solve or an iteration "
                                         "to a fixed tolerance): another CPU changes only its rounding, ~1e-15; "
                                         "1e-9 leaves room for a stopping test taken one iteration apart")
#: An integer, or a choice among grid points: any change is a change of result.
EXACT = Reproduction(abs=0.0, reason="an integer or a grid point: any change is a change of result")
#: A wall time measures the machine, not the method.
WALL_TIME = Reproduction(compared=False, reason="a wall time measures the machine it ran on")


def integrated(rtol: float, reason: str = "") -> Reproduction:
    """An adaptive ODE solution at relative tolerance ``rtol``: another CPU's rounding can change the accepted
    steps, which moves the solution by about the local error the solver allows; 100 rtol bounds that."""
    return Reproduction(rel=100 * rtol, reason=reason or f"an adaptive ODE solve at rtol {rtol:.0e}: another CPU may "
                        f"accept other steps, each within the solver's local error; 100 rtol bounds the change")


def trained(rel: float, reason: str, abs: float = 0.0) -> Reproduction:
    """A result of floating-point training: another CPU's rounding sends it along another path."""
    return Reproduction(rel=rel, abs=abs, reason=reason)


#: Gradient descent on a deterministic loss: a last-bit change of a gradient stays small along the path.
STEADY_TRAINING = trained(1e-6, "gradient descent on a deterministic loss: another CPU's last-bit changes stay small "
                                "along the training path (at most 5e-8 of the value, an AMD CPU's AVX2 kernels against "
                                "this book's AVX-512 ones); 1e-6 leaves room and still catches a changed setting")
#: Training on random demand paths with integer orders, the kept policy chosen among 400 validations.
NOISY_TRAINING = trained(5e-3, "4000 epochs on random paths with integer orders: another CPU's rounding sends training "
                               "along another path, and the kept policy (the best of 400 validated ones) can be another; "
                               "under generic, AVX2 and an AMD CPU's kernels it moved by up to 1.7e-3, so 5e-3")
#: MPC whose horizon problems Adam does not solve to convergence.
ADAM_MPC = trained(1e-2, "50 Adam steps at the paper's learning rate 0.5 per horizon stop before convergence, where "
                         "the last steps oscillate, and a last-bit change moves where each stops: under generic, AVX2 "
                         "and an AMD CPU's kernels the closed loop moved by up to 2.1e-3, so 1e-2")
#: An energy at a learning rate found by bisection: a comparison near the target can flip.
BISECTED = trained(1e-3, "each method's learning rate is bisected to 1e-4 of itself against r(T) >= 0.9999, and "
                         "another CPU's rounding can flip a comparison near the target; the energy grows like the "
                         "rate squared, so it may move by 2e-4 (seen: 9e-7)")
#: A share of points inside intervals computed from simulated noise.
COVERAGE = Reproduction(abs=1e-3, reason="a share of points inside intervals: another CPU's normal draws differ in "
                                         "their last bits, which can move a point on an interval's edge to the other "
                                         "side; 1e-3 is a handful of the thousands of points")


@dataclass(frozen=True)
class PaperValue:
    """One quantity: the paper's number (``None`` where the paper gives none), its paper tolerance, and its
    reproduction tolerance (how far another machine may move this book's value)."""

    quantity: str
    paper: Optional[float]
    where: str
    tolerance: Optional[float] = None
    tolerance_reason: str = ""
    why_differs: str = ""  # shown on the scorecard when the status is "differs"
    reproduction: Optional[Reproduction] = None


def _rounding(decimals: int) -> str:
    return f"the paper prints {decimals} decimal{'s' if decimals != 1 else ''}"


# Each tolerance comes with its reason; the reproduction tolerance says how far another machine may move the value.
#: Every recorded result by key, with the paper's value, where it appears, the quantity, and its paper and
#: reproduction tolerances with their reasons.
PAPER_VALUES: dict[str, PaperValue] = {
    # §2.1 Beverton–Holt: the paper reports no numbers, only Fig. 2.
    "beverton_holt.J1_oc": PaperValue("J1 of the optimal control (Pontryagin sweep), x0 = 1", None, "§2.1, Fig. 2", reproduction=ROUNDING),
    "beverton_holt.J1_direct": PaperValue("J1 of the direct optimum (L-BFGS-B), x0 = 1", None, "§2.1", reproduction=ROUNDING),
    "beverton_holt.J1_nnc": PaperValue("J1 of the NNC (5 x 4 ReLU, open loop), x0 = 1", None, "§2.1, Fig. 2", reproduction=STEADY_TRAINING),
    "beverton_holt.nnc_gap": PaperValue("relative gap (J1_oc - J1_nnc) / J1_oc", None, "§2.1", reproduction=trained(0.0, "the gap is a difference of two J1 near 1.77: the NNC's J1 may move by 1e-6 of itself, so the gap by 2e-6", abs=2e-6)),
    "beverton_holt.sweep_vs_direct": PaperValue("largest difference of the sweep's and the direct method's controls", None, "§2.1", reproduction=Reproduction(abs=1e-6, reason="the distance between two solutions at L-BFGS-B's stopping tolerance: only its bound, 1e-6 (asserted), is a result")),
    # §2.2 predator–prey ABM
    "predator_prey.free_predators": PaperValue("free run: mean predators over the last 100 of 1000 steps", 1896, "§2.2", 0.05 * 1896, "5 %: the ABM's movement rule is unspecified", reproduction=ROUNDING),
    "predator_prey.free_prey": PaperValue("free run: mean prey over the last 100 of 1000 steps", 4159, "§2.2", 0.05 * 4159, "5 %: the ABM's movement rule is unspecified", reproduction=ROUNDING),
    "predator_prey.J2_best": PaperValue("lowest training loss J2 (printed as J1 in the paper)", 74.09, "§2.2", None, "stochastic loss: set by the section", why_differs="a stochastic loss: the paper's is one realisation, this book's averages 8", reproduction=ROUNDING),
    "predator_prey.w1": PaperValue("learned w1 (prey removal)", 0.0083, "§2.2", 0.0005, "half a unit in the paper's 2nd significant digit", why_differs="the movement rule is unstated, and the best w depends on the free steady state, which has fewer prey here (errata)", reproduction=STEADY_TRAINING),
    "predator_prey.w2": PaperValue("learned w2 (predator removal)", 0.0047, "§2.2", 0.0005, "half a unit in the paper's 2nd significant digit", why_differs="the movement rule is unstated, and the best w depends on the free steady state, which has fewer prey here (errata)", reproduction=STEADY_TRAINING),
    "predator_prey.controlled_prey": PaperValue("controlled: mean prey", 4573, "§2.2", None, "set by the section", why_differs="the movement rule is unstated; this model's free steady state has fewer prey (errata)", reproduction=ROUNDING),
    "predator_prey.controlled_predators": PaperValue("controlled: mean predators", 956, "§2.2", None, "set by the section", why_differs="the movement rule is unstated; this model's free steady state has fewer prey (errata)", reproduction=ROUNDING),
    "predator_prey.test_prey": PaperValue("50 unseen instances: mean prey", 4587, "§2.2", 71, "one standard deviation over instances (paper: ±71)", why_differs="the movement rule is unstated; this model's free steady state has fewer prey (errata)", reproduction=ROUNDING),
    "predator_prey.test_predators": PaperValue("50 unseen instances: mean predators", 950, "§2.2", 40, "one standard deviation over instances (paper: ±40)", reproduction=ROUNDING),
    "predator_prey.test_prey_ratio": PaperValue("50 unseen instances: mean prey / free steady state", 4587 / 4159, "§2.2 (4587 / 4159)", 0.022, "2 % of the 1.1 target", reproduction=ROUNDING),
    "predator_prey.test_predators_ratio": PaperValue("50 unseen instances: mean predators / free steady state", 950 / 1896, "§2.2 (950 / 1896)", 0.01, "2 % of the 0.5 target", reproduction=ROUNDING),
    "predator_prey.grid_w1": PaperValue("grid-search optimum w1", 0.0083, "§2.2 (Fonseca et al. 2025)", 0.0005, "half a unit in the paper's 2nd significant digit", why_differs="the grid's arg-min is noisy with 2 realisations per point, on a model with another free steady state", reproduction=EXACT),
    "predator_prey.grid_w2": PaperValue("grid-search optimum w2", 0.0045, "§2.2 (Fonseca et al. 2025)", 0.0005, "half a unit in the paper's 2nd significant digit", why_differs="the grid's arg-min is noisy with 2 realisations per point, on a model with another free steady state", reproduction=EXACT),
    # §2.3 inventory
    "inventory.single_optimal_cost": PaperValue("single sourcing: optimal base-stock cost per period", 10, "§2.3.1", 1e-9, "exact value from the pmf", reproduction=ROUNDING),
    "inventory.single_order_up_to": PaperValue("single sourcing: optimal order-up-to level z*", 4, "§2.3.1", 0, "an integer", reproduction=EXACT),
    "inventory.single_nnc_cost": PaperValue("single sourcing: NNC cost per period (simulated)", 10, "§2.3.1, Fig. 5", 0.1, "1% of the optimum (the paper: the NNC approaches 10)", reproduction=trained(1e-3, "the simulated cost of a learned integer policy on fixed paths: another training path can end at another order on a rarely visited state; 1e-3 is the simulation's standard error")),
    "inventory.dual_cdi_archive_params": PaperValue("dual sourcing: exact cost of the archive's CDI (4, 10, 2)", 23.26, "§2.3.2", 0.05, "the paper's CDI value for these parameters", why_differs="the archive scored (4, 10, 2) on one noisy path; this is its exact long-run cost (the best CDI reproduces 23.26)", reproduction=ROUNDING),
    "inventory.dual_nnc_simulated": PaperValue("dual sourcing: NNC cost per period, 500 paths x 1000 periods", 23.13, "§2.3.2", 0.05, "Monte Carlo estimate in the paper; 2 decimals", reproduction=NOISY_TRAINING),
    "inventory.dual_dp": PaperValue("dual sourcing: optimal cost per period (DP)", 23.07, "§2.3.2", 0.005, _rounding(2), reproduction=ROUNDING),
    "inventory.dual_cdi": PaperValue("dual sourcing: best CDI, exact long-run cost per period", 23.26, "§2.3.2", 0.05, "the paper's is a Monte Carlo estimate on a noisy grid search", reproduction=ROUNDING),
    "inventory.dual_nnc": PaperValue("dual sourcing: NNC, exact long-run cost per period", 23.13, "§2.3.2", 0.05, "Monte Carlo estimate in the paper; 2 decimals", reproduction=NOISY_TRAINING),
    # §3.1 block move
    "block_move.W_star": PaperValue("optimal control energy W*", 1, "§3.1", 1e-9, "exact", reproduction=ROUNDING),
    "block_move.W_nodec": PaperValue("NODEC control energy W", 1, "§3.1", 0.01, "1 % of W*", reproduction=STEADY_TRAINING),
    "block_move.J4_nodec": PaperValue("J4 of the 8 x 6 ELU NODEC (best of 100 epochs)", None, "§3.1, Fig. 9 (a)", reproduction=STEADY_TRAINING),
    "block_move.max_u_error": PaperValue("max |u - u*| of the NODEC on the grid", None, "§3.1, Fig. 9 (a)", reproduction=STEADY_TRAINING),
    "block_move.J4_deep": PaperValue("largest best J4 over the runs with >= 8 hidden layers", None, "§3.1, Fig. 9 (b) (paper: below 1e-7)", reproduction=STEADY_TRAINING),
    "block_move.deep_below_bound": PaperValue("share of runs with >= 8 hidden layers whose best J4 < 1e-7", 1.0, "§3.1, Fig. 9 (b)", 0.0, "the paper: 'consistently' below 1e-7", why_differs="100 epochs at Adam 5e-3 are too few for some of the shallower deep networks to reach 1e-7", reproduction=EXACT),
    "block_move.mu_best": PaperValue("mu with the smallest terminal error in J5", 2e-3, "§3.1", 1e-3, "the sweep picks 2e-3 or its lower neighbour 1e-3", why_differs="here the terminal error falls steadily as mu decreases: no interior minimum", reproduction=EXACT),
    # §3.2 microbiome
    "microbiome.best_loss": PaperValue("lowest training loss J6 of the antibiotic NODEC", 0.061, "§3.2", 0.003, "5%: the initialisation and the loss's quadrature are not the paper's", reproduction=STEADY_TRAINING),
    "microbiome.constant_loss": PaperValue("J6 of a constant unit dose on days 100-110", None, "§3.2 (paper: over ten times the NODEC's)", reproduction=integrated(1e-8)),
    "microbiome.loss_ratio": PaperValue("J6 of the constant dose / J6 of the NODEC", None, "§3.2 (paper: more than 10)", reproduction=STEADY_TRAINING),
    "microbiome.cdif_free_day100": PaperValue("untreated course: C. difficile on day 100", None, "§3.2, Fig. 11 (a)", reproduction=integrated(1e-8)),
    # §3.3 Kuramoto
    "kuramoto.energy_ratio": PaperValue("E_NODEC / E_AGM, n = 2500 (16 x 16 ELU NODEC, both fixed-step RK4)", 1.0045, "§3.3", 0.02, "2 %: each method stops one gradient step from its own initial control", reproduction=BISECTED),
    "kuramoto.order_ratio": PaperValue("r_NODEC(T) / r_AGM(T), n = 2500", 0.9999, "§3.3", 0.001, "1e-3: both reach r(T) = 0.9999 by construction", reproduction=STEADY_TRAINING),
    "kuramoto.energy_ratio_reference_net": PaperValue("E_NODEC / E_AGM with the reference code's 2-neuron NODEC", 1.0045, "§3.3", 0.02, "as the section's E_NODEC / E_AGM", why_differs="the reference code's 2-neuron network gives a nearly constant control after one step (errata)", reproduction=BISECTED),
    "kuramoto.time_agm": PaperValue("AGM wall time (s), reference set-up (dopri5 unaware of the control's jumps)", 74, "§3.3", None, "machine-dependent", why_differs='wall time on another machine', reproduction=WALL_TIME),
    "kuramoto.time_nodec": PaperValue("NODEC wall time (s), adaptive dopri5", 1.03, "§3.3", None, "machine-dependent", why_differs='wall time on another machine', reproduction=WALL_TIME),
    "kuramoto.time_ratio_reference": PaperValue("wall time AGM (reference set-up) / NODEC (dopri5)", 74 / 1.03, "§3.3 (74 s / 1.03 s)", None, "machine- and set-up-dependent: the section's question", why_differs='the ratio comes from the integrator set-up, not the method (errata)', reproduction=WALL_TIME),
    "kuramoto.time_ratio_matched": PaperValue("wall time AGM / NODEC, both fixed-step RK4 with the same steps", None, "§3.3 (not in the paper)", reproduction=WALL_TIME),
    "kuramoto.evaluations_ratio": PaperValue("forward evaluations per AGM run, reference set-up / fixed-step RK4", None, "§3.3 (not in the paper)", reproduction=Reproduction(rel=1e-3, reason="a ratio of counts of evaluations: another CPU's rounding may accept or reject one adaptive step more, about 1 in 8000")),
    "kuramoto.K_star_ratio": PaperValue("K* of the reference code / K* of the paper's formula, n = 2500", None, "§3.3 (errata)", reproduction=ROUNDING),
    "kuramoto.periodic_energy_ratio": PaperValue("E_NODEC / E_AGM on the periodic 50 x 50 lattice", 1.0045, "§3.3 (the paper's lattice)", 0.02, "as the section's E_NODEC / E_AGM", reproduction=BISECTED),
    "kuramoto.fig12_sync_order": PaperValue("Fig. 12 (c): r(T) of the NODEC trained on J8, n = 1024", None, "§3.3, Fig. 12 (c, f)", reproduction=STEADY_TRAINING),
    "kuramoto.fig12_free_order": PaperValue("Fig. 12 (a): r(T) without control (u = 1), n = 1024", None, "§3.3, Fig. 12 (a, d)", reproduction=integrated(1e-7)),
    "kuramoto.fig12_two_phase_ratio": PaperValue("Fig. 12 (b): J9 without control / J9 of the NODEC trained on J9", None, "§3.3, Fig. 12 (b, e)", reproduction=STEADY_TRAINING),
    # §4 MPC
    "mpc.J10_optimal": PaperValue("J10 of the analytic optimum (adaptive quadrature)", 1.55, "§4", 1e-9, "exact", reproduction=ROUNDING),
    "mpc.J10_nodec": PaperValue("J10 of NODEC (two stages on the target state)", 1.56, "§4", 0.031, "2 % of the optimum 1.55", reproduction=STEADY_TRAINING),
    "mpc.x1_nodec": PaperValue("NODEC: x1(T)", 0.39, "§4", 0.005, _rounding(2), reproduction=STEADY_TRAINING),
    "mpc.x2_nodec": PaperValue("NODEC: x2(T)", 0.25, "§4", 0.005, _rounding(2), reproduction=STEADY_TRAINING),
    "mpc.J10_nodec_trajectory": PaperValue("J10 of NODEC trained on the analytic trajectory", None, "§4 (the other reading of the paper)", reproduction=STEADY_TRAINING),
    "mpc.J10_mpc": PaperValue("J10 of MPC (Adam, N_p = 10, dt = 0.05)", 1.73, "§4", None, "MPC's N_p, dt and Adam steps are not in the paper", why_differs="MPC's dt, N_p and solver steps are unstated (errata)", reproduction=ADAM_MPC),
    "mpc.x1_mpc": PaperValue("MPC: x1(T)", 0.38, "§4", None, "MPC's N_p, dt and Adam steps are not in the paper", why_differs="MPC's dt, N_p and solver steps are unstated (errata)", reproduction=ADAM_MPC),
    "mpc.x2_mpc": PaperValue("MPC: x2(T)", 0.29, "§4", None, "MPC's N_p, dt and Adam steps are not in the paper", why_differs="MPC's dt, N_p and solver steps are unstated (errata)", reproduction=ADAM_MPC),
    "mpc.J10_mpc_slsqp": PaperValue("J10 of MPC with each horizon solved by SLSQP (N_p = 10)", None, "§4 (not in the paper)", reproduction=Reproduction(rel=1e-6, reason="SLSQP to its stopping tolerance on each horizon: another CPU may stop one iteration apart")),
    # §5 conformal prediction
    "conformal.coverage": PaperValue("coverage of the 90% intervals, all steps and states, 20 calibration sets", 0.9, "§5", 0.03, "4 standard deviations of a Beta(91, 10) coverage averaged over 20 sets, plus the 1/101 excess", reproduction=COVERAGE),
    "conformal.min_step_coverage": PaperValue("lowest per-step coverage (averaged over the 20 sets)", None, "§5", reproduction=COVERAGE),
    "conformal.simultaneous_coverage": PaperValue("share of test paths inside the bands at every step", None, "§5 (per-step bands do not promise this)", reproduction=COVERAGE),
    "conformal.weighted_coverage": PaperValue("weighted CP on one path: share of steps inside their one-step-ahead interval", None, "§5", reproduction=COVERAGE),
}


def project_root(start: str | os.PathLike | None = None) -> Path:
    """The nearest folder at or above ``start`` (default: the working directory) that holds
    ``_toc.yml``, i.e. the book's root; the working directory itself when there is none."""
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "_toc.yml").is_file():
            return folder
    return here


def status_of(paper: Optional[float], value: float, tolerance: Optional[float]) -> str:
    """``"no paper value"``, ``"reproduced"`` (within ``tolerance``) or ``"differs"``."""
    if paper is None:
        return "no paper value"
    if tolerance is None or not math.isfinite(value):
        return "differs"
    return "reproduced" if abs(value - paper) <= tolerance else "differs"


def validate_record(record: dict) -> None:
    """Raise ``ValueError`` unless ``record`` is well formed and its status follows from its numbers."""
    missing = [name for name in RECORD_FIELDS if name not in record]
    if missing:
        raise ValueError(f"record {record.get('key')!r} lacks the fields {missing}")
    for name in ("paper", "value", "tolerance"):
        v = record[name]
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise ValueError(f"record {record['key']!r}: {name} must be a number or null, got {v!r}")
    if record["value"] is None:
        raise ValueError(f"record {record['key']!r}: value must be a number")
    if record["status"] not in STATUSES:
        raise ValueError(f"record {record['key']!r}: status must be one of {STATUSES}, got {record['status']!r}")
    expected = status_of(record["paper"], record["value"], record["tolerance"])
    if record["status"] != expected:
        raise ValueError(f"record {record['key']!r}: status {record['status']!r} does not follow from "
                         f"paper={record['paper']}, value={record['value']}, tolerance={record['tolerance']} "
                         f"(expected {expected!r})")


class Results:
    """Collects a notebook's results and writes them to ``<directory>/<notebook>.json``.

    ``directory`` defaults to ``$NEURALCONTROL_RESULTS`` if set (``python -m neuralcontrol reproduce`` sets it),
    else ``results/`` under :func:`project_root`, so a notebook in ``book/`` writes
    ``results/<notebook>.json`` at the top of the repository.

    Example::

        results = Results("beverton_holt")
        results.record("beverton_holt.J1_nnc", J_nnc)
        results.save()
    """

    def __init__(self, notebook: str, directory: str | os.PathLike | None = None):
        if not notebook or "/" in notebook or notebook.endswith(".json"):
            raise ValueError(f"notebook must be a bare notebook name like 'beverton_holt', got {notebook!r}")
        self.notebook = notebook
        if directory is None:
            directory = os.environ.get(RESULTS_ENV) or project_root() / "results"
        directory = Path(directory)
        self.path = directory / f"{notebook}.json"
        self.records: list[dict] = []

    def record(self, key: str, value: float, *, note: str = "") -> dict:
        """Record ``value`` (a plain float) for the registry entry ``key``; returns the record."""
        if key not in PAPER_VALUES:
            raise ValueError(f"key {key!r} is not in neuralcontrol.book.results.PAPER_VALUES; add it there first")
        if any(r["key"] == key for r in self.records):
            raise ValueError(f"key {key!r} is already recorded in this notebook")
        value = float(value)
        ref = PAPER_VALUES[key]
        if ref.reproduction is None:
            raise ValueError(f"key {key!r} has no reproduction tolerance in PAPER_VALUES; give it one first")
        rec = {
            "key": key,
            "quantity": ref.quantity,
            "paper": None if ref.paper is None else float(ref.paper),
            "value": value,
            "tolerance": None if ref.tolerance is None else float(ref.tolerance),
            "status": status_of(ref.paper, value, ref.tolerance),
            "where": ref.where,
            "tolerance_reason": ref.tolerance_reason,
            "note": note,
            "notebook": self.notebook,
        }
        validate_record(rec)
        self.records.append(rec)
        return rec

    def table(self, digits: int = 6):
        """The records as a pandas DataFrame, numbers as text with ``digits`` significant digits; shown in a
        notebook with every description whole (pandas would cut them at 50 characters)."""
        import pandas as pd

        class WholeText(pd.DataFrame):
            @property
            def _constructor(self):
                return WholeText

            def _repr_html_(self) -> str:  # the row labels are the records' keys: shown as code
                from .tables import Table
                return Table(pd.DataFrame(self), code_index=True)._repr_html_()

            def __repr__(self) -> str:
                return self.to_string()

        def fmt(v):
            return "—" if v is None else f"{v:.{digits}g}"

        rows = [{"quantity": r["quantity"], "paper": fmt(r["paper"]), "this book": fmt(r["value"]),
                 "tolerance": fmt(r["tolerance"]), "status": r["status"]} for r in self.records]
        return WholeText(rows, index=[r["key"] for r in self.records])

    def save(self) -> Path:
        """Write the JSON file (sorted keys, fixed layout, so reruns give identical files).

        When ``$NEURALCONTROL_COMPARE`` names a folder of committed results (the notebook gate sets it), the
        records are then compared with ``<folder>/<notebook>.json`` by
        :func:`~neuralcontrol.book.results.compare_records`; a report goes to ``reproduction/<notebook>.json``
        beside the written file, and :class:`~neuralcontrol.book.results.ReproductionError` is raised when a value
        left its reproduction tolerance (bit for bit when ``$NEURALCONTROL_STRICT`` is ``1``).
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text(json.dumps(self.records, indent=2, sort_keys=True) + "\n")
        reference = os.environ.get(COMPARE_ENV)
        if reference:
            committed_path = Path(reference) / f"{self.notebook}.json"
            if committed_path.resolve() == self.path.resolve():
                raise ValueError(f"${COMPARE_ENV} points at the folder being written ({committed_path.parent}); "
                                 f"write elsewhere with ${RESULTS_ENV}")
            strict = os.environ.get(STRICT_ENV, "") == "1"
            rows = compare_records(read_records(committed_path), self.records, strict=strict)
            report = self.path.parent / "reproduction" / f"{self.notebook}.json"
            report.parent.mkdir(parents=True, exist_ok=True)
            report.write_text(json.dumps({"strict": strict, "compared_with": str(committed_path), "rows": rows},
                                         indent=2, sort_keys=True) + "\n")
            failed = [r for r in rows if not r["reproduced"]]
            if failed:
                raise ReproductionError(self.notebook, failed, strict)
        return self.path


class ReproductionError(AssertionError):
    """Re-executed results that left their reproduction tolerance of the committed ones."""

    def __init__(self, notebook: str, rows: list[dict], strict: bool):
        mode = "bit for bit" if strict else "within its reproduction tolerance"
        lines = [f"{len(rows)} result(s) of {notebook} did not reproduce {mode}:"]
        for r in rows:
            lines.append(f"  {r['key']}: committed {r['committed']!r}, now {r['value']!r} ({r['problem']}); "
                         f"tolerance {r['tolerance']}: {r['reason']}")
        super().__init__("\n".join(lines))
        self.rows = rows


def read_records(path: str | os.PathLike) -> list[dict]:
    """The records of one results file, each checked with :func:`validate_record`; a
    ``ValueError`` naming the file when it is missing, not JSON, or not a list of records."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path}: no such results file") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not a results file ({error})") from None
    if not isinstance(data, list):
        raise ValueError(f"{path}: must hold a list of records")
    for rec in data:
        if not isinstance(rec, dict):
            raise ValueError(f"{path}: every record must be an object, got {rec!r}")
        validate_record(rec)
    return data


def _relative_change(old: float, new: float) -> Optional[float]:
    if old == new:
        return 0.0
    if not (math.isfinite(old) and math.isfinite(new)):
        return math.inf
    return abs(new - old) / abs(old) if old != 0 else math.inf


def compare_records(committed: list[dict], new: list[dict], *, strict: bool = False) -> list[dict]:
    """One row per key of either list: the committed and the new value, the relative change, and whether the
    new value reproduces the committed one under the key's :class:`neuralcontrol.Reproduction` (``strict``: identical for
    every compared value). A key on one side only, or a status that changed, does not reproduce."""
    old = {r["key"]: r for r in committed}
    now = {r["key"]: r for r in new}
    rows = []
    for key in list(dict.fromkeys([*old, *now])):
        ref = PAPER_VALUES.get(key)
        rep = ref.reproduction if ref is not None and ref.reproduction is not None else None
        row = {"key": key, "committed": old[key]["value"] if key in old else None,
               "value": now[key]["value"] if key in now else None, "relative_change": None,
               "compared": bool(rep is None or rep.compared), "reproduced": False, "problem": "",
               "tolerance": "", "reason": ""}
        if rep is not None:
            row["tolerance"] = "bit for bit" if strict and rep.compared else rep.describe()
            row["reason"] = rep.reason
        if key not in now:
            row["problem"] = "no longer recorded"
        elif key not in old:
            row["problem"] = "not in the committed results"
        elif rep is None:
            row["problem"] = "no reproduction tolerance in PAPER_VALUES"
        else:
            a, b = float(row["committed"]), float(row["value"])
            row["relative_change"] = _relative_change(a, b)
            if rep.compared and not (a == b if strict else rep.allows(a, b)):
                row["problem"] = f"relative change {row['relative_change']:.2e}"
            elif old[key]["status"] != now[key]["status"]:
                row["problem"] = f"status {old[key]['status']!r} became {now[key]['status']!r}"
            else:
                row["reproduced"] = True
        rows.append(row)
    return rows


def load_results(directory: str | os.PathLike) -> list[dict]:
    """All records of ``<directory>/*.json``, checked with ``validate_record``, in file order."""
    records: list[dict] = []
    for path in sorted(Path(directory).glob("*.json")):
        records.extend(read_records(path))
    return records
