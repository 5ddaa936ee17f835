"""``uavplan bench``: many planners x worlds x seeds, in parallel, one row per run."""

from __future__ import annotations

import sys

from ...errors import InputError


def register(sub):
    p = sub.add_parser("bench", help="run a sweep of planners x worlds x seeds (local pool or Dask)",
                       description="Run a sweep from --config FILE.toml or from flags; one row per run to "
                                   "--out (CSV) and the same name with .jsonl. See docs/experiments.md.")
    p.add_argument("--config", help="sweep file (TOML); planner/world flags are then not allowed")
    p.add_argument("--planner", action="append", metavar="NAME[:K=V,...]",
                   help="planner with options, repeatable, e.g. drrt or 'drrt:step_size=8,p_target=0.5'")
    p.add_argument("--cities", help="paper-city seeds, e.g. 0-29 or 0,3,7 (default 0 when no --world)")
    p.add_argument("--world", action="append", metavar="FILE", help="world file, repeatable")
    p.add_argument("--seeds", default="0", help="planner seeds, e.g. 0-3 (default 0)")
    p.add_argument("--pair", action="store_true",
                   help="run i uses world i with seed i (the paper: a new city per run) instead of every "
                        "world x every seed")
    p.add_argument("--name", help="sweep name (progress bar, OMPL experiment)")
    p.add_argument("--timeout", type=float, help="seconds per run; a longer run becomes a failed row")
    p.add_argument("--workers", type=int, help="local worker processes (default: one per core; 0: in this "
                                               "process, no timeout)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    p.add_argument("--out", default="bench_results.csv", help="results CSV (default bench_results.csv)")
    p.add_argument("--resume", action="store_true", help="skip runs already in --out")
    p.add_argument("--retry-failed", action="store_true", help="with --resume: run error/timeout rows again")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out")
    p.add_argument("--ompl-log", metavar="FILE", help="also write an OMPL benchmark log (ompl_benchmark_statistics)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def planner_flag(text: str):
    """'NAME' or 'NAME:K=V,K=V' -> (name, options, label)."""
    from .._args import options

    name, _, rest = text.partition(":")
    opts = options([kv for kv in rest.split(",") if kv.strip()]) if rest.strip() else {}
    label = name.strip() if not opts else f"{name.strip()}[{','.join(f'{k}={v}' for k, v in opts.items())}]"
    return name.strip(), opts, label


def build_sweep(args):
    from ...experiments.spec import (Sweep, load_sweep, parse_seeds, planner_entry, world_refs)

    if args.config:
        if args.planner or args.world or args.cities or args.pair or args.seeds != "0":
            raise InputError("--config: give planners, worlds and seeds in the file, not as flags")
        sw = load_sweep(args.config)
        if args.timeout is not None:
            sw.timeout = args.timeout
        if args.name:
            sw.name = args.name
        Sweep.__post_init__(sw)
        return sw
    if not args.planner:
        raise InputError("give at least one --planner (or --config FILE)")
    planners = [planner_entry(*planner_flag(t)) for t in args.planner]
    worlds = []
    for f in args.world or []:
        worlds += world_refs({"kind": "file", "path": f}, f"--world {f}")
    if args.cities or not worlds:
        worlds += world_refs({"kind": "paper_city", "seeds": args.cities or "0"}, "--cities")
    source = "uavplan bench " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "uavplan bench"
    return Sweep(args.name or "bench", planners, worlds, parse_seeds(args.seeds, "--seeds"),
                 "zip" if args.pair else "cross", args.timeout, source)


def run(args) -> int:
    from ...experiments import run_sweep, tables
    from ...experiments.ompl_log import write_ompl_log
    from ...experiments.rows import jsonl_path
    from .._args import CSV, check_distinct_files, check_out_path

    out = check_out_path(args.out, CSV, kind="the results table")
    if args.ompl_log:
        check_out_path(args.ompl_log)
    check_distinct_files([("--out", args.out), ("--out's JSONL", jsonl_path(out)), ("--ompl-log", args.ompl_log)],
                         [("--config", args.config)] + [("--world", w) for w in args.world or []])
    if args.retry_failed and not args.resume:
        raise InputError("--retry-failed needs --resume")
    sw = build_sweep(args)
    res = run_sweep(sw, out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                    retry_failed=args.retry_failed, force=args.force, progress=not args.quiet)
    print(f"{sw.name}: ran {res.ran} run(s) in {res.wall_s:.1f} s ({res.failed} failed), "
          f"skipped {res.skipped} already in {out}")
    print(f"wrote {out} and {jsonl_path(out)}")
    if args.ompl_log:
        write_ompl_log(args.ompl_log, res.rows, experiment=sw.name, setup=sw.source,
                       timeout=sw.timeout, total_time_s=res.wall_s)
        print(f"wrote {args.ompl_log} (ompl_benchmark_statistics {args.ompl_log} -d results.db)")
    if res.rows:
        print()
        print(tables.markdown(tables.summarize(res.rows)), end="")
    return 0
