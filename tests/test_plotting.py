"""The library's figures draw exactly the data they are given, in the roles' colours."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import StepPatch  # noqa: E402

import neuralcontrol as nc  # noqa: E402
from neuralcontrol.plotting import COLORS, Trace, states_and_controls  # noqa: E402


def test_states_and_controls_draws_each_trace_in_order_with_one_legend_entry_each():
    t = np.linspace(0.0, 1.0, 5)
    x = np.stack([t, t**2], 1)  # two states: two lines, one legend entry
    fig = states_and_controls([
        Trace("optimum", t, x, np.ones(5), style={"color": COLORS["optimum"]}),
        Trace("learned", t, t, np.arange(4.0), stairs=True, style={"color": COLORS["nnc"], "ls": "--"}),
        Trace("free", t, -t),
    ], titles=("(a) x", "(b) u"), legend="both")
    ax_x, ax_u = fig.axes
    assert [line.get_label() for line in ax_x.lines] == ["optimum", "_child1", "learned", "free"]
    assert np.array_equal(ax_x.lines[1].get_ydata(), t**2) and ax_x.lines[2].get_linestyle() == "--"
    assert np.array_equal(ax_u.lines[0].get_xdata(), t) and ax_u.lines[0].get_color() == COLORS["optimum"]
    (stairs,) = [p for p in ax_u.patches if isinstance(p, StepPatch)]
    values, edges, _ = stairs.get_data()
    assert np.array_equal(values, np.arange(4.0)) and np.array_equal(edges, t)  # held over each interval
    assert [a.get_title() for a in (ax_x, ax_u)] == ["(a) x", "(b) u"]
    assert ax_x.get_legend() is not None and ax_u.get_legend() is not None
    plt.close(fig)


def test_a_discrete_control_is_drawn_on_the_steps_it_acts_on():
    k = np.arange(4)
    fig = states_and_controls([Trace("NNC", k, k * 1.0, np.array([0.5, 0.2, 0.1]))], legend=None)
    ax_x, ax_u = fig.axes
    assert np.array_equal(ax_u.lines[0].get_xdata(), k[:3]) and ax_u.get_legend() is None
    plt.close(fig)


def test_states_and_controls_refuses_bad_input():
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(ValueError, match="legend"):
        states_and_controls([Trace("x", t, t)], legend="left")
    with pytest.raises(ValueError, match="t_u"):
        states_and_controls([Trace("x", t, t, np.ones(2), t_u=t, stairs=True)])
    plt.close("all")


def test_conformal_bands_draw_one_panel_per_state():
    t = np.linspace(0.0, 1.0, 4)
    predictor = np.stack([t, -t], 1)
    paths = predictor[None] + np.random.default_rng(0).normal(size=(3, 4, 2))
    fig = nc.plotting.conformal_bands(t, predictor, predictor - 1, predictor + 1, paths)
    assert len(fig.axes) == 2 and np.array_equal(fig.axes[1].lines[-1].get_ydata(), -t)
    plt.close(fig)


def test_sourcing_orders_draw_each_policy_in_its_roles_colour():
    orders = {"NNC": np.tile([2, 1], (10, 1)), "DP": np.tile([3, 0], (10, 1))}
    fig = nc.plotting.sourcing_orders(orders, periods=6)
    regular, expedited = fig.axes
    assert [line.get_color() for line in regular.lines] == [COLORS["nnc"], COLORS["optimum"]]
    assert np.array_equal(expedited.lines[1].get_ydata(), np.zeros(6))
    plt.close(fig)
