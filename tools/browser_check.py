#!/usr/bin/env python3
"""Open every page of the built book in headless Chromium and fail on what a reader would see broken.

    .venv/bin/python tools/browser_check.py --site _build/html --screenshots _build/screenshots

Each HTML page (``_static/``, ``_sources/`` and ``_images/`` left out) is served from a local server and loaded
at 1400 px width, after MathJax has typeset it and every image (lazy ones too) has loaded. It reports:

* math left untypeset in the visible text outside code and MathJax's output: ``\\(``, ``\\[``, ``$$``,
  ``$...$`` or a TeX command such as ``\\frac``; and ASCII TeX in the prose, a letter before ``_{`` or ``^{``
  (``int_{t_0}^{t_N}``, ``x_{k+1}``);
* a Markdown pipe table left as text (a line ``| a | b |`` or ``| --- | ---: |``), outside code;
* results printed as a monospaced text table in a cell output (3 or more lines in a row, each with a gap of two
  or more spaces between words) where an HTML table belongs;
* a figure, equation or section reference printed as its label: ``Eq. (bh_j1)``, ``Eqs. (a_b, c_d)``,
  ``(control_two_node)``, ``fig-beverton-holt``, outside code;
* a missing value shown as ``NaN``, ``nan``, ``<NA>`` or ``NaT`` in the prose, a table or a cell output (not
  in code: the input cells, inline code, the API's signatures);
* a record key (``kuramoto.energy_ratio``) anywhere outside code, the API's signatures and the general index,
  and a snake_case name (``late_gain``) in a table, heading or figure caption there;
* the word "issue(s)" or an nbval marker ``NBVAL_`` anywhere a reader sees it, code cells included; the book's
  machinery ("the gate", "former default", "prototype", a goal "missed", "work item", "TODO", ...) anywhere but the
  code of input cells and the API's signatures;
* an image that did not load; one whose intended width (its ``width`` attribute; else half its natural width
  for a 2x image, one shown at half its natural width or less; else its natural width) is over 600 px, shown at
  under 60 % of it (too small to read); a raster image (not SVG) shown 150 px wide or more with fewer than 1.9
  natural pixels per CSS pixel (blurred on a high-density screen);
* at 1400 px and at 390 px: the page wider than the viewport; a table wider than the box that holds it
  (clipped, or scrolled sideways), and at 1400 px also a display equation, a code block or a cell output (the
  book's code is wrapped at 88 characters; on a phone these scroll in their own box), ``OVERFLOW_EXEMPT`` can
  spare some; an article's cell, figure, image, paragraph or code block
  beyond the viewport or its clipping box (a table by its column's header); a word broken mid-token across two
  lines in a table, heading, paragraph, list item or caption (the first ``MAX_BROKEN_WORDS``, then a count);
* printed (print media at ``PRINT["width"]``, an A4 page's printable width): a code block, cell output or table
  wider than its box (cut off on paper), and a figure or output image that may be split across pages;
* the book's own figure and equation numbers (``span.caption-number``, ``span.eqno``) anywhere in the DOM;
* in each citable figure PNG a page links to, its ``Axes`` text (JSON, one ``{"title", "xlabel", "ylabel"}``
  per panel; PNGs without it are skipped): two panels with one title, a code name or record key in a text;
* the paper's figures not findable: a "Paper Fig. N" caption that ``PAPER_FIGURES_PAGE`` does not link to, or
  a figure of the paper (1 to ``PAPER_FIGURES``) with no row there (reported after every page, under its name);
* a broken internal link or anchor (target file missing, or no element with that id/name);
* a console error (uncaught exception, ``console.error``, a resource that failed to load);
* any request to a host other than the local server: the book must need no network.

A redirect page (the book's ``index.html``) is not loaded; its target is checked as a link. Every other page
gets two full-page screenshots under ``--screenshots``: ``book_kuramoto.png`` at 1400 px and
``book_kuramoto.phone.png`` at 390 px. Selenium drives Debian's chromium through its chromedriver (both given
by path, so nothing is downloaded); network requests come from Chrome's performance log. Exit status 0 only
with no findings; each finding is one line naming its page and, where it has one, the nearest element id.
"""

from __future__ import annotations

import argparse
import base64
import bisect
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
# An A4 page (210 mm = 794 px at 96 dpi) less Chrome's default print margins (1 cm = 38 px each side): 718 px.
PRINT = {"width": 720, "height": 1000, "deviceScaleFactor": 1, "mobile": False}
MAX_SHOT_HEIGHT = 60_000  # px: a taller page's screenshot stops there (the API page is 56 000 px at phone width)

MIN_IMAGE_SCALE = 0.6  # shown width / intended width below which a large image's text is too small to read
MIN_SCALED_WIDTH = 600  # px of intended width: smaller images are icons or already at their size
MIN_SHARP_WIDTH = 150  # px shown: a raster image at least this wide must have ...
MIN_SHARP_SCALE = 1.9  # ... this many natural pixels per CSS pixel, or a 2x screen shows it blurred
OVERFLOW_TOLERANCE_PX = 3
LINE_TOLERANCE_PX = 3  # rects of one word whose tops differ by more lie on different lines
MAX_BROKEN_WORDS = 5  # words broken mid-token reported per page and width; the rest are counted
WIDE_CANDIDATES = 'mjx-container[display="true"], table, pre, div.cell_output'
# At a phone's width a code block or a display equation scrolls sideways in its own box, as on any documentation
# site (the book's code is wrapped for the desktop column, 88 characters); a table must fit, and the page itself.
PHONE_WIDE_CANDIDATES = "table"
PRINT_CANDIDATES = "table, pre, div.cell_output"
# Wide content inside these is not reported. Nothing is exempt: the book's code is wrapped at the column's width
# (88 characters) and its cells print lines that fit, so a scrolling code block or output is a defect.
OVERFLOW_EXEMPT = ""
# What must stay on screen (right edge within the viewport and any box that clips it), and where a line may
# only break between words.
OFFSCREEN_CANDIDATES = "td, th, figure, img, p, pre"
BREAKABLE_TEXT = "td, th, h1, h2, h3, h4, h5, h6, p, li, figcaption, caption"
# What may not be split across printed pages: figures, and images that a cell prints outside a figure.
UNBREAKABLE = "figure, div.cell_output img"

