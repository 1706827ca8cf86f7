"""The conformal prediction bands of a predictor over time (the paper's Fig. 14)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .colors import COLORS

__all__ = ["conformal_bands"]


def conformal_bands(t: np.ndarray, predictor: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                    test_paths: np.ndarray, *, level: str = "90 %") -> plt.Figure:
    """One panel per state: test paths ``(paths, steps, states)``, the band ``lower..upper`` and the predictor,
    each ``(steps, states)`` on the times ``t`` (:func:`neuralcontrol.conformal_intervals` gives the band); one
    legend below the panels, which the paths fill."""
    states = predictor.shape[1]
    fig, axes = plt.subplots(1, states, squeeze=False, layout="constrained")
    for i, ax in enumerate(axes[0]):
        lines = ax.plot(t, test_paths[:, :, i].T, color=COLORS["reference"], lw=0.5, alpha=0.5)
        if lines:
            lines[0].set_label("test paths")  # one entry for all of them
        ax.fill_between(t, lower[:, i], upper[:, i], color=COLORS["baseline"], alpha=0.25, label=f"{level} interval")
        ax.plot(t, predictor[:, i], color=COLORS["baseline"], lw=2, label="mean of $M$ paths")
        ax.set(xlabel="$t$", ylabel=f"$x_{i + 1}(t)$", title=f"({'abcdefgh'[i]}) $x_{i + 1}$")
    legend = fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=3)
    for handle, text in zip(legend.legend_handles, legend.get_texts()):
        if text.get_text() == "test paths":
            handle.set(linewidth=1.5, alpha=0.8)  # a test path's thin line, made visible in the legend
    return fig
