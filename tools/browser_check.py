#!/usr/bin/env python3
"""Open every page of the built book in headless Chromium and fail on what a reader would see broken.

    .venv/bin/python tools/browser_check.py --site _build/html --screenshots _build/screenshots

Each HTML page (``_static/``, ``_sources/`` and ``_images/`` left out) is served from a local server and loaded
at 1400 px width, after MathJax has typeset it and every image (lazy ones too) has loaded. It reports:

* math left untypeset in the visible text outside code and MathJax's output: ``\\(``, ``\\[``, ``$$``,
  ``$...$`` or a TeX command such as ``\\frac``;
* a Markdown pipe table left as text (a line ``| a | b |`` or ``| --- | ---: |``), outside code;
* a figure, equation or section reference printed as its label: ``Eq. (bh_j1)``, ``(control_two_node)``,
  ``fig-beverton-holt``, outside code;
* the word "issue(s)" or an nbval marker ``NBVAL_`` anywhere a reader sees it, code cells included;
* an image that did not load, or one over 600 px wide shown at under 60 % of its width (too small to read);
* a display equation, a table, a code block or a cell output wider than the box that holds it (clipped, or
  scrolled sideways; the book's code is wrapped at 88 characters); ``OVERFLOW_EXEMPT`` can spare some;
* a broken internal link or anchor (target file missing, or no element with that id/name);
* a console error (uncaught exception, ``console.error``, a resource that failed to load);
* any request to a host other than the local server: the book must need no network.

A redirect page (the book's ``index.html``) is not loaded; its target is checked as a link. Every other page
gets two full-page screenshots under ``--screenshots``: ``book_kuramoto.png`` at 1400 px and
``book_kuramoto.phone.png`` at 390 px. Selenium drives Debian's chromium through its chromedriver (both given
by path, so nothing is downloaded); network requests come from Chrome's performance log. Exit status 0 only
with no findings; each finding is one line naming its page.
"""

from __future__ import annotations

import argparse
import base64
import functools
import html.parser
import http.server
import json
import re
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit

try:
    from selenium import webdriver
    from selenium.common.exceptions import WebDriverException
    from selenium.webdriver.chrome.service import Service
except ImportError:  # the pure-Python checks (and their unit tests) need no browser
    webdriver = None

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--hide-scrollbars"]
PAGE_TIMEOUT_S = 30
SKIP_DIRS = {"_static", "_sources", "_images"}
DESKTOP = {"width": 1400, "height": 1000, "deviceScaleFactor": 1, "mobile": False}
PHONE = {"width": 390, "height": 844, "deviceScaleFactor": 1, "mobile": True}
MAX_SHOT_HEIGHT = 60_000  # px: a taller page's screenshot stops there (the API page is 56 000 px at phone width)

MIN_IMAGE_SCALE = 0.6  # shown width / natural width below which a large image's text is too small to read
MIN_SCALED_WIDTH = 600  # px of natural width: smaller images are icons or already at their size
OVERFLOW_TOLERANCE_PX = 3
WIDE_CANDIDATES = 'mjx-container[display="true"], table, pre, div.cell_output'
# Wide content inside these is not reported. Nothing is exempt: the book's code is wrapped at the column's width
# (88 characters) and its cells print lines that fit, so a scrolling code block or output is a defect.
OVERFLOW_EXEMPT = ""

# Text a reader never sees as such, and code (where TeX, tables and labels may be meant literally).
HIDDEN_TEXT = "script, style, noscript, template, mjx-container"
CODE_TEXT = "pre, code, kbd, samp"


# --------------------------------------------------------------------------------------------
# Pure-Python parts (unit-tested without a browser)
# --------------------------------------------------------------------------------------------