# Text a reader never sees as such, and code (where TeX, tables and labels may be meant literally).
HIDDEN_TEXT = "script, style, noscript, template, mjx-container"
CODE_TEXT = "pre, code, kbd, samp"
INPUT_CELLS = "div.cell_input"  # a notebook cell's code: math.nan or a TODO there is the code's business
# The API page's autodoc signatures and the general index of its names (genindex.html): code names belong there.
SIGNATURES = "dt.sig, .sig, table.indextable"
LABEL_TEXT = "th, td, h1, h2, h3, h4, h5, h6, figcaption, caption"  # where a snake_case name is a defect
TEXT_OUTPUTS = "div.cell_output pre"  # myst-nb's text outputs (streams and text/plain results)

PAPER_FIGURES = 14  # the paper has 14 figures
PAPER_FIGURES_PAGE = "book/paper_figures.html"  # maps each of the paper's figures to its place in the book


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
# A sub- or superscript in braces after a letter (or a closing brace: the ^{t_N} of int_{t_0}^{t_N}).
ASCII_TEX = re.compile(r"(?<=[A-Za-z}])[_^]\{[^{}\n]{0,40}\}?")
PIPE_TABLE = re.compile(
    r"^[ \t]*\|(?:[^|\n]*\|){2,}[ \t]*$"  # a row: | a | b |
    r"|^[ \t]*\|?[ \t]*:?-{3,}:?[ \t]*(?:\|[ \t]*:?-{3,}:?[ \t]*)+\|?[ \t]*$",  # a separator: | --- | ---: |
    re.M,
)
TEXT_TABLE_ROW = re.compile(r"\S(?: {2,}|\t)\S")  # two columns of a monospaced table, a gap between them
MIN_TEXT_TABLE_ROWS = 3
_SNAKE = r"[a-z][a-z0-9]*(?:_[a-z0-9]+)+"
LABEL_REFERENCE = re.compile(
    # Eq. (bh_j1), Eq. bh_j1, Eqs. (a_b, c_d): a name (or names) where the number should be
    r"\bEqs?\.\s*(?:\((?=[\w\s,-]*[a-z_])[A-Za-z][\w-]*(?:,\s*[A-Za-z][\w-]*)*\)|[a-z][a-z0-9]*(?:[_-][a-z0-9]+)+\b)"
    rf"|(?<![\w)])\({_SNAKE}(?:,\s*{_SNAKE})*\)"  # (control_two_node), (a_b, c_d): snake_case labels alone
    r"|(?<![\w/#.-])(?:fig|sec|eq|tbl|result)-[a-z0-9]+(?:-[a-z0-9]+)*(?![\w-])"  # the book's target names
)
MISSING_VALUE = re.compile(r"(?<![\w<])(?:NaN|nan|NaT)(?!\w)|<NA>")  # pandas' and numpy's, case as written
# kuramoto.energy_ratio, beverton_holt.J1_oc: a record's key (its last part may hold a symbol's capitals)
RECORD_KEY = re.compile(r"(?<![\w.])[a-z][a-z0-9_]*(?:\.[a-z][a-z0-9_]*)*\.[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)+"
                        r"(?!\w)")
# late_gain, test_predators_ratio (not the first part of a record key, reported as one)
CODE_NAME = re.compile(rf"(?<![\w.-]){_SNAKE}(?![\w-])(?!\.[A-Za-z][A-Za-z0-9]*_)")
READER_WORDS = (
    ("the word issue", re.compile(r"\bissues?\b", re.I)),
    ("an nbval marker", re.compile(r"NBVAL_\w*")),
)
# The book's own making, which a reader has no use for (the test gate, earlier defaults, performance goals).
MACHINERY_WORDS = (
    ("the gate", re.compile(r"\bthe gate\b", re.I)),
    ("former default", re.compile(r"\bformer defaults?\b", re.I)),
    ("a first run of this book", re.compile(r"\ba first run of this book\b", re.I)),
    ("prototype", re.compile(r"\bprototypes?\b", re.I)),
    # a goal "missed" (not a target missed by a trajectory, which is plain English)
    ("missed", re.compile(r"\bgoals?\b[^.\n]{0,60}\bmissed\b|\bmissed\s*[:;]", re.I)),
    ("work item", re.compile(r"\bwork items?\b", re.I)),
    ("TODO", re.compile(r"\bTODO\b", re.I)),
)
MATHTEXT = re.compile(r"(?<!\\)\$[^$]*(?<!\\)\$")  # matplotlib's $...$ in a figure's text: TeX, not code
PAPER_CAPTION = re.compile(r"^\s*Paper\s+Figs?\.\s*(\d+(?:\s*(?:,|and|&)\s*\d+)*)")
MAP_ROW = re.compile(r"\bFigs?\.\s*(\d+(?:\s*(?:,|and|&|[-–])\s*\d+)*)|^\s*(\d+)\s*$")


def _at(element_id: str) -> str:
    return f" at #{element_id}" if element_id else ""


def _id_at(marks, pos: int) -> str:
    """The id in force at ``pos`` of a text: ``marks`` are ``(offset, id)`` pairs, by offset."""
    i = bisect.bisect_right([m[0] for m in marks], pos) - 1
    return marks[i][1] if i >= 0 else ""


