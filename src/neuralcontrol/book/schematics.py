"""The paper's schematic figures (Figs. 1, 4 (a), 7 and 8), redrawn with matplotlib.

The paper ships these diagrams as images that are not part of this companion; they are drawn here from
their captions and the surrounding text, so that every figure of the book is produced by code. They
show structure, not results: nothing is computed or trained.

Each public function returns a new :class:`matplotlib.figure.Figure`:

* :func:`discrete_time_control`: Fig. 1, a neural network controller (NNC) in a discrete-time loop,
  (a) its structure, (b) unrolled open loop, (c) unrolled closed loop;
* :func:`predator_prey_controller`: Fig. 4 (a), the predator-prey NNC with its straight-through
  estimator;
* :func:`continuous_time_control`: Fig. 7, the continuous-time analogue with a neural ODE controller
  (NODEC) and one explicit Euler step;
* :func:`block_move`: Fig. 8, the block-move problem of the paper's §3.1.

Every panel is one axes in data units with an equal aspect ratio, so boxes keep their shape and arrows
end exactly on box edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyBboxPatch, Polygon, Rectangle

from .style import COLORS

__all__ = ["discrete_time_control", "predator_prey_controller", "continuous_time_control", "block_move"]

# Roles, not decoration: the controller is red as in the book's plots, the system's map blue.
_NNC_FACE, _NNC_EDGE = "#fbe4e4", COLORS["nnc"]
_SYS_FACE, _SYS_EDGE = "#e4eef8", COLORS["baseline"]
_STATE_FACE, _STATE_EDGE = "#f3f3f3", "#444444"
_SKIP = COLORS["reference"]
_INK = "#222222"
_FONT = 11


# --------------------------------------------------------------------------------------------------
# Drawing helpers
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Box:
    """A drawn box's geometry: centre ``(x, y)``, width ``w`` and height ``h``; edge points for arrows."""

    x: float
    y: float
    w: float
    h: float

    def left(self, dy: float = 0.0) -> tuple[float, float]:
        return (self.x - self.w / 2, self.y + dy)

    def right(self, dy: float = 0.0) -> tuple[float, float]:
        return (self.x + self.w / 2, self.y + dy)

    def top(self, dx: float = 0.0) -> tuple[float, float]:
        return (self.x + dx, self.y + self.h / 2)

    def bottom(self, dx: float = 0.0) -> tuple[float, float]:
        return (self.x + dx, self.y - self.h / 2)


@dataclass(frozen=True)
class _Node:
    """A drawn circle: centre and radius; :meth:`toward` gives the edge point facing another point."""

    x: float
    y: float
    r: float

    def toward(self, point: tuple[float, float]) -> tuple[float, float]:
        d = np.subtract(point, (self.x, self.y))
        d = d / np.hypot(*d)
        return (self.x + self.r * d[0], self.y + self.r * d[1])

    def left(self) -> tuple[float, float]:
        return (self.x - self.r, self.y)

    def right(self) -> tuple[float, float]:
        return (self.x + self.r, self.y)

    def top(self) -> tuple[float, float]:
        return (self.x, self.y + self.r)

    def bottom(self) -> tuple[float, float]:
        return (self.x, self.y - self.r)


def _panel(ax, xlim, ylim, label: str | None = None, title: str | None = None) -> None:
    """An empty drawing area in data units, equal aspect, with an optional ``(a)``-style label and a
    title beside it."""
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.axis("off")
    if label is not None:
        ax.text(0.0, 1.0, label, transform=ax.transAxes, ha="left", va="top", fontsize=_FONT + 1,
                fontweight="bold", color=_INK)
    if title is not None:
        ax.annotate(title, xy=(0.0, 1.0), xycoords="axes fraction", xytext=(26, 0), textcoords="offset points",
                    ha="left", va="top", fontsize=_FONT, color=_INK)


