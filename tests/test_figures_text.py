"""The words on the library's and the book's figures: what a reader sees in titles, axis labels and legends is
plain language (no code names), no two panels of a figure share a title, a legend moved off the data stays off
it, and the seed-study overview's text is readable at the page's width."""

import re
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

import neuralcontrol as nc  # noqa: E402
from neuralcontrol import book  # noqa: E402
from neuralcontrol.book import views  # noqa: E402
from neuralcontrol.book.studies import STUDIES  # noqa: E402
from neuralcontrol.dynamics import Solution  # noqa: E402
from neuralcontrol.plotting import Trace  # noqa: E402

PAGE_PX = 790  # the width the book's page shows a figure at
CODE_NAME = re.compile(r"\b\w+_\w+\b")  # snake_case, outside mathtext


def _texts(fig) -> list[str]:
    """Every title, axis label and legend entry of ``fig``."""
    texts = [fig._suptitle.get_text()] if fig._suptitle is not None else []
    for ax in fig.axes:
        texts += [ax.get_title(loc) for loc in ("left", "center", "right")] + [ax.get_xlabel(), ax.get_ylabel()]
        if ax.get_legend() is not None:
            texts += [t.get_text() for t in ax.get_legend().get_texts()]
    for legend in fig.legends:
        texts += [t.get_text() for t in legend.get_texts()]
    return [text for text in texts if text]


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _ev(t, scale, rng, n=16):
    theta = rng.normal(0, 1, n)[None] * np.exp(-scale * t)[:, None]
    return SimpleNamespace(t=t, theta=theta, t_u=t, u=np.exp(-scale * t), order=0.99, J8=0.1, energy=1.0)


def _course():
    pieces, x0 = [], torch.full((1, 1, 3), 0.5, dtype=torch.float64)
    for t0 in (0.0, 10.0):
        t = torch.linspace(t0, t0 + 10.0, 5, dtype=torch.float64)
        pieces.append(Solution(t, x0.expand(5, 1, 3).clone(), torch.zeros(5, 1, 2, dtype=torch.float64)))
    return pieces


def _figures():
    """Each figure function of :mod:`neuralcontrol.plotting` on small synthetic data, with whether its legends
    are drawn off the axes (and so must stay off them)."""
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 12)
    orders = np.stack([rng.integers(0, 4, 20), rng.integers(0, 2, 20)], 1)
    w1s, w2s = np.linspace(0.007, 0.011, 5), np.linspace(0.003, 0.006, 4)
    grid = SimpleNamespace(w1s=w1s, w2s=w2s, J=10 + np.add.outer(w1s**2, w2s**2) * 1e6,
                           best=(0.009, 0.0045), fitted_optimum=(0.0091, 0.0046))
    counts = np.stack([300 + 10 * np.sin(t * 9), 100 + 5 * np.cos(t * 9), 2000 + 0 * t], 1)
    abm = nc.PredatorPreyABM(15, initial_prey=60, initial_predators=15)
    predictor = np.stack([t, -t], 1)
    names = ["Bar", "uLac", "Cdif"]
    yield "states_and_controls", nc.plotting.states_and_controls(
        [Trace("OC", t, t, t[:-1]), Trace("NNC", t, t * 0.9, t[:-1])]), False
    yield "learning_curve_and_path", nc.plotting.learning_curve_and_path(
        [30.0, 20.0, 11.0], 10.0, orders[:, 0] * 1.0, orders[:, 1] * 1.0), False
    yield "sourcing_orders", nc.plotting.sourcing_orders({"NNC": orders, "CDI": orders}, periods=20), True
    yield "abm_snapshot", nc.plotting.abm_snapshot(abm, abm.init(1, seed=0), window=8), True
    yield "abm_counts", nc.plotting.abm_counts(counts, 5, (310, 90), (305, 95)), False
    yield "removal_training", nc.plotting.removal_training(
        [1e3, 1e2, 10.0], [(300, 100), (305, 98), (302, 99)], (300, 100)), False
    yield "removal_loss_surface", nc.plotting.removal_loss_surface(grid, (0.009, 0.005), (0.01, 0.005)), True
    yield "conformal_bands", nc.plotting.conformal_bands(
        t, predictor, predictor - 1, predictor + 1, predictor[None] + rng.normal(size=(3, 12, 2))), True
    yield "phases_and_map", nc.plotting.phases_and_map(
        {"no control": _ev(t, 0.1, rng), "NODEC, $J_8$": _ev(t, 3.0, rng)}, 4, 4, every=2), False
    yield "controls_and_order", nc.plotting.controls_and_order(
        {"AGM": _ev(t, 2.0, rng), "NODEC": _ev(t, 2.1, rng)}), False
    yield "glv_parameters", nc.plotting.glv_parameters(
        names, rng.random(3), rng.normal(size=3), rng.normal(size=(3, 3))), False
    yield "glv_courses", nc.plotting.glv_courses(
        {"(a) untreated": _course(), "(b) treated": _course()}, names, highlight=2, shaded=(5.0, 8.0)), False
    for name in STUDIES:
        yield f"views.plot({name})", views.plot(name, book=float(views.records(name)[STUDIES[name].headline]
                                                               .dropna().iloc[0])), True
    yield "views.overview", views.overview(), True


