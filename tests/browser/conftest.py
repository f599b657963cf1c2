"""Browser tests: fixtures (defined in browser_support.py) and the round-trip summary."""

import json

import pytest
from browser_support import (  # noqa: F401 - fixtures are found by name
    LOOSE_COMPARISONS,
    ROUND_TRIPS,
    TIME_TO_CONTROLS,
    book_server,
    browser,
    calibration,
    fixture_book,
    new_page,
    shared_book_pages,
    voila_server,
)

#: Session fixtures that build a fixture book (jupyter-book, executing its page): the tests
#: that use one run on one worker, which builds it once.
BUILT_FIXTURES = ("fixture_book", "live_fixture_book", "ch3_fixture_book",
                  "keyboard_fixture_book")


@pytest.hookimpl(tryfirst=True)  # before xdist reads the groups
def pytest_collection_modifyitems(items):
    """Every test in this folder is in the browser tier (``make test-fast`` skips it).

    Under ``pytest -n N --dist loadgroup`` (``make browser``) the tests are spread over N
    workers one by one, except where tests share a page: the tests of one Voilà dashboard
    (parameter ``dashboard``), those of one book page in every module that names the
    parameter they share it by (``XDIST_GROUP_PARAM``; module-scoped pages, and the pages
    of ``shared_book_pages``), and the tests of one
    fixture book that a session fixture builds with jupyter-book (``BUILT_FIXTURES``: each
    build executes its page, tens of seconds). Each such set forms one group, run by one
    worker, so the page is loaded, or the book built, once.
    """
    here = __file__.rsplit("/", 1)[0]
    for item in items:
        if str(item.fspath).startswith(here):
            item.add_marker(pytest.mark.browser)
            built = [f for f in BUILT_FIXTURES if f in getattr(item, "fixturenames", ())]
            if built:
                item.add_marker(pytest.mark.xdist_group(f"built-{built[0]}"))
                continue
            spec = getattr(item, "callspec", None)
            if spec is None:
                continue
            if "dashboard" in spec.params:
                name = f"voila-{spec.params['dashboard'].stem}"
                item.add_marker(pytest.mark.xdist_group(name))
                continue
            shared = getattr(item.module, "XDIST_GROUP_PARAM", None)
            if shared and shared in spec.params:
                item.add_marker(pytest.mark.xdist_group(f"page-{spec.params[shared]}"))


class _SharedPagesTogether:
    """Runs the tests of one shared page one after another (see ``pytest_configure``)."""

    @pytest.hookimpl(trylast=True)  # after pytest's own reordering by fixture parameters
    def pytest_collection_modifyitems(self, items):
        """Put the tests of each book page together, in their order, where its first test
        was: every test whose module names ``XDIST_GROUP_PARAM`` by the value of that
        parameter (the page), across modules.

        pytest orders the tests of a module-scoped parameter to share its fixtures, but
        with several parametrised tests in a module its greedy order can interleave them
        (an axe scan of one page, then an image check of the next), and it never brings
        the tests of one page in several modules together (``shared_book_pages``): each
        change of page would load the pages again.
        """
        def key(pair):
            index, item = pair
            spec = getattr(item, "callspec", None)
            shared = getattr(item.module, "XDIST_GROUP_PARAM", None)
            if spec is None or not shared or shared not in spec.params:
                return (index, index)
            return (first.setdefault(spec.params[shared], index), index)

        first: dict[object, int] = {}
        items[:] = [item for _i, item in sorted(enumerate(items), key=key)]


def pytest_configure(config):
    config.pluginmanager.register(_SharedPagesTogether(), "browser-shared-pages")


#: The key under which an xdist worker hands its figures to the controller.
_FIGURES_KEY = "formation_lib_browser_figures"


def pytest_sessionfinish(session):
    """In an xdist worker: hand this worker's figures to the controller, which prints them."""
    out = getattr(session.config, "workeroutput", None)
    if out is not None:
        out[_FIGURES_KEY] = json.dumps({"round_trips": ROUND_TRIPS,
                                        "to_controls": TIME_TO_CONTROLS,
                                        "loose": LOOSE_COMPARISONS})


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """In the xdist controller: collect a finished worker's figures (see above)."""
    figures = json.loads(getattr(node, "workeroutput", {}).get(_FIGURES_KEY, "{}"))
    for name, times in figures.get("round_trips", {}).items():
        ROUND_TRIPS.setdefault(name, []).extend(times)
    TIME_TO_CONTROLS.update(figures.get("to_controls", {}))
    LOOSE_COMPARISONS.extend(figures.get("loose", []))


def pytest_terminal_summary(terminalreporter):
    """Print the Voilà slider round trips and each dashboard's time to its first control
    (figures, not assertions), and every comparison with Python looser than 1e-9."""
    if LOOSE_COMPARISONS:
        terminalreporter.section("Live panels: comparisons looser than 1e-9, with the reason")
        for line in LOOSE_COMPARISONS:
            terminalreporter.write_line(line)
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