def _stacked(width: float, xlim, ylims, gap: float = 0.25):
    """A figure of ``len(ylims)`` panels stacked top to bottom, all with x-range ``xlim``.

    Each axes gets exactly the height its y-range needs at equal aspect, so the panels share one scale
    and line up; ``gap`` is the space between panels in inches.
    """
    xspan = xlim[1] - xlim[0]
    heights = [width * (top - bottom) / xspan for bottom, top in ylims]
    total = sum(heights) + gap * (len(heights) - 1)
    total = float(np.ceil(total * 10) / 10)  # a round figure size; the spare sliver stays blank at the bottom
    fig = plt.figure(figsize=(width, total))
    axes, y = [], total
    for h in heights:
        y -= h
        axes.append(fig.add_axes((0.0, y / total, 1.0, h / total)))
        y -= gap
    return fig, axes


def _box(ax, x, y, w, h, text="", *, face=_STATE_FACE, edge=_STATE_EDGE, fontsize=_FONT, lw=1.3,
         ls="-", rounding=0.12, zorder=3) -> _Box:
    """A rounded box centred at ``(x, y)`` with centred (mathtext) ``text``."""
    patch = FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle=f"round,pad=0,rounding_size={rounding}",
                           facecolor=face, edgecolor=edge, linewidth=lw, linestyle=ls, zorder=zorder)
    ax.add_patch(patch)
    if text:
        ax.text(x, y, text, ha="center", va="center", fontsize=fontsize, color=_INK, zorder=zorder + 1)
    return _Box(x, y, w, h)


def _circle(ax, x, y, r, text="", *, face="white", edge=_INK, fontsize=_FONT, lw=1.2, zorder=3) -> _Node:
    """A circle centred at ``(x, y)`` with centred ``text``."""
    ax.add_patch(Circle((x, y), r, facecolor=face, edgecolor=edge, linewidth=lw, zorder=zorder))
    if text:
        ax.text(x, y, text, ha="center", va="center", fontsize=fontsize, color=_INK, zorder=zorder + 1)
    return _Node(x, y, r)


def _arrow(ax, *points, color=_INK, lw=1.4, ls="-", head=0.17, width=0.065, zorder=2) -> None:
    """A polyline through ``points`` with a solid triangular head whose tip is exactly the last point.

    The head is a polygon in data units (the panels have equal aspect), so dashed lines still get a
    solid head and the tip lands on the box edge rather than short of or inside it.
    """
    pts = np.asarray(points, dtype=float)
    tip, prev = pts[-1], pts[-2]
    d = (tip - prev) / np.hypot(*(tip - prev))
    n = np.array([-d[1], d[0]])
    base = tip - head * d
    line = np.vstack([pts[:-1], base + 0.02 * d])  # the shaft ends inside the head, not at its tip
    ax.plot(line[:, 0], line[:, 1], color=color, lw=lw, ls=ls, solid_capstyle="butt", zorder=zorder)
    ax.add_patch(Polygon([tip, base + width * n, base - width * n], closed=True, facecolor=color,
                         edgecolor=color, lw=0.5, zorder=zorder))


def _line(ax, *points, color=_INK, lw=1.4, ls="-", zorder=2) -> None:
    """A polyline without a head."""
    pts = np.asarray(points, dtype=float)
    ax.plot(pts[:, 0], pts[:, 1], color=color, lw=lw, ls=ls, solid_capstyle="butt", zorder=zorder)


def _text(ax, x, y, text, *, fontsize=_FONT, ha="center", va="center", color=_INK, **kwargs) -> None:
    ax.text(x, y, text, ha=ha, va=va, fontsize=fontsize, color=color, zorder=5, **kwargs)


