"""Browser tests: fixtures (defined in browser_support.py) and the round-trip summary."""

from browser_support import (  # noqa: F401 - fixtures are found by name
    ROUND_TRIPS,
    TIME_TO_CONTROLS,
    book_server,
    browser,
    calibration,
    fixture_book,
    new_page,
    voila_server,
)


def pytest_collection_modifyitems(items):
    """Every test in this folder is in the browser tier (``make test-fast`` skips it)."""
    import pytest

    here = __file__.rsplit("/", 1)[0]
    for item in items:
        if str(item.fspath).startswith(here):
            item.add_marker(pytest.mark.browser)


def pytest_terminal_summary(terminalreporter):
    """Print the Voilà slider round trips and each dashboard's time to its first control
    (figures, not assertions)."""
    if TIME_TO_CONTROLS:
        terminalreporter.section("Voila dashboards: first byte -> first control")
        for name, seconds in sorted(TIME_TO_CONTROLS.items(), key=lambda kv: -kv[1]):
            terminalreporter.write_line(f"{name}: {seconds:.1f} s")
    if not ROUND_TRIPS:
        return
    terminalreporter.section("Voila slider round trips (value set -> figure and table redrawn)")
    for name, times in ROUND_TRIPS.items():
        ms = sorted(1000.0 * t for t in times)
        p50 = ms[len(ms) // 2]
        terminalreporter.write_line(f"{name}: n={len(ms)} p50={p50:.0f} ms "
                                    f"min={ms[0]:.0f} ms max={ms[-1]:.0f} ms")
