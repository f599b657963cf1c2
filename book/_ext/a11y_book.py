"""Sphinx extension: what the book's pages need to meet WCAG 2.1 AA (see book/accessibility.md).

Loaded from ``_config.yml`` (``sphinx.local_extensions``); the browser test
``tests/browser/test_a11y.py`` scans every built page with axe-core. It does five things:

1. **Figures described.** A figure pasted from a notebook (``{glue:figure}``) has no text
   alternative, and the HTML writer then writes the image's hashed file name as its ``alt``,
   which a screen reader reads out. Each such image takes its figure's caption as its
   alternative (the caption's numbers are ``{glue:text}`` values, computed with the figure).
   The caption's mathematics is read as text, not as its LaTeX source (``\\omega \\in`` would be
   read out letter by letter): :func:`math_as_text` writes it with Unicode symbols
   (``ω ∈``), by pylatexenc. An explicit ``:alt:`` wins. An image left without one is a
   build warning.
2. **Animations described, labelled, still.** matplotlib's HTML animation player
   (``to_jshtml``) shows its frames in an ``<img>`` without ``alt`` and has a range input
   without a label. The frame image takes the cell's ``fl_alt`` metadata (where
   ``{glue:KEY}`` or ``{glue:KEY:FORMAT}`` is replaced by that glued value of the page, so
   that a number in it is the computed one, and ``{frames}`` by the player's number of
   frames); a shown player without ``fl_alt`` is a build
   warning. The slider gets an ``aria-label``. The players never start by themselves; a
   reader who prefers reduced motion gets them in "once" mode (``fl-a11y.js``).
3. **Tables once, as tables.** A cell that both prints a Markdown table and glues it (to
   be pasted, formatted, with ``{glue:md}``) would show it twice, once as a run of pipes:
   the printed copy is dropped when each of its tables is a glued Markdown value of the
   same cell. A
   printed table glued nowhere is drawn as a table instead of as text.
4. **Side-bar toggles named.** pydata-sphinx-theme's navigation wraps each sub-list in
   ``<details>`` whose ``<summary>`` holds only a decorative chevron: a button with no name.
   Each such summary gets ``aria-label="Sections of <page title>"`` (the theme's
   ``generate_toctree_html`` is wrapped; the theme itself is unchanged). A hidden cell's
   ``<summary>`` is named by the prompt it shows, not myst-nb's "Toggle hidden content"
   (WCAG 2.5.3, Label in Name; :func:`named_by_prompt`); the search button's override is
   ``book/_templates/search-button-field.html``, for the same reason.
5. **Scroll boxes and contrast.** ``fl-a11y.js`` makes every box that scrolls (wide tables,
   code, equations) reachable by keyboard; ``fl-a11y.css`` fixes colour contrast.

Bibliography entries get the role ``listitem`` instead of the deprecated
``doc-biblioentry``. It also ranks the chapters above the API reference in the book's search
(``search_scorer.js``), for readers who search for a concept rather than a function, and
lets the single-page build behind ``make pdf`` render the proof and exercise nodes.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from docutils import nodes
from pylatexenc import latexwalker
from pylatexenc.latex2text import LatexNodes2Text, MacroTextSpec, get_default_latex_context_db
from pylatexenc.macrospec import MacroSpec
from sphinx.application import Sphinx
from sphinx.transforms import SphinxTransform
from sphinx.util import logging

logger = logging.getLogger(__name__)

#: The frame image of a matplotlib jshtml player, without an alt attribute.
ANIM_IMG = re.compile(r'<img id="(_anim_img[0-9a-f]+)"(?![^>]*\balt=)([^>]*)>')
ANIM_SLIDER = re.compile(r'(<input id="_anim_slider[0-9a-f]+" type="range")(?![^>]*aria-label)')
GLUE_REF = re.compile(r"\{glue:([A-Za-z0-9_.-]+)(?::([^}]*))?\}")
PIPE_ROW = re.compile(r"^\s*\|.*\|\s*$")
PIPE_RULE = re.compile(r"^\s*\|(\s*:?-{3,}:?\s*\|)+\s*$")
SUMMARY = re.compile(r"<summary>(\s*<span class=\"toctree-toggle\" role=\"presentation\">)")


# ------------------------------------------------------------------ glue values


def _notebook(env: Any, docname: str) -> dict:
    """The stored notebook of a page (read once per build), or ``{}``."""
    path = Path(env.doc2path(docname))
    if path.suffix != ".ipynb":
        return {}
    cache = env.app.__dict__.setdefault("_fl_a11y_nb", {})
    if docname not in cache:
        cache[docname] = json.loads(path.read_text(encoding="utf-8"))
    return cache[docname]


def glued_values(nb: dict) -> dict[str, dict]:
    """``{key: mime bundle}`` of every value a notebook glues (its stored outputs)."""
    prefix = "application/papermill.record/"
    out = {}
    for cell in nb.get("cells", []):
        for o in cell.get("outputs", []):
            name = o.get("metadata", {}).get("scrapbook", {}).get("name")
            if name:
                out[name] = {k[len(prefix):]: ("".join(v) if isinstance(v, list) else v)
                             for k, v in o.get("data", {}).items() if k.startswith(prefix)}
    return out


def glue_text(values: dict[str, dict], key: str, fmt: str | None) -> str:
    """The text of the glued value ``key``, formatted as ``{glue:text}`` does."""
    if key not in values:
        raise ValueError(f"no glued value {key!r} on this page")
    text = values[key].get("text/plain")
    if text is None:
        raise ValueError(f"glue key {key!r} has no text/plain value")
    text = str(text).strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        text = text[1:-1]
    if fmt:
        try:
            return format(float(text), fmt)
        except ValueError as exc:
            raise ValueError(f"glue key {key!r} = {text!r} cannot be formatted as "
                             f"{fmt!r}") from exc
    return text


def fill_glue(values: dict[str, dict], template: str) -> str:
    """``template`` with every ``{glue:KEY}`` / ``{glue:KEY:FORMAT}`` replaced."""
    return GLUE_REF.sub(lambda m: glue_text(values, m.group(1), m.group(2)), template)


# ------------------------------------------------------------------ pipe tables


def pipe_tables(text: str) -> list[list[str]] | None:
    """Split ``text`` into pipe tables (lists of lines), or None unless it is only those."""
    tables: list[list[str]] = []
    current: list[str] = []
    for line in text.strip("\n").splitlines():
        if not line.strip():
            if current:
                tables.append(current)
                current = []
            continue
        if not PIPE_ROW.match(line):
            return None
        if PIPE_RULE.match(line) and len(current) > 1:
            # a new header row: the line before the rule starts another table
            tables.append(current[:-1])
            current = current[-1:]
        current.append(line)
    if current:
        tables.append(current)
    if not tables or not all(len(t) >= 2 and PIPE_RULE.match(t[1]) for t in tables):
        return None
    return tables


def _cells(line: str) -> list[str]:
    inner = line.strip()[1:-1]
    return [c.strip() for c in re.split(r"(?<!\\)\|", inner)]


def _inline(text: str) -> list[nodes.Node]:
    """``**bold**`` and plain text (what the printed tables use)."""
    out: list[nodes.Node] = []
    for k, part in enumerate(re.split(r"\*\*(.+?)\*\*", text)):
        if part:
            out.append(nodes.strong(part, part) if k % 2 else nodes.Text(part))
    return out


def table_node(lines: list[str]) -> nodes.table:
    """A docutils table from one pipe table (header, rule, rows)."""
    header = _cells(lines[0])
    rules = _cells(lines[1])
    rows = [_cells(r) for r in lines[2:]]
    ncol = len(header)
    aligns = ["right" if r.endswith(":") and not r.startswith(":") else
              "center" if r.startswith(":") and r.endswith(":") else "left" for r in rules]
    aligns += ["left"] * (ncol - len(aligns))
    table = nodes.table(classes=["fl-printed-table"])
    group = nodes.tgroup(cols=ncol)
    table += group
    group += [nodes.colspec(colwidth=1) for _ in range(ncol)]

    def row(cells: list[str]) -> nodes.row:
        r = nodes.row()
        for j in range(ncol):
            entry = nodes.entry(classes=[f"text-{aligns[j]}"])
            text = cells[j] if j < len(cells) else ""
            if text:
                entry += nodes.paragraph("", "", *_inline(text))
            r += entry
        return r

    group += nodes.thead("", row(header))
    group += nodes.tbody("", *[row(r) for r in rows])
    return table


def _glued_markdown(nb: dict, cell_index: int) -> set[str]:
    """The Markdown values glued by one code cell of a notebook and pasted by the page
    (their key appears in a Markdown cell), stripped."""
    cells = nb.get("cells", [])
    if not 0 <= cell_index < len(cells):
        return set()
    prose = "\n".join("".join(c.get("source", [])) for c in cells
                      if c.get("cell_type") == "markdown")
    return {v["text/markdown"].strip()
            for key, v in glued_values({"cells": [cells[cell_index]]}).items()
            if "text/markdown" in v and re.search(rf"\b{re.escape(key)}\b", prose)}


# ------------------------------------------------------------------ mathematics as text

#: A fraction as text: its parts in parentheses, so that ``1/(1-r)`` keeps its grouping.
_FRACTION = "(%(1)s)/(%(2)s)"
#: LaTeX's named functions (``\cos``), written as words between spaces.
_FUNCTIONS = ("sin", "cos", "tan", "cot", "sec", "csc", "arcsin", "arccos", "arctan", "sinh",
              "cosh", "tanh", "exp", "log", "ln", "det", "min", "max", "sup", "inf", "lim",
              "arg", "sgn")


def _math_converter() -> tuple[Any, LatexNodes2Text]:
    """pylatexenc's parser context and text converter, with the book's few additions."""
    parsing = latexwalker.get_default_latex_context_db()
    # \tfrac and \dfrac take two arguments, as \frac does (pylatexenc knows only \frac)
    parsing.add_context_category("fl", prepend=True,
                                 macros=[MacroSpec("tfrac", "{{"), MacroSpec("dfrac", "{{")])
    text = get_default_latex_context_db()
    text.add_context_category("fl", prepend=True, macros=[
        MacroTextSpec(name, simplify_repl=_FRACTION) for name in ("frac", "tfrac", "dfrac")]
        + [MacroTextSpec("|", simplify_repl="\u2016")]
        # a function's name stands apart: 2 v_l cos φ, not 2v_lcosφ
        + [MacroTextSpec(name, simplify_repl=f" {name} ") for name in _FUNCTIONS])
    # a group of two or more characters keeps its braces: x^{q/p} is not x^q/p
    return parsing, LatexNodes2Text(latex_context=text, math_mode="text",
                                    keep_braced_groups=True, keep_braced_groups_minlen=2)


_PARSING, _TO_TEXT = _math_converter()


def math_as_text(latex: str) -> str:
    r"""The LaTeX of an inline formula as plain text a screen reader reads.

    Symbols become Unicode (``\omega`` -> ``ω``, ``\le`` -> ``≤``), fractions
    ``(a)/(b)``, and a braced exponent or index keeps its grouping in parentheses
    (``x^{q/p}`` -> ``x^(q/p)``).

    Parameters
    ----------
    latex : str
        The formula's source, without its ``$`` delimiters.

    Examples
    --------
    >>> math_as_text(r"\omega \in \{-1.5, 0\}, \ x^{1/(1-r)}")
    'ω∈{-1.5, 0}, x^(1/(1-r))'
    """
    walker = latexwalker.LatexWalker(latex, latex_context=_PARSING, tolerant_parsing=True)
    parsed, _, _ = walker.get_latex_nodes()
    text = _TO_TEXT.nodelist_to_text(parsed)
    # the braces kept after ^ and _ become parentheses (a set's braces, \{ \}, stay)
    out, closing = [], []
    for i, ch in enumerate(text):
        if ch == "{":
            grouped = i > 0 and text[i - 1] in "^_"
            closing.append(")" if grouped else "}")
            out.append("(" if grouped else "{")
        elif ch == "}" and closing:
            out.append(closing.pop())
        else:
            out.append(ch)
    return " ".join("".join(out).split())


def _caption_text(node: nodes.Node) -> str:
    """A caption's text with its inline mathematics as text (:func:`math_as_text`)."""
    if isinstance(node, nodes.math):
        return math_as_text(node.astext())
    if isinstance(node, nodes.Text):
        return str(node)
    return "".join(_caption_text(child) for child in node.children)


