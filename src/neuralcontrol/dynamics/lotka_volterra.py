"""The generalised Lotka–Volterra equations with antibiotic inputs (paper §3.2, Eq. glv).

    dx_i/dt = x_i (b_i + sum_j m_ij x_j + sum_c eps_ic u_c)

``u`` holds one dose per drug (for the section: clindamycin and the targeted antibiotic), and
``susceptibility`` one column ``eps_c`` per drug.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Union

import numpy as np
import pandas as pd
import torch

from .._checks import check_nonnegative
from ..costs import ContinuousCost
from .continuous import ControlledVectorField, Solution

__all__ = ["GeneralizedLotkaVolterra", "Dosing", "treatment_cost", "GLVData", "load_glv"]

Dose = Union[float, Callable[[torch.Tensor], torch.Tensor]]


def _finite(name: str, value, shape=None) -> torch.Tensor:
    value = torch.tensor(np.array(value, dtype=np.float64)) if not torch.is_tensor(value) else value.to(torch.float64)
    if shape is not None and tuple(value.shape) != shape:
        raise ValueError(f"{name} must have shape {shape}, got {tuple(value.shape)}")
    if not torch.isfinite(value).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return value


class GeneralizedLotkaVolterra(ControlledVectorField):
    """``growth`` ``b`` ``(n,)``, ``interactions`` ``M`` ``(n, n)`` (``m_ij``: effect of ``j`` on ``i``),
    ``susceptibility`` ``(n,)`` for one drug or ``(n, drugs)``. Float64 throughout: abundances span
    ten orders of magnitude."""

    def __init__(self, growth, interactions, susceptibility):
        b = _finite("growth", growth)
        if b.dim() != 1:
            raise ValueError(f"growth must be a vector, got shape {tuple(b.shape)}")
        n = b.numel()
        self.b = b
        self.M = _finite("interactions", interactions, (n, n))
        eps = _finite("susceptibility", susceptibility)
        if eps.dim() == 1:
            eps = eps[:, None]
        if eps.dim() != 2 or eps.shape[0] != n:
            raise ValueError(f"susceptibility must have shape ({n},) or ({n}, drugs), got {tuple(eps.shape)}")
        self.eps = eps
        self.n_states, self.n_controls = n, eps.shape[1]

    def f(self, t: torch.Tensor, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        b, M, eps = (a.to(x) for a in (self.b, self.M, self.eps))
        return x * (b + x @ M.T + u @ eps.T)


class Dosing:
    r"""An open-loop controller that gives drug ``c`` the dose ``doses[c]``: a constant (a number >= 0) or a
    function of time, ``dose(t)`` for a 1-D tensor ``t`` of times with one dose per time (a NODEC's output, say):
    :math:`u(t) = (d_0(t), \dots, d_{m-1}(t))`, the same for every trajectory of the batch.

    ``dosing(t, x)`` gives ``(batch, m)`` at one time (what the solver asks for), ``dosing.trajectory(t, x)``
    gives ``(len(t), batch, m)`` on a grid in one call (what :func:`neuralcontrol.solve` records as the solution's
    ``u``; a dose function is then evaluated once per grid, not once per point). One ``Dosing`` is one piece of a
    treatment course: a dose that switches on or off is a new piece of :func:`neuralcontrol.solve_piecewise`, so
    that no solver step straddles the switch.
    """

    def __init__(self, *doses: Dose):
        if not doses:
            raise ValueError("doses: give one dose per drug (a number or a function of t)")
        checked = []
        for i, dose in enumerate(doses):
            checked.append(dose if callable(dose) else check_nonnegative(dose, f"doses[{i}]"))
        self.doses: tuple[Dose, ...] = tuple(checked)
        self.n_controls = len(checked)

    def at(self, t: torch.Tensor) -> torch.Tensor:
        """The doses at the times ``t`` (a tensor, flattened), ``(len(t), m)``."""
        t = t.reshape(-1)
        columns = []
        for i, dose in enumerate(self.doses):
            if callable(dose):
                value = dose(t)
                if not torch.is_tensor(value) or value.numel() != t.numel():
                    shape = tuple(value.shape) if torch.is_tensor(value) else type(value).__name__
                    raise ValueError(f"doses[{i}](t) must give one dose per time ({t.numel()}), got {shape}")
                columns.append(value.reshape(t.shape))
            else:
                columns.append(torch.full_like(t, dose))
        return torch.stack(columns, dim=1)

    def __call__(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        return self.at(t).expand(x.shape[0], self.n_controls)

    def trajectory(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        return self.at(t)[:, None, :].expand(t.shape[0], x.shape[1], self.n_controls)


def treatment_cost(treatment: Solution, after: Solution, *, species: int, mu: float, drug: int = 1) -> torch.Tensor:
    """The paper's J6 (Eq. J6) for one treatment: the mean abundance of ``species`` from the start of
    ``treatment`` to the end of ``after`` (the course that follows it), plus ``mu`` times the mean squared dose
    of ``drug`` over the treatment, each by the trapezoidal rule on the solutions' grids. One value per
    trajectory of the batch."""
    abundance = ContinuousCost(running=lambda t, x, u: x[..., species])
    dose = ContinuousCost(running=lambda t, x, u: u[..., drug] ** 2)
    span, treated = after.t[-1] - treatment.t[0], treatment.t[-1] - treatment.t[0]
    return (abundance(treatment) + abundance(after)) / span + mu * dose(treatment) / treated


@dataclass
class GLVData:
    """A gLV community's parameters in one species order (``names``, short names ``abbrev``): the growth rates
    ``(n,)``, the interactions ``(n, n)``, each drug's susceptibilities as the columns of ``susceptibility``
    ``(n, drugs)``, and one initial condition ``x0`` ``(n,)``."""

    names: list[str]
    abbrev: list[str]
    growth: np.ndarray
    interactions: np.ndarray
    susceptibility: np.ndarray
    x0: np.ndarray

    def system(self) -> GeneralizedLotkaVolterra:
        return GeneralizedLotkaVolterra(self.growth, self.interactions, self.susceptibility)


def load_glv(folder: str | os.PathLike, ic_number: int) -> GLVData:
    """Stein et al.'s (2013) parameters and their initial condition ``ic_number`` from the three CSV files of
    ``folder`` (the repository's ``data/glv``, whose README gives the columns): ``species_parameters.csv`` (growth
    rates and the susceptibilities to clindamycin and the targeted antibiotic), ``interaction_matrix.csv`` (rows
    and columns in the species' order, checked) and ``initial_conditions_stein_t0.csv``."""
    folder = Path(folder)
    species = pd.read_csv(folder / "species_parameters.csv")
    M = pd.read_csv(folder / "interaction_matrix.csv", index_col=0)
    ics = pd.read_csv(folder / "initial_conditions_stein_t0.csv").set_index("ic_number")
    abbrev = list(species["abbrev"])
    if list(M.columns) != abbrev or list(M.index) != abbrev:
        raise ValueError("interaction_matrix.csv is not in the species order of species_parameters.csv")
    if ic_number not in ics.index:
        raise ValueError(f"ic_number must be one of {sorted(ics.index)}, got {ic_number!r}")
    x0 = ics.loc[ic_number, abbrev].to_numpy(dtype=float).copy()
    eps = species[["clindamycin_susceptibility_eps_per_day", "targeted_antibiotic_susceptibility"]].to_numpy(float)
    return GLVData(list(species["paper_name"]), abbrev, species["growth_rate_b_per_day"].to_numpy(float),
                   M.to_numpy(float), eps, x0)