RAW_TEX = (
    ("\\(", re.compile(r"\\\(")),
    ("\\[", re.compile(r"\\\[")),
    ("$$", re.compile(r"\$\$")),
    # TeX's inline rule, as pandoc applies it: no space inside either dollar, none a digit after the closing
    # one, so that "$5 and $10" is not math.
    ("$…$", re.compile(r"(?<![\\$\w])\$(?=[^\s$])[^$\n]{0,200}(?<=[^\s\\])\$(?![\w$])")),
    ("command", re.compile(r"\\[A-Za-z]{2,}")),
)
PIPE_TABLE = re.compile(
    r"^[ \t]*\|(?:[^|\n]*\|){2,}[ \t]*$"  # a row: | a | b |
    r"|^[ \t]*\|?[ \t]*:?-{3,}:?[ \t]*(?:\|[ \t]*:?-{3,}:?[ \t]*)+\|?[ \t]*$",  # a separator: | --- | ---: |
    re.M,
)
LABEL_REFERENCE = re.compile(
    # Eq. (bh_j1), Eq. bh_j1: a name where the number should be
    r"\bEqs?\.\s*(?:\((?=[\w-]*[a-z_])[A-Za-z][\w-]*\)|[a-z][a-z0-9]*(?:[_-][a-z0-9]+)+\b)"
    r"|(?<![\w)])\([a-z][a-z0-9]*(?:_[a-z0-9]+)+\)"  # (control_two_node): a snake_case label alone
    r"|(?<![\w/#.-])(?:fig|sec|eq|tbl|result)-[a-z0-9]+(?:-[a-z0-9]+)*(?![\w-])"  # the book's target names
)
READER_WORDS = (
    ("the word issue", re.compile(r"\bissues?\b", re.I)),
    ("an nbval marker", re.compile(r"NBVAL_\w*")),
)


def _report(what: str, text: str, matches: list[re.Match], context: int = 30) -> str:
    """One finding for ``matches`` in ``text``: how many, the first in context, the other distinct ones."""
    first = matches[0]
    snippet = " ".join(text[max(0, first.start() - context) : first.end() + context].split())
    times = f" ({len(matches)}×)" if len(matches) > 1 else ""
    shown = dict.fromkeys(" ".join(m.group().split()) for m in matches)
    others = list(shown)[1:]
    also = f" (also: {', '.join(others[:5])}{', …' if len(others) > 5 else ''})" if others else ""
    return f"{what}{times}: …{snippet}…{also}"


def _find_each(text: str, patterns, what: str) -> list[str]:
    """One finding per ``(name, pattern)`` that matches ``text``, described as ``what`` with the name filled in."""
    found = ((name, list(pattern.finditer(text))) for name, pattern in patterns)
    return [_report(what.format(name), text, matches) for name, matches in found if matches]


def find_raw_tex(text: str) -> list[str]:
    """One finding per kind of untypeset TeX (``\\(``, ``\\[``, ``$$``, ``$…$``, ``\\command``) in ``text``."""
    return _find_each(text, RAW_TEX, "raw TeX {} in the rendered text")


def find_pipe_tables(text: str) -> list[str]:
    """A finding when lines of ``text`` look like a Markdown pipe table that was not rendered."""
    matches = list(PIPE_TABLE.finditer(text))
    return [_report("Markdown pipe table left as text", text, matches, context=0)] if matches else []


def find_label_references(text: str) -> list[str]:
    """A finding when ``text`` shows a reference's label (``Eq. (bh_j1)``, ``fig-foo``) instead of its number."""
    matches = list(LABEL_REFERENCE.finditer(text))
    return [_report("reference printed as its label", text, matches)] if matches else []


def find_reader_words(text: str) -> list[str]:
    """A finding per word a reader must not see (``issue``, ``NBVAL_``) in ``text``."""
    return _find_each(text, READER_WORDS, "{} in the page")


