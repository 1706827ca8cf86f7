"""The library's figures draw exactly the data they are given, in the roles' colours."""

import json
import os
import subprocess
import sys
import textwrap
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import StepPatch  # noqa: E402

import neuralcontrol as nc  # noqa: E402
from neuralcontrol import book  # noqa: E402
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


def test_sourcing_orders_draw_each_policy_in_its_roles_colour_apart_from_the_others():
    orders = {"NNC": np.tile([2, 1], (10, 1)), "DP": np.tile([3, 0], (10, 1))}
    fig = nc.plotting.sourcing_orders(orders, periods=6)
    regular, expedited = fig.axes
    assert [line.get_color() for line in regular.lines] == [COLORS["nnc"], COLORS["optimum"]]
    # two policies drawn +-0.1 off their values, so that equal orders stay two lines; the legend says so
    assert np.allclose(regular.lines[0].get_ydata(), 2.1) and np.allclose(expedited.lines[1].get_ydata(), -0.1)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["NNC (shifted +0.1)", "DP (shifted \u22120.1)"]
    assert [ax.get_title() for ax in fig.axes] == ["(a) regular orders", "(b) expedited orders"]
    fig.canvas.draw()
    for ax in fig.axes:  # whole orders get whole ticks
        assert all(float(tick).is_integer() for tick in ax.get_yticks())
    plt.close(fig)
    fig = nc.plotting.sourcing_orders(orders, periods=6, spread=0.0)
    assert np.array_equal(fig.axes[1].lines[1].get_ydata(), np.zeros(6))
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["NNC", "DP"]
    plt.close(fig)


def test_learning_curve_and_path_titles_say_what_each_panel_shows():
    fig = nc.plotting.learning_curve_and_path([30.0, 20.0, 11.0], 10.0, np.arange(5.0), np.ones(5))
    assert [ax.get_title() for ax in fig.axes] == ["(a) training cost", "(b) orders and inventory of one path"]
    plt.close(fig)


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_removal_loss_surface_keeps_its_legend_off_the_surface():
    w1s, w2s = np.linspace(0.007, 0.011, 5), np.linspace(0.003, 0.006, 4)
    J = 10 + np.add.outer((w1s - 0.009) ** 2, (w2s - 0.0045) ** 2) * 1e8
    grid = SimpleNamespace(w1s=w1s, w2s=w2s, J=J, best=(0.009, 0.0045), fitted_optimum=(0.0091, 0.0046))
    fig = nc.plotting.removal_loss_surface(grid, (0.0092, 0.0047), (0.0098, 0.0052))
    fig.canvas.draw()
    (legend,) = fig.legends
    surface = fig.axes[0]
    assert surface.get_legend() is None
    assert not _overlaps(legend.get_window_extent(), surface.get_window_extent())
    assert [t.get_text() for t in legend.get_texts()] == [
        "grid arg-min", "fitted-plane optimum", "trained NNC", "paper's trained $w$"]
    plt.close(fig)


def test_save_figure_writes_the_axes_text_into_the_png_and_the_same_bytes_twice(tmp_path):
    from PIL import Image

    fig, (ax_a, ax_b) = plt.subplots(1, 2)
    ax_a.set(title="(a) Beverton–Holt", xlabel="$k$", ylabel="$x_k$")
    image = ax_b.imshow(np.eye(3))
    ax_b.set_title("(b) left title", loc="left")
    fig.colorbar(image, ax=ax_b, label=r"$\log_{10} J_2$")
    hidden = fig.add_axes((0.0, 0.0, 0.1, 0.1))
    hidden.set_visible(False)  # an invisible axes has no entry
    paths = nc.save_figure(fig, "fig-text", directory=tmp_path)
    first = {kind: path.read_bytes() for kind, path in paths.items()}
    nc.save_figure(fig, "fig-text", directory=tmp_path)
    plt.close(fig)
    assert {kind: path.read_bytes() for kind, path in paths.items()} == first  # no date, no version
    with Image.open(paths["png"]) as png:
        axes = json.loads(png.text["Axes"])
    assert axes == [
        {"title": "(a) Beverton–Holt", "xlabel": "$k$", "ylabel": "$x_k$"},
        {"title": "(b) left title", "xlabel": "", "ylabel": ""},
        {"title": "", "xlabel": "", "ylabel": "$\\log_{10} J_2$", "colorbar": True},
    ]
    assert b"tEXtAxes\x00" in first["png"]  # a plain tEXt chunk (the JSON is ASCII), which every reader shows
    assert b"Software" not in first["png"]