@pytest.fixture(scope="module")
def figures():
    book.use_book_style()
    with plt.rc_context({"figure.max_open_warning": 0}):  # all of them open at once, closed below
        drawn = list(_figures())
    yield drawn
    for _, fig, _ in drawn:
        plt.close(fig)


def test_every_figure_speaks_plain_language(figures):
    for name, fig, _ in figures:
        for text in _texts(fig):
            plain = re.sub(r"\$[^$]*\$", "", text)  # mathtext may hold subscripts such as $J_{10}$
            assert not CODE_NAME.search(plain), f"{name}: code name in {text!r}"


def test_no_two_panels_of_a_figure_share_a_title(figures):
    for name, fig, _ in figures:
        titles = [ax.get_title() or ax.get_title("left") for ax in fig.axes]
        titles = [title for title in titles if title]
        # neither the panel letters nor the words after them repeat: "(d) x" and "(e) x" say the same
        letters = [m.group(1) for m in map(re.compile(r"^\(([a-z])\)").match, titles) if m]
        words = [re.sub(r"^\([a-z]\) ", "", title) for title in titles]
        assert len(letters) == len(set(letters)) and len(words) == len(set(words)), f"{name}: {titles}"


def test_legends_drawn_off_the_data_stay_off_every_panel(figures):
    for name, fig, outside in figures:
        if not outside:
            continue
        fig.canvas.draw()
        legends = fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        assert legends, name
        for legend in legends:
            for ax in fig.axes:
                if ax.get_visible() and not hasattr(ax, "_colorbar"):
                    assert not _overlaps(legend.get_window_extent(), ax.get_window_extent()), (name, ax.get_title())


def test_the_seed_study_names_and_claims_match_the_studies():
    assert set(views.TITLES) == set(views.QUANTITIES) == set(STUDIES)
    for name, (limit, _) in views.CLAIM_LIMITS.items():
        study = STUDIES[name]
        assert study.band is None, f"{name}: a study with a paper band shows the band, not a threshold"
        # the threshold is the claim's: a value just inside it meets the claim, one just outside does not
        assert study.within({study.headline: 0.99 * limit}) and not study.within({study.headline: 1.01 * limit})
    from neuralcontrol.book.sections import block_move, conformal

    assert f"{block_move.Setup().deep_from} layers" in views.QUANTITIES["block_move"]
    assert f"{100 * (1 - conformal.Setup().alpha):.0f} % intervals" in views.QUANTITIES["conformal"]


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_a_seed_study_plot_names_its_section_and_counts_its_seeds_in_the_legend(name):
    book.use_book_style()
    fig = views.plot(name)
    (ax,) = fig.axes
    k, n = views.within(name)
    missing = int(views.records(name)[STUDIES[name].headline].isna().sum())
    assert ax.get_title() == views.TITLES[name] and ax.get_ylabel() == views.QUANTITIES[name]
    assert "seeds" not in ax.get_ylabel()
    entries = [t.get_text() for t in ax.get_legend().get_texts()]
    assert entries[:2] == [f"seed within the claim ({k})", f"seed outside it ({n - k - missing})"]
    assert (f"{missing} seed{'s' if missing > 1 else ''} gave no value" in entries) == (missing > 0)
    if name in views.CLAIM_LIMITS:
        assert views.CLAIM_LIMITS[name][1] in entries
    plt.close(fig)


def test_the_overview_is_readable_at_the_page_width():
    book.use_book_style()
    fig = views.overview()
    width_in = fig.get_size_inches()[0]
    fig.canvas.draw()
    scale = PAGE_PX / (width_in * fig.dpi)  # page px per figure px
    texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_text() and t.get_visible()]
    smallest = min(t.get_fontsize() * fig.dpi / 72 * scale for t in texts)
    assert smallest >= 9, f"the smallest text is {smallest:.1f} px on the page"
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)  # one legend for all
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in shown] == [views.TITLES[name] for name in STUDIES]
    for ax, name in zip(shown, STUDIES):
        k, n = views.within(name)
        assert ax.get_xlabel().startswith(f"{k} of {n} within the claim")
    plt.close(fig)
    fig = views.overview(["mpc", "conformal"], columns=2)
    assert [ax.get_title() for ax in fig.axes] == [views.TITLES["mpc"], views.TITLES["conformal"]]
    plt.close(fig)
    with pytest.raises(ValueError, match="names"):
        views.overview(["no_such_study"])


def test_the_quantity_in_plain_text_and_the_summary_use_words_not_record_names():
    # what a table or a printed line shows: no TeX, no line breaks, no record key
    assert views.quantity("mpc") == "NODEC's cost J10"
    assert views.quantity("beverton_holt") == "relative gap of J1 to the optimum"
    for name in STUDIES:
        text = views.quantity(name)
        assert "$" not in text and "\n" not in text and "  " not in text
        line = views.summary(name).splitlines()[-1]
        assert line.startswith(f"{text}: median ") and "_" not in text  # test_predators_ratio: median ...
    with pytest.raises(ValueError, match="name must be one of"):
        views.quantity("beverton holt")