# ------------------------------------------------------------------ the transform


class AccessibleOutputs(SphinxTransform):
    """Items 1-3 of the module docstring, at read time (the glue data is still at hand)."""

    default_priority = 900

    def apply(self, **kwargs: Any) -> None:
        self._figures()
        self._cells()

    def _figures(self) -> None:
        for image in self.document.findall(nodes.image):
            if image.get("alt", "").strip():
                continue
            figure = image.parent
            while figure is not None and not isinstance(figure, nodes.figure):
                figure = figure.parent
            caption = None
            if figure is not None:
                caption = next(iter(figure.findall(nodes.caption)), None)
            if caption is not None and caption.astext().strip():
                image["alt"] = " ".join(_caption_text(caption).split())
            else:
                logger.warning("image %s has no text alternative: give its figure a caption "
                               "or an :alt:, or its cell mystnb.image.alt metadata",
                               image.get("uri", "?"), location=image, type="a11y_book",
                               subtype="alt")

    def _cells(self) -> None:
        for cell in self.document.findall(nodes.container):
            if cell.get("nb_element") != "cell_code":
                continue
            meta = cell.get("cell_metadata", {}) or {}
            for raw in list(cell.findall(nodes.raw)):
                if "html" in raw.get("format", "").split() and "_anim_img" in raw.astext():
                    self._player(raw, meta)
            for block in list(cell.findall(nodes.literal_block)):
                if "stream" in block.get("classes", []):
                    self._printed_tables(block, cell)

    def _player(self, raw: nodes.raw, meta: dict) -> None:
        template = meta.get("fl_alt")
        text = raw.astext()
        if not template:
            logger.warning("an animation player has no text alternative: give its cell an "
                           "fl_alt metadata string (what the animation shows)",
                           location=raw, type="a11y_book", subtype="alt")
            return
        frames = len(re.findall(r'frames\[\d+\] = "data:image/', text))
        try:
            alt = fill_glue(glued_values(_notebook(self.env, self.env.docname)),
                            str(template).replace("{frames}", str(frames)))
        except ValueError as exc:
            logger.warning("fl_alt of an animation: %s", exc, location=raw,
                           type="a11y_book", subtype="alt")
            return
        attr = alt.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
        text = ANIM_IMG.sub(lambda m: f'<img id="{m.group(1)}" alt="{attr}"{m.group(2)}>', text)
        text = ANIM_SLIDER.sub(r'\1 aria-label="Animation frame"', text)
        raw.children = []
        raw += nodes.Text(text)

    def _printed_tables(self, block: nodes.literal_block, cell: nodes.container) -> None:
        text = block.astext()
        tables = pipe_tables(text)
        if tables is None:
            return
        glued = _glued_markdown(_notebook(self.env, self.env.docname),
                                cell.get("cell_index", -1))
        glued_tables = {"\n".join(t) for g in glued for t in (pipe_tables(g) or [])}
        if all("\n".join(t) in glued_tables for t in tables):
            # every printed table is also glued, and pasted (formatted) by the page
            block.parent.remove(block)
            return
        block.replace_self([table_node(t) for t in tables])


