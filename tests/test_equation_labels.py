"""Thesis numbers are labelled, the book's own are generated (issue 11, item 15).

The book numbers its own equations, figures and tables (MyST ``{eq}`` / ``{numref}``,
Sphinx ``numfig``) and also cites the thesis' numbers. A reader must never mix the two, so
the prose of chapters 1-5 (markdown cells of ``notebooks/ch*.ipynb`` and the chapter pages
``book/*.md``) and the strings of ``formation_lib.thesis`` that the book prints follow one
rule:

**Rule.** A number written by hand in the text is the thesis' number and says so. Each

* equation-like number in parentheses: ``(3.13)``, ``(3.44, 3.45)``, ``(4.28-4.30)``,
  ``(4.6)``, ``(4.5.1)``;
* ``Table(s)``, ``Figure(s)``, ``Fig.``, ``Eq(s).``, ``equation(s)``, ``section(s)`` or ``§``
  followed by a number ``n.m`` or ``n.m.k``

must be *labelled*: directly preceded by ``thesis``, ``thesis'`` or ``thesis's`` (any case;
optionally ``own`` and one of the words above in between: ``thesis (1.6)``, ``the thesis'
own Table 4.1``, ``(thesis 4.5.1)``, ``thesis section 4.2``), or by the citation
``{cite}`yous2023```, (``({cite}`yous2023`, section 3.2)``), or directly followed by ``of
the thesis`` / ``in the thesis``; or be chained to a labelled number by ``-``, ``–``, ``,``,
``and``, ``or`` or ``to`` (``thesis (3.9)-(3.11)``, ``thesis Tables 4.2 and 4.3``). An
unlabelled chain is reported once, at its head. Verbatim quotations of the thesis (text
between straight double quotes) are exempt.

The book's own numbers are never typed: they come from ``{eq}``, ``{numref}`` (whose ``%s``
is the generated number) or a heading, so a ``{ref}`` whose link text carries a number is
a violation too. Math is skipped except for its ``\\text{...}`` (where labels such as
``\\text{thesis (3.9)}`` live); code spans and fences, other roles, MyST targets and
directive options are skipped; a directive's argument (a table's caption) is prose.

Chapter 4 redraws the thesis' figures and tables in the thesis' order, so there the book's
generated Figure 4.k *is* thesis Figure 4.k (and Tables 4.1-4.5 likewise); the last test
keeps that true, since {numref}`Figure %s <ch4-fig-4-07>` prints the book's number.
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("ch*.ipynb"))
# notation.md explains the two numberings with a bare example number on purpose.
PAGES = sorted(p for p in (ROOT / "book").glob("*.md") if p.name != "notation.md")
THESIS_MODULES = sorted((ROOT / "formation_lib" / "thesis").glob("*.py"))

MASK = "\x00"   # what hidden text becomes: same length, neither space nor word character
MASK_RE = re.escape(MASK)
_NUM = r"\d\.\d{1,2}(?:\.\d{1,2})?[a-z]?"
_WORD = r"(?:Tables?|Figures?|Figs?\.|Eqs?\.|[Ee]quations?|[Ss]ections?|§)"
# A reference: an equation-like number in parentheses (a list such as "(3.44, 3.45)" is
# one reference), a word + number, or (only after a connector) a bare number.
REFERENCE = re.compile(
    rf"\((?P<paren>{_NUM}(?:\s*[,–-]\s*{_NUM})*)\)"
    rf"|(?<!\w)(?P<word>{_WORD})\s+(?P<wnum>{_NUM})\b"
    rf"|(?P<bare>\b{_NUM}\b)")
LABEL = re.compile(
    rf"thesis(?:'s|')?{MASK_RE}*,?\s+(?:own\s+)?(?:{_WORD}\s+)?\(?$", re.I)
FOLLOWING_LABEL = re.compile(r"^,?\s+(?:of|in)\s+(?:the\s+)?thesis\b", re.I)
CONNECTOR = re.compile(r"^\)?\s*(?:-|–|—|,|and|or|to)\s*\(?$")


def _mask(match: re.Match, keep: str | None = None) -> str:
    """``match`` hidden, except the groups of ``keep`` (a regex) inside it, in place."""
    out = [MASK if ch != "\n" else ch for ch in match.group(0)]
    if keep is not None:
        for inner in re.finditer(keep, match.group(0)):
            out[inner.start(1):inner.end(1)] = inner.group(1)
    return "".join(out)


def _without_code_fences(markdown: str) -> str:
    """``markdown`` with fenced code hidden; directive fences (```{note}) keep their body
    and their argument (a caption or a title)."""
    kept, stack = [], []                      # stack of (fence, is_code)
    for line in markdown.split("\n"):
        fence = re.match(r"^\s*(`{3,}|~{3,})(.*)$", line)
        hidden = any(is_code for _, is_code in stack)
        if fence:
            run, info = fence.groups()
            if stack and run[0] == stack[-1][0][0] and len(run) >= len(stack[-1][0]) \
                    and not info.strip():
                stack.pop()
            else:
                directive = info.strip().startswith("{")
                stack.append((run, not directive))
                if directive and not hidden:
                    line = re.sub(r"^\s*(`{3,}|~{3,})\s*\{[^}]*\}", lambda m: _mask(m), line)
                    kept.append(line)
                    continue
            hidden = True
        kept.append(MASK * len(line) if hidden else line)
    return "\n".join(kept)


