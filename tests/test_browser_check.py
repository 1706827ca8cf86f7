"""tools/browser_check.py: the text classifiers, the link/anchor checker and the log filter without a browser;
then (where Debian's chromium, its chromedriver and selenium are installed) each check on a tiny page in one
browser started for the module, and one whole run of the command line."""

import importlib.util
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
    return f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>t</title></head><body>{body}</body></html>"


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

COLUMN = '<article style="width: 700px">{}</article>'  # the book's text column, narrower than the window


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


CLEAN = """
<h1 id="top">A clean page</h1>
<p>Prices of $5 and $10, Eq. (3) and <a href="#top">a link</a>; the tissue is fine.</p>
<pre>code may say $$x$$, \\frac, | a | b |, Eq. (bh_j1) and fig-foo</pre>
<p><code>$$</code> and <code>(snake_case_label)</code> in inline code</p>
<p style="display: none">hidden: \\(x\\) and an issue</p>
<mjx-container display="true" style="display: block; overflow-x: auto"><span>narrow equation</span></mjx-container>
<table><tr><td>a narrow table</td></tr></table>
<img src="wide.png" style="width: 650px" alt="large, shown at 65 %">
<img src="small.png" style="width: 100px" alt="small, any width">
<img src="wide.png" loading="lazy" style="margin-top: 3000px" alt="lazy, below the first screen">
"""


@needs_browser
def test_clean_page_has_no_finding_and_two_screenshots(browser_site, check):
    assert check("clean", CLEAN) == []
    desktop, phone = bc.screenshot_paths(browser_site.screenshots, "book/clean.html")
    assert (_png_width(desktop), _png_width(phone)) == (1400, 390)
    assert struct.unpack(">I", desktop.read_bytes()[20:24])[0] > 3000  # the whole page, not the first screen


@needs_browser
def test_raw_tex_and_pipe_table(check):
    found = check("tex", "<p>Untypeset $$x$$ and $u_k$ and \\mathrm{d}t here.</p>"
                         "<p>| a | b |\n| --- | ---: |\n| 1 | 2 |</p>")
    assert [f.split(" in the rendered")[0].split(" (")[0] for f in found] == [
        "raw TeX $$", "raw TeX $…$", "raw TeX command", "Markdown pipe table left as text"]


@needs_browser
def test_image_shown_too_small(check):
    found = check("image", '<figure id="fig-x"><img src="wide.png" style="width: 300px"></figure>')
    assert found == ["image shown at 30% of its width (300 of 1000 px), too small to read at #fig-x: /book/wide.png"]


@needs_browser
def test_wide_equation_and_table(check):
    found = check("wide", """
<div id="equation-eq-wide"><mjx-container display="true" style="display: block; overflow-x: auto">
  <span style="display: inline-block; width: 1000px">a wide equation</span></mjx-container></div>
<div style="overflow-x: auto"><table><tr><td style="min-width: 900px">a wide table</td></tr></table></div>
<div class="highlight"><pre style="overflow-x: auto; white-space: pre">{}</pre></div>""".format("x" * 300))
    assert found[:2] == [
        "display equation wider than its box (1000 px in 700 px) at #equation-eq-wide: a wide equation",
        "table wider than its box (906 px in 700 px): a wide table",
    ]
    # the code line's width depends on the monospace font's metrics
    assert len(found) == 3 and re.fullmatch(r"code or cell output wider than its box \(\d+ px in 700 px\): x{70}", found[2])


@needs_browser
def test_reference_printed_as_label(check):
    found = check("labels", "<p>As in Eq. (bh_j1) and (control_two_node); see fig-beverton-holt.</p>"
                            "<pre>(code_label) and fig-in-code</pre>")
    assert found == ["reference printed as its label (3×): …As in Eq. (bh_j1) and (control_two_node); see f… "
                     "(also: (control_two_node), fig-beverton-holt)"]


@needs_browser
def test_reader_words_in_text_and_code(check):
    found = check("words", "<p>A known issue.</p><pre># NBVAL_IGNORE_OUTPUT\nx = 1</pre>")
    assert [f.split(":")[0] for f in found] == ["the word issue in the page", "an nbval marker in the page"]


@needs_browser
def test_broken_image_link_console_error_and_network(check):
    found = check("broken", '<img src="missing.png"><a href="nowhere.html">x</a>'
                            '<script>console.error("boom"); fetch("http://example.invalid/x").catch(() => {})</script>')
    assert "image did not load: /book/missing.png" in found
    assert "broken link /book/nowhere.html: no file book/nowhere.html" in found
    assert "request to another host (the book must need no network): http://example.invalid/x" in found
    assert any(f.startswith("console error (console-api): /book/broken.html") and '"boom"' in f for f in found)
    assert len(found) == 4, found


@needs_browser
def test_command_line(tmp_path):
    site = tmp_path / "html"
    (site / "book").mkdir(parents=True)
    (site / "index.html").write_text('<meta http-equiv="Refresh" content="0; url=book/good.html" />')
    (site / "book" / "good.html").write_text(_page("<p>Fine.</p>"))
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
    assert lines[-1].startswith("browser check: 3 pages, 1 findings")
    assert sorted(p.name for p in shots.iterdir()) == [
        "book_bad.phone.png", "book_bad.png", "book_good.phone.png", "book_good.png"]
