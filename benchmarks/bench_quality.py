"""Path quality and speed per planner on the paper's random cities (issue 5).

For each planner, on cities 0..N-1 (planner seed = city seed): median (and IQR) of the
raw length, the smoothed/post-processed length, the smoothed max turn (10 m
resampling), the smoothed turns over 45 deg, search / smoothing / total time, and the
rate of cities where the smoothed max turn is <= 45 deg.  The paper-faithful ``drrt``
(B-spline) and the post-processed planners are reported side by side, so that the
paper's figures and ours stay apart.

    .venv/bin/python benchmarks/bench_quality.py [--cities 30] [--budget 1.0] [--json out.json]

``--budget`` is the time given to RRT* and Informed RRT*.  JIT compilation is excluded
(``plan`` reports it apart); the machine's load is printed with the results.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

import uavplan


def _stats(v):
    v = np.asarray([x for x in v if x is not None], float)
    if v.size == 0:
        return None
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "min": float(v.min()),
            "max": float(v.max()), "n": int(v.size)}


def run(cities: int, budget: float):
    planners = [
        ("drrt (paper, B-spline)", "drrt", {}),
        ("drrt_plus", "drrt_plus", {}),
        ("rrt_connect", "rrt_connect", {}),
        (f"rrt_star {budget:g} s", "rrt_star", {"time_limit_s": budget}),
        (f"informed_rrt_star {budget:g} s", "informed_rrt_star", {"time_limit_s": budget}),
    ]
    worlds = [uavplan.paper_city(s) for s in range(cities)]
    for w in worlds:
        w.model  # build the compiled models before timing anything
    rows = {}
    for label, method, opts in planners:
        uavplan.plan(worlds[0], method=method, seed=0, **{**opts, **({"time_limit_s": 0.01} if "time_limit_s" in opts else {})})
        recs = []
        for s, w in enumerate(worlds):
            r = uavplan.plan(w, method=method, seed=s, **opts)
            m = r.metrics
            recs.append({"success": r.success, "length_m": m["length_m"],
                         "smoothed_length_m": m["smoothed_length_m"],
                         "smoothed_max_turn_deg": m["smoothed_max_turn_deg"],
                         "smoothed_turns_over_45": m["smoothed_turns_over_45"],
                         "time_ms": 1e3 * m["time_s"], "smoothing_ms": 1e3 * m["smoothing_time_s"],
                         "total_ms": 1e3 * m["total_time_s"]})
        ok = [x for x in recs if x["success"]]
        row = {k: _stats([x[k] for x in ok]) for k in recs[0] if k != "success"}
        row["success_rate"] = len(ok) / len(recs)
        turns = [x["smoothed_max_turn_deg"] for x in ok if x["smoothed_max_turn_deg"] is not None]
        row["turn_le_45_rate"] = float(np.mean(np.asarray(turns) <= 45.0)) if turns else None
        rows[label] = row
        print(f"  done {label}", file=sys.stderr, flush=True)
    return rows


def table(rows) -> str:
    head = (f"{'planner':<26} {'ok':>5} {'raw m':>7} {'smooth m':>9} {'IQR':>13} {'max turn':>8} "
            f"{'>45':>4} {'<=45 %':>6} {'search ms':>9} {'smooth ms':>9} {'total ms':>9} {'IQR':>13}")
    lines = [head, "-" * len(head)]
    for label, r in rows.items():
        sl, tt = r["smoothed_length_m"], r["total_ms"]
        lines.append(
            f"{label:<26} {100 * r['success_rate']:>4.0f}% {r['length_m']['median']:>7.1f} {sl['median']:>9.1f} "
            f"{sl['q1']:>6.1f}-{sl['q3']:<6.1f} {r['smoothed_max_turn_deg']['median']:>8.1f} "
            f"{r['smoothed_turns_over_45']['median']:>4.0f} {100 * r['turn_le_45_rate']:>6.0f} "
            f"{r['time_ms']['median']:>9.3f} {r['smoothing_ms']['median']:>9.3f} {tt['median']:>9.3f} "
            f"{tt['q1']:>6.2f}-{tt['q3']:<6.2f}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cities", type=int, default=30)
    ap.add_argument("--budget", type=float, default=1.0, help="seconds for RRT* / Informed RRT*")
    ap.add_argument("--json", help="also write the figures here")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = run(a.cities, a.budget)
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    print(f"{a.cities} paper cities; {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {load}; {time.perf_counter() - t0:.0f} s")
    print(table(rows))
    plus = rows["drrt_plus"]["smoothed_length_m"]["median"]
    inf_label = [k for k in rows if k.startswith("informed")][0]
    inf_raw = rows[inf_label]["length_m"]["median"]
    inf_pp = rows[inf_label]["smoothed_length_m"]["median"]
    print(f"drrt_plus median length vs {inf_label}: {100 * (plus / inf_raw - 1):+.1f} % (its raw path), "
          f"{100 * (plus / inf_pp - 1):+.1f} % (its post-processed path)")
    if a.json:
        from uavplan._io import write_json

        write_json(a.json, {"cities": a.cities, "budget_s": a.budget, "load_average": load, "rows": rows})


if __name__ == "__main__":
    main()
