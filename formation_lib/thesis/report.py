"""The claims of thesis sections 4.2-4.4 as data, and the chapter-4 pages' number formats.

Each figure of sections 4.2-4.4 comes with a sentence ("tracking errors converge
to zero after t = 3 s"). A :class:`FigureClaim` holds the figure, the quoted
sentence, what we measure (entries of a per-follower convergence summary, the
slowest follower counting) and the rule that decides it (:class:`Rule`); the
claims of the three sections are :data:`FIGURE_CLAIMS`. :func:`check_claims`
judges them on a summary and :func:`claims_html` renders the verdicts.

The summary is the plain ``{follower: {key: value}}`` dictionary that
:func:`formation_lib.signals.convergence_summary` returns (keys
``t_sigma``, ``t_phi``, ``t_v``, ``t_omega``, ``peak_v``, ``peak_omega``,
``residual_sigma``, ``residual_phi``, ``reversals``); this module only reads it.

Reading a time off a plot is not more precise than 10 %, so a claim "by T s"
holds if our time is at most ``1.1 T``, and "at about T s" holds within 25 %.
"""

from __future__ import annotations

import html
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ..errors import ParameterError
from ..metrics import CHATTER_MIN_REVERSALS
from ..scenario import Scenario, load_scenario

__all__ = [
    "format_value",
    "format_seconds",
    "slowest",
    "FIGURE_CLAIMS",
    "FIGURE_QUOTES",
    "check_claims",
    "claims_html",
    "analysis_values",
    "SUMMARY_COLUMNS",
    "summary_html",
]

#: Relative slack of a claim "by T s" (a time read off a plot).
BY_SLACK = 0.10
#: Relative half-width of a claim "at about T s".
ABOUT_SLACK = 0.25


def format_value(value: float | None, spec: str = ".4g", missing: str = "–") -> str:
    """``value`` formatted with ``spec``; ``missing`` for ``None`` (never converged, no entry).

    Parameters
    ----------
    value : float or None
        The number (in its own unit; only its digits are formatted).
    spec : str
        A format specification (``".4g"``).
    missing : str
        What to print for None.

    Examples
    --------
    >>> format_value(0.123456), format_value(None), format_value(None, ".3g", "never")
    ('0.1235', '–', 'never')
    """
    if not isinstance(spec, str):
        raise ParameterError(f"spec must be a format specification (a string), got {spec!r}")
    if value is None:
        return missing
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, numbers.Real):
        raise ParameterError(f"value must be a number or None, got {value!r}")
    try:
        return format(value, spec)
    except ValueError as exc:  # "q": no format code of a number
        raise ParameterError(f"spec {spec!r} is no format specification of a number "
                             f"({exc})") from None


def format_seconds(t: float | None) -> str:
    """A convergence time for a sentence: ``"1.23 s"``, or ``"never (within the run)"``.

    Examples
    --------
    >>> format_seconds(1.234), format_seconds(None)
    ('1.23 s', 'never (within the run)')
    """
    if t is None:
        return "never (within the run)"
    if isinstance(t, (bool, str, bytes)) or not isinstance(t, numbers.Real):
        raise ParameterError(f"t must be a number of seconds or None, got {t!r}")
    return f"{t:.2f} s"


def slowest(summary: Mapping[str, Mapping[str, Any]], *keys: str,
            followers: Sequence[str] | None = None) -> float | None:
    """Largest of ``summary[follower][key]`` over followers and keys; ``None`` if any is.

    A convergence time of ``None`` (the error never settles) makes the whole
    chain "never": the tail of the chain is the slowest follower.

    Parameters
    ----------
    summary : mapping
        ``{follower: {key: value}}`` (a convergence summary).
    *keys : str
        Entries to compare (at least one).
    followers : sequence of str, optional
        Restrict to these followers (default: all).
    """
    if not keys:
        raise ParameterError("slowest needs at least one key")
    names = list(summary) if followers is None else list(followers)
    missing = [n for n in names if n not in summary]
    if missing or not names:
        raise ParameterError(f"followers must be among {list(summary)}, got {names!r}")
    for k in keys:
        if k not in summary[names[0]]:
            raise ParameterError(f"key must be one of {list(summary[names[0]])}, got {k!r}")
    vals = [summary[n][k] for n in names for k in keys]
    return None if any(v is None for v in vals) else max(vals)


