"""Opening the rendered book's pages in headless Chromium and recording what each one shows
(used by conftest.py and test_pages.py; see conftest.py for the settings)."""


from __future__ import annotations

import http.server
import os
import posixpath
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit


HERE = Path(__file__).resolve().parent
DEFAULT_CHROMIUM = "/usr/bin/chromium"
MODES = ("online", "offline")

#: Flags for a quiet headless Chromium on a machine without a network (or a sandbox for
#: root): nothing phones home, nothing updates itself, no first-run pages.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-default-apps",
    "--disable-extensions",
    "--disable-sync",
    "--disable-quic",
    "--disable-domain-reliability",
    "--disable-client-side-phishing-detection",
    "--metrics-recording-only",
    "--no-default-browser-check",
    "--no-first-run",
    "--no-pings",
]

#: Pages the test opens are every ``*.html`` file of the book except the folders Sphinx
#: uses for sources and assets.
SKIP_DIRS = {"_static", "_sources", "_images", "_downloads", ".doctrees"}

#: Seconds a page may take to load and settle (MathJax, images, fonts).
PAGE_TIMEOUT_S = 30


# -- where things are -------------------------------------------------------------------
def html_dir() -> Path:
    """The html folder under test (``PORTDOCK_HTML``, default ``_build/html``)."""
    path = Path(os.environ.get("PORTDOCK_HTML", "_build/html"))
    return path if path.is_absolute() else (Path.cwd() / path)


def out_dir() -> Path:
    """Where screenshots go (``PORTDOCK_BROWSER_OUT``, default ``browser`` beside the html)."""
    explicit = os.environ.get("PORTDOCK_BROWSER_OUT")
    return Path(explicit) if explicit else html_dir().parent / "browser"


def chromium_path() -> str:
    """The Chromium binary (``PORTDOCK_CHROMIUM``, default Debian's ``/usr/bin/chromium``)."""
    return os.environ.get("PORTDOCK_CHROMIUM", DEFAULT_CHROMIUM)


def book_pages(root: Path) -> list[str]:
    """Every page of the rendered book, as paths relative to ``root`` (posix), sorted."""
    if not root.is_dir():
        return []
    pages = []
    for path in root.rglob("*.html"):
        rel = path.relative_to(root)
        if rel.parts[0] in SKIP_DIRS:
            continue
        pages.append(rel.as_posix())
    return sorted(pages)


_REFRESH = re.compile(r'<meta\s+http-equiv="refresh"\s+content="\d+;\s*url=([^"]+)"', re.I)


def redirect_of(root: Path, page: str) -> str | None:
    """The page that ``page`` sends the reader on to (a meta refresh, as the book's
    index.html does), relative to ``root``; None for a page with content."""
    text = (root / page).read_text(encoding="utf-8", errors="replace")[:4000]
    match = _REFRESH.search(text)
    if not match:
        return None
    return posixpath.normpath(posixpath.join(posixpath.dirname(page), match.group(1)))


def content_pages(root: Path) -> list[str]:
    """The pages with content (not redirects)."""
    return [p for p in book_pages(root) if redirect_of(root, p) is None]


def redirect_pages(root: Path) -> list[str]:
    """The pages that only send the reader on to another page."""
    return [p for p in book_pages(root) if redirect_of(root, p) is not None]


def problem() -> str | None:
    """One line saying what is missing for a browser run, or None when all is there."""
    root = html_dir()
    if not (root / "index.html").is_file():
        return (f"no rendered book at {root} (no index.html): run `make book` first, or point "
                f"PORTDOCK_HTML at the html folder of a build")
    chromium = chromium_path()
    if not (os.path.isfile(chromium) and os.access(chromium, os.X_OK)):
        return (f"no Chromium at {chromium}: install Debian's package (`apt-get install -y "
                f"chromium`) or set PORTDOCK_CHROMIUM to a Chromium binary")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return ("the Python package playwright is not installed: `pip install -r "
                "requirements-browser.txt` (never `playwright install`; the test uses the "
                "system Chromium)")
    return None


