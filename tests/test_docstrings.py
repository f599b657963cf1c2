"""Every argument documented: the public functions' numpydoc ``Parameters`` sections.

In the style of python-control's ``control/tests/docstrings_test.py``: walk the public API
(each public module's ``__all__``, and the methods its classes define), read each
signature, and compare it with the docstring. Two rules:

* a ``Parameters`` section documents exactly the signature: every parameter it names
  exists, and every parameter of the signature is named (``*args``, ``**kwargs``
  included), for every public function that has one;
* at least :data:`BAR` of the public functions and methods with two or more parameters
  have a complete section, where a parameter that is a number or an array also states its
  unit (``(m)``, ``(rad/s)``, ``in m/s``) or says it has none (``dimensionless``,
  ``relative``, ...).

The failure message names every function that is missing something, and what.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import warnings

import pytest

import formation_lib

#: the share of public functions with >= 2 parameters whose parameters are all documented
BAR = 0.90
#: command-line entry points: their parameters are argparse's, documented by --help
SKIP_MODULES = {"formation_lib.__main__", "formation_lib.cli"}

_UNIT = re.compile(
    r"\((?=[^()]*(?<![\w/^])(?:m|s|rad|Hz|deg|kg|N|J|W|m/s|rad/s|1/s|1/s\^2|m/s\^2|"
    r"rad/s\^2|m\^2|rad\^2|s\^2|m/\(s rad\)|m s|1/m|1/m\^2|bytes|inch|inches)(?![\w^]))[^()]*\)"
    r"|\bin (?:m|s|rad|Hz|m/s|rad/s|1/s)\b"
    r"|dimensionless|unitless|\bown units?\b|\brelative\b|\bfraction\b|\bratio\b"
    r"|\bper cent\b|%|\bcount\b",
    re.I)
_NUMERIC = re.compile(r"\b(float|array_like|ndarray|array)\b")


def _public_modules() -> list[str]:
    names = ["formation_lib"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for info in pkgutil.walk_packages(formation_lib.__path__, "formation_lib."):
            if any(part.startswith("_") for part in info.name.split(".")[1:]):
                continue
            if info.name not in SKIP_MODULES:
                names.append(info.name)
    return names


def _api(classes: bool = False) -> list[tuple[str, object]]:
    """(qualified name, function) for every public function and method, once each; with
    ``classes``, the public classes instead (their constructors)."""
    seen: dict[int, tuple[str, object]] = {}

    def add(qualname: str, func) -> None:
        if inspect.isfunction(func):
            seen.setdefault(id(func), (qualname, func))

    for modname in _public_modules():
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            home = getattr(obj, "__module__", "") or ""
            if inspect.ismodule(obj) or not home.startswith("formation_lib"):
                continue
            if inspect.isfunction(obj):
                add(f"{home}.{obj.__qualname__}", obj)
            elif inspect.isclass(obj) and classes:
                seen.setdefault(id(obj), (f"{home}.{obj.__qualname__}", obj))
            elif inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if isinstance(member, (staticmethod, classmethod)):
                        member = member.__func__
                    add(f"{home}.{obj.__qualname__}.{attr}", member)
    return sorted(seen.values(), key=lambda item: item[0])


def _parameters(func) -> dict[str, str]:
    """Signature parameters (without self, cls) -> the name the docstring must use."""
    out = {}
    for name, par in inspect.signature(func).parameters.items():
        if name in ("self", "cls"):
            continue
        out[name] = {par.VAR_POSITIONAL: f"*{name}",
                     par.VAR_KEYWORD: f"**{name}"}.get(par.kind, name)
    return out


def _documented(doc: str) -> dict[str, str] | None:
    """``{name: its type line and description}`` of a numpydoc Parameters section."""
    m = re.search(r"^Parameters\n-{3,}\n(.*?)(?=^\S[^\n]*\n-{3,}\n|\Z)", doc, re.M | re.S)
    if m is None:
        return None
    out: dict[str, str] = {}
    current: list[str] = []
    for line in m.group(1).splitlines():
        head = re.match(r"^(\*{0,2}[A-Za-z_][\w, *]*?)(?: : (.*))?$", line)
        if head and not line.startswith(" "):
            current = [head.group(2) or ""]
            for name in head.group(1).split(","):
                out[name.strip()] = current  # type: ignore[assignment]
        elif current:
            current.append(line)
    return {name: "\n".join(text) for name, text in out.items()}


def _problems(func) -> tuple[list[str], list[str]]:
    """(mismatches between section and signature, parameters missing a unit)."""
    params = _parameters(func)
    documented = _documented(inspect.getdoc(func) or "")
    if documented is None:
        return [f"no Parameters section for {', '.join(params.values())}"], []
    spelled = {n.lstrip("*") for n in documented}
    wrong = [f"documents {n!r}, which is not a parameter" for n in documented
             if n.lstrip("*") not in params]
    wrong += [f"does not document {p!r}" for n, p in params.items() if n not in spelled]
    no_unit = []
    for name, text in documented.items():
        typeline = text.splitlines()[0] if text else ""
        if _NUMERIC.search(typeline) and not _UNIT.search(text):
            no_unit.append(name)
    return wrong, no_unit


API = _api()
CLASSES = [(q, c) for q, c in _api(classes=True)
           if inspect.isclass(c) and _documented(inspect.getdoc(c) or "")]
IN_SCOPE = [(q, f) for q, f in API if len(_parameters(f)) >= 2]


def test_the_api_is_found():
    names = {q for q, _ in API}
    assert "formation_lib.simulator.simulate" in names
    assert "formation_lib.scenario.Scenario.with_follower" in names
    assert len(IN_SCOPE) > 100


@pytest.mark.parametrize("qualname, func", [(q, f) for q, f in API
                                            if _documented(inspect.getdoc(f) or "")],
                         ids=lambda x: x if isinstance(x, str) else "")
def test_a_parameters_section_matches_the_signature(qualname, func):
    wrong, _ = _problems(func)
    assert not wrong, f"{qualname}: {'; '.join(wrong)}"


@pytest.mark.parametrize("qualname, cls", CLASSES, ids=lambda x: x if isinstance(x, str) else "")
def test_a_class_parameters_section_matches_its_constructor(qualname, cls):
    wrong, no_unit = _problems(cls)
    assert not wrong, f"{qualname}: {'; '.join(wrong)}"
    assert not no_unit, f"{qualname}: no unit for {', '.join(no_unit)}"


def test_parameters_are_documented_with_units():
    missing = []
    for qualname, func in IN_SCOPE:
        wrong, no_unit = _problems(func)
        if wrong or no_unit:
            missing.append(f"{qualname}: " + "; ".join(
                wrong + [f"no unit for {', '.join(no_unit)}"] * bool(no_unit)))
    share = 1 - len(missing) / len(IN_SCOPE)
    assert share >= BAR, (f"{share:.0%} of {len(IN_SCOPE)} public functions with two or more "
                          f"parameters are documented (bar {BAR:.0%}); missing:\n  "
                          + "\n  ".join(missing))


def test_the_checker_sees_what_is_missing():
    def good(t, e, kind="front"):
        """Summary.

        Parameters
        ----------
        t : ndarray
            Times (s).
        e : array_like
            Errors (dimensionless).
        kind : {"front", "axle"}
            Which point.

        Returns
        -------
        float
        """

    def stale(t, e):
        """Summary.

        Parameters
        ----------
        t, x : float
            Time (s).
        """

    def no_units(t, e):
        """Summary.

        Parameters
        ----------
        t : float
            Time.
        e : float
            Error (m).
        """

    assert _problems(good) == ([], [])
    assert _problems(stale)[0] == ["documents 'x', which is not a parameter",
                                   "does not document 'e'"]
    assert _problems(no_units) == ([], ["t"])
    assert _problems(lambda a, b: None)[0] == ["no Parameters section for a, b"]