@dataclass(frozen=True)
class Rule:
    """How a claim's measured value is judged.

    Attributes
    ----------
    kind : {"by", "about", "above", "below", "between"}
        ``by``: ``x <= (1 + BY_SLACK) value``; ``about``: within
        ``ABOUT_SLACK`` of ``value``; ``above``: ``x > value``; ``below``:
        ``x < value``; ``between``: ``value <= x <= upper``. ``None`` (never
        converged) fails every rule.
    value : float
    upper : float, optional
        Upper end for ``between``.
    """

    kind: str
    value: float
    upper: float | None = None

    def __post_init__(self):
        if self.kind not in ("by", "about", "above", "below", "between"):
            raise ParameterError("kind must be 'by', 'about', 'above', 'below' or 'between', "
                                 f"got {self.kind!r}")
        if self.kind == "between" and not (self.upper is not None and self.upper >= self.value):
            raise ParameterError(f"between needs upper >= {self.value!r}, got {self.upper!r}")

    def __call__(self, x: float | None) -> bool:
        if x is None:
            return False
        if self.kind == "by":
            return x <= (1.0 + BY_SLACK) * self.value
        if self.kind == "about":
            return (1.0 - ABOUT_SLACK) * self.value <= x <= (1.0 + ABOUT_SLACK) * self.value
        if self.kind == "above":
            return x > self.value
        if self.kind == "below":
            return x < self.value
        return self.value <= x <= self.upper


def by(t: float) -> Rule:
    """"Converges by ``t`` s": our time at most 10 % later."""
    return Rule("by", float(t))


def about(t: float) -> Rule:
    """"At about ``t`` s": our time within 25 %."""
    return Rule("about", float(t))


def above(x: float) -> Rule:
    """More than ``x``."""
    return Rule("above", float(x))


def below(x: float) -> Rule:
    """Less than ``x``."""
    return Rule("below", float(x))


def between(lo: float, hi: float) -> Rule:
    """From ``lo`` to ``hi``, both included."""
    return Rule("between", float(lo), float(hi))


@dataclass(frozen=True)
class FigureClaim:
    """A sentence the thesis writes about one of its figures, and how we check it.

    Attributes
    ----------
    figure : str
        The thesis' figure number (``"4.3"``).
    says : str
        The sentence, in the thesis' words where possible.
    controller : str
        Which run it is about (``"ISM"``, ``"PID"`` or ``"BS"``).
    keys : tuple of str
        Summary entries measured; the value judged is their largest over the
        followers (:func:`slowest`).
    rule : Rule
        The verdict on that value.
    measured : str
        What we report, a template: ``{value}`` is the measured value (a time
        through :func:`format_seconds` when ``seconds``), ``{F1}``-like fields
        the same keys over :attr:`detail`'s follower groups, any other field a
        summary entry (largest over followers), ``{percent}`` the value in % of
        :attr:`reference`.
    seconds : bool
        The value is a time (s).
    detail : mapping
        ``{label: followers}`` groups reported beside the chain's value.
    reference : float, optional
        A reference the value is compared with in % (the stated sigma_d, m).
    section : str
        The thesis section of the sentence (``"4.2.1.1"``).
    quote : str
        The thesis' sentence, verbatim (a unit test finds it in the thesis text).
    """

    figure: str
    says: str
    controller: str
    keys: tuple[str, ...]
    rule: Rule
    measured: str
    seconds: bool = True
    detail: Mapping[str, tuple[str, ...]] | None = None
    reference: float | None = None
    section: str = ""
    quote: str = ""


@dataclass(frozen=True)
class ClaimVerdict:
    """A :class:`FigureClaim` judged on a run: the value, what we report, the verdict."""

    claim: FigureClaim
    value: float | None
    measured: str
    holds: bool | None


