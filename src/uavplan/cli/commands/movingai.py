"""``uavplan movingai MAP.3dmap SCEN.3dscen``: run a Moving AI 3D scenario file with A*
and compare every cost with the optimal cost the file gives."""

from __future__ import annotations

import csv
import io
import math
import sys
import time

import numpy as np

from .._args import CSV, check_distinct_files, check_out_path

TOLERANCE = 1e-4
COLUMNS = ["index", "start", "goal", "optimal_cost", "cost", "expanded", "time_s"]


def register(sub):
    p = sub.add_parser(
        "movingai", help="run Moving AI 3D benchmark problems with A* and check the optimal costs",
        description="Runs the problems of a .3dscen file (in file order) with A* (26-connected, no corner "
                    "cutting) on the .3dmap, checks each cost against the file's optimal cost (within 1e-4) "
                    "and each path's segments against the voxels. Exit 0 when every problem matches, 1 when "
                    "any problem has no path, a different cost or an invalid path.")
    p.add_argument("map", metavar="MAP.3dmap", help="Moving AI voxel map")
    p.add_argument("scen", metavar="SCEN.3dscen", help="Moving AI scenario file for that map")
    p.add_argument("--limit", type=int, help="run only the first N problems")
    p.add_argument("--out", metavar="RESULTS.csv", help="write one row per problem (CSV)")
    p.add_argument("--time-limit", type=float, default=60.0, help="seconds per problem (default 60)")
    p.set_defaults(func=run)


def _fmt(ijk) -> str:
    return " ".join(str(int(v)) for v in ijk)


def run(args) -> int:
    from ...errors import InputError
    from ...planners import occupancy_grid
    from ...planners.astar import search_cells
    from ...world.movingai import read_3dmap, read_3dscen

    out = check_out_path(args.out, CSV, kind="the results table") if args.out else None
    check_distinct_files([("--out", args.out)], [("MAP", args.map), ("SCEN", args.scen)])
    if args.limit is not None and args.limit < 0:
        raise InputError(f"--limit must be >= 0, got {args.limit}")
    if not (args.time_limit > 0 and math.isfinite(args.time_limit)):
        raise InputError(f"--time-limit must be a positive number of seconds, got {args.time_limit}")
    world = read_3dmap(args.map)
    scen = read_3dscen(args.scen)
    n = len(scen) if args.limit is None else min(args.limit, len(scen))
    dims = np.asarray(world.voxels.shape)
    for i in range(n):
        for what, c in (("start", scen.start[i]), ("goal", scen.goal[i])):
            if np.any(c >= dims):
                raise InputError(f"{args.scen}: line {i + 3}: {what} {_fmt(c)} is outside the map "
                                 f"{_fmt(dims)} of {args.map}")
    grid = occupancy_grid(world, 0)
    if n:
        search_cells(grid, scen.start[0], scen.start[0])  # compile before timing
    rows, times = [], []
    mismatches = no_path = invalid = 0
    for i in range(n):
        t0 = time.perf_counter()
        why, cells, cost, expanded, _ = search_cells(grid, scen.start[i], scen.goal[i],
                                                     time_limit_s=args.time_limit)
        dt = time.perf_counter() - t0
        times.append(dt)
        if cells is None:
            no_path += 1
        else:
            if abs(cost - scen.optimal_cost[i]) > TOLERANCE:
                mismatches += 1
            if not world.path_free(grid.centres(cells)):
                invalid += 1
        rows.append([i, _fmt(scen.start[i]), _fmt(scen.goal[i]), f"{scen.optimal_cost[i]:.8f}",
                     "" if cells is None else f"{cost:.8f}", expanded, f"{dt:.6f}"])
    if out is not None:
        from ..._io import atomic_write_text

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        w.writerows(rows)
        atomic_write_text(out, buf.getvalue())
    med = float(np.median(times)) if times else float("nan")
    print(f"{args.map}: {n} problems, {mismatches} mismatches (|cost - optimal| > {TOLERANCE:g}), "
          f"{no_path} without a path, {invalid} invalid paths; median time {1000 * med:.3f} ms")
    if scen.map_name and not str(args.map).endswith(scen.map_name):
        print(f"note: {args.scen} names the map {scen.map_name!r}", file=sys.stderr)
    if out is not None:
        print(f"wrote {out}")
    return 0 if mismatches == no_path == invalid == 0 else 1
