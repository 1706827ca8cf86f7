"""States and controls of several controllers side by side: the figure of every section that compares a learned
controller with the optimum and its baselines (the paper's Figs. 2, 9 (a) and 13)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["Trace", "states_and_controls"]


@dataclass
class Trace:
    """One controller's trajectory: the states ``x`` (``(len(t),)``, or ``(len(t), k)`` for ``k`` lines) on the
    times ``t`` and the control ``u`` (``None``: none) on ``t_u``. ``t_u`` defaults to the first ``len(u)``
    times of ``t``, or with ``stairs`` (a control held over each interval) to its first ``len(u) + 1``. ``style``:
    matplotlib's line properties in both panels (``color``, ``ls``, ``marker``, ...), ``control_style`` instead
    of them in the control panel (a stairs control takes no marker)."""

    label: Optional[str]
    t: Sequence[float]
    x: Optional[np.ndarray]
    u: Optional[np.ndarray] = None
    t_u: Optional[Sequence[float]] = None
    stairs: bool = False
    style: dict = field(default_factory=dict)
    control_style: Optional[dict] = None

    def draw(self, ax_x: plt.Axes, ax_u: plt.Axes) -> None:
        t = np.asarray(self.t)
        if self.x is not None:
            x = np.asarray(self.x)
            for j, column in enumerate(x.T if x.ndim == 2 else [x]):  # one legend entry for all the states
                ax_x.plot(t, column, label=self.label if j == 0 else None, **self.style)
        if self.u is None:
            return
        u = np.asarray(self.u)
        style = self.style if self.control_style is None else self.control_style
        if self.stairs:
            edges = np.asarray(self.t_u) if self.t_u is not None else t[: len(u) + 1]
            if len(edges) != len(u) + 1:
                raise ValueError(f"t_u: a stairs control of {len(u)} values needs {len(u) + 1} edges")
            ax_u.stairs(u, edges, baseline=None, label=self.label, **style)
        else:
            ax_u.plot(np.asarray(self.t_u) if self.t_u is not None else t[: len(u)], u, label=self.label, **style)


def states_and_controls(traces: Sequence[Trace], *, time_label: str = "$t$", state_label: str = "$x(t)$",
                        control_label: str = "$u(t)$", titles: tuple[str, str] = ("(a) state", "(b) control"),
                        legend: Optional[str] = "control", legend_kw: Optional[dict] = None) -> plt.Figure:
    """(a) the states and (b) the controls of each :class:`Trace`, in the order given, with the legend in the
    ``"state"`` panel, the ``"control"`` panel, ``"both"`` or neither (``None``). The axis labels are TeX, by
    default t, x(t) and u(t)."""
    if legend not in ("state", "control", "both", None):
        raise ValueError(f"legend must be 'state', 'control', 'both' or None, got {legend!r}")
    fig, (ax_x, ax_u) = plt.subplots(1, 2)
    for trace in traces:
        trace.draw(ax_x, ax_u)
    ax_x.set(xlabel=time_label, ylabel=state_label, title=titles[0])
    ax_u.set(xlabel=time_label, ylabel=control_label, title=titles[1])
    for ax in {"state": [ax_x], "control": [ax_u], "both": [ax_x, ax_u], None: []}[legend]:
        ax.legend(**(legend_kw or {}))
    fig.tight_layout()
    return fig