# ------------------------------------------------------------------ navigation


def label_summaries(html: str, titles: dict[str, str] | None = None) -> str:
    """Give each side-bar ``<summary>`` that holds only the chevron an accessible name.

    The name is taken from the link just before the ``<details>`` (the page whose sections
    the summary shows or hides).
    """
    out = []
    pos = 0
    for m in SUMMARY.finditer(html):
        before = html[pos:m.start()]
        link = re.findall(r"<a [^>]*>(.*?)</a>", html[max(0, m.start() - 2000):m.start()],
                          flags=re.S)
        title = re.sub(r"<[^>]+>", "", link[-1]).strip() if link else "this page"
        title = " ".join(title.split()).replace('"', "&quot;")
        out.append(before + f'<summary aria-label="Sections of {title}">' + m.group(1))
        pos = m.end()
    out.append(html[pos:])
    return "".join(out)


def wrap_toctree(app: Sphinx, pagename: str, templatename: str, context: dict,
                 doctree: Any) -> None:
    """Wrap the theme's ``generate_toctree_html`` so that its toggles have names."""
    original = context.get("generate_toctree_html")
    if not callable(original) or getattr(original, "_fl_a11y", False):
        return

    def generate_toctree_html(*args: Any, **kwargs: Any):
        from markupsafe import Markup

        return Markup(label_summaries(str(original(*args, **kwargs))))

    generate_toctree_html._fl_a11y = True  # type: ignore[attr-defined]
    context["generate_toctree_html"] = generate_toctree_html


