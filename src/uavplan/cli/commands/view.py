"""``uavplan view``: one self-contained interactive HTML page of results on their world."""

from __future__ import annotations

import sys

from .._args import HTML, check_distinct_files, check_out_path, named_worlds


def register(sub):
    p = sub.add_parser("view", help="write an interactive 3D HTML page (works offline) of one or more results")
    p.add_argument("results", nargs="+", metavar="RESULT.json",
                   help="result files (uavplan.result/1); several results on one world compare planners; "
                   "or one flight log of `uavplan simulate` (animated, with a time slider), "
                        "or one plans file (uavplan.plans/1): the fleet with a time slider")
    p.add_argument("--out", required=True, help="output page (.html)")
    p.add_argument("--world", help="world file to draw (default: the world named or embedded in the results)")
    p.add_argument("--tree", action="store_true",
                   help="draw the explored tree / expanded cells (results saved with `plan --out --tree`)")
    p.add_argument("--title", help="page title")
    p.add_argument("--clearance-tube", action="store_true",
                   help="draw the clearance (params.clearance_m) as a translucent tube around each flown path")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...viz.sim_view import is_sim_log, view_log
    from ...viz.viewer import view_files

    out = check_out_path(args.out, HTML, kind="a page")
    check_distinct_files([("--out", args.out)],
                         [("RESULT", r) for r in args.results] + [("--world", args.world)]
                         + named_worlds(args.results, args.world))
    if len(args.results) == 1 and is_sim_log(args.results[0]):  # a closed-loop log: animated page
        size = view_log(args.results[0], out)
        print(f"wrote {out} ({size / 1e6:.1f} MB, flight log with time slider)")
        return 0
    if len(args.results) == 1 and _is_plans(args.results[0]):  # a fleet: trajectories with a time slider
        from ...viz.fleet_view import write_fleet_view

        info = write_fleet_view(out, args.results[0], world_path=args.world, title=args.title)
        print(f"wrote {out} ({info['bytes'] / 1e6:.1f} MB, {info['plans']} drones, "
              f"{info['conflicts_before']} conflicts before deconfliction marked)")
        return 0
    info = view_files(args.results, out, world_path=args.world, tree=args.tree, title=args.title,
                      clearance_tube=args.clearance_tube)
    for src in info["without_tree"]:
        print(f"uavplan: note: {src} holds no search tree (save it with `uavplan plan --out R.json --tree`)",
              file=sys.stderr)
    print(f"wrote {out} ({info['bytes'] / 1e6:.1f} MB, {info['results']} result(s))")
    return 0


def _is_plans(path) -> bool:
    """Does the file announce itself as uavplan.plans/1 (checked on its first bytes)?"""
    try:
        with open(path, "rb") as f:
            head = f.read(200)
    except OSError:
        return False
    return b'"uavplan.plans/1"' in head
