"""``uavplan plan``: plan one path and print a summary."""

from __future__ import annotations

import sys

from .._args import HTML, JSON, PNG, check_distinct_files, check_out_path, load_world_arg, options, point3


def register(sub):
    p = sub.add_parser("plan", help="plan a path (default: the paper city of seed 0, drrt_plus)")
    p.add_argument("--world", help="world file (uavplan.world/1 JSON or a registered format); "
                                   "default: the paper city of --city-seed")
    p.add_argument("--city-seed", type=int, default=0, help="paper city used without --world (default 0)")
    p.add_argument("--planner", default="drrt_plus",
                   help="method name (default drrt_plus, the recommended one; see `uavplan planners`)")
    p.add_argument("--start", help="X,Y,Z (default: the world's start)")
    p.add_argument("--goal", help="X,Y,Z (default: the world's goal)")
    p.add_argument("--start-geo", metavar="LAT,LON,ALT", help="start in geography (ALT metres AGL; ,AMSL for sea level)")
    p.add_argument("--goal-geo", metavar="LAT,LON,ALT", help="goal in geography (as --start-geo)")
    p.add_argument("--via", dest="vias", action="append", type=lambda t: ("m", t), metavar="X,Y,Z",
                   help="a stop on the way, repeatable, visited in order (the flown curve passes through it)")
    p.add_argument("--via-geo", dest="vias", action="append", type=lambda t: ("geo", t), metavar="LAT,LON,ALT",
                   help="a stop in geography, repeatable (mixes with --via in command-line order)")
    p.add_argument("--order", choices=["given", "best"], default="given",
                   help="via order: as given, or best = least total cost (exact up to 10 stops)")
    p.add_argument("--return", dest="return_home", action="store_true", help="come back to the start after the goal")
    p.add_argument("--seed", type=int, default=0, help="planner seed (default 0)")
    p.add_argument("-o", "--option", action="append", metavar="NAME=VALUE",
                   help="planner option, repeatable (e.g. -o step_size=8)")
    p.add_argument("--ceiling", type=float, metavar="M", help="airspace ceiling, metres above ground (ceiling_m)")
    p.add_argument("--clearance", type=float, metavar="M", help="keep this far from every obstacle (clearance_m)")
    p.add_argument("--no-fly", metavar="ZONES.json",
                   help="no-fly zones: box/prism obstacles (JSON) or lon/lat polygons (GeoJSON)")
    p.add_argument("--vehicle", metavar="NAME|V.json",
                   help="vehicle (built-in name or uavplan.vehicle/1 file): fly the path, add the trajectory "
                        "and energy metrics to the result, and refuse (exit 1, no file) a mission over the "
                        "battery budget")
    p.add_argument("--wind", metavar="SPEED@FROM_DEG[,ALPHA]",
                   help="wind: m/s at 10 m, blowing from (deg clockwise from north), optional power-law "
                        "exponent; informs -o cost=energy and the energy figures")
    p.add_argument("--geozones", metavar="ZONES.json",
                   help="ED-318 / ED-269 UAS geographical zones: prohibited ones active at --at are avoided")
    p.add_argument("--at", metavar="ISO8601", help="flight time for the zones' applicability (default: now, UTC)")
    p.add_argument("--avoid-conditional", action="store_true",
                   help="also avoid zones that need an authorisation (REQ_AUTHORIZATION, CONDITIONAL)")
    p.add_argument("--dem", metavar="GROUND.tif",
                   help="GeoTIFF ground elevation (AMSL): buildings and path on the real ground, --ceiling above it")
    p.add_argument("--out", help="write the result (uavplan.result/1 JSON)")
    p.add_argument("--png", help="draw the city with the raw and smoothed path")
    p.add_argument("--html", help="write an interactive 3D page (self-contained HTML) of the result")
    p.add_argument("--tree", action="store_true", help="store the search tree in --out (and draw it in --html)")
    p.set_defaults(func=run)


def _point(metres, geo, flag):
    if metres is not None and geo is not None:  # an empty value is given too: it is an error, not absent
        from ...errors import InputError

        raise InputError(f"give {flag} or {flag}-geo, not both")
    if geo is not None:
        from ...geopoint import parse_geo

        return parse_geo(geo, f"{flag}-geo")
    return point3(metres, flag) if metres is not None else None


