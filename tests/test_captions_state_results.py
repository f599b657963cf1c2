"""Every figure of chapters 1-5 states its main result with a computed value (issue 26, item 2).

A caption (``{glue:figure}`` or ``{figure}``) and an animation's text alternative (the
cell's ``fl_alt`` metadata, which ``book/_ext/a11y_book.py`` fills with the page's glue)
say what the figure shows and what it shows *happens*: "the last error enters its band at
1.23 s". The number or verdict word of that result is glue (``{glue:text}``, ``{glue:md}``
from a claim, or ``{glue:KEY}`` in ``fl_alt``), so that it is the same computation as the
figure; and every key a caption uses is glued by its own page. A caption made only of
what is drawn ("Leader and followers paths using PID.") fails.
"""

from __future__ import annotations

import json
import re

import pytest
from test_reasoning_pages import NOTEBOOKS, _cells, _glued_patterns

PAGES = tuple(sorted(p.stem for p in NOTEBOOKS.glob("ch[1-5]*.ipynb")))

#: A figure directive's body after its options: the caption.
CAPTION = re.compile(r"```\{(?:glue:figure|figure)\}[^\n]*\n(?::[^\n]*\n)*\n?(.*?)```", re.S)
#: A glued value or verdict in a caption, and the key it names.
CAPTION_GLUE = re.compile(r"\{glue:(?:text|md)\}`([A-Za-z0-9_.-]+)")
#: The same in ``fl_alt`` (``{glue:KEY}`` or ``{glue:KEY:FORMAT}``, a11y_book.GLUE_REF).
ALT_GLUE = re.compile(r"\{glue:([A-Za-z0-9_.-]+)(?::[^}]*)?\}")


def captions(page: str) -> list[str]:
    """The figure captions of a page, in order."""
    return [m.group(1).strip() for kind, src in _cells(page) if kind == "markdown"
            for m in CAPTION.finditer(src)]


def animation_alts(page: str) -> list[str]:
    """The ``fl_alt`` text alternatives of a page's players."""
    nb = json.loads((NOTEBOOKS / f"{page}.ipynb").read_text(encoding="utf-8"))
    return [str(c["metadata"]["fl_alt"]) for c in nb["cells"]
            if c["cell_type"] == "code" and c.get("metadata", {}).get("fl_alt")]


def without_result(texts: list[str], pattern: re.Pattern) -> list[str]:
    """The texts that carry no glued value or verdict."""
    return [t for t in texts if not pattern.search(t)]


def test_pages_are_found():
    assert "ch1-unicycle" in PAGES and "ch5-5-scale" in PAGES, PAGES


@pytest.mark.parametrize("page", PAGES)
def test_every_figure_caption_states_a_glued_result(page):
    bare = without_result(captions(page), CAPTION_GLUE)
    assert not bare, f"{page}: figure captions without a glued result: {bare}"


@pytest.mark.parametrize("page", PAGES)
def test_every_animation_alt_states_a_glued_result(page):
    bare = without_result(animation_alts(page), ALT_GLUE)
    assert not bare, f"{page}: animation fl_alt texts without a glued result: {bare}"


@pytest.mark.parametrize("page", PAGES)
def test_every_caption_key_is_glued_on_its_page(page):
    patterns = _glued_patterns(page)
    keys = {k for c in captions(page) for k in CAPTION_GLUE.findall(c)}
    keys |= {k for a in animation_alts(page) for k in ALT_GLUE.findall(a)}
    missing = sorted(k for k in keys if not any(p.match(k) for p in patterns))
    assert not missing, f"{page}: captions use glue keys the page never glues: {missing}"


def test_a_caption_that_only_names_what_is_drawn_fails():
    src = ("```{glue:figure} f\n:name: f\n\nLeader and followers paths using PID. The "
           "followers reach their slots.\n```\n\n```{glue:figure} g\n:name: g\n\n"
           "Errors. The last enters its band at {glue:text}`t-err:.2f` s.\n```\n")
    found = [m.group(1).strip() for m in CAPTION.finditer(src)]
    assert len(found) == 2
    assert without_result(found, CAPTION_GLUE) == [found[0]]
    assert without_result(["Animation: robots.", "ends at {glue:t:.2f} s"], ALT_GLUE) \
        == ["Animation: robots."]
