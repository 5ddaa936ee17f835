"""``uavplan planners``: list the methods with their parameters, defaults and ranges."""

from __future__ import annotations

import json


def register(sub):
    p = sub.add_parser("planners", help="list planners and their parameters")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args) -> int:
    from ... import planners
    from ...api import COMMON_PARAMS

    specs = planners.describe()
    if args.json:
        print(json.dumps({"planners": specs, "common": [p.describe() for p in COMMON_PARAMS]}, indent=1))
        return 0
    for s in specs:
        print(f"{s['name']}: {s['doc']}")
        for p in s["params"]:
            rng = f" range {p['range']}" if "range" in p else ""
            ch = f" one of {p['choices']}" if "choices" in p else ""
            print(f"    {p['name']} = {p['default']!r}{rng}{ch}  {p['doc']}")
    print("every planner also takes:")
    for p in COMMON_PARAMS:
        default = repr(p.default) if p.default is not None else ("per planner" if p.name == "postprocess" else "none")
        print(f"    {p.name} = {default}  {p.doc}")
    return 0
