"""``uavplan check-conflicts PLANS.json``: the independent exact check (exit 1 on any conflict)."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("check-conflicts", help="check a plans file for losses of separation, exactly between samples")
    p.add_argument("plans", help="plans file (uavplan.plans/1)")
    p.add_argument("--horizontal", type=float, metavar="M", help="horizontal minimum (default: the file's)")
    p.add_argument("--vertical", type=float, metavar="M", help="vertical minimum (default: the file's)")
    p.add_argument("--limit", type=int, default=50, help="print at most this many conflicts (50)")
    p.add_argument("--world", help="world file to check the plans' buildings in (default: the one the file names)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...errors import InputError
    from pathlib import Path

    from ...fleet import Separation, check_conflicts, check_obstacles, load_plans
    from ...world import load_world

    if args.limit < 0:
        raise InputError(f"--limit must be a non-negative number of conflicts to print, got {args.limit}")

    pf = load_plans(args.plans)
    sep = Separation(args.horizontal if args.horizontal is not None else pf.separation.horizontal_m,
                     args.vertical if args.vertical is not None else pf.separation.vertical_m)
    found = check_conflicts(pf.plans, sep)
    pairs = {(c.a, c.b) for c in found}
    print(f"check-conflicts: {len(pf.plans)} plans, minima {sep.horizontal_m:g} m / {sep.vertical_m:g} m: "
          f"{len(found)} conflict(s) between {len(pairs)} pair(s)")
    for c in found[:max(0, args.limit)]:
        print(f"  {c.a} - {c.b}: t {c.t_start:.2f}..{c.t_end:.2f} s, near ({c.where[0]:.1f}, {c.where[1]:.1f}, "
              f"{c.where[2]:.1f}), horizontal {c.min_horizontal_m:.1f} m")
    world = load_world(args.world) if args.world else (
        pf.world(Path(args.plans).parent) if pf.world_ref is not None else None)
    if world is None:
        print("check-conflicts: the file names no world and no --world is given: buildings not checked")
        return 1 if found else 0
    entered = check_obstacles(pf.plans, world)
    print(f"check-conflicts: {len(entered)} plan(s) enter an obstacle of the world")
    for e in entered[:max(0, args.limit)]:
        print(f"  {e.describe()}")
    return 1 if found or entered else 0
