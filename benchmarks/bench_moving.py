"""MovingCity: closed-loop flights among moving and pop-up obstacles (issue 16).

Worlds: paper cities (seeds 0..``--cities``-1) and every other world family of
``uavplan.world.families`` (``--families``; the real cities at one altitude, 30 m), seeds
0..``--family-seeds``-1.  For each world, mover count (20, 50 at ``--speed`` m/s), pop-up
count (0, 3) and scenario seed, one seeded scenario is generated (movers crossing the planned
route head-on, crossing and overtaking) and flown by every controller with the same static
plan.  The UAV is the default vehicle (10 m/s, 2.5 m/s^2), 40 m sensing, 10 Hz.

Per controller and setting: success (goal reached with 0 collisions), collisions, failure
causes, 5th percentile of the runs' minimum clearance, replanning latency (wall clock and CPU
time of the replanning thread, p50 / p95 / max, pooled over all replanning events), time ratio
(flight time / the static plan's trajectory from ``uavplan.fly``, the issue's anchor; and / the
tracker flying it in an empty sky).  Latency anchors measured in the same run, in the same
processes: the same replanning requests planned from scratch through ``uavplan.plan`` (the
``replan`` controller's ``anchor_front_door``), the static plan from scratch, and ``follow``'s
time per control step.

    PYTHONPATH=src python benchmarks/bench_moving.py --cities 30 --seeds 1 --jobs 2 \\
        --out benchmarks/results/moving_families.md

The issue's full size, ``results/moving.md`` (2,560 scenarios, 10,240 flights: about 2 h with
``--jobs 2`` on the idle 2-core machine; the run's `Cost` table states it), resumable after a stop:

    PYTHONPATH=src python benchmarks/bench_moving.py --cities 30 --families walls dense --seeds 20 \\
        --jobs 2 --resume --out benchmarks/results/moving.md

Flights are cut at 2 x the tracker's empty-sky time + 30 s, and stopped as stalled when the
UAV moved less than 1 m in ``--stall-s`` seconds.  Every finished scenario is appended to
``<out>.jsonl``; ``--summarise`` rebuilds the tables from it (a run cut short still reports
what it finished, and says so); ``--resume`` keeps that file and flies only the scenarios it does not
hold; ``--controllers`` flies a subset (e.g. ``replan`` alone for its latency and success).
Rows of two runs put together in one ``<out>.jsonl`` (a change that touches some controllers
only: the others' rows kept) are summarised with ``--summarise``; a ``note`` in
``<out>.meta.json`` is printed after the Run line to say which rows come from which run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ALL_CONTROLLERS = ("follow", "dwa", "replan", "vo")
#: the issue's size: (30 paper cities + walls + dense) x 20 seeds x (20, 50 movers) x (0, 3 pop-ups)
FULL_SIZE_SCENARIOS = (30 + 2) * 20 * 2 * 2
#: every generated family but the paper's (its cities are ``--cities``), the real cities at one
#: altitude; movingai is a voxel map, which the local controllers cannot see (docs/sim.md)
DEFAULT_FAMILIES = ("dense", "manhattan", "walls", "courtyard", "rooftop", "overhang", "metropolis",
                    "helsinki-30", "delft-30", "rotterdam-30")


def run_one(job):
    family, wseed, movers, popups, seed, speed, stall_s, controllers = job
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import uavplan
    from uavplan.sim import simulate
    from uavplan.sim.generator import generate_scenario
    from uavplan.sim.simulator import plan_time, reference_time
    from uavplan.world.families import family_world

    head = {"family": family, "world_seed": wseed, "movers": movers, "popups": popups, "seed": seed}
    t_setup, c_setup = time.perf_counter(), time.process_time()
    try:
        world = family_world(family, wseed)
        sc = generate_scenario(world, movers=movers, speed=speed, popups=popups, seed=seed)
    except Exception as e:  # noqa: BLE001  (a world or scenario that cannot be made is reported)
        return [{**head, "error": f"{type(e).__name__}: {e}"}]
    # anchor: the static plan from scratch (warm: the generator planned it once already); the
    # same call (same seed, same options) as ``static_plan``, so its path is the static plan
    opts = dict(sc.plan)
    t0, c0 = time.perf_counter(), time.thread_time()
    res = uavplan.plan(sc.world, sc.start, sc.goal, method=opts.pop("method", "drrt_plus"), seed=opts.pop("seed", 0),
                       **opts)
    plan_ms, plan_cpu_ms = 1000 * (time.perf_counter() - t0), 1000 * (time.thread_time() - c0)
    path = np.asarray(res.smoothed_path if res.smoothed_path is not None else res.path, float)
    ref = reference_time(sc, path)
    anchor = plan_time(sc, path)
    sc.max_time_s = 2.0 * ref + 30.0
    setup_s, setup_cpu_s = time.perf_counter() - t_setup, time.process_time() - c_setup
    out = []
    for c in controllers:
        t0, c0 = time.perf_counter(), time.process_time()
        params = {"anchor_front_door": True} if c == "replan" else {}
        r = simulate(sc, c, seed=seed, path=path, ref_time_s=ref, plan_time_s=anchor, params=params, stall_s=stall_s)
        ev = [e for e in r.events if e["type"] == "replan"]
        out.append({**head, "popups_made": len(sc.popups), "controller": c, "wall_s": time.perf_counter() - t0,
                    "cpu_s": time.process_time() - c0, "setup_cpu_s": setup_cpu_s,
                    "plan_ms": plan_ms, "plan_cpu_ms": plan_cpu_ms,
                    "latencies_ms": [e["latency_ms"] for e in ev], "cpu_ms": [e["cpu_ms"] for e in ev],
                    "kinds": [e.get("kind") for e in ev],
                    "progress_replans": sum(e["reason"].startswith("no progress") for e in ev),
                    "front_door_ms": [e["front_door_ms"] for e in ev if "front_door_ms" in e],
                    "front_door_cpu_ms": [e["front_door_cpu_ms"] for e in ev if "front_door_cpu_ms" in e],
                    "setup_s": setup_s, "message": r.message, **r.metrics})
    return out


def _warm():
    import uavplan
    from uavplan.flight.trajectory import warmup as warm_traj

    from uavplan.sim.kernels import warmup as warm_sim

    uavplan.plan(uavplan.paper_city(0), method="drrt_plus", clearance_m=2.0)
    warm_traj()
    warm_sim()  # the closed loop's kernels (else the first scenario's setup loads them)


def _pct(v, q):
    return float(np.percentile(v, q)) if len(v) else float("nan")


def _trio(v, f="{:.2f}"):
    """mean / p50 / p95 / max"""
    if not v:
        return "-"
    return " / ".join(f.format(x) for x in (float(np.mean(v)), _pct(v, 50), _pct(v, 95), max(v)))


def _median(v):
    return f"{np.median(v):.3f}" if v else "n/a"


def summarise(rows, meta):
    from _stats import fmt  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

    ok = [r for r in rows if "error" not in r]
    errs = [r for r in rows if "error" in r]
    CONTROLLERS = [c for c in ALL_CONTROLLERS if any(r["controller"] == c for r in ok)]  # noqa: N806
    settings = sorted({(r["movers"], r["popups"]) for r in ok})
    fams = list(dict.fromkeys(r["family"] for r in ok))
    n_scen = len({(r["family"], r["world_seed"], r["movers"], r["popups"], r["seed"]) for r in ok})
    L = ["# MovingCity: closed-loop flight among moving and pop-up obstacles", "",
         f"Run: `python benchmarks/bench_moving.py {meta['argv']}` ({meta['elapsed_min']:.1f} min on this machine, "
         f"{meta['jobs']} worker process(es); load average (1, 5, 15 min) at the start {meta['load']}"
         f"{', at the end ' + meta['load_end'] if meta.get('load_end') else ''}; 2 cores shared with other jobs)."
         f"{' ' + meta['note'] if meta.get('note') else ''}", "",
         f"{n_scen} scenarios flown by each of {len(CONTROLLERS)} controllers ({meta['done']} of {meta['planned']} "
         f"planned jobs finished{'' if meta['done'] == meta['planned'] else ': the run was cut short, these are the finished ones'}). "
         f"Worlds: {meta['cities']} paper cities x {meta['seeds']} scenario seed(s); the families "
         f"{', '.join(f'`{f}`' for f in meta['families'])} x {meta['family_seeds']} world seed(s) x {meta['seeds']} "
         f"scenario seed(s). Movers at {meta['speed']:g} m/s; UAV matrice100 (10 m/s, 2.5 m/s^2), 40 m sensing, 10 Hz. "
         f"The issue's size is 30 paper cities and `walls`, `dense` x 20 seeds x 4 settings (2,560 scenarios, 10,240 "
         f"flights); what that costs at this run's rate is under `Cost of the run`.", "",
         "success = goal reached with 0 collisions; collisions = collision episodes; failures = the first cause of each "
         "failed run (the first collision's kind, or `stalled`: moved < 1 m in "
         f"{meta['stall_s']:g} s, or `time limit`: 2 x the tracker's time + 30 s); clearance p5 = 5th percentile of the "
         "runs' minimum clearance (m); time ratio = flight time / the static plan's `uavplan.fly` trajectory (the "
         "issue's anchor), median [IQR] over the runs that reached the goal; `/ tracker` = the same against `follow` "
         "flying the static plan in an empty sky.", ""]
    if errs:
        L += [f"{len(errs)} scenario(s) could not be made: " +
              "; ".join(f"{r['family']} {r['world_seed']} ({r['movers']}/{r['popups']}): {r['error'][:120]}"
                        for r in errs[:8]), ""]
    L += ["| movers | pop-ups | controller | runs | success | collisions | failures | clearance p5 (m) | replans/run | "
          "time ratio | / tracker |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    for (m, p) in settings:
        for c in CONTROLLERS:
            rs = [r for r in ok if r["movers"] == m and r["popups"] == p and r["controller"] == c]
            if not rs:
                continue
            n, succ = len(rs), sum(r["success"] for r in rs)
            fail = Counter(r["failure"] for r in rs if not r["success"])
            tr = [r["time_ratio"] for r in rs if r["reached_goal"] and r["time_ratio"] is not None]
            trt = [r["time_ratio_tracker"] for r in rs if r["reached_goal"]]
            lat = [x for r in rs for x in r["latencies_ms"]]
            L.append(f"| {m} | {p} | {c} | {n} | {succ}/{n} ({100 * succ / n:.0f} %) | {sum(r['collisions'] for r in rs)} | "
                     f"{', '.join(f'{k} {v}' for k, v in fail.most_common()) or '-'} | "
                     f"{_pct([r['min_clearance_m'] for r in rs], 5):.2f} | {len(lat) / n:.1f} | "
                     f"{fmt(tr, digits=3) if tr else 'n/a'} | {_median(trt)} |")
            summary[f"{m}/{p}/{c}"] = {"runs": n, "success": succ, "failures": dict(fail),
                                       "collisions": sum(r["collisions"] for r in rs),
                                       "time_ratio_median": float(np.median(tr)) if tr else None,
                                       "replan_ms_p50": _pct(lat, 50) if lat else None,
                                       "replan_ms_p95": _pct(lat, 95) if lat else None}
    # latency, with its anchors from the same run
    L += ["", "## Replanning latency and its anchors (same run, same processes)", "",
          "ms, mean / p50 / p95 / max. `replan` = every replanning event of the `replan` controller (wall clock; CPU = the "
          "replanning thread's CPU time, what the latency would be on an unloaded core), from the decision to the new "
          "path installed in the tracker; by kind: `kept` (the path ahead was found free of the grown obstacles), "
          "`repair` (rejoined the remaining path), `full` (to the goal in the known world), `front door` "
          "(`uavplan.plan`, the last resort); `progress watch` = how many of them the progress watch made (no progress for "
          "`progress_s`). `from scratch` = the same requests planned through `uavplan.plan` right after "
          "(not flown). `static plan` = the scenario's static plan from scratch. `follow step` = `follow`'s time per "
          "control step.", "",
          "| movers | pop-ups | replan wall | replan CPU | events by kind | from scratch wall | from scratch CPU | "
          "static plan wall | follow step wall |", "|---|---|---|---|---|---|---|---|---|"]
    for (m, p) in settings:
        rs = [r for r in ok if r["movers"] == m and r["popups"] == p and r["controller"] == "replan"]
        fs = [r for r in ok if r["movers"] == m and r["popups"] == p and r["controller"] == "follow"]
        lat = [x for r in rs for x in r["latencies_ms"]]
        cpu = [x for r in rs for x in r["cpu_ms"]]
        kinds = Counter(k for r in rs for k in r["kinds"])
        fd = [x for r in rs for x in r["front_door_ms"]]
        fdc = [x for r in rs for x in r["front_door_cpu_ms"]]
        prog = [r["progress_replans"] for r in rs if "progress_replans" in r]  # (runs before the watch: none)
        by_kind = ', '.join(f'{k} {v}' for k, v in kinds.most_common()) + (f"; progress watch {sum(prog)}" if prog else "")
        L.append(f"| {m} | {p} | {_trio(lat)} | {_trio(cpu)} | {by_kind} | "
                 f"{_trio(fd)} | {_trio(fdc)} | {_trio([r['plan_ms'] for r in rs])} | "
                 + (f"{' / '.join(f'{np.median([r[k] for r in fs]):.2f}' for k in ('controller_ms_p50', 'controller_ms_p95'))}"
                    " (medians of the runs' p50 / p95) |" if fs else "not flown |"))
    allr = [r for r in ok if r["controller"] == "replan"]
    lat = [x for r in allr for x in r["latencies_ms"]]
    cpu = [x for r in allr for x in r["cpu_ms"]]
    fd = [x for r in allr for x in r["front_door_ms"]]
    L += ["", f"All settings pooled: replan wall mean {np.mean(lat) if lat else float('nan'):.2f} ms, p50 "
          f"{_pct(lat, 50):.2f} ms, p95 {_pct(lat, 95):.2f} ms, max {max(lat) if lat else float('nan'):.2f} ms "
          f"(CPU mean {np.mean(cpu) if cpu else float('nan'):.2f}, p50 {_pct(cpu, 50):.2f}, p95 {_pct(cpu, 95):.2f}, "
          f"max {max(cpu) if cpu else float('nan'):.2f}); the same requests from scratch: wall p50 "
          f"{_pct(fd, 50):.2f}, p95 {_pct(fd, 95):.2f} ms ({len(lat)} events)."]
    summary["latency_pooled"] = {"wall_p50": _pct(lat, 50), "wall_p95": _pct(lat, 95), "cpu_p50": _pct(cpu, 50),
                                 "cpu_p95": _pct(cpu, 95), "front_door_wall_p50": _pct(fd, 50),
                                 "front_door_wall_p95": _pct(fd, 95), "events": len(lat)}
    L += ["", "Per family (replan wall / CPU p95 over that family's events):", "",
          "| family | replan wall p50 / p95 | replan CPU p50 / p95 | from scratch wall p50 / p95 | replan events |",
          "|---|---|---|---|---|"]
    for f in fams:
        rs = [r for r in allr if r["family"] == f]
        lat = [x for r in rs for x in r["latencies_ms"]]
        cpu = [x for r in rs for x in r["cpu_ms"]]
        fd = [x for r in rs for x in r["front_door_ms"]]
        L.append(f"| {f} | {_pct(lat, 50):.2f} / {_pct(lat, 95):.2f} | {_pct(cpu, 50):.2f} / {_pct(cpu, 95):.2f} | "
                 f"{_pct(fd, 50):.2f} / {_pct(fd, 95):.2f} | {len(lat)} |")
    # what the run cost: the measure of what size fits (--jobs N runs N scenarios at once)
    setup, setup_cpu = {}, {}
    for r in ok:
        key = (r["family"], r["world_seed"], r["movers"], r["popups"], r["seed"])
        setup[key], setup_cpu[key] = r.get("setup_s"), r.get("setup_cpu_s")
    su = [x for x in setup.values() if x is not None]
    suc = [x for x in setup_cpu.values() if x is not None]
    L += ["", "## Cost of the run (seconds per flight: wall, and the worker's CPU)", "",
          "Setup = making the world and scenario (the generator's static plan and pop-up checks), the static plan "
          "from scratch, the tracker's empty-sky flight and the `uavplan.fly` anchor, once per scenario. CPU is the "
          "worker's process time: what a flight costs on an idle core.", "",
          "| controller | flights | wall median / p95 / max | wall total (min) | CPU median / p95 / max | CPU total (min) |",
          "|---|---|---|---|---|---|"]

    def cost(name, w, cp):
        cpu_cells = (f"{np.median(cp):.1f} / {_pct(cp, 95):.1f} / {max(cp):.1f} | {sum(cp) / 60:.1f}" if cp
                     else "- | -")
        L.append(f"| {name} | {len(w)} | {np.median(w):.1f} / {_pct(w, 95):.1f} / {max(w):.1f} | {sum(w) / 60:.1f} | "
                 f"{cpu_cells} |")

    for c in CONTROLLERS:
        rs = [r for r in ok if r["controller"] == c]
        cost(c, [r["wall_s"] for r in rs], [r["cpu_s"] for r in rs if "cpu_s" in r])
    if su:
        cost("setup", su, suc)
    if n_scen:
        tot = sum(r["wall_s"] for r in ok) + sum(su)
        per = tot / n_scen
        L += ["", f"Per scenario (its {len(CONTROLLERS)} flight(s) and setup): {per:.1f} s of worker wall time "
              f"({tot / 60:.1f} min in all): the issue's size ({FULL_SIZE_SCENARIOS:,} scenarios, these controllers) "
              f"would take {FULL_SIZE_SCENARIOS * per / 3600 / max(meta['jobs'], 1):.1f} h with `--jobs {meta['jobs']}` "
              "at this load."]
        if all("cpu_s" in r for r in ok) and len(suc) == len(su):
            cpu = (sum(r["cpu_s"] for r in ok) + sum(suc)) / n_scen
            L += [f"In CPU: {cpu:.1f} s per scenario, so {FULL_SIZE_SCENARIOS * cpu / 3600:.1f} h of CPU for the "
                  f"issue's size: {FULL_SIZE_SCENARIOS * cpu / 3600 / 2:.1f} h on this machine's 2 cores when nothing "
                  "else runs (`--jobs 2`; `--resume` continues a run cut short)."]
    # per family success
    L += ["", "## Success per world family (all settings)", "",
          "| family | scenarios | " + " | ".join(CONTROLLERS) + " |", "|---|---|" + "---|" * len(CONTROLLERS)]
    for f in fams:
        cells = []
        for c in CONTROLLERS:
            rs = [r for r in ok if r["family"] == f and r["controller"] == c]
            cells.append(f"{sum(r['success'] for r in rs)}/{len(rs)}")
        n = len({(r["world_seed"], r["movers"], r["popups"], r["seed"]) for r in ok if r["family"] == f})
        L.append(f"| {f} | {n} | " + " | ".join(cells) + " |")
    L += ["", "Per family and setting:", "", "| family | movers | pop-ups | " + " | ".join(CONTROLLERS) + " |",
          "|---|---|---|" + "---|" * len(CONTROLLERS)]
    for f in fams:
        for (m, p) in settings:
            cells = []
            for c in CONTROLLERS:
                rs = [r for r in ok if r["family"] == f and r["movers"] == m and r["popups"] == p and r["controller"] == c]
                cells.append(f"{sum(r['success'] for r in rs)}/{len(rs)}")
            if any(not x.endswith("/0") for x in cells):
                L.append(f"| {f} | {m} | {p} | " + " | ".join(cells) + " |")
    return "\n".join(L) + "\n", summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cities", type=int, default=30, help="paper cities (seeds 0..N-1)")
    ap.add_argument("--families", nargs="*", default=list(DEFAULT_FAMILIES))
    ap.add_argument("--family-seeds", type=int, default=1)
    ap.add_argument("--seeds", type=int, default=1, help="scenario seeds per world")
    ap.add_argument("--movers", type=int, nargs="+", default=[20, 50])
    ap.add_argument("--popups", type=int, nargs="+", default=[0, 3])
    ap.add_argument("--speed", type=float, default=4.0)
    ap.add_argument("--stall-s", type=float, default=30.0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--controllers", nargs="+", default=list(ALL_CONTROLLERS), choices=ALL_CONTROLLERS,
                    help="the controllers to fly (default all four)")
    ap.add_argument("--resume", action="store_true",
                    help="keep <out>.jsonl and fly only the scenarios it does not hold yet")
    ap.add_argument("--out", default="benchmarks/results/moving_families.md",
                    help="the tables (.md); beside it .json, .meta.json and the rows, .jsonl")
    ap.add_argument("--summarise", action="store_true", help="only rebuild the tables from <out>.jsonl")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    out = Path(args.out)
    jl = out.with_suffix(".jsonl")
    paper = [("paper", c) for c in range(args.cities)]
    fam = [(f, s) for s in range(args.family_seeds) for f in args.families]
    worlds = []  # interleaved, so that a run cut short still covers every family
    for k in range(max(len(paper), len(fam))):
        worlds += paper[k:k + 1] + fam[k:k + 1]
    jobs = [(f, ws, m, p, s, args.speed, args.stall_s, tuple(args.controllers)) for s in range(args.seeds)
            for (f, ws) in worlds for m in args.movers for p in args.popups]
    planned = len(jobs)
    if args.summarise:
        rows = [json.loads(x) for x in jl.read_text().splitlines() if x.strip()]
        meta = json.loads(out.with_suffix(".meta.json").read_text())
        meta["done"] = len({(r["family"], r["world_seed"], r["movers"], r["popups"], r["seed"]) for r in rows})
        meta["elapsed_min"] = meta.get("elapsed_min") or (time.time() - meta["t_start"]) / 60
    else:
        meta = {"argv": " ".join(sys.argv[1:] if argv is None else argv), "jobs": args.jobs, "cities": args.cities,
                "seeds": args.seeds, "families": args.families, "family_seeds": args.family_seeds,
                "speed": args.speed, "stall_s": args.stall_s, "planned": planned,
                "load": " ".join(f"{x:.1f}" for x in os.getloadavg()), "t_start": time.time(), "elapsed_min": None}
        rows = []
        spent = 0.0
        if args.resume and jl.exists():
            rows = [json.loads(x) for x in jl.read_text().splitlines() if x.strip()]
            have = {(r["family"], r["world_seed"], r["movers"], r["popups"], r["seed"]) for r in rows}
            jobs = [j for j in jobs if tuple(j[:5]) not in have]
            old = json.loads(out.with_suffix(".meta.json").read_text()) if out.with_suffix(".meta.json").exists() else {}
            spent = 60 * (old.get("elapsed_min") or 0.0)
            meta["load"] = old.get("load", meta["load"]) + f" (resumed at {meta['load']})"
            print(f"resuming: {len(have)} scenario(s) in {jl}, {len(jobs)} to fly", file=sys.stderr)
        else:
            jl.parent.mkdir(parents=True, exist_ok=True)
            jl.write_text("")
        out.with_suffix(".meta.json").write_text(json.dumps(meta))
        t0 = time.perf_counter() - spent

        def keep(res, k):
            rows.extend(res)
            with jl.open("a") as fh:
                for r in res:
                    fh.write(json.dumps(r) + "\n")
            print(f"{k}/{len(jobs)} {time.perf_counter() - t0:.0f}s", file=sys.stderr, flush=True)

        if args.jobs > 1:
            with ProcessPoolExecutor(args.jobs, initializer=_warm) as ex:
                futs = [ex.submit(run_one, j) for j in jobs]
                for k, fu in enumerate(as_completed(futs), 1):
                    keep(fu.result(), k)
        else:
            _warm()
            for k, j in enumerate(jobs, 1):
                keep(run_one(j), k)
        meta["elapsed_min"] = (time.perf_counter() - t0) / 60
        meta["done"] = len({(r["family"], r["world_seed"], r["movers"], r["popups"], r["seed"]) for r in rows})
        meta["load_end"] = " ".join(f"{x:.1f}" for x in os.getloadavg())
        out.with_suffix(".meta.json").write_text(json.dumps(meta))
    md, summary = summarise(rows, meta)
    out.write_text(md)
    out.with_suffix(".json").write_text(json.dumps({"summary": summary}, indent=1))
    print(md)


if __name__ == "__main__":
    main()