def _network_icon(ax, box: _Box, layers=(2, 3, 3, 1), *, margin=0.18, r=0.065) -> None:
    """A small fully connected network drawn inside ``box``: the "this is a neural network" glyph."""
    xs = np.linspace(box.x - box.w / 2 + margin, box.x + box.w / 2 - margin, len(layers))
    height = box.h - 2 * margin
    columns = []
    for x, n in zip(xs, layers):
        ys = box.y + (np.linspace(-height / 2, height / 2, n) if n > 1 else np.zeros(1))
        columns.append([(x, y) for y in ys])
    for a, b in zip(columns[:-1], columns[1:]):
        for p in a:
            for q in b:
                ax.plot([p[0], q[0]], [p[1], q[1]], color=_NNC_EDGE, lw=0.6, alpha=0.55, zorder=4)
    for column in columns:
        for p in column:
            ax.add_patch(Circle(p, r, facecolor="white", edgecolor=_NNC_EDGE, lw=0.9, zorder=5))


def _nnc_box(ax, x, y, w, h, *, icon=True, text="NNC", fontsize=_FONT) -> _Box:
    box = _box(ax, x, y, w, h, "" if icon else text, face=_NNC_FACE, edge=_NNC_EDGE, fontsize=fontsize)
    if icon:
        _network_icon(ax, box)
    return box


def _system_box(ax, x, y, w, h, text=r"$f(\cdot)$", fontsize=_FONT) -> _Box:
    return _box(ax, x, y, w, h, text, face=_SYS_FACE, edge=_SYS_EDGE, fontsize=fontsize)


def _state_box(ax, x, y, w, h, text, fontsize=_FONT) -> _Box:
    return _box(ax, x, y, w, h, text, face=_STATE_FACE, edge=_STATE_EDGE, fontsize=fontsize, rounding=0.18)


def _legend_line(ax, x, y, text, *, color, ls, length=0.6, fontsize=_FONT - 2) -> None:
    """One legend entry drawn by hand: a short line and its text, at ``(x, y)``."""
    _line(ax, (x, y), (x + length, y), color=color, ls=ls)
    _text(ax, x + length + 0.12, y, text, fontsize=fontsize, ha="left", color=color)


# --------------------------------------------------------------------------------------------------
# Fig. 1: discrete time
# --------------------------------------------------------------------------------------------------


def _unrolled_discrete(ax, closed: bool, steps: int = 3) -> None:
    """Panels (b) and (c) of Fig. 1: ``steps`` transitions ``x_k -> f -> x_{k+1}`` with one NNC each."""
    pitch, y_nnc = 2.9, 1.75
    states = [_state_box(ax, k * pitch, 0.0, 0.78, 0.5, rf"$x_{k}$") for k in range(steps + 1)]
    _text(ax, steps * pitch + 0.75, 0.0, r"$\cdots$", fontsize=_FONT + 2)
    for k in range(steps):
        xf = (k + 0.5) * pitch
        f = _system_box(ax, xf, 0.0, 0.9, 0.72)
        nnc = _nnc_box(ax, xf, y_nnc, 1.05, 0.72, icon=False, text="NNC", fontsize=_FONT - 1)
        if closed:
            # the state feeds the NNC, and goes on to f directly: the skip connection
            _arrow(ax, states[k].top(), (states[k].x, y_nnc), nnc.left())
            _arrow(ax, states[k].right(), f.left(), color=_SKIP, ls=(0, (4, 2.5)))
            label = rf"$\hat{{u}}_{k}(x_{k};w)$"
        else:
            _text(ax, xf, y_nnc + 1.0, rf"$k={k}$", fontsize=_FONT - 1)
            _arrow(ax, (xf, y_nnc + 0.8), nnc.top())
            _arrow(ax, states[k].right(), f.left())
            label = rf"$\hat{{u}}_{k}(w)$"
        _arrow(ax, nnc.bottom(), f.top())
        _text(ax, xf + 0.1, (nnc.bottom()[1] + f.top()[1]) / 2, label, ha="left", fontsize=_FONT - 1)
        _arrow(ax, f.right(), states[k + 1].left())


