"""The a11y_book Sphinx extension (book/_ext) without a browser or a build."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from browser_support import ROOT

sys.path.insert(0, str(ROOT / "book" / "_ext"))
import a11y_book  # noqa: E402

sys.path.pop(0)

TABLE = "| metric | ISM | PID |\n|---|---:|---:|\n| ISE | **0.1** | 0.2 |\n"


def test_pipe_tables_split_and_refuse_other_text():
    two = TABLE + TABLE.replace("metric", "index")
    assert len(a11y_book.pipe_tables(TABLE)) == 1
    assert [t[0] for t in a11y_book.pipe_tables(two)] == ["| metric | ISM | PID |",
                                                          "| index | ISM | PID |"]
    assert a11y_book.pipe_tables("a run\n" + TABLE) is None
    assert a11y_book.pipe_tables("| just | a row |") is None


def test_table_node_keeps_cells_alignment_and_bold():
    table = a11y_book.table_node(a11y_book.pipe_tables(TABLE)[0])
    entries = list(table.findall(lambda n: n.tagname == "entry"))
    assert [e.astext() for e in entries] == ["metric", "ISM", "PID", "ISE", "0.1", "0.2"]
    assert "text-right" in entries[1]["classes"] and "text-left" in entries[0]["classes"]
    assert any(n.tagname == "strong" for n in entries[4].findall())


def test_glue_placeholders_take_the_stored_values():
    nb = {"cells": [{"cell_type": "code", "outputs": [
        {"data": {"application/papermill.record/text/plain": "0.16543"},
         "metadata": {"scrapbook": {"name": "tc"}}},
        {"data": {"application/papermill.record/text/plain": "'wedge'"},
         "metadata": {"scrapbook": {"name": "shape"}}}]}]}
    values = a11y_book.glued_values(nb)
    assert a11y_book.fill_glue(values, "the {glue:shape} in {glue:tc:.2f} s") == \
        "the wedge in 0.17 s"
    with pytest.raises(ValueError, match="no glued value 'nope'"):
        a11y_book.fill_glue(values, "{glue:nope}")
    with pytest.raises(ValueError, match="cannot be formatted"):
        a11y_book.fill_glue(values, "{glue:shape:.2f}")


def test_only_pasted_markdown_counts_as_a_duplicate():
    code = {"cell_type": "code", "outputs": [
        {"data": {"application/papermill.record/text/markdown": TABLE},
         "metadata": {"scrapbook": {"name": "t-pasted"}}},
        {"data": {"application/papermill.record/text/markdown": "| a |\n|---|\n"},
         "metadata": {"scrapbook": {"name": "t-unused"}}}]}
    prose = {"cell_type": "markdown", "source": ["```{glue:md} t-pasted\n```\n"]}
    assert a11y_book._glued_markdown({"cells": [code, prose]}, 0) == {TABLE.strip()}


def test_side_bar_summaries_get_the_page_title():
    html = ('<li><a class="reference internal" href="ch3.html">3. The <em>controllers</em></a>'
            '<details><summary><span class="toctree-toggle" role="presentation"><i></i>'
            '</span></summary><ul></ul></details></li>')
    out = a11y_book.label_summaries(html)
    assert '<summary aria-label="Sections of 3. The controllers">' in out
    assert a11y_book.label_summaries(out) == out   # labelled summaries are left alone


def test_player_alt_and_label():
    raw = ('<img id="_anim_img0a1b"><input id="_anim_slider0a1b" type="range" '
           'class="anim-slider">')
    assert a11y_book.ANIM_IMG.search(raw) and a11y_book.ANIM_SLIDER.search(raw)
    done = '<img id="_anim_img0a1b" alt="x"><input id="_anim_slider0a1b" type="range" ' \
           'aria-label="Animation frame">'
    assert not a11y_book.ANIM_IMG.search(done) and not a11y_book.ANIM_SLIDER.search(done)


def _label_in_name(html: str, tag: str) -> bool:
    """WCAG 2.5.3 on the first ``<tag>`` of ``html``: its visible text (each shown prompt on
    its own) is part of its accessible name, its ``aria-label`` when it has one (the names
    are compared as axe-core does, ignoring case and spacing)."""
    m = re.search(rf"<{tag}\b([^>]*)>(.*?)</{tag}>", html, flags=re.S)
    assert m, f"no <{tag}> in {html!r}"
    label = re.search(r'aria-label="([^"]*)"', m.group(1))
    if label is None:
        return True   # named by its content: the visible text is the name

    def norm(s: str) -> str:
        return " ".join(re.sub(r"<[^>]+>", " ", s).split()).lower()

    name = norm(label.group(1))
    # the prompts of a hidden cell are shown one at a time: each must be in the name
    shown = re.findall(r"<p [^>]*>(.*?)</p>", m.group(2), flags=re.S) or [m.group(2)]
    return all(norm(text) in name for text in shown)


class _Translator:
    def __init__(self):
        self.body: list[str] = []


def _hidden_cell_node():
    from myst_nb.sphinx_ import HideCodeCellNode
    return HideCodeCellNode(classes=["above-input"], prompt_show="Show code cell source",
                            prompt_hide="Hide code cell source")


def test_hidden_cell_summary_is_named_by_its_prompt():
    from myst_nb.sphinx_ import visit_HideCellInput
    plain = _Translator()
    visit_HideCellInput(plain, _hidden_cell_node())
    # myst-nb's own summary fails the rule (the check has power) ...
    assert not _label_in_name("".join(plain.body), "summary"), "".join(plain.body)
    wrapped = _Translator()
    wrapped.body.append("<p>before</p>")
    a11y_book.named_by_prompt(visit_HideCellInput)(wrapped, _hidden_cell_node())
    out = "".join(wrapped.body)
    # ... ours passes: no aria-label, the prompts kept, what came before untouched
    assert _label_in_name(out, "summary") and "aria-label" not in out, out
    assert out.startswith("<p>before</p>") and "Show code cell source" in out \
        and "Hide code cell source" in out


def test_hidden_cell_visitor_replaced_for_every_builder():
    from myst_nb.sphinx_ import depart_HideCellInput, visit_HideCellInput

    class _App:
        class registry:  # noqa: N801 - the attribute name Sphinx uses
            translation_handlers = {
                "html": {"HideCodeCellNode": (visit_HideCellInput, depart_HideCellInput)},
                "singlehtml": {"HideCodeCellNode": (visit_HideCellInput,
                                                    depart_HideCellInput)}}

    a11y_book.hidden_cell_summaries(_App)
    a11y_book.hidden_cell_summaries(_App)   # a second call wraps nothing twice
    for handlers in _App.registry.translation_handlers.values():
        visit, depart = handlers["HideCodeCellNode"]
        assert getattr(visit, "_fl_a11y", False) and depart is depart_HideCellInput
        t = _Translator()
        visit(t, _hidden_cell_node())
        assert "".join(t.body).count("<summary>") == 1


def test_search_button_is_named_by_its_text():
    """The book's override of the theme's search button: its name contains what it shows
    ("Search Ctrl+K"); the theme's own (aria-label "Search") does not."""
    import jinja2
    import pydata_sphinx_theme

    def render(path):
        return jinja2.Template(path.read_text()).render(_=lambda s: s)

    ours = render(ROOT / "book" / "_templates" / "search-button-field.html")
    assert _label_in_name(ours, "button"), ours
    assert "Search" in re.sub(r"<[^>]+>", "", ours) and 'title="Search"' in ours
    theme = (Path(pydata_sphinx_theme.__file__).parent / "theme" / "pydata_sphinx_theme"
             / "components" / "search-button-field.html")
    if theme.is_file():
        assert not _label_in_name(render(theme), "button")


