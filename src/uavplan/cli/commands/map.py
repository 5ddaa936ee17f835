"""``uavplan map``: write a generated city as a world file (default: the paper's city)."""

from __future__ import annotations

from .._args import JSON, check_distinct_files, check_out_path


def register(sub):
    p = sub.add_parser("map", help="write a generated city (uavplan.world/1 JSON): the paper's, or a "
                                   "world family's (--family)")
    p.add_argument("--seed", type=int, default=0, help="city seed (default 0)")
    p.add_argument("--family", default="paper",
                   help="world family (docs/city.md): paper (default), dense, manhattan, walls, courtyard, "
                        "rooftop, overhang, metropolis, helsinki-10/30/60, delft-10/30/60, rotterdam-10/30/60, "
                        "movingai (the real ones need the shared data folder, $UAVPLAN_DATA)")
    p.add_argument("--out", required=True, help="output world file (.json)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...checks import check_seed
    from ...world import paper_city
    from ...world.families import family_world

    out = check_out_path(args.out, JSON, kind="a world file")
    check_distinct_files([("--out", args.out)])
    seed = check_seed(args.seed, "--seed")
    # the paper's city is written exactly as before the families existed
    w = paper_city(seed) if args.family == "paper" else family_world(args.family, seed)
    if w.voxels is not None:
        from ...errors import InputError

        raise InputError(f"{args.family}: a voxel map cannot be written as a world file; plan on "
                         f"{w.meta.get('source', 'the .3dmap file')} with start {w.start.tolist()} and goal "
                         f"{w.goal.tolist()}")
    w.to_json(out)
    what = "voxel map" if w.voxels is not None else f"{len(w.obstacles)} buildings"
    print(f"wrote {out}: {args.family} city, {what}, bounds {w.lo.tolist()}..{w.hi.tolist()}, "
          f"start {w.start.tolist()}, goal {w.goal.tolist()}")
    return 0
