"""The book's figure style: one set of matplotlib settings and colours named by role, so every section draws
the optimum and the learned controller alike, and the plot every seed study shows."""

from __future__ import annotations

import sys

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
    """Apply the book's matplotlib style to every later figure.

    In an IPython shell (a notebook's kernel), also show inline figures as pixel-doubled ("retina") PNGs whose
    width and height metadata are the 1x size, so that a high-density screen draws them sharp at the same size in
    CSS px (``figure.dpi`` stays 100: one CSS px per figure px). Outside IPython nothing else changes, and the
    files :func:`~neuralcontrol.save_figure` writes (at ``savefig.dpi``) never do."""
    mpl.rcParams.update(BOOK_STYLE)
    _show_inline_at_2x()


def _show_inline_at_2x() -> None:
    """Switch the current IPython shell's inline figures to the retina PNG format; without a shell, do nothing."""
    ipython = sys.modules.get("IPython")  # not imported: no shell is running, and none is started here
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is None:
        return
    try:
        from IPython.core.pylabtools import select_figure_formats
        from matplotlib_inline.config import InlineBackend
    except ImportError:  # no inline backend: nothing draws figures into cell outputs
        return
    config = InlineBackend.instance(parent=shell)
    # the inline backend reads figure_formats when it loads, at a notebook's first figure (often after this call)
    config.figure_formats = {"retina"}
    # and a backend loaded before this call takes the formats from the shell's formatters, set here
    select_figure_formats(shell, config.figure_formats, **config.print_figure_kwargs)


def plot_seed_values(values, within, *, label: str, book=None, paper=None, band=None, limit=None,
                     limit_label: str = "claim", log: bool = False, missing: int = 0, counts: bool = True,
                     legend: bool = True, ax=None) -> plt.Figure:
    """One result over seeds: a box and every seed as a point (filled: within the paper's claim; open: not),
    the book's own run as a diamond, the paper's value as a dashed line with its tolerance ``band``
    ``(low, high)`` shaded, and a claim's threshold ``limit`` as a dotted line labelled ``limit_label``, each
    where given; ``label`` is the y-axis label (the quantity in words).

    The legend stands beside the axes, so that it never covers a seed (``legend=False``: none, for a figure that
    draws one legend for all its panels). With ``counts`` its entries count the seeds within the claim and
    outside it, and ``missing`` seeds that gave no value (not among ``values``) get an entry of their own."""
    import numpy as np

    values, within = np.asarray(values, dtype=float), np.asarray(within, dtype=bool)
    if values.shape != within.shape:
        raise ValueError(f"within must have one flag per value: {within.shape} != {values.shape}")
    if ax is None:
        fig, ax = plt.subplots(figsize=(2.6, 3.0))
    else:
        fig = ax.figure
    ax.boxplot(values, positions=[0], widths=0.5, showfliers=False, medianprops={"color": COLORS["reference"]})
    jitter = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
    ax.scatter(jitter[within], values[within], color=COLORS["nnc"], s=18, zorder=3,
               label=f"seed within the claim ({within.sum()})" if counts else "seed within the claim")
    ax.scatter(jitter[~within], values[~within], facecolors="none", edgecolors=COLORS["nnc"], s=18, zorder=3,
               label=f"seed outside it ({(~within).sum()})" if counts else "seed outside the claim")
    if counts and missing:
        # an entry without a mark: such a seed has no point to draw
        ax.plot([], [], ls="none", label=f"{missing} seed{'s' if missing > 1 else ''} gave no value")
    if paper is not None:
        ax.axhline(paper, color=COLORS["optimum"], ls="--", lw=1, label="paper's value")
    if band is not None:
        ax.axhspan(*band, color=COLORS["reference"], alpha=0.15, lw=0, label="paper's tolerance")
    if limit is not None:
        ax.axhline(limit, color=COLORS["optimum"], ls=":", lw=1.4, label=limit_label)
    if book is not None:
        ax.scatter([0.32], [book], marker="D", color=COLORS["baseline"], s=30, zorder=4, label="this book's run")
    if log:
        ax.set_yscale("log")
    ax.set_xticks([])
    ax.set_xlim(-0.6, 0.6)
    ax.set_ylabel(label)
    if legend:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.03, 1.0), borderaxespad=0.0)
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

    class SetupFrame(pd.DataFrame):  # names and values are Python: the page shows them as code
        @property
        def _constructor(self):
            return SetupFrame

        def _repr_html_(self) -> str:
            from .tables import Table
            return Table(pd.DataFrame(self), code_index=True, code_columns=[c for c in self.columns
                                                                            if c == "value"])._repr_html_()

    return SetupFrame(pd.DataFrame(rows, columns=["parameter", "value"]).set_index("parameter"))
