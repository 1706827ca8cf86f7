"""Kuramoto oscillators on a lattice: phases over time with the final phase map, and controls with the order
parameter (the paper's Fig. 12 and the n = 2500 comparison), each drawn from
:class:`~neuralcontrol.dynamics.kuramoto.PhaseEvaluation` s."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from .colors import COLORS

__all__ = ["phases_and_map", "controls_and_order"]


def phases_and_map(runs: dict, rows: int, cols: int, *, every: int = 8) -> plt.Figure:
    """One column per named evaluation of a ``rows x cols`` lattice: every ``every``-th phase over time with the
    levels 0 and +-pi/4 (top), and the final phases on the lattice (bottom), each panel titled with its evaluation's
    name. The map's origin is the lower left, so the first nodes are its lower rows."""
    fig, axes = plt.subplots(2, len(runs), figsize=(8.0, 6.0), gridspec_kw={"height_ratios": [1, 1.1]},
                             layout="constrained", squeeze=False)
    letters = "abcdefghijkl"
    for k, (title, ev) in enumerate(runs.items()):
        ax = axes[0, k]
        ax.plot(ev.t, ev.theta[:, ::every], color=COLORS["nnc"], lw=0.3, alpha=0.35)
        for ref in (-math.pi / 4, 0.0, math.pi / 4):
            ax.axhline(ref, color="black", ls="--", lw=0.8)
        ax.set(xlabel="$t$", ylabel=r"$\theta_i(t)$" if k == 0 else None, title=f"({letters[k]}) {title}",
               ylim=(-math.pi, math.pi))
        ax = axes[1, k]
        image = ax.imshow(ev.theta[-1].reshape(rows, cols), origin="lower", cmap="RdBu",
                          vmin=-math.pi / 2, vmax=math.pi / 2)
        ax.set(title=f"({letters[k + len(runs)]}) {title}, " + r"$\theta_i(T)$", xticks=[], yticks=[])
    fig.colorbar(image, ax=axes[1, :].tolist(), shrink=0.8, label=r"$\theta_i(T)$")
    return fig


def controls_and_order(controls: dict) -> plt.Figure:
    """(a) the controls ``u(t)`` and (b) ``1 - r(t)`` on a log scale, one line per named evaluation (at most
    three, in the baseline's, the learned controller's and the reference's colours)."""
    fig, (ax_u, ax_r) = plt.subplots(1, 2)
    styles = [(COLORS["baseline"], "-"), (COLORS["nnc"], "--"), (COLORS["reference"], ":")]
    for (name, ev), (color, ls) in zip(controls.items(), styles):
        ax_u.plot(ev.t_u, ev.u, color=color, ls=ls, label=name)
        r = np.abs(np.exp(1j * ev.theta).mean(1))
        ax_r.plot(ev.t, 1 - r, color=color, ls=ls, label=name)
    ax_u.set(xlabel="$t$", ylabel="$u(t)$", title="(a) control")
    ax_r.set(xlabel="$t$", ylabel="$1 - r(t)$", yscale="log", title="(b) order parameter")
    ax_u.legend(fontsize=8)
    fig.tight_layout()
    return fig
