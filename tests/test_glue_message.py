"""``interactive.display`` glues exactly as ``myst_nb.glue(..., display=False)`` does."""

from __future__ import annotations

import pytest

pytest.importorskip("myst_nb")


@pytest.mark.parametrize("value", [1.5, 3, "text"])
def test_glue_message_is_myst_nbs(monkeypatch, value):
    from IPython.core.interactiveshell import InteractiveShell
    from IPython.display import Markdown
    from myst_nb import glue

    from formation_lib.interactive.display import glue_markdown, glue_value

    shell = InteractiveShell.instance()
    seen = []
    monkeypatch.setattr(shell.display_pub, "publish",
                        lambda data, metadata=None, **kw: seen.append((data, metadata)))
    glue_value("key", value)
    glue("key", value, display=False)
    glue_markdown("md", "*x*")
    glue("md", Markdown("*x*"), display=False)
    assert len(seen) == 4
    assert seen[0] == seen[1]
    assert seen[2] == seen[3]
