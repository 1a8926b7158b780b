"""The rendered book in a real browser: serve the html folder on loopback, open every page in
headless Chromium (Debian's, driven by Playwright), twice: as it comes ("online") and with
every request that leaves loopback aborted ("offline").

Run it with ``make browser`` (or ``pytest tests/browser``). A run over the whole of
``tests/`` (``make test``) does not collect it: it needs a rendered book and a browser.

Settings, all environment variables:

- ``PORTDOCK_HTML``: the html folder to test (default ``_build/html``).
- ``PORTDOCK_BROWSER_OUT``: where the full-page screenshots go (default: ``browser`` beside the
  html folder, i.e. ``_build/browser``).
- ``PORTDOCK_CHROMIUM``: the Chromium binary (default ``/usr/bin/chromium``; Debian's
  package ``chromium``). Playwright's own browser downloads are never used.
- ``PORTDOCK_BROWSER=1``: collect these tests even in a run that does not name this folder.

Each page is opened once per mode; what the page showed is kept in a :class:`PageVisit` and
the tests (``test_pages.py``) judge it, one test per page and check, so a failure names the
page and says what went wrong there.
"""

from __future__ import annotations

import functools
import os
import threading
import time
from pathlib import Path

import pytest

from .bookpages import (CHROMIUM_ARGS, HERE, MODES, QuietHandler, QuietServer, book_pages,
                        chromium_path, content_pages, html_dir, out_dir, problem,
                        redirect_pages, visit_all)


# -- collection: only when asked for ----------------------------------------------------
def _asked_for(config) -> bool:
    if os.environ.get("PORTDOCK_BROWSER") == "1":
        return True
    for arg in config.invocation_params.args:
        if arg.startswith("-"):
            continue
        path = Path(config.invocation_params.dir, arg.split("::")[0]).resolve()
        if path == HERE or HERE in path.parents:
            return True
    return False


def pytest_ignore_collect(collection_path, config):
    """Skip this folder in runs over ``tests/`` (``make test``) unless it is named or
    ``PORTDOCK_BROWSER=1``: the browser test needs a rendered book and Chromium."""
    if collection_path.name == "conftest.py":
        return None
    if not _asked_for(config):
        return True
    return None


def pytest_collection_finish(session):
    """Stop with one line before any page is opened when the book or the browser is missing."""
    if not any(Path(str(item.path)).resolve().is_relative_to(HERE) for item in session.items):
        return
    why = problem()
    if why:
        pytest.exit(f"browser test cannot run: {why}", returncode=3)


def pytest_generate_tests(metafunc):
    """Parametrize the tests by mode and page (the pages found in the html folder)."""
    if "mode" in metafunc.fixturenames:
        metafunc.parametrize("mode", MODES, scope="session")
    if "page" in metafunc.fixturenames:
        pages = content_pages(html_dir())
        metafunc.parametrize("page", pages, ids=[p.removesuffix(".html") for p in pages])
    if "redirect" in metafunc.fixturenames:
        pages = redirect_pages(html_dir())
        metafunc.parametrize("redirect", pages, ids=[p.removesuffix(".html") for p in pages])


# -- fixtures
@pytest.fixture(scope="session")
def server():
    """The html folder served on 127.0.0.1 (a free port) in a thread; yields the base URL."""
    handler = functools.partial(QuietHandler, directory=str(html_dir()))
    httpd = QuietServer(("127.0.0.1", 0), handler)
    httpd.requested = []
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    finally:
        httpd.shutdown()
        httpd.server_close()


@pytest.fixture(scope="session")
def browser():
    """Debian's Chromium, headless, started by Playwright from its path."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=chromium_path(), headless=True,
                                     args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


@pytest.fixture(scope="session")
def visits(browser, server, mode):
    """Every page of the book opened in ``mode``: {page: PageVisit}. Screenshots of the
    offline visit go to ``out_dir()/<page>.jpg`` (the CI artifact; older ones there are
    replaced)."""
    shots = None
    if mode == "offline":
        shots = out_dir()
        shots.mkdir(parents=True, exist_ok=True)
        for old in shots.glob("*.jpg"):
            old.unlink()
    start = time.perf_counter()
    records = visit_all(browser, server, book_pages(html_dir()), mode, shots)
    seconds = time.perf_counter() - start
    print(f"\nbrowser: {len(records)} pages {mode} in {seconds:.1f} s"
          + (f", screenshots in {shots}" if shots else ""))
    return records