# -- a server on loopback ---------------------------------------------------------------
class QuietServer(http.server.ThreadingHTTPServer):
    """A threading HTTP server that does not print the tracebacks of clients that hang up
    early (the browser closing a tab while a file is still being sent)."""

    daemon_threads = True
    requested: list[str]

    def handle_error(self, request, client_address):
        import sys

        if isinstance(sys.exc_info()[1], (BrokenPipeError, ConnectionResetError)):
            return
        super().handle_error(request, client_address)


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    """Serves the html folder; remembers every path asked for; prints nothing."""

    requested: list[str]

    def log_message(self, format, *args):  # noqa: A002 (the base class's name)
        pass

    def do_GET(self):  # noqa: N802 (the base class's name)
        self.server.requested.append(unquote(urlsplit(self.path).path))
        super().do_GET()


# -- one visit of every page ------------------------------------------------------------
@dataclass
class PageVisit:
    """What one page showed in one mode."""

    page: str
    mode: str
    url: str
    redirect: str | None = None
    status: int | None = None
    load_error: str | None = None
    console_errors: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)
    external_requests: list[str] = field(default_factory=list)
    facts: dict = field(default_factory=dict)
    animations: list[dict] = field(default_factory=list)
    screenshot: Path | None = None
    seconds: float = 0.0


#: What the page shows, read once it has settled: images, mathematics, raw TeX, outputs,
#: warnings the build left on the page, code, tables or figures wider than the column
#: (cut off or scrolled), navigation links, widgets, animations, labs (precomputed controls,
#: portdock.plotting.lab and portdock.plotting.eq7_lab).
READ_PAGE_JS = r"""
() => {
  const main = document.querySelector("main") || document.body;
  const images = [...document.images].map(img => ({
    src: (img.currentSrc || img.src || "").slice(0, 120), complete: img.complete,
    width: img.naturalWidth, zoomable: img.classList.contains("pd-zoomable"),
    shown: img.getBoundingClientRect().width,
  }));
  const math = [...main.querySelectorAll(".math")];
  const unrendered = math.filter(m => !m.querySelector("mjx-container"))
                         .map(m => m.textContent.trim().slice(0, 80));
  const mathErrors = [...main.querySelectorAll("mjx-merror, [data-mjx-error]")]
    .map(m => (m.getAttribute("data-mjx-error") || m.textContent).slice(0, 80));
  const prose = main.cloneNode(true);
  prose.querySelectorAll("pre, code, script, style, textarea, mjx-container, .highlight, "
                         + ".cell_input, .pd-zoom-overlay").forEach(e => e.remove());
  const text = prose.textContent;
  const rawTex = [];
  const patterns = [/\$\$/g, /\\[([\])]/g, /\\(begin|end)\{/g, /\\[A-Za-z]{2,}/g,
                    /\$[^$\n]{1,80}\$/g];
  for (const pattern of patterns) {
    for (const m of text.matchAll(pattern)) {
      const start = Math.max(0, m.index - 30);
      rawTex.push(text.slice(start, m.index + m[0].length + 30).replace(/\s+/g, " "));
      if (rawTex.length >= 5) break;
    }
  }
  const outputs = [...main.querySelectorAll(".cell_output, .output")];
  const tracebacks = outputs
    .filter(o => o.matches(".traceback, .error") || o.querySelector(".traceback, .error")
                 || /Traceback \(most recent call last\)/.test(o.textContent))
    .map(o => o.textContent.trim().slice(0, 200));
  const warnings = [...main.querySelectorAll(".system-message, .system-messages")]
    .map(w => w.textContent.trim().replace(/\s+/g, " ").slice(0, 200));
  const article = document.querySelector(".bd-article") || main;
  const right = article.getBoundingClientRect().right;
  const wide = [...main.querySelectorAll("pre, table, figure, img, div.cell_output, "
                                          + "div.cell_output > div, div.output, "
                                          + 'div[style*="overflow-x"]')]
    .filter(el => el.scrollWidth > el.clientWidth + 2
                  || el.getBoundingClientRect().right > right + 2)
    .map(el => `${el.tagName.toLowerCase()} ${el.scrollWidth} px in ${el.clientWidth} px: `
               + (el.innerText || el.getAttribute("src") || "").trim()
                   .replace(/\s+/g, " ").slice(0, 60));
  const link = sel => { const a = document.querySelector(sel); return a ? a.href : null; };
  const views = main.querySelectorAll(
    'script[type="application/vnd.jupyter.widget-view+json"]');
  const notes = main.querySelectorAll(".pd-widget-note");
  return {
    title: document.title, images, mathCount: math.length, unrendered, mathErrors, wide,
    mathjax: Boolean(window.MathJax && window.MathJax.startup), rawTex, tracebacks, warnings,
    prev: link(".prev-next-area a.left-prev"), next: link(".prev-next-area a.right-next"),
    widgetViews: views.length, widgetNotes: notes.length,
    animations: document.querySelectorAll(".animation").length,
    labs: main.querySelectorAll(".pd-lab").length,
    eq7Labs: main.querySelectorAll(".pd-eq7").length,
  };
}
"""

