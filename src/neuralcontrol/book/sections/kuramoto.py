"""§3.3 of the paper: Kuramoto oscillators on square lattices, NODEC against the adjoint-gradient method
(Fig. 12 and the n = 2500 comparison of energy, order parameter and wall time)."""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from functools import lru_cache, partial

import pandas as pd
import torch
from torch import nn

from ...baselines.adjoint_gradient import AGMResult, adjoint_gradient_method, evaluate_agm
from ...controllers import NODEC
from ...dynamics.kuramoto import Kuramoto, LatticeInstance, PhaseEvaluation, TerminalPhaseLoss, evaluate_phases
from ...training import TrainResult, smallest_lr, train

__all__ = ["Setup", "experiment", "ComparisonRun", "nodec_controller", "NODECRun", "train_nodec",
           "agm_start", "train_agm", "evaluate", "SETUPS", "Comparison", "compare_methods"]


@dataclass(frozen=True)
class Setup:
    """The n = 2500 comparison of the NODEC and the AGM (the reference code's): the instance, the target, the
    solvers, the NODEC, the learning-rate search, the common evaluation and the seeds of the two initial controls.

    Both methods integrate with fixed-step RK4, ``steps`` steps on ``[0, T]`` (the AGM's ``intervals`` pieces take
    ``steps / intervals`` each). Each method's learning rate is the smallest with which one gradient step from its
    initial control reaches ``r(T) >= target_order``: doubling from ``lr_start``, then bisection to a relative
    ``lr_tol`` (the energy grows like the rate squared, so 1e-4 pins it to 2e-4). Seed ``s`` draws the NODEC's
    Kaiming-uniform weights (``hidden`` ELU layers, biases ``init_value``) with torch seed ``s`` and the AGM's
    initial control ``u = 1 + U(0, 1)`` on each piece (the reference code's) with seed ``s + agm_seed_offset``.
    Each control is then evaluated by RK4 at ``T / evaluation_steps``, on ``evaluation_points`` times.

    The page's timing of every integrator set-up (:func:`compare_methods`, not part of the seed study) adds the
    reference code's NODEC (``reference_hidden``, every weight and bias ``init_value``) and reports the median of
    ``repeats`` runs (``reference_repeats`` for the slow reference set-up of the AGM).
    """

    instance: LatticeInstance = LatticeInstance(rows=50, cols=50, T=0.5, K_factor=0.1, seed=1,
                                                convention="reference_code")
    target_order: float = 0.9999
    steps: int = 200
    intervals: int = 100
    hidden: tuple[int, ...] = (16, 16)
    init_value: float = 1e-3
    agm_seed_offset: int = 1
    lr_start: float = 1e-5
    lr_tol: float = 1e-4
    evaluation_steps: int = 2000
    evaluation_points: int = 101
    reference_hidden: tuple[int, ...] = (2,)
    repeats: int = 3
    reference_repeats: int = 1


@lru_cache(maxsize=None)
def _built(instance: LatticeInstance) -> tuple[Kuramoto, torch.Tensor, float]:
    """The instance's system, theta0 and K*: the same for every seed."""
    return instance.build()


def nodec_controller(hidden=(16, 16), init: str = "kaiming", init_value: float = 1e-3, seed: int = 0,
                     dtype=torch.float64) -> NODEC:
    """An open-loop NODEC ``u(t)`` with ELU hidden layers, seeded. ``init="constant"`` with ``hidden=(2,)``
    is the reference code's network: every weight and bias ``init_value``; it has no ELU with one hidden
    layer, and with positive pre-activations the ELU is the identity, so both start as the same affine
    function of t. ``"kaiming"``: Kaiming-uniform weights, biases ``init_value``."""
    torch.manual_seed(seed)
    return NODEC(1, hidden=tuple(hidden), activation=nn.ELU, init=init, init_value=init_value).to(dtype)


@dataclass
class NODECRun:
    """A NODEC trained by :func:`train_nodec`: the training result, ``r(T)`` after each forward solve
    (``order``: the last), and the vector-field evaluations of all forward solves."""

    fit: TrainResult
    orders: list[float]
    evaluations: int

    @property
    def model(self) -> NODEC:
        return self.fit.model

    @property
    def order(self) -> float:
        return self.orders[-1]