def _report(what: str, text: str, matches: list[re.Match], context: int = 30, marks=()) -> str:
    """One finding for ``matches`` in ``text``: how many, where, the first in context, the other distinct ones."""
    first = matches[0]
    snippet = " ".join(text[max(0, first.start() - context) : first.end() + context].split())
    times = f" ({len(matches)}×)" if len(matches) > 1 else ""
    shown = dict.fromkeys(" ".join(m.group().split()) for m in matches)
    others = list(shown)[1:]
    also = f" (also: {', '.join(others[:5])}{', …' if len(others) > 5 else ''})" if others else ""
    return f"{what}{times}{_at(_id_at(marks, first.start()))}: …{snippet}…{also}"


def _report_each(what: str, text: str, matches: list[re.Match], marks=()) -> list[str]:
    """One finding per distinct match (``what`` formatted with it): a to-do list, not a sample."""
    groups: dict[str, list[re.Match]] = {}
    for m in matches:
        groups.setdefault(m.group(), []).append(m)
    return [_report(what.format(repr(name)), text, group, marks=marks) for name, group in groups.items()]


def _find_each(text: str, patterns, what: str, marks=()) -> list[str]:
    """One finding per ``(name, pattern)`` that matches ``text``, described as ``what`` with the name filled in."""
    found = ((name, list(pattern.finditer(text))) for name, pattern in patterns)
    return [_report(what.format(name), text, matches, marks=marks) for name, matches in found if matches]


def find_raw_tex(text: str, marks=()) -> list[str]:
    """One finding per kind of untypeset TeX (``\\(``, ``\\[``, ``$$``, ``$…$``, ``\\command``) in ``text``."""
    return _find_each(text, RAW_TEX, "raw TeX {} in the rendered text", marks)


def find_ascii_tex(text: str, marks=()) -> list[str]:
    """A finding when ``text`` writes mathematics as ASCII TeX (``x_{k+1}``, ``int_{t_0}^{t_N}``)."""
    matches = list(ASCII_TEX.finditer(text))
    return [_report("ASCII TeX in the prose", text, matches, marks=marks)] if matches else []


def find_pipe_tables(text: str, marks=()) -> list[str]:
    """A finding when lines of ``text`` look like a Markdown pipe table that was not rendered."""
    matches = list(PIPE_TABLE.finditer(text))
    return [_report("Markdown pipe table left as text", text, matches, context=0, marks=marks)] if matches else []


def find_text_table(text: str, element_id: str = "") -> list[str]:
    """A finding when a cell's text output prints a table: ``MIN_TEXT_TABLE_ROWS`` lines in a row with gaps."""
    rows: list[str] = []
    for line in text.splitlines() + [""]:
        if TEXT_TABLE_ROW.search(line):
            rows.append(line)
        elif len(rows) >= MIN_TEXT_TABLE_ROWS:
            break
        else:
            rows = []
    if len(rows) < MIN_TEXT_TABLE_ROWS:
        return []
    return [f"monospaced text table in a cell output ({len(rows)} lines){_at(element_id)}: {rows[0].strip()}"]


def find_label_references(text: str, marks=()) -> list[str]:
    """A finding when ``text`` shows a reference's label (``Eq. (bh_j1)``, ``fig-foo``) instead of its number."""
    matches = list(LABEL_REFERENCE.finditer(text))
    return [_report("reference printed as its label", text, matches, marks=marks)] if matches else []


def find_missing_values(text: str, marks=()) -> list[str]:
    """A finding when ``text`` shows a missing value as ``NaN``, ``nan``, ``<NA>`` or ``NaT``."""
    matches = list(MISSING_VALUE.finditer(text))
    return [_report("missing value shown as NaN", text, matches, marks=marks)] if matches else []


def find_record_keys(text: str, marks=()) -> list[str]:
    """A finding per record key (``kuramoto.energy_ratio``) in ``text``, which a reader should see in words."""
    return _report_each("record key {} shown to the reader", text, list(RECORD_KEY.finditer(text)), marks)


def find_code_names(text: str, marks=()) -> list[str]:
    """A finding per snake_case name (``late_gain``) in ``text``, the text of tables, headings and captions."""
    return _report_each("code name {} in a table, heading or caption", text, list(CODE_NAME.finditer(text)), marks)


def find_reader_words(text: str, marks=()) -> list[str]:
    """A finding per word a reader must not see (``issue``, ``NBVAL_``) in ``text``."""
    return _find_each(text, READER_WORDS, "{} in the page", marks)


def find_machinery_words(text: str, marks=()) -> list[str]:
    """A finding per word of the book's machinery (``the gate``, ``prototype``, ``TODO``, ...) in ``text``."""
    return _find_each(text, MACHINERY_WORDS, "the book's machinery word '{}' in the page", marks)


def find_own_numbers(numbers: list[dict], what: str) -> list[str]:
    """One finding for the book's own running numbers (``{"text", "id"}`` each) left in the page's DOM."""
    if not numbers:
        return []
    texts = list(dict.fromkeys(n["text"] for n in numbers))
    times = f" ({len(numbers)}×)" if len(numbers) > 1 else ""
    others = ", ".join(repr(t) for t in texts[1:6]) + (", …" if len(texts) > 6 else "")
    also = f" (also: {others})" if others else ""
    return [f"the book's own {what} {texts[0]!r} in the page{times}{_at(numbers[0]['id'])}{also}"]