def citation_roles(app: Sphinx, pagename: str, templatename: str, context: dict,
                   doctree: Any) -> None:
    """Give bibliography entries the role ``listitem`` (docutils writes ``doc-biblioentry``).

    DPUB-ARIA 1.1 deprecates ``doc-biblioentry``; inside docutils' ``role="list"`` citation
    list an entry must be a ``listitem`` (axe-core: aria-deprecated-role and
    aria-required-children).
    """
    body = context.get("body")
    if isinstance(body, str) and 'role="doc-biblioentry"' in body:
        context["body"] = body.replace('role="doc-biblioentry"', 'role="listitem"')


def search_scorer(app: Sphinx, config: Any) -> None:
    """Rank the chapters above the API reference in the search (``search_scorer.js``).

    Sphinx opens ``html_search_scorer`` relative to the working directory, so the path is
    made absolute here; a scorer configured by the book wins.
    """
    if not config.html_search_scorer:
        config.html_search_scorer = str(Path(__file__).with_name("search_scorer.js"))


#: myst-nb's ``<summary>`` of a hidden cell (tags hide-input, hide-output, hide-cell).
HIDDEN_CELL_SUMMARY = '<summary aria-label="Toggle hidden content">'


def named_by_prompt(visit: Any) -> Any:
    """Wrap myst-nb's HTML visitor of a hidden cell so that its ``<summary>`` is named by
    the prompt it shows ("Show code cell source", "Hide code cell source").

    myst-nb names every such summary "Toggle hidden content", which does not contain the
    words the reader sees: WCAG 2.5.3 (Label in Name; axe-core's
    label-content-name-mismatch) fails, and a speech user who says "click show code cell
    source" reaches nothing. Without the ``aria-label`` the summary's name is its visible
    prompt (the other one is not displayed). A visitor that no longer writes that summary
    is a build warning, so a change of myst-nb's markup does not pass unnoticed.
    """
    def visit_hidden_cell(self: Any, node: Any) -> None:
        start = len(self.body)
        visit(self, node)
        written = "".join(self.body[start:])
        if HIDDEN_CELL_SUMMARY not in written:
            if "<summary" in written and "aria-label" in written:
                logger.warning("myst-nb's hidden-cell summary changed: its aria-label was "
                               "not removed (a11y_book.named_by_prompt)", location=node,
                               type="a11y_book", subtype="summary")
            return
        self.body[start:] = [part.replace(HIDDEN_CELL_SUMMARY, "<summary>")
                             for part in self.body[start:]]

    visit_hidden_cell._fl_a11y = True  # type: ignore[attr-defined]
    return visit_hidden_cell


