"""Every page of the rendered book, opened in headless Chromium online and offline (see
conftest.py): it loads, logs no error, asks nothing outside loopback, shows every image,
renders every formula, shows no traceback or build warning, links to its neighbours, and
its animations step. One test per page and check; a failure names the page."""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

from .bookpages import PageVisit, book_pages, html_dir


def _seen(visits, page: str) -> PageVisit:
    record = visits[page]
    assert record.load_error is None, (
        f"{page} ({record.mode}) did not load: {record.load_error}")
    assert record.status == 200, f"{page} ({record.mode}) answered HTTP {record.status}"
    return record


def _listing(items, limit=6) -> str:
    shown = "\n  ".join(items[:limit])
    more = f"\n  ... and {len(items) - limit} more" if len(items) > limit else ""
    return f"\n  {shown}{more}"


def test_page_loads_without_console_errors(visits, mode, page):
    record = _seen(visits, page)
    assert not record.console_errors, (
        f"{page} ({mode}): {len(record.console_errors)} console error(s):"
        + _listing(record.console_errors))


def test_no_request_fails(visits, mode, page):
    record = _seen(visits, page)
    assert not record.failed_requests, (
        f"{page} ({mode}): {len(record.failed_requests)} failed request(s):"
        + _listing(record.failed_requests))


def test_nothing_leaves_loopback(visits, mode, page):
    """Offline, every request off loopback is aborted and recorded; online, it is only
    recorded: either way the book must not have asked for one."""
    record = _seen(visits, page)
    assert not record.external_requests, (
        f"{page} ({mode}): asked for {len(record.external_requests)} file(s) outside the "
        f"build (a CDN?):" + _listing(record.external_requests))


def test_every_image_is_loaded(visits, mode, page):
    record = _seen(visits, page)
    broken = [f"{img['src']} (complete={img['complete']}, naturalWidth={img['width']})"
              for img in record.facts["images"] if not (img["complete"] and img["width"] > 0)]
    assert not broken, f"{page} ({mode}): {len(broken)} image(s) not shown:" + _listing(broken)


def test_mathematics_is_rendered(visits, mode, page):
    record = _seen(visits, page)
    facts = record.facts
    if facts["mathCount"]:
        assert facts["mathjax"], (
            f"{page} ({mode}): {facts['mathCount']} formula(s) but MathJax did not start")
    assert not facts["unrendered"], (
        f"{page} ({mode}): {len(facts['unrendered'])} of {facts['mathCount']} formula(s) "
        f"not typeset by MathJax:" + _listing(facts["unrendered"]))
    assert not facts["mathErrors"], (
        f"{page} ({mode}): MathJax could not typeset:" + _listing(facts["mathErrors"]))
    assert not facts["rawTex"], (
        f"{page} ({mode}): raw TeX shows in the text:" + _listing(facts["rawTex"]))


def test_no_traceback_or_build_warning_on_the_page(visits, mode, page):
    """A cell that raised shows a traceback; a missing glue key or another build warning
    is left on the page as a system message (``keep_warnings``)."""
    record = _seen(visits, page)
    assert not record.facts["tracebacks"], (
        f"{page} ({mode}): an output shows a traceback:"
        + _listing(record.facts["tracebacks"]))
    assert not record.facts["warnings"], (
        f"{page} ({mode}): the build left a warning on the page (a missing glue key?):"
        + _listing(record.facts["warnings"]))


def test_nothing_is_wider_than_the_column(visits, mode, page):
    """Code, printed output, tables and figures fit the text column: a long code line
    wraps (book/_static/portdock.css), nothing is cut off or needs a scroll bar."""
    record = _seen(visits, page)
    assert not record.facts["wide"], (
        f"{page} ({mode}): {len(record.facts['wide'])} element(s) wider than the column:"
        + _listing(record.facts["wide"]))


#: Pages Sphinx makes itself, outside the chain of chapters.
SPHINX_PAGES = {"genindex.html", "search.html", "py-modindex.html"}


