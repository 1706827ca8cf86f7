"""tools/browser_check.py: the text classifiers, the link/anchor checker and the log filter without a browser;
then (where Debian's chromium, its chromedriver and selenium are installed) each check on a tiny page in one
browser started for the module, and one whole run of the command line."""

import importlib.util
import json
import re
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

TOOL = Path(__file__).resolve().parents[1] / "tools" / "browser_check.py"
_spec = importlib.util.spec_from_file_location("browser_check", TOOL)
bc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bc)

ORIGIN = "http://127.0.0.1:8000"
HAS_BROWSER = bc.webdriver is not None and Path(bc.CHROMIUM).is_file() and Path(bc.CHROMEDRIVER).is_file()
NO_BROWSER = "needs selenium, /usr/bin/chromium and /usr/bin/chromedriver"
needs_browser = pytest.mark.skipif(not HAS_BROWSER, reason=NO_BROWSER)


def _png(width: int = 1, height: int = 1) -> bytes:
    """A valid grey PNG of the given size."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    rows = (b"\x00" + b"\x80" * 3 * width) * height
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def _png_width(path: Path) -> int:
    return struct.unpack(">I", path.read_bytes()[16:20])[0]


def _page(body: str) -> str:
    """A page as the book's theme makes them: laid out at the phone's width there, not at 980 px."""
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>t</title>"
            f"<meta name='viewport' content='width=device-width, initial-scale=1'></head><body>{body}</body></html>")


# --------------------------------------------------------------------------------------------
# Without a browser
# --------------------------------------------------------------------------------------------


@pytest.fixture
def site(tmp_path):
    bc.parse_html.cache_clear()
    (tmp_path / "book").mkdir()
    (tmp_path / "_static").mkdir()
    (tmp_path / "_static" / "skip.html").write_text(_page("not a page"))
    (tmp_path / "index.html").write_text('<meta http-equiv="Refresh" content="0; url=book/a.html" />')
    (tmp_path / "book" / "a.html").write_text(_page(
        '<h1 id="top">A</h1>'
        '<a href="b.html#sec-1">good, with anchor</a>'
        '<a href="b.html">good</a>'
        '<a href="#top">good, same page</a>'
        '<a href="../book/b.html#nowhere">broken anchor</a>'
        '<a href="missing.html">broken link</a>'
        '<a href="mailto:x@example.org">mail</a>'
        '<a href="https://example.org/missing.html">external</a>'
        '<a href="javascript:void(0)">js</a>'
        '<a href="b.html#old-name">good, via a[name]</a>'
        '<a href="../_images/pic.png#frag">good, non-HTML target</a>'
    ))
    (tmp_path / "book" / "b.html").write_text(_page(
        '<section id="sec-1"><a name="old-name"></a>B</section>'))
    (tmp_path / "_images").mkdir()
    (tmp_path / "_images" / "pic.png").write_bytes(_png())
    return tmp_path


def test_link_checker_finds_the_broken_link_and_anchor(site):
    urls = bc.static_links(site, "book/a.html", ORIGIN)
    assert len(urls) == 10
    assert bc.check_links(site, ORIGIN, urls) == [
        "broken anchor /book/b.html#nowhere: book/b.html has no id 'nowhere'",
        "broken link /book/missing.html: no file book/missing.html",
    ]


def test_link_checker_details(site):
    check = lambda url: bc.check_link(site, ORIGIN, url)  # noqa: E731
    assert check(f"{ORIGIN}/") is None  # a directory is its index.html
    assert check(f"{ORIGIN}/book/") == "broken link /book/: no file book/index.html"
    assert check(f"{ORIGIN}/book/b.html#") is None
    assert check(f"{ORIGIN}/book/b.html#sec%2D1") is None  # fragments are compared unquoted
    assert check("http://127.0.0.1:9999/nope.html") is None  # another origin: not ours to check
    assert check(f"{ORIGIN}/../../etc/passwd") is not None
    # the same broken target twice on one page is one finding
    assert len(bc.check_links(site, ORIGIN, [f"{ORIGIN}/x.html"] * 2)) == 1


def test_pages_redirects_and_screenshot_names(site, tmp_path):
    assert bc.list_pages(site) == ["book/a.html", "book/b.html", "index.html"]
    assert bc.parse_html(site / "index.html").refresh == "book/a.html"
    assert bc.screenshot_paths(tmp_path, "book/kuramoto.html") == (
        tmp_path / "book_kuramoto.png", tmp_path / "book_kuramoto.phone.png")


def test_raw_tex_detector():
    assert bc.find_raw_tex("Typeset: x = 1, prices of $5 and $10, a lone \\ and $ 5 $ are fine.") == []
    found = bc.find_raw_tex("The loss \\(J = x^2\\) and\n$$y$$ and $$z$$ and \\[ a \\] and $u_k$ with \\frac{a}{b}")
    assert [f.split(" in the rendered")[0] for f in found] == [
        "raw TeX \\(", "raw TeX \\[", "raw TeX $$", "raw TeX $…$", "raw TeX command"]
    assert found[2].startswith("raw TeX $$ in the rendered text (4×)")
    assert "The loss \\(J = x^2\\)" in found[0]
    assert "$u_k$" in found[3] and "\\frac" in found[4]


def test_pipe_table_detector():
    assert bc.find_pipe_tables("a | b and |x| are not tables\n| one cell |") == []
    found = bc.find_pipe_tables("Before\n| a | b |\n| --- | ---: |\n| 1 | 2 |\nafter")
    assert found == ["Markdown pipe table left as text (3×): …| a | b |… (also: | --- | ---: |, | 1 | 2 |)"]
    assert bc.find_pipe_tables("a --- | --- b\n--- | :---:")  # a separator row without outer pipes


def test_label_reference_detector():
    clean = "Eq. (3), Eqs. (3) and (4), Eq. (A.1), (the paper), (closed-loop) and fig. 2 of sec. 3 are fine."
    assert bc.find_label_references(clean) == []
    found = bc.find_label_references(
        "as in Eq. (bh_j1), Eqs. (mpc_2_1) and (mpc_2_2), (Eq. mpc_loss), the\ncontrol of Eq. control_two_node;\n"
        "see fig-beverton-holt and sec-errata")
    assert found == ["reference printed as its label (7×): …as in Eq. (bh_j1), Eqs. (mpc_2_1) and (mpc_2_2)… "
                     "(also: Eqs. (mpc_2_1), (mpc_2_2), Eq. mpc_loss, Eq. control_two_node, fig-beverton-holt, …)"]


def test_reader_words():
    assert bc.find_reader_words("tissue, issued, Issuer and nbval are fine") == []
    found = bc.find_reader_words("A known Issue; two issues.\n# NBVAL_IGNORE_OUTPUT")
    assert [f.split(":")[0] for f in found] == ["the word issue in the page (2×)", "an nbval marker in the page"]


def test_label_reference_lists():
    assert bc.find_label_references("Eqs. (3, 4), Eqs. (A.1, A.2) and (a, b) are fine.") == []
    found = bc.find_label_references("Eqs. (reached_prey, reached_predators) and Eq. (a_b, c_d); (x_y, z_w)")
    assert found == ["reference printed as its label (3×): …Eqs. (reached_prey, reached_predators) and Eq. (a_b,"
                     " c_d); (x_y, z_w… (also: Eq. (a_b, c_d), (x_y, z_w))"]


def test_ascii_tex():
    assert bc.find_ascii_tex("x_1, a_b, t^2, {braces} and f(x) = {x} are fine") == []
    found = bc.find_ascii_tex("the cost int_{t_0}^{t_N} L dt, with x_{k+1} and y^{2}")
    assert found == ["ASCII TeX in the prose (4×): …the cost int_{t_0}^{t_N} L dt, with x_{k+1} and…"
                     " (also: ^{t_N}, _{k+1}, ^{2})"]


def test_text_table():
    assert bc.find_text_table("loss: 1.0  (epoch 3)\nloss: 0.5  (epoch 9)\ndone") == []  # two lines
    assert bc.find_text_table("a  b\nc d\ne  f\ng  h") == []  # a gap-less line breaks the run
    found = bc.find_text_table("results\nNODEC, 400 epochs      61.6323\nNODEC, 50 epochs       63.1\n"
                               "direct optimum         61.60\n", "codecell3")
    assert found == ["monospaced text table in a cell output (3 lines) at #codecell3: NODEC, 400 epochs      61.6323"]
    frame = "     J8     J9\nfree  1.0  2.0\nsync  0.1  3.0\n"  # a pandas to_string()
    assert bc.find_text_table(frame) == ["monospaced text table in a cell output (3 lines): J8     J9"]


def test_missing_values():
    assert bc.find_missing_values("Nancy, nano, NaNs, finance and NAT are fine") == []
    found = bc.find_missing_values("energy NaN, then nan\n<NA> and NaT")
    assert found == ["missing value shown as NaN (4×): …energy NaN, then nan <NA> and NaT… (also: nan, <NA>, NaT)"]


def test_record_keys_and_code_names():
    assert bc.find_record_keys("e.g. this, Fig. 12.a_b is a number, kuramoto.energy and x.y are fine") == []
    found = bc.find_record_keys("tolerance: as kuramoto.energy_ratio and kuramoto.fig12_free_order,"
                                " again kuramoto.energy_ratio; nc.plotting.save_figure, beverton_holt.J1_oc")
    assert [f.split(":")[0] for f in found] == [
        "record key 'kuramoto.energy_ratio' shown to the reader (2×)",
        "record key 'kuramoto.fig12_free_order' shown to the reader",
        "record key 'nc.plotting.save_figure' shown to the reader",
        "record key 'beverton_holt.J1_oc' shown to the reader"]
    assert bc.find_code_names("beverton_holt.J1_oc and block_move.W_star are record keys") == []
    assert bc.find_code_names("fig-beverton-holt, Beverton_Holt, 10_000 and energy ratio are fine") == []
    found = bc.find_code_names("status\ntest_predators_ratio 1.0\nlate_gain | test_predators_ratio")
    assert found == [
        "code name 'test_predators_ratio' in a table, heading or caption (2×): …status test_predators_ratio 1.0"
        " late_gain | test_predator…",
        "code name 'late_gain' in a table, heading or caption: …atus test_predators_ratio 1.0 late_gain |"
        " test_predators_ratio…"]


def test_machinery_words():
    assert bc.find_machinery_words("the gates, a prototypical missile and a gatekeeper are fine") == []
    assert bc.find_machinery_words("W falls below 1 because the target is then missed") == []  # plain English
    found = bc.find_machinery_words("The gate passed; the former default was a Prototype. Goal: 60 s, missed."
                                    " A first run of this book; work items; todo")
    assert [f.split(":")[0] for f in found] == [f"the book's machinery word '{w}' in the page" for w in (
        "the gate", "former default", "a first run of this book", "prototype", "missed", "work item", "TODO")]


def test_findings_name_the_nearest_id():
    text = "\nintro\nsee Eq. (bh_j1) here\nNaN"
    marks = [(0, ""), (7, "sec-a"), (28, "tbl")]
    assert bc._id_at(marks, 3) == "" and bc._id_at(marks, 10) == "sec-a" and bc._id_at(marks, 29) == "tbl"
    assert bc.find_label_references(text, marks) == ["reference printed as its label at #sec-a: …intro see Eq."
                                                     " (bh_j1) here NaN…"]
    assert bc.find_missing_values(text, marks)[0].startswith("missing value shown as NaN at #tbl:")


def test_own_numbers():
    assert bc.find_own_numbers([], "figure number") == []
    found = bc.find_own_numbers([{"text": "Fig. 5", "id": "fig-a"}, {"text": "Fig. 6", "id": "fig-b"}],
                                "figure number")
    assert found == ["the book's own figure number 'Fig. 5' in the page (2×) at #fig-a (also: 'Fig. 6')"]


def _axes_png(path: Path, axes) -> Path:
    from PIL import Image, PngImagePlugin
    info = PngImagePlugin.PngInfo()
    if axes is not None:
        info.add_text("Axes", axes if isinstance(axes, str) else json.dumps(axes))
    Image.new("RGB", (4, 4)).save(path, pnginfo=info)
    return path


def test_figure_texts(tmp_path):
    pytest.importorskip("PIL")
    axes = [{"title": "(a)", "xlabel": "$t$", "ylabel": "energy_ratio"},
            {"title": "(a)", "xlabel": "$x_{k+1}$ (late_gain)", "ylabel": "$u_{max}$"},
            {"title": "as kuramoto.energy_ratio", "xlabel": "", "ylabel": "", "colorbar": True},
            {"title": "", "xlabel": "time", "ylabel": ""}, {"title": "", "xlabel": "", "ylabel": ""}]
    assert bc.find_figure_texts(json.dumps(axes), "figures/f.png") == [
        "figure figures/f.png: two panels titled '(a)'",
        "figure figures/f.png: panel 1's ylabel shows the code name 'energy_ratio': 'energy_ratio'",
        "figure figures/f.png: panel 2's xlabel shows the code name 'late_gain': '$x_{k+1}$ (late_gain)'",
        "figure figures/f.png: panel 3's title shows the code name 'kuramoto.energy_ratio': 'as kuramoto.energy_ratio'",
    ]
    assert bc.find_figure_texts('[{"title": "(a)"}, {"title": "(b)", "xlabel": "$k_{max}$"}]', "f") == []
    assert bc.find_figure_texts("{not json", "f") == ["figure f: its Axes text is not a JSON list of panels"]
    site = tmp_path / "site"
    (site / "figures").mkdir(parents=True)
    _axes_png(site / "figures" / "fig-a.png", axes[:2])
    _axes_png(site / "figures" / "fig-b.png", None)  # no Axes text: skipped silently
    assert bc.read_axes_text(site / "figures" / "fig-b.png") is None
    links = [f"{ORIGIN}/figures/fig-a.png", f"{ORIGIN}/figures/fig-b.png", f"{ORIGIN}/figures/fig-a.pdf",
             "http://elsewhere.org/figures/fig-a.png", f"{ORIGIN}/figures/missing.png"]
    seen: set = set()
    found = bc.figure_text_findings(site, ORIGIN, links, seen)
    assert found == ["figure figures/fig-a.png: two panels titled '(a)'",
                     "figure figures/fig-a.png: panel 1's ylabel shows the code name 'energy_ratio': 'energy_ratio'",
                     "figure figures/fig-a.png: panel 2's xlabel shows the code name 'late_gain':"
                     " '$x_{k+1}$ (late_gain)'"]
    assert bc.figure_text_findings(site, ORIGIN, links, seen) == []  # each file once per run


MAP_ROWS = "".join(
    f'<tr><td>Fig. {n}</td><td>what</td><td><a href="{page}#fig-{n}">there</a></td></tr>'
    for n, page in [(1, "a.html"), (2, "b.html"), ("3 and 4", "a.html"), ("5–14", "b.html")])


def test_paper_figure_map(tmp_path):
    bc.parse_html.cache_clear()
    site = tmp_path
    (site / "book").mkdir()
    captions = [{"page": "book/a.html", "id": "fig-1", "numbers": bc.paper_caption_numbers("Paper Fig. 1. A map.")},
                {"page": "book/b.html", "id": "fig-2", "numbers": bc.paper_caption_numbers("Paper Fig. 2 (a). X")},
                {"page": "book/a.html", "id": "fig-3 and 4", "numbers": [3, 4]},
                {"page": "book/b.html", "id": "fig-other", "numbers": [5]},
                {"page": "book/b.html", "id": "", "numbers": [6]},
                {"page": "book/b.html", "id": "fig-x", "numbers": [15]}]
    assert [c["numbers"] for c in captions[:2]] == [[1], [2]]
    assert bc.paper_caption_numbers("Paper Figs. 3 and 4. Two.") == [3, 4]
    assert bc.paper_caption_numbers("Not in the paper: Paper Fig. 3") == []
    assert bc.paper_figure_findings(site, captions[:2]) == [
        "no page book/paper_figures.html maps the paper's figures to the book (2 of its 14 figures are captioned"
        " \"Paper Fig. N\" in the book)"]
    # a map with a row for each figure but 13, a link to fig-5's place that is not in its row
    rows = MAP_ROWS.replace("5–14", "5–12") + '<tr><td>Fig. 14</td><td><a href="b.html#fig-other">x</a></td></tr>'
    (site / bc.PAPER_FIGURES_PAGE).write_text(_page(f"<table>{rows}</table><a href='b.html#fig-other'>x</a>"))
    captions[3]["id"] = "fig-other"
    assert bc.paper_figure_findings(site, captions) == [
        "the caption of a figure names the paper's Fig. 15, which does not exist (the paper has 14): book/b.html#fig-x",
        "the paper's Fig. 6 on book/b.html is in a figure without an id (the map cannot link to it)",
        "the paper's Fig. 13 has no row with a link in the map",
        "the paper's Fig. 5 at book/b.html#fig-other is linked from the map, but not from its row",
    ]
    captions[3]["id"] = "fig-unlisted"
    assert "the paper's Fig. 5 at book/b.html#fig-unlisted is not linked from the map" in bc.paper_figure_findings(
        site, captions)


def test_layout_and_print_findings_format():
    layout = {"page": {"width": 439, "viewport": 390, "culprit": "table at #t reaches 439 px"},
              "wide": [], "offscreen": [{"kind": "table column", "name": "status", "id": "t", "right": 439,
                                         "limit": 374}],
              "broken": [{"token": "toleran|ce", "id": "scorecard"}], "more": 2}
    assert bc.layout_findings(layout, 390) == [
        "page wider than the viewport at 390 px (439 px in 390 px): table at #t reaches 439 px",
        "table column 'status' off-screen at 390 px at #t (its right edge at 439 px, the box's at 374 px)",
        "'toleran|ce' broken mid-word at 390 px at #scorecard",
        "2 more words broken mid-word at 390 px"]
    printed = {"wide": [{"kind": "code block", "id": "c1", "content": 800, "room": 700, "cut": "error is at roundi"}],
               "splittable": [{"kind": "figure", "id": "fig-a", "value": "auto"},
                              {"kind": "figure", "id": "fig-b", "value": "auto"}]}
    assert bc.print_findings(printed) == [
        "code block wider than its box in print at 720 px (800 px in 700 px), cut off on paper at #c1:"
        " …error is at roundi",
        "figure may be split across printed pages (break-inside: auto) (2×) at #fig-a (also: #fig-b)"]


def test_log_findings():
    console = [
        {"level": "SEVERE", "source": "network", "message": f"{url} - Failed to load resource: {why}"}
        for url, why in [("https://cdn.example.org/mj.js", "net::ERR_NAME_NOT_RESOLVED"),
                         (f"{ORIGIN}/a.css", "net::ERR_FAILED"), (f"{ORIGIN}/gone.png", "404"),
                         (f"{ORIGIN}/favicon.ico", "404"), (f"{ORIGIN}/x.json", "404")]
    ] + [
        {"level": "SEVERE", "source": "console-api", "message": f'{ORIGIN}/book/p.html 3:9 "boom"'},
        {"level": "SEVERE", "source": "javascript", "message": f"{ORIGIN}/x.js 5:1 Uncaught TypeError: x"},
        {"level": "WARNING", "source": "console-api", "message": '"just a warning"'},
    ]
    network = [
        {"method": "Network.requestWillBeSent",
         "params": {"requestId": "1", "request": {"url": "https://cdn.example.org/mj.js"}}},
        {"method": "Network.requestWillBeSent", "params": {"requestId": "2", "request": {"url": f"{ORIGIN}/a.css"}}},
        {"method": "Network.loadingFailed", "params": {"requestId": "2", "errorText": "net::ERR_FAILED"}},
        {"method": "Network.requestWillBeSent", "params": {"requestId": "3", "request": {"url": f"{ORIGIN}/b.js"}}},
        {"method": "Network.loadingFailed", "params": {"requestId": "3", "errorText": "aborted", "canceled": True}},
        {"method": "Network.requestWillBeSent",
         "params": {"requestId": "4", "request": {"url": "data:image/png;base64,AA"}}},
    ]
    assert bc.log_findings(console, network, ORIGIN, frozenset({f"{ORIGIN}/gone.png"})) == [
        "request to another host (the book must need no network): https://cdn.example.org/mj.js",
        "failed request /a.css: net::ERR_FAILED",
        "console error (network): /x.json - Failed to load resource: 404",
        'console error (console-api): /book/p.html 3:9 "boom"',
        "console error (javascript): /x.js 5:1 Uncaught TypeError: x",
    ]


# --------------------------------------------------------------------------------------------
# In the browser: one page per check, all in one browser and one server
# --------------------------------------------------------------------------------------------

# The book's text column, narrower than the window; images no wider than it and figures kept whole on paper, as
# the book's theme and print style do.
COLUMN = ('<style>img {{ max-width: 100% }} @media print {{ figure {{ break-inside: avoid }} }}</style>'
          '<article style="max-width: 700px">{}</article>')


@pytest.fixture(scope="module")
def browser_site(tmp_path_factory):
    if not HAS_BROWSER:
        pytest.skip(NO_BROWSER)
    root = tmp_path_factory.mktemp("browser")
    site, shots = root / "html", root / "shots"
    (site / "book").mkdir(parents=True)
    shots.mkdir()
    (site / "book" / "wide.png").write_bytes(_png(1000, 20))
    (site / "book" / "small.png").write_bytes(_png(400, 20))
    (site / "book" / "retina.png").write_bytes(_png(1400, 20))
    driver = bc.start_browser(bc.CHROMIUM, bc.CHROMEDRIVER)
    try:
        with bc.serve(site) as origin:
            yield bc.Checker(driver, site, origin, shots)
    finally:
        driver.quit()


@pytest.fixture(scope="module")
def check(browser_site):
    """Write a page (its body inside the text column) and return the check's findings for it."""
    def check_body(name: str, body: str) -> list[str]:
        (browser_site.site / "book" / f"{name}.html").write_text(_page(COLUMN.format(body)))
        return browser_site.check_page(f"book/{name}.html")
    return check_body