@pytest.mark.parametrize("latex, text", [
    (r"\omega \in \{-1.5, 0\}", "ω∈{-1.5, 0}"),
    (r"|S| \le \epsilon", "|S| ≤ϵ"),
    (r"e^* = x_r\,(\lambda\,\Delta t)^{1/(1-r)}", "e^* = x_r (λ Δt)^(1/(1-r))"),
    (r"\tfrac25\lambda t", "(2)/(5)λt"),
    (r"\|S\|_1", "‖S‖_1"),
    (r"\dot S_\varphi", "Ṡ_φ"),
    (r"\{a, \{b\}\}_{ij}", "{a, {b}}_(ij)"),
    (r"2v_l\cos\varphi", "2v_l cos φ"),
])
def test_caption_mathematics_is_written_as_text(latex, text):
    assert a11y_book.math_as_text(latex) == text


def test_a_figure_alt_reads_its_caption_mathematics_as_text():
    from docutils import nodes

    caption = nodes.caption("", "", nodes.Text("at "), nodes.math(r"\Delta t = 1", r"\Delta t = 1"),
                            nodes.Text(" ms, "), nodes.math(r"\sigma_d", r"\sigma_d"))
    alt = a11y_book._caption_text(caption)
    assert alt == "at Δt = 1 ms, σ_d"
    assert "\\" not in alt