def _page_of(record: PageVisit, href: str | None) -> str | None:
    if href is None:
        return None
    base = record.url[: -len(record.page)]
    path = urlsplit(href)._replace(fragment="", query="").geturl()
    assert path.startswith(base), f"{record.page}: link {href} leaves the book"
    return path[len(base):]


def test_navigation_links_work(visits, mode, page):
    """The previous/next links lead to pages of the book that load, and back again."""
    record = _seen(visits, page)
    for direction, back in (("next", "prev"), ("prev", "next")):
        target = _page_of(record, record.facts[direction])
        if target is None:
            continue
        assert target in visits, f"{page} ({mode}): its {direction} link {target} is no page"
        other = _seen(visits, target)
        assert _page_of(other, other.facts[back]) == page, (
            f"{page} ({mode}): its {direction} page {target} has {back} link "
            f"{other.facts[back]}, not back to {page}")


def test_navigation_reaches_every_chapter(visits, mode):
    """Following 'next' from the first page visits every page of the book (all but Sphinx's
    index and search pages), each once, in one chain."""
    pages = [p for p, r in visits.items() if r.redirect is None and p not in SPHINX_PAGES]
    assert pages, f"({mode}): no page has a previous/next link"
    firsts = [p for p in pages if not visits[p].facts.get("prev")]
    assert len(firsts) == 1, f"({mode}): pages without a previous link: {firsts}"
    chain, current = [], firsts[0]
    while current is not None and current not in chain:
        chain.append(current)
        current = _page_of(visits[current], visits[current].facts.get("next"))
    assert current is None, f"({mode}): the next links loop back to {current}"
    assert sorted(chain) == sorted(pages), (
        f"({mode}): pages not reached by next links from {firsts[0]}: "
        f"{sorted(set(pages) - set(chain))}")


def test_animations_step_when_clicked(visits, mode, page):
    """Every JavaScript animation (the static version of a widget) has its controls, and
    'Next frame' shows another picture."""
    record = _seen(visits, page)
    for anim in record.animations:
        n = anim["index"] + 1
        assert anim["has_controls"], f"{page} ({mode}): animation {n} has no controls"
        assert anim["frames"] >= 2, f"{page} ({mode}): animation {n} has a single frame"
        assert anim["frame_after"] != anim["frame_before"], (
            f"{page} ({mode}): animation {n}: 'Next frame' stayed on frame "
            f"{anim['frame_before']}")
        assert anim["picture_changed"], (
            f"{page} ({mode}): animation {n}: 'Next frame' moved the slider to "
            f"{anim['frame_after']} but the picture did not change")


def test_widgets_say_they_need_a_kernel(visits, mode, page):
    """The book ships no widget manager (its JavaScript expects MathJax 2 and a CDN):
    every widget gets a visible note instead (book/_static/portdock.js)."""
    facts = _seen(visits, page).facts
    assert facts["widgetNotes"] == facts["widgetViews"], (
        f"{page} ({mode}): {facts['widgetViews']} widget(s) but {facts['widgetNotes']} "
        f"note(s) saying they need a live kernel")


def test_redirect_leads_into_the_book(visits, mode, redirect):
    """A page that only sends the reader on (the book's index.html) lands on a page of the
    book, without console errors."""
    record = _seen(visits, redirect)
    assert record.redirect in visits and visits[record.redirect].redirect is None, (
        f"{redirect} ({mode}) sends the reader to {record.redirect}, which is no page of "
        f"the book")
    assert not record.console_errors, (
        f"{redirect} ({mode}): console error(s):" + _listing(record.console_errors))


def test_screenshots_saved(visits, mode):
    if mode != "offline":
        pytest.skip("screenshots are taken in the offline run")
    missing = [p for p, r in visits.items()
               if r.redirect is None and not (r.screenshot and r.screenshot.is_file())]
    assert not missing, f"no screenshot of: {missing}"