def _at_width(found: list[str], width: int) -> list[str]:
    return [f for f in found if f" at {width} px" in f]


CLEAN = """
<h1 id="top">A clean page</h1>
<p>Prices of $5 and $10, Eq. (3) and <a href="#top">a link</a>; the tissue is fine, Beverton–Holt too.</p>
<pre style="white-space: pre-wrap">code may say $$x$$, \\frac, | a | b |, Eq. (bh_j1), kuramoto.energy_ratio, x_{k+1},
fig-foo</pre>
<p><code>$$</code> and <code>(snake_case_label)</code> and <code>late_gain</code> in inline code</p>
<p style="display: none">hidden: \\(x\\) and an issue</p>
<mjx-container display="true" style="display: block; overflow-x: auto"><span>narrow equation</span></mjx-container>
<table><tr><th>status</th></tr><tr><td>a narrow table</td></tr></table>
<dl><dt class="sig">late_gain(x=nan) -> kuramoto.energy_ratio</dt><dd><p>An API entry.</p></dd></dl>
<table class="indextable"><tr><td>late_gain() (in module nc.sections.kuramoto_x.setup_y)</td></tr></table>
<div class="cell_input"><pre style="white-space: pre-wrap">x = math.nan  # TODO: the gate</pre></div>
<div class="cell_output"><pre>a  1\nb  2\ndone</pre></div>
<figure id="fig-clean" style="break-inside: avoid"><img src="retina.png" width="700" alt="2x, at its width attribute">
  <figcaption>Not in the paper: a figure.</figcaption></figure>
<img src="wide.png" style="width: 500px; max-width: 100%" alt="2x without a width attribute">
<img src="small.png" style="width: 100px" alt="small, any width">
<img src="wide.png" loading="lazy" style="margin-top: 3000px; width: 300px" alt="lazy, below the first screen">
"""


