"""Chapter 5's explorer twins on the built book, in Chromium (issue 22, item 2).

Section 5.1's realism and section 5.3's safety explorers: every slider to both ends
(keyboard Home and End), every choice and checkbox state taken. After each move the
widget redrew, its numbers changed, and they equal ``formation_lib``'s on the scenario
the page reports in ``data-spec`` (``montecarlo.result_metrics``, as
tests/test_live_twins.py compares them under Node: ``max(1e-9, 100 * spread)``
relative, ``spread`` being how far Python's own number moves when the start moves by
1e-15 m); a run Python stops is one the page reports as stopped; the scenario is the
one ``_twins_internal`` builds for the page's ``data-values``; the safety explorer's closest
approach equals Python's likewise (its spread over one 1e-15 m probe per follower and sign:
a sampled run with the filter on is chaotic). Sections 5.2 and 5.4 (the Monte Carlo and the
tuning): Run, the progress bar and Cancel work, and the medians and best score shown are
Python's on the page's settings and gains. No console error, no request off the machine.
"""

from __future__ import annotations

import json
import math
import sys

import pytest
from browser_support import LOOSE_COMPARISONS, ROOT

from formation_lib.resolution import unstable_sampled_message
from formation_lib.scenario import scenario_from_dict
from formation_lib.studies import _twins_internal as lt

sys.path.insert(0, str(ROOT / "tests"))
from test_live_twins import KEYS, PROBE, SENSITIVITY_FACTOR, TOL, python_metrics  # noqa: E402

sys.path.pop(0)

PAGE = "notebooks/ch5-1-realism.html"


def _quantities(w) -> dict:
    return {q.get_attribute("data-quantity"): json.loads(q.get_attribute("data-value"))
            for q in w.locator("[data-quantity]").all()}


def _ran(w, where: str, build) -> tuple[dict, dict]:
    """The page's values and scenario, its scenario being the one ``build(values)`` makes."""
    values = json.loads(w.get_attribute("data-values"))
    spec = json.loads(w.get_attribute("data-spec"))
    assert scenario_from_dict(spec).to_dict() == build(values), \
        f"{where}: the page ran another scenario than Python builds for its values"
    return values, spec


def _stops_alike(w, where: str, msg: str) -> None:
    """The page reports a stopped run exactly when Python's stops."""
    state = w.get_attribute("data-state")
    assert (state == "error") == bool(msg), f"{where}: page {state}, Python {msg or 'completes'}"


def _check(w, where: str) -> None:
    _, spec = _ran(w, where, lambda values: lt.realism_dict(**values))
    py, msg = python_metrics(spec)
    _stops_alike(w, where, msg)
    # Python's caveat for a sampled layer beyond its limit, word for word, and marked as one
    caveat = unstable_sampled_message(scenario_from_dict(spec))
    status = w.locator(".fl-live-status")
    line, classes = status.text_content(), status.get_attribute("class").split()
    if caveat is None:
        assert "caveat" not in line and "fl-live-warn" not in classes, f"{where}: {line}"
    else:
        assert line.endswith(f"caveat: {caveat}"), f"{where}: {line!r} lacks {caveat!r}"
        assert msg or "fl-live-warn" in classes, f"{where}: {classes}"
    q = _quantities(w)
    if py is None:
        assert not q, where
        return
    # Every tolerance below is at least TOL: a page that agrees to TOL passes, and the probe
    # run (a second simulation) is needed only where it does not (the same verdict).
    if all(math.isclose(q[k], py[k], rel_tol=TOL, abs_tol=1e-12) for k in KEYS):
        return
    probe = json.loads(json.dumps(spec))
    pose = probe["followers"][0]["pose"]
    probe["followers"][0]["pose"] = [pose[0] + PROBE, pose[1], pose[2]]
    moved, _ = python_metrics(probe)
    if moved is None:
        LOOSE_COMPARISONS.append(f"{where}: not compared (Python's probe run stopped)")
        return
    for k in KEYS:
        spread = abs(moved[k] - py[k]) / max(abs(py[k]), 1e-300)
        tol = max(TOL, SENSITIVITY_FACTOR * spread)
        assert math.isclose(q[k], py[k], rel_tol=tol, abs_tol=1e-12), \
            f"{where}: {k} shown {q[k]!r}, Python {py[k]!r} (tolerance {tol:.2g})"