_ERR = ("t_sigma", "t_phi")
_VEL = ("t_v", "t_omega")
_IN_BAND = "all errors in the band from {value}"
_AT_U = "within 0.05 of u* from {value}"
_REV = ("longest burst of fast slope reversals of omega over the path: {value} "
        f"(chattering: {CHATTER_MIN_REVERSALS} or more)")

#: The claims of thesis sections 4.2 (line), 4.3 (circle) and 4.4 (figure eight).
FIGURE_CLAIMS: dict[str, tuple[FigureClaim, ...]] = {
    "4.2": (
        FigureClaim("4.2", "the followers start with high linear and angular speeds", "ISM",
                    ("peak_v",), above(5.0),
                    "peaks |v| = {peak_v:.3g} m/s, |omega| = {peak_omega:.3g} rad/s "
                    "(leader: 1 m/s, 0)", seconds=False),
        FigureClaim("4.3", "tracking errors converge to zero after t = 3 s", "ISM",
                    _ERR, by(3.0), _IN_BAND),
        FigureClaim("4.5", "after t = 2 s the followers' velocities are constant", "PID",
                    _VEL, by(2.0), _AT_U),
        FigureClaim("4.6", "tracking errors converge to zero after t = 2 s", "PID",
                    _ERR, by(2.0), _IN_BAND),
        FigureClaim("4.8", "around t = 1 s the followers' velocities reach constant values",
                    "BS", _VEL, about(1.0), _AT_U),
        FigureClaim("4.9", "tracking errors converge to zero within a second", "BS",
                    _ERR, by(1.0), _IN_BAND),
    ),
    "4.3": (
        FigureClaim("4.11", "velocities start high and converge towards the leader's within 1 s",
                    "ISM", _VEL, by(1.0), _AT_U + " (F1: {F1})", detail={"F1": ("F1",)}),
        FigureClaim("4.12", "tracking errors converge to zero after t = 3 s", "ISM",
                    _ERR, by(3.0), _IN_BAND + " (F1-F3: {F1-F3})",
                    detail={"F1-F3": ("F1", "F2", "F3")}),
        FigureClaim("4.14", "after t = 1 s the followers' velocities are constant", "PID",
                    _VEL, by(1.0), _AT_U),
        FigureClaim("4.15", "the direction (bearing) error converges to zero in 0.8 s", "PID",
                    ("t_phi",), by(0.8), "bearing errors in the band from {value}"),
        FigureClaim("4.15", "the distance errors take 6 s to be null", "PID",
                    ("t_sigma",), about(6.0), "separation errors in the band from {value}"),
        FigureClaim("4.17", "the linear speed stabilises at 0.5 s", "BS",
                    ("t_v",), about(0.5), "v within 0.05 m/s of v* from {value}"),
        FigureClaim("4.17", "the angular speed stabilises at 1 s", "BS",
                    ("t_omega",), about(1.0), "omega within 0.05 rad/s of omega* from {value}"),
        FigureClaim("4.18", "tracking errors converge to zero at t = 0.8 s", "BS",
                    _ERR, by(0.8), _IN_BAND),
    ),
    "4.4": (
        FigureClaim("4.20", "velocities join the leader's at t = 1 s, with some disturbance in "
                    "omega", "ISM", _VEL, by(1.0), _AT_U + " (F1: {F1})",
                    detail={"F1": ("F1",)}),
        FigureClaim("4.21", "tracking errors converge to zero (t = 3 s)", "ISM",
                    _ERR, by(3.0), _IN_BAND + " (F1-F3: {F1-F3})",
                    detail={"F1-F3": ("F1", "F2", "F3")}),
        FigureClaim("4.23", "velocities approach the leader's around t = 1 s", "PID",
                    _VEL, about(1.0), _AT_U),
        FigureClaim("4.23", "no chattering through the path", "PID",
                    ("chatter_burst_path",), below(CHATTER_MIN_REVERSALS), _REV, seconds=False),
        FigureClaim("4.24", "the direction error converges to zero at t = 0.5 s", "PID",
                    ("t_phi",), by(0.5), "bearing errors in the band from {value}"),
        # The thesis states sigma_d = 0.5 m for this run; "+-20 %" is read as 10-30 % of it.
        FigureClaim("4.24", "the distance errors converge with a +-20 % error", "PID",
                    ("residual_sigma",), between(0.05, 0.15),
                    "largest late separation error: {percent:.2g} % of sigma_d",
                    seconds=False, reference=0.5),
        FigureClaim("4.26", "velocities converge towards the leader's under 0.3 s", "BS",
                    _VEL, by(0.3), _AT_U),
        FigureClaim("4.26", "some chattering in the angular velocity", "BS",
                    ("chatter_burst_path",), above(CHATTER_MIN_REVERSALS - 1), _REV,
                    seconds=False),
        FigureClaim("4.27", "tracking errors converge to zero at t = 1 s", "BS",
                    _ERR, by(1.0), _IN_BAND),
        FigureClaim("4.27", "with +-0.05 to 0.1 m in the distance error", "BS",
                    ("residual_sigma",), between(0.05, 0.1),
                    "largest late separation error: {value:.2g} m", seconds=False),
    ),
}