@needs_browser
def test_clean_page_has_no_finding_and_two_screenshots(browser_site, check):
    assert check("clean", CLEAN) == []
    desktop, phone = bc.screenshot_paths(browser_site.screenshots, "book/clean.html")
    assert (_png_width(desktop), _png_width(phone)) == (1400, 390)
    assert struct.unpack(">I", desktop.read_bytes()[20:24])[0] > 3000  # the whole page, not the first screen
    assert browser_site.driver.execute_script("return matchMedia('print').matches") is False  # media reset


@needs_browser
def test_raw_tex_and_pipe_table(check):
    found = check("tex", "<p>Untypeset $$x$$ and $u_k$ and \\mathrm{d}t here.</p>"
                         "<p>| a | b |\n| --- | ---: |\n| 1 | 2 |</p>"
                         "<p id='ascii'>The cost int_{t_0}^{t_N} L dt.</p>")
    assert [f.split(" in the rendered")[0].split(" (")[0] for f in found] == [
        "raw TeX $$", "raw TeX $…$", "raw TeX command", "ASCII TeX in the prose", "Markdown pipe table left as text"]
    assert found[3] == "ASCII TeX in the prose (2×) at #ascii: …---: | | 1 | 2 | The cost int_{t_0}^{t_N} L dt.…" \
                       " (also: ^{t_N})"


