"""Cost per robot-step against the number of robots (issues 12 and 13).

Backstepping followers (the line-bs gains) in their slots behind a leader driving
straight at 1 m/s, 2 s at dt = 1 ms, recorded every 10 steps, in two trees:

* chain: a line abreast built link by link, each follower 0.6 m to the left of
  the one before (string stable: the slot is beside, not behind, its leader);
* star: every follower keeps its own slot to the leader, on rings of 24 slots.

Prints microseconds per robot-step and the ratio to the smallest formation; the
target of issue 13 is a ratio <= 1.5 at 300 robots. Figures, no verdict on wall
time: machines differ 3-4x and the ratio is what carries over.

Usage: ``python benchmarks/bench_scaling.py [--sizes 3 30 300 3000] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import math
import time

import formation_lib as fl
from formation_lib.studies.formations import slot_geometry


def scenario(n_robots: int, tree: str) -> fl.Scenario:
    slots, parents = [], []
    for k in range(n_robots - 1):
        if tree == "chain":
            slots.append((0.0, 0.6 * (k + 1)))
            parents.append(k - 1)
        else:
            ring, slot = divmod(k, 24)
            r = 0.8 * (ring + 1)
            ang = math.pi / 2 + 2 * math.pi * slot / 24 + 0.1 * ring
            slots.append((r * math.cos(ang), r * math.sin(ang)))
            parents.append(-1)
    c = 0.2
    sigma_d, phi_d = slot_geometry(slots, parents, c)
    spec = fl.load_scenario("line-bs").to_dict()
    proto = spec["followers"][0]
    spec.update(name=f"{tree}-{n_robots}", duration=2.0, dt=0.001, c=c)
    spec["leader"]["motion"] = {"kind": "constant", "v": 1.0, "omega": 0.0}
    spec["leader"]["pose"] = [0.0, 0.0, 0.0]
    spec["followers"] = [
        {**proto, "name": f"F{k + 1}", "leader": "leader" if p < 0 else f"F{p + 1}",
         "sigma_d": float(sigma_d[k]), "phi_d": float(phi_d[k]),
         "pose": [slots[k][0] - c, slots[k][1], 0.0]}
        for k, p in enumerate(parents)]
    return fl.scenario_from_dict(spec)


def per_robot_step(n_robots: int, tree: str, repeat: int) -> float:
    sc = scenario(n_robots, tree)
    fl.simulate(sc, record_every=10)
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fl.simulate(sc, record_every=10)
        best = min(best, time.perf_counter() - t0)
    steps = round(sc.duration / sc.dt)
    return best / (steps * n_robots) * 1e6


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[3, 30, 300, 3000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    for tree in ("chain", "star"):
        first = None
        for n in args.sizes:
            us = per_robot_step(n, tree, args.repeat)
            first = first or us
            verdict = ""
            if n == 300:
                verdict = (f"  (target <= 1.5x at 300: "
                           f"{'meets' if us / first <= 1.5 else 'MISSES'})")
            print(f"{tree:5s} {n:5d} robots: {us:6.2f} us per robot-step, "
                  f"{us / first:5.2f}x the {args.sizes[0]}-robot cost{verdict}")


if __name__ == "__main__":
    main()
