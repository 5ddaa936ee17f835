"""``uavplan deconflict FLEET.json --out PLANS.json``: every mission planned, no two drones too close."""

from __future__ import annotations

from .._args import JSON, check_out_path


def register(sub):
    p = sub.add_parser("deconflict", help="plan a fleet and deconflict it in space and time (uavplan.plans/1)")
    p.add_argument("fleet", help="fleet file (uavplan.fleet/1)")
    p.add_argument("--out", required=True, help="plans file to write (uavplan.plans/1)")
    p.add_argument("--planner", default="drrt_plus", help="planner of each route (default drrt_plus)")
    p.add_argument("--seed", type=int, default=0, help="planner seed (default 0)")
    p.add_argument("--layers", metavar="Z1,Z2,...", help="cruise altitudes (m); default: above the pads, "
                                                         "one vertical minimum + 5 m apart")
    p.add_argument("--vehicle", help="vehicle file or built-in (default matrice100)")
    p.add_argument("--buffer", type=float, default=1.0, metavar="M",
                   help="reservation margin on top of the minima (m, default 1); 20 for plans to be flown "
                        "by BlueSky's own guidance (its measured tracking error, docs/fleet.md)")
    p.add_argument("--no-repair", action="store_true", help="prioritised planning only, no conflict-based search (CBS) repair")
    p.add_argument("--scheduler", metavar="ADDR", help="plan the routes on a Dask cluster (tcp://HOST:8786)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...errors import InputError, MissionError
    from ...fleet import deconflict, load_fleet

    out = check_out_path(args.out, JSON, kind="a plans file")
    fleet = load_fleet(args.fleet)
    layers = None
    if args.layers is not None:  # "" too: an empty list is no default
        try:
            layers = [float(v) for v in args.layers.split(",")]
        except ValueError:
            raise InputError(f"--layers must be comma-separated numbers, got {args.layers!r}") from None
    mapper = None
    if args.scheduler:
        from ...experiments.dask_backend import dask_map

        mapper = dask_map(args.scheduler)
    try:
        r = deconflict(fleet.world, fleet.missions, fleet.separation, planner=args.planner, seed=args.seed,
                       vehicle=args.vehicle, layers=layers, mapper=mapper, repair=not args.no_repair,
                       buffer_m=args.buffer)
    except MissionError as e:  # a mission's values (a start in a building...): the file holds them
        raise e.in_file(args.fleet) from None
    m = r.metrics
    print(f"deconflict: {r.message}")
    print(f"  conflicts before {m['conflicts_before']}, after {m['conflicts']} (independent exact checker)")
    print(f"  delay median {m['median_delay_s']:.1f} s, max {m['max_delay_s']:.1f} s, total {m['total_delay_s']:.0f} s; "
          f"{m['delayed_departures']} delayed, {m['layer_changes']} on another layer, {m['speed_changes']} slowed, "
          f"{m['repaired']} repaired")
    print(f"  planning {m['planning_time_s']:.1f} s (routes {m['route_planning_s']:.1f}, "
          f"reservations {m['reservation_s']:.1f}, check {m['check_s']:.1f})")
    for u in r.unplanned[:20]:
        print(f"  unplanned {u['id']}: {u['reason']}")
    if len(r.unplanned) > 20:
        print(f"  ... {len(r.unplanned) - 20} more unplanned (see the file)")
    r.save(out, world_ref=fleet.world_ref if fleet.world_ref else fleet.world.to_dict())
    print(f"wrote {out}")
    return 0 if r.success else 1