@needs_browser
def test_image_shown_too_small_or_blurred(check):
    found = check("image", '<figure id="fig-x"><img src="retina.png" width="700" style="width: 300px"></figure>'
                           '<figure id="fig-y"><img src="wide.png" style="width: 600px"></figure>'
                           '<img src="small.png" style="width: 149px" alt="narrower than 150 px: not checked">'
                           '<img style="width: 400px" src="data:image/svg+xml,'
                           "%3Csvg xmlns='http://www.w3.org/2000/svg' width='10' height='10'/%3E\" alt='SVG'>")
    assert found == [
        "image shown at 43% of its width (300 of 700 px), too small to read at #fig-x: /book/retina.png",
        "image blurred on a high-density screen (shown at 600 px, 1000 px natural, under 1.9×) at #fig-y:"
        " /book/wide.png"]


@needs_browser
def test_wide_equation_and_table(check):
    found = check("wide", """
<div id="equation-eq-wide"><mjx-container display="true" style="display: block; overflow-x: auto">
  <span style="display: inline-block; width: 1000px">a wide equation</span></mjx-container></div>
<div style="overflow-x: auto"><table id="tbl"><tr><th>name</th> <th>status</th></tr>
  <tr><td>a</td> <td style="min-width: 900px">a wide table</td></tr></table></div>
<div class="highlight"><pre style="overflow-x: auto; white-space: pre">{}</pre></div>""".format("x" * 300))
    patterns = [
        r"display equation wider than its box at {} px \(1000 px in {} px\) at #equation-eq-wide: a wide equation",
        r"table wider than its box at {} px \(9\d\d px in {} px\) at #tbl: name status a a wide table",
        r"code or cell output wider than its box at {} px \(\d+ px in {} px\): x{{70}}",  # the font's metrics
        r"table column 'status' off-screen at {} px at #tbl \(its right edge at 9\d\d px, the box's at {} px\)",
    ]
    for width, room, edge in ((1400, 700, 708), (390, 374, 382)):
        at = _at_width(found, width)
        # at a phone's width a code block or an equation may scroll in its own box; a table may not
        shown = patterns if width == 1400 else [p for p in patterns if "table" in p]
        expected = [p.format(width, room if "off-screen" not in p else edge) for p in shown]
        assert len(at) == len(expected) and all(re.fullmatch(p, f) for p, f in zip(expected, at)), at