def _controller_chain(ax, source, x_controller, title, x_system, output, u_label):
    """Panel (a) of Figs. 1 and 7: ``source`` -> controller (network icon, ``title`` above) -> ``f`` -> output.

    ``output`` is ``(x, width, height, label)`` of the output box; returns the controller and ``f`` boxes.
    """
    controller = _nnc_box(ax, x_controller, 0.0, 1.9, 1.25)
    _text(ax, controller.x, controller.top()[1] + 0.3, title)
    f = _system_box(ax, x_system, 0.0, 1.1, 0.9)
    x_out, width, height, label = output
    out = _state_box(ax, x_out, 0.0, width, height, label)
    _arrow(ax, source.right(), controller.left())
    _arrow(ax, controller.right(), f.left())
    _text(ax, (controller.right()[0] + f.left()[0]) / 2, 0.26, u_label)
    _arrow(ax, f.right(), out.left())
    return controller, f


def _open_and_closed_loop(axes, xlim, ylims, titles, draw) -> None:
    """Panels (b) open loop and (c) closed loop of Figs. 1 and 7: ``draw(ax, closed)`` fills each."""
    for ax, closed, label, title, ylim in zip(axes, (False, True), ("(b)", "(c)"), titles, ylims):
        _panel(ax, xlim, ylim, label, title)
        draw(ax, closed)


def discrete_time_control() -> Figure:
    """Paper Fig. 1: a discrete-time control problem with a neural network controller (NNC).

    (a) The structure: the NNC ``û_k(·; w)`` produces the control that enters the state transition
    ``f``, which maps ``x_k`` to ``x_{k+1}``; the state also reaches ``f`` directly (dashed grey skip
    connection), which makes the unrolled dynamics ResNet-like. (b) Open loop: ``û_k(w)`` depends on the
    step ``k`` only. (c) Closed loop: ``û_k(x_k; w)`` is computed from the current state.
    """
    xlim = (-1.3, 9.6)
    ylims = [(-1.75, 1.55), (-0.55, 3.4), (-0.55, 2.65)]
    fig, axes = _stacked(8.0, xlim, ylims)
    ax = axes[0]
    _panel(ax, xlim, ylims[0], "(a)")
    x0 = 0.6
    state = _state_box(ax, x0, 0.0, 0.8, 0.5, r"$x_k$")
    nnc, f = _controller_chain(ax, state, 3.0, r"NNC  $\hat{u}_k(\cdot\,;w)$", 5.9,
                               (8.2, 1.05, 0.5, r"$x_{k+1}$"), r"$\hat{u}_k$")
    # skip connection: from the controller's input straight to f, under the NNC
    y_skip = -1.2
    _arrow(ax, state.bottom(), (x0, y_skip), (f.x, y_skip), f.bottom(), color=_SKIP, ls=(0, (4, 2.5)))
    _text(ax, nnc.x, y_skip - 0.3, "skip connection (state to $f$)", color=_SKIP, fontsize=_FONT - 1)

    titles = (r"open loop: $\hat{u}_k(w)$ depends on the step $k$ only",
              r"closed loop: $\hat{u}_k(x_k;w)$ is computed from the current state")
    _open_and_closed_loop(axes[1:], xlim, ylims[1:], titles, _unrolled_discrete)
    return fig


# --------------------------------------------------------------------------------------------------
# Fig. 4 (a): the predator-prey NNC
# --------------------------------------------------------------------------------------------------


