"""Sphinx extension: a page downloads what it shows (issue 27, page weight).

Loaded from ``_config.yml`` (``sphinx.local_extensions``). Measured on the built book
(``benchmarks/page_weight.py``), a page weighed 3-9.5 MB before the reader scrolled, mostly
in files that the page did not use or did not need yet:

1. **The ipywidgets html-manager (3.6 MB) and the saved widget state.** myst-nb adds both to
   every notebook page whose metadata holds widget state. On this book's static pages the
   live panels stand in for the widget views (``live_panels.py``), so a page usually has
   state and no view: the manager would load, parse the state and draw nothing. Both are
   dropped from a page that has no widget view; a page with a view keeps them (the fixture
   book of the browser tests has one, so the manager is still tested).
2. **Font Awesome's SVG-in-JavaScript bundle (1.5 MB).** It is removed by the template
   override ``book/_templates/static/webpack-macros.html``; the theme's stylesheet already
   draws every icon from the vendored webfonts.
3. **The search index (0.3 MB) on every page.** The theme loads it everywhere for a
   search-as-you-type box the book does not turn on; ``book/_templates/layout.html`` keeps
   it on the search page alone, which loads it itself.
4. **Figures below the fold.** Every ``<img>`` of a page's body is marked
   ``loading="lazy"`` and ``decoding="async"``: the browser fetches a figure as it nears
   the viewport. Printing (``tools/book_pdf.py``) and the browser tests that check every
   image switch them to eager first.
"""

from __future__ import annotations

import posixpath
import re
from typing import Any

from sphinx.application import Sphinx

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
#: An ``<img`` start tag without a ``loading`` attribute.
_IMG = re.compile(r"<img\b(?![^>]*\bloading=)", re.IGNORECASE)


def _is_widget_asset(js: Any, manager_files: set[str]) -> bool:
    filename = getattr(js, "filename", js) or ""
    attrs = getattr(js, "attributes", {}) or {}
    return filename in manager_files or attrs.get("type") == WIDGET_STATE


def drop_unused_widget_manager(app: Sphinx, pagename: str, templatename: str,
                               context: dict, doctree: Any) -> None:
    """Remove the widget manager and state from a page that shows no widget view."""
    scripts = context.get("script_files")
    body = context.get("body") or ""
    if not isinstance(scripts, list) or WIDGET_VIEW in body:
        return
    # Sphinx stores a local script under the path it is served from: ``_static/<name>``.
    manager_files = {posixpath.join("_static", name)
                     for name in getattr(app.config, "nb_ipywidgets_js", {}) or {}}
    scripts[:] = [js for js in scripts if not _is_widget_asset(js, manager_files)]


def lazy_images(app: Sphinx, pagename: str, templatename: str,
                context: dict, doctree: Any) -> None:
    """Mark every image of the page body ``loading="lazy" decoding="async"``."""
    body = context.get("body")
    if isinstance(body, str) and "<img" in body:
        context["body"] = _IMG.sub('<img loading="lazy" decoding="async"', body)


def setup(app: Sphinx) -> dict:
    app.connect("html-page-context", drop_unused_widget_manager, priority=900)
    app.connect("html-page-context", lazy_images, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