#: Settle a page: MathJax's first typesetting, every image decoded, fonts loaded.
SETTLE_JS = r"""
async () => {
  if (window.MathJax && window.MathJax.startup && window.MathJax.startup.promise) {
    await window.MathJax.startup.promise;
  }
  await Promise.all([...document.images].map(img => img.complete ? null :
    new Promise(resolve => { img.addEventListener("load", resolve);
                             img.addEventListener("error", resolve); })));
  if (document.fonts) { await document.fonts.ready; }
  return true;
}
"""


def _step_animations(page) -> list[dict]:
    """Press 'Next frame' on every JavaScript animation (matplotlib's to_jshtml, the static
    version of a widget); return, for each, the frame and picture before and after."""
    results = []
    for index, anim in enumerate(page.query_selector_all(".animation")):
        img = anim.query_selector("img")
        slider = anim.query_selector("input.anim-slider")
        pause = anim.query_selector('button[title="Pause"]')
        step = anim.query_selector('button[title="Next frame"]')
        first = anim.query_selector('button[title="First frame"]')
        record = {"index": index, "has_controls": bool(img and slider and step)}
        if record["has_controls"]:
            if pause:
                pause.click()
            if first:
                first.click()
            frames = int(slider.get_attribute("max") or 0) + 1
            before = (img.get_attribute("src") or "", slider.input_value())
            step.click()
            after = (img.get_attribute("src") or "", slider.input_value())
            record.update(frames=frames, frame_before=before[1], frame_after=after[1],
                          picture_changed=bool(before[0]) and before[0] != after[0])
            if first:
                first.click()
        results.append(record)
    return results


def is_local(url: str, origin: str) -> bool:
    """Whether ``url`` is served by the test's own server (or is inline data)."""
    return url.startswith(origin + "/") or url.startswith(("data:", "blob:", "about:"))


def new_context(browser):
    """A browser context for one mode's visits: a desktop window, no service workers."""
    return browser.new_context(viewport={"width": 1280, "height": 900},
                               service_workers="block")