class _IdParser(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.hrefs: list[str] = []
        self.refresh: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("name"):
            self.ids.add(a["name"])
        if tag == "a" and a.get("href") is not None:
            self.hrefs.append(a["href"])
        if tag == "meta" and (a.get("http-equiv") or "").lower() == "refresh":
            m = re.search(r"url\s*=\s*['\"]?([^'\"\s;]+)", a.get("content") or "", re.I)
            if m:
                self.refresh = m.group(1)

    handle_startendtag = handle_starttag


@functools.lru_cache(maxsize=None)
def parse_html(path: Path) -> _IdParser:
    """The ids/names, hrefs and meta-refresh target of an HTML file (cached per file)."""
    parser = _IdParser()
    parser.feed(path.read_text(encoding="utf-8", errors="replace"))
    parser.close()
    return parser


def url_to_file(site: Path, url_path: str) -> Path:
    """The file under ``site`` that the server would send for a URL path."""
    rel = unquote(url_path).lstrip("/")
    target = site / rel
    if not rel or url_path.endswith("/") or target.is_dir():
        target = target / "index.html"
    return target


def check_link(site: Path, origin: str, url: str) -> str | None:
    """A finding for one absolute link URL (as ``a.href`` gives it), or None when it is fine.

    ``origin`` is the local server's ``http://host:port``. Links elsewhere (other hosts,
    ``mailto:``, ``javascript:``, ...) are not checked.
    """
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or f"{parts.scheme}://{parts.netloc}" != origin:
        return None
    target = url_to_file(site, parts.path)
    shown = target.relative_to(site).as_posix() if target.is_relative_to(site) else parts.path
    if not target.resolve().is_relative_to(site.resolve()) or not target.is_file():
        return f"broken link {url[len(origin):]}: no file {shown}"
    fragment = unquote(parts.fragment)
    if fragment and target.suffix in (".html", ".htm"):
        if fragment not in parse_html(target).ids:
            return f"broken anchor {url[len(origin):]}: {shown} has no id {fragment!r}"
    return None


def check_links(site: Path, origin: str, urls: list[str]) -> list[str]:
    """Findings for a page's link URLs, each broken target reported once."""
    findings: list[str] = []
    for url in urls:
        finding = check_link(site, origin, url)
        if finding and finding not in findings:
            findings.append(finding)
    return findings


def static_links(site: Path, page: str, origin: str) -> list[str]:
    """The absolute URLs of an HTML file's ``a[href]``, resolved as a browser would (no <base>)."""
    base = f"{origin}/{page}"
    return [urljoin(base, href.strip()) for href in parse_html(site / page).hrefs]


def list_pages(site: Path) -> list[str]:
    """Every HTML page of the site, relative POSIX paths, sorted."""
    pages = []
    for path in site.rglob("*.html"):
        rel = path.relative_to(site)
        if rel.parts[0] in SKIP_DIRS or any(p.startswith(".") for p in rel.parts):
            continue
        pages.append(rel.as_posix())
    return sorted(pages)


def screenshot_paths(folder: Path, page: str) -> tuple[Path, Path]:
    """The desktop and phone screenshots of a page: book/kuramoto.html gives book_kuramoto(.phone).png."""
    stem = page.removesuffix(".html").replace("/", "_")
    return folder / f"{stem}.png", folder / f"{stem}.phone.png"


def _is_local(url: str) -> bool:
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https", "ws", "wss"):
        return True  # data:, blob:, about:, chrome-extension: ... are not network requests
    return parts.hostname == "127.0.0.1"


def log_findings(console: list[dict], network: list[dict], origin: str,
                 bad_images: frozenset[str] = frozenset()) -> list[str]:
    """Off-site requests, failed same-origin requests and console errors of one page.

    ``console`` holds chromedriver's browser-log entries (``level``, ``source``, ``message``), ``network``
    the DevTools events (``method``, ``params``) of its performance log. A resource reported otherwise (an
    off-site request, an image in ``bad_images``, a failed request) is not reported again as a console error.
    """
    findings: list[str] = []

    def add(finding: str) -> None:
        if finding not in findings:
            findings.append(finding)

    covered = set(bad_images) | {f"{origin}/favicon.ico"}  # the favicon is the browser's own guess
    requests: dict[str, str] = {}
    for event in network:
        method, p = event.get("method"), event.get("params", {})
        if method == "Network.requestWillBeSent":
            url = p["request"]["url"]
            requests[p["requestId"]] = url
            if not _is_local(url):
                covered.add(url)
                add(f"request to another host (the book must need no network): {url}")
        elif method == "Network.loadingFailed":
            url = requests.get(p["requestId"], "?")
            if url.startswith(origin) and not p.get("canceled") and url not in covered:
                covered.add(url)
                add(f"failed request {url.removeprefix(origin)}: {p.get('errorText')}")
    for entry in console:
        if entry.get("level") != "SEVERE":
            continue
        message = entry.get("message", "")
        if entry.get("source") == "network" and message.split(" - ", 1)[0] in covered:
            continue
        add(f"console error ({entry.get('source')}): {message.replace(origin, '')}")
    return findings


# --------------------------------------------------------------------------------------------
# The local server
# --------------------------------------------------------------------------------------------


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args) -> None:  # noqa: A002 - the base class's name
        pass