def train_nodec(setup: Setup, model: NODEC, lr: float, *, method: str = "rk4", target_order=None) -> NODECRun:
    """One SGD step on ``J8(theta(T))`` through the solver (``rk4`` with ``setup.steps`` steps, or ``dopri5``),
    then the forward solve that measures ``r(T)``; with ``target_order``, no step if the start reaches it
    already. ``model`` is trained in place."""
    system, theta0, _ = _built(setup.instance)
    loss = TerminalPhaseLoss(system, theta0, setup.instance.T, epochs=1, target_order=target_order, method=method,
                             steps=setup.steps)
    # the step's epoch and the epoch that only measures; loss.stop ends training after it, or at the target
    fit = train(model, loss, epochs=loss.epochs + 1, lr=lr, optimizer="sgd", seed=None, progress=False,
                stop=loss.stop)
    return NODECRun(fit=fit, orders=loss.orders, evaluations=loss.evaluations)


def agm_start(setup: Setup, seed: int) -> torch.Tensor:
    """The AGM's initial control for seed ``seed``: ``u = 1 + U(0, 1)`` on each piece, the reference code's, drawn
    with seed ``seed + setup.agm_seed_offset``."""
    generator = torch.Generator().manual_seed(seed + setup.agm_seed_offset)
    return 1 + torch.rand(setup.intervals, generator=generator, dtype=torch.float64)