class _Visit:
    """One page being opened in its own tab: the events of the tab go into ``record``."""

    def __init__(self, context, base_url: str, page_path: str, mode: str):
        self.url = base_url + page_path
        self.base_url = base_url
        self.record = record = PageVisit(page=page_path, mode=mode, url=self.url)
        self.start = time.perf_counter()
        origin = base_url.rstrip("/")
        self.tab = tab = context.new_page()
        self.inflight = 0
        if mode == "offline":
            # the network is down: whatever leaves loopback is recorded and aborted
            def route(route_, request):
                if is_local(request.url, origin):
                    route_.continue_()
                else:
                    record.external_requests.append(request.url)
                    route_.abort("internetdisconnected")
            tab.route("**/*", route)

        def on_console(msg):
            if msg.type == "error":
                where = msg.location.get("url", "") if msg.location else ""
                record.console_errors.append(f"{msg.text} ({where})" if where else msg.text)

        def on_request(request):
            self.inflight += 1
            if mode == "online" and not is_local(request.url, origin):
                record.external_requests.append(request.url)

        def on_finished(request):
            self.inflight -= 1

        def on_failed(request):
            self.inflight -= 1
            if mode == "offline" and not is_local(request.url, origin):
                return  # aborted by the route: counted as an external request
            record.failed_requests.append(f"{request.url} ({request.failure})")

        def on_response(response):
            if response.status >= 400:
                record.failed_requests.append(f"{response.url} (HTTP {response.status})")

        tab.on("console", on_console)
        tab.on("pageerror", lambda exc: record.console_errors.append(f"uncaught: {exc}"))
        tab.on("request", on_request)
        tab.on("requestfinished", on_finished)
        tab.on("requestfailed", on_failed)
        tab.on("response", on_response)
        try:
            record.redirect = redirect_of(html_dir(), page_path)
            response = tab.goto(self.url, wait_until="commit", timeout=PAGE_TIMEOUT_S * 1000)
            record.status = response.status if response else None
        except Exception as exc:  # a page that does not load is a finding, not a crash
            record.load_error = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"

    def wait_quiet(self, quiet_ms: int = 200, step_ms: int = 50) -> None:
        """Wait until no request of the page has been open for ``quiet_ms`` (what the page
        asks for late, a font or a script loaded on demand, is seen and checked)."""
        deadline, quiet = time.perf_counter() + PAGE_TIMEOUT_S, 0
        while quiet < quiet_ms and time.perf_counter() < deadline:
            self.tab.wait_for_timeout(step_ms)
            quiet = quiet + step_ms if self.inflight <= 0 else 0

    def finish(self, shots: Path | None) -> PageVisit:
        """Wait for the page to settle, read it, step its animations, take its screenshot."""
        record, tab, limit = self.record, self.tab, PAGE_TIMEOUT_S * 1000
        try:
            if record.load_error is not None:
                return record
            if record.redirect is not None:  # follow it; the page it leads to is checked
                tab.wait_for_url(self.base_url + record.redirect, timeout=limit)
                tab.wait_for_load_state("load", timeout=limit)
                return record
            tab.wait_for_load_state("load", timeout=limit)
            tab.evaluate(SETTLE_JS)
            self.wait_quiet()
            record.facts = tab.evaluate(READ_PAGE_JS)
            record.animations = _step_animations(tab)
            if shots is not None:
                path = shots / (record.page.replace("/", "__").removesuffix(".html") + ".jpg")
                tab.screenshot(path=str(path), full_page=True, type="jpeg", quality=70,
                               animations="disabled")
                record.screenshot = path
        except Exception as exc:  # a page that does not load is a finding, not a crash
            record.load_error = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
        finally:
            record.seconds = time.perf_counter() - self.start
            tab.close()
        return record


#: Pages loading at once: the next page loads in a second tab while one is read.
AHEAD = 2


def visit_all(browser, base_url: str, pages: list[str], mode: str,
              shots: Path | None) -> dict[str, PageVisit]:
    """Open every page in ``mode`` (a fresh context; ``AHEAD`` tabs at a time) and return
    {page: PageVisit}, in the order of ``pages``."""
    context = new_context(browser)
    records: dict[str, PageVisit] = {}
    waiting: list[_Visit] = []
    try:
        todo = list(pages)
        while todo or waiting:
            while todo and len(waiting) < AHEAD:
                waiting.append(_Visit(context, base_url, todo.pop(0), mode))
            visit = waiting.pop(0)
            records[visit.record.page] = visit.finish(shots)
    finally:
        for visit in waiting:
            visit.tab.close()
        context.close()
    return records
