"""A generalised Lotka–Volterra microbiome: its parameters, and abundances over a dosing course (the paper's
Figs. 10 and 11)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..dynamics import stitch

__all__ = ["glv_parameters", "glv_courses"]


def glv_parameters(names: list[str], growth: np.ndarray, susceptibility: np.ndarray,
                   interactions: np.ndarray) -> plt.Figure:
    """(a) the growth rates ``(n,)``, (b) the susceptibilities ``(n,)`` and (c) the interaction matrix ``(n, n)``
    as diverging heat maps, the species ``names`` on the axes."""
    fig, axes = plt.subplots(1, 3, figsize=(8.0, 4.4), gridspec_kw={"width_ratios": [1, 1, 4]})
    n = len(names)
    panels = [(np.asarray(growth)[:, None], "(a) growth rate $b_i$"),
              (np.asarray(susceptibility)[:, None], r"(b) susceptibility $\epsilon_i$"),
              (interactions, "(c) interactions $m_{ij}$")]
    for ax, (values, title) in zip(axes, panels):
        limit = np.abs(values).max()
        image = ax.imshow(values, cmap="RdBu", vmin=-limit, vmax=limit, aspect="auto")
        ax.set_yticks(range(n), names, fontsize=9)
        ax.set_xticks(range(values.shape[1]), names if values.shape[1] == n else [""] * values.shape[1],
                      rotation=90, fontsize=9)
        ax.set_title(title)
        ax.grid(False)
        fig.colorbar(image, ax=ax, fraction=0.08 if values.shape[1] == 1 else 0.04)
    fig.tight_layout()
    return fig


def glv_courses(courses: dict, names: list[str], *, highlight: int | None = None,
                shaded: tuple[float, float] | None = None, floor: float = 1e-12, top: float = 20.0) -> plt.Figure:
    """Abundances on a log scale (from ``floor`` to ``top``), one panel per named course (a list of the course's
    :class:`~neuralcontrol.Solution` pieces, stitched), two panels to a row, the legend in the panel after the
    last; species ``highlight`` in a thick black line, the interval ``shaded`` (a treatment) in grey."""
    # two courses to a row at the book's width, so that titles, ticks and legend keep their size on the page;
    # the legend takes the panel left free (or a row of its own)
    rows = (len(courses) + 2) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(8.0, 3.3 * rows), squeeze=False)
    panels = axes.ravel()
    colors = plt.cm.tab20(np.linspace(0, 1, len(names)))
    for ax, (title, pieces) in zip(panels, courses.items()):
        whole = stitch(pieces)
        t, x = whole.t.numpy(), whole.x[:, 0].detach().numpy()
        for i, name in enumerate(names):
            ax.semilogy(t, np.maximum(x[:, i], floor), color="k" if i == highlight else colors[i],
                        lw=2.2 if i == highlight else 1.0, label=name)
        if shaded is not None:
            ax.axvspan(*shaded, color="#dddddd", zorder=0)
        ax.set(xlabel="time (days)", ylabel="abundance", title=title, ylim=(floor, top))
    legend = panels[len(courses)]
    legend.axis("off")
    legend.legend(*panels[0].get_legend_handles_labels(), ncol=2, loc="center", fontsize=9, frameon=False)
    for ax in panels[len(courses) + 1:]:
        ax.axis("off")
    fig.tight_layout()
    return fig
