"""The Monte Carlo comparison of chapter 5.2 at full size: prints the table, asserts nothing.

Run with ``python benchmarks/ch5_montecarlo.py`` (``--runs 1000`` by default;
``--runs 150`` reproduces the notebook's table exactly, same seed).

The conditions are those of the notebook ``ch5-2-fair-comparison``: the run of
the thesis' section 4.5.1 (``analysis-fixed`` at dt = 2 ms), ``ROBOT_LIMITS`` and
the controllers sampled at 50 Hz; per draw, initial poses moved by up to
+-0.3 m and +-0.3 rad, c_model off by up to +-20 %, constant disturbances of up
to +-0.1 m/s and +-0.2 rad/s, measurement noise of 5 mm and 5 mrad. Prints the
median [90th percentile] (rank) of every metric per controller, the number of
stopped runs and the wall time.
"""

from __future__ import annotations

import argparse
import time

import formation_lib as fl
from formation_lib.studies import montecarlo as mc

KEYS = ("ITAE_sigma", "ITAE_phi", "ITAE_position", "t_conv_sigma", "peak_v", "peak_omega",
        "tv_omega", "energy", "wheel_variation", "min_leader_distance")

UNCERTAINTY = mc.Uncertainty(position_spread=0.3, heading_spread=0.3, c_model_spread=0.2,
                             v_bias_spread=0.1, omega_bias_spread=0.2,
                             noise_position_std=0.005, noise_heading_std=0.005)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000, help="draws per controller")
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args()
    base = fl.load_scenario("analysis-fixed").replace(dt=0.002)
    t0 = time.perf_counter()
    res = mc.run_monte_carlo(base, UNCERTAINTY, args.runs, seed=args.seed,
                             extra=mc.robot_profile(rate=50.0), record_every=5, tol=0.02,
                             mode="absolute")
    wall = time.perf_counter() - t0
    med = res.summary(KEYS, "median")
    p90 = res.summary(KEYS, "p90")
    ranks = res.ranking(KEYS, "median")
    names = res.followers
    print(f"{args.runs} draws per controller, seed {args.seed}: "
          f"{3 * args.runs} runs in {wall:.1f} s; stopped runs {res.failures()}")
    print(f"{'metric':22s}" + "".join(f"{n:>28s}" for n in names))
    for k in KEYS:
        cells = "".join(f"{f'{med[n][k]:.3g} [{p90[n][k]:.3g}] ({ranks[k][n]})':>28s}"
                        for n in names)
        print(f"{k:22s}{cells}")
    print(f"{'sum of ranks':22s}" + "".join(f"{sum(ranks[k][n] for k in KEYS):>28d}"
                                            for n in names))


if __name__ == "__main__":
    main()
