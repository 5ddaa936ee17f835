"""Core benchmark (issue 2): dRRT and RRT on 30 paper cities, side by side in one run.

Prints median and spread of search time, smoothing time, states searched and success,
the numba compile time of a cold process and the load time of a cached one, and the
wall time of a second `uavplan plan` process.  Usage:
    python benchmarks/bench_core.py [--cities 30] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _stats import fmt  # noqa: E402

import uavplan  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def run_planners(cities: int, repeat: int):
    rows = {m: {"time_s": [], "smoothing_time_s": [], "searched": [], "success": [], "length_m": []}
            for m in ("drrt", "rrt")}
    for m in rows:
        uavplan.plan(uavplan.paper_city(0), method=m)  # compile outside the timings
    for seed in range(cities):
        w = uavplan.paper_city(seed)
        for m in rows:  # interleaved, so both see the same machine load
            # the search time of a city is the median of `repeat` identical runs (same seed)
            ts, ss = [], []
            for _ in range(repeat):
                r = uavplan.plan(w, method=m, seed=seed)
                ts.append(r.metrics["time_s"])
                ss.append(r.metrics["smoothing_time_s"])
            rows[m]["time_s"].append(float(np.median(ts)))
            rows[m]["smoothing_time_s"].append(float(np.median(ss)))
            rows[m]["searched"].append(r.metrics["searched"])
            rows[m]["success"].append(r.success)
            rows[m]["length_m"].append(r.metrics["length_m"])
    return rows


def process_times():
    """Cold (empty numba cache) and warm (cached) compile times, in fresh processes."""
    code = ("import time, uavplan; t=time.perf_counter(); "
            "r=uavplan.plan(uavplan.paper_city(0), method='drrt'); "
            "print(r.extra['jit_time_s'], time.perf_counter()-t)")
    out = {}
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for label in ("cold", "cached"):
            p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            jit, total = map(float, p.stdout.split())
            out[label] = (jit, total)
    # a second `uavplan plan` process (the project's own on-disk cache, already warm)
    exe = Path(sys.executable).with_name("uavplan")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "uavplan"]
    subprocess.run(cmd + ["plan"], capture_output=True, check=True)
    walls = []
    for _ in range(5):
        t = time.perf_counter()
        subprocess.run(cmd + ["plan"], capture_output=True, check=True)
        walls.append(time.perf_counter() - t)
    out["plan_process_s"] = walls
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cities", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-process", action="store_true", help="skip the process start-up measurements")
    a = ap.parse_args()
    print(f"uavplan {uavplan.__version__} core benchmark: {a.cities} paper cities, median of {a.repeat} "
          f"repeats per city, machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    rows = run_planners(a.cities, a.repeat)
    for m, r in rows.items():
        print(f"\n{m}")
        print(f"  time_s (ms)           {fmt(r['time_s'], 1e3)}")
        print(f"  smoothing_time_s (ms) {fmt(r['smoothing_time_s'], 1e3)}")
        print(f"  searched              {fmt(r['searched'], 1, 0)}")
        print(f"  length_m              {fmt(r['length_m'], 1, 1)}")
        print(f"  success               {sum(r['success'])}/{len(r['success'])}")
    ratio = np.array(rows["rrt"]["time_s"]) / np.array(rows["drrt"]["time_s"])
    print(f"\nper-city ratio rrt/drrt search time: {fmt(ratio, 1, 2)}")
    if not a.no_process:
        pt = process_times()
        print(f"\nnumba JIT, cold process (empty cache): {pt['cold'][0]:.2f} s "
              f"(process total to first plan {pt['cold'][1]:.2f} s)")
        print(f"numba JIT, cached process:             {pt['cached'][0]:.2f} s "
              f"(process total to first plan {pt['cached'][1]:.2f} s)")
        print(f"second `uavplan plan` process wall time: {fmt(pt['plan_process_s'], 1, 2)} s")


if __name__ == "__main__":
    main()
