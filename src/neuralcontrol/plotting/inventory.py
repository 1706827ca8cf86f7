"""Sourcing policies: a training's cost per period against the optimum with one path's orders, and the orders of
several policies over time (the paper's Figs. 5 and 6)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from .colors import COLORS

__all__ = ["learning_curve_and_path", "sourcing_orders"]


def learning_curve_and_path(history: list[float], optimum: float, inventory: np.ndarray,
                            orders: np.ndarray) -> plt.Figure:
    """(a) cost per period against epochs with the optimum, (b) the orders and the inventory of one path."""
    fig, (ax_a, ax_b) = plt.subplots(1, 2)
    ax_a.plot(np.arange(1, len(history) + 1), history, color=COLORS["nnc"], lw=1, label="NNC (training loss)")
    ax_a.axhline(optimum, color=COLORS["optimum"], ls="--", label=f"base-stock optimum {optimum:g}")
    ax_a.set(xscale="log", yscale="log", xlabel="epoch", ylabel="cost per period", title="(a) training cost")
    ax_a.legend()
    k = np.arange(len(orders))
    ax_b.step(k, orders, where="post", color=COLORS["optimum"], label="order $q_k$")
    ax_b.plot(np.arange(len(inventory)), inventory, color=COLORS["baseline"], ls="--", label="inventory $I_k$")
    ax_b.set(xlabel="period $k$", ylabel="units", title="(b) orders and inventory of one path")
    ax_b.yaxis.set_major_locator(MaxNLocator(integer=True))  # orders and stock are whole units
    ax_b.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # beside the panel: the path fills it
    fig.tight_layout()
    return fig


def sourcing_orders(orders: dict[str, np.ndarray], periods: int = 100, *, spread: float = 0.2) -> plt.Figure:
    """(a) regular and (b) expedited orders ``(periods, 2)`` over the first ``periods`` periods, one step line per
    policy (the NNC, CDI and DP in their roles' colours), with one legend below both panels.

    Whole-unit orders of two policies often agree, and their lines would merge: each policy's line is drawn
    shifted by a multiple of ``spread`` (the first highest, centred on the true values: two policies +-0.1 with
    the default), and its legend entry gives the shift. ``spread=0`` draws the values as they are."""
    fig, axes = plt.subplots(1, 2, layout="constrained")
    colors = {"NNC": COLORS["nnc"], "CDI": COLORS["baseline"], "DP": COLORS["optimum"]}
    shifts = spread * ((len(orders) - 1) / 2 - np.arange(len(orders)))
    for (name, u), shift in zip(orders.items(), shifts):
        label = name if shift == 0 else f"{name} (shifted {shift:+.2g})".replace("-", "\N{MINUS SIGN}")
        for ax, j in zip(axes, (0, 1)):
            ax.step(np.arange(periods), np.asarray(u)[:periods, j] + shift, where="post", color=colors.get(name),
                    lw=1.2, alpha=0.9, label=label)
    axes[0].set(xlabel="period $k$", ylabel="regular order $q^r_k$", title="(a) regular orders")
    axes[1].set(xlabel="period $k$", ylabel="expedited order $q^e_k$", title="(b) expedited orders")
    for ax, j in zip(axes, (0, 1)):
        values = np.concatenate([np.asarray(u)[:periods, j] for u in orders.values()])
        if values.size:  # half a unit beyond the orders: the shifted lines stay inside, every order has its tick
            ax.set_ylim(values.min() - 0.5, values.max() + 0.5)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))  # orders are whole units
    # below the panels: the order lines fill both
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=max(len(orders), 1))
    return fig
