"""The limit for one run (issue 13): a lean numba RK4 of the section 4.5.1 closed loop.

Leader on a constant (v, omega), three followers of the leader (ISM, corrected PID,
backstepping), fixed-step RK4 on the whole loop, and nothing else: no limits,
disturbances, sampling, safety filter, divergence checks or signal recording
(poses only). It calls the same law functions as the package (``_laws.py``), with one
cosine and sine of each heading per stage and of each desired bearing per run as the
kernel takes them, so the two must agree; the script checks that they do (the same
poses, bit for bit: the same operations in the same order) before it prints the timings:
``fl.simulate`` (every step recorded, as the panels run it, and every 100th) against this
loop, in interleaved rounds (each round runs every contender once, back to back), as
medians of wall-clock and of CPU time (the process's, every thread: steadier on a loaded
machine) and the median of the rounds' ratios.
The target of issues 13 and 24 is ``fl.simulate`` within 1.5x of it.

Usage: ``python benchmarks/lean_rk4.py [--repeat 21]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
from numba import njit

import formation_lib as fl
from formation_lib import _kernel as K
from formation_lib import _laws as law
from formation_lib._jitcache import prepare_cache
from formation_lib.simulator import Formation

# numba keys this script's cache on its own source: a loop compiled into its cache against
# an older _laws.py (whose functions it compiles in) would be reused, the old laws' code
# timed. Drop the cache when either source changed, as the package does for its kernel.
prepare_cache(Path(__file__), Path(law.__file__), Path(K.__file__))


@njit(cache=True, error_model="numpy", fastmath=False)
def _rates(X, kind, P, SD, PD, C, dX, U, TRIG):
    n = X.shape[0]
    U[0, 0] = P[0, 1]
    U[0, 1] = P[0, 2]
    for i in range(n):  # one cosine and sine of each heading per stage, as fl.simulate does
        TRIG[i, 0] = np.cos(X[i, 2])
        TRIG[i, 1] = np.sin(X[i, 2])
    for i in range(n):
        th = X[i, 2]
        cth = TRIG[i, 0]
        sth = TRIG[i, 1]
        if i > 0:
            thl = X[0, 2]
            cthl = TRIG[0, 0]
            sthl = TRIG[0, 1]
            c = C[i]
            sx, sy = law.separation_vector(X[0, 0], X[0, 1], X[i, 0], X[i, 1], cth, sth, c)
            sigma = np.hypot(sx, sy)
            if kind[i] == K.KIND_ISM:  # the only controller that needs the bearing itself
                phi = law.wrap_scalar(law.bearing_unwrapped(sx, sy, thl))
                e_s = SD[i] - sigma
                e_p = law.wrap_scalar(PD[i] - phi)
                lam = P[i, 0]
                s_s = e_s + lam * X[i, 3]
                s_p = e_p + lam * X[i, 4]
                v, w = law.ism_law(sigma, phi, law.relative_gamma(phi, thl, th), e_s, e_p, s_s,
                                   s_p, lam, P[i, 1], P[i, 1], law.saturation(s_s, P[i, 2]),
                                   law.saturation(s_p, P[i, 2]), P[i, 3], c)
                dX[i, 3] = law.signed_power(e_s, P[i, 3])
                dX[i, 4] = law.signed_power(e_p, P[i, 3])
            elif kind[i] == K.KIND_PID:
                cphi, sphi = law.bearing_cos_sin(sx, sy, sigma, cthl, sthl)
                v, w, et, ev, d_t, d_v = law.pid_step_cs(
                    sigma, cphi, sphi, cthl, sthl, cth, sth, U[0, 0], U[0, 1], X[i, 3], X[i, 4],
                    X[i, 5], X[i, 6], SD[i], TRIG[i, 2], TRIG[i, 3], P[i, 0], P[i, 1], P[i, 2],
                    P[i, 3], 0, c)
                dX[i, 3] = et
                dX[i, 4] = ev
                dX[i, 5] = d_t
                dX[i, 6] = d_v
            else:
                cphi, sphi = law.bearing_cos_sin(sx, sy, sigma, cthl, sthl)
                v, w, thd_dot, _, _, _, _ = law.backstepping_step_cs(
                    sigma, cphi, sphi, cthl, sthl, th, cth, sth, U[0, 0], U[0, 1], X[i, 3],
                    SD[i], TRIG[i, 2], TRIG[i, 3], P[i, 0], P[i, 1], P[i, 2], P[i, 3], c)
                dX[i, 3] = thd_dot
            U[i, 0] = v
            U[i, 1] = w
        dX[i, 0] = U[i, 0] * cth
        dX[i, 1] = U[i, 0] * sth
        dX[i, 2] = U[i, 1]


@njit(cache=True, error_model="numpy", fastmath=False)
def lean_run(X0, kind, P, SD, PD, C, dt, n_steps):
    """Poses (n_steps + 1, n, 3), headings wrapped; ``X0`` holds the initial states."""
    n, ns = X0.shape
    X = X0.copy()
    out = np.empty((n_steps + 1, n, 3))
    k1 = np.zeros((n, ns))
    k2 = np.zeros((n, ns))
    k3 = np.zeros((n, ns))
    k4 = np.zeros((n, ns))
    U = np.zeros((n, 2))
    TRIG = np.zeros((n, 4))
    for i in range(n):  # the desired bearings' cosines and sines, once per run
        TRIG[i, 2] = np.cos(PD[i])
        TRIG[i, 3] = np.sin(PD[i])
    for step in range(n_steps + 1):
        for i in range(n):
            out[step, i, 0] = X[i, 0]
            out[step, i, 1] = X[i, 1]
            out[step, i, 2] = law.wrap_scalar(X[i, 2])
        if step == n_steps:
            break
        _rates(X, kind, P, SD, PD, C, k1, U, TRIG)
        _rates(X + 0.5 * dt * k1, kind, P, SD, PD, C, k2, U, TRIG)
        _rates(X + 0.5 * dt * k2, kind, P, SD, PD, C, k3, U, TRIG)
        _rates(X + dt * k3, kind, P, SD, PD, C, k4, U, TRIG)
        X += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out


def interleaved_ms(fns: dict, repeat: int) -> dict:
    """CPU times (ms) of each of ``fns`` over ``repeat`` rounds, the calls interleaved.

    Each round calls every function once, in an order rotated from round to round, so a
    drift of the machine's speed (this kind of machine moves by 1.5x within a minute,
    quiet) reaches every contender alike; a ratio is then the median of the rounds'
    ratios, not a ratio of medians taken minutes apart.
    """
    names = list(fns)
    for fn in fns.values():
        fn()
    cpu: dict = {name: [] for name in names}
    wall: dict = {name: [] for name in names}
    for r in range(repeat):
        for name in names[r % len(names):] + names[:r % len(names)]:
            t0, c0 = time.perf_counter(), time.process_time()
            fns[name]()
            wall[name].append((time.perf_counter() - t0) * 1e3)
            cpu[name].append((time.process_time() - c0) * 1e3)
    return {"cpu": cpu, "wall": wall}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args(argv)
    from _summary import record  # benchmarks/ is on the path of a script run from it
    sc = fl.load_scenario("analysis-fixed")
    form = Formation.from_scenario(sc)
    X0 = K.initial_state(form.poses, form.parent, form.kind, form.params, form.sigma_d,
                         form.phi_d, form.c, form.ext).reshape(len(form.names), -1)
    args_lean = (X0, form.kind, form.params, form.sigma_d, form.phi_d, form.c, sc.dt,
                 sc.n_steps)
    poses = lean_run(*args_lean)
    ref = fl.simulate(sc).poses
    same = np.array_equal(poses, ref)
    print(f"lean loop vs fl.simulate, poses: {'the same bits' if same else 'DIFFERENT'} "
          f"(largest difference {float(np.max(np.abs(poses - ref))):.2e})")
    times = interleaved_ms({"lean": lambda: lean_run(*args_lean),
                            "full": lambda: fl.simulate(sc),
                            "coarse": lambda: fl.simulate(sc, record_every=100)}, args.repeat)
    print(f"one section 4.5.1 run ({sc.n_steps} steps, {len(form.names)} robots), "
          f"{args.repeat} interleaved rounds, load average {os.getloadavg()[0]:.2f}:")

    def med(kind, name):
        return statistics.median(times[kind][name])

    print(f"  lean RK4 (poses recorded):            {med('wall', 'lean'):7.1f} ms wall, "
          f"{med('cpu', 'lean'):7.1f} ms CPU")
    for label, name in (("fl.simulate, every step recorded:", "full"),
                        ("fl.simulate, every 100th recorded:", "coarse")):
        # the median of the rounds' ratios: each round's contenders ran back to back
        ratios = [statistics.median(a / b for a, b in zip(times[kind][name], times[kind]["lean"],
                                                           strict=True))
                  for kind in ("wall", "cpu")]
        verdict = "meets" if max(ratios) <= 1.5 else "MISSES"
        print(f"  {label:37s}{med('wall', name):7.1f} ms = {ratios[0]:.2f}x lean wall, "
              f"{med('cpu', name):7.1f} ms = {ratios[1]:.2f}x lean CPU (target <= 1.5x: "
              f"{verdict}; ratios: median of the rounds')")
        record(f"one 4.5.1 run, {label.removeprefix('fl.simulate, ').rstrip(':')}",
               med("cpu", name), "ms", "lean numba RK4", med("cpu", name) / ratios[1], 1.5,
               note="CPU time, interleaved rounds")


if __name__ == "__main__":
    main()
