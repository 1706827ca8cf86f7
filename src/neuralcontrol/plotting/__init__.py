"""One figure style for the whole book, and ``save_figure`` for citable, stable figure files."""

from __future__ import annotations

import os
import re
from pathlib import Path

import matplotlib as mpl
import matplotlib.pyplot as plt

__all__ = ["BOOK_STYLE", "COLORS", "use_book_style", "save_figure", "plot_seed_values"]

#: Colours named by role, so every section draws the optimum and the learned controller alike.
COLORS = {
    "optimum": "#000000",
    "nnc": "#d62728",
    "baseline": "#1f77b4",
    "reference": "#7f7f7f",
}

#: The matplotlib settings of every figure in the book (:func:`neuralcontrol.use_book_style` applies them).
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

_LABEL = re.compile(r"^[a-z0-9][a-z0-9-]*$")


def use_book_style() -> None:
    """Apply the book's matplotlib style to every later figure."""
    mpl.rcParams.update(BOOK_STYLE)


FIGURES_ENV = "NEURALCONTROL_FIGURES"  # set by ``python -m neuralcontrol reproduce`` to redirect the figures


def save_figure(fig: plt.Figure, label: str, directory: str | os.PathLike | None = None) -> dict[str, Path]:
    """Write ``<directory>/<label>.png`` and ``.pdf``; ``label`` is the figure's stable name.

    ``directory`` defaults to ``$NEURALCONTROL_FIGURES`` if set, else ``figures`` (a notebook runs in ``book/``,
    so its figures land in ``book/figures/``, where the book's build finds them).

    The label is the one used as the figure's ``{numref}`` target, so it must be lowercase letters,
    digits and hyphens (e.g. ``fig-beverton-holt``). The PDF carries no creation date, so saving the
    same figure twice gives the same bytes.
    """
    if not isinstance(label, str) or not _LABEL.match(label):
        raise ValueError(f"label must be lowercase letters, digits and hyphens, got {label!r}")
    directory = Path(directory if directory is not None else os.environ.get(FIGURES_ENV, "figures"))
    directory.mkdir(parents=True, exist_ok=True)
    paths = {"png": directory / f"{label}.png", "pdf": directory / f"{label}.pdf"}
    fig.savefig(paths["png"], metadata={"Software": None})
    fig.savefig(paths["pdf"], metadata={"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None})
    return paths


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