@contextmanager
def serve(site: Path):
    """Serve ``site`` on a free port of 127.0.0.1; yields the origin ``http://127.0.0.1:PORT``."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, name="site-server", daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


# --------------------------------------------------------------------------------------------
# The browser
# --------------------------------------------------------------------------------------------

WAIT_MATHJAX_JS = """
return (window.MathJax && MathJax.startup && MathJax.startup.promise)
  ? MathJax.startup.promise.then(() => true) : true;
"""

NEXT_FRAME_JS = "return new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));"

# Run once a page has loaded and MathJax is done; arguments[0] carries the thresholds and selectors.
INSPECT_JS = r"""
const o = arguments[0];
return (async () => {
  // Every image, lazy ones too, loaded (or failed) and decoded before anything is measured.
  const imgs = Array.from(document.images);
  for (const img of imgs) if (img.loading === 'lazy') img.loading = 'eager';
  const decoded = new Map();
  await Promise.all(imgs.map(async (img) => {
    if (!img.complete) {
      await new Promise((r) => {
        img.addEventListener('load', r, {once: true});
        img.addEventListener('error', r, {once: true});
        setTimeout(r, 10000);
      });
    }
    try { await img.decode(); decoded.set(img, true); } catch (e) { decoded.set(img, false); }
  }));
  await document.fonts.ready;

  const badImages = [], smallImages = [];
  for (const img of imgs) {
    const src = img.currentSrc || img.src || img.getAttribute('src') || '';
    const svg = /\.svg(\?|#|$)/i.test(src) || src.startsWith('data:image/svg');
    if (!img.complete || !decoded.get(img) || (img.naturalWidth === 0 && !svg)) {
      badImages.push(src ? src : '<img> without src: ' + img.outerHTML.slice(0, 120));
    } else if (img.naturalWidth > o.minScaledWidth && img.clientWidth > 0
               && img.clientWidth < o.minImageScale * img.naturalWidth) {
      const near = img.closest('[id]');
      smallImages.push({src, id: near ? near.id : '', shown: img.clientWidth, natural: img.naturalWidth});
    }
  }

  // Wide content: wider than the nearest box that clips or scrolls it, or than the article column.
  const clips = (e) => getComputedStyle(e).overflowX !== 'visible';
  const holder = (el) => {
    const column = el.closest('article') || document.body;
    for (let p = el.parentElement; p && p !== column; p = p.parentElement) if (clips(p)) return p;
    return column;
  };
  const tex = new Map();
  try { for (const item of MathJax.startup.document.math) tex.set(item.typesetRoot, item.math); } catch (e) {}
  const describe = (el) => {
    const near = el.closest('[id]');
    const text = (tex.get(el) || el.textContent || '').replace(/\s+/g, ' ').trim().slice(0, 70);
    const kind = el.matches('mjx-container') ? 'display equation' : el.localName === 'table' ? 'table'
               : 'code or cell output';
    return {kind, id: near ? near.id : '', text};
  };
  const wide = [];
  for (const el of document.querySelectorAll(o.wideCandidates)) {
    if (o.exempt && el.closest(o.exempt)) continue;
    if (!el.checkVisibility()) continue;
    const box = holder(el);
    const content = Math.max(el.scrollWidth, Math.round(el.getBoundingClientRect().width));
    const room = clips(el) ? Math.min(el.clientWidth, box.clientWidth) : box.clientWidth;
    if (content > room + o.tolerance) wide.push({...describe(el), content, room});
  }

  // The visible text, a line break between blocks: all of it, and the prose (code left out).
  const visible = new Map(), blocks = new Map();
  const isVisible = (el) => {
    if (!visible.has(el)) visible.set(el, el.checkVisibility({visibilityProperty: true}));
    return visible.get(el);
  };
  const blockOf = (el) => {
    if (!blocks.has(el)) {
      const inline = el.parentElement && getComputedStyle(el).display === 'inline';
      blocks.set(el, inline ? blockOf(el.parentElement) : el);
    }
    return blocks.get(el);
  };
  const all = [], prose = [];
  let allBlock = null, proseBlock = null;
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const parent = node.parentElement;
    if (!parent || parent.closest(o.hiddenText) || !isVisible(parent)) continue;
    const block = blockOf(parent);
    if (block !== allBlock) { all.push('\n'); allBlock = block; }
    all.push(node.nodeValue);
    if (parent.closest(o.codeText)) continue;
    if (block !== proseBlock) { prose.push('\n'); proseBlock = block; }
    prose.push(node.nodeValue);
  }

  const links = Array.from(document.querySelectorAll('a[href]'), (a) => a.href);
  return {badImages, smallImages, wide, links, images: imgs.length, text: all.join(''), prose: prose.join('')};
})();
"""


def start_browser(chromium: str, chromedriver: str) -> webdriver.Chrome:
    """Headless chromium under its chromedriver, logging the console and the network."""
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in CHROMIUM_ARGS:
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    options.add_experimental_option("perfLoggingPrefs", {"enableNetwork": True, "enablePage": False})
    driver = webdriver.Chrome(service=Service(chromedriver), options=options)
    driver.set_page_load_timeout(PAGE_TIMEOUT_S)
    driver.set_script_timeout(PAGE_TIMEOUT_S)
    return driver


def _at(element_id: str) -> str:
    return f" at #{element_id}" if element_id else ""


def inspection_findings(info: dict, site: Path, origin: str) -> list[str]:
    """The findings of INSPECT_JS's result for one page (all but the console and network ones)."""
    findings = find_raw_tex(info["prose"]) + find_pipe_tables(info["prose"])
    findings += find_label_references(info["prose"]) + find_reader_words(info["text"])
    findings += [f"image did not load: {src.removeprefix(origin)}" for src in info["badImages"]]
    findings += [f"image shown at {i['shown'] / i['natural']:.0%} of its width ({i['shown']} of {i['natural']} px),"
                 f" too small to read{_at(i['id'])}: {i['src'].removeprefix(origin)}" for i in info["smallImages"]]
    findings += [f"{w['kind']} wider than its box ({w['content']} px in {w['room']} px){_at(w['id'])}: {w['text']}"
                 for w in info["wide"]]
    return findings + check_links(site, origin, info["links"])