def test_use_book_style_shows_inline_figures_at_2x_in_an_ipython_shell(tmp_path):
    pytest.importorskip("IPython")
    pytest.importorskip("matplotlib_inline")
    # a fresh interpreter: an IPython shell changes process-wide state (builtins, display hooks)
    script = textwrap.dedent("""
        import base64, io, json
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from IPython.core.interactiveshell import InteractiveShell
        from matplotlib_inline.backend_inline import configure_inline_support
        from matplotlib_inline.config import InlineBackend
        from PIL import Image
        from traitlets.config import Config
        from neuralcontrol import book

        config = Config()
        config.HistoryManager.enabled = False
        shell = InteractiveShell.instance(config=config)
        book.use_book_style()
        # a kernel loads the inline backend at the notebook's first figure, after use_book_style: it must keep 2x
        configure_inline_support(shell, "module://matplotlib_inline.backend_inline")
        fig = plt.figure(figsize=(2.0, 1.0))
        fig.add_subplot().plot([0, 1])
        data, metadata = shell.display_formatter.formatters["image/png"](fig)
        size = Image.open(io.BytesIO(base64.b64decode(data))).size
        print(json.dumps({"size": size, "metadata": metadata, "dpi": plt.rcParams["figure.dpi"],
                          "formats": sorted(InlineBackend.instance().figure_formats)}))
    """)
    env = {**os.environ, "IPYTHONDIR": str(tmp_path), "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    shown = json.loads(done.stdout.strip().splitlines()[-1])
    assert shown["formats"] == ["retina"] and shown["dpi"] == 100  # 1 figure px per CSS px, as before
    (width, height), metadata = shown["size"], shown["metadata"]
    assert metadata == {"width": width // 2, "height": height // 2}  # 2x pixels, shown at 1x
    assert 150 < metadata["width"] <= 200  # the 2-inch figure (tight bbox) at 100 px per inch


def test_use_book_style_starts_no_ipython_shell_outside_ipython():
    interactiveshell = pytest.importorskip("IPython.core.interactiveshell")
    if interactiveshell.InteractiveShell.initialized():
        pytest.skip("this test process runs inside an IPython shell")
    book.use_book_style()
    assert not interactiveshell.InteractiveShell.initialized()
    assert plt.rcParams["figure.dpi"] == 100 and plt.rcParams["savefig.dpi"] == 200


def test_plot_seed_values_keeps_its_legend_beside_the_axes_and_counts_the_seeds():
    fig = book.style.plot_seed_values([1e-4, 2e-3, 0.05], [True, True, False], label="relative gap", book=1e-3,
                                      limit=0.01, limit_label="claim: within 1 %", log=True, missing=2)
    fig.canvas.draw()
    (ax,) = fig.axes
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == [
        "seed within the claim (2)", "seed outside it (1)", "2 seeds gave no value", "claim: within 1 %",
        "this book's run"]
    assert not _overlaps(legend.get_window_extent(), ax.get_window_extent())
    (limit,) = [line for line in ax.lines if line.get_label() == "claim: within 1 %"]
    assert limit.get_linestyle() == ":" and np.allclose(limit.get_ydata(), 0.01)
    assert ax.get_ylabel() == "relative gap"
    plt.close(fig)


def test_plot_seed_values_draws_into_a_given_axes_with_its_legend_outside():
    fig, axes = plt.subplots(1, 2)
    assert book.style.plot_seed_values([1.0, 2.0], [True, False], label="x", paper=1.5, band=(1.2, 1.8),
                                       ax=axes[0]) is fig
    fig.canvas.draw()
    legend = axes[0].get_legend()
    assert not _overlaps(legend.get_window_extent(), axes[0].get_window_extent())
    assert [t.get_text() for t in legend.get_texts()] == [
        "seed within the claim (1)", "seed outside it (1)", "paper's value", "paper's tolerance"]
    plt.close(fig)