def train_agm(setup: Setup, u0: torch.Tensor, lr: float, *, integrator: str = "rk4", target_order=None) -> AGMResult:
    """One AGM step from the piecewise-constant ``u0`` (forward, adjoint, step, forward), with the integrator set-up
    ``integrator``; with ``target_order``, no step if the start reaches it already."""
    system, theta0, _ = _built(setup.instance)
    return adjoint_gradient_method(system, theta0, setup.instance.T, lr=lr, iterations=1, intervals=setup.intervals,
                                   u0=u0, target_order=target_order, integrator=integrator,
                                   steps_per_interval=setup.steps // setup.intervals)


def evaluate(setup: Setup, control) -> PhaseEvaluation:
    """A trained control on the common grid: RK4 at ``T / evaluation_steps``; an AGM's piece by piece (energy exact),
    a NODEC's on one grid (energy by the trapezoidal rule on the fine grid)."""
    system, theta0, _ = _built(setup.instance)
    if isinstance(control, AGMResult):
        return evaluate_agm(system, theta0, control, steps=setup.evaluation_steps, points=setup.evaluation_points)
    T, like = setup.instance.T, {"dtype": theta0.dtype, "device": theta0.device}
    return evaluate_phases(system, control, theta0, torch.linspace(0.0, T, setup.evaluation_points, **like),
                           method="rk4", options={"step_size": T / setup.evaluation_steps},
                           t_u=torch.linspace(0.0, T, setup.evaluation_steps + 1, **like))


@dataclass
class ComparisonRun:
    """One seed of the comparison: each method's learning rate (``lr``), the evaluation of its trained control
    (``controls``) and its solver's right-hand-side evaluations; ``reached`` is False (and the rest empty) when no
    learning rate takes a start to the target in one step."""

    seed: int
    reached: bool
    lr: dict[str, float] = field(default_factory=dict)
    controls: dict[str, PhaseEvaluation] = field(default_factory=dict)
    evaluations: dict[str, dict] = field(default_factory=dict)

    def values(self) -> dict[str, float]:
        """What the seed study stores: the NODEC's energy and r(T) over the AGM's, both learning rates."""
        if not self.reached:
            return {"reached": 0.0}
        nodec, agm = self.controls["NODEC"], self.controls["AGM"]
        return {"energy_ratio": nodec.energy / agm.energy, "order_ratio": nodec.order / agm.order,
                "lr_nodec": self.lr["NODEC"], "lr_agm": self.lr["AGM"], "reached": 1.0}

    def table(self) -> pd.DataFrame:
        """One row per method: learning rate, r(T), energy, forward and adjoint evaluations."""
        return pd.DataFrame([{"method": name, "lr": self.lr[name], "r(T)": ev.order, "energy": ev.energy,
                              **self.evaluations[name]} for name, ev in self.controls.items()]).set_index("method")


def experiment(seed: int = 0, setup: Setup = Setup()) -> ComparisonRun:
    """The comparison for one seed: each method's smallest learning rate that reaches the target in one step,
    its run with that rate, and the evaluation of the control it ends with."""
    target = setup.target_order
    u0 = agm_start(setup, seed)

    def nodec():  # the NODEC's initial weights, drawn afresh for every run
        return nodec_controller(setup.hidden, init="kaiming", init_value=setup.init_value, seed=seed)

    try:
        lr_nodec = smallest_lr(lambda lr: train_nodec(setup, nodec(), lr, target_order=target).order >= target,
                               setup.lr_start, rel_tol=setup.lr_tol)
        lr_agm = smallest_lr(lambda lr: train_agm(setup, u0, lr, target_order=target).order >= target,
                             setup.lr_start, rel_tol=setup.lr_tol)
    except ValueError:  # no learning rate takes this start to r(T) >= target in one gradient step
        return ComparisonRun(seed=seed, reached=False)
    nodec_run, agm_run = train_nodec(setup, nodec(), lr_nodec), train_agm(setup, u0, lr_agm)
    return ComparisonRun(seed=seed, reached=True, lr={"NODEC": lr_nodec, "AGM": lr_agm},
                         controls={"NODEC": evaluate(setup, nodec_run.model), "AGM": evaluate(setup, agm_run)},
                         evaluations={"NODEC": {"forward evaluations": nodec_run.evaluations,
                                                "adjoint evaluations": None},
                                      "AGM": {"forward evaluations": agm_run.evaluations["forward"],
                                              "adjoint evaluations": agm_run.evaluations["adjoint"]}})


#: The integrator set-ups of the comparison: (method, set-up) -> how that run is configured.
SETUPS = {
    ("NODEC", "rk4"): {"method": "rk4"},
    ("NODEC", "dopri5"): {"method": "dopri5"},
    ("AGM", "rk4"): {"integrator": "rk4"},
    ("AGM", "dopri5"): {"integrator": "dopri5"},
    ("AGM", "reference"): {"integrator": "reference"},
}


@dataclass
class Comparison:
    """Every set-up: ``table`` (one row per run, with its learning rate, r(T), energy, median wall time and
    right-hand-side evaluations) and the evaluations of the controls (``controls``, keyed by (method, set-up))."""

    table: pd.DataFrame
    controls: dict


def compare_methods(setup: Setup, run: ComparisonRun, *, setups=tuple(SETUPS), reference_net: bool = True) -> Comparison:
    """The run's comparison in every integrator set-up, timed: each method with the learning rate the run found
    (with fixed-step RK4), and with ``reference_net`` the reference code's NODEC too (its rate found the same way).
    Each set-up is timed from scratch (forward, gradient, step, forward: what reaching the target costs),
    ``setup.repeats`` times, the AGM's reference set-up ``setup.reference_repeats`` times, interleaved, and the
    median is reported; each set-up's last control is evaluated as in :func:`experiment`."""
    if not run.reached:
        raise ValueError(f"run: seed {run.seed} reached no target, so there is no learning rate to time")
    target = setup.target_order
    nets = {"NODEC": dict(hidden=setup.hidden, init="kaiming", init_value=setup.init_value, seed=run.seed)}
    lrs = {"NODEC": run.lr["NODEC"]}
    if reference_net:
        nets["NODEC, reference net"] = dict(hidden=setup.reference_hidden, init="constant", init_value=setup.init_value,
                                            seed=run.seed)
        lrs["NODEC, reference net"] = smallest_lr(
            lambda lr: train_nodec(setup, nodec_controller(**nets["NODEC, reference net"]), lr,
                                   target_order=target).order >= target, setup.lr_start, rel_tol=setup.lr_tol)
    u0 = agm_start(setup, run.seed)

    def nodec_run(name, method):
        return train_nodec(setup, nodec_controller(**nets[name]), lrs[name], method=method)

    runners, reps, rates = {}, {}, {}
    for name in nets:
        for method, kind in [key for key in setups if key[0] == "NODEC"]:
            runners[(name, kind)] = partial(nodec_run, name, SETUPS[(method, kind)]["method"])
            reps[(name, kind)], rates[(name, kind)] = setup.repeats, lrs[name]
    for method, kind in [key for key in setups if key[0] == "AGM"]:
        runners[("AGM", kind)] = partial(train_agm, setup, u0, run.lr["AGM"], integrator=SETUPS[(method, kind)]["integrator"])
        reps[("AGM", kind)] = setup.reference_repeats if kind == "reference" else setup.repeats
        rates[("AGM", kind)] = run.lr["AGM"]
    # The repetitions are interleaved (one of each set-up in turn), so a change in the machine's load
    # during the run affects every set-up alike rather than the ones timed last.
    times, last = {key: [] for key in runners}, {}
    for rep in range(max(reps.values())):
        for key, runner in runners.items():
            if rep < reps[key]:
                start = time.perf_counter()
                last[key] = runner()
                times[key].append(time.perf_counter() - start)
    rows, controls = [], {}
    for key, result in last.items():
        is_agm = isinstance(result, AGMResult)
        ev = evaluate(setup, result if is_agm else result.model)
        controls[key] = ev
        rows.append({"method": key[0], "set-up": key[1], "lr": rates[key], "r(T)": ev.order, "energy": ev.energy,
                     "wall (s)": statistics.median(times[key]), "repeats": reps[key],
                     "forward evaluations": result.evaluations["forward"] if is_agm else result.evaluations,
                     "adjoint evaluations": result.evaluations["adjoint"] if is_agm else None})
    return Comparison(table=pd.DataFrame(rows), controls=controls)