def find_figure_texts(axes_json: str, name: str) -> list[str]:
    """The findings for a figure PNG's ``Axes`` text (JSON: one ``{"title", "xlabel", "ylabel"}`` per panel).

    Two panels with the same non-empty title, and a record key or snake_case name in a title or label (its
    mathtext ``$...$`` left out); ``name`` says which figure.
    """
    try:
        axes = json.loads(axes_json)
    except ValueError:
        axes = None
    if not isinstance(axes, list) or not all(isinstance(a, dict) for a in axes):
        return [f"figure {name}: its Axes text is not a JSON list of panels"]
    findings: list[str] = []
    titles: dict[str, int] = {}
    for panel in axes:
        title = str(panel.get("title") or "").strip()
        if title:
            titles[title] = titles.get(title, 0) + 1
    for title, n in titles.items():
        if n > 1:
            findings.append(f"figure {name}: {'two' if n == 2 else n} panels titled {title!r}")
    for i, panel in enumerate(axes, start=1):
        for key in ("title", "xlabel", "ylabel"):
            words = MATHTEXT.sub(" ", str(panel.get(key) or ""))
            keys = list(RECORD_KEY.finditer(words))
            names = [m.group() for m in keys] + [m.group() for m in CODE_NAME.finditer(words)
                                                 if not any(k.start() <= m.start() < k.end() for k in keys)]
            for code in dict.fromkeys(names):
                findings.append(f"figure {name}: panel {i}'s {key} shows the code name {code!r}: {panel[key]!r}")
    return findings


def read_axes_text(path: Path) -> str | None:
    """The ``Axes`` text chunk of a PNG file, or None (no such chunk, not a PNG, no Pillow)."""
    try:
        from PIL import Image
    except ImportError:
        return None
    try:
        with Image.open(path) as image:
            chunks = getattr(image, "text", None) or image.info  # .text reads the chunks after the pixels too
            value = chunks.get("Axes")
    except (OSError, ValueError, SyntaxError):
        return None
    return value if isinstance(value, str) else None


def figure_text_findings(site: Path, origin: str, links: list[str], seen: set[Path] | None = None) -> list[str]:
    """The findings of the ``Axes`` texts of the same-origin PNGs among ``links`` (each file once per ``seen``)."""
    findings: list[str] = []
    seen = set() if seen is None else seen
    for url in links:
        parts = urlsplit(url)
        if f"{parts.scheme}://{parts.netloc}" != origin or not parts.path.lower().endswith(".png"):
            continue
        path = url_to_file(site, parts.path)
        if path in seen or not path.is_file():
            continue
        seen.add(path)
        axes = read_axes_text(path)
        if axes is not None:
            shown = path.relative_to(site).as_posix() if path.is_relative_to(site) else parts.path
            findings += find_figure_texts(axes, shown)
    return findings


class _MapParser(html.parser.HTMLParser):
    """The rows of the paper's figure map: each table row's first cell and each list item, with their links."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.rows: list[tuple[str, list[str]]] = []
        self._open: list[list] = []  # [label text, hrefs, kind, cells seen]

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag in ("tr", "li"):
            self._open.append(["", [], tag, 0])
        elif tag in ("td", "th") and self._open and self._open[-1][2] == "tr":
            self._open[-1][3] += 1
        elif tag == "a" and self._open:
            href = dict(attrs).get("href")
            if href is not None:
                self._open[-1][1].append(href)

    def handle_data(self, data: str) -> None:
        if self._open and (self._open[-1][2] == "li" or self._open[-1][3] == 1):
            self._open[-1][0] += data

    def handle_endtag(self, tag: str) -> None:
        if tag in ("tr", "li") and self._open and self._open[-1][2] == tag:
            label, hrefs, _, _ = self._open.pop()
            self.rows.append((" ".join(label.split()), hrefs))


def _numbers(listed: str) -> list[int]:
    """The figure numbers of ``3``, ``3 and 4``, ``3, 4 and 5`` or ``3–5``."""
    m = re.fullmatch(r"\s*(\d+)\s*[-–]\s*(\d+)\s*", listed)
    if m:
        return list(range(int(m.group(1)), int(m.group(2)) + 1))
    return [int(n) for n in re.findall(r"\d+", listed)]


def paper_caption_numbers(caption: str) -> list[int]:
    """The paper's figure numbers a caption names at its start (``Paper Fig. 9 (a).``, ``Paper Figs. 3 and 4``)."""
    m = PAPER_CAPTION.match(caption)
    return _numbers(m.group(1)) if m else []