#: The thesis' sentence behind each figure's claims, verbatim, with its section.
#:
#: :meta hide-value:
FIGURE_QUOTES: dict[str, tuple[str, str]] = {
    "4.2": ("4.2.1.1", "From the latter, the followers start with a high linear and angular "
                       "speeds."),
    "4.3": ("4.2.1.1", "Figures (4.3) shows respectively the followers heading angle and show "
                       "that followers tracking errors converge to zero after ($t = 3s$)."),
    "4.5": ("4.2.2.1", "After ($t=2s$), the followers' velocities achieve constant values."),
    "4.6": ("4.2.2.1", "Figure (4.6) which depict the direction and distance errors of the "
                       "followers, respectively, demonstrate how the followers' tracking errors "
                       "converge to zero after ($t = 2s$)."),
    "4.8": ("4.2.3.1", "Around $t = 1s$, the followers velocities reach constant values."),
    "4.9": ("4.2.3.1", "Figure (4.9) which depict the direction and distance errors of the "
                       "followers, respectively, demonstrate how the followers tracking errors "
                       "converge to zero within a second."),
    "4.11": ("4.3.1.1", "The followers's linear and angular velocities starts high and then it "
                        "converges towards the leader's within 1s (Figure (4.11))."),
    "4.12": ("4.3.1.1", "Figure (4.12) represents the followers heading angle and show that "
                        "followers tracking errors converge to zero after ($t = 3s$)."),
    "4.14": ("4.3.2.1", "After ($t=1s$), the followers' velocities achieve constant values as "
                        "seen in figure (4.14)."),
    "4.15": ("4.3.2.1", "Figure (4.15) which depict The direction error of the followers "
                        "converges to zero in a matter of 0.8s while the distance errors took 6s "
                        "to be null."),
    "4.17": ("4.3.3.1", "The linear and angular speeds stabilize at : 0.5s and 1s "
                        "(figure(4.17)) respectively."),
    "4.18": ("4.3.3.1", "The followers tracking errors converge to zero at $t = 0.8s$ as seen in "
                        "figures (4.18)."),
    "4.20": ("4.4.1.1", "The linear and angular velocities joins the leader's (at $t= 1s$) "
                        "throughout the path with some disturbance in the angular velocities "
                        "(figure (4.20))."),
    "4.21": ("4.4.1.1", "The tracking errors converge to zero ($t = 3s$) (figures (4.21))."),
    "4.23": ("4.4.2.1", "Figure (4.23) shows that the followers linear and angular velocities "
                        "approaches the leader's around ($t=1s$) with no chattering through the "
                        "path."),
    "4.24": ("4.4.2.1", "The direction error converges to zero at ($t= 0.5s$) with $\\pm 0.05m$ "
                        "and the distance errors converges with $\\pm 20\\%$ error as shown in "
                        "figure(4.24)."),
    "4.26": ("4.4.3.1", "The followers's linear and angular velocities starts high and then it "
                        "converges towards the leader's under 0.3s with some chattering in "
                        "angular velocity: Figure (4.26)."),
    "4.27": ("4.4.3.1", "Figure(4.27): The tracking errors converges to zero at ($t = 1s$) with "
                        "± 0.05 to $0.1m$ in distance error."),
}

