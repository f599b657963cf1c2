"""The a11y_book Sphinx extension (book/_ext) without a browser or a build."""

from __future__ import annotations

import sys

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
