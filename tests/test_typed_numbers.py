"""Numbers typed into the chapters' prose: only declared inputs, or a shrinking ledger.

Every quantitative sentence takes its value from glue or a tested claim; only the inputs
a page states (gains, c, the scenario's numbers, study parameters) may be typed.
``tools/typed_numbers.py`` finds the rest. The ones not yet replaced by glue are listed,
page by page, in ``tests/data/typed_numbers.json``: this test fails on a typed number that
is not in that ledger (a new one), and on a ledger entry no longer on its page (remove it:
``python tools/typed_numbers.py --write``), so the ledger can only shrink.
"""

from __future__ import annotations

import importlib.util
import json
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _tool():
    spec = importlib.util.spec_from_file_location("typed_numbers",
                                                  ROOT / "tools" / "typed_numbers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tool = _tool()


def test_no_new_typed_number_and_the_ledger_only_shrinks():
    found = tool.scan()
    ledger = json.loads(tool.LEDGER.read_text(encoding="utf-8"))
    new, gone = [], []
    for nb in sorted(set(found) | set(ledger)):
        have, known = Counter(found.get(nb, [])), Counter(ledger.get(nb, []))
        new += [f"{nb}: {c}" for c in (have - known).elements()]
        gone += [f"{nb}: {c}" for c in (known - have).elements()]
    total = sum(len(v) for v in found.values())
    print(f"typed numbers left in the chapters' prose: {total}")
    assert not new, ("numbers typed into prose that are neither declared inputs nor glued "
                     "(glue them, or compute them in a tested claim):\n  " + "\n  ".join(new))
    assert not gone, ("ledger entries no longer on their page (run `python "
                      "tools/typed_numbers.py --write`):\n  " + "\n  ".join(gone))


def test_the_scanner_tells_inputs_labels_and_results_apart():
    inputs = {0.1, 2.0, 7.0}
    text = tool.prose("With $c = 0.1$ m and $k = 7$ (thesis 4.5.1, Table 4.2, Figure 4.29) "
                      "the error falls to 0.38 m, ten times less, in "
                      "{glue:text}`key:.2f` s; see (3.34) and ``code 9.99``.\n$$x = 5.5$$")
    typed = [m.group() for m in tool._NUMBER.finditer(text)
             if not tool._SECTION.match(m.group()) and not tool._matches(m.group(), inputs)]
    assert "0.38" in typed and "5.5" not in typed and "9.99" not in typed
    assert not tool._matches("0.38", inputs) and tool._matches("0.10", inputs)
    assert tool._WORDS.search("ten times less") and not tool._WORDS.search("two robots")