def paper_figure_findings(site: Path, captions: list[dict]) -> list[str]:
    """The cross-page findings of the paper's figure map, ``PAPER_FIGURES_PAGE``.

    ``captions`` holds every figure of the book captioned "Paper Fig. N": ``{"page", "id", "numbers"}``. Each
    must be linked from the map (an href to its page and id), and each of the paper's figures 1 to
    ``PAPER_FIGURES`` must have a row there (a table row whose first cell, or a list item that, names Fig. N,
    holding a link).
    """
    named = sorted({n for c in captions for n in c["numbers"]})
    findings = [f"the caption of a figure names the paper's Fig. {n}, which does not exist (the paper has"
                f" {PAPER_FIGURES}): {c['page']}{'#' + c['id'] if c['id'] else ''}"
                for c in captions for n in c["numbers"] if not 1 <= n <= PAPER_FIGURES]
    findings += [f"the paper's Fig. {', '.join(map(str, c['numbers']))} on {c['page']} is in a figure without an id"
                 " (the map cannot link to it)" for c in captions if not c["id"]]
    path = site / PAPER_FIGURES_PAGE
    if not path.is_file():
        return findings + [f"no page {PAPER_FIGURES_PAGE} maps the paper's figures to the book ({len(named)} of its"
                           f" {PAPER_FIGURES} figures are captioned \"Paper Fig. N\" in the book)"]
    parser = _MapParser()
    parser.feed(path.read_text(encoding="utf-8", errors="replace"))
    parser.close()
    base = f"http://site/{PAPER_FIGURES_PAGE}"

    def target(href: str) -> str:
        parts = urlsplit(urljoin(base, href.strip()))
        return f"{unquote(parts.path).lstrip('/')}#{unquote(parts.fragment)}"

    rows: dict[int, set[str]] = {}
    every: set[str] = {target(h) for h in parse_html(path).hrefs}
    for label, hrefs in parser.rows:
        m = MAP_ROW.search(label)
        if m and hrefs:
            for n in _numbers(m.group(1) or m.group(2)):
                rows.setdefault(n, set()).update(target(h) for h in hrefs)
    findings += [f"the paper's Fig. {n} has no row with a link in the map" for n in range(1, PAPER_FIGURES + 1)
                 if n not in rows]
    for c in captions:
        if not c["id"]:
            continue
        place = f"{c['page']}#{c['id']}"
        for n in c["numbers"]:
            if n not in rows:
                continue  # reported above
            if place not in every:
                findings.append(f"the paper's Fig. {n} at {place} is not linked from the map")
            elif place not in rows[n]:
                findings.append(f"the paper's Fig. {n} at {place} is linked from the map, but not from its row")
    return findings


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
  const idOf = (el) => { const near = el && el.closest('[id]'); return near ? near.id : ''; };

  const badImages = [], smallImages = [], blurredImages = [];
  for (const img of imgs) {
    const src = img.currentSrc || img.src || img.getAttribute('src') || '';
    const svg = /\.svg(\?|#|$)/i.test(src) || src.startsWith('data:image/svg');
    if (!img.complete || !decoded.get(img) || (img.naturalWidth === 0 && !svg)) {
      badImages.push(src ? src : '<img> without src: ' + img.outerHTML.slice(0, 120));
      continue;
    }
    // A 2x image is meant to be shown at half its natural width: IPython's retina format gives it a width
    // attribute (<img width="W/2">); one without is taken for 2x where it is shown at no more than that.
    const attr = parseInt(img.getAttribute('width'), 10), shown = img.clientWidth, natural = img.naturalWidth;
    const intended = attr > 0 ? attr : natural >= o.sharpScale * shown ? natural / 2 : natural;
    const item = {src, id: idOf(img), shown, natural, intended: Math.round(intended)};
    if (intended > o.minScaledWidth && shown > 0 && shown < o.minImageScale * intended) smallImages.push(item);
    const raster = !svg && /(\.(png|jpe?g|webp|gif)(\?|#|$))|^data:image\/(png|jpe?g|webp|gif)/i.test(src);
    if (raster && shown >= o.minSharpWidth && natural < o.sharpScale * shown) blurredImages.push(item);
  }

  // The visible text, a line break between blocks, in streams that each leave some of it out; each stream's
  // marks say which element id holds the text from an offset on.
  const visible = new Map(), blocks = new Map(), flags = new Map();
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
  const flagsOf = (el) => {
    if (!flags.has(el)) flags.set(el, {code: !!el.closest(o.codeText), input: !!el.closest(o.inputCells),
                                       sig: !!el.closest(o.signatures), label: !!el.closest(o.labelText),
                                       output: !!el.closest(o.textOutputs),
                                       id: idOf(el)});
    return flags.get(el);
  };
  const keep = {
    text: () => true,  // everything
    prose: (f) => !f.code,
    reader: (f) => !f.input && !f.sig,  // all but the code of input cells and signatures (math.nan, x=nan)
    values: (f) => !f.input && !f.sig && (!f.code || f.output),  // prose, tables, outputs: not ``nan`` in code
    names: (f) => !f.code && !f.sig,
    labels: (f) => !f.code && !f.sig && f.label,  // tables, headings, captions
  };
  const streams = {};
  for (const name in keep) streams[name] = {parts: [], length: 0, block: null, id: null, marks: []};
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const parent = node.parentElement;
    if (!parent || parent.closest(o.hiddenText) || !isVisible(parent)) continue;
    const block = blockOf(parent), f = flagsOf(parent);
    for (const name in keep) {
      if (!keep[name](f)) continue;
      const st = streams[name];
      if (block !== st.block) { st.parts.push('\n'); st.length += 1; st.block = block; }
      if (f.id !== st.id) { st.marks.push([st.length, f.id]); st.id = f.id; }
      st.parts.push(node.nodeValue);
      st.length += node.nodeValue.length;
    }
  }
  const texts = {};
  for (const name in streams) texts[name] = {text: streams[name].parts.join(''), marks: streams[name].marks};

  const outputs = [];
  for (const pre of document.querySelectorAll(o.textOutputs)) {
    if (isVisible(pre)) outputs.push({text: pre.textContent, id: idOf(pre)});
  }
  // The book's own running numbers, visible or not: only the paper's numbers may be found in the page.
  const numberText = (el) => {
    const copy = el.cloneNode(true);
    for (const link of copy.querySelectorAll('.headerlink')) link.remove();
    return copy.textContent.replace(/\s+/g, ' ').trim();
  };
  const figureNumbers = Array.from(document.querySelectorAll('figcaption span.caption-number'),
                                   (el) => ({text: numberText(el), id: idOf(el)}));
  const equationNumbers = Array.from(document.querySelectorAll('span.eqno'),
                                     (el) => ({text: numberText(el), id: idOf(el)}));
  const captions = [];
  for (const cap of document.querySelectorAll('figure figcaption')) {
    const copy = cap.cloneNode(true);
    for (const n of copy.querySelectorAll('.caption-number')) n.remove();
    captions.push({id: idOf(cap.closest('figure')), text: copy.textContent.replace(/\s+/g, ' ').trim()});
  }

  const links = Array.from(document.querySelectorAll('a[href]'), (a) => a.href);
  return {badImages, smallImages, blurredImages, links, images: imgs.length, texts, outputs,
          figureNumbers, equationNumbers, captions};
})();
"""

# Run at each width (the viewport at its normal height): what is too wide, off-screen or broken mid-word.
LAYOUT_JS = r"""
const o = arguments[0];
const idOf = (el) => { const near = el && el.closest('[id]'); return near ? near.id : ''; };
const styles = new Map();
const style = (el) => { if (!styles.has(el)) styles.set(el, getComputedStyle(el)); return styles.get(el); };
const clips = (e) => style(e).overflowX !== 'visible';
const short = (s, n) => s.replace(/\s+/g, ' ').trim().slice(0, n);
const html = document.documentElement, viewport = html.clientWidth;