def _wait(page, w, after: int, what: str) -> None:
    try:
        page.wait_for_function(f"(el) => Number(el.dataset.renders || 0) > {after} "
                               "&& el.flLive.idle()", arg=w.element_handle(), timeout=60_000)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"no redraw within 60 s after {what}") from exc


def _open(book_server, new_page, path: str, widget: str, ready: str):
    """The page at ``path``, its one ``widget`` scrolled in and ``ready`` (a JS predicate)."""
    page, probe = new_page()
    page.goto(book_server + path, wait_until="load")
    w = page.locator(f".fl-live-widget[data-widget={widget}]")
    assert w.count() == 1, f"{path}: no {widget} widget"
    w.scroll_into_view_if_needed()
    page.wait_for_function(f"(el) => {ready}", arg=w.element_handle(), timeout=60_000)
    return page, probe, w


#: A widget that ran on its own (it runs on every change), and one that waits for Run.
DRAWN, WAITING = "Number(el.dataset.renders || 0) >= 1", "el.flLive && el.dataset.state === 'idle'"


def _cancel_then_run(page, w) -> None:
    """Cancel stops a run and the page says so; a new Run then completes."""
    n = int(w.get_attribute("data-renders"))
    w.locator("button[name=run]").click()
    w.locator("button[name=cancel]").click()
    _wait(page, w, n, "Cancel")
    assert w.get_attribute("data-state") == "cancelled"
    n = int(w.get_attribute("data-renders"))
    w.locator("button[name=run]").click()
    _wait(page, w, n, "Run after Cancel")
    assert w.get_attribute("data-state") == "ok"


def _check_safety(w, where: str) -> None:
    import numpy as np
    from test_live_twins import _safety_python, closest_spread, python_safety, safety_probes

    values, spec = _ran(w, where, lambda values: _safety_python(
        {k: v for k, v in values.items() if k != "alpha"}))
    assert values["alpha"] == 10.0 ** values["log10_alpha"]
    r, msg = python_safety(spec)
    _stops_alike(w, where, msg)
    q = _quantities(w)
    if r is None or len(r.t) == 0:
        assert not q, where
        return
    closest = float(np.min(r.min_distance))
    # The tolerance below is at least TOL * closest: a page that agrees to that passes, and
    # the probe runs (two per follower) are needed only where it does not (the same verdict).
    if abs(q["closest"] - closest) <= TOL * closest:
        return
    probes = safety_probes(spec)
    spread = closest_spread(r, probes)
    if math.isinf(spread):
        LOOSE_COMPARISONS.append(f"{where}: closest approach not compared (a probe run of "
                                 "Python's stopped)")
        return
    # The usual rule, max(1e-9, 100 * spread), with the spread over one probe per follower and
    # sign: a sampled controller with the filter on is chaotic (Python's own closest approach
    # spans centimetres under 1e-15 m probes), and tests/test_live_twins.py compares those
    # runs' commands sample by sample over the part Python reproduces.
    tol = max(TOL * closest, SENSITIVITY_FACTOR * spread)
    if SENSITIVITY_FACTOR * spread > TOL * closest:
        LOOSE_COMPARISONS.append(f"{where}: closest approach compared at {tol:.2g} m (Python's "
                                 f"own moves {spread:.2g} m under 1e-15 m probes): shown "
                                 f"{q['closest']!r}, Python {closest!r}")
    assert abs(q["closest"] - closest) <= tol, \
        (f"{where}: closest approach shown {q['closest']!r}, Python {closest!r} "
         f"(tolerance {tol:.2g})")


