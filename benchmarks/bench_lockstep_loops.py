"""Where a lockstep batch step goes: prints figures, asserts nothing.

Run with ``python benchmarks/bench_lockstep_loops.py`` (``--members 256`` members per
call, one chunk of :data:`formation_lib._batch_kernel.CHUNK` by default).

Each member loop of :mod:`formation_lib._batch_kernel` (the ISM, PID and backstepping
followers, the cosines and sines of the headings, taken directly on stage 1 and by
rotation on stages 2 to 4) and the whole right-hand side of one of RK4 stages 2 to 4
(section 4.5.1: leader on constant inputs, one follower of each kind) is called
repeatedly from a compiled loop on random states of one chunk; the figure is CPU
nanoseconds per member and call (the median of five rounds), so that a change to one
loop shows in that loop's figure. Every stage runs the same member loops (their
separation and internals are stored on every stage, read on stage 1 only). The batch
figure itself (1,000 gain sets against one run) is :mod:`benchmarks.bench_speed`'s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from numba import njit

from formation_lib import _batch_kernel as BK
from formation_lib import _kernel as K


def _driver(fn):
    """A compiled loop calling ``fn(*args)`` ``reps`` times."""
    @njit(error_model="numpy")
    def drive(reps, args):
        for _ in range(reps):
            fn(*args)
    return drive


def _states(nb: int, seed: int = 1) -> dict:
    """Random states and parameters of leader + ISM, PID, backstepping (``[robot, column,
    member]``), within the ranges of section 4.5.1's runs."""
    rng = np.random.default_rng(seed)
    n = 4
    X = np.zeros((n, 3 + K.N_CTRL, nb))
    X[:, :3] = rng.uniform(-3.0, 3.0, (n, 3, nb))
    X[:, 3:] = rng.normal(0.0, 0.1, (n, K.N_CTRL, nb))
    P = np.zeros((n, K.N_PARAMS, nb))
    P[0, K.P_CONST_V] = 1.0
    P[0, K.P_CONST_OMEGA] = 0.2
    P[1, K.P_ISM_LAMBDA] = rng.uniform(0.5, 2.0, nb)
    P[1, K.P_ISM_K] = rng.uniform(4.0, 10.0, nb)
    P[1, K.P_ISM_EPSILON] = 0.01
    P[2, K.P_PID_KP] = rng.uniform(1.0, 4.0, nb)
    P[2, K.P_PID_KI] = rng.uniform(1.0, 6.0, nb)
    P[2, K.P_PID_KD] = rng.uniform(0.0, 0.4, nb)
    P[2, K.P_PID_TAU] = 0.02
    P[3, K.P_BS_K1] = rng.uniform(5.0, 15.0, nb)
    P[3, K.P_BS_K2] = rng.uniform(1.0, 4.0, nb)
    P[3, K.P_BS_K3] = rng.uniform(0.5, 2.0, nb)
    PD = rng.uniform(-np.pi, np.pi, (n, nb))
    C = np.full((n, nb), 0.1)
    ext = K.default_ext(np.full(n, 0.1))
    EXT = np.repeat(ext[:, :, None], nb, axis=2)
    return dict(X=X, P=P, P0=np.ascontiguousarray(P[0].T), SD=rng.uniform(1.0, 2.0, (n, nb)),
                PD=PD, PT=np.stack([np.cos(PD), np.sin(PD)], 1), C=C, EXT=EXT,
                TR=np.stack([np.cos(X[:, 2]), np.sin(X[:, 2])], 1),
                U=rng.uniform(0.5, 2.0, (n, 2, nb)), dX=np.zeros_like(X),
                AUX=np.zeros((n, K.N_AUX, nb)), SIG=np.zeros((n, K.N_SIG, nb)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=BK.CHUNK, help="members per call")
    parser.add_argument("--calls", type=int, default=2000, help="calls per round (2000)")
    args = parser.parse_args()
    nb = args.members
    s = _states(nb)
    X, U, dX, TR = s["X"], s["U"], s["dX"], s["TR"]
    Uo = np.zeros_like(U)
    # a stage's state: the step's headings turned by up to dt omega, omega up to 2 rad/s
    Xb = X.copy()
    Xb[:, 2] -= np.random.default_rng(3).uniform(-2e-3, 2e-3, (X.shape[0], nb))
    TRo = np.zeros_like(TR)

    def member(i):
        return (X[i], X[0], U[0], TR[i], TR[0], s["P"][i], s["SD"][i], s["PD"][i], s["PT"][i],
                s["C"][i], s["EXT"][i], 0, 0, 0, dX[i], Uo[i], s["AUX"][i], s["SIG"][i])

    cases = {
        "ISM member loop (boundary layer)": (BK._ism_members, (False, 0.5) + member(1)),
        "PID member loop (task space)": (BK._pid_members, (0, 0.5) + member(2)),
        "backstepping member loop": (BK._bs_members, (0.5,) + member(3)),
        "signals of one follower (recorded steps)": (BK._signal_members,
                                              (X[2], X[0], TR[2], TR[0], s["SD"][2],
                                               s["PD"][2], s["C"][2], s["SIG"][2])),
        "cosines and sines of one heading": (BK._trig_members, (X[1], TR[1], nb)),
        "the same, rotated from stage 1's (2-4)": (BK._rotated_members,
                                                   (X[1], Xb[1], TR[1], TRo[1], nb)),
        "right-hand side of stages 2-4 (4 robots)": (
            BK._rhs_lockstep,
            (0.5, 0.5, X, np.zeros(4, np.int64), np.array([K.KIND_MOTION, K.KIND_ISM, K.KIND_PID,
                                                           K.KIND_BS]),
             np.array([0, BK.ISM_BOUNDARY, 0, 0]), s["P"], s["P0"], s["SD"], s["PD"], s["PT"],
             s["C"], s["EXT"], np.zeros((1, 3)), 1, 0, 0, 0, 0, Xb, TR, 1, TRo, dX, Uo,
             s["AUX"], s["SIG"])),
    }
    drivers = {}
    for label, (fn, fargs) in cases.items():
        d = _driver(fn)
        d(2, fargs)  # compile
        drivers[label] = (d, fargs)
    figures: dict[str, list[float]] = {}
    for _ in range(5):
        for label, (d, fargs) in drivers.items():
            c0 = time.process_time()
            d(args.calls, fargs)
            figures.setdefault(label, []).append((time.process_time() - c0) / args.calls / nb)
    print(f"lockstep member loops, {nb} members per call, CPU ns per member and call "
          f"(median of 5 rounds of {args.calls} calls):")
    for label, v in figures.items():
        print(f"  {label:42s} {statistics.median(v) * 1e9:7.2f} ns (min {min(v) * 1e9:.2f})")
    try:
        print(f"  (1-minute load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)")
    except OSError:  # pragma: no cover - not on every platform
        pass


if __name__ == "__main__":
    main()
