"""``uavplan export RESULT.json --format plan|wpl|geojson|csv|kml|setpoints --out FILE``: missions out."""

from __future__ import annotations

from .._args import check_distinct_files, check_out_path, named_worlds


def register(sub):
    from ...export import FORMATS
    from ...export.thinning import DEFAULT_TOLERANCE_M

    p = sub.add_parser("export", help="write a planned result as a QGroundControl plan, WPL, GeoJSON, CSV or KML")
    p.add_argument("result", help="result file (uavplan.result/1 JSON, from `uavplan plan --out`)")
    p.add_argument("--format", required=True, choices=(*FORMATS, "bluesky"),
                   help="output format (bluesky: a plans file, uavplan.plans/1, as a BlueSky scenario)")
    p.add_argument("--out", required=True, help="file to write")
    p.add_argument("--origin", metavar="LAT,LON,ALT",
                   help="geo-reference of the local (0, 0, 0); default: the world's origin")
    p.add_argument("--world", help="world file the result was planned in (default: the one it names)")
    p.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE_M, metavar="M",
                   help=f"thinning tolerance (m): dropped points stay this close to the legs ({DEFAULT_TOLERANCE_M})")
    p.add_argument("--firmware", default="px4", choices=["px4", "ardupilot", "generic"], help="plan: firmwareType")
    p.add_argument("--vehicle-type", default="multirotor", choices=["multirotor", "fixedwing", "vtol"],
                   help="plan: vehicleType")
    p.add_argument("--vehicle", help="vehicle file or built-in name whose trajectory gives the leg speeds "
                                     "and setpoints (default matrice100)")
    p.add_argument("--end", default="land", choices=["land", "rtl", "hover"],
                   help="plan/wpl: how the mission ends: land at the goal (default), return to launch, hover")
    p.add_argument("--dt", type=float, default=0.1, metavar="S", help="setpoints: sample period (default 0.1 s, 10 Hz)")
    p.add_argument("--cruise-speed", type=float, metavar="M/S",
                   help="plan: cruiseSpeed (default: the fastest leg speed of the vehicle's trajectory)")
    p.add_argument("--hover-speed", type=float, default=5.0, metavar="M/S", help="plan: hoverSpeed (default 5)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...errors import InputError
    from ...export import SUFFIXES, export_result
    from ...world.frame import parse_origin

    out = check_out_path(args.out, SUFFIXES[args.format], kind=f"{args.format} output")
    check_distinct_files([("--out", args.out)],
                         [("RESULT", args.result), ("--world", args.world)] + named_worlds([args.result], args.world))
    origin = parse_origin(args.origin) if args.origin else None
    if args.format == "bluesky":
        return _bluesky(args, out, origin)
    if not (args.tolerance >= 0 and args.tolerance < 1e6):
        raise InputError(f"--tolerance must be a number of metres in [0, 1e6), got {args.tolerance}")
    opts = {}
    if args.format == "plan":
        opts = dict(firmware=args.firmware, vehicle_type=args.vehicle_type, cruise_speed=args.cruise_speed,
                    hover_speed=args.hover_speed)
    import sys

    from ...export import load_result
    from ...flight.energy import result_energy

    result = load_result(args.result)
    energy = result_energy(result, args.vehicle)  # planned with (or given) a vehicle: check the budget
    if energy is not None and not energy[1]:
        print(f"uavplan: mission over the battery budget: {energy[2]}; nothing written", file=sys.stderr)
        return 1
    m = export_result(result, args.format, out, world=args.world, origin=origin,
                      tolerance_m=args.tolerance, vehicle=args.vehicle, end=args.end, dt=args.dt, **opts)
    if energy is not None:
        e = energy[0]
        print(f"energy {e['energy_wh']:.2f} Wh ({e['energy_wh_per_km']:.1f} Wh/km), peak {e['peak_power_w']:.0f} W, "
              f"{100 * e['battery_used_fraction']:.1f} % of the battery ({energy[2]})")
    print(f"{args.format}: {len(m.local)} waypoints (thinned with tolerance {args.tolerance} m), "
          f"home lat {m.home[0]:.7f}, lon {m.home[1]:.7f}, alt {m.home[2]:.2f} m")
    if m.leg_speeds is not None and m.leg_speeds.size and args.format != "setpoints":
        print(f"  leg speeds {m.leg_speeds.min():.1f}-{m.leg_speeds.max():.1f} m/s, end: {m.end}")
        if args.format == "plan" and args.cruise_speed is not None:  # a user may expect it to set the legs
            print(f"  note: --cruise-speed {args.cruise_speed:g} m/s is the plan's cruiseSpeed (QGC's default); "
                  "each leg's DO_CHANGE_SPEED keeps the trajectory's speed above")
    elif m.leg_speeds is not None and args.format != "setpoints":  # start and goal at one point
        print(f"  no legs (one waypoint), end: {m.end}")
    print(f"altitudes: {m.ground_note}")
    if m.fence is not None and args.format == "plan":
        print(f"geofence: {len(m.fence.polygons)} exclusion polygon(s), {len(m.fence.circles)} circle(s)")
        for name, why in m.fence.skipped:
            print(f"  not fenced: {name}: {why} (QGC fences are 2D)")
    print(f"wrote {out}")
    return 0


def _bluesky(args, out, origin) -> int:
    import sys

    from ...export.bluesky import ConflictsError, export_bluesky

    try:
        info = export_bluesky(args.result, out, origin=origin, world=args.world)
    except ConflictsError as e:
        print(f"uavplan: {e}", file=sys.stderr)
        return 1
    if info["default_origin"]:
        o = info["origin"]
        print(f"uavplan: note: the world has no origin; using the default lat {o['lat']}, lon {o['lon']} "
              "(set one with --origin LAT,LON)", file=sys.stderr)
    print(f"bluesky: {info['drones']} drones")
    print(f"wrote {out}")
    return 0
