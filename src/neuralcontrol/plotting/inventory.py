"""Sourcing policies: a training's cost per period against the optimum with one path's orders, and the orders of
several policies over time (the paper's Figs. 5 and 6)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .colors import COLORS

__all__ = ["learning_curve_and_path", "sourcing_orders"]


def learning_curve_and_path(history: list[float], optimum: float, inventory: np.ndarray,
                            orders: np.ndarray) -> plt.Figure:
    """(a) cost per period against epochs with the optimum, (b) the orders and the inventory of one path."""
    fig, (ax_a, ax_b) = plt.subplots(1, 2)
    ax_a.plot(np.arange(1, len(history) + 1), history, color=COLORS["nnc"], lw=1, label="NNC (training loss)")
    ax_a.axhline(optimum, color=COLORS["optimum"], ls="--", label=f"base-stock optimum {optimum:g}")
    ax_a.set(xscale="log", yscale="log", xlabel="epoch", ylabel="cost per period", title="(a)")
    ax_a.legend()
    k = np.arange(len(orders))
    ax_b.step(k, orders, where="post", color=COLORS["optimum"], label="order $q_k$")
    ax_b.plot(np.arange(len(inventory)), inventory, color=COLORS["baseline"], ls="--", label="inventory $I_k$")
    ax_b.set(xlabel="period $k$", ylabel="units", title="(b)")
    ax_b.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # beside the panel: the path fills it
    fig.tight_layout()
    return fig


def sourcing_orders(orders: dict[str, np.ndarray], periods: int = 100) -> plt.Figure:
    """(a) regular and (b) expedited orders ``(periods, 2)`` over the first ``periods`` periods, one line per
    policy (the NNC, CDI and DP in their roles' colours)."""
    fig, axes = plt.subplots(1, 2)
    colors = {"NNC": COLORS["nnc"], "CDI": COLORS["baseline"], "DP": COLORS["optimum"]}
    for name, u in orders.items():
        for ax, j in zip(axes, (0, 1)):
            ax.step(np.arange(periods), u[:periods, j], where="post", color=colors.get(name), lw=1.2,
                    alpha=0.85, label=name)
    axes[0].set(xlabel="period $k$", ylabel="regular order $q^r_k$", title="(a)")
    axes[1].set(xlabel="period $k$", ylabel="expedited order $q^e_k$", title="(b)")
    axes[0].legend()
    fig.tight_layout()
    return fig
