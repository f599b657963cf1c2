"""Chapter 5's pages take their verdicts and bounds from glue (issue 19, second reading).

A second reader redid the chapter's derivations and checked its verdict words against the
numbers they rest on. These tests fail on the pages before that reading: each wrong
sentence is gone and its replacement cites the glue of its claim (every glue key a page's
prose uses is glued on that page: tests/test_reasoning_pages.py, for every chapter); and a
glued number printed after "at least" ("at most",
"exceeds") is glued as a bound rounded the safe way, never to nearest.
"""

from __future__ import annotations

import re

import pytest
from test_reasoning_pages import _code
from test_reasoning_pages import _flat_prose as _prose

PAGES = ("ch5-1-realism", "ch5-2-fair-comparison", "ch5-3-safety", "ch5-4-tuning",
         "ch5-5-scale")
BOUND_WORDS = {"at least": ("lower_bound",), "at most": ("upper_bound", "bounded_by"),
               "exceeds": ("upper_bound", "bounded_by")}


@pytest.mark.parametrize("page", PAGES)
def test_a_bound_word_prints_a_bound_rounded_the_safe_way(page):
    code = _code(page)
    wrong = []
    for word, helpers in BOUND_WORDS.items():
        for key in re.findall(re.escape(word) + r"\s+\{glue:text\}`([A-Za-z0-9_.-]+?)[:`]",
                              _prose(page)):
            call = re.compile(r"glue_value\(\s*\"" + re.escape(key) + r"\",\s*(\w+)\(")
            m = call.search(code)
            if m is None or m.group(1) not in helpers:
                wrong.append(f"{word} {key}")
    assert not wrong, f"{page}: bounds glued by nearest rounding: {wrong}"


@pytest.mark.parametrize(("page", "wrong", "replacement"), [
    # a saturated push does not grow, and |S| falls: the ISM's deadlock is released
    ("ch5-3-safety", "the ISM pushes ever harder into the constraints",
     "{glue:md}`ch5-3-ism-drift-word`"),
    ("ch5-3-safety", "the ISM pushes ever harder", "{glue:md}`ch5-3-ism-long-settle`"),
    # the PID at the disc is stalled on the barrier, not winding up
    ("ch5-3-safety", "the integrals of the PID and the ISM wind up while the obstacles hold",
     "{glue:md}`ch5-3-obs-PID-stalled`"),
    ("ch5-3-safety", "all at least 0.15 m", "{glue:md}`ch5-3-obs-verdict`"),
    # the measured peaks grow faster than 1/c alone
    ("ch5-3-safety", "Halving $c$ doubles the cost of every correction;",
     "{glue:md}`ch5-3-ex-c-ratio-with`"),
    # the chain's peaks do not grow from link to link
    ("ch5-5-scale", "In the chain the error *grows* as it travels",
     "{glue:md}`ch5-5-chain-BS-trend`"),
    ("ch5-5-scale", "down all nine followers the *jump*", "{glue:text}`ch5-5-step02-g1"),
    # the thesis' ranking fails in part on its own run
    ("ch5-2-fair-comparison", "PID best on bearing) does not survive",
     "{glue:md}`ch5-2-thesis-ideal-word`"),
    ("ch5-2-fair-comparison", "close to the ISM's", "{glue:text}`ch5-2-mc-tv-PID-ISM"),
    # tuned against thesis gains: paired draws, and the spread as a number
    ("ch5-4-tuning", "the three controllers are close", "{glue:text}`ch5-4-spread-best"),
    ("ch5-4-tuning", "the tuned gains are worse). Noise is where",
     "{glue:md}`ch5-4-mc-pair-BS-ITAE_position`"),
    # delay: halved once, then by another 38 %
    ("ch5-1-realism", "Each period of delay roughly halves",
     "{glue:text}`ch5-1-a-two-delays-drop"),
    ("ch5-1-realism", "The ISM loses by far the most", "{glue:md}`ch5-1-ex-windup-worst`"),
])
def test_wrong_sentence_replaced_by_its_claim(page, wrong, replacement):
    text = _prose(page)
    assert wrong not in text, f"{page} still says {wrong!r}"
    assert replacement in text, f"{page} lacks {replacement!r}"
