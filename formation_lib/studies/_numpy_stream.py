"""numpy's normal stream, for the browser: ``PCG64`` states and the ziggurat's tables.

The book's Monte Carlo twin draws measurement noise as :class:`formation_lib.realism.Noise`
does, ``np.random.default_rng(seed).standard_normal(shape)``, in the reader's browser
(``book/_static/live/nprandom.mjs``). Two things make that stream reproducible there:

* the generator's start, :func:`pcg64_start` (seed -> ``PCG64``'s 128-bit state and
  increment after numpy's ``SeedSequence``), which the page carries per seed;
* the ziggurat's tables, :func:`ziggurat_tables`, which numpy does not expose: they are
  read off numpy's own ``standard_normal`` by driving ``PCG64`` to chosen outputs (a
  ``PCG64`` state is settable, and its step is invertible), so they are numpy's numbers,
  not a recomputation.

``tests/test_numpy_stream.py`` checks the browser's stream against numpy's draw by draw.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["pcg64_start", "ziggurat_tables"]

#: PCG64's 128-bit LCG multiplier (the PCG family's default; checked against numpy below).
PCG_MULT = 0x2360ED051FC65DA44385DF649FCCF645
_MASK128 = (1 << 128) - 1
_MASK64 = (1 << 64) - 1


def pcg64_start(seed: int) -> dict[str, str]:
    """``{"state", "inc"}`` (hexadecimal strings) of ``np.random.default_rng(seed)``'s PCG64."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    st = np.random.PCG64(int(seed)).state["state"]
    return {"state": f"{st['state']:x}", "inc": f"{st['inc']:x}"}


def _output(state: int) -> int:
    hi, lo = state >> 64, state & _MASK64
    x, rot = hi ^ lo, hi >> 58
    return ((x >> rot) | (x << ((64 - rot) & 63))) & _MASK64


class _Driver:
    """A numpy Generator whose PCG64 gives the outputs we choose."""

    def __init__(self):
        self.bg = np.random.PCG64(0)
        self.inc = self.bg.state["state"]["inc"]
        self.inv = pow(PCG_MULT, -1, 1 << 128)
        self.gen = np.random.Generator(self.bg)
        s0 = self.bg.state["state"]["state"]
        if _output((s0 * PCG_MULT + self.inc) & _MASK128) != self.bg.random_raw():
            raise RuntimeError("numpy's PCG64 is not the generator this module models")

    def set_outputs(self, first: int) -> int:
        """Make the next output ``first``; return the state after it."""
        after = first                               # high word 0: no rotation, output = low
        start = ((after - self.inc) * self.inv) & _MASK128
        self.bg.state = {"bit_generator": "PCG64", "state": {"state": start, "inc": self.inc},
                         "has_uint32": 0, "uinteger": 0}
        return after

    def consumed_one(self, r: int) -> tuple[float, bool]:
        """standard_normal() on the output ``r``: its value, and whether it used only ``r``."""
        after = self.set_outputs(r)
        x = float(self.gen.standard_normal())
        return x, self.bg.state["state"]["state"] == after


@functools.lru_cache(maxsize=1)
def ziggurat_tables() -> dict:
    """numpy's ziggurat for doubles: ``{"ki": [...], "wi": [...], "fi": [...], "r",
    "inv_r"}``, 256 layers (``ki`` integers below 2**52, as floats)."""
    d = _Driver()
    ki, wi = [], []
    for idx in range(256):
        # rabs = 1, sign +: x = wi (accepted at once below ki, or by the rejection test,
        # which a value this close to 0 always passes)
        wi.append(d.consumed_one((1 << 9) | idx)[0])
        if not d.consumed_one(idx)[1]:              # rabs = 0 takes the rejection path
            ki.append(0.0)
            continue
        lo, hi = 0, 1 << 52                         # accepted at once below ki, not from it
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if d.consumed_one((mid << 9) | idx)[1]:
                lo = mid
            else:
                hi = mid
        ki.append(float(hi))
    r, inv_r = _tail_constants(d, ki[0])
    # layer 1 is the top cap (ki 0: always the rejection test, between fi[1] and f(0) = 1)
    fi = [1.0] + [math.exp(-0.5 * (w * 2.0 ** 52) ** 2) for w in wi[1:]]
    return {"ki": ki, "wi": wi, "fi": fi, "r": r, "inv_r": inv_r}


#: The right edge of the ziggurat's base layer for 256 layers (Marsaglia and Tsang, 2000),
#: and its inverse as a double; both checked on numpy's own tail draws below.
_R = 3.6541528853610088
_INV_R = 0.27366123732975828


def _tail_constants(d: _Driver, ki0: float) -> tuple[float, float]:
    """``(r, 1/r)`` of the tail ``x = r + xx``, ``xx = -log1p(-U1) / r``, accepted when
    ``-2 log1p(-U2) > xx**2``: checked against numpy on tail draws (layer 0, ``rabs`` at
    or above ``ki[0]``), whose next outputs follow from the generator's step."""
    rng = np.random.default_rng(20240601)
    for _ in range(200):
        rabs = int(rng.integers(int(ki0), 1 << 52))
        sign = int(rng.integers(0, 2))
        first = (rabs << 9) | (sign << 8)
        after = d.set_outputs(first)
        got = float(d.gen.standard_normal())
        state = after
        while True:
            state = (state * PCG_MULT + d.inc) & _MASK128
            u1 = (_output(state) >> 11) * (1.0 / 9007199254740992.0)
            state = (state * PCG_MULT + d.inc) & _MASK128
            u2 = (_output(state) >> 11) * (1.0 / 9007199254740992.0)
            xx = -_INV_R * math.log1p(-u1)
            yy = -math.log1p(-u2)
            if yy + yy > xx * xx:
                break
        want = -(_R + xx) if (rabs >> 8) & 1 else _R + xx
        if got != want:
            raise RuntimeError(f"numpy's tail draw {got!r} is not the modelled {want!r}")
    return _R, _INV_R
