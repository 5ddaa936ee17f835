"""Time of the energy A* search alone (cost="energy", corner costs, issue 14) on the
worlds of bench_energy.py's family run, in still air and a 5 m/s head / cross / tail wind.

bench_energy.py reports plan()'s time_s, which also holds the shortest search at 2 m, its
shortcut and both routes flown; this times only the planner's solve() (the backward
search that makes the heuristic included), after its prepare() (the grid and the corner
table, as plan() does before its clock).  Wall and thread CPU time, expansions, and the
backward search's share, per search.

    python benchmarks/bench_energy_search.py [--cities 6] [--lowrise 4] [--energy-res 4]
        [--out benchmarks/results/energy_search.md]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _stats import fmt  # noqa: E402
from bench_energy import ALPHA, SKIP_FAMILIES, WIND_REL, lowrise  # noqa: E402

import uavplan  # noqa: E402
from uavplan.flight import energy as en  # noqa: E402
from uavplan.flight import load_vehicle  # noqa: E402
from uavplan.flight.wind import Wind  # noqa: E402
from uavplan.planners.astar import PARAMS, prepare, solve  # noqa: E402
from uavplan.planners.base import Problem  # noqa: E402


def worlds(cities, lowrises):
    from uavplan.world.families import family_names, family_world

    out = [("paper", s, uavplan.paper_city(s)) for s in range(cities)]
    out += [("lowrise", s, lowrise(s)) for s in range(lowrises)]
    for name in family_names(True):
        if name == "paper" or name in SKIP_FAMILIES:
            continue
        try:
            out.append((name, 0, family_world(name, 0)))
        except Exception as e:  # a real-city family without its data
            print(f"family {name} left out: {e}", flush=True)
    return out


def timed_search(world, wind, veh, res):
    """solve() of the energy search; like bench_energy.py, again on the world's own grid
    when the coarse grid cannot place an endpoint."""
    params = {p.name: p.default for p in PARAMS} | {"cost": "energy", "energy_resolution": res, "turn_cost": True}
    pb = Problem(world, world.start, world.goal, edge_cost=en.EnergyCost(veh, wind))
    for _ in range(2):
        prepare(pb, params)
        t0, c0 = time.perf_counter(), time.thread_time()
        out = solve(pb, params, 0)
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        if out.success or "grid cell" not in out.message:
            break
        params["energy_resolution"] = 0.0
    return out, wall, cpu, params["energy_resolution"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cities", type=int, default=6)
    ap.add_argument("--lowrise", type=int, default=4)
    ap.add_argument("--energy-res", type=float, default=4.0)
    ap.add_argument("--out", default=str(HERE / "results" / "energy_search.md"))
    args = ap.parse_args()
    veh = load_vehicle("matrice100")
    ws = worlds(args.cities, args.lowrise)
    timed_search(ws[0][2], Wind(), veh, args.energy_res)  # compile and load outside the timings
    load0 = os.getloadavg()[0]
    rows = []
    for kind, seed, w in ws:
        bearing = float(np.degrees(np.arctan2(w.goal[0] - w.start[0], w.goal[1] - w.start[1]))) % 360.0
        conds = [("still", Wind())] + [(f"wind {n}", Wind(5.0, (bearing + d) % 360.0, ALPHA)) for n, d in WIND_REL]
        for cond, wind in conds:
            out, wall, cpu, res = timed_search(w, wind, veh, args.energy_res)
            r = dict(kind=kind, seed=seed, cond=cond, ok=out.success, msg=out.message, wall=wall, cpu=cpu,
                     res=res or "world", exp=out.searched, dom=out.extra.get("states_dominated", 0),
                     back=out.extra.get("cost_to_go_s", 0.0), load=os.getloadavg()[0])
            rows.append(r)
            print(f"{kind} {seed} {cond}: {'ok' if r['ok'] else r['msg']} wall {wall:.2f} s cpu {cpu:.2f} s "
                  f"expanded {r['exp']} backward {r['back']:.2f} s load {r['load']:.1f}", flush=True)
    write_report(rows, load0, Path(args.out), args)


def write_report(rows, load0, out: Path, args):
    ok = [r for r in rows if r["ok"]]
    lines = ["# Energy A* search time (benchmarks/bench_energy_search.py)", "",
             f"Run: `python benchmarks/bench_energy_search.py {' '.join(sys.argv[1:])}`.  A* with cost=\"energy\" "
             f"and corner costs (turn_cost) at {args.energy_res:g} m (the world's own grid where that cannot "
             "place an endpoint), DJI Matrice 100, still air or 5 m/s at 10 m (power law alpha "
             f"{ALPHA}) from the goal's bearing (head), 90 degrees off (cross), behind (tail).  Only the "
             "planner's solve() is timed (the heuristic's backward search included).  Load average (1 min) "
             f"at the start / end: {load0:.1f} / {os.getloadavg()[0]:.1f} (2 cores, shared).", "",
             f"Searches: {len(rows)}, with a route: {len(ok)}"
             + "".join(f"; {r['kind']} {r['seed']} {r['cond']}: {r['msg']}" for r in rows if not r["ok"]) + ".", "",
             f"- wall time: {fmt([r['wall'] for r in ok], 1, 2)} s",
             f"- thread CPU time: {fmt([r['cpu'] for r in ok], 1, 2)} s",
             f"- of which the backward search (wall): {fmt([r['back'] for r in ok], 1, 2)} s",
             f"- states expanded: {fmt([r['exp'] for r in ok], 1, 0)}; popped but dominated: "
             f"{fmt([r['dom'] for r in ok], 1, 0)}", "",
             "| world | condition | grid (m) | wall (s) | CPU (s) | backward (s) | expanded | load |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['kind']} {r['seed']} | {r['cond']} | {r['res']} | {r['wall']:.2f} | {r['cpu']:.2f} | "
                     f"{r['back']:.2f} | {r['exp']} | {r['load']:.1f} |")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:12]))


if __name__ == "__main__":
    main()