def predator_prey_controller() -> Figure:
    """Paper Fig. 4 (a): the NNC of the predator-prey agent-based model.

    Inputs are the population sizes ``a_k``, ``b_k``, ``c_k`` of species A (nutrients), B (prey) and
    C (predators); hidden layers with activations ``σ`` lead to two outputs, ``û_1`` (prey) and
    ``û_2`` (predators), made integer by the straight-through estimator ``{x^+}``, which removes the
    fractional part of ``max(0, ·)`` in the forward pass and lets the gradient of ``max(0, ·)`` through.
    """
    xlim, ylim = (-2.9, 10.6), (-4.2, 3.75)
    fig, (ax,) = _stacked(8.0, xlim, [ylim])
    _panel(ax, xlim, ylim)
    r = 0.34
    x_in, x_h1, x_h2, x_out = 0.0, 2.3, 4.6, 6.9
    inputs = [_circle(ax, x_in, y, r, face=_STATE_FACE, edge=_STATE_EDGE) for y in (1.6, 0.0, -1.6)]
    hidden1 = [_circle(ax, x_h1, y, r, r"$\sigma$", face=_NNC_FACE, edge=_NNC_EDGE) for y in (2.4, 0.8, -0.8, -2.4)]
    hidden2 = [_circle(ax, x_h2, y, r, r"$\sigma$", face=_NNC_FACE, edge=_NNC_EDGE) for y in (2.4, 0.8, -0.8, -2.4)]
    outputs = [_circle(ax, x_out, y, 0.46, r"$\{x^+\}$", face="white", edge=_NNC_EDGE, fontsize=_FONT - 1,
                       lw=1.6) for y in (1.0, -1.0)]
    for layer_a, layer_b in ((inputs, hidden1), (hidden1, hidden2), (hidden2, outputs)):
        for a in layer_a:
            for b in layer_b:
                _line(ax, a.toward((b.x, b.y)), b.toward((a.x, a.y)), color="#9a9a9a", lw=0.8, zorder=1)

    names = ((r"$a_k$", "nutrients (A)"), (r"$b_k$", "prey (B)"), (r"$c_k$", "predators (C)"))
    for node, (symbol, species) in zip(inputs, names):
        _text(ax, node.x, node.y, symbol)
        _text(ax, node.x - r - 0.15, node.y, species, ha="right", fontsize=_FONT - 1)

    actions = ((r"$\hat{u}_1$", "prey added\nor removed"), (r"$\hat{u}_2$", "predators added\nor removed"))
    for node, (symbol, meaning) in zip(outputs, actions):
        end = (8.15, node.y)
        _arrow(ax, node.right(), end)
        _text(ax, end[0] + 0.1, node.y, symbol, ha="left", fontsize=_FONT + 1)
        _text(ax, end[0] + 0.72, node.y, meaning, ha="left", fontsize=_FONT - 2, linespacing=1.1)

    y_lab = 3.35
    _text(ax, x_in, y_lab, "inputs", fontsize=_FONT - 1)
    _text(ax, (x_h1 + x_h2) / 2, y_lab, r"hidden layers (activations $\sigma$)", fontsize=_FONT - 1)
    _text(ax, x_out, y_lab, "outputs", fontsize=_FONT - 1)
    _box(ax, 3.85, -3.55, 10.6, 1.05, "", face="white", edge="#bbbbbb", lw=0.9, rounding=0.1)
    _text(ax, 3.85, -3.55, "straight-through estimator $\\{x^+\\}$, with $x^+ = \\max\\{0, x\\}$:\n"
          "forward, the integer $x^+ - \\{x^+\\} = \\lfloor x^+ \\rfloor$;  backward, the gradient of $x^+$",
          fontsize=_FONT - 1, linespacing=1.5)
    return fig


# --------------------------------------------------------------------------------------------------
# Fig. 7: continuous time
# --------------------------------------------------------------------------------------------------


