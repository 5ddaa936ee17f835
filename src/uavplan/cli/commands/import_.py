"""``uavplan import FORMAT FILE --out WORLD.json``: real maps in."""

from __future__ import annotations

from .._args import JSON, check_distinct_files, check_out_path


def register(sub):
    from ...world.importers import FORMATS

    p = sub.add_parser("import", help="convert a CityJSON / GeoJSON / OSM .pbf / Moving AI map into a world file",
                       description="; ".join(f"{k}: {v}" for k, v in FORMATS.items()))
    p.add_argument("format", choices=[*FORMATS, "geozones"],
                   help="input format (geozones: ED-318 / ED-269 UAS zones, written as no-fly zones of --world)")
    p.add_argument("file", help="input file")
    p.add_argument("--out", required=True, help="world file to write (uavplan.world/1 JSON)")
    p.add_argument("--crs", help="source CRS when the file names none (e.g. EPSG:7415); "
                                 "CityJSON without one is imported un-georeferenced")
    p.add_argument("--lod", help="cityjson: use geometries of this LoD only (default: each building's highest)")
    p.add_argument("--storey", type=float, default=None, metavar="M",
                   help="geojson/osm: metres per building:levels storey (default 3.0)")
    p.add_argument("--default-height", type=float, default=None, metavar="M",
                   help="geojson/osm: height of buildings with neither height nor levels (default 10)")
    p.add_argument("--height-policy", choices=["default", "conservative"], default=None,
                   help="geojson/osm: buildings without height or levels get --default-height (default), or "
                        "conservative: the tallest measured building within 100 m, else --max-height")
    p.add_argument("--max-height", type=float, default=None, metavar="M",
                   help="geojson/osm, conservative policy: height of unmeasured buildings with no measured "
                        "neighbour (default: the tallest measured building, at least --default-height)")
    p.add_argument("--pad", type=float, default=None, metavar="M",
                   help="free border around the data (default 20 m)")
    p.add_argument("--headroom", type=float, default=None, metavar="M",
                   help="free sky above the tallest building (default 30 m): the world's top, the highest "
                        "a path may fly; plan --ceiling lowers it further but never raises it")
    p.add_argument("--world", help="geozones: world whose local frame the zones are mapped into")
    p.add_argument("--at", metavar="ISO8601", help="geozones: keep the zones active at this time (default now)")
    p.add_argument("--avoid-conditional", action="store_true",
                   help="geozones: also keep zones that need an authorisation")
    p.add_argument("--bbox", metavar="LON0,LAT0,LON1,LAT1", help="osm: read only this window")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...errors import InputError
    from ...world.importers import import_world

    out = check_out_path(args.out, JSON, kind="a world file")
    check_distinct_files([("--out", args.out)], [("FILE", args.file)])
    if args.format == "geozones":
        return run_geozones(args, out)
    if args.world or args.at or args.avoid_conditional:
        raise InputError("--world, --at and --avoid-conditional apply to `import geozones` only")
    opts = {}
    if args.format in ("cityjson", "geojson") and args.crs:
        opts["crs"] = args.crs
    elif args.crs:
        raise InputError(f"--crs does not apply to the {args.format} importer")
    for flag, name, val, fmts in (("--storey", "storey_m", args.storey, ("geojson", "osm")),
                                  ("--default-height", "default_height_m", args.default_height, ("geojson", "osm")),
                                  ("--pad", "pad", args.pad, ("cityjson", "geojson", "osm")),
                                  ("--headroom", "headroom", args.headroom, ("cityjson", "geojson", "osm")),
                                  ("--max-height", "max_height_m", args.max_height, ("geojson", "osm"))):
        if val is None:
            continue
        if args.format not in fmts:
            raise InputError(f"{flag} does not apply to the {args.format} importer")
        if not (val > 0 and val < 1e6):
            raise InputError(f"{flag} must be a positive number of metres below 1e6, got {val}")
        opts[name] = val
    if args.height_policy:
        if args.format not in ("geojson", "osm"):
            raise InputError(f"--height-policy does not apply to the {args.format} importer")
        opts["height_policy"] = args.height_policy
    if args.lod:
        if args.format != "cityjson":
            raise InputError("--lod applies to the cityjson importer only")
        opts["lod"] = args.lod
    if args.bbox:
        if args.format != "osm":
            raise InputError("--bbox applies to the osm importer only")
        try:
            bb = [float(t) for t in args.bbox.split(",")]
        except ValueError:
            bb = []
        if len(bb) != 4 or not (bb[0] < bb[2] and bb[1] < bb[3]):
            raise InputError(f"--bbox must be LON0,LAT0,LON1,LAT1 with LON0 < LON1, LAT0 < LAT1, got {args.bbox!r}")
        opts["bounding_box"] = bb
    world, report = import_world(args.format, args.file, **opts)
    world.to_json(out)
    print("\n".join(report.lines()))
    print(f"wrote {out}")
    return 0


def run_geozones(args, out) -> int:
    """Zones -> a no-fly file of the world (``plan --no-fly``), or without --world a checked summary."""
    from ..._io import write_json
    from ...errors import InputError
    from ...geozones import read_geozones, summary_dict, zone_obstacles
    from ...world import load_world

    for flag, val in (("--crs", args.crs), ("--lod", args.lod), ("--bbox", args.bbox), ("--storey", args.storey),
                      ("--height-policy", args.height_policy), ("--max-height", args.max_height),
                      ("--default-height", args.default_height), ("--pad", args.pad),
                      ("--headroom", args.headroom)):
        if val is not None:
            raise InputError(f"{flag} does not apply to `import geozones`")
    zones = read_geozones(args.file)
    if args.world is None:
        write_json(out, summary_dict(zones), indent=1)
        print(f"geozones: {args.file}: {len(zones)} zone(s) read and checked (no --world: summary only)")
    else:
        prisms, records, report = zone_obstacles(zones, load_world(args.world), args.at, args.avoid_conditional)
        write_json(out, {"zones": [p.to_dict() for p in prisms], "geozones": report.to_dict()}, indent=1)
        print("\n".join(report.lines()))
    print(f"wrote {out}")
    return 0