def exercise(page, w, check, min_moves: int) -> None:
    """Every control of widget ``w`` to its ends (each choice, each checkbox state), and
    back to its own value, each move checked by ``check``."""
    model = json.loads(w.get_attribute("data-model"))
    moves = 0
    for c in model["controls"]:
        control = w.locator(f"[name='{c['key']}']")
        control.scroll_into_view_if_needed()
        if c["kind"] == "float":
            box = control.bounding_box()
            assert box["height"] >= 44, f"{c['key']}: {box['height']} px tall"
            targets = [(k, x) for k, x in (("Home", c["min"]), ("End", c["max"]))
                       if x != c["value"]]
        elif c["kind"] == "bool":
            targets = [("click", None)]
        else:
            targets = [(o, None) for o in c["options"] if o != c["value"]]
        for key, want in targets + [(None, None)]:
            n = int(w.get_attribute("data-renders"))
            before = (_quantities(w), w.get_attribute("data-spec"),
                      w.get_attribute("data-samples"))
            if key is None:
                page.evaluate("([el, k, v]) => el.flLive.set(k, v)",
                              [w.element_handle(), c["key"], c["value"]])
            elif c["kind"] == "float":
                control.focus()
                page.keyboard.press(key)
                assert float(control.input_value()) == pytest.approx(want)
            elif c["kind"] == "bool":
                control.click()
            else:
                control.select_option(key)
            where = f"{c['key']} -> {key or c['value']}"
            _wait(page, w, n, where)
            if key is not None:
                moves += 1
                if w.get_attribute("data-spec") != before[1]:
                    # another scenario: another run, so its numbers or its length changed
                    assert (_quantities(w), w.get_attribute("data-samples")) != \
                        (before[0], before[2]), f"{where}: the numbers did not change"
            check(w, where)
    assert moves >= min_moves, moves


def _check_scale(w, where: str) -> None:
    import numpy as np
    from test_live_twins import python_scale

    _, spec = _ran(w, where, lambda values: lt.scale_dict(**{**values, "n": int(values["n"])}))
    peaks, closest, msg = python_scale(spec)
    _stops_alike(w, where, msg)
    if peaks is None:
        return
    probe = json.loads(json.dumps(spec))
    for f in probe["followers"]:
        f["pose"] = [f["pose"][0] + PROBE, f["pose"][1], f["pose"][2]]
    mp, mc_, _ = python_scale(probe)
    if mp is None:
        LOOSE_COMPARISONS.append(f"{where}: not compared (Python's probe run stopped)")
        return
    spread = max(float(np.max(np.abs(mp - peaks) / np.abs(peaks))),
                 abs(mc_ - closest) / abs(closest))
    tol = max(TOL, SENSITIVITY_FACTOR * spread)
    q = _quantities(w)
    for k, want in (("closest", closest), ("peak_first", peaks[0]), ("peak_last", peaks[-1])):
        assert math.isclose(q[k], want, rel_tol=tol, abs_tol=1e-12), \
            f"{where}: {k} shown {q[k]!r}, Python {want!r} (tolerance {tol:.2g})"


#: The explorers that run on every change: (page, widget, check of one state, fewest moves).
EXPLORERS = [
    (PAGE, "realism", _check, 12),
    ("notebooks/ch5-3-safety.html", "safety", _check_safety, 10),
    ("notebooks/ch5-5-scale.html", "scale", _check_scale, 8),
]


@pytest.mark.parametrize(("path", "widget", "check", "min_moves"), EXPLORERS,
                         ids=[e[1] for e in EXPLORERS])
def test_explorer_twin_live_and_equal_to_python(book_server, new_page, path, widget, check,
                                                min_moves):
    page, probe, w = _open(book_server, new_page, path, widget, DRAWN)
    check(w, "initial")
    exercise(page, w, check, min_moves)
    assert not probe.problems(), probe.problems()


