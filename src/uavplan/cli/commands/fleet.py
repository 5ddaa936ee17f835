"""``uavplan fleet``: a seeded fleet of delivery-like missions (uavplan.fleet/1)."""

from __future__ import annotations

from .._args import JSON, check_out_path


def register(sub):
    p = sub.add_parser("fleet", help="generate a seeded fleet of delivery-like missions (uavplan.fleet/1)")
    p.add_argument("--world", required=True, help="world file the missions fly in")
    p.add_argument("--missions", type=int, required=True, metavar="N", help="number of missions")
    p.add_argument("--window", type=float, required=True, metavar="S",
                   help="departures are spread uniformly over [0, S] seconds")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--horizontal", type=float, default=30.0, metavar="M", help="horizontal separation minimum (30)")
    p.add_argument("--vertical", type=float, default=15.0, metavar="M", help="vertical separation minimum (15)")
    p.add_argument("--pad", type=float, default=5.0, metavar="M", help="pad height above the ground (5)")
    p.add_argument("--out", required=True, help="fleet file to write")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...fleet import Separation, generate_fleet
    from ...world import load_world

    out = check_out_path(args.out, JSON, kind="a fleet file")
    world = load_world(args.world)
    f = generate_fleet(world, args.missions, args.window, args.seed, separation=Separation(args.horizontal, args.vertical),
                       pad_m=args.pad, world_ref=str(args.world))
    f.save(out)
    print(f"fleet: {len(f.missions)} missions over {args.window:g} s, seed {args.seed}")
    print(f"wrote {out}")
    return 0
