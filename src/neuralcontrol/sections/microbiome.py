"""§3.2 of the paper: a targeted antibiotic against C. difficile in a gLV microbiome (Figs. 10, 11)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from torch import nn

from ..controllers import NODEC
from ..dynamics import GeneralizedLotkaVolterra, Solution
from ..dynamics.continuous import solve_piecewise
from ..dynamics.lotka_volterra import treatment_cost
from ..results import project_root
from ..training import TrainResult, train

__all__ = ["Setup", "load_glv", "Schedule", "course", "j6", "stitch", "train_nodec", "SOLVER", "plot_parameters",
           "plot_course"]

CDIF = 8  # C. difficile, the paper's x_9
SOLVER = {"method": "dopri5", "rtol": 1e-8, "atol": 1e-12}  # the section's solver for every course


@dataclass
class Setup:
    """Stein et al. (2013) parameters in Stein's species order, the two drugs as the columns of
    ``susceptibility`` (clindamycin, the targeted antibiotic), and initial condition 5."""

    names: list[str]
    abbrev: list[str]
    growth: np.ndarray
    interactions: np.ndarray
    susceptibility: np.ndarray
    x0: np.ndarray

    def system(self) -> GeneralizedLotkaVolterra:
        return GeneralizedLotkaVolterra(self.growth, self.interactions, self.susceptibility)


def load_glv(folder: Optional[Path] = None, ic_number: int = 5, cdif_seed: float = 1e-10) -> Setup:
    folder = Path(folder) if folder is not None else project_root() / "data" / "glv"
    species = pd.read_csv(folder / "species_parameters.csv")
    M = pd.read_csv(folder / "interaction_matrix.csv", index_col=0)
    ics = pd.read_csv(folder / "initial_conditions_stein_t0.csv").set_index("ic_number")
    abbrev = list(species["abbrev"])
    if list(M.columns) != abbrev or list(M.index) != abbrev:
        raise ValueError("interaction_matrix.csv is not in the species order of species_parameters.csv")
    x0 = ics.loc[ic_number, abbrev].to_numpy(dtype=float).copy()
    x0[CDIF] = cdif_seed
    eps = species[["clindamycin_susceptibility_eps_per_day", "targeted_antibiotic_susceptibility"]].to_numpy(float)
    return Setup(list(species["paper_name"]), abbrev, species["growth_rate_b_per_day"].to_numpy(float),
                   M.to_numpy(float), eps, x0)


@dataclass(frozen=True)
class Schedule:
    """The paper's protocol: a unit clindamycin dose on day one (``0 <= t <= 1``), the targeted
    antibiotic on days ``start..stop`` (100..110), the course to ``end`` (150)."""

    clindamycin_until: float = 1.0
    start: float = 100.0
    stop: float = 110.0
    end: float = 150.0
    points_per_day: int = 10

    def grid(self, t0: float, t1: float) -> torch.Tensor:
        """The output grid of one piece of the course: ``points_per_day`` points a day, both ends included."""
        return torch.linspace(t0, t1, max(2, int(round((t1 - t0) * self.points_per_day)) + 1), dtype=torch.float64)


class _Dosing:
    """The controller of one piece of the course: clindamycin at a constant level and the targeted drug
    ``targeted(t)`` (a function of a 1-D tensor of times, one dose per time; ``None``: none). Its
    ``trajectory`` doses a whole grid in one call, so a NODEC is evaluated once per grid, not per point."""

    def __init__(self, clindamycin: float, targeted: Optional[Callable] = None):
        self.clindamycin, self.targeted = clindamycin, targeted

    def doses(self, t: torch.Tensor) -> torch.Tensor:
        t = t.reshape(-1)
        targeted = torch.zeros_like(t) if self.targeted is None else self.targeted(t).reshape(t.shape)
        return torch.stack([torch.full_like(t, self.clindamycin), targeted], dim=1)

    def __call__(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        return self.doses(t).expand(x.shape[0], 2)

    def trajectory(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        return self.doses(t)[:, None, :].expand(t.shape[0], x.shape[1], 2)


def course(system: GeneralizedLotkaVolterra, x0: torch.Tensor, targeted: Optional[Callable] = None,
           schedule: Schedule = Schedule(), solver: Optional[dict] = None,
           before: Optional[list[Solution]] = None) -> list[Solution]:
    """The whole course as four solutions (:func:`neuralcontrol.solve_piecewise`), restarted at every switch of
    the dosing (days 0–1, 1–100, 100–110, 110–150). ``targeted(t)`` is the targeted dose at the times of a 1-D
    tensor ``t``, one value per time (``None``: none). ``before``: the first two pieces from an earlier call
    (they do not depend on the targeted dose), to reuse in training."""
    s, solver = schedule, dict(solver or {})
    if before is None:
        before = solve_piecewise(system, x0, [(_Dosing(1.0), s.grid(0.0, s.clindamycin_until)),
                                              (_Dosing(0.0), s.grid(s.clindamycin_until, s.start))], **solver)
    after = solve_piecewise(system, before[1].x[-1], [(_Dosing(0.0, targeted), s.grid(s.start, s.stop)),
                                                      (_Dosing(0.0), s.grid(s.stop, s.end))], **solver)
    return list(before) + after


def j6(pieces: list[Solution], mu: float = 0.01) -> torch.Tensor:
    """Eq. (J6) of a course (:func:`neuralcontrol.treatment_cost` of its treatment and the days after it)."""
    return treatment_cost(pieces[2], pieces[3], species=CDIF, mu=mu)[0]


def train_nodec(system: GeneralizedLotkaVolterra, x0: torch.Tensor, schedule: Schedule, untreated: list[Solution],
                *, epochs: int, lr: float = 1e-3, seed: int = 42, mu: float = 0.01, solver: Optional[dict] = None,
                progress: bool = False) -> TrainResult:
    """The paper's NODEC (five hidden layers of four ELUs, a ReLU output) trained by Adam on J6 for ``epochs``
    epochs, built after ``seed`` (so the seed alone reproduces the run); the best model is kept. Each epoch
    integrates days 100-150 only: the course before the treatment (``untreated[:2]``) does not depend on it."""
    solver = SOLVER if solver is None else solver

    def loss_fn(model, epoch):
        return j6(course(system, x0, lambda t: model(t)[:, 0], schedule, solver, before=untreated[:2]), mu=mu)

    def build():
        return NODEC(1, hidden=(4,) * 5, activation=nn.ELU, output=nn.ReLU()).double()

    return train(build, loss_fn, epochs=epochs, lr=lr, seed=seed, progress=progress, description="gLV NODEC")


def stitch(pieces: list[Solution]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``t``, ``x`` ``(N, n)`` and ``u`` ``(N, 2)`` of the whole course (the shared end points once)."""
    t = torch.cat([pieces[0].t] + [p.t[1:] for p in pieces[1:]])
    x = torch.cat([pieces[0].x[:, 0]] + [p.x[1:, 0] for p in pieces[1:]])
    u = torch.cat([pieces[0].u[:, 0]] + [p.u[1:, 0] for p in pieces[1:]])
    return t.detach().numpy(), x.detach().numpy(), u.detach().numpy()