def hidden_cell_summaries(app: Sphinx) -> None:
    """Replace myst-nb's visitor of hidden cells (``HideCodeCellNode``) by
    :func:`named_by_prompt` of it, for every builder it is registered for."""
    for handlers in app.registry.translation_handlers.values():
        pair = handlers.get("HideCodeCellNode")
        if pair and not getattr(pair[0], "_fl_a11y", False):
            handlers["HideCodeCellNode"] = (named_by_prompt(pair[0]), pair[1])


def single_page_visitors(app: Sphinx) -> None:
    """Let the single-page HTML build (``make pdf``) render what the HTML build renders.

    sphinx-proof and sphinx-exercise register their nodes' HTML visitors for the ``html``
    builder only; ``singlehtml`` then stops on ``theorem_node``. Every visitor registered
    for ``html`` and not for ``singlehtml`` is registered for it too.
    """
    if app.builder.name != "singlehtml":
        return
    handlers = app.registry.translation_handlers
    single = handlers.setdefault("singlehtml", {})
    for node, pair in handlers.get("html", {}).items():
        single.setdefault(node, pair)


def setup(app: Sphinx) -> dict:
    app.add_transform(AccessibleOutputs)
    app.connect("config-inited", search_scorer)
    app.connect("builder-inited", hidden_cell_summaries)
    app.connect("builder-inited", single_page_visitors)
    app.connect("html-page-context", wrap_toctree, priority=900)
    app.connect("html-page-context", citation_roles)
    app.add_css_file("fl-a11y.css")
    app.add_js_file("fl-a11y.js", defer="defer")
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
