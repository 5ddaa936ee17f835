"""How planning cost grows with the city (issue 6): 60, 600 and 6,000 buildings, and Moving AI BC1.

* Cities: ``scaled_city(n, seed)`` - the paper city's density on a grown square (500 m,
  1.65 km, 5.2 km), start (10, 10, 1), goal near the opposite corner.
* Moving AI BC1 (853 x 245 x 321 voxels): problems spread over the scenario file's
  difficulty buckets, start/goal at voxel centres.
* Planners: drrt, drrt_plus, astar (whichever are registered).  A* plans at its default
  2 m resolution where the search grid fits its memory budget, else at the finest of
  4, 8, 16 m that fits (the table says which).
* Segment test cost: the same number of random 10 m segments in every city size, and the
  XY index's cells and items per cell: a test visits a few cells, never all buildings.
* Start-up: ``uavplan plan`` in a fresh process with an empty numba cache (compile), then
  again with that cache (load), wall time of each and the JIT seconds the result reports.

Writes ``benchmarks/results/scale.md`` and ``scale.png`` (the CSV of every run is
gitignored).  Usage:
    python benchmarks/scale.py [--seeds 10] [--astar-seeds 3] [--bc1 10] [--repeat 3] [--no-startup]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _stats import spread  # noqa: E402

import uavplan  # noqa: E402
from uavplan import planners  # noqa: E402
from uavplan._io import atomic_write_bytes, atomic_write_text  # noqa: E402
from uavplan.errors import PlanningLimitError  # noqa: E402
from uavplan.world import collision as C  # noqa: E402
from uavplan.world.city import scaled_city  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / ".." / "shared" / "data" / "movingai3d"
SIZES = (60, 600, 6000)
WANTED = ("drrt", "drrt_plus", "astar")
ASTAR_RESOLUTIONS = (0.0, 4.0, 8.0, 16.0)  # 0 = the planner's default (2 m on cities)


def plan_row(world, method, seed, start=None, goal=None, repeat=1, **opts) -> dict:
    """One planner on one problem; times are the median of ``repeat`` identical runs
    (same seed, same path)."""
    times = []
    for _ in range(max(1, repeat)):
        r = uavplan.plan(world, start, goal, method=method, seed=seed, **opts)
        times.append((r.metrics["time_s"], r.metrics["total_time_s"]))
    m = dict(r.metrics)
    m["time_s"] = float(np.median([t[0] for t in times]))
    m["total_time_s"] = float(np.median([t[1] for t in times]))
    ok = bool(r.success) and world.first_collision(r.path) == -1
    if ok and r.smoothed_path is not None:
        ok = world.first_collision(r.smoothed_path) == -1
    delivered = None
    if ok:
        delivered = m["smoothed_length_m"] if m["smoothed_length_m"] is not None else m["length_m"]
    return {"planner": method, "success": ok, "time_s": m["time_s"], "total_time_s": m["total_time_s"],
            "length_m": m["length_m"] if ok else None, "delivered_m": delivered, "searched": m["searched"],
            "message": r.message}


def plan_astar(world, seed, start=None, goal=None, time_limit=60.0) -> dict:
    """A* at the finest resolution whose grid fits the planner's memory budget."""
    last = None
    for res in ASTAR_RESOLUTIONS:
        try:
            row = plan_row(world, "astar", seed, start, goal, resolution=res, time_limit_s=time_limit)
            row["resolution"] = res or "default"
            return row
        except PlanningLimitError as e:
            last = str(e)
    return {"planner": "astar", "success": False, "time_s": None, "total_time_s": None, "length_m": None,
            "delivered_m": None, "searched": 0, "message": f"refused at every resolution: {last}",
            "resolution": None}