// The page wider than the viewport, and what makes it so: an element past the edge whose parent is not, and
// that no box clips (a fixed element only follows the page's width).
const page = {width: html.scrollWidth, viewport, culprit: ''};
const unclipped = (el) => {
  for (let p = el.parentElement; p; p = p.parentElement) if (clips(p)) return false;
  return true;
};
if (page.width > viewport + o.tolerance) {
  let farthest = viewport + o.tolerance;  // the one reaching farthest sets the page's width
  for (const el of document.body.querySelectorAll('*')) {
    const right = el.getBoundingClientRect().right, parent = el.parentElement;
    if (right <= farthest || parent.getBoundingClientRect().right > viewport + o.tolerance) continue;
    if (style(el).position === 'fixed' || !unclipped(el)) continue;
    farthest = right;
    page.culprit = el.localName + (idOf(el) ? ' at #' + idOf(el) : '') + ' reaches ' + Math.round(right) + ' px';
  }
}

// Wide content: wider than the nearest box that clips or scrolls it, or than the article column.
const holder = (el) => {
  const column = el.closest('article') || document.body;
  for (let p = el.parentElement; p && p !== column; p = p.parentElement) if (clips(p)) return p;
  return column;
};
const tex = new Map();
try { for (const item of MathJax.startup.document.math) tex.set(item.typesetRoot, item.math); } catch (e) {}
const describe = (el) => {
  const text = short(tex.get(el) || el.textContent || '', 70);
  const kind = el.matches('mjx-container') ? 'display equation' : el.localName === 'table' ? 'table'
             : 'code or cell output';
  return {kind, id: idOf(el), text};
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

// Off-screen: an article's element whose right edge is past the viewport or a box that clips it (a table's
// cell by its column, once; any other element only when no element around it is reported).
const limits = new Map();
const limitOf = (el) => {  // the right edge of what shows el's parent: the viewport, or a clipping box
  if (!el || el === html || el === document.body) return viewport;
  if (!limits.has(el)) {
    let limit = limitOf(el.parentElement);
    if (clips(el)) limit = Math.min(limit, el.getBoundingClientRect().left + el.clientLeft + el.clientWidth);
    limits.set(el, limit);
  }
  return limits.get(el);
};
const header = (cell) => {  // a column's name: the header cell above it (pandas' headers have index columns too)
  const table = cell.closest('table'), box = cell.getBoundingClientRect(), x = (box.left + box.right) / 2;
  const first = table.rows[0], heads = table.tHead && table.tHead.rows.length ? table.tHead.rows
    : first && Array.from(first.cells).every((c) => c.localName === 'th') ? [first] : [];
  for (const row of Array.from(heads).reverse()) {
    for (const head of row.cells) {
      const r = head.getBoundingClientRect(), text = short(head.textContent, 40);
      if (text && r.left <= x && x <= r.right) return text;
    }
  }
  return '';  // a table without a header: its column by number
};
const kinds = {td: 'table column', th: 'table column', figure: 'figure', img: 'image', p: 'paragraph',
               pre: 'code block'};
const offscreen = [], reported = [], columns = new Map();
for (const article of document.querySelectorAll('article')) {
  for (const el of article.querySelectorAll(o.offscreenCandidates)) {
    const rect = el.getBoundingClientRect();
    if (rect.width === 0) continue;
    const limit = limitOf(el.parentElement);
    if (rect.right <= limit + o.tolerance || !el.checkVisibility()) continue;
    const cell = el.closest('td, th');
    if (cell) {
      const table = cell.closest('table');
      if (!columns.has(table)) columns.set(table, new Set());
      if (columns.get(table).has(cell.cellIndex)) continue;
      columns.get(table).add(cell.cellIndex);
      const name = header(cell);
      offscreen.push({kind: name ? 'table column' : `table column ${cell.cellIndex + 1}`, name, id: idOf(table),
                      right: Math.round(rect.right), limit: Math.round(limit)});
      continue;
    }
    if (reported.some((r) => r.contains(el))) continue;
    reported.push(el);
    const bare = el.localName === 'figure' && !el.textContent.trim();  // a figure without a caption: its image
    const img = el.localName === 'img' ? el : bare && el.querySelector('img');
    const name = img ? (img.getAttribute('src') || '') : short(el.textContent || '', 50);
    offscreen.push({kind: kinds[el.localName] || el.localName, name, id: idOf(el), right: Math.round(rect.right),
                    limit: Math.round(limit)});
  }
}

// Words broken mid-token: tokens end at whitespace and after a hyphen, dash or slash (a legitimate break).
const broken = [], seen = new Set();
let more = 0;
const range = document.createRange();
const rectsOf = (node, start, end) => {
  range.setStart(node, start);
  range.setEnd(node, end);
  return Array.from(range.getClientRects()).filter((r) => r.width > 0 || r.height > 0);
};
const lines = (rects) => {
  const tops = [];
  for (const r of rects) if (!tops.some((t) => Math.abs(t - r.top) <= o.lineTolerance)) tops.push(r.top);
  return tops.length;
};
const token = /[^\s\-\u2010-\u2015\/]+[\-\u2010-\u2015\/]*/g;
const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
for (let node = walker.nextNode(); node; node = walker.nextNode()) {
  const parent = node.parentElement, text = node.nodeValue;
  if (!parent || text.trim().length < 2 || !parent.closest(o.breakableText)) continue;
  if (parent.closest(o.hiddenText) || parent.closest(o.codeText)) continue;
  const whole = rectsOf(node, 0, text.length);
  if (whole.length < 2 || lines(whole) < 2 || !parent.checkVisibility()) continue;  // on one line: no break
  for (const m of text.matchAll(token)) {
    if (m[0].length < 2 || seen.has(m[0])) continue;
    if (lines(rectsOf(node, m.index, m.index + m[0].length)) < 2) continue;
    seen.add(m[0]);
    if (broken.length >= o.maxBroken) { more += 1; continue; }
    let shown = '', top = null;  // the token with a bar where each line ends
    for (let i = 0; i < m[0].length; i++) {
      const r = rectsOf(node, m.index + i, m.index + i + 1)[0];
      if (r && top !== null && Math.abs(r.top - top) > o.lineTolerance) shown += '|';
      if (r) top = r.top;
      shown += m[0][i];
    }
    broken.push({token: shown, id: idOf(parent)});
  }
}
return {page, wide, offscreen, broken, more};
"""

# Run under print media at PRINT's width: what paper cuts off, and what a page break may split.
PRINT_JS = r"""
const o = arguments[0];
const idOf = (el) => { const near = el && el.closest('[id]'); return near ? near.id : ''; };
const clips = (e) => getComputedStyle(e).overflowX !== 'visible';
const holder = (el) => {
  const column = el.closest('article') || document.body;
  for (let p = el.parentElement; p && p !== column; p = p.parentElement) if (clips(p)) return p;
  return column;
};
const range = document.createRange();
const cutAt = (el, limit) => {  // the end of the line that paper cuts: its text up to the right edge ``limit``
  const walker = document.createTreeWalker(el, NodeFilter.SHOW_TEXT);
  let before = '', cell = null;
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const text = node.nodeValue, at = node.parentElement.closest('td, th');
    if (at !== cell) { before = ''; cell = at; }  // a table's cells are lines of their own
    range.selectNodeContents(node);
    if (range.getBoundingClientRect().right > limit) {
      for (let i = 0; i < text.length; i++) {
        range.setStart(node, i);
        range.setEnd(node, i + 1);
        const r = range.getBoundingClientRect();
        if (r.width > 0 && r.right > limit) return (before + text.slice(0, i)).split('\n').pop().trim().slice(-40);
      }
    }
    before += text;
  }
  return '';
};
const kinds = {table: 'table', pre: 'code block'};
const wide = [], elements = [];
for (const el of document.querySelectorAll(o.printCandidates)) {
  if (!el.checkVisibility()) continue;
  const box = holder(el);
  const content = Math.max(el.scrollWidth, Math.round(el.getBoundingClientRect().width));
  const room = clips(el) ? Math.min(el.clientWidth, box.clientWidth) : box.clientWidth;
  if (content <= room + o.tolerance) continue;
  const edge = clips(el) ? el : box;
  const limit = edge.getBoundingClientRect().left + edge.clientLeft + room;
  elements.push(el);
  wide.push({kind: kinds[el.localName] || 'cell output', id: idOf(el), content, room, cut: cutAt(el, limit)});
}
// The innermost of nested wide elements (a cell output's code block) says where the text is cut.
const innermost = wide.filter((w, i) => !elements.some((e, j) => j !== i && elements[i].contains(e)));
const splittable = [];
for (const el of document.querySelectorAll(o.unbreakable)) {
  if (el.localName !== 'figure' && el.closest('figure')) continue;  // its figure is reported (or is fine)
  const value = getComputedStyle(el).breakInside;
  if (value !== 'avoid' && value !== 'avoid-page') {
    splittable.push({kind: el.localName === 'figure' ? 'figure' : 'output image', id: idOf(el), value});
  }
}
return {wide: innermost, splittable};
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