class Checker:
    """Checks pages one after the other in one browser tab."""

    def __init__(self, driver: webdriver.Chrome, site: Path, origin: str, screenshots: Path) -> None:
        self.driver, self.site, self.origin, self.screenshots = driver, site, origin, screenshots
        self.stats = ""
        self.stage = ""  # what check_page was doing, for the finding when the browser fails

    def check_page(self, page: str) -> list[str]:
        """The findings of one page; raises WebDriverException when the browser fails on it."""
        self.stats = ""
        refresh = parse_html(self.site / page).refresh
        if refresh:  # a redirect page (the book's index.html): check its target, do not load it
            finding = check_link(self.site, self.origin, urljoin(f"{self.origin}/{page}", refresh))
            self.stats = f"redirect to {refresh}, "
            return [f"redirect: {finding}"] if finding else []
        d = self.driver
        self.stage = "loading the page"
        # Each page as on a reader's first visit: no storage left by the page before, no log of it either.
        d.execute_script("try { localStorage.clear(); sessionStorage.clear() } catch (e) {}")
        d.get_log("browser")
        d.get_log("performance")
        d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", DESKTOP)
        d.get(f"{self.origin}/{page}")
        self.stage = "waiting for MathJax"
        d.execute_script(WAIT_MATHJAX_JS)
        self.stage = "inspecting the page"
        info = d.execute_script(INSPECT_JS, {
            "minImageScale": MIN_IMAGE_SCALE, "minScaledWidth": MIN_SCALED_WIDTH,
            "tolerance": OVERFLOW_TOLERANCE_PX, "wideCandidates": WIDE_CANDIDATES, "exempt": OVERFLOW_EXEMPT,
            "hiddenText": HIDDEN_TEXT, "codeText": CODE_TEXT})
        findings = inspection_findings(info, self.site, self.origin)
        self.stage = "taking the screenshots"
        desktop, phone = screenshot_paths(self.screenshots, page)
        findings += self.screenshot(desktop, DESKTOP) + self.screenshot(phone, PHONE)
        network = [json.loads(e["message"])["message"] for e in d.get_log("performance")]
        findings += log_findings(d.get_log("browser"), network, self.origin, frozenset(info["badImages"]))
        self.stats = f"{len(info['links'])} links, {info['images']} images, "
        return findings

    def screenshot(self, path: Path, metrics: dict) -> list[str]:
        """Save the whole page at the width of ``metrics``; a finding if that fails.

        The viewport is stretched to the page's height for it: Chromium's captureBeyondViewport shifts the
        theme's layout (its sticky sidebars) sideways.
        """
        d = self.driver
        d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", metrics)
        d.execute_script(NEXT_FRAME_JS)
        height = d.execute_script("return document.documentElement.scrollHeight")
        d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {**metrics, "height": min(height, MAX_SHOT_HEIGHT)})
        d.execute_script(NEXT_FRAME_JS)
        try:
            shot = d.execute_cdp_cmd("Page.captureScreenshot", {"format": "png"})
        except WebDriverException as err:
            return [f"screenshot {path.name} not taken: {_first_line(err)}"]
        path.write_bytes(base64.b64decode(shot["data"]))
        return []