def summary(r) -> str:
    m = r.metrics
    if not r.success:
        return f"{r.method}: FAILED - {r.message} (searched {m['searched']}, {1000 * m['time_s']:.2f} ms)"
    s = (f"{r.method}: {r.message}\n"
         f"  search   {1000 * m['time_s']:.3f} ms, smoothing {1000 * m['smoothing_time_s']:.3f} ms, "
         f"searched {m['searched']}\n"
         f"  path     {m['length_m']:.1f} m, {m['waypoints']} waypoints, max turn {m['max_turn_deg']:.1f} deg, "
         f"{m['turns_over_45']} turns > 45 deg")
    if m["smoothed_length_m"] is not None:
        s += (f"\n  smoothed {m['smoothed_length_m']:.1f} m, max turn {m['smoothed_max_turn_deg']:.1f} deg, "
              f"{m['smoothed_turns_over_45']} turns > 45 deg")
    if m.get("energy_wh") is not None:
        s += (f"\n  energy   {m['energy_wh']:.2f} Wh ({m['energy_wh_per_km']:.1f} Wh/km), peak {m['peak_power_w']:.0f} W, "
              f"{100 * m['battery_used_fraction']:.1f} % of the battery")
    return s


def run(args) -> int:
    from ... import api, progress
    from ...checks import check_seed

    outs = [check_out_path(p, sfx, what, kind) for p, sfx, what, kind in (
        (args.out, JSON, "--out", "a result"), (args.png, PNG + (".svg",), "--png", "the figure"),
        (args.html, HTML, "--html", "a page")) if p]
    check_distinct_files([("--out", args.out), ("--png", args.png), ("--html", args.html)],
                         [("--world", args.world), ("--no-fly", args.no_fly), ("--geozones", args.geozones),
                          ("--dem", args.dem), ("--vehicle", args.vehicle)])
    world, world_ref = load_world_arg(args.world, check_seed(args.city_seed, "--city-seed"))
    start, goal = _point(args.start, args.start_geo, "--start"), _point(args.goal, args.goal_geo, "--goal")
    opts = options(args.option)
    if args.vias:
        opts["via"] = [_point(t, None, "--via") if kind == "m" else _point(None, t, "--via")
                       for kind, t in args.vias]
    if args.order != "given" or args.return_home:
        opts.update(order=args.order, return_home=args.return_home)
    if args.tree:
        from ... import planners

        if any(p.name == "record_cells" for p in planners.get(args.planner).params):
            opts.setdefault("record_cells", True)  # grid planners collect their cells on request
    for key, val in (("ceiling_m", args.ceiling), ("clearance_m", args.clearance), ("no_fly", args.no_fly),
                     ("vehicle", args.vehicle), ("wind", args.wind), ("dem", args.dem)):
        if val is not None:
            opts[key] = val
    if args.geozones:
        opts.update(geozones=args.geozones, at=args.at, avoid_conditional=args.avoid_conditional)
    elif args.at or args.avoid_conditional:
        from ...errors import InputError

        raise InputError("--at and --avoid-conditional apply with --geozones only")
    vehicle = None
    if args.vehicle:
        from ...flight.vehicle import load_vehicle

        vehicle = load_vehicle(args.vehicle)  # a bad vehicle file fails before any planning
    with progress.reporting(sys.stderr):  # compiling, long searches: said on stderr
        r = api.plan(world, start, goal, method=args.planner, seed=args.seed, **opts)
    if "geozones" in r.params:
        from ...geozones import report_lines

        print("\n".join(report_lines(r.params["geozones"])))
    print(summary(r))
    if "mission" in r.extra:
        ms = r.extra["mission"]
        print(f"  mission  {' -> '.join(ms['stop_names'])} ({ms['legs_planned']} legs planned, "
              f"order {ms['order_method']}, {ms['planning_time_s']:.2f} s)")
    if r.extra.get("over_budget"):
        return 1  # an unflyable mission: no file written
    if vehicle is not None and r.success:
        from ...flight.fly import fly
        from ...flight.wind import parse_wind

        f = fly(r, vehicle, world=world, wind=parse_wind(args.wind) if args.wind else None)
        if not f.success:
            print(f"  flight   FAILED - {f.message}")
            return 1
        r.metrics.update(f.metrics)
        r.extra["vehicle"] = vehicle.to_dict()
        m = f.metrics
        print(f"  flight   {m['flight_time_s']:.1f} s ({vehicle.name}), max {m['max_speed_ms']:.2f} m/s, "
              f"climb {m['climb_m']:.1f} m, descent {m['descent_m']:.1f} m, energy {m['energy_wh']:.2f} Wh")
    if args.out:
        r.save(outs[0], world=world_ref if world_ref else world, include_tree=args.tree)
        print(f"wrote {args.out}")
    if args.png:
        from ...viz.static import plot_world_paths

        plot_world_paths(world, [r], args.png)
        print(f"wrote {args.png}")
    if args.html:
        from ...viz.viewer import write_view

        d = r.to_dict(world_ref)
        if args.tree and r.tree is not None:
            d["tree"] = r.tree
        label = world_ref or f"paper city of seed {args.city_seed}"
        write_view(args.html, world, [d], tree=args.tree, world_label=label)
        print(f"wrote {args.html}")
    return 0 if r.success else 1