def _prose(markdown: str) -> str:
    """The text a reader sees, same length as ``markdown``: math (but its \\text{}), code,
    roles other than ``{ref}``'s link text, MyST targets, directive options and
    quotations are masked."""
    text = _without_code_fences(markdown)
    text = re.sub(r"^\s*:[\w-]+:.*$", _mask, text, flags=re.M)    # directive options
    text = re.sub(r"^\([\w-]+\)=\s*$", _mask, text, flags=re.M)   # MyST targets
    in_text = r"\\text\{([^{}]*)\}"
    for math in (r"\$\$.*?\$\$(?:\s*\([\w-]+\))?", r"\\begin\{(\w+\*?)\}.*?\\end\{\1\}",
                 r"(?<!\\)\$[^$]+?(?<!\\)\$"):
        text = re.sub(math, lambda m: _mask(m, in_text), text, flags=re.S)
    # {ref}`text <target>`: the link text is prose; {numref}`Figure %s <t>` is generated.
    text = re.sub(r"\{ref\}`[^`<]*?\s*<[^`]*>`", lambda m: _mask(m, r"`([^`<]*?)\s*<"),
                  text)
    # A citation of the thesis labels what follows it: "({cite}`yous2023`, section 3.2)".
    text = re.sub(r"\{cite(?::\w+)?\}`yous2023`",
                  lambda m: "thesis" + MASK * (len(m.group(0)) - 6), text)
    text = re.sub(r"\{[\w:-]+\}`[^`]*`", _mask, text)                 # other roles
    text = re.sub(r"`[^`]*`", _mask, text)                            # code spans
    return re.sub(r'"[^"]*"', _mask, text)                            # quotations


def unlabelled_spans(text: str) -> list[tuple[int, int]]:
    """(start, end) of each unlabelled thesis-style number in ``text`` (see the rule)."""
    found, previous_end, previous_ok = [], None, False
    for match in REFERENCE.finditer(text):
        chained = (previous_end is not None
                   and CONNECTOR.match(text[previous_end:match.start()]) is not None)
        if match.group("bare") is not None and not chained:
            continue       # a bare number only continues a chain ("Tables 4.2 and 4.3")
        ok = ((chained and previous_ok) or (match.group("bare") is None and (
            LABEL.search(text[max(0, match.start() - 40):match.start()]) is not None
            or FOLLOWING_LABEL.match(text[match.end():]) is not None)))
        if not ok and not chained:         # an unlabelled chain is reported at its head
            found.append((match.start(), match.end()))
        previous_end, previous_ok = match.end(), ok
    return found


def unlabelled(text: str) -> list[str]:
    """Each unlabelled thesis-style number in ``text`` (prose), with some context."""
    return [" ".join(text[max(0, start - 40):end + 10].replace(MASK, " ").split())
            for start, end in unlabelled_spans(text)]


def _markdown_cells(path: Path):
    for index, cell in enumerate(json.loads(path.read_text(encoding="utf-8"))["cells"]):
        if cell["cell_type"] == "markdown":
            yield index, "".join(cell["source"])


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_thesis_numbers_are_labelled(path):
    bad = [f"cell {index}: ...{hit}..." for index, source in _markdown_cells(path)
           for hit in unlabelled(_prose(source))]
    assert not bad, f"{path.name}: unlabelled thesis numbers:\n" + "\n".join(bad)


@pytest.mark.parametrize("path", PAGES, ids=lambda p: p.stem)
def test_page_thesis_numbers_are_labelled(path):
    bad = unlabelled(_prose(path.read_text(encoding="utf-8")))
    assert not bad, f"{path.name}: unlabelled thesis numbers:\n" + "\n".join(bad)


def _printed_strings(path: Path):
    """String literals of a module that are not docstrings (docstrings are API text)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                and id(node) not in docstrings):
            yield node.lineno, node.value


def _verbatim_quotes() -> set[str]:
    """The thesis' sentences the thesis layer quotes verbatim (exempt, like quotations)."""
    from formation_lib import thesis

    quotes = {q.sentence for q in thesis.THESIS_QUOTES.values()}
    return quotes | {sentence for _, sentence in thesis.FIGURE_QUOTES.values()}