def segment_cost(world, n=100_000, repeat=5, seed=0) -> float:
    """Median seconds per exact segment test over random 10 m segments in the world."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(world.lo, world.hi, (n, 3))
    P[:, 2] = rng.uniform(0.0, 300.0, n)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    Q = np.clip(P + 10.0 * d, world.lo, world.hi)
    world.segments_free(P[:10], Q[:10])
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        world.segments_free(P, Q)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)) / n


def index_stats(world) -> dict:
    """Cells of the XY obstacle index and how many obstacles each lists."""
    F, I = world.model
    nx, ny = int(I[C.I_NX]), int(I[C.I_NY])
    per = C.index_cell_counts(world.model)
    return {"cells": nx * ny, "cell_m": float(F[C.F_CELL]), "max_items": int(per.max()),
            "mean_items": float(per.mean())}


def bc1_problems(k: int):
    """k problems of BC1 spread evenly over the scenario list (it is sorted by difficulty)."""
    from uavplan.world.movingai import read_3dscen

    scen = read_3dscen(DATA / "BC1.3dmap.3dscen")
    idx = np.linspace(0, len(scen) - 1, k).round().astype(int)
    return [(int(i), scen.start[i] + 0.5, scen.goal[i] + 0.5, float(scen.optimal_cost[i])) for i in idx]


def startup(method="drrt_plus") -> dict:
    """Wall time of `uavplan plan` in a new process: empty numba cache, then that cache."""
    exe = Path(sys.executable).parent / "uavplan"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "uavplan"]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        for tag in ("cold", "cached", "cached_again"):
            res = Path(tmp) / f"{tag}.json"
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            p = subprocess.run(cmd + ["plan", "--planner", method, "--seed", "0", "--out", str(res)],
                               env=env, capture_output=True, text=True)
            wall = time.perf_counter() - t
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            # CPU seconds of the child: what the process costs, whatever else the machine runs
            cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
            jit = None
            if p.returncode == 0 and res.exists():
                jit = json.loads(res.read_text()).get("extra", {}).get("jit_time_s")
            out[tag] = {"wall_s": wall, "cpu_s": cpu, "jit_s": jit, "rc": p.returncode,
                        "stderr": p.stderr.strip()[-300:]}
    return out


def plot(rows, path: Path, names):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for n in names:
        xs, ys = [], []
        for size in SIZES:
            v = [r["total_time_s"] for r in rows if r["planner"] == n and r["world"] == f"city{size}"
                 and r["success"]]
            if v:
                xs.append(np.mean([r["buildings"] for r in rows if r["world"] == f"city{size}"]))
                ys.append(1e3 * np.median(v))
        if xs:
            a.plot(xs, ys, "o-", label=n)
        if n == "astar":  # its grid is coarsened to fit memory: say so at each point
            for x, y, size in zip(xs, ys, SIZES):
                res = {str(r.get("resolution")) for r in rows if r["planner"] == n and r["world"] == f"city{size}"}
                a.annotate("grid " + "/".join(sorted("2 m" if v == "default" else f"{float(v):g} m" for v in res)),
                           (x, y), textcoords="offset points", xytext=(4, -12), fontsize=7)
        ok = [r for r in rows if r["planner"] == n and r["success"]]
        city = [r for r in ok if r["world"].startswith("city")]
        bc1 = [r for r in ok if r["world"] == "BC1"]
        line = b.scatter([r["delivered_m"] for r in city], [1e3 * r["total_time_s"] for r in city], s=12,
                         label=f"{n} (cities)")
        if bc1:
            b.scatter([r["delivered_m"] for r in bc1], [1e3 * r["total_time_s"] for r in bc1], s=22, marker="x",
                      color=line.get_facecolor()[0], label=f"{n} (BC1)")
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylabel("median total time per plan (ms)" if ax is a else "total time per plan (ms)")
    a.set_xlabel("buildings in the city")
    b.set_xlabel("delivered path length (m)")
    a.set_title("time vs city size (median over seeds)")
    b.set_title("time vs path length (every run)")
    a.legend(fontsize=8)
    b.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    with tempfile.NamedTemporaryFile(suffix=".png", delete=False) as f:
        tmp = f.name
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, Path(tmp).read_bytes())
    os.unlink(tmp)


def _c(values, scale=1.0, digits=2):
    s = spread(values)
    if s["n"] == 0:
        return "n/a"
    f = f"{{:.{digits}f}}"
    return f"{f.format(s['median'] * scale)} [{f.format(s['q1'] * scale)}, {f.format(s['q3'] * scale)}]"


def report(rows, seg, idx, st, names, args, load) -> str:
    L = ["# Scaling: 60, 600, 6,000 buildings and Moving AI BC1", "",
         f"Generated by `python benchmarks/scale.py --seeds {args.seeds} --astar-seeds {args.astar_seeds} "
         f"--bc1 {args.bc1} --repeat {args.repeat}`. Load average at start / end: {load[0]} / {load[1]} "
         "(2 shared cores: times are noisy; cells are median [IQR] over the successful runs). drrt and "
         f"drrt_plus times are the median of {args.repeat} identical runs per problem, with the city sizes "
         "interleaved seed by seed; A* ran afterwards, one run per problem.", "",
         "| world | buildings | side m | planner | success | total ms | search ms | delivered length m | "
         "A* resolution |", "|" + "---|" * 9]
    worlds = [f"city{n}" for n in SIZES] + (["BC1"] if any(r["world"] == "BC1" for r in rows) else [])
    for wname in worlds:
        for n in names:
            rs = [r for r in rows if r["world"] == wname and r["planner"] == n]
            if not rs:
                continue
            ok = [r for r in rs if r["success"]]
            res = sorted({str(r.get("resolution")) for r in rs if r.get("resolution") is not None})
            L.append(f"| {wname} | {rs[0]['buildings']} | {rs[0]['side_m']:.0f} | {n} | {len(ok)}/{len(rs)} | "
                     f"{_c([r['total_time_s'] for r in ok], 1e3, 3)} | {_c([r['time_s'] for r in ok], 1e3, 3)} | "
                     f"{_c([r['delivered_m'] for r in ok], 1, 0)} | {', '.join(res) if n == 'astar' else ''} |")
    fails = [r for r in rows if not r["success"]]
    if fails:
        L += ["", "Failures: " + "; ".join(f"{r['world']} {r['planner']} seed/problem {r['seed']}: {r['message']}"
                                          for r in fails[:12])]
    L += ["", "## 600 -> 6,000 buildings", ""]
    for n in names:
        def med(key, size):
            return spread([r[key] for r in rows if r["planner"] == n and r["world"] == f"city{size}"
                           and r["success"]])["median"]
        t6, t60 = med("total_time_s", 6000), med("total_time_s", 600)
        l6, l60 = med("delivered_m", 6000), med("delivered_m", 600)
        if np.isfinite(t6) and np.isfinite(t60):
            L.append(f"- {n}: median total time x{t6 / t60:.2f}, median path length x{l6 / l60:.2f} -> "
                     f"time grows {'no more' if t6 / t60 <= l6 / l60 else 'MORE'} than the path")
    L += ["", "## Segment test cost and the XY index", "",
          "| world | buildings | index cells | cell m | max obstacles per cell | mean per cell | "
          "us per 10 m segment test |", "|" + "---|" * 7]
    for n in SIZES:
        i = idx[n]
        L.append(f"| city{n} | {i['buildings']} | {i['cells']} | {i['cell_m']:.1f} | {i['max_items']} | "
                 f"{i['mean_items']:.2f} | {1e6 * seg[n]:.3f} |")
    if st:
        L += ["", "## Start-up of a `uavplan plan` process (drrt_plus, paper city 0)", "",
              "Wall time depends on the machine's load; CPU time (user + system) of the process does much less.",
              "",
              "| numba cache | wall s | CPU s | JIT / cache-load s reported | exit |", "|---|---|---|---|---|"]
        for tag, v in st.items():
            j = "n/a" if v["jit_s"] is None else f"{v['jit_s']:.3f}"
            L.append(f"| {tag} | {v['wall_s']:.2f} | {v['cpu_s']:.2f} | {j} | {v['rc']} |")
    text = "\n".join(L) + "\n"
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="cities per size for drrt / drrt_plus")
    ap.add_argument("--astar-seeds", type=int, default=3, help="cities per size for astar (slow)")
    ap.add_argument("--repeat", type=int, default=3, help="identical repeats per drrt / drrt_plus plan (median)")
    ap.add_argument("--astar-time", type=float, default=60.0, help="A* time limit per plan (s)")
    ap.add_argument("--bc1", type=int, default=10, help="Moving AI BC1 problems (0: none)")
    ap.add_argument("--no-startup", action="store_true", help="skip the process start-up measurement")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "scale.md"))
    ap.add_argument("--png", default=str(ROOT / "benchmarks" / "results" / "scale.png"))
    ap.add_argument("--csv", default=str(ROOT / "benchmarks" / "results" / "scale.csv"))
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.astar_seeds < 0 or args.bc1 < 0 or args.repeat < 1:
        ap.error("--seeds and --repeat must be >= 1, --astar-seeds and --bc1 >= 0")
    names = [n for n in WANTED if n in planners.names()]
    load0 = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    st = {} if args.no_startup else startup()
    w0 = uavplan.paper_city(0)
    for n in names:  # compile outside the timings
        uavplan.plan(w0, method=n, seed=0)
    rows, seg, idx = [], {}, {}
    worlds = {}
    for size in SIZES:
        for seed in range(max(args.seeds, args.astar_seeds)):
            w = worlds[size, seed] = scaled_city(size, seed)
            w.model  # the index is built once per world, before any search
            if seed == 0:
                seg[size] = segment_cost(w)
                idx[size] = {**index_stats(w), "buildings": len(w.obstacles)}

    def base(size, seed):
        w = worlds[size, seed]
        return {"world": f"city{size}", "seed": seed, "buildings": len(w.obstacles), "side_m": float(w.hi[0])}

    def progress(size, seed):
        print(f"city{size} seed {seed}: " + ", ".join(
            f"{r['planner']} {'%.2f ms' % (1e3 * r['total_time_s']) if r['success'] else 'FAIL'}"
            for r in rows if r["world"] == f"city{size}" and r["seed"] == seed), flush=True)

    # the sampling planners: the sizes interleaved seed by seed, so that a change of the
    # machine's load during the run falls on every size alike (the growth from 600 to
    # 6,000 buildings is a ratio of two of these medians)
    for seed in range(args.seeds):
        for size in SIZES:
            for n in names:
                if n != "astar":
                    rows.append({**base(size, seed), **plan_row(worlds[size, seed], n, seed, repeat=args.repeat)})
            progress(size, seed)
    # A* apart: its grids (hundreds of MB) would evict the caches under the fast planners
    if "astar" in names:
        for size in SIZES:
            for seed in range(args.astar_seeds):
                rows.append({**base(size, seed), **plan_astar(worlds[size, seed], seed, time_limit=args.astar_time)})
                progress(size, seed)
    if args.bc1 and (DATA / "BC1.3dmap").exists():
        bc1 = uavplan.load_world(DATA / "BC1.3dmap")
        bc1.model
        for k, s, g, opt in bc1_problems(args.bc1):
            base = {"world": "BC1", "seed": k, "buildings": "voxels", "side_m": float(bc1.hi[0]),
                    "optimal_cost": opt}
            for n in names:
                row = (plan_astar(bc1, 0, s, g, args.astar_time) if n == "astar"
                       else plan_row(bc1, n, 0, s, g, repeat=args.repeat))
                rows.append({**base, **row})
            print(f"BC1 problem {k} (optimal {opt:.0f}): " + ", ".join(
                f"{r['planner']} {'%.2f ms' % (1e3 * r['total_time_s']) if r['success'] else 'FAIL'}"
                for r in rows if r["world"] == "BC1" and r["seed"] == k), flush=True)
    elif args.bc1:
        print(f"scale: Moving AI data not found at {DATA}: BC1 skipped", file=sys.stderr)
    load1 = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    text = report(rows, seg, idx, st, names, args, (load0, load1))
    atomic_write_text(args.out, text)
    plot(rows, Path(args.png), names)
    keys = sorted({k for r in rows for k in r})
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(args.csv).with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    os.replace(tmp, args.csv)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
