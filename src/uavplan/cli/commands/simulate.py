"""``uavplan simulate``: fly a scenario in closed loop and write the log (SPEC section 10)."""

from __future__ import annotations

from .._args import JSON, check_out_path, options


def register(sub):
    p = sub.add_parser("simulate", help="fly a scenario in closed loop with a controller; write the log")
    p.add_argument("scenario", metavar="SCENARIO.json", nargs="?", help="scenario file (uavplan.scenario/1)")
    p.add_argument("--list", action="store_true", help="list the controllers and their parameters, then exit")
    p.add_argument("--controller", default="replan",
                   help="follow, dwa, replan or vo (default replan; `uavplan simulate --list` shows parameters)")
    p.add_argument("-o", "--option", action="append", metavar="NAME=VALUE", help="controller parameter (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="seed of the controller (replanning) (default 0)")
    p.add_argument("--out", help="output log (.json)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...checks import check_seed
    from ...errors import InputError
    from ...sim import controllers, load_scenario, simulate

    if args.list:
        for c in controllers.describe():
            print(f"{c['name']}: {c['doc']} [{c['reference']}]")
            for prm in c["params"]:
                rng = f" range {prm['range']}" if "range" in prm else ""
                print(f"    {prm['name']} = {prm['default']!r} ({prm['type']}{rng}): {prm['doc']}")
        return 0
    if args.scenario is None:
        raise InputError("give a scenario file (or --list)")
    out = check_out_path(args.out, JSON, kind="a flight log") if args.out else None
    seed = check_seed(args.seed, "--seed")
    controllers.resolve(args.controller, options(args.option))  # fail before loading anything
    sc = load_scenario(args.scenario)
    r = simulate(sc, controller=args.controller, seed=seed, params=options(args.option))
    if out is not None:
        r.save(out)
    m = r.metrics
    if "time_ratio" in m:
        lat = "" if m["replan_ms_p95"] is None else \
            f", {m['replans']} replans (p95 {m['replan_ms_p95']:.1f} ms wall, {m['replan_cpu_ms_p95']:.1f} ms CPU)"
        ratio = "n/a (no trajectory of the static plan)" if m["time_ratio"] is None else f"{m['time_ratio']:.3f}"
        coll = "" if "collision" in r.message else f"{m['collisions']} collision(s), "  # said once
        print(f"{args.controller}: {r.message}; {coll}min clearance "
              f"{m['min_clearance_m']:.2f} m, time ratio {ratio}{lat}"
              + (f"; wrote {out}" if out else ""))
    else:
        print(f"{args.controller}: {r.message}")
    return 0 if r.success else 1
