"""Symbolic derivations of the control laws of chapter 3: one public face.

The derivations live in one module per section of chapter 3:
:mod:`~formation_lib.symbolic.common` (generic tools), :mod:`~formation_lib.symbolic.sliding`,
:mod:`~formation_lib.symbolic.ism`, :mod:`~formation_lib.symbolic.pid` and
:mod:`~formation_lib.symbolic.backstepping`. This module re-exports them all, so
``from formation_lib.symbolic import control as C`` gives every derivation.

Every function returns sympy objects (mostly frozen dataclasses of
expressions and ``ImmutableMatrix``), built from the definitions and the
models of :mod:`formation_lib.symbolic.models`, so that a notebook can show
each step of a derivation and a test can lambdify the result and compare it
with the numeric code the simulator runs (:mod:`formation_lib._laws` and the
controllers' :meth:`~formation_lib.Controller.control`).

Fields called ``*_residual`` are "as printed minus as derived", already
simplified: zero where the thesis is right, the size of the error where it
is not.

Contents
--------
=========================================  ==============================================
**Sliding mode, basics** (3.1)-(3.12)
:func:`reaching_laws`                      (3.9)-(3.11): rates, solutions, reaching times
:func:`reaching_law_control`               (3.7) and (3.12) on a general scalar system
**Integral (terminal) sliding mode**
:func:`ism_derivation`                     (3.13)-(3.20) and the closed loop ``S_dot``
:func:`ism_lyapunov`                       (3.21)-(3.26), what (3.26) leaves out
:func:`ism_finite_time`                    (3.27)-(3.28), and why it needs ``q < p``
:func:`ism_gain_matrix`                    the gain matrix printed after (3.18)
:func:`ism_gain_bounds`                    switching gains chosen before the run
:func:`ism_layer_linearisation`            the closed loop inside the layer, linearised
:func:`ism_layer_region`                   the in-layer loop in ``(e, S_dot)``: an explicit region
**PID** (3.33)-(3.35)
:func:`pid_printed_law`                    the law as printed (sums read as integrals)
:func:`pid_corrected_law`                  the task-space law the library uses
:func:`pid_corrected_error_dynamics`       ``E_dot = -(kp E + ki I + kd D)``, exactly
:func:`pid_dimensions`                     units of the gains; the dt-dependence
:func:`pid_line_linearisation`             linearisation on a straight line
:func:`routh_hurwitz`                      Routh array, first column, conditions
:func:`pid_structural_condition`           the Routh condition of the structural law
:func:`pid_rescaled_law`                   the structural law with ``1/c`` restored
:func:`pid_lateral_condition`              the Routh condition of any variant's lateral loop
**Backstepping** (3.36)-(3.44)
:func:`bs_derivation`                      errors, rates, (3.38)-(3.41), residuals
:func:`bs_lyapunov`                        (3.42)-(3.44) with the undefined ``d``
:func:`bs_printed_equilibrium`             where the printed law leaves ``theta_fe``
:func:`bs_design_steps`                    virtual control, the ``2 k2``, zero dynamics
=========================================  ==============================================

Numbers: :func:`numeric` lambdifies an expression with the two special
functions used here, :class:`sig` (``sig(e, r) = sign(e) |e|^r``, the real
odd root that ``e^{q/p}`` means) and :class:`sat` (the boundary-layer
saturation (3.19)).

Conventions are those of the library (see :mod:`formation_lib.symbolic.models`):
``e = z_d - z = (sigma_d - sigma, phi_d - phi)``; the separation and bearing
are measured from the leader's axle centre to the follower's front point.
"""

from __future__ import annotations

from .backstepping import *  # noqa: F403
from .backstepping import __all__ as _bs_all
from .common import *  # noqa: F403
from .common import __all__ as _common_all
from .ism import *  # noqa: F403
from .ism import __all__ as _ism_all
from .pid import *  # noqa: F403
from .pid import __all__ as _pid_all
from .sliding import *  # noqa: F403
from .sliding import __all__ as _sliding_all

__all__ = [*_common_all, *_sliding_all, *_ism_all, *_pid_all, *_bs_all]