def inspection_findings(info: dict, site: Path, origin: str) -> list[str]:
    """The findings of INSPECT_JS's result for one page (all but the console, network and layout ones)."""
    t = {name: (stream["text"], stream["marks"]) for name, stream in info["texts"].items()}
    findings = find_raw_tex(*t["prose"]) + find_ascii_tex(*t["prose"]) + find_pipe_tables(*t["prose"])
    for output in info["outputs"]:
        findings += find_text_table(output["text"], output["id"])
    findings += find_label_references(*t["prose"]) + find_missing_values(*t["values"])
    findings += find_record_keys(*t["names"]) + find_code_names(*t["labels"])
    findings += find_reader_words(*t["text"]) + find_machinery_words(*t["reader"])
    findings += find_own_numbers(info["figureNumbers"], "figure number")
    findings += find_own_numbers(info["equationNumbers"], "equation number")
    findings += [f"image did not load: {src.removeprefix(origin)}" for src in info["badImages"]]
    findings += [f"image shown at {i['shown'] / i['intended']:.0%} of its width ({i['shown']} of {i['intended']} px),"
                 f" too small to read{_at(i['id'])}: {i['src'].removeprefix(origin)}" for i in info["smallImages"]]
    findings += [f"image blurred on a high-density screen (shown at {i['shown']} px, {i['natural']} px natural,"
                 f" under {MIN_SHARP_SCALE}×){_at(i['id'])}: {i['src'].removeprefix(origin)}"
                 for i in info["blurredImages"]]
    return findings + check_links(site, origin, info["links"])