@needs_browser
def test_page_wider_than_the_phone_and_content_off_screen(check):
    found = check("offscreen", """
<div id="wide-box" style="width: 431px">a box 431 px wide, the page 439 px</div>
<div style="overflow-x: auto"><table id="scores"><thead><tr><th>name</th> <th>status</th></tr></thead>
  <tbody><tr><td>a</td> <td><p style="width: 360px">ok, in a cell</p></td></tr></tbody></table></div>
<figure id="fig-wide" style="width: 420px; margin: 0"><img src="small.png" style="width: 100px"></figure>
<table id="plain"><tr><td>no header</td> <td><p style="width: 340px">x</p></td></tr></table>""")
    assert _at_width(found, 1400) == []
    patterns = [  # a table's width depends on the font's metrics
        r"page wider than the viewport at 390 px \(439 px in 390 px\): div at #wide-box reaches 439 px",
        r"table wider than its box at 390 px \(4\d\d px in 374 px\) at #scores: name status a ok, in a cell",
        r"table wider than its box at 390 px \(3\d\d px in 374 px\) at #plain: no header x",
        r"table column 'status' off-screen at 390 px at #scores \(its right edge at 4\d\d px, the box's at 382 px\)",
        r"figure 'small.png' off-screen at 390 px at #fig-wide \(its right edge at 428 px, the box's at 390 px\)",
        r"table column 2 off-screen at 390 px at #plain \(its right edge at 3\d\d px, the box's at 390 px\)",
    ]
    phone = _at_width(found, 390)
    assert len(phone) == len(patterns) and all(re.fullmatch(p, f) for p, f in zip(patterns, phone)), phone


