"""The errata appendix's claim: thesis 4.5.1's separation verdict and the misprinted IAE."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from formation_lib.thesis.data import TABLES
from formation_lib.thesis.errata_claims import (
    ISM_OUTSTANDING_QUOTE,
    claim_ism_outstanding_separation,
)

SEED = Path(__file__).resolve().parents[1].parent / "shared" / "seed"


def test_ism_outstanding_does_not_rest_on_the_misprint():
    cl = claim_ism_outstanding_separation()
    assert cl.corrected_iae == TABLES["4.4"]["ISM"][2]
    assert cl.holds("printed") and cl.holds("corrected")
    assert not cl.rests_on_misprint
    # with the correction the ISM's IAE still beats BS and PID
    iae = cl.values["corrected"]["IAE"]
    assert iae["ISM"] < iae["BS"] < iae["PID"]


def test_verdict_flips_where_the_numbers_say():
    # a table in which the corrected IAE would lose to BS: the verdict rests on the misprint
    tables = {n: dict(rows) for n, rows in TABLES.items()}
    tables["4.4"] = {**tables["4.4"], "ISM": (0.0094, 0.0012, 0.3, 0.0619)}
    cl = claim_ism_outstanding_separation(tables)
    assert cl.holds("printed") and not cl.holds("corrected") and cl.rests_on_misprint
    assert cl.best["corrected"]["IAE"] == "BS"
    with pytest.raises(Exception, match="reading"):
        cl.holds("rounded")


def test_quote_is_verbatim():
    texts = sorted(SEED.glob("*.txt")) if SEED.is_dir() else []
    if not texts:
        pytest.skip("the thesis text is not available")
    flat = " ".join(re.sub(r"\s+", " ", p.read_text(encoding="utf-8")) for p in texts)
    assert ISM_OUTSTANDING_QUOTE.startswith('"') and ISM_OUTSTANDING_QUOTE.endswith('"')
    assert ISM_OUTSTANDING_QUOTE.strip('"') in flat
