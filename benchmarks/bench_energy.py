"""Energy-optimal vs shortest routes (issue 14), A* (shortest on the 2 m grid, the energy
search on --energy-res, with corner costs unless --no-turn-cost), DJI Matrice 100
(Liu 2017 model, CMU refit).

For each world: the shortest A* route and the energy-optimal A* route (cost="energy"),
in still air and in a 5 m/s wind at 10 m (power-law profile, alpha 0.3, urban) from
several directions; every route is shortcut by line of sight under its own cost (see route())
and its energy is evaluated the same way for both, on two bases: "cruise" (segment by segment at cruise speed: the model
the planners minimise) and "trajectory" (along issue 13's time-parametrised trajectory with
the airspeed cap: accelerations, slow-downs at turns).  Reports, per condition and basis,
the median and spread of energy(energy route) / energy(shortest route) and of
length(energy route) / length(shortest route) - ratios measured in the same run - the
time of computing a route's energy along its trajectory (median, ms), and the wall and
thread CPU time of each whole plan(cost="energy") call (a world's first, which runs the
shortest search, apart from the later ones, which find it remembered).

Worlds: the 30 paper cities (seeds 0-29; start (10, 10, 1), goal (470, 420, 50)) and
"lowrise" random cities (buildings 10-40 m, start and goal at 5 m across the city, where
going over or round is a real choice).

    python benchmarks/bench_energy.py [--cities 30] [--lowrise 10] [--families 1] [--conditions still,head,cross,tail]
        [--out benchmarks/results/energy.md]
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
from _stats import fmt, spread  # noqa: E402

import uavplan  # noqa: E402
from uavplan.flight import energy as en  # noqa: E402
from uavplan.flight import load_vehicle  # noqa: E402
from uavplan.flight.wind import Wind  # noqa: E402
from uavplan.world.city import random_city  # noqa: E402

WIND_REL = (("head", 0.0), ("cross", 90.0), ("tail", 180.0))  # the wind FROM the goal's bearing + this
#: families left out, with the reason: A* on the 2 m grid of a 3 km (metropolis) or 1 x 1.7 km
#: (helsinki-*) world takes minutes per search, times 4 conditions
SKIP_FAMILIES = {"metropolis": "3.2 km square: A* at 2 m takes minutes per search",
                 "helsinki-10": "1 x 1.7 km: A* at 2 m takes minutes per search",
                 "helsinki-30": "1 x 1.7 km: A* at 2 m takes minutes per search",
                 "helsinki-60": "1 x 1.7 km: A* at 2 m takes minutes per search"}
ALPHA = 0.3
LOAD = os.getloadavg()


def trajectory_of(path, vehicle, wind, basis, world):
    """The route's trajectory ("trajectory": what `uavplan fly` flies, issue 13's fly() with
    the geometry made flyable in ``world`` and the airspeed cap) or ("cruise") samples at
    dt = 0.1 s of the segment-by-segment cruise."""
    if basis == "trajectory":
        from uavplan.flight.fly import fly

        return fly(np.asarray(path, float), vehicle, wind=None if wind.is_calm else wind,
                   world=world).trajectory, basis
    p = np.asarray(path, float)
    d = np.diff(p, axis=0)
    L = np.linalg.norm(d, axis=1)
    keep = L > 0
    d, L, mid = d[keep], L[keep], 0.5 * (p[:-1] + p[1:])[keep]
    s, _ = en.cruise(vehicle, wind, d / L[:, None], mid)
    tt, pp, vv = [0.0], [p[0]], [d[0] / L[0] * s[0]]
    t0 = 0.0
    for a, dd, LL, ss in zip(p[:-1][keep], d, L, s):
        n = max(1, int(np.ceil(LL / ss / 0.1)))
        for k in range(1, n + 1):
            tt.append(t0 + LL / ss * k / n)
            pp.append(a + dd * k / n)
            vv.append(dd / LL * ss)
        t0 += LL / ss

    class T:
        pass

    tr = T()
    tr.t, tr.p, tr.v = np.array(tt), np.array(pp), np.array(vv)
    return tr, "cruise"


def evaluate(path, vehicle, wind, basis, world):
    traj, basis = trajectory_of(path, vehicle, wind, basis, world)
    en.trajectory_energy(traj, vehicle, wind)  # warm
    ts = []
    for _ in range(5):
        t0 = time.perf_counter()
        m = en.trajectory_energy(traj, vehicle, wind)
        ts.append(time.perf_counter() - t0)
    length = float(np.linalg.norm(np.diff(np.asarray(path), axis=0), axis=1).sum())
    return m["energy_wh"], length, float(np.median(ts)), basis, len(traj.t)


def route_energy_s(path, vehicle, wind, world, repeat=3) -> float:
    """The whole ``route_energy`` call (the trajectory built as ``uavplan fly`` builds it,
    then its energy): what a planner pays to use the flown energy as a cost.  Median of
    ``repeat`` calls after a first one (kernels loaded)."""
    en.route_energy(path, vehicle, wind, world=world)
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        en.route_energy(path, vehicle, wind, world=world)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


#: options of the energy search (set from the command line in main())
ENERGY_OPTIONS: dict = {}
#: energy searches that found no route (said in the report, never dropped silently)
FAILED: list = []
RETRIED: list = []  # energy searches redone on the world's grid (an endpoint the coarse grid cannot place)


def route(world, cost, vehicle, wind):
    """The flown polyline: the A* path shortcut by line of sight where that never raises
    its own cost (plan() does this for cost="energy"; the shortest route gets the same
    treatment with length as the cost, so both lose the grid staircase alike).  No B-spline:
    its curvature slows the trajectories down for both alike and hides the comparison."""
    opts = dict(ENERGY_OPTIONS) if cost == "energy" else {}
    t0, c0 = time.perf_counter(), time.thread_time()
    r = uavplan.plan(world, method="astar", cost=cost, vehicle=vehicle, wind=wind, smooth=False, **opts)
    if not r.success and opts.get("energy_resolution", 0.0) != 0.0 and "grid cell" in r.message:
        # an endpoint the coarse grid cannot place (a narrow street): the energy search on the
        # world's own grid (2 m, or a voxel world's voxels), as the shortest route's
        print(f"  energy search at {opts['energy_resolution']} m: {r.message}; again on the world's grid",
              flush=True)
        opts["energy_resolution"] = 0.0
        RETRIED.append(1)
        r = uavplan.plan(world, method="astar", cost=cost, vehicle=vehicle, wind=wind, smooth=False, **opts)
    # the whole call (both tries when redone), wall and this thread's CPU: on the shared machine
    # the difference is the time the process waited for a core
    r.call_s = (time.perf_counter() - t0, time.thread_time() - c0)
    if not r.success:
        return None, r
    if cost == "length":
        return en.energy_shortcut(world, r.path, cost="length"), r
    if r.extra["energy_choice"]["chosen"] == "energy":
        r.search_path = r.path
    else:  # plan() kept the shortest route: the energy search's own route (shortcut) for the "search" rows
        r.search_path = np.asarray(r.extra["energy_choice"]["energy_path"], float)
    return r.path, r


def corners(path, min_deg: float = 10.0) -> int:
    """Vertices where the route turns by more than ``min_deg`` (where the trajectory slows)."""
    from uavplan.metrics import turning_angles

    p = np.asarray(path, float)
    return int(np.sum(turning_angles(p) > min_deg)) if len(p) > 2 else 0


def lowrise(seed):
    return random_city(1000 + seed, size=(300, 300, 80), start=(10, 20, 5), goal=(290, 270, 5), lot_m=40.0,
                       fill=0.6, side_m=(15.0, 30.0), height_m=(10.0, 40.0))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cities", type=int, default=30)
    ap.add_argument("--lowrise", type=int, default=10)
    ap.add_argument("--families", type=int, default=1, help="seeds per world family (world/families.py; "
                    "the paper family is --cities); 0: none")
    ap.add_argument("--energy-res", type=float, default=4.0,
                    help="grid cell (m) of the energy search (the shortest anchor stays at 2 m); with corner "
                         "costs the 4 m search takes about 0.5-2 s of CPU on a paper city (bench_energy_search.py)")
    ap.add_argument("--no-turn-cost", action="store_true", help="energy search without corner costs (moves only)")
    ap.add_argument("--conditions", default="still,head,cross,tail",
                    help="comma-separated subset of still,head,cross,tail (a still-air run is a quarter of the time)")
    ap.add_argument("--out", default=str(HERE / "results" / "energy.md"))
    args = ap.parse_args()
    wanted = set(args.conditions.split(","))
    if not wanted or not wanted <= {"still", "head", "cross", "tail"}:
        ap.error(f"--conditions: a subset of still,head,cross,tail, got {args.conditions!r}")
    ENERGY_OPTIONS.update(energy_resolution=args.energy_res, turn_cost=not args.no_turn_cost)
    print(f"energy search options: {ENERGY_OPTIONS}", flush=True)
    veh = load_vehicle("matrice100")
    worlds = [("paper", s, uavplan.paper_city(s)) for s in range(args.cities)]
    worlds += [("lowrise", s, lowrise(s)) for s in range(args.lowrise)]
    if args.families:
        from uavplan.world.families import family_names, family_world

        for name in family_names(True):
            if name == "paper":
                continue
            if name in SKIP_FAMILIES:
                print(f"family {name} left out: {SKIP_FAMILIES[name]}", flush=True)
                continue
            for s in range(args.families):
                try:
                    worlds.append((name, s, family_world(name, s)))
                except Exception as e:  # a real-city family without its data
                    print(f"family {name} left out: {e}", flush=True)
                    break
    rows = []
    # compile and load outside the timings (the corner search too: its options)
    # (a world of its own: the timed plans of worlds[0] do not find its shortest search remembered)
    uavplan.plan(uavplan.paper_city(0), method="astar", cost="energy", vehicle=veh, smooth=False, **ENERGY_OPTIONS)
    for kind, seed, w in worlds:
        short, rs = route(w, "length", veh, None)
        if short is None:
            print(kind, seed, "no path:", rs.message, flush=True)
            continue
        bearing = float(np.degrees(np.arctan2(w.goal[0] - w.start[0], w.goal[1] - w.start[1]))) % 360.0
        conds = [("still", Wind())] * ("still" in wanted) + [
            (f"wind {n}", Wind(5.0, (bearing + d) % 360.0, ALPHA)) for n, d in WIND_REL if n in wanted]
        for name, wind in conds:
            eopt, re_ = route(w, "energy", veh, wind)
            if eopt is None:
                print(kind, seed, name, "no energy path:", re_.message, flush=True)
                FAILED.append(f"{kind} {seed} {name}: {re_.message}")
                continue
            chosen = re_.extra["energy_choice"]["chosen"]
            flown_over_cruise = {}
            for basis in ("cruise", "trajectory"):
                Es, Ls, ts_s, _, n = evaluate(short, veh, wind, basis, w)
                Ee, Le, ts_e, _, _ = evaluate(eopt, veh, wind, basis, w)
                Ex, Lx, _, _, _ = evaluate(re_.search_path, veh, wind, basis, w)
                flown_over_cruise[basis] = (Es, Ex)
                fc = None
                if basis == "trajectory":  # how much more flying costs than the planner's cruise model
                    fc = (Es / flown_over_cruise["cruise"][0], Ex / flown_over_cruise["cruise"][1],
                          corners(short), corners(re_.search_path))
                t_route = route_energy_s(eopt, veh, wind, w) if basis == "trajectory" else None
                rows.append(dict(kind=kind, seed=seed, cond=name, Es=Es, Ee=Ee, Ls=Ls, Le=Le, Ex=Ex, Lx=Lx, fc=fc,
                                 chosen=chosen, t_energy=[ts_s, ts_e], t_route=t_route,
                                 samples=n, basis=basis, t_search_len=rs.metrics["time_s"],
                                 t_search_energy=re_.metrics["time_s"], call=re_.call_s,
                                 cached=bool(re_.extra.get("energy_choice", {}).get("shortest_cached"))))
                print(f"{kind} {seed} {name} [{basis}]: energy {Ee / Es:.3f} length {Le / Ls:.3f} "
                      f"({Es:.2f} -> {Ee:.2f} Wh, {Ls:.0f} -> {Le:.0f} m) energy-eval {1e3 * ts_e:.2f} ms; plan wall "
                      f"{re_.call_s[0]:.2f} s, CPU {re_.call_s[1]:.2f} s, load {os.getloadavg()[0]:.1f}",
                      flush=True)
    write_report(rows, Path(args.out))


def write_report(all_rows, out: Path):
    lines = ["# Energy-optimal vs shortest routes (benchmarks/bench_energy.py)", "",
             f"Run: `python benchmarks/bench_energy.py {' '.join(sys.argv[1:])}`.", "",
             "Two energy routes against the shortest: **plan** = what `uavplan.plan(cost=\"energy\")` returns "
             "(the energy search's route or, when it costs less along its trajectory, the shortest route - "
             "so on the trajectory basis plan's ratio is <= 1 by construction); **search** = the energy "
             "A* route alone (with its cost-preserving shortcut).", "",
             f"Energy search: A* at {ENERGY_OPTIONS.get('energy_resolution', 'the default')} m, corner costs "
             f"{'on' if ENERGY_OPTIONS.get('turn_cost', True) else 'off'} (turn_cost); shortest anchor: A* at "
             f"2 m, same run.  Load average (1 min) at the start / end: {LOAD[0]:.1f} / "
             f"{os.getloadavg()[0]:.1f}.  Energy searches redone on the world's own grid (an endpoint the "
             f"coarse grid cannot place): {len(RETRIED)}.  Energy searches without a route: {len(FAILED)}"
             + "".join(f"; {f}" for f in FAILED) + ".", ""]
    for basis in ("cruise", "trajectory"):
        sel = [r for r in all_rows if r["basis"] == basis]
        for which, ek, lk in (("plan", "Ee", "Le"), ("search", "Ex", "Lx")):
            rows = [dict(r, Ee=r[ek], Le=r[lk]) for r in sel]
            lines += [f"## {which} route, {basis} basis", ""] + report_basis(rows) + [""]
    traj = [r for r in all_rows if r["basis"] == "trajectory"]
    if traj:
        lines += ["## Why planned savings shrink when flown", "",
                  "Flown (trajectory) energy / the planner's cruise-model energy of the same route, and the "
                  "corners (turns > 10 degrees, where the trajectory slows below cruise) of each route:", "",
                  "| worlds | condition | n | shortest: flown / cruise | energy search route: flown / cruise "
                  "| corners shortest | corners energy route |", "|---|---|---|---|---|---|---|"]
        for kind in sorted({r["kind"] for r in traj}) + ["all"]:
            for cond in ("still", "wind (all)"):
                sel = [r for r in traj if (kind == "all" or r["kind"] == kind)
                       and (r["cond"] == cond or (cond == "wind (all)" and r["cond"] != "still"))]
                if not sel:
                    continue
                lines.append(f"| {kind} | {cond} | {len(sel)} | {fmt([r['fc'][0] for r in sel])} | "
                             f"{fmt([r['fc'][1] for r in sel])} | {fmt([r['fc'][2] for r in sel], 1, 0)} | "
                             f"{fmt([r['fc'][3] for r in sel], 1, 0)} |")
        lines.append("")
        lines += [f"plan() kept the shortest route in {sum(r['chosen'] == 'shortest' for r in traj)} of "
                  f"{len(traj)} cases (its energy search's route costs more along the trajectory there).", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def report_basis(rows):
    lines = [
             "A* (the shortest on the 2 m grid; the energy search as stated above), DJI Matrice 100 "
             "(Liu 2017, CMU refit), wind 5 m/s at 10 m, power law "
             f"alpha {ALPHA}, blowing from the goal's bearing seen from the start (head), 90 degrees off it "
             "(cross) or from behind (tail).  Ratios: energy route / shortest route, "
             "both evaluated the same way (basis: "
             + ", ".join(sorted({r['basis'] for r in rows})) + ").", "",
             "| worlds | condition | n | energy ratio median [IQR, min, max] | length ratio median [IQR, min, max] "
             "| share with less energy |", "|---|---|---|---|---|---|"]
    for kind in sorted({r["kind"] for r in rows}) + ["all"]:
        for cond in ["still"] + [f"wind {n}" for n, _ in WIND_REL] + ["wind (all)"]:
            sel = [r for r in rows if (kind == "all" or r["kind"] == kind)
                   and (r["cond"] == cond or (cond == "wind (all)" and r["cond"] != "still"))]
            if not sel:
                continue
            er = [r["Ee"] / r["Es"] for r in sel]
            lr = [r["Le"] / r["Ls"] for r in sel]
            less = np.mean([r["Ee"] < r["Es"] - 1e-9 for r in sel])
            lines.append(f"| {kind} | {cond} | {len(sel)} | {fmt(er)} | {fmt(lr)} | {100 * less:.0f} % |")
    te = [t for r in rows for t in r["t_energy"]]
    ns = [r["samples"] for r in rows]
    ts_len = [r["t_search_len"] for r in rows]
    ts_en = [r["t_search_energy"] for r in rows]
    tr = [r["t_route"] for r in rows if r.get("t_route") is not None]
    lines += ["", f"Energy of a route along its trajectory, the integral over a trajectory already built: "
              f"{fmt(te, 1e3)} ms ({fmt(ns, 1, 0)} samples)"
              + (f"; the whole `route_energy` call (the trajectory built as `fly` builds it, then its energy; "
                 f"energy routes): {fmt(tr, 1e3)} ms" if tr else "")
              + f"; A* search time, shortest: {fmt(ts_len, 1e3, 1)} ms, "
              f"energy: {fmt(ts_en, 1e3, 1)} ms (same run)."]
    for label, sel in (("first energy plan of a world (its shortest search run)", [r for r in rows if not r["cached"]]),
                       ("later energy plans (the shortest search remembered)", [r for r in rows if r["cached"]])):
        if sel:
            lines.append(f"- whole `plan(cost=\"energy\")` call, {label}, n {len(sel)}: wall "
                         f"{fmt([r['call'][0] for r in sel], 1, 2)} s, thread CPU {fmt([r['call'][1] for r in sel], 1, 2)} s.")
    wind_rows = [r for r in rows if r["cond"] != "still"]
    still = [r for r in rows if r["cond"] == "still"]
    g1 = all(r["Ee"] <= r["Es"] + 1e-9 for r in still) and still
    tmed = spread(te)["median"]
    lines += ["", "Goals on this basis:", ""]
    if still:
        lines.append(f"- Still air, energy routes use less energy than shortest on the same cities: "
                     f"{'MET' if g1 else 'NOT MET'} (energy route never worse on "
                     f"{sum(r['Ee'] <= r['Es'] + 1e-9 for r in still)} of {len(still)}; strictly less on "
                     f"{sum(r['Ee'] < r['Es'] - 1e-9 for r in still)}).")
    if wind_rows:
        sav = spread([1 - r["Ee"] / r["Es"] for r in wind_rows])
        lenx = spread([r["Le"] / r["Ls"] - 1 for r in wind_rows])
        lines.append(f"- 5 m/s wind at 10 m: median saving {100 * sav['median']:.1f} % (goal >= 10 %) for a median "
                     f"{100 * lenx['median']:.1f} % more length (goal <= 5 %): "
                     f"{'MET' if sav['median'] >= 0.10 and lenx['median'] <= 0.05 else 'NOT MET'}.")
    lines += [f"- Energy along the trajectory in <= 2 ms (median), the integral over a built trajectory: "
              f"{1e3 * tmed:.3f} ms, {'MET' if tmed <= 2e-3 else 'NOT MET'}."]
    if tr:
        rmed = spread(tr)["median"]
        lines += [f"- The same with the trajectory built (`route_energy`, what a planning cost pays): "
                  f"{1e3 * rmed:.2f} ms, {'MET' if rmed <= 2e-3 else 'NOT MET'}."]
    return lines


if __name__ == "__main__":
    main()
