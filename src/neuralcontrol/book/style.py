"""The book's figure style: one set of matplotlib settings and colours named by role, so every section draws
the optimum and the learned controller alike, and the plot every seed study shows."""

from __future__ import annotations

import matplotlib as mpl
import matplotlib.pyplot as plt

from ..plotting import COLORS  # the library's figures and the book's name the same roles alike

__all__ = ["BOOK_STYLE", "COLORS", "use_book_style", "plot_seed_values", "setup_table"]

#: The matplotlib settings of every figure in the book (:func:`use_book_style` applies them).
BOOK_STYLE = {
    "figure.figsize": (8.0, 3.2),
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.frameon": False,
    "lines.linewidth": 1.8,
    "pdf.fonttype": 42,  # embed TrueType, so text in the PDFs stays selectable
    "svg.hashsalt": "neuralcontrol",
}

def use_book_style() -> None:
    """Apply the book's matplotlib style to every later figure."""
    mpl.rcParams.update(BOOK_STYLE)


def plot_seed_values(values, within, *, label: str, book=None, paper=None, band=None, log: bool = False,
                     ax=None) -> plt.Figure:
    """One result over seeds: a box and every seed as a point (filled: within the paper's claim; open: not),
    the book's own run as a diamond and the paper's value as a dashed line, with its tolerance ``band``
    ``(low, high)`` shaded where there is one."""
    import numpy as np

    values, within = np.asarray(values, dtype=float), np.asarray(within, dtype=bool)
    if values.shape != within.shape:
        raise ValueError(f"within must have one flag per value: {within.shape} != {values.shape}")
    if ax is None:
        fig, ax = plt.subplots(figsize=(3.4, 3.0))
    else:
        fig = ax.figure
    ax.boxplot(values, positions=[0], widths=0.5, showfliers=False, medianprops={"color": COLORS["reference"]})
    jitter = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
    ax.scatter(jitter[within], values[within], color=COLORS["nnc"], s=18, zorder=3,
               label=f"seed within the claim ({within.sum()})")
    ax.scatter(jitter[~within], values[~within], facecolors="none", edgecolors=COLORS["nnc"], s=18, zorder=3,
               label=f"seed outside it ({(~within).sum()})")
    if band is not None:
        ax.axhspan(*band, color=COLORS["reference"], alpha=0.15, lw=0, label="paper's tolerance")
    if paper is not None:
        ax.axhline(paper, color=COLORS["optimum"], ls="--", lw=1, label="paper")
    if book is not None:
        ax.scatter([0.32], [book], marker="D", color=COLORS["baseline"], s=30, zorder=4, label="this book's run")
    if log:
        ax.set_yscale("log")
    ax.set_xticks([])
    ax.set_xlim(-0.6, 0.6)
    ax.set_ylabel(label)
    ax.legend(fontsize=7, loc="best")
    return fig


def setup_table(setup) -> "pd.DataFrame":
    """The parameters of a section's ``Setup`` (a dataclass, nested ones spread as ``config.lr``) as a table with
    one row per parameter, for the page to show what its experiment runs with."""
    import dataclasses

    import pandas as pd

    if not dataclasses.is_dataclass(setup) or isinstance(setup, type):
        raise ValueError(f"setup must be a dataclass instance, got {type(setup).__name__}")
    rows = []

    def spread(obj, prefix):
        for item in dataclasses.fields(obj):
            value = getattr(obj, item.name)
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                spread(value, f"{prefix}{item.name}.")
            else:
                rows.append((f"{prefix}{item.name}", value if isinstance(value, str) else repr(value)))

    spread(setup, "")
    return pd.DataFrame(rows, columns=["parameter", "value"]).set_index("parameter")