def plot_parameters(data: Setup) -> plt.Figure:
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


def plot_course(courses: dict[str, list[Solution]], data: Setup, schedule: Schedule = Schedule()) -> plt.Figure:
    """Fig. 11: abundances over the course for each protocol (log scale)."""
    # two courses to a row at the book's width, so that titles, ticks and legend keep their size on the page;
    # the legend takes the panel left free (or a row of its own)
    rows = (len(courses) + 2) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(8.0, 3.3 * rows), squeeze=False)
    panels = axes.ravel()
    colors = plt.cm.tab20(np.linspace(0, 1, len(data.abbrev)))
    for ax, (title, pieces) in zip(panels, courses.items()):
        t, x, _ = stitch(pieces)
        for i, name in enumerate(data.abbrev):
            ax.semilogy(t, np.maximum(x[:, i], 1e-12), color="k" if i == CDIF else colors[i],
                        lw=2.2 if i == CDIF else 1.0, label=name)
        ax.axvspan(schedule.start, schedule.stop, color="#dddddd", zorder=0)
        ax.set(xlabel="time (days)", ylabel="abundance", title=title, ylim=(1e-12, 20))
    legend = panels[len(courses)]
    legend.axis("off")
    legend.legend(*panels[0].get_legend_handles_labels(), ncol=2, loc="center", fontsize=9, frameon=False)
    for ax in panels[len(courses) + 1:]:
        ax.axis("off")
    fig.tight_layout()
    return fig