def test_tuning_twin_runs_cancels_and_equals_python(book_server, new_page):
    """Section 5.4's tuning explorer: Run fills the progress bar and shows the best gains;
    Python re-scores them (TuningProblem.evaluate_gains) to the shown J at the usual rule;
    the ISM's guarantee verdict is tuning.ism_guarantee's; Cancel stops a run, and Run
    after it finishes again. No console error, no request off the machine."""
    from test_live_twins import _tuning_cost, _tuning_tolerance

    from formation_lib.studies import tuning as tu

    page, probe, w = _open(book_server, new_page, "notebooks/ch5-4-tuning.html", "tuning",
                           WAITING)
    for controller in ("ISM", "PID"):
        w.locator("select[name=controller]").select_option(controller)
        n = int(w.get_attribute("data-renders") or 0)
        w.locator("button[name=run]").click()
        assert w.get_attribute("data-state") == "busy"
        assert w.locator("button[name=cancel]").is_enabled()
        _wait(page, w, n, f"Run ({controller})")
        assert w.get_attribute("data-state") == "ok", w.locator(".fl-live-status").inner_text()
        bar = w.locator("progress[name=progress]")
        assert bar.get_attribute("value") == bar.get_attribute("max")
        values = json.loads(w.get_attribute("data-values"))
        gains = json.loads(w.get_attribute("data-gains"))
        spec = json.loads(w.get_attribute("data-spec"))
        assert values["controller"] == controller
        assert scenario_from_dict(spec).to_dict() == lt.tuning_spec(controller, gains)
        q = _quantities(w)
        py = _tuning_cost(controller, gains, values["effort"], values["weight"])
        tol = _tuning_tolerance(controller, gains, values["effort"], values["weight"], py)
        assert math.isclose(q["cost"], py, rel_tol=tol), \
            f"{controller}: J shown {q['cost']!r}, Python {py!r} (tolerance {tol:.2g})"
        assert q["cost"] <= q["thesis_cost"]
        if controller == "ISM":
            g = tu.ism_guarantee(gains, lt.tuning_problem("ISM").base, "ISM")
            assert tuple(json.loads(w.get_attribute("data-failed"))) == g.failed
    # Cancel: the run stops, the page says so, and a new Run completes
    _cancel_then_run(page, w)
    assert not probe.problems(), probe.problems()


def test_comparison_twin_runs_cancels_and_equals_python(book_server, new_page):
    """Section 5.2's Monte Carlo: Run fills the progress bar; the medians shown (and every
    run's numbers) equal comparison_study's on the page's settings at the usual rule (two
    probes 1e-15 m off); Cancel stops a run and Run completes after it."""
    from test_live_twins import COMPARISON_METRICS, _comparison_python

    page, probe, w = _open(book_server, new_page, "notebooks/ch5-2-fair-comparison.html",
                           "comparison", WAITING)
    page.evaluate("([el, k, v]) => el.flLive.set(k, v)", [w.element_handle(), "seed", 4])
    n = int(w.get_attribute("data-renders") or 0)
    w.locator("button[name=run]").click()
    assert w.get_attribute("data-state") == "busy"
    _wait(page, w, n, "Run")
    assert w.get_attribute("data-state") == "ok", w.locator(".fl-live-status").inner_text()
    bar = w.locator("progress[name=progress]")
    assert bar.get_attribute("value") == bar.get_attribute("max") == str(lt.COMPARISON_RUNS)
    values = json.loads(w.get_attribute("data-values"))
    assert values["seed"] == 4
    res = _comparison_python(values)
    moved = [_comparison_python(values, p) for p in (1e-15, -1e-15)]
    want, alt = res.summary(COMPARISON_METRICS), [m.summary(COMPARISON_METRICS) for m in moved]
    q = _quantities(w)
    for name in res.followers:
        assert q[f"{name}/stopped"] == res.failures()[name]
        for k in COMPARISON_METRICS:
            spread = max(abs(a[name][k] - want[name][k]) / abs(want[name][k]) for a in alt)
            tol = max(TOL, SENSITIVITY_FACTOR * spread)
            assert math.isclose(q[f"{name}/{k}"], want[name][k], rel_tol=tol), \
                f"{name} {k}: shown {q[f'{name}/{k}']!r}, Python {want[name][k]!r} ({tol:.2g})"
            if tol > TOL:
                LOOSE_COMPARISONS.append(f"ch5-2 {name} median {k}: compared at {tol:.2g} "
                                         "(a chaotic sampled run: Python's own moves)")
    _cancel_then_run(page, w)
    assert not probe.problems(), probe.problems()