FIGURE_CLAIMS = {section: tuple(replace(c, section=FIGURE_QUOTES[c.figure][0],
                                        quote=FIGURE_QUOTES[c.figure][1]) for c in claims)
                 for section, claims in FIGURE_CLAIMS.items()}


def _judge(claim: FigureClaim, summary: Mapping[str, Mapping[str, Any]]) -> ClaimVerdict:
    value = slowest(summary, *claim.keys)
    fields: dict[str, Any] = {}
    first = next(iter(summary.values()))
    for k in first:
        if all(summary[n][k] is not None for n in summary):
            fields[k] = max(summary[n][k] for n in summary)
    for label, group in (claim.detail or {}).items():
        fields[label] = format_seconds(slowest(summary, *claim.keys, followers=group))
    if claim.reference is not None and value is not None:
        fields["percent"] = 100.0 * value / claim.reference
    fields["value"] = format_seconds(value) if claim.seconds else value
    return ClaimVerdict(claim, value, claim.measured.format(**fields), claim.rule(value))


def check_claims(claims: Sequence[FigureClaim],
                 summaries: Mapping[str, Mapping[str, Mapping[str, Any]]],
                 controller: str | None = None) -> list[ClaimVerdict]:
    """Judge claims on convergence summaries.

    Parameters
    ----------
    claims : sequence of FigureClaim
        For instance ``FIGURE_CLAIMS["4.2"]``.
    summaries : mapping
        ``{controller: summary}``, one convergence summary per run.
    controller : str, optional
        Judge only the claims about this controller's run.

    Returns
    -------
    list of ClaimVerdict
    """
    out = []
    for c in claims:
        if controller is not None and c.controller != controller:
            continue
        if c.controller not in summaries:
            raise ParameterError(f"no summary for controller {c.controller!r}; "
                                 f"have {list(summaries)}")
        out.append(_judge(c, summaries[c.controller]))
    return out


def _plain_tex(text: str) -> str:
    """The thesis' inline TeX as plain text ($\\pm 0.05m$ -> ±0.05m): an HTML table is
    not typeset."""
    return (text.replace("\\pm ", "±").replace("\\pm", "±").replace("\\%", "%")
            .replace("$", ""))


def claims_html(rows: Sequence[ClaimVerdict | tuple[str, str, str, bool | None]]) -> str:
    """A table of verdicts: figure, the thesis says, our run, verdict.

    ``rows`` holds :class:`ClaimVerdict` objects or ``(figure, says, measured,
    holds)`` tuples; ``holds`` is True ("holds"), False ("does not hold") or
    None ("not comparable").
    """
    verdict = {True: ("holds", "#060"), False: ("does not hold", "#b00"),
               None: ("not comparable", "#555")}
    body = []
    for row in rows:
        quote = ""
        if isinstance(row, ClaimVerdict):
            fig, says, measured, holds = (row.claim.figure, row.claim.says, row.measured,
                                          row.holds)
            if row.claim.quote:
                quote = (f"<br><small>thesis {html.escape(row.claim.section)}: "
                         f"<q>{html.escape(_plain_tex(row.claim.quote))}</q></small>")
        else:
            fig, says, measured, holds = row
        word, col = verdict[holds]
        body.append(f"<tr><td>{html.escape(fig)}</td><td>{html.escape(says)}{quote}</td>"
                    f"<td>{html.escape(measured)}</td>"
                    f'<td style="color:{col}"><b>{word}</b></td></tr>')
    return ('<table class="fl-claims"><thead><tr><th>figure</th><th>the thesis says</th>'
            "<th>our run</th><th>verdict</th></tr></thead><tbody>" + "".join(body)
            + "</tbody></table>")