@needs_browser
def test_words_broken_mid_word(check):
    words = " ".join(f"word{c}{c}{c}{c}{c}{c}{c}{c}" for c in "abcdefgh")
    found = check("broken", f"""
<section id="scorecard">
  <p style="width: 45px; overflow-wrap: anywhere">tolerance</p>
  <p style="width: 85px; overflow-wrap: anywhere">Beverton–Holt and/or</p>
  <pre style="width: 40px; white-space: pre-wrap; overflow-wrap: anywhere">tolerance in code</pre>
  <p id="many" style="width: 60px; overflow-wrap: anywhere">{words} tolerance</p>
</section>""")
    for width in (1400, 390):
        at = _at_width(found, width)
        assert len(at) == bc.MAX_BROKEN_WORDS + 1, at
        assert re.fullmatch(rf"'tol\w+\|\w+' broken mid-word at {width} px at #scorecard", at[0])
        assert all(re.fullmatch(rf"'word(\w)\1*\|\w+' broken mid-word at {width} px at #many", f) for f in at[1:-1])
        assert at[-1] == f"4 more words broken mid-word at {width} px"


@needs_browser
def test_reference_printed_as_label(check):
    found = check("labels", "<p>As in Eq. (bh_j1) and (control_two_node); see fig-beverton-holt.</p>"
                            "<pre>(code_label) and fig-in-code</pre>")
    assert found == ["reference printed as its label (3×): …As in Eq. (bh_j1) and (control_two_node); see f… "
                     "(also: (control_two_node), fig-beverton-holt)"]


