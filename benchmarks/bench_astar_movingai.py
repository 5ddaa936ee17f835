"""A* on the Moving AI 3D benchmarks (issue 3): every problem of Simple and Complex and
the first 1,000 of BC1 and DA1 (by default), cost checked against the file's optimal
cost within 1e-4.  Prints per map: mismatches, problems without a path, the median and
spread of the search time (wall clock and CPU time of this process, so a loaded machine
shows), expansions, and the grid build time; writes one CSV per map to
benchmarks/results/ (gitignored).

    python benchmarks/bench_astar_movingai.py [--maps Simple Complex BC1 DA1] [--limit N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _stats import fmt  # noqa: E402

from uavplan.planners._grid import grid_for  # noqa: E402
from uavplan.planners.astar import search_cells  # noqa: E402
from uavplan.world.movingai import read_3dmap, read_3dscen  # noqa: E402

DATA = HERE.parent / ".." / "shared" / "data" / "movingai3d"
DEFAULT_LIMIT = {"Simple": 10_000, "Complex": 10_000, "BC1": 1_000, "DA1": 1_000}


def run_map(name: str, limit: int | None):
    t0 = time.perf_counter()
    world = read_3dmap(DATA / f"{name}.3dmap")
    scen = read_3dscen(DATA / f"{name}.3dmap.3dscen")
    load_s = time.perf_counter() - t0
    grid, _ = grid_for(world, 0)
    n = min(limit or DEFAULT_LIMIT.get(name, len(scen)), len(scen))
    search_cells(grid, scen.start[0], scen.start[0])  # compile outside the timings
    wall, cpu, exp, mism, nopath = [], [], [], 0, 0
    lines = ["index,optimal_cost,cost,expanded,time_s,cpu_s"]
    for i in range(n):
        c0, t0 = time.process_time(), time.perf_counter()
        why, cells, cost, e, _ = search_cells(grid, scen.start[i], scen.goal[i])
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        exp.append(e)
        if cells is None:
            nopath += 1
        elif abs(cost - scen.optimal_cost[i]) > 1e-4:
            mism += 1
        lines.append(f"{i},{scen.optimal_cost[i]:.8f},{cost:.8f},{e},{wall[-1]:.6f},{cpu[-1]:.6f}")
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / f"astar_movingai_{name}.csv").write_text("\n".join(lines) + "\n")
    print(f"{name} ({'x'.join(map(str, grid.shape))}, load {load_s:.2f} s, grid {grid.build_s:.3f} s): "
          f"{n} problems, {mism} mismatches, {nopath} without a path", flush=True)
    print(f"  time  {fmt(wall, 1000)} ms (wall), total {sum(wall):.1f} s", flush=True)
    print(f"  cpu   {fmt(cpu, 1000)} ms", flush=True)
    print(f"  expanded {fmt(exp, 1, 0)}", flush=True)
    return mism + nopath


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", nargs="+", default=list(DEFAULT_LIMIT))
    ap.add_argument("--limit", type=int, help="problems per map (default: 10,000 / 10,000 / 1,000 / 1,000)")
    a = ap.parse_args()
    if not DATA.is_dir():
        sys.exit(f"{DATA} is missing (the Moving AI data lives in ../shared/data)")
    bad = sum(run_map(m, a.limit) for m in a.maps)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
