#!/usr/bin/env python3
"""Open every page of the built book in headless Chromium and fail on what a reader would see broken.

    .venv/bin/python tools/browser_check.py --site _build/html --screenshots _build/screenshots

For each HTML page (``_static/`` and ``_sources/`` left out) it reports:

* raw TeX left in the rendered text (``\\(``, ``\\[`` or ``$$`` outside ``pre``/``code``): math
  that MathJax did not typeset;
* an image that did not load;
* a broken internal link or anchor (target file missing, or no element with that id/name);
* a console error (uncaught exception, ``console.error``, an error log entry such as a failed
  resource load, a failed same-origin request);
* any request to a host other than the local server: the book must need no network.

Chromium is driven over the DevTools protocol on ``--remote-debugging-pipe`` (NUL-terminated JSON
on fds 3 and 4 of the child), with the standard library only. Exit status 0 only with no findings.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import fcntl
import functools
import html.parser
import http.server
import json
import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit

PAGE_TIMEOUT_S = 30.0
MATHJAX_TIMEOUT_S = 20.0
SKIP_DIRS = {"_static", "_sources", "_images"}
RAW_TEX = ("\\(", "\\[", "$$")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--remote-debugging-pipe",
]


# --------------------------------------------------------------------------------------------
# Pure-Python parts (unit-tested without a browser)
# --------------------------------------------------------------------------------------------


def find_raw_tex(text: str, context: int = 30) -> list[str]:
    """One finding per kind of raw-TeX delimiter (``\\(``, ``\\[``, ``$$``) found in ``text``.

    Each names how often the delimiter occurs and shows the first occurrence in context.
    """
    findings = []
    for marker in RAW_TEX:
        count = text.count(marker)
        if not count:
            continue
        start = text.index(marker)
        snippet = " ".join(text[max(0, start - context) : start + len(marker) + context].split())
        times = f" ({count}×)" if count > 1 else ""
        findings.append(f"raw TeX {marker}{times} in the rendered text: …{snippet}…")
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


# --------------------------------------------------------------------------------------------
# The local server
# --------------------------------------------------------------------------------------------


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args) -> None:  # noqa: A002 - the base class's name
        pass


@contextlib.contextmanager
def serve(site: Path):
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
# Chromium over the DevTools pipe
# --------------------------------------------------------------------------------------------


class CDPError(RuntimeError):
    pass


class Browser:
    """A headless Chromium child and a minimal DevTools-protocol client on its pipe."""

    def __init__(self, binary: str) -> None:
        self.profile = tempfile.mkdtemp(prefix="browser-check-")
        self.stderr = tempfile.TemporaryFile()
        # Our ends: we write commands to cmd_w and read responses from resp_r.
        cmd_r, cmd_w = os.pipe()
        resp_r, resp_w = os.pipe()

        def child_fds() -> None:
            # Move both ends well above 4 first so that dup2 cannot clobber one with the other.
            high_in = fcntl.fcntl(cmd_r, fcntl.F_DUPFD, 100)
            high_out = fcntl.fcntl(resp_w, fcntl.F_DUPFD, 100)
            os.dup2(high_in, 3)
            os.dup2(high_out, 4)
            for fd in {high_in, high_out, cmd_r, resp_w} - {3, 4}:
                os.close(fd)

        try:
            self.proc = subprocess.Popen(
                [binary, *CHROMIUM_FLAGS, f"--user-data-dir={self.profile}", "about:blank"],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=self.stderr,
                pass_fds=(3, 4),  # after child_fds, close_fds closes every other fd
                preexec_fn=child_fds,
                start_new_session=True,
            )
        finally:
            os.close(cmd_r)
            os.close(resp_w)
        self._out = cmd_w
        self._in = resp_r
        self._next_id = 0
        self._lock = threading.Lock()
        self._responses: dict[int, dict] = {}
        self._waiting: dict[int, threading.Event] = {}
        self.events: queue.Queue[dict] = queue.Queue()
        self.closed = threading.Event()
        self._reader = threading.Thread(target=self._read, name="cdp-reader", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        buffer = b""
        try:
            while True:
                chunk = os.read(self._in, 1 << 20)
                if not chunk:
                    break
                buffer += chunk
                *messages, buffer = buffer.split(b"\0")
                for raw in messages:
                    message = json.loads(raw)
                    if "id" in message:
                        with self._lock:
                            self._responses[message["id"]] = message
                            waiter = self._waiting.pop(message["id"], None)
                        if waiter:
                            waiter.set()
                    else:
                        self.events.put(message)
        except OSError:
            pass
        finally:
            self.closed.set()
            with self._lock:
                for waiter in self._waiting.values():
                    waiter.set()

    def send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = PAGE_TIMEOUT_S) -> dict:
        """Send a command and wait for its result (CDPError on a protocol error or a timeout)."""
        with self._lock:
            self._next_id += 1
            ident = self._next_id
            waiter = self._waiting[ident] = threading.Event()
        message = {"id": ident, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        if self.closed.is_set():
            raise CDPError(f"{method}: chromium has exited")
        data = json.dumps(message).encode() + b"\0"
        while data:
            data = data[os.write(self._out, data):]
        if not waiter.wait(timeout):
            with self._lock:
                self._waiting.pop(ident, None)
            raise CDPError(f"{method}: no answer within {timeout:.0f} s")
        with self._lock:
            response = self._responses.pop(ident, None)
        if response is None:
            raise CDPError(f"{method}: chromium has exited")
        if "error" in response:
            raise CDPError(f"{method}: {response['error'].get('message')}")
        return response.get("result", {})

    def drain(self) -> list[dict]:
        out = []
        while True:
            try:
                out.append(self.events.get_nowait())
            except queue.Empty:
                return out

    def wait_event(self, predicate, deadline: float, sink: list[dict]) -> dict | None:
        """Collect events into ``sink`` until one satisfies ``predicate`` (None at the deadline)."""
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self.closed.is_set() and self.events.empty():
                return None
            try:
                event = self.events.get(timeout=min(remaining, 0.5))
            except queue.Empty:
                continue
            sink.append(event)
            if predicate(event):
                return event

    def stderr_tail(self, n: int = 2000) -> str:
        self.stderr.seek(0)
        return self.stderr.read().decode(errors="replace")[-n:]

    def close(self) -> None:
        with contextlib.suppress(Exception):
            if self.proc.poll() is None and not self.closed.is_set():
                self.send("Browser.close", timeout=5)
        with contextlib.suppress(Exception):
            self.proc.wait(timeout=5)
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, 9)  # its own session: the group is chromium's alone
            with contextlib.suppress(Exception):
                self.proc.wait(timeout=5)
        for fd in (self._out, self._in):
            with contextlib.suppress(OSError):
                os.close(fd)
        self.stderr.close()
        shutil.rmtree(self.profile, ignore_errors=True)


# JavaScript run in each page after the load event (and MathJax).
WAIT_MATHJAX_JS = """
(window.MathJax && MathJax.startup && MathJax.startup.promise)
  ? MathJax.startup.promise.then(() => true) : true
"""

INSPECT_JS = r"""
(async () => {
  const imgs = Array.from(document.images);
  for (const img of imgs) if (img.loading === 'lazy') img.loading = 'eager';
  const badImages = [];
  await Promise.all(imgs.map(async (img) => {
    if (!img.complete) {
      await new Promise((r) => {
        img.addEventListener('load', r, {once: true});
        img.addEventListener('error', r, {once: true});
        setTimeout(r, 10000);
      });
    }
    let decoded = true;
    try { await img.decode(); } catch (e) { decoded = false; }
    const src = img.currentSrc || img.src || img.getAttribute('src') || '';
    const svg = /\.svg(\?|#|$)/i.test(src) || src.startsWith('data:image/svg');
    if (!img.complete || !decoded || (img.naturalWidth === 0 && !svg)) {
      badImages.push(src ? src : '<img> without src: ' + img.outerHTML.slice(0, 120));
    }
  }));
  const skip = 'pre, code, script, style, noscript, template, textarea, mjx-container';
  const parts = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const parent = node.parentElement;
    if (parent && parent.closest(skip)) continue;
    parts.push(node.nodeValue);
  }
  const links = Array.from(document.querySelectorAll('a[href]'), (a) => a.href);
  return {text: parts.join('\n'), badImages, links, images: imgs.length};
})()
"""


def _remote_text(obj: dict) -> str:
    if "value" in obj:
        return str(obj["value"])
    return str(obj.get("description") or obj.get("unserializableValue") or obj.get("type"))


def _is_local(url: str, origin: str) -> bool:
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https", "ws", "wss"):
        return True  # data:, blob:, about:, chrome-extension: ... are not network requests
    return parts.hostname == "127.0.0.1"


def event_findings(events: list[dict], session: str, origin: str,
                   reported: frozenset[str] = frozenset()) -> list[str]:
    """Console errors, failed same-origin requests and off-site requests among a page's events.

    Failures of the URLs in ``reported`` (images already reported as not loaded) are left out.
    """
    findings: list[str] = []
    requests: dict[str, str] = {}
    external: set[str] = set(reported)

    def add(finding: str) -> None:
        if finding not in findings:
            findings.append(finding)

    for event in events:
        if event.get("sessionId") != session:
            continue
        method, p = event.get("method"), event.get("params", {})
        if method == "Network.requestWillBeSent":
            url = p["request"]["url"]
            requests[p["requestId"]] = url
            if not _is_local(url, origin):
                external.add(url)
                add(f"request to another host (the book must need no network): {url}")
        elif method == "Network.loadingFailed":
            url = requests.get(p["requestId"], "?")
            if url.startswith(origin) and not p.get("canceled") and url not in reported:
                add(f"failed request {url[len(origin):]}: {p.get('errorText')}")
        elif method == "Runtime.exceptionThrown":
            d = p["exceptionDetails"]
            text = d.get("exception", {}).get("description") or d.get("text")
            where = (f" ({d['url'].removeprefix(origin)}:{d.get('lineNumber', 0) + 1})"
                     if d.get("url") else "")
            add(f"uncaught exception{where}: {text.splitlines()[0] if text else ''}")
        elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            add("console.error: " + " ".join(_remote_text(a) for a in p.get("args", [])))
        elif method == "Log.entryAdded" and p["entry"].get("level") == "error":
            entry = p["entry"]
            if entry.get("url") in external:
                continue  # already reported as an off-site request or a broken image
            if entry.get("url") == f"{origin}/favicon.ico":
                continue  # the browser's own guess (once per run, on whichever page): not the page's
            url = entry.get("url", "")
            add(f"console error ({entry.get('source')}): {entry.get('text')}"
                + (f" [{url.removeprefix(origin)}]" if url else ""))
    return findings


class Checker:
    def __init__(self, browser: Browser, site: Path, origin: str) -> None:
        self.browser, self.site, self.origin = browser, site, origin
        self.session: str | None = None

    def open_tab(self) -> None:
        b = self.browser
        if self.session:
            with contextlib.suppress(CDPError):
                b.send("Target.closeTarget", {"targetId": self.target}, timeout=5)
        self.target = b.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = b.send("Target.attachToTarget",
                              {"targetId": self.target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            b.send(f"{domain}.enable", session=self.session)
        b.send("Emulation.setDeviceMetricsOverride",
               {"width": 1280, "height": 2000, "deviceScaleFactor": 1, "mobile": False},
               session=self.session)

    def evaluate(self, expression: str, deadline: float, what: str):
        timeout = max(0.1, deadline - time.monotonic())
        result = self.browser.send(
            "Runtime.evaluate",
            {"expression": expression, "awaitPromise": True, "returnByValue": True},
            session=self.session, timeout=timeout)
        if "exceptionDetails" in result:
            raise CDPError(f"{what}: {result['exceptionDetails'].get('text')}")
        return result["result"].get("value")

    def check_page(self, page: str, screenshot: Path | None) -> list[str]:
        self.stats = ""
        refresh = parse_html(self.site / page).refresh
        if refresh:  # a redirect page (the book's index.html): check its target, do not load it
            finding = check_link(self.site, self.origin, urljoin(f"{self.origin}/{page}", refresh))
            self.stats = f"redirect to {refresh}, "
            return [f"redirect: {finding}"] if finding else []
        b = self.browser
        deadline = time.monotonic() + PAGE_TIMEOUT_S
        # Every page is checked as on a reader's first visit: no state left by the page before.
        # (The tab still shows the previous page, of the same origin; about:blank has no storage.)
        with contextlib.suppress(CDPError):
            b.send("Runtime.evaluate", {"expression": "try { localStorage.clear(); "
                   "sessionStorage.clear() } catch (e) {}"}, session=self.session, timeout=5)
        b.drain()
        events: list[dict] = []
        findings: list[str] = []
        url = f"{self.origin}/{page}"
        stage = "navigating"
        try:
            nav = b.send("Page.navigate", {"url": url}, session=self.session, timeout=PAGE_TIMEOUT_S)
            if nav.get("errorText"):
                return [f"navigation failed: {nav['errorText']}"]
            stage = "waiting for the load event"
            loaded = b.wait_event(
                lambda e: e.get("method") == "Page.loadEventFired"
                and e.get("sessionId") == self.session, deadline, events)
            if loaded is None:
                raise CDPError("no load event")
            stage = "waiting for MathJax"
            mj_deadline = min(deadline, time.monotonic() + MATHJAX_TIMEOUT_S)
            try:
                self.evaluate(WAIT_MATHJAX_JS, mj_deadline, "MathJax")
            except CDPError as err:
                findings.append(f"MathJax did not finish: {err}")
            stage = "inspecting the page"
            info = self.evaluate(INSPECT_JS, deadline, "inspection")
            if screenshot is not None:
                stage = "taking the screenshot"
                shot = b.send("Page.captureScreenshot", {"format": "png"}, session=self.session,
                              timeout=max(0.1, deadline - time.monotonic()))
                screenshot.parent.mkdir(parents=True, exist_ok=True)
                screenshot.write_bytes(base64.b64decode(shot["data"]))
            # A last round trip so that events already emitted are in the queue.
            self.evaluate("true", deadline, "sync")
        except CDPError as err:
            events.extend(b.drain())
            findings.append(f"timed out or failed while {stage} (limit {PAGE_TIMEOUT_S:.0f} s): {err}")
            findings.extend(event_findings(events, self.session, self.origin))
            self.open_tab()  # a fresh tab for the next page
            return findings
        events.extend(b.drain())
        findings += find_raw_tex(info["text"])
        findings += [f"image did not load: {src.removeprefix(self.origin)}" for src in info["badImages"]]
        findings += check_links(self.site, self.origin, info["links"])
        findings += event_findings(events, self.session, self.origin, frozenset(info["badImages"]))
        self.stats = f"{len(info['links'])} links, {info['images']} images, "
        return findings


def default_screenshots(site: Path) -> list[str]:
    shots = []
    index = site / "index.html"
    if index.is_file():
        refresh = parse_html(index).refresh
        target = urlsplit(urljoin("http://x/index.html", refresh)).path.lstrip("/") if refresh else "index.html"
        shots.append(target)
    elif (site / "book/intro.html").is_file():
        shots.append("book/intro.html")
    if (site / "book/kuramoto.html").is_file():
        shots.append("book/kuramoto.html")
    return shots


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--site", type=Path, default=Path("_build/html"))
    parser.add_argument("--screenshots", type=Path, default=Path("_build/screenshots"))
    parser.add_argument("--chromium", default=None, help="the browser binary (default: chromium on PATH)")
    parser.add_argument("--shoot", action="append", metavar="PAGE",
                        help="page to screenshot, relative to the site (repeatable; default: "
                             "the front page and book/kuramoto.html)")
    args = parser.parse_args(argv)

    site = args.site.resolve()
    if not site.is_dir():
        print(f"browser check: no site at {args.site}", file=sys.stderr)
        return 2
    binary = args.chromium or shutil.which("chromium") or shutil.which("chromium-browser")
    if not binary:
        print("browser check: no chromium (apt-get install chromium, or pass --chromium)", file=sys.stderr)
        return 2
    pages = list_pages(site)
    shots = {p: args.screenshots / f"{Path(p).stem}.png" for p in (args.shoot or default_screenshots(site))}
    for path in shots.values():  # no stale screenshot from an earlier run may pass for this one's
        path.unlink(missing_ok=True)

    start = time.monotonic()
    total = 0
    browser = None
    try:
        browser = Browser(binary)  # before the server thread starts: preexec_fn and threads mix badly
        with serve(site) as origin:
            checker = Checker(browser, site, origin)
            try:
                checker.open_tab()
            except CDPError as err:
                print(f"browser check: could not open a tab: {err}\n{browser.stderr_tail()}", file=sys.stderr)
                return 2
            for done, page in enumerate(pages):
                t0 = time.monotonic()
                try:
                    findings = checker.check_page(page, shots.get(page))
                except CDPError as err:  # the browser itself is gone or stuck: stop here
                    left = len(pages) - done
                    print(f"{page}: browser failed: {err}; {left} pages not checked\n"
                          f"{browser.stderr_tail()}", flush=True)
                    total += left
                    break
                total += len(findings)
                status = "ok" if not findings else f"{len(findings)} finding{'s' * (len(findings) != 1)}"
                print(f"{page}: {status} ({checker.stats}{time.monotonic() - t0:.1f} s)", flush=True)
                for finding in findings:
                    print(f"    {finding}", flush=True)
    finally:
        if browser is not None:
            browser.close()
    for page, path in shots.items():
        if path.is_file():
            print(f"screenshot: {path}")
        else:
            why = "not a page of the site" if page not in pages else "not taken"
            print(f"screenshot of {page}: {why}")
            total += 1
    print(f"browser check: {len(pages)} pages, {total} findings ({time.monotonic() - start:.1f} s)")
    return 0 if total == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
