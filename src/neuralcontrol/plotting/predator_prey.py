"""The predator–prey ABM under a removal controller: a snapshot of the grid, the counts of one realisation, a
training's progress and the loss over a grid of controllers (the paper's Figs. 3 and 4)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import patheffects

from ..dynamics.predator_prey import REPLICA
from .colors import COLORS

__all__ = ["abm_snapshot", "abm_counts", "removal_training", "removal_loss_surface"]

PREY, PREDATORS, RICH = 0, 1, 2  # the columns of the ABM's counts


def abm_snapshot(abm, state, replica: int = 0, window: int = 51) -> plt.Figure:
    """Nutrient-rich (green) and poor (brown) cells with prey and predators of one replica of an
    :class:`~neuralcontrol.dynamics.ABMState`, in a ``window x window`` corner of the grid and on the whole grid;
    the legend below the panels, which the grid fills."""
    L = abm.L
    rich = (state.rich_from.view(state.replicas, L, L)[replica] <= state.t).numpy()
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 4.4), layout="constrained")
    cmap = plt.matplotlib.colors.ListedColormap(["#d2b48c", "#7cb342"])
    for ax, size in zip(axes, (window, L)):
        ax.imshow(rich[:size, :size], origin="lower", cmap=cmap, vmin=0, vmax=1,
                  extent=(0, size, 0, size), interpolation="nearest")
        for pool, color, label, marker in ((state.prey, "white", "prey", "o"),
                                           (state.predators, "black", "predators", "^")):
            x, y = abm.positions(pool)
            sel = (pool[REPLICA] == replica) & (x < size) & (y < size)
            ax.scatter(x[sel].numpy(), y[sel].numpy(), s=14 if size == window else 0.3,
                       c=color, marker=marker, edgecolors="none" if size == L else "k",
                       linewidths=0.3, label=label)
        ax.set(xlim=(0, size), ylim=(0, size), xticks=[], yticks=[],
               title=f"{size} × {size}" + (" (the paper's window)" if size == window else " (the simulated grid)"))
        ax.grid(False)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=2, frameon=True,
               facecolor="#d2b48c")  # the nutrient-poor colour: white prey show on it, as on the grid
    return fig


def abm_counts(counts: np.ndarray, onset: int, targets, paper_targets=None) -> plt.Figure:
    """(b) prey and predators of one realisation's counts ``(steps + 1, 3)`` with the control's onset and the
    targets (``paper_targets`` dotted, where given), and the nutrient-rich cells beside them."""
    k = np.arange(counts.shape[0])
    fig, (ax, ax_rich) = plt.subplots(1, 2, figsize=(8.0, 3.4), gridspec_kw={"width_ratios": [2, 1]})
    ax.plot(k, counts[:, PREY], color=COLORS["baseline"], lw=1.0, label="prey $b_k$")
    ax.plot(k, counts[:, PREDATORS], color=COLORS["nnc"], lw=1.0, label="predators $c_k$")
    ax.axhline(targets[0], color=COLORS["baseline"], ls="--", lw=1.0, label=r"$\bar b^*$ (ours)")
    ax.axhline(targets[1], color=COLORS["nnc"], ls="--", lw=1.0, label=r"$\bar c^*$ (ours)")
    if paper_targets is not None:
        ax.axhline(paper_targets[0], color=COLORS["baseline"], ls=":", lw=1.0, label="paper's targets")
        ax.axhline(paper_targets[1], color=COLORS["nnc"], ls=":", lw=1.0)
    ax.axvline(onset, color=COLORS["reference"], ls="--", lw=1.0)
    ax.set(xlabel="time step $k$", ylabel="individuals", title="(b) prey and predators")
    ax.legend(fontsize=7, ncol=2)
    ax_rich.plot(k, counts[:, RICH], color="#7cb342", lw=1.0)
    ax_rich.axvline(onset, color=COLORS["reference"], ls="--", lw=1.0)
    ax_rich.set(xlabel="time step $k$", ylabel="nutrient-rich cells $a_k$", title="nutrient-rich cells")
    fig.tight_layout()
    return fig


def removal_training(history: list[float], reached: list[tuple[float, float]], targets) -> plt.Figure:
    """(a) J2 and (b) the reached prey and predators minus their targets, over the epochs of a training
    (:meth:`~neuralcontrol.RemovalLoss.record` gives ``reached``)."""
    fig, (ax_j, ax_m) = plt.subplots(1, 2)
    ax_j.semilogy(np.arange(len(history)), history, color=COLORS["nnc"], marker=".")
    ax_j.set(xlabel="epoch", ylabel="$J_2$", title="(a) training loss")
    r = np.asarray(reached)
    ax_m.plot(r[:, 0] - targets[0], color=COLORS["baseline"], marker=".", label=r"$\bar b - \bar b^*$")
    ax_m.plot(r[:, 1] - targets[1], color=COLORS["nnc"], marker=".", label=r"$\bar c - \bar c^*$")
    ax_m.axhline(0, color=COLORS["reference"], lw=1.0)
    ax_m.set(xlabel="epoch", ylabel="reached minus target", title="(b) reached state")
    ax_m.legend()
    fig.tight_layout()
    return fig


def removal_loss_surface(grid, trained, paper_w=None) -> plt.Figure:
    """log10 J2 over a :func:`~neuralcontrol.removal_grid_search` grid, with its arg-min, its fitted-plane
    optimum, the ``trained`` ``w`` and (where given) the paper's ``w``; the legend below the plot, off the
    surface."""
    fig, ax = plt.subplots(figsize=(5.2, 4.6), layout="constrained")
    dw1, dw2 = np.diff(grid.w1s).mean(), np.diff(grid.w2s).mean()
    image = ax.imshow(np.log10(grid.J).T, origin="lower", aspect="auto", cmap="viridis",
                      extent=(grid.w1s[0] - dw1 / 2, grid.w1s[-1] + dw1 / 2,
                              grid.w2s[0] - dw2 / 2, grid.w2s[-1] + dw2 / 2))
    fig.colorbar(image, ax=ax, label=r"$\log_{10} J_2$")
    # a black rim keeps the white square visible in the legend, on white, as well as on the surface
    ax.plot(*grid.best, marker="s", ms=9, mfc="none", mec="white", mew=2, ls="none", label="grid arg-min",
            path_effects=[patheffects.withStroke(linewidth=3.5, foreground="black")])
    ax.plot(*grid.fitted_optimum, marker="D", ms=7, mfc="none", mec="orange", mew=2, ls="none",
            label="fitted-plane optimum")
    ax.plot(*trained, marker="*", ms=13, color=COLORS["nnc"], ls="none", label="trained NNC")
    if paper_w is not None:
        ax.plot(*paper_w, marker="o", ms=8, mfc="none", mec="black", mew=1.5, ls="none", label="paper's trained $w$")
    ax.set(xlabel="$w_1$ (prey removal)", ylabel="$w_2$ (predator removal)")
    ax.grid(False)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=9)
    return fig
