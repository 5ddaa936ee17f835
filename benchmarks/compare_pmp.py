"""uavplan's A* side by side with python-motion-planning 2.1's A* on Moving AI problems.

python-motion-planning lives in its own venv (``benchmarks/venv-pmp``, gitignored), so it
cannot disturb the product's dependencies.  This file is both the driver (run with the
project's Python) and the worker (run by the driver with the venv's Python, ``--worker``),
so the two planners see the same voxel map and the same problems.

Both use 26-connected moves of cost 1, sqrt 2, sqrt 3 with no corner cutting
(python-motion-planning: ``Grid(strict_collision=True)``, ``AStar(diagonal=True)``).

    python benchmarks/compare_pmp.py --setup            # create the venv (needs PyPI)
    python benchmarks/compare_pmp.py [--map Simple] [--problems 100]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
VENV = HERE / "venv-pmp"
VPY = VENV / "bin" / "python"
DATA = HERE.parent / ".." / "shared" / "data" / "movingai3d"


def read_map_plain(path):
    """The .3dmap as a numpy bool array, without uavplan (the worker has no uavplan)."""
    import numpy as np

    with open(path) as f:
        W, H, D = map(int, f.readline().split()[1:])
        xyz = np.array(f.read().split(), dtype=np.int64).reshape(-1, 3)
    occ = np.zeros((W, H, D), bool)
    occ[xyz[:, 0], xyz[:, 1], xyz[:, 2]] = True
    return occ


def worker(map_path, problems):
    import numpy as np
    from python_motion_planning.common import TYPES, Grid
    from python_motion_planning.path_planner import AStar

    occ = read_map_plain(map_path)
    tm = np.zeros(occ.shape, np.int8)
    tm[occ] = TYPES.OBSTACLE
    grid = Grid(bounds=[[0, s] for s in occ.shape], resolution=1.0, type_map=tm, strict_collision=True)
    for s, g in problems:
        t0 = time.perf_counter()
        planner = AStar(map_=grid, start=tuple(s), goal=tuple(g), diagonal=True)
        t1 = time.perf_counter()
        _, info = planner.plan()
        t2 = time.perf_counter()
        print(json.dumps({"cost": info["cost"] if info["success"] else None, "setup_s": t1 - t0,
                          "time_s": t2 - t1, "expanded": len(info["expand"])}), flush=True)


def setup():
    if not VPY.exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    subprocess.run([str(VPY), "-m", "pip", "install", "-q", "python-motion-planning==2.1"], check=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--setup", action="store_true", help="create benchmarks/venv-pmp and install the package")
    ap.add_argument("--worker", nargs=2, metavar=("MAP", "PROBLEMS_JSON"), help=argparse.SUPPRESS)
    ap.add_argument("--map", default="Simple", help="Moving AI map name (default Simple)")
    ap.add_argument("--problems", type=int, default=100, help="problems, spread over the file (default 100)")
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker[0], json.loads(Path(a.worker[1]).read_text()))
    if a.setup:
        return setup()
    import tempfile

    import numpy as np

    sys.path.insert(0, str(HERE))
    from _stats import fmt

    from uavplan.planners._grid import grid_for
    from uavplan.planners.astar import search_cells
    from uavplan.world.movingai import read_3dmap, read_3dscen

    if not VPY.exists():
        sys.exit(f"{VENV} is missing: run `python {Path(__file__).name} --setup` first")
    mp = DATA / f"{a.map}.3dmap"
    scen = read_3dscen(DATA / f"{a.map}.3dmap.3dscen")
    picks = np.linspace(0, len(scen) - 1, a.problems).astype(int)
    probs = [(scen.start[i].tolist(), scen.goal[i].tolist()) for i in picks]
    world = read_3dmap(mp)
    grid, _ = grid_for(world, 0)
    search_cells(grid, scen.start[0], scen.goal[0])  # compile
    ours = []
    for s, g in probs:
        t0 = time.perf_counter()
        _, _, cost, exp, _ = search_cells(grid, s, g)
        ours.append((cost, time.perf_counter() - t0, exp))
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(probs, f)
    t0 = time.perf_counter()
    proc = subprocess.run([str(VPY), __file__, "--worker", str(mp), f.name], capture_output=True, text=True)
    Path(f.name).unlink()
    if proc.returncode != 0:
        sys.exit(f"python-motion-planning worker failed:\n{proc.stderr[-3000:]}")
    theirs = [json.loads(ln) for ln in proc.stdout.splitlines() if ln.startswith("{")]
    agree = sum(1 for (c, _, _), t in zip(ours, theirs)
                if t["cost"] is not None and abs(c - t["cost"]) <= 1e-4)
    opt = sum(1 for (c, _, _), i in zip(ours, picks) if abs(c - scen.optimal_cost[i]) <= 1e-4)
    opt_p = sum(1 for t, i in zip(theirs, picks) if t["cost"] is not None and abs(t["cost"] - scen.optimal_cost[i]) <= 1e-4)
    ratio = [t["time_s"] / o[1] for o, t in zip(ours, theirs)]
    print(f"map {a.map}, {len(probs)} problems spread over the scenario file")
    print(f"  uavplan A*:               time {fmt([o[1] for o in ours], 1000)} ms; "
          f"{opt}/{len(probs)} optimal")
    print(f"  python-motion-planning A*: time {fmt([t['time_s'] for t in theirs], 1000)} ms "
          f"(+ planner construction {fmt([t['setup_s'] for t in theirs], 1000)} ms); "
          f"{opt_p}/{len(probs)} optimal")
    print(f"  speed ratio per problem (theirs / ours): {fmt(ratio, 1, 1)}; total search time "
          f"{sum(t['time_s'] for t in theirs):.2f} s / {sum(o[1] for o in ours):.3f} s = "
          f"{sum(t['time_s'] for t in theirs) / sum(o[1] for o in ours):.0f}x")
    print(f"  costs agree within 1e-4: {agree}/{len(probs)}; expansions ours/theirs median "
          f"{np.median([o[2] for o in ours]):.0f}/{np.median([t['expanded'] for t in theirs]):.0f}")


if __name__ == "__main__":
    main()
