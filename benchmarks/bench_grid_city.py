"""A* and ACO on paper cities (issue 3 targets: A* at 2 m median <= 0.25 s including
the grid build; ACO median <= 2 s with a path at most 15 % longer than A*'s).

Every city is a fresh World, so A*'s `time_s` includes voxelizing it (the grid is then
cached on the World; the build time is also reported on its own).  Prints medians and
spreads of wall time and CPU time of this process (the machine may be shared), searched
states, success rates and the ACO / A* length ratios (raw and smoothed).

    python benchmarks/bench_grid_city.py [--cities 30] [--aco-seeds 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _stats import fmt  # noqa: E402

import uavplan  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cities", type=int, default=30)
    ap.add_argument("--aco-seeds", type=int, default=1, help="ACO runs per city (seeds 0..N-1)")
    a = ap.parse_args()
    for m in ("astar", "aco"):
        uavplan.api.warmup(m)
    A = {"time": [], "cpu": [], "grid": [], "searched": [], "len": [], "slen": [], "ok": 0}
    C = {"time": [], "cpu": [], "searched": [], "ratio": [], "sratio": [], "ok": 0, "runs": 0}
    for city in range(a.cities):
        w = uavplan.paper_city(city)
        c0 = time.process_time()
        r = uavplan.plan(w, method="astar")
        A["cpu"].append(time.process_time() - c0 - r.metrics["smoothing_time_s"])
        A["time"].append(r.metrics["time_s"])
        A["grid"].append(r.extra["grid_build_s"])
        A["searched"].append(r.metrics["searched"])
        A["ok"] += r.success
        if r.success:
            A["len"].append(r.metrics["length_m"])
            A["slen"].append(r.metrics["smoothed_length_m"])
        for seed in range(a.aco_seeds):
            c0 = time.process_time()
            q = uavplan.plan(w, method="aco", seed=seed)
            C["cpu"].append(time.process_time() - c0 - q.metrics["smoothing_time_s"])
            C["time"].append(q.metrics["time_s"])
            C["searched"].append(q.metrics["searched"])
            C["runs"] += 1
            C["ok"] += q.success
            if q.success and r.success:
                C["ratio"].append(q.metrics["length_m"] / r.metrics["length_m"])
                C["sratio"].append(q.metrics["smoothed_length_m"] / r.metrics["smoothed_length_m"])
        print(f"city {city}: A* {r.metrics['time_s']:.3f} s ({r.metrics['searched']} expanded, "
              f"{r.metrics['length_m']:.1f} m)  ACO {q.metrics['time_s']:.3f} s "
              f"({q.metrics['length_m']:.1f} m)", flush=True)
    print(f"\nA* at 2 m on {a.cities} paper cities: success {A['ok']}/{a.cities}")
    print(f"  time_s (incl. grid) {fmt(A['time'])} s")
    print(f"  cpu_s               {fmt(A['cpu'])} s")
    print(f"  grid build          {fmt(A['grid'], 1000, 1)} ms")
    print(f"  expanded            {fmt(A['searched'], 1, 0)}")
    print(f"  length              {fmt(A['len'], 1, 1)} m, smoothed {fmt(A['slen'], 1, 1)} m")
    print(f"ACO (defaults, 5 m) {C['runs']} runs: success {C['ok']}/{C['runs']}")
    print(f"  time_s (incl. grid) {fmt(C['time'])} s")
    print(f"  cpu_s               {fmt(C['cpu'])} s")
    print(f"  cells visited       {fmt(C['searched'], 1, 0)}")
    print(f"  length / A*'s       {fmt(C['ratio'])} (raw), {fmt(C['sratio'])} (smoothed); "
          f"over 1.15: {sum(x > 1.15 for x in C['ratio'])}")


if __name__ == "__main__":
    main()
