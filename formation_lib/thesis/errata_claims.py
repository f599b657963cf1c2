"""Claims of the errata appendix: which thesis conclusions rest on a misprinted entry.

:func:`claim_ism_outstanding_separation` evaluates the sentence of thesis section
4.5.1 on the printed Table 4.2 (:data:`formation_lib.thesis.data.TABLES`) twice: as
printed, and with the ISM's IAE read as the appendix's correction (Table 4.4's
entry for the same run and error). The conclusion rests on the misprint only if
the two readings disagree.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ..errors import ParameterError
from .data import TABLES

__all__ = ["ISM_OUTSTANDING_QUOTE", "OutstandingClaim", "claim_ism_outstanding_separation"]

#: Thesis section 4.5.1, verbatim, between straight double quotes (a quotation).
ISM_OUTSTANDING_QUOTE = ('"From tables (4.2) and (4.3), it\'s obvious that the outstanding control '
                         "is ISM when it comes to keeping the desired separation while it's the "
                         'PID for keeping the desired heading angle."')

_INDICES = ("ISE", "ITSE", "IAE", "ITAE")


@dataclass(frozen=True)
class OutstandingClaim:
    """"The outstanding control is ISM [...] separation", on Table 4.2 read two ways.

    Attributes
    ----------
    quote, section : str
    corrected_iae : float
        The ISM's IAE as corrected (Table 4.4's entry).
    best : dict
        reading (``"printed"``, ``"corrected"``) -> index -> the controller with the
        smallest value.
    values : dict
        reading -> index -> controller -> value.
    """

    quote: str
    section: str
    corrected_iae: float
    best: Mapping[str, Mapping[str, str]]
    values: Mapping[str, Mapping[str, Mapping[str, float]]]

    def holds(self, reading: str) -> bool:
        """The ISM is best on all four indices in this reading."""
        if reading not in self.best:
            raise ParameterError(f"reading must be one of {sorted(self.best)}, got {reading!r}")
        return all(b == "ISM" for b in self.best[reading].values())

    @property
    def rests_on_misprint(self) -> bool:
        """The verdict changes when the misprinted entry is corrected."""
        return self.holds("printed") != self.holds("corrected")


def claim_ism_outstanding_separation(tables: Mapping = TABLES) -> OutstandingClaim:
    """Evaluate thesis 4.5.1's separation verdict on Table 4.2, as printed and corrected.

    Parameters
    ----------
    tables : mapping
        ``{table: {controller: (ISE, ITSE, IAE, ITAE)}}`` with tables "4.2" and "4.4";
        default the thesis' printed tables.
    """
    for n in ("4.2", "4.4"):
        if n not in tables:
            raise ParameterError(f"tables must contain Table {n}")
    printed = {ix: {ctrl: float(row[i]) for ctrl, row in tables["4.2"].items()}
               for i, ix in enumerate(_INDICES)}
    corrected_iae = float(tables["4.4"]["ISM"][2])
    corrected = {ix: dict(vals) for ix, vals in printed.items()}
    corrected["IAE"]["ISM"] = corrected_iae
    values = {"printed": printed, "corrected": corrected}
    best = {reading: {ix: min(vals, key=vals.get) for ix, vals in v.items()}
            for reading, v in values.items()}
    return OutstandingClaim(ISM_OUTSTANDING_QUOTE, "4.5.1", corrected_iae, best, values)
