"""A small Sphinx extension for the book's html pages (wired in ``_config.yml``).

Sphinx 7.4 emits a script that an extension adds with ``add_js_file(None, body=...)`` after
the builder has started twice on every page: sphinx-thebe's ``const THEBE_JS_URL = ...``
then fails the second time ("Identifier 'THEBE_JS_URL' has already been declared") and
sphinx-togglebutton's selector is set twice. This extension keeps the first copy of each
script on every page.

matplotlib's JavaScript animations (``Animation.to_jshtml``, the static version of the
widgets) link Font Awesome 4 from a CDN for their button icons; the theme already serves
Font Awesome from the build (its fontawesome.js draws the same ``fa fa-...`` icons), so
the extension drops that link: the book loads nothing from the network.

It lives beside the book's JavaScript; ``_config.yml`` keeps it out of the html output.
"""

from __future__ import annotations

import re

#: The stylesheet links that matplotlib's animation HTML carries (Font Awesome on a CDN).
CDN_FONT_AWESOME = re.compile(
    r'<link\s+rel="stylesheet"\s+href="https?://[^"]*font-awesome[^"]*"\s*/?>', re.I)


def _script_key(script) -> tuple:
    attributes = tuple(sorted((str(k), str(v)) for k, v in script.attributes.items()
                              if k != "priority"))
    return (script.filename or "", attributes)


def drop_duplicate_scripts(app, pagename, templatename, context, doctree) -> None:
    """Keep the first of identical ``<script>`` entries of a page (same source, body and
    attributes), in their order."""
    scripts = context.get("script_files")
    if not scripts:
        return
    seen, unique = set(), []
    for script in scripts:
        key = _script_key(script)
        if key not in seen:
            seen.add(key)
            unique.append(script)
    scripts[:] = unique


def drop_cdn_font_awesome(app, pagename, templatename, context, doctree) -> None:
    """Remove matplotlib's Font Awesome link (a CDN) from the page's body."""
    body = context.get("body")
    if body and "font-awesome" in body:
        context["body"] = CDN_FONT_AWESOME.sub("", body)


def setup(app):
    """Register the page hook (late, after the extensions that add page scripts)."""
    app.connect("html-page-context", drop_duplicate_scripts, priority=900)
    app.connect("html-page-context", drop_cdn_font_awesome, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
