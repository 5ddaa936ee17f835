"""``uavplan fly RESULT.json [--vehicle V.json] --out TRAJ.csv|json [--png FIG.png]``."""

from __future__ import annotations

from .._args import CSV, JSON, PNG, check_out_path


def register(sub):
    p = sub.add_parser("fly", help="time-parametrise a planned result: the trajectory the vehicle flies")
    p.add_argument("result", help="result file (uavplan.result/1 JSON, from `uavplan plan --out`)")
    p.add_argument("--vehicle", help="vehicle file (uavplan.vehicle/1 JSON) or built-in name "
                                     "(see `uavplan vehicles`; default matrice100)")
    p.add_argument("--wind", metavar="SPEED@FROM_DEG[,ALPHA]",
                   help="wind: m/s at 10 m, blowing from (deg clockwise from north), optional power-law exponent "
                        "(limits the ground speed by the airspeed limit; informs the energy)")
    p.add_argument("--dt", type=float, default=0.1, metavar="S", help="sample period in seconds (default 0.1)")
    p.add_argument("--world", help="world file the result was planned in (default: the one it names)")
    p.add_argument("--origin", metavar="LAT,LON,ALT",
                   help="geo-reference of the local (0, 0, 0) for the CSV's lat/lon/alt (default: the world's)")
    p.add_argument("--no-densify", action="store_true",
                   help="fly the smoothed path's polyline as it is (every vertex a kink: slow in turns)")
    p.add_argument("--round-m", type=float, default=None, metavar="M",
                   help="window of the rounded curve the samples lie on, in metres (default 2; 0: on the "
                        "densified polyline, slower at a fine --dt; docs/trajectory.md)")
    p.add_argument("--out", required=True, help="trajectory file: .csv (SPEC section 7 columns) or .json")
    p.add_argument("--png", help="altitude and speed against distance and time, over the buildings")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...flight.fly import read_result, result_world, fly
    from ...flight.vehicle import load_vehicle

    out = check_out_path(args.out, CSV + JSON, kind="a trajectory")
    png = check_out_path(args.png, PNG, "--png", "the figure") if args.png else None
    vehicle = load_vehicle(args.vehicle)
    d = read_result(args.result)
    world = result_world(d, args.world)
    from ...flight.wind import parse_wind

    wind = parse_wind(args.wind) if args.wind else None
    f = fly(d, vehicle, dt=args.dt, world=world, densify=not args.no_densify,
            wind=None if wind is None or wind.is_calm else wind,
            **({} if args.round_m is None else {"round_m": args.round_m}))
    if not f.success:
        print(f"fly: FAILED - {f.message}")
        return 1
    tr = f.trajectory
    frame = None
    origin = None
    if args.origin:
        from ...world.frame import parse_origin

        origin = parse_origin(args.origin)
    elif world is not None and world.origin:
        origin = world.origin
    if origin is not None and str(out).lower().endswith(".csv"):
        from ...world.frame import LocalFrame

        frame = LocalFrame.from_origin(origin)
    tr.save(out, frame=frame)
    m = f.metrics
    print(f"fly ({vehicle.name}): {f.message}\n"
          f"  {len(tr.t)} samples every {tr.dt:g} s, max speed {m['max_speed_ms']:.2f} m/s, "
          f"max accel {m['max_accel_ms2']:.2f} m/s^2, climb {m['climb_m']:.1f} m, descent {m['descent_m']:.1f} m")
    if "energy_wh" in m:
        from ...flight.energy import battery_check

        print(f"  energy {m['energy_wh']:.2f} Wh ({m['energy_wh_per_km']:.1f} Wh/km), peak {m['peak_power_w']:.0f} W, "
              f"{100 * m['battery_used_fraction']:.1f} % of the battery ({battery_check(m['energy_wh'], vehicle)[1]})")
    print(f"wrote {out}")
    if png:
        from ...viz.flight import plot_flight

        plot_flight(tr, png, world=world)
        print(f"wrote {png}")
    return 0