def _euler_step(ax, closed: bool) -> None:
    """Panels (b) and (c) of Fig. 7: one explicit Euler step ``x(t+h) = x(t) + h f(x(t), û)``."""
    y_nodec = 1.75
    state = _state_box(ax, 0.0, 0.0, 1.0, 0.55, r"$x(t)$")
    f = _system_box(ax, 3.0, 0.0, 1.0, 0.8)
    nodec = _nnc_box(ax, 3.0, y_nodec, 1.35, 0.72, icon=False, text="NODEC", fontsize=_FONT - 1)
    times_h = _box(ax, 5.35, 0.0, 0.85, 0.6, r"$\times\, h$", face="white", edge=_INK, lw=1.1)
    plus = _circle(ax, 7.05, 0.0, 0.26, "+", fontsize=_FONT + 2, lw=1.2)
    nxt = _state_box(ax, 8.85, 0.0, 1.45, 0.55, r"$x(t+h)$")
    if closed:
        _arrow(ax, state.top(), (state.x, y_nodec), nodec.left())
        _arrow(ax, state.right(), f.left(), color=_SKIP, ls=(0, (4, 2.5)))
        u = r"$\hat{u}(x(t);w)$"
    else:
        t_in = _state_box(ax, 0.0, y_nodec, 0.6, 0.5, r"$t$")
        _arrow(ax, t_in.right(), nodec.left())
        _arrow(ax, state.right(), f.left())
        u = r"$\hat{u}(t;w)$"
    _arrow(ax, nodec.bottom(), f.top())
    _text(ax, f.x + 0.1, (nodec.bottom()[1] + f.top()[1]) / 2, u, ha="left", fontsize=_FONT - 1)
    _arrow(ax, f.right(), times_h.left())
    _text(ax, (f.right()[0] + times_h.left()[0]) / 2, 0.27, r"$\dot{x}(t)$", fontsize=_FONT - 1)
    _arrow(ax, times_h.right(), plus.left())
    _arrow(ax, plus.right(), nxt.left())
    # x(t) also goes straight to the sum: the Euler step's residual form
    y_low = -1.05
    _arrow(ax, state.bottom(), (state.x, y_low), (plus.x, y_low), plus.bottom())
    _text(ax, (state.x + plus.x) / 2, y_low - 0.55,
          r"$x(t+h) = x(t) + h\, f\,(x(t), " + u.strip("$") + r")$", fontsize=_FONT - 1)


def continuous_time_control() -> Figure:
    """Paper Fig. 7: a continuous-time control problem with a neural ODE controller (NODEC).

    (a) The structure: the NODEC ``û(·; w)`` produces the control that enters the vector field ``f``,
    which gives the rate of change ``ẋ(t)``. (b) Open loop: ``û(t; w)``. (c) Closed loop:
    ``û(x(t); w)``. In (b) and (c) the next state comes from one explicit Euler step: ``f`` gives
    ``ẋ(t)``, which is multiplied by ``h`` and added to ``x(t)``.
    """
    xlim = (-1.5, 10.1)
    ylims = [(-1.75, 1.15), (-1.95, 2.65), (-1.95, 2.65)]
    fig, axes = _stacked(8.0, xlim, ylims)
    ax = axes[0]
    _panel(ax, xlim, ylims[0], "(a)")
    inp = _state_box(ax, 0.15, 0.0, 1.6, 0.55, r"$t$ or $x(t)$")
    _, f = _controller_chain(ax, inp, 3.1, r"NODEC  $\hat{u}(\cdot\,;w)$", 6.0,
                             (8.3, 1.0, 0.55, r"$\dot{x}(t)$"), r"$\hat{u}$")
    state = _state_box(ax, f.x, -1.35, 0.95, 0.5, r"$x(t)$")
    _arrow(ax, state.top(), f.bottom())
    _text(ax, f.x + 0.7, -0.62, "vector field", ha="left", fontsize=_FONT - 2, color=_SYS_EDGE)

    titles = (r"open loop: $\hat{u}(t;w)$ depends on the time $t$ only",
              r"closed loop: $\hat{u}(x(t);w)$ is computed from the current state")
    _open_and_closed_loop(axes[1:], xlim, ylims[1:], titles, _euler_step)
    return fig


# --------------------------------------------------------------------------------------------------
# Fig. 8: block move
# --------------------------------------------------------------------------------------------------


