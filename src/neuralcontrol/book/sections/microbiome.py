"""§3.2 of the paper: a targeted antibiotic against C. difficile in a gLV microbiome (Figs. 10, 11)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Optional

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from torch import nn

from ...controllers import NODEC
from ...dynamics import Dosing, GeneralizedLotkaVolterra, Solution, solve_piecewise, stitch
from ...dynamics.lotka_volterra import treatment_cost
from ..results import project_root
from ...training import TrainResult, late_gain, train

__all__ = ["Schedule", "Setup", "GLVData", "load_glv", "Instance", "instance", "untreated_course", "course", "j6",
           "MicrobiomeRun", "experiment", "plot_parameters", "plot_course"]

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


@dataclass
class GLVData:
    """Stein et al. (2013) parameters in Stein's species order, the two drugs as the columns of
    ``susceptibility`` (clindamycin, the targeted antibiotic), and the initial condition ``x0``."""

    names: list[str]
    abbrev: list[str]
    growth: np.ndarray
    interactions: np.ndarray
    susceptibility: np.ndarray
    x0: np.ndarray

    def system(self) -> GeneralizedLotkaVolterra:
        return GeneralizedLotkaVolterra(self.growth, self.interactions, self.susceptibility)


def load_glv(setup: Setup, folder: Optional[Path] = None) -> GLVData:
    """The parameters and the initial condition of ``setup`` from ``folder`` (default: the repository's
    ``data/glv``)."""
    folder = Path(folder) if folder is not None else project_root() / "data" / "glv"
    species = pd.read_csv(folder / "species_parameters.csv")
    M = pd.read_csv(folder / "interaction_matrix.csv", index_col=0)
    ics = pd.read_csv(folder / "initial_conditions_stein_t0.csv").set_index("ic_number")
    abbrev = list(species["abbrev"])
    if list(M.columns) != abbrev or list(M.index) != abbrev:
        raise ValueError("interaction_matrix.csv is not in the species order of species_parameters.csv")
    x0 = ics.loc[setup.ic_number, abbrev].to_numpy(dtype=float).copy()
    x0[CDIF] = setup.cdif_seed
    eps = species[["clindamycin_susceptibility_eps_per_day", "targeted_antibiotic_susceptibility"]].to_numpy(float)
    return GLVData(list(species["paper_name"]), abbrev, species["growth_rate_b_per_day"].to_numpy(float),
                   M.to_numpy(float), eps, x0)


@dataclass
class Instance:
    """The data, its gLV system and the initial state ``x0`` ``(1, n)``."""

    data: GLVData
    system: GeneralizedLotkaVolterra
    x0: torch.Tensor


@lru_cache(maxsize=None)
def instance(setup: Setup) -> Instance:
    """The instance of ``setup`` (the same for every seed: loaded once per process and setup)."""
    data = load_glv(setup)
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


def plot_parameters(data: GLVData) -> plt.Figure:
    """Fig. 10: growth rates, clindamycin susceptibilities and the interaction matrix."""
    fig, axes = plt.subplots(1, 3, figsize=(8.0, 4.4), gridspec_kw={"width_ratios": [1, 1, 4]})
    n = len(data.abbrev)
    panels = [(data.growth[:, None], "(a) growth rate $b_i$"),
              (data.susceptibility[:, :1], r"(b) susceptibility $\epsilon_i$"),
              (data.interactions, "(c) interactions $m_{ij}$")]
    for ax, (values, title) in zip(axes, panels):
        limit = np.abs(values).max()
        image = ax.imshow(values, cmap="RdBu", vmin=-limit, vmax=limit, aspect="auto")
        ax.set_yticks(range(n), data.abbrev, fontsize=9)
        ax.set_xticks(range(values.shape[1]), data.abbrev if values.shape[1] == n else [""] * values.shape[1],
                      rotation=90, fontsize=9)
        ax.set_title(title)
        ax.grid(False)
        fig.colorbar(image, ax=ax, fraction=0.08 if values.shape[1] == 1 else 0.04)
    fig.tight_layout()
    return fig


def plot_course(courses: dict[str, list[Solution]], data: GLVData, setup: Setup) -> plt.Figure:
    """Fig. 11: abundances over the course for each protocol (log scale), the treatment days shaded."""
    # two courses to a row at the book's width, so that titles, ticks and legend keep their size on the page;
    # the legend takes the panel left free (or a row of its own)
    rows = (len(courses) + 2) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(8.0, 3.3 * rows), squeeze=False)
    panels = axes.ravel()
    colors = plt.cm.tab20(np.linspace(0, 1, len(data.abbrev)))
    for ax, (title, pieces) in zip(panels, courses.items()):
        whole = stitch(pieces)
        t, x = whole.t.numpy(), whole.x[:, 0].detach().numpy()
        for i, name in enumerate(data.abbrev):
            ax.semilogy(t, np.maximum(x[:, i], 1e-12), color="k" if i == CDIF else colors[i],
                        lw=2.2 if i == CDIF else 1.0, label=name)
        ax.axvspan(setup.schedule.start, setup.schedule.stop, color="#dddddd", zorder=0)
        ax.set(xlabel="time (days)", ylabel="abundance", title=title, ylim=(1e-12, 20))
    legend = panels[len(courses)]
    legend.axis("off")
    legend.legend(*panels[0].get_legend_handles_labels(), ncol=2, loc="center", fontsize=9, frameon=False)
    for ax in panels[len(courses) + 1:]:
        ax.axis("off")
    fig.tight_layout()
    return fig
