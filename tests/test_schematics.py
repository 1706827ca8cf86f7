"""The redrawn schematics (paper Figs. 1, 4 (a), 7, 8): each builds, has its panels and labels, and saves."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text

import neuralcontrol as nc
from neuralcontrol.book import schematics

# function, number of panels (axes), labels that must appear among the figure's texts
CASES = [
    (schematics.discrete_time_control, 3,
     ["(a)", "(b)", "(c)", r"NNC  $\hat{u}_k(\cdot\,;w)$", r"$f(\cdot)$", r"$x_k$", r"$x_{k+1}$",
      r"$\hat{u}_0(w)$", r"$\hat{u}_0(x_0;w)$"]),
    (schematics.predator_prey_controller, 1,
     [r"$a_k$", r"$b_k$", r"$c_k$", r"$\sigma$", r"$\{x^+\}$", r"$\hat{u}_1$", r"$\hat{u}_2$"]),
    (schematics.continuous_time_control, 3,
     ["(a)", "(b)", "(c)", r"NODEC  $\hat{u}(\cdot\,;w)$", r"$f(\cdot)$", r"$\dot{x}(t)$", r"$x(t+h)$",
      r"$\hat{u}(t;w)$", r"$\hat{u}(x(t);w)$"]),
    (schematics.block_move, 1,
     [r"force $u(t)$", r"velocity $v(t)$", r"start, $t=0$:  $(x, v) = (0, 1)$",
      r"target, $t=T=1$:  $(x, v) = (1, 1)$"]),
]


def texts(fig):
    return {t.get_text() for t in fig.findobj(Text)}


@pytest.mark.parametrize("draw, panels, labels", CASES, ids=[case[0].__name__ for case in CASES])
def test_schematic_has_its_panels_and_labels(draw, panels, labels):
    fig = draw()
    try:
        assert isinstance(fig, Figure)
        assert len(fig.axes) == panels
        assert all(not ax.axison for ax in fig.axes)  # diagrams, no data axes
        missing = [label for label in labels if label not in texts(fig)]
        assert not missing, missing
    finally:
        plt.close(fig)


def test_continuous_panels_state_the_euler_step():
    fig = schematics.continuous_time_control()
    try:
        found = texts(fig)
        assert r"$x(t+h) = x(t) + h\, f\,(x(t), \hat{u}(t;w))$" in found
        assert r"$x(t+h) = x(t) + h\, f\,(x(t), \hat{u}(x(t);w))$" in found
    finally:
        plt.close(fig)


def test_schematics_draw_fresh_figures():
    first, second = schematics.block_move(), schematics.block_move()
    try:
        assert first is not second
        assert first.get_size_inches().tolist() == second.get_size_inches().tolist()
    finally:
        plt.close(first)
        plt.close(second)


def test_schematic_saves_png_and_pdf(tmp_path):
    fig = schematics.predator_prey_controller()
    try:
        paths = nc.save_figure(fig, "fig-predator-prey-controller", directory=tmp_path)
    finally:
        plt.close(fig)
    for kind in ("png", "pdf"):
        assert paths[kind] == tmp_path / f"fig-predator-prey-controller.{kind}"
        assert paths[kind].stat().st_size > 1000