def block_move() -> Figure:
    """Paper Fig. 8: move a block with friction from ``(x, v)(0) = (0, 1)`` to ``(x, v)(T) = (1, 1)``.

    The force ``u(t)`` pushes the block, friction ``-v`` opposes the velocity (``ẋ = v``,
    ``v̇ = -v + u``, ``0 ≤ u ≤ 2``, ``v ≥ 0``), and the work ``W = ∫ u v dt`` over ``T = 1`` is to be
    minimal; the optimum is ``u*(t) = 1``.
    """
    xlim, ylim = (-2.7, 7.75), (-1.15, 2.05)
    fig, (ax,) = _stacked(8.0, xlim, [ylim])
    _panel(ax, xlim, ylim)
    scale = 3.6  # data units per unit of position: x = 0 at 0, x = 1 at 3.6
    ground, x_end = 0.0, scale + 1.3
    _line(ax, (-1.5, ground), (x_end, ground), lw=1.6)
    for xh in np.arange(-1.45, x_end, 0.22):
        _line(ax, (xh, ground), (xh - 0.16, ground - 0.16), lw=0.8, color="#777777")
    bw, bh = 0.95, 0.8
    # the target, a ghost block at x = 1, and the block at x = 0
    ax.add_patch(Rectangle((scale - bw / 2, ground), bw, bh, facecolor="white", edgecolor=COLORS["reference"],
                           lw=1.3, ls=(0, (4, 2.5)), zorder=3))
    _text(ax, scale, ground + bh / 2, "target", color=COLORS["reference"], fontsize=_FONT - 1)
    ax.add_patch(Rectangle((-bw / 2, ground), bw, bh, facecolor=_SYS_FACE, edgecolor=_SYS_EDGE, lw=1.5, zorder=3))
    _text(ax, 0.0, ground + bh / 2, "block", fontsize=_FONT - 1)
    # the force pushes on the left face, friction acts against the velocity, the velocity is drawn above
    _arrow(ax, (-1.3, bh / 2), (-bw / 2, bh / 2), color=COLORS["nnc"], lw=2.2, head=0.2, width=0.08)
    _text(ax, -1.4, bh / 2, r"force $u(t)$", ha="right", color=COLORS["nnc"])
    _arrow(ax, (bw / 2 + 0.8, 0.17), (bw / 2, 0.17), color="#666666", lw=1.4)
    _text(ax, bw / 2 + 0.9, 0.17, r"friction $-v$", ha="left", color="#666666", fontsize=_FONT - 1)
    _arrow(ax, (-0.35, bh + 0.3), (0.75, bh + 0.3))
    _text(ax, 0.85, bh + 0.3, r"velocity $v(t)$", ha="left")
    # position axis
    y_ax = -0.55
    _arrow(ax, (-1.5, y_ax), (x_end, y_ax), lw=1.0, head=0.14, width=0.05)
    _text(ax, x_end + 0.08, y_ax, r"$x$", ha="left")
    for pos, lab in ((0.0, "$0$"), (scale, "$1$")):
        _line(ax, (pos, y_ax - 0.07), (pos, y_ax + 0.07), lw=1.0)
        _text(ax, pos, y_ax - 0.3, lab, fontsize=_FONT - 1)
    _text(ax, 0.0, 1.75, r"start, $t=0$:  $(x, v) = (0, 1)$")
    _text(ax, scale, 1.75, r"target, $t=T=1$:  $(x, v) = (1, 1)$")
    # the problem, to the right
    x_eq = x_end + 0.6
    _box(ax, x_eq + 1.0, 0.575, 2.3, 2.35, face="white", edge="#bbbbbb", lw=0.9, rounding=0.1)
    for y, line in ((1.45, r"$\dot{x} = v$"), (1.05, r"$\dot{v} = -v + u$"), (0.65, r"$0 \leq u \leq 2$,  $v \geq 0$"),
                    (0.15, "minimise the work"), (-0.3, r"$W = \int_0^{\,T} u\,v\;\mathrm{d}t$")):
        _text(ax, x_eq, y, line, ha="left", fontsize=_FONT - 1)
    return fig