@needs_browser
def test_reader_words_in_text_and_code(check):
    found = check("words", "<p>A known issue.</p><pre># NBVAL_IGNORE_OUTPUT\nx = 1</pre>"
                           "<p id='p'>A prototype; the goal was missed.</p>"
                           "<div class='cell_input'><pre>x = 1  # TODO: prototype</pre></div>"
                           "<div class='cell_output'><pre>TODO</pre></div>")
    assert [f.split(":")[0] for f in found] == [
        "the word issue in the page", "an nbval marker in the page", "the book's machinery word 'prototype' in the"
        " page at #p", "the book's machinery word 'missed' in the page at #p", "the book's machinery word 'TODO' in"
        " the page"]


@needs_browser
def test_outputs_tables_and_names(check):
    found = check("outputs", """
<section id="results"><h2>Results of late_gain</h2>
<p>The tolerance is as kuramoto.energy_ratio; <code>kuramoto.fig12_free_order</code> is code.</p>
<p>A default of <code>nan</code> in the prose's code is code too.</p>
<div class="cell_input"><pre>x = math.nan</pre></div>
<div class="cell_output" id="out"><pre>energy
NODEC, 400 epochs      61.6323
NODEC, 50 epochs       63.1
direct optimum         61.60</pre>
<table><tr><th>test_predators_ratio</th><th>energy</th></tr><tr><td>free</td><td>NaN</td></tr></table></div>
<figure id="fig-n"><img src="small.png" style="width: 100px"><figcaption>Paper Fig. 2. The energy_ratio.</figcaption>
</figure>
<dl><dt class="sig">energy_ratio(x=nan) -> kuramoto.energy_ratio</dt><dd><p>Returns a ratio.</p></dd></dl>
</section>""")
    assert found == [
        "monospaced text table in a cell output (3 lines) at #out: NODEC, 400 epochs      61.6323",
        "missing value shown as NaN at #out: …t_predators_ratio energy free NaN Paper Fig. 2. The energy_ra…",
        "record key 'kuramoto.energy_ratio' shown to the reader at #results: …te_gain The tolerance is as"
        " kuramoto.energy_ratio; is code. A default of in…",
        "code name 'late_gain' in a table, heading or caption at #results: …Results of late_gain test_predators_ratio"
        " energy f…",
        "code name 'test_predators_ratio' in a table, heading or caption at #out: …Results of late_gain"
        " test_predators_ratio energy free NaN Paper Fig. 2.…",
        "code name 'energy_ratio' in a table, heading or caption at #fig-n: …gy free NaN Paper Fig. 2. The"
        " energy_ratio.…",
    ]