@pytest.mark.parametrize("path", THESIS_MODULES, ids=lambda p: p.stem)
def test_thesis_strings_label_thesis_numbers(path):
    quotes = _verbatim_quotes()
    bad = [f"line {line}: ...{hit}..." for line, value in _printed_strings(path)
           if value not in quotes
           for hit in unlabelled(re.sub(r'"[^"]*"', ' "" ', value))]
    assert not bad, f"{path.name}: unlabelled thesis numbers:\n" + "\n".join(bad)


@pytest.mark.parametrize("text", [
    "the ISM of (3.13)-(3.20)", "a line (4.2), a circle", "We use the band of its Table 4.1",
    "{ref}`Figure 4.1 <ch4-fig-4-01>` shows", "velocities (4.5.1): three", "(3.44, 3.45)",
    "three figures (4.28-4.30)", "see § 4.2", "the run of section 4.5.1", "Section 4.3 runs",
    "the thesis reads (3.26) wrongly"])
def test_the_rule_flags_unlabelled_numbers(text):
    assert unlabelled(_prose(text)), text


@pytest.mark.parametrize("text", [
    "thesis (1.6)", "thesis (3.9)-(3.11)", "the thesis' Table 4.1", "thesis Tables 4.2 and 4.3",
    "thesis Figures 4.28-4.30", "(thesis 4.5.1)", "thesis (3.36) to thesis (3.44)",
    "{numref}`Figure %s <ch4-fig-4-01>`", 'The thesis says "along (2.2) and (2.3)"',
    r"$$\text{thesis (3.9)}: \dot s = -K$$", "with $f(1.5)$ and 0.66 %", "{eq}`ch1-front`",
    "the thesis' own Table 4.1", "thesis\n(3.38)", "Section 4.3 of the thesis runs",
    "({cite}`yous2023`, section 3.2)", "{numref}`ch4-6-table-chatter`"])
def test_the_rule_accepts_labelled_or_generated_numbers(text):
    assert not unlabelled(_prose(text)), text


def _chapter_files(caption: str) -> list[Path]:
    """The pages of one part of ``_toc.yml``, in the book's order."""
    toc = (ROOT / "_toc.yml").read_text(encoding="utf-8")
    part = toc.split(f"caption: {caption}\n", 1)[1].split("- caption:", 1)[0]
    files = re.findall(r"file: (\S+)", part)
    return [ROOT / (f + ".ipynb") if (ROOT / (f + ".ipynb")).exists() else ROOT / (f + ".md")
            for f in files]


def _numbered(path: Path, kinds: tuple[str, ...]) -> list[str]:
    """Names of the captioned, named ``kinds`` directives of a page, in order (what Sphinx'
    numfig numbers: a figure or table node with an id and a caption)."""
    sources = ([s for _, s in _markdown_cells(path)] if path.suffix == ".ipynb"
               else [path.read_text(encoding="utf-8")])
    names = []
    for source in sources:
        for m in re.finditer(r"^(`{3,}|:{3,})\{(?P<kind>[\w:-]+)\}(?P<arg>[^\n]*)\n"
                             r"(?P<opts>(?::[^\n]*\n)*)(?P<body>.*?)^\1\s*$",
                             source, flags=re.M | re.S):
            if m.group("kind") not in kinds:
                continue
            name = re.search(r"^:name:\s*(\S+)", m.group("opts"), flags=re.M)
            caption = m.group("arg").strip() if m.group("kind") == "table" else \
                m.group("body").strip()
            if name and caption:
                names.append(name.group(1))
    return names


def test_chapter_4_numbers_its_figures_and_tables_as_the_thesis():
    """Chapter 4 shows thesis Figure 4.k as the book's Figure 4.k ({numref}`Figure %s <...>`
    prints the book's number), and thesis Tables 4.1-4.5 as its first five tables: the two
    numberings coincide there by construction, and this keeps them so. The book's own
    figures may follow the thesis' last."""
    from formation_lib.thesis.data import FIGURES, TABLE_CAPTIONS
    pages = _chapter_files("Results")
    assert pages[0].name == "ch4-results.md" and len(pages) > 1
    figures = [n for p in pages for n in _numbered(p, ("figure", "glue:figure", "glue"))]
    tables = [n for p in pages for n in _numbered(p, ("table", "list-table", "csv-table"))]
    # The thesis' figures come first and in order; the book's own figures (the discussion
    # pages') follow them, so they take numbers after the thesis' last and rename none.
    thesis_figures = figures[:len(FIGURES)]
    assert [int(n[-2:]) for n in thesis_figures] == sorted(FIGURES), figures
    assert all(re.search(r"fig-4-\d\d$", n) for n in thesis_figures), figures
    assert not any(re.search(r"fig-4-\d\d$", n) for n in figures[len(FIGURES):]), figures
    thesis_tables = [n for n in tables if re.search(r"table-4-\d$", n)]
    assert tables[:len(TABLE_CAPTIONS)] == thesis_tables, tables
    assert [f"4.{n[-1]}" for n in thesis_tables] == list(TABLE_CAPTIONS), thesis_tables