def test_a_figure_opens_full_size_when_clicked(browser, server, visits, mode):
    """Click-to-enlarge (book/_static/portdock.js): on the first page with a figure that is
    shown smaller than its pixel size, clicking it opens an overlay with the figure at full
    size; Escape closes it."""
    candidates = [(p, i) for p, r in visits.items() if r.load_error is None
                  for i, img in enumerate(r.facts.get("images", []))
                  if img["zoomable"] and 0 < img["shown"] < img["width"] - 1]
    assert candidates, (f"({mode}): no page has a figure shown below its size that can be "
                        f"clicked to enlarge (is book/_static/portdock.js loaded?)")
    page_path, _ = candidates[0]
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    if mode == "offline":
        origin = server.rstrip("/")
        context.route("**/*", lambda r, q: r.continue_() if q.url.startswith(origin)
                      or q.url.startswith("data:") else r.abort("internetdisconnected"))
    try:
        tab = context.new_page()
        tab.goto(server + page_path, wait_until="load")
        figure = tab.locator("img.pd-zoomable")
        target = None
        for i in range(figure.count()):
            size = figure.nth(i).evaluate(
                "i => [i.naturalWidth, i.getBoundingClientRect().width]")
            if 0 < size[1] < size[0] - 1:
                target, natural = figure.nth(i), size[0]
                break
        assert target is not None, f"{page_path}: the figure to enlarge was not found again"
        target.scroll_into_view_if_needed()
        target.click()
        big = tab.locator(".pd-zoom-overlay img.pd-zoom-image")
        big.wait_for(state="visible", timeout=5000)
        shown = big.evaluate("i => i.complete ? i.getBoundingClientRect().width : -1")
        padding = big.evaluate("i => i.offsetWidth - i.clientWidth + "
                               "parseFloat(getComputedStyle(i).paddingLeft) + "
                               "parseFloat(getComputedStyle(i).paddingRight)")
        assert abs(shown - padding - natural) <= 1, (
            f"{page_path}: the enlarged figure is {shown - padding:.0f} px wide, its full "
            f"size is {natural} px")
        tab.keyboard.press("Escape")
        tab.locator(".pd-zoom-overlay").wait_for(state="detached", timeout=5000)
    finally:
        context.close()


def test_the_book_has_pages():
    pages = book_pages(html_dir())
    assert "index.html" in pages and len(pages) >= 3, f"{html_dir()}: pages found: {pages}"


class _Blocks:
    """The text of every paragraph, list item, table cell and printed output of an html page."""

    TAGS = {"p", "li", "td", "th", "pre", "dd"}

    def __init__(self, text: str):
        from html.parser import HTMLParser

        blocks, stack = [], []

        class Parser(HTMLParser):
            def handle_starttag(self, tag, attrs):
                if tag in _Blocks.TAGS:
                    stack.append([])

            def handle_endtag(self, tag):
                if tag in _Blocks.TAGS and stack:
                    blocks.append(" ".join("".join(stack.pop()).split()))

            def handle_data(self, data):
                for part in stack:
                    part.append(data)

        Parser().feed(text)
        self.blocks = blocks


#: What a statistical verdict of ``stats.compare`` says; each must name its unit and its family's correction.
VERDICT_WORDS = (" are not distinguishable at ", " is better than ")
UNITS = ("seed", "population", "run", "group", "member", "port")


def test_every_verdict_names_its_unit_family_and_correction():
    """Every verdict sentence the rendered book shows says which units it compared and which
    family of comparisons it was Holm-corrected in (stats.corrected_verdicts writes both)."""
    pages = book_pages(html_dir())
    bad, seen = [], 0
    for page in pages:
        for block in _Blocks((html_dir() / page).read_text(encoding="utf-8")).blocks:
            if not any(w in block for w in VERDICT_WORDS):
                continue
            seen += 1
            if "Holm-corrected over" not in block or not any(u in block for u in UNITS):
                bad.append(f"{page}: {block[:160]}")
    assert seen >= 10, f"only {seen} verdicts found in {html_dir()}"
    assert not bad, "verdicts without their unit or their family's correction:" + _listing(bad)
