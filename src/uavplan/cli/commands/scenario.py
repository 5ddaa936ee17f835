"""``uavplan scenario``: a seeded scenario whose movers cross the planned route."""

from __future__ import annotations

from .._args import JSON, check_out_path, load_world_arg, point3


def register(sub):
    p = sub.add_parser("scenario", help="write a seeded closed-loop scenario (uavplan.scenario/1) with movers "
                       "crossing the planned route and pop-up obstacles")
    p.add_argument("--world", help="world file (default: the paper city of --seed)")
    p.add_argument("--movers", type=int, default=20, help="number of moving obstacles (default 20)")
    p.add_argument("--speed", type=float, default=4.0, help="mover speed, m/s (default 4)")
    p.add_argument("--popups", type=int, default=0, help="number of pop-up walls across the route (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--vehicle", help="vehicle file or built-in name (default matrice100)")
    p.add_argument("--start", help="X,Y,Z (default: the world's start)")
    p.add_argument("--goal", help="X,Y,Z (default: the world's goal)")
    p.add_argument("--sensor-range", type=float, default=40.0, help="sensing range, m (default 40)")
    p.add_argument("--rate", type=float, default=10.0, help="control rate, Hz (default 10)")
    p.add_argument("--out", required=True, help="output scenario (.json; the world is embedded)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...checks import check_seed
    from ...errors import InputError
    from ...sim.generator import generate_scenario

    out = check_out_path(args.out, JSON, kind="a scenario")
    seed = check_seed(args.seed, "--seed")
    world, _ = load_world_arg(args.world, seed)
    for name, v, hi in (("--sensor-range", args.sensor_range, 1e4), ("--rate", args.rate, 1000.0)):
        if not (v > 0 and v <= hi):
            raise InputError(f"{name} must be in (0, {hi:g}], got {v}")
    sc = generate_scenario(world, movers=args.movers, speed=args.speed, popups=args.popups, seed=seed,
                           vehicle=args.vehicle, sensor_range_m=args.sensor_range, rate_hz=args.rate,
                           start=None if args.start is None else point3(args.start, "--start"),
                           goal=None if args.goal is None else point3(args.goal, "--goal"))
    sc.save(out, embed_world=True)
    print(f"wrote {out}: {len(sc.movers)} movers at {args.speed:g} m/s, {len(sc.popups)} pop-up(s), seed {seed}")
    return 0