@needs_browser
def test_own_numbers_and_paper_captions(browser_site, check):
    found = check("numbers", """
<style>.caption-number, .eqno { display: none }</style>
<figure id="fig-a"><img src="small.png" style="width: 100px"><figcaption><p><span class="caption-number">Fig. 5
  </span><span class="caption-text">Paper Fig. 9 (a). Position.</span></p></figcaption></figure>
<figure id="fig-b"><img src="small.png" style="width: 100px"><figcaption><p><span class="caption-number">Fig. 6
  </span><span class="caption-text">Paper Figs. 3 and 4. Two.</span></p></figcaption></figure>
<div class="math" id="equation-x"><span class="eqno">(2)<a class="headerlink" href="#equation-x">#</a></span>
  x = 1</div>""")
    assert found == ["the book's own figure number 'Fig. 5' in the page (2×) at #fig-a (also: 'Fig. 6')",
                     "the book's own equation number '(2)' in the page at #equation-x"]
    assert [c for c in browser_site.captions if c["page"] == "book/numbers.html"] == [
        {"page": "book/numbers.html", "id": "fig-a", "numbers": [9]},
        {"page": "book/numbers.html", "id": "fig-b", "numbers": [3, 4]}]


@needs_browser
def test_figure_texts_of_linked_pngs(browser_site, check):
    pytest.importorskip("PIL")
    (browser_site.site / "figures").mkdir(exist_ok=True)
    _axes_png(browser_site.site / "figures" / "fig-t.png", [{"title": "(a)"}, {"title": "(a)"}])
    found = check("figtext", '<a href="../figures/fig-t.png" download>PNG</a>')
    assert found == ["figure figures/fig-t.png: two panels titled '(a)'"]


@needs_browser
def test_printed(check):
    found = check("print", """
<style>@media print { #fig-split { break-inside: auto } }</style>
<div class="highlight" id="code"><pre style="overflow-x: auto; white-space: pre">{}</pre></div>
<figure id="fig-split"><img src="small.png" style="width: 100px"></figure>
<figure id="fig-kept"><img src="small.png" style="width: 100px"></figure>
<div class="cell_output"><img src="small.png" style="width: 100px; break-inside: avoid"></div>
<div class="cell_output" id="out"><img src="small.png" style="width: 100px"></div>
""".replace("{}", "x = 1  # the error is at " + "roundi" * 40))
    printed = [f for f in found if "print" in f]
    assert len(printed) == 3, printed
    assert re.fullmatch(r"code block wider than its box in print at 720 px \(\d+ px in \d+ px\), cut off on paper"
                        r" at #code: …(?:\w| )*", printed[0]), printed[0]
    assert printed[1:] == ["figure may be split across printed pages (break-inside: auto) at #fig-split",
                           "output image may be split across printed pages (break-inside: auto) at #out"]


@needs_browser
def test_broken_image_link_console_error_and_network(check):
    found = check("broken-links", '<img src="missing.png"><a href="nowhere.html">x</a>'
                                  '<script>console.error("boom"); fetch("http://example.invalid/x").catch(() => {})'
                                  '</script>')
    assert "image did not load: /book/missing.png" in found
    assert "broken link /book/nowhere.html: no file book/nowhere.html" in found
    assert "request to another host (the book must need no network): http://example.invalid/x" in found
    assert any(f.startswith("console error (console-api): /book/broken-links.html") and '"boom"' in f for f in found)
    assert len(found) == 4, found


@needs_browser
def test_command_line(tmp_path):
    site = tmp_path / "html"
    (site / "book").mkdir(parents=True)
    (site / "index.html").write_text('<meta http-equiv="Refresh" content="0; url=book/good.html" />')
    (site / "book" / "good.html").write_text(_page("<figure id='fig-p' style='break-inside: avoid'><figcaption>"
                                                   "Paper Fig. 1. A.</figcaption></figure>"))
    (site / "book" / "bad.html").write_text(_page("<p>Untypeset $$x$$ here.</p>"))
    shots = tmp_path / "shots"
    proc = subprocess.run([sys.executable, str(TOOL), "--site", str(site), "--screenshots", str(shots)],
                          capture_output=True, text=True, timeout=120)
    lines = proc.stdout.splitlines()
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert lines[0].startswith("book/bad.html: 1 finding (")
    assert lines[1] == "  book/bad.html: raw TeX $$ in the rendered text (2×): …Untypeset $$x$$ here.…"
    assert lines[2].startswith("book/good.html: ok (")
    assert lines[3].startswith("index.html: ok (redirect to book/good.html")
    assert lines[4:6] == [  # the map of the paper's figures, across pages, after them
        "book/paper_figures.html (the paper's figures, across pages): 1 finding",
        "  book/paper_figures.html: no page book/paper_figures.html maps the paper's figures to the book (1 of its"
        " 14 figures are captioned \"Paper Fig. N\" in the book)"]
    assert lines[-1].startswith("browser check: 3 pages, 2 findings")
    assert sorted(p.name for p in shots.iterdir()) == [
        "book_bad.phone.png", "book_bad.png", "book_good.phone.png", "book_good.png"]
