"""The pages on thesis sections 4.2-4.5 take their verdicts from glue (issue 19, second read).

A second reader redid each page's readings against the thesis; the sentences found
wrong or typed are gone, the sentences that replace them reference the glue of their
claim (:mod:`formation_lib.thesis.ch4_claims`); that every glue key a page's prose uses is
glued by one of its own code cells is tested for every chapter in test_reasoning_pages.py.
These tests fail on the earlier pages.
"""

from __future__ import annotations

import pytest
from test_reasoning_pages import _prose
from test_typed_numbers import tool

PAGES = ("ch4-2-line", "ch4-3-circle", "ch4-4-figure-eight", "ch4-5-1-fixed",
         "ch4-5-2-variable")


@pytest.mark.parametrize(("page", "wrong", "replacement"), [
    # typed claim counts: the count sentence comes from the verdicts
    ("ch4-2-line", "Both claims hold. The peaks", "{glue:md}`ch4-line-ism-count`"),
    ("ch4-2-line", "Neither claim holds here", "{glue:md}`ch4-line-pid-count`"),
    ("ch4-3-circle", "None of the three holds.", "{glue:md}`ch4-circle-pid-count`"),
    # "smoothest": the BS's linear speed peaks higher than the ISM's on the line
    ("ch4-2-line", "fastest and smoothest of the three", "{glue:md}`ch4-line-bs-first`"),
    # "large k_p damps them quickly": past the real roots, k_p slows the PID again
    ("ch4-2-line", "large $k_p$ damps them quickly", "lengthens it again"),
    # the scrub players are removed from the static page: the live panel stands in
    ("ch4-3-circle", "### Without a kernel: scrub", "On the ISM tab of the panel above"),
    ("ch4-4-figure-eight", "in the scrub below.", "{glue:text}`ch4-eight-sgn-burst`"),
    ("ch4-3-circle", "lower $k$ below about\n4.5", "{glue:text}`ch4-circle-k-star:.2f`"),
    # the faster figure-eight: the needed gain, not faster leaders, grows down the chain
    ("ch4-4-figure-eight", "each follower's leader is faster than the one before",
     "{glue:text}`ch4-eight-p10-share-F4:.0f`"),
    ("ch4-4-figure-eight", "never drifts on the figure-eight", "does not drift"),
    # ch4-5-1: ratios and verdicts from the tables
    ("ch4-5-1-fixed", "about\nhalf the leader's", "{glue:text}`ch4-5-1-v-ratio:.2f`"),
    ("ch4-5-1-fixed", "The order of the thesis, PID last, is the same.",
     "{glue:md}`ch4-5-1-pid-last`"),
    ("ch4-5-1-fixed", "two to three times as fast", "{glue:text}`ch4-5-1-t41-bs-fast-max:.1f`"),
    ("ch4-5-1-fixed", "the fastest follower is the ISM, not the BS",
     "{glue:md}`ch4-5-1-fastest`"),
    ("ch4-5-1-fixed", "but not on ISE.", "{glue:md}`ch4-5-1-pid-h-disagree`"),
    ("ch4-5-1-fixed", "explains those four rows", "explains most of the 4.5.1 rows"),
    ("ch4-5-1-fixed", "$\\ln(9.9/2.6)/\\lambda \\approx 1.3$ s",
     "{glue:text}`ch4-5-1-band-cost-ISM:.2f`"),
    ("ch4-5-1-fixed", "With $\\varphi_d = 120°$ it drives at half",
     "{glue:text}`ch4-5-1-match-deg-0:.1f`"),
    # ch4-5-2: the S path's weight, the rescaled PID, the horizon, the thesis' PID rows
    ("ch4-5-2-variable", "the indices are dominated by the\nfirst second",
     "{glue:md}`ch4-5-2-late-rows`"),
    ("ch4-5-2-variable", "fits neither law", "{glue:md}`ch4-5-2-pid-fits`"),
    ("ch4-5-2-variable", "so their indices do not depend\non the horizon",
     "{glue:md}`ch4-5-2-hor-changes-ISM`"),
    ("ch4-5-2-variable", "differ by factors of\ntwo to six",
     "{glue:text}`ch4-5-2-thesis-pid-spread-max:.1f`"),
    ("ch4-5-2-variable", "(2.23 rad)", "{glue:text}`ch4-5-2-start-bearing:.4f`"),
    ("ch4-5-2-variable", "Our ISM keeps the\nbearing best", "{glue:text}`ch4-5-2-wins-head_ism`"),
    ("ch4-5-2-variable", "(under 1 s, as printed)", "{glue:md}`ch4-5-2-bs-word`"),
])
def test_wrong_sentence_replaced_by_its_claim(page, wrong, replacement):
    prose = _prose(page)
    assert wrong not in prose
    assert replacement in prose


# The caption check of these pages is tests/test_captions_state_results.py (chapters 1-5).


def test_the_scanner_reads_a_label_range_as_labels_but_not_a_result_after_a_label():
    for text, typed in (("thesis Figures 4.28-4.30 show it", 0),
                        ("thesis Tables 4.2 and 4.3 agree", 0),
                        ("thesis Figure 4.3 and 0.38 m", 1)):
        assert len(tool.typed_in(tool.prose(text), set())) == typed, text
