"""No promise to nothing (issue 27, item 5): a sentence that points to a player, a panel or
a figure has that element on the page, where the sentence says it is.

Read from the notebooks' sources, as the book shows them: a code cell tagged
``remove-cell`` (or ``remove-output``) is not on the page. A pointing sentence is one that
names a player ("the player", "the first player", "drag the player's slider"), a panel or
widget ("the panel", "the widget below"), a figure or plot said to be below or above, or
asks the reader to drag something. Where it says "below" the element must follow it
within its section (before the next heading of the same or a higher level); "above", it
must come before it on the page; with neither, anywhere on the page. "The first player" or
"the second player" needs two players; "drag" needs something to drag (a player's or a
panel's slider). tests/browser/test_built_promises.py runs the same check on the built pages' text.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

#: (kind, pattern): what a sentence points to. "figure" does not match "Figure 4.7" (a
#: numbered reference is a link to its figure, wherever it is).
POINTERS = [
    ("player", re.compile(r"\bplayers?\b|\banimations?\b|\b(?:the|a) (?:gain )?scrub\b|"
                          r"\beach frame\b", re.I)),
    ("panel", re.compile(r"\b(?:the|this|a|each) (?:control |live )?(?:panel|widget)s?\b", re.I)),
    ("figure", re.compile(r"\b(?:the |this )?(?:figure|plot)s? (?:below|above)\b|"
                          r"\b(?:the|this) (?:figure|plot) (?:shows|here)\b")),
    ("drag", re.compile(r"\bdrag\b", re.I)),
]
#: The elements that can carry out each kind of promise.
SATISFIES = {"player": {"player"}, "panel": {"panel"}, "figure": {"figure", "player"},
             "drag": {"player", "panel"}}
TWO = re.compile(r"\b(?:first|second|two) (?:players?|animations?)\b|\b(?:players|animations)\b",
                 re.I)
HEADING = re.compile(r"^(#{1,6})\s")
ELEMENT_MD = re.compile(r"^\s*(?:```+|:::+)\s*\{(?:glue:figure|figure|image)\}|!\[")
#: Sentence ends: a full stop, question or exclamation mark, then space and a capital or
#: the end of the paragraph.
SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=[A-Z(*`$])")


def _removed(cell) -> bool:
    tags = set(cell.get("metadata", {}).get("tags", []))
    return bool(tags & {"remove-cell", "remove-output"})


def _code_elements(cell) -> list[str]:
    """What a code cell puts on the page: players, live panels, figures."""
    if _removed(cell):
        return []
    meta = cell.get("metadata", {})
    if "fl-live" in meta.get("tags", []) or "fl_live" in meta:
        return ["panel"]
    out = []
    for o in cell.get("outputs", []):
        data = o.get("data", {})
        html = "".join(data.get("text/html", ""))
        if 'class="animation"' in html:
            out.append("player")
        elif "image/png" in data or "image/svg+xml" in data or "<img" in html:
            out.append("figure")
        elif "application/vnd.jupyter.widget-view+json" in data:
            out.append("panel")
    return out


def _sentences(para: list[str], where: str) -> list[tuple]:
    text = " ".join(para).strip()
    para.clear()
    return [("s", s.strip(), where) for s in SENTENCE_END.split(text) if s.strip()]


def page_events(nb: Path) -> list[tuple]:
    """The page as a sequence: ("h", level), ("s", sentence, where), ("el", kind)."""
    cells = json.loads(nb.read_text())["cells"]
    events = []
    for i, cell in enumerate(cells):
        if cell["cell_type"] == "code":
            events += [("el", k) for k in _code_elements(cell)]
            continue
        if cell["cell_type"] != "markdown":
            continue
        where = f"{nb.name} cell {i} (id {cell.get('id', '?')})"
        para: list[str] = []
        for line in "".join(cell["source"]).splitlines():
            m = HEADING.match(line)
            if m or ELEMENT_MD.search(line) or not line.strip():
                events += _sentences(para, where)
                if m:
                    events.append(("h", len(m.group(1))))
                elif line.strip():
                    events.append(("el", "figure"))
            else:
                para.append(line.strip())
        events += _sentences(para, where)
    return events


def broken_promises(events: list[tuple]) -> list[str]:
    problems = []
    level = 99
    for n, ev in enumerate(events):
        if ev[0] == "h":
            level = ev[1]
            continue
        if ev[0] != "s":
            continue
        sentence, where = ev[1], ev[2]
        for kind, pat in POINTERS:
            if not pat.search(sentence):
                continue
            low = sentence.lower()
            below = "below" in low or "further down" in low or "following" in low
            above = "above" in low and not below
            if below:
                scope, section = [], level
                for e in events[n + 1:]:
                    if e[0] == "h" and e[1] <= section:
                        break
                    scope.append(e)
            elif above:
                scope = events[:n]
            else:
                scope = events
            found = [e[1] for e in scope if e[0] == "el" and e[1] in SATISFIES[kind]]
            need = 2 if kind == "player" and TWO.search(sentence) else 1
            if len(found) < need:
                place = "below it in its section" if below else \
                    "above it" if above else "on the page"
                problems.append(f"{where}: {sentence[:160]!r} points to {need} {kind}(s); "
                                f"{len(found)} {place}")
    return problems


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_every_pointing_sentence_has_its_element(nb):
    problems = broken_promises(page_events(nb))
    assert not problems, "\n  ".join(["promises to nothing:"] + problems)


def test_the_check_finds_a_promise_to_nothing():
    """The checker itself: a removed player, a 'first player' with one, a panel above."""
    cell = {"cell_type": "code", "metadata": {"tags": ["remove-cell"]},
            "outputs": [{"data": {"text/html": '<div class="animation">'}}]}
    kept = {"cell_type": "code", "metadata": {},
            "outputs": [{"data": {"text/html": '<div class="animation">'}}]}
    md = lambda s: {"cell_type": "markdown", "source": s}  # noqa: E731

    def run(cells):
        events = []
        for c in cells:
            if c["cell_type"] == "code":
                events += [("el", k) for k in _code_elements(c)]
            else:
                for line in c["source"].splitlines():
                    m = HEADING.match(line)
                    events.append(("h", len(m.group(1))) if m else ("s", line, "t"))
        return broken_promises(events)

    assert run([md("## A\nDrag the player's slider below."), cell, md("## B"), kept])
    assert run([md("## A\nThe first player below steps k."), kept])
    assert not run([md("## A\nThe first player below steps k."), kept, kept])
    assert run([md("## A\nThe panel above shows it."), kept])
    assert not run([md("## A\nThe player below shows it."), kept])


def _built_text(html: str) -> str:
    """A built page as text, with each player, panel and figure as a token in its place."""
    html = re.sub(r"(?s)<(script|style|pre)\b.*?</\1>", " ", html)
    html = re.sub(r'<div class="animation"', " \u27e6player\u27e7 <div", html)
    html = re.sub(r'class="fl-live(?:-widget|-group)?"', lambda m: m.group(0) + " ", html)
    html = re.sub(r'<div [^>]*class="fl-live(?:-widget)?"', " \u27e6panel\u27e7 <div", html)
    # a panel the static page cannot run says so in its place (a note that it needs a
    # kernel, and where its precomputed views are): the reader is told, not promised
    html = re.sub(r'<div [^>]*class="fl-live-unsupported"', " \u27e6panel\u27e7 <div", html)
    html = re.sub(r"<(?:figure|img)\b", " \u27e6figure\u27e7 <img", html)
    html = re.sub(r"<h([1-6])\b", lambda m: f" \u27e6h{m.group(1)}\u27e7 <h", html)
    html = re.sub(r"</p>|<br\s*/?>|</li>|</h[1-6]>", "\n\n", html)
    text = re.sub(r"<[^>]+>", " ", html)
    return re.sub(r"[ \t]+", " ", text)


def built_events(path: Path) -> list[tuple]:
    events = []
    for block in re.split(r"\n\s*\n", _built_text(path.read_text(errors="replace"))):
        for tok in re.split(r"(\u27e6\w+\u27e7)", block):
            m = re.fullmatch(r"\u27e6(\w+)\u27e7", tok)
            if m and m.group(1).startswith("h"):
                events.append(("h", int(m.group(1)[1:])))
            elif m:
                events.append(("el", m.group(1)))
            else:
                for s in SENTENCE_END.split(" ".join(tok.split())):
                    if s.strip():
                        events.append(("s", s.strip(), path.name))
    return events
