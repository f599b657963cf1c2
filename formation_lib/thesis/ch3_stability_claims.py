"""Chapter 3's stability verdicts as claims that can fail: a sign of a real part, a speed.

Two sentences of chapter 3 carry a stability word that depends on a parameter the
sentence does not always name. Each function here returns the word and the numbers it
rests on, and its test covers a case where the word flips:

* :func:`claim_ism_layer_eigenvalues` -- the ISM's boundary-layer dynamics linearised at
  the formation (ch3-2): whether every eigenvalue of the Jacobian has a negative real
  part (the eigenvalues may be complex, so "negative" alone would say too much);
* :func:`claim_pid_rescaled_speed` -- the rescaled PID's lateral loop on a straight line
  (ch3-3): stable for a leader driving forward, and what happens for ``v <= 0``, where
  the Routh margin ``a2 a1 - a3 a0`` stays positive but ``a0 = v ki / c`` does not.

These claims live in their own module, outside the import closure of the precomputed
studies, so that the wording of chapter 3 does not make the studies' data stale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..errors import ParameterError, check_finite, check_positive
from ..symbolic import control as C
from ..symbolic import models as M

__all__ = ["ISMLayerEigenvalues", "claim_ism_layer_eigenvalues", "PIDSpeedClaim",
           "claim_pid_rescaled_speed"]

# A real part this close to zero (relative to the largest eigenvalue) counts as zero:
# the roots come from floating-point polynomial and matrix arithmetic.
_ZERO = 1e-9


def _verdict(roots: np.ndarray) -> tuple[float, str]:
    """The largest real part of ``roots`` and the word it gives."""
    scale = max(1.0, float(np.max(np.abs(roots))))
    worst = float(np.max(roots.real))
    if worst < -_ZERO * scale:
        return worst, "negative real parts"
    if worst <= _ZERO * scale:
        return worst, "a zero real part"
    return worst, "a positive real part"


@dataclass(frozen=True)
class ISMLayerEigenvalues:
    """The ISM's boundary-layer Jacobian at the formation, and its verdict.

    Attributes
    ----------
    eigenvalues : numpy.ndarray
        The four eigenvalues of ``A`` (1/s), complex, sorted by real part.
    max_real : float
        Their largest real part (1/s).
    verdict : str
        ``"negative real parts"`` when every eigenvalue has one (the equilibrium is
        locally exponentially stable), ``"a zero real part"`` or ``"a positive real part"``
        otherwise (the largest).
    k_over_epsilon : float
        The layer's gain ``k / epsilon`` (1/s), near which two eigenvalues lie.
    lam : float
        The surface gain (1/s), near which the other two lie.
    max_imag : float
        The largest imaginary part (1/s): 0 when the eigenvalues are real.
    """

    eigenvalues: np.ndarray
    max_real: float
    verdict: str
    k_over_epsilon: float
    lam: float
    max_imag: float

    @property
    def stable(self) -> bool:
        """Every eigenvalue has a negative real part."""
        return self.verdict == "negative real parts"


def claim_ism_layer_eigenvalues(k: float = 7.0, epsilon: float = 0.01, lam: float = 1.0,
                                v: float = 2.0, sigma_d: float = 1.5,
                                phi_d: float = 2.0 * math.pi / 3.0) -> ISMLayerEigenvalues:
    """Eigenvalues of the ISM's linearised boundary-layer dynamics at the formation.

    The Jacobian is ``ism_layer_linearisation().A`` of :mod:`formation_lib.symbolic.control`
    (states ``(S, I)``, ``A = [[-k/eps I + G, -lam G], [I, -lam I]]``,
    ``G = d(L u_l)/dz`` at ``z_d``) evaluated at the given numbers. The defaults are the
    thesis' circle (section 4.5.1) with the library's ``epsilon``.

    Parameters
    ----------
    k : float
        Switching gain (m/s on the separation channel, rad/s on the bearing), > 0.
    epsilon : float
        Boundary-layer width (as ``S``), > 0.
    lam : float
        Surface gain ``lambda`` (1/s), > 0.
    v : float
        The leader's (constant) speed (m/s), finite.
    sigma_d : float
        Desired separation (m), > 0.
    phi_d : float
        Desired bearing (rad), finite.

    Returns
    -------
    ISMLayerEigenvalues
    """
    check_positive("k", k, "m/s")
    check_positive("epsilon", epsilon)
    check_positive("lam", lam, "1/s")
    check_finite("v", v)
    check_positive("sigma_d", sigma_d, "m")
    check_finite("phi_d", phi_d)
    lay = C.ism_layer_linearisation()
    fs, ld = M.formation_symbols(), M.robot_symbols("l")
    d = C.ism_derivation()
    values = {fs.sigma_d: sigma_d, fs.phi_d: phi_d, ld.v: v, d.k: k, d.epsilon: epsilon,
              lay.lam: lam}
    A = np.array(lay.A.subs(values).evalf(), dtype=complex).real
    eig = np.linalg.eigvals(A)
    eig = eig[np.lexsort((eig.imag, eig.real))]
    worst, word = _verdict(eig)
    return ISMLayerEigenvalues(eig, worst, word, k / epsilon, lam,
                               float(np.max(np.abs(eig.imag))))


@dataclass(frozen=True)
class PIDSpeedClaim:
    """The rescaled PID's lateral loop on a straight line at one leader speed.

    Attributes
    ----------
    v : float
        The leader's speed (m/s); negative: reversing.
    coefficients : tuple of float
        ``(a3, a2, a1, a0)`` of the lateral cubic (ideal derivative), scaled so that
        ``a3 = 1 + kd``.
    margin : float
        ``a2 a1 - a3 a0``, the Routh entry that the page's formula gives.
    roots : numpy.ndarray
        The cubic's three roots (1/s), complex.
    max_real : float
        Their largest real part (1/s).
    verdict : str
        ``"stable"`` (every root in the open left half-plane), ``"marginal"`` (the
        largest real part zero) or ``"unstable"``.
    failing : tuple of str
        The Routh conditions that fail: any of ``"a2 > 0"``, ``"a1 > 0"``, ``"a0 > 0"``,
        ``"a2 a1 > a3 a0"``.
    """

    v: float
    coefficients: tuple[float, float, float, float]
    margin: float
    roots: np.ndarray
    max_real: float
    verdict: str
    failing: tuple[str, ...]


def claim_pid_rescaled_speed(v: float, kp: float = 2.0, ki: float = 4.0, kd: float = 0.2,
                             c: float = 0.1) -> PIDSpeedClaim:
    """Stability of the rescaled PID's lateral loop on a line at leader speed ``v``.

    The cubic is the last factor of ``pid_line_linearisation("rescaled").factors_ideal``
    (sympy), evaluated at the numbers; its roots decide, and the Routh conditions say
    which coefficient is to blame. With ``v <= 0`` the margin ``a2 a1 - a3 a0`` can stay
    positive while ``a0 = v ki / c`` is not.

    Parameters
    ----------
    v : float
        The leader's speed (m/s), finite; ``v < 0`` is a leader reversing.
    kp, ki, kd : float
        PID gains (1/s, 1/s^2, 1), > 0 (``kd`` >= 0).
    c : float
        Front-point offset (m), > 0.

    Returns
    -------
    PIDSpeedClaim
    """
    check_finite("v", v)
    check_positive("kp", kp, "1/s")
    check_positive("ki", ki, "1/s^2")
    check_finite("kd", kd)
    if kd < 0:
        raise ParameterError(f"kd must be >= 0 (dimensionless), got {kd}")
    check_positive("c", c, "m")
    lin = C.pid_line_linearisation("rescaled")
    p, c_s = C.pid_symbols(), M.offset_symbol()
    cubic = lin.factors_ideal[-1]
    # Substitute through a plain symbol: the linearisation's v is declared positive, and
    # the claim is about every sign of the number.
    free_v = sp.Symbol("v_any", real=True)
    poly = sp.Poly(sp.expand(cubic.subs(lin.v, free_v).subs(
        {p.kp: kp, p.ki: ki, p.kd: kd, c_s: c, free_v: v})), lin.s)
    coeffs = [float(x) for x in poly.all_coeffs()]
    if len(coeffs) != 4:
        raise ParameterError(f"the lateral polynomial at v = {v} m/s is not a cubic")
    lead = coeffs[0] / (1.0 + kd)
    a3, a2, a1, a0 = (x / lead for x in coeffs)
    roots = np.roots([a3, a2, a1, a0])
    worst, word = _verdict(roots)
    verdict = {"negative real parts": "stable", "a zero real part": "marginal"}.get(
        word, "unstable")
    margin = a2 * a1 - a3 * a0
    failing = tuple(name for name, ok in (("a2 > 0", a2 > 0), ("a1 > 0", a1 > 0),
                                          ("a0 > 0", a0 > 0), ("a2 a1 > a3 a0", margin > 0))
                    if not ok)
    return PIDSpeedClaim(float(v), (a3, a2, a1, a0), margin, roots, worst, verdict, failing)