def analysis_values(scenario: Scenario | str) -> dict[str, float]:
    """The stated conditions of a section-4.5 run, as numbers for the book's text.

    Keys (units in the name where they are not SI): ``sigma-d`` (m),
    ``phi-d-deg``, ``c`` (m), ``vl`` (m/s), ``wl`` (rad/s) (the leader's first
    inputs), ``x0``, ``y0`` (m) (the ISM follower's start), ``lam``, ``k``,
    ``eps`` (ISM), ``kp``, ``ki``, ``kd``, ``tau-ms`` (PID), ``k1``, ``k2``,
    ``k3`` (BS), ``T`` (s), ``dt-ms``.

    Raises
    ------
    ParameterError
        If the scenario lacks the followers ``ISM``, ``PID`` and ``BS``.
    """
    sc = load_scenario(scenario)
    names = [f.name for f in sc.followers]
    if not all(n in names for n in ("ISM", "PID", "BS")):
        raise ParameterError(f"scenario must have followers ISM, PID and BS, got {names}")
    f0 = sc.follower("ISM")
    ism, pid, bs = (sc.follower(n).controller for n in ("ISM", "PID", "BS"))
    motion = sc.leader.motion
    v_l = getattr(motion, "v", None)
    w_l = getattr(motion, "omega", None)
    if v_l is None or w_l is None:
        seg = motion.segments()
        v_l, w_l = seg[0, 1], seg[0, 2]
    out = {"sigma-d": f0.sigma_d, "phi-d-deg": math.degrees(f0.phi_d), "c": sc.c,
           "vl": v_l, "wl": w_l, "x0": f0.pose[0], "y0": f0.pose[1],
           "lam": ism.lam, "k": ism.k, "eps": ism.epsilon,
           "kp": pid.kp, "ki": pid.ki, "kd": pid.kd, "tau-ms": 1000.0 * pid.tau,
           "k1": bs.k1, "k2": bs.k2, "k3": bs.k3, "T": sc.duration, "dt-ms": 1000.0 * sc.dt}
    return {k: float(v) for k, v in out.items()}


#: Column headers of :func:`summary_html`, per convergence-summary entry.
SUMMARY_LABELS: dict[str, str] = {
    "t_sigma": "t_σ (s)", "t_phi": "t_φ (s)", "t_v": "t_v (s)", "t_omega": "t_ω (s)",
    "peak_v": "peak |v| (m/s)", "peak_omega": "peak |ω| (rad/s)",
    "residual_sigma": "late |e_σ| (m)", "residual_phi": "late |e_φ| (rad)",
    "reversals": "ω slope reversals",
}
#: The columns the chapter-4 pages show by default.
SUMMARY_COLUMNS: tuple[str, ...] = ("t_sigma", "t_phi", "t_v", "t_omega", "peak_v",
                                    "peak_omega")


def _cell(x: float | None, digits: int) -> str:
    if x is None:
        return "—"
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def summary_html(summaries: Mapping[str, Mapping[str, Mapping[str, Any]]],
                 columns: Sequence[str] = SUMMARY_COLUMNS, digits: int = 3) -> str:
    """Every follower of every run in one HTML table: a row per (controller, follower).

    Parameters
    ----------
    summaries : mapping
        ``{controller: convergence summary}``.
    columns : sequence of str
        Summary entries to show (headers from :data:`SUMMARY_LABELS`).
    digits : int
        Significant digits; "—" marks ``None`` (never converged).
    """
    unknown = [k for k in columns if k not in SUMMARY_LABELS]
    if unknown:
        raise ParameterError(f"columns must be among {list(SUMMARY_LABELS)}, got {unknown}")
    rows = []
    for ctrl, summary in summaries.items():
        for name, entry in summary.items():
            rows.append(f"<tr><td>{html.escape(ctrl)}</td><td>{html.escape(name)}</td>"
                        + "".join(f"<td>{_cell(entry[k], digits)}</td>" for k in columns)
                        + "</tr>")
    head = "".join(f"<th>{SUMMARY_LABELS[k]}</th>" for k in columns)
    return ("<table><thead><tr><th>controller</th><th>follower</th>" + head
            + "</tr></thead><tbody>" + "".join(rows) + "</tbody></table>")