def layout_findings(info: dict, width: int) -> list[str]:
    """The findings of LAYOUT_JS's result for one page at ``width`` px."""
    at = f"at {width} px"
    page = info["page"]
    findings = [f"page wider than the viewport {at} ({page['width']} px in {page['viewport']} px)"
                f"{': ' + page['culprit'] if page['culprit'] else ''}"
                ] if page["width"] > page["viewport"] + OVERFLOW_TOLERANCE_PX else []
    findings += [f"{w['kind']} wider than its box {at} ({w['content']} px in {w['room']} px){_at(w['id'])}:"
                 f" {w['text']}" for w in info["wide"]]
    findings += [f"{e['kind']}{' ' + repr(e['name']) if e['name'] else ''} off-screen {at}{_at(e['id'])} (its right"
                 f" edge at {e['right']} px, the box's at {e['limit']} px)" for e in info["offscreen"]]
    findings += [f"{b['token']!r} broken mid-word {at}{_at(b['id'])}" for b in info["broken"]]
    if info["more"]:
        findings.append(f"{info['more']} more word{'s' * (info['more'] != 1)} broken mid-word {at}")
    return findings


def print_findings(info: dict) -> list[str]:
    """The findings of PRINT_JS's result for one page."""
    at = f"in print at {PRINT['width']} px"
    findings = [f"{w['kind']} wider than its box {at} ({w['content']} px in {w['room']} px), cut off on paper"
                f"{_at(w['id'])}{': …' + w['cut'] if w['cut'] else ''}" for w in info["wide"]]
    by_kind: dict[str, list[dict]] = {}
    for item in info["splittable"]:
        by_kind.setdefault(item["kind"], []).append(item)
    for kind, items in by_kind.items():
        ids = list(dict.fromkeys(f"#{i['id']}" for i in items if i["id"]))
        times = f" ({len(items)}×)" if len(items) > 1 else ""
        also = f" (also: {', '.join(ids[1:6])}{', …' if len(ids) > 6 else ''})" if len(ids) > 1 else ""
        findings.append(f"{kind} may be split across printed pages (break-inside: {items[0]['value']}){times}"
                        f"{_at(items[0]['id'])}{also}")
    return findings


class Checker:
    """Checks pages one after the other in one browser tab."""

    def __init__(self, driver: webdriver.Chrome, site: Path, origin: str, screenshots: Path) -> None:
        self.driver, self.site, self.origin, self.screenshots = driver, site, origin, screenshots
        self.stats = ""
        self.stage = ""  # what check_page was doing, for the finding when the browser fails
        self.captions: list[dict] = []  # every "Paper Fig. N" figure seen, for paper_figure_findings
        self.figure_files: set[Path] = set()  # the PNGs whose Axes text is checked (each once)

    def options(self) -> dict:
        return {
            "minImageScale": MIN_IMAGE_SCALE, "minScaledWidth": MIN_SCALED_WIDTH, "minSharpWidth": MIN_SHARP_WIDTH,
            "sharpScale": MIN_SHARP_SCALE, "tolerance": OVERFLOW_TOLERANCE_PX, "lineTolerance": LINE_TOLERANCE_PX,
            "maxBroken": MAX_BROKEN_WORDS, "wideCandidates": WIDE_CANDIDATES, "exempt": OVERFLOW_EXEMPT,
            "offscreenCandidates": OFFSCREEN_CANDIDATES, "breakableText": BREAKABLE_TEXT,
            "printCandidates": PRINT_CANDIDATES, "unbreakable": UNBREAKABLE, "hiddenText": HIDDEN_TEXT,
            "codeText": CODE_TEXT, "inputCells": INPUT_CELLS, "signatures": SIGNATURES, "labelText": LABEL_TEXT,
            "textOutputs": TEXT_OUTPUTS}

    def check_page(self, page: str) -> list[str]:
        """The findings of one page; raises WebDriverException when the browser fails on it."""
        self.stats = ""
        refresh = parse_html(self.site / page).refresh
        if refresh:  # a redirect page (the book's index.html): check its target, do not load it
            finding = check_link(self.site, self.origin, urljoin(f"{self.origin}/{page}", refresh))
            self.stats = f"redirect to {refresh}, "
            return [f"redirect: {finding}"] if finding else []
        d, options = self.driver, self.options()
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
        info = d.execute_script(INSPECT_JS, options)
        findings = inspection_findings(info, self.site, self.origin)
        findings += figure_text_findings(self.site, self.origin, info["links"], self.figure_files)
        for caption in info["captions"]:
            numbers = paper_caption_numbers(caption["text"])
            if numbers:
                self.captions.append({"page": page, "id": caption["id"], "numbers": numbers})
        desktop, phone = screenshot_paths(self.screenshots, page)
        for metrics, shot in ((DESKTOP, desktop), (PHONE, phone)):
            self.stage = f"measuring the layout at {metrics['width']} px"
            d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", metrics)
            d.execute_script(NEXT_FRAME_JS)
            wide = PHONE_WIDE_CANDIDATES if metrics is PHONE else WIDE_CANDIDATES
            findings += layout_findings(d.execute_script(LAYOUT_JS, {**options, "wideCandidates": wide}),
                                        metrics["width"])
            self.stage = f"taking the screenshot at {metrics['width']} px"
            findings += self.screenshot(shot, metrics)
        self.stage = "measuring the print view"
        d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", PRINT)
        d.execute_cdp_cmd("Emulation.setEmulatedMedia", {"media": "print"})
        try:
            d.execute_script(NEXT_FRAME_JS)
            findings += print_findings(d.execute_script(PRINT_JS, options))
        finally:
            d.execute_cdp_cmd("Emulation.setEmulatedMedia", {"media": ""})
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
            else:  # every page seen: the findings across pages, under the map's name
                findings = paper_figure_findings(site, checker.captions)
                total += len(findings)
                status = "ok" if not findings else f"{len(findings)} finding{'s' * (len(findings) != 1)}"
                print(f"{PAPER_FIGURES_PAGE} (the paper's figures, across pages): {status}", flush=True)
                for finding in findings:
                    print(f"  {PAPER_FIGURES_PAGE}: {finding}", flush=True)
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
