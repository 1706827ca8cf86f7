"""tools/browser_check.py: the link/anchor checker and the raw-TeX detector, and (where Debian's
chromium is installed) one whole run on a tiny synthetic site."""

import importlib.util
import shutil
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


def _png() -> bytes:
    """A valid 1×1 PNG."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    header = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(b"\x00\xff\x00\x00")) + chunk(b"IEND", b""))


def _page(body: str) -> str:
    return f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>t</title></head><body>{body}</body></html>"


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


def test_pages_and_redirects(site):
    assert bc.list_pages(site) == ["book/a.html", "book/b.html", "index.html"]
    assert bc.parse_html(site / "index.html").refresh == "book/a.html"
    assert bc.default_screenshots(site) == ["book/a.html"]


def test_raw_tex_detector():
    assert bc.find_raw_tex("Typeset: x = 1, and prices in $ and \\ are fine.") == []
    found = bc.find_raw_tex("The loss \\(J = x^2\\) and\n$$y$$ and $$z$$ and \\[ a \\]")
    assert [f.split(" in the rendered")[0] for f in found] == [
        "raw TeX \\(", "raw TeX \\[", "raw TeX $$ (4×)"]
    assert "The loss \\(J = x^2\\)" in found[0]


def test_event_findings():
    s = "S"
    events = [
        {"sessionId": s, "method": "Network.requestWillBeSent",
         "params": {"requestId": "1", "request": {"url": "https://cdn.example.org/mj.js"}}},
        {"sessionId": s, "method": "Log.entryAdded", "params": {"entry": {
            "level": "error", "source": "network", "url": "https://cdn.example.org/mj.js",
            "text": "Failed to load resource"}}},
        {"sessionId": s, "method": "Network.requestWillBeSent",
         "params": {"requestId": "2", "request": {"url": f"{ORIGIN}/a.css"}}},
        {"sessionId": s, "method": "Network.loadingFailed",
         "params": {"requestId": "2", "errorText": "net::ERR_FAILED"}},
        {"sessionId": s, "method": "Network.requestWillBeSent",
         "params": {"requestId": "3", "request": {"url": "data:image/png;base64,AA"}}},
        {"sessionId": s, "method": "Runtime.consoleAPICalled",
         "params": {"type": "error", "args": [{"type": "string", "value": "boom"}]}},
        {"sessionId": s, "method": "Runtime.consoleAPICalled",
         "params": {"type": "log", "args": [{"type": "string", "value": "fine"}]}},
        {"sessionId": s, "method": "Runtime.exceptionThrown", "params": {"exceptionDetails": {
            "text": "Uncaught", "url": f"{ORIGIN}/x.js", "lineNumber": 4,
            "exception": {"description": "TypeError: x is undefined\n    at x.js:5"}}}},
        {"sessionId": "other", "method": "Runtime.consoleAPICalled",
         "params": {"type": "error", "args": [{"type": "string", "value": "another tab"}]}},
    ]
    assert bc.event_findings(events, s, ORIGIN) == [
        "request to another host (the book must need no network): https://cdn.example.org/mj.js",
        "failed request /a.css: net::ERR_FAILED",
        "console.error: boom",
        "uncaught exception (/x.js:5): TypeError: x is undefined",
    ]


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Debian's chromium")
def test_whole_check_in_chromium(tmp_path):
    site = tmp_path / "html"
    (site / "book").mkdir(parents=True)
    (site / "book" / "pic.png").write_bytes(_png())
    (site / "book" / "good.html").write_text(_page(
        '<p id="p">Fine text. <a href="bad.html">next</a> <a href="#p">here</a></p>'
        '<img src="pic.png" alt="ok" loading="lazy" style="margin-top:5000px">'
        "<pre>code may say $$x$$ and \\(y\\)</pre><p><code>$$</code></p>"))
    (site / "book" / "bad.html").write_text(_page(
        "<p>Untypeset $$x$$ here.</p><img src=\"missing.png\" alt=\"gone\">"))
    shots = tmp_path / "shots"
    proc = subprocess.run(
        [sys.executable, str(TOOL), "--site", str(site), "--screenshots", str(shots),
         "--shoot", "book/good.html"],
        capture_output=True, text=True, timeout=120)
    out = proc.stdout
    assert proc.returncode == 1, out + proc.stderr
    lines = out.splitlines()
    bad = [i for i, line in enumerate(lines) if line.startswith("book/bad.html: 2 findings")]
    assert bad, out
    bad = bad[0]
    assert lines[bad + 1].strip().startswith("raw TeX $$ (2×) in the rendered text: …Untypeset $$x$$ here.")
    assert lines[bad + 2].strip() == "image did not load: /book/missing.png"
    assert any(line.startswith("book/good.html: ok") for line in lines), out
    assert lines[-1].startswith("browser check: 2 pages, 2 findings"), out
    assert (shots / "good.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
