"""§3.2 of the paper: a targeted antibiotic against C. difficile in a gLV microbiome (Figs. 10, 11)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Optional

import torch
from torch import nn

from ...controllers import NODEC
from ...dynamics import Dosing, GeneralizedLotkaVolterra, Solution, solve_piecewise
from ...dynamics.lotka_volterra import GLVData, load_glv, treatment_cost
from ..results import project_root
from ...training import TrainResult, late_gain, train

__all__ = ["Schedule", "Setup", "load_data", "Instance", "instance", "untreated_course", "course", "j6",
           "MicrobiomeRun", "experiment"]

CDIF = 8  # C. difficile, the paper's x_9
ACTIVATIONS = {"ELU": nn.ELU, "ReLU": nn.ReLU}


@dataclass(frozen=True)
class Schedule:
    """The paper's protocol: a unit clindamycin dose on day one (``0 <= t <= clindamycin_until``), the targeted
    antibiotic on days ``start..stop``, the course to ``end``; ``points_per_day`` output points a day."""

    clindamycin_until: float = 1.0
    start: float = 100.0
    stop: float = 110.0
    end: float = 150.0
    points_per_day: int = 10

    def grid(self, t0: float, t1: float) -> torch.Tensor:
        """The output grid of one piece of the course: ``points_per_day`` points a day, both ends included."""
        return torch.linspace(t0, t1, max(2, int(round((t1 - t0) * self.points_per_day)) + 1), dtype=torch.float64)


@dataclass(frozen=True)
class Setup:
    """Every parameter of the section. The data: Stein et al.'s initial condition ``ic_number`` with C. difficile
    set to ``cdif_seed``. The course: ``schedule``, every piece solved by ``method`` at ``rtol``, ``atol``
    (float64). The cost: ``mu`` in J6. The NODEC: hidden layers of ``hidden`` ``activation`` neurons and an
    ``output`` output, trained by Adam at ``lr`` for ``epochs`` epochs from torch seed ``torch_seed + seed`` (seed
    ``seed`` of the study; 42 is the authors' notebook's), the best model kept."""

    ic_number: int = 5
    cdif_seed: float = 1e-10
    schedule: Schedule = Schedule()
    method: str = "dopri5"
    rtol: float = 1e-8
    atol: float = 1e-12
    mu: float = 0.01
    hidden: tuple[int, ...] = (4, 4, 4, 4, 4)
    activation: str = "ELU"
    output: str = "ReLU"
    epochs: int = 200
    lr: float = 1e-3
    torch_seed: int = 42

    @property
    def solver(self) -> dict:
        return {"method": self.method, "rtol": self.rtol, "atol": self.atol}

    def controller(self) -> NODEC:
        """The paper's NODEC: the time in days as it is in, the targeted dose out (non-negative with a ReLU)."""
        return NODEC(1, hidden=self.hidden, activation=ACTIVATIONS[self.activation],
                     output=ACTIVATIONS[self.output]()).double()


def load_data(setup: Setup, folder: Optional[Path] = None) -> GLVData:
    """Stein et al.'s parameters and the initial condition of ``setup`` (:func:`neuralcontrol.load_glv`) from
    ``folder`` (default: the repository's ``data/glv``), C. difficile set to ``setup.cdif_seed``."""
    data = load_glv(folder if folder is not None else project_root() / "data" / "glv", setup.ic_number)
    data.x0[CDIF] = setup.cdif_seed
    return data


@dataclass
class Instance:
    """The data, its gLV system and the initial state ``x0`` ``(1, n)``."""

    data: GLVData
    system: GeneralizedLotkaVolterra
    x0: torch.Tensor


@lru_cache(maxsize=None)
def instance(setup: Setup) -> Instance:
    """The instance of ``setup`` (the same for every seed: loaded once per process and setup)."""
    data = load_data(setup)
    return Instance(data=data, system=data.system(), x0=torch.tensor(data.x0, dtype=torch.float64)[None])


def course(system: GeneralizedLotkaVolterra, x0: torch.Tensor, targeted: Optional[Callable], setup: Setup,
           before: Optional[list[Solution]] = None) -> list[Solution]:
    """The whole course as four solutions (:func:`neuralcontrol.solve_piecewise`), restarted at every switch of
    the dosing (days 0–1, 1–100, 100–110, 110–150 for the paper's schedule). ``targeted(t)`` is the targeted dose
    at the times of a 1-D tensor ``t``, one value per time (``None``: none). ``before``: the first two pieces from
    an earlier call (they do not depend on the targeted dose), to reuse in training."""
    s, solver = setup.schedule, setup.solver
    if before is None:
        before = solve_piecewise(system, x0, [(Dosing(1.0, 0.0), s.grid(0.0, s.clindamycin_until)),
                                              (Dosing(0.0, 0.0), s.grid(s.clindamycin_until, s.start))], **solver)
    treatment = Dosing(0.0, 0.0 if targeted is None else targeted)
    after = solve_piecewise(system, before[1].x[-1], [(treatment, s.grid(s.start, s.stop)),
                                                      (Dosing(0.0, 0.0), s.grid(s.stop, s.end))], **solver)
    return list(before) + after


@lru_cache(maxsize=None)
def untreated_course(setup: Setup) -> list[Solution]:
    """The course without the targeted drug (the same for every seed: solved once per process and setup)."""
    problem = instance(setup)
    return course(problem.system, problem.x0, None, setup)


def j6(pieces: list[Solution], mu: float) -> torch.Tensor:
    """Eq. (J6) of a course (:func:`neuralcontrol.treatment_cost` of its treatment and the days after it)."""
    return treatment_cost(pieces[2], pieces[3], species=CDIF, mu=mu)[0]


@dataclass
class MicrobiomeRun:
    """The NODEC's training for one seed (``fit``: its losses, best epoch and best model)."""

    setup: Setup
    fit: TrainResult

    def values(self) -> dict[str, float]:
        """What the seed study records: the best loss ``J6``, its epoch and the late gain of the training."""
        return {"J6": self.fit.best_loss, "best_epoch": self.fit.best_epoch, "late_gain": late_gain(self.fit.history)}


def experiment(seed: int = 0, setup: Setup = Setup()) -> MicrobiomeRun:
    """The NODEC trained on J6 from torch seed ``setup.torch_seed + seed``, the best model kept. Each epoch
    integrates the treatment and the days after it only, from the untreated state at its start: the course before
    the treatment does not depend on the drug."""
    problem, untreated = instance(setup), untreated_course(setup)

    def loss_fn(model, epoch):
        treated = course(problem.system, problem.x0, lambda t: model(t)[:, 0], setup, before=untreated[:2])
        return j6(treated, setup.mu)

    fit = train(setup.controller, loss_fn, epochs=setup.epochs, lr=setup.lr, seed=setup.torch_seed + seed,
                progress=False, description="gLV NODEC")
    return MicrobiomeRun(setup=setup, fit=fit)