def _first_line(err: WebDriverException) -> str:
    return (err.msg or type(err).__name__).splitlines()[0]


def browser_alive(driver: webdriver.Chrome) -> bool:
    try:
        driver.execute_script("return 1")
        return True
    except WebDriverException:
        return False


def run(site: Path, screenshots: Path, chromium: str, chromedriver: str) -> int:
    """Check every page; prints one line per page and per finding, returns the number of findings."""
    pages = list_pages(site)
    screenshots.mkdir(parents=True, exist_ok=True)
    for page in pages:  # no stale screenshot from an earlier run may pass for this one's
        for path in screenshot_paths(screenshots, page):
            path.unlink(missing_ok=True)
    total = 0
    driver = start_browser(chromium, chromedriver)
    try:
        with serve(site) as origin:
            checker = Checker(driver, site, origin, screenshots)
            for done, page in enumerate(pages, start=1):
                t0 = time.monotonic()
                gone = False
                try:
                    findings = checker.check_page(page)
                except WebDriverException as err:  # a timeout (PAGE_TIMEOUT_S), or the browser failed
                    findings = [f"browser failed while {checker.stage}: {_first_line(err)}"]
                    gone = not browser_alive(driver)
                total += len(findings)
                status = "ok" if not findings else f"{len(findings)} finding{'s' * (len(findings) != 1)}"
                print(f"{page}: {status} ({checker.stats}{time.monotonic() - t0:.1f} s)", flush=True)
                for finding in findings:
                    print(f"  {page}: {finding}", flush=True)
                if gone:
                    print(f"browser check: the browser is gone, {len(pages) - done} pages not checked")
                    total += len(pages) - done
                    break
    finally:
        driver.quit()
    return total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--site", type=Path, default=Path("_build/html"))
    parser.add_argument("--screenshots", type=Path, default=Path("_build/screenshots"))
    parser.add_argument("--chromium", default=CHROMIUM, help=f"the browser binary (default: {CHROMIUM})")
    parser.add_argument("--chromedriver", default=CHROMEDRIVER, help=f"its driver (default: {CHROMEDRIVER})")
    args = parser.parse_args(argv)

    site = args.site.resolve()
    if not site.is_dir():
        print(f"browser check: no site at {args.site}", file=sys.stderr)
        return 2
    if webdriver is None:
        print("browser check: no selenium (pip install -r requirements.txt)", file=sys.stderr)
        return 2
    for binary in (args.chromium, args.chromedriver):
        if not Path(binary).is_file():
            print(f"browser check: no {binary} (apt-get install chromium chromium-driver)", file=sys.stderr)
            return 2
    start = time.monotonic()
    total = run(site, args.screenshots, args.chromium, args.chromedriver)
    print(f"browser check: {len(list_pages(site))} pages, {total} findings, screenshots in {args.screenshots}"
          f" ({time.monotonic() - start:.1f} s)")
    return 0 if total == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
