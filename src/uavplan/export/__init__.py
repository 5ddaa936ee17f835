"""Exporters: planned results out as missions for ground-control software.

``export_result(result, fmt, out, world=None, origin=None, tolerance_m=1.0, vehicle=None,
end="land", dt=0.1, **options)`` writes ``fmt`` in ``plan`` (QGroundControl), ``wpl``
(QGC WPL 110), ``geojson``, ``csv``, ``kml`` or ``setpoints`` (time-stamped offboard
setpoints); ``uavplan export RESULT.json --format F --out FILE`` is the same from the
command line.  Waypoints are the smoothed path thinned (:mod:`.thinning`) and
geo-referenced with the world's ``origin`` (:mod:`uavplan.world.frame`); ``plan`` and ``wpl`` carry the
speed the vehicle's trajectory reaches on each leg and end as ``end`` says (:mod:`.speeds`).
See ``docs/export.md``.
"""

from __future__ import annotations

from .._io import atomic_write_text
from ..errors import InputError
from .mission import Mission, build_mission, dumps, load_result
from .thinning import DEFAULT_TOLERANCE_M, thin_path

FORMATS = ("plan", "wpl", "geojson", "csv", "kml", "setpoints")
TIMED = ("plan", "wpl", "setpoints")  # the formats that need the trajectory
ENDED = ("plan", "wpl")  # the formats that carry the mission's end (land, rtl, hover)
#: the file names each format is written under (the command line refuses others), and the
#: BlueSky scenario of a plans file
SUFFIXES = {"plan": (".plan",), "wpl": (".waypoints", ".wpl", ".txt"), "geojson": (".geojson", ".json"),
            "csv": (".csv",), "kml": (".kml",), "setpoints": (".csv", ".setpoints"), "bluesky": (".scn",)}


def render(mission: Mission, fmt: str, trajectory=None, **options) -> str:
    """The text of one export format (``setpoints`` needs the ``trajectory``)."""
    if fmt == "setpoints":
        from .setpoints import to_setpoints

        if trajectory is None:
            raise InputError("setpoints need the trajectory")
        return to_setpoints(trajectory, mission)
    if fmt == "plan":
        from .qgc_plan import to_plan
        from .validate import check_plan

        d = to_plan(mission, **options)
        check_plan(d, "exported plan")  # our own output must pass our own validator
        return dumps(d)
    if fmt == "wpl":
        from .wpl import to_wpl

        return to_wpl(mission, **{k: v for k, v in options.items() if k == "acceptance_m"})
    if fmt == "geojson":
        from .geojson import to_geojson

        return dumps(to_geojson(mission))
    if fmt == "csv":
        from .csv import to_csv

        return to_csv(mission)
    if fmt == "kml":
        from .kml import to_kml

        return to_kml(mission)
    raise InputError(f"unknown export format {fmt!r} (known: {', '.join(FORMATS)})")


def export_result(result, fmt: str, out, world=None, origin=None, tolerance_m: float = DEFAULT_TOLERANCE_M,
                  vehicle=None, end: str = "land", dt: float = 0.1, **options) -> Mission:
    """Export ``result`` (a path to a ``uavplan.result/1`` file, its dict, or a
    :class:`uavplan.PlanResult`) to ``out``; returns the mission written.  ``vehicle`` (a
    vehicle file, built-in name or Vehicle; default the built-in default) flies the path for
    the leg speeds and setpoints; ``end``: land (at the goal), rtl or hover."""
    from ..flight.vehicle import load_vehicle
    from .speeds import check_end

    if fmt not in FORMATS:
        raise InputError(f"unknown export format {fmt!r} (known: {', '.join(FORMATS)})")
    end = check_end(end)
    if end != "land" and fmt not in ENDED:  # it was ignored without a word before
        raise InputError(f"--end {end} applies to the {' and '.join(ENDED)} formats only: {fmt} carries "
                         "the path, not how the mission ends")
    vehicle = load_vehicle(vehicle)
    if hasattr(result, "to_dict") and not isinstance(result, dict):
        d = result.to_dict(world)
        d["_where"] = "result"
        if not d["success"]:
            raise InputError("the result holds no path (planning failed)")
    elif isinstance(result, dict):
        d = dict(result)
    else:
        d = load_result(result)
    mission = build_mission(d, world, origin, tolerance_m)
    mission.end = end
    traj = None
    if fmt in TIMED:
        from ..flight.fly import fly
        from .mission import result_world
        from .speeds import leg_speeds

        w = result_world(d, world)
        if end == "land" and fmt != "setpoints":  # the vertical descent below the goal must be free too
            from ..flight.landing import landing_descent

            ld = landing_descent(w, mission.local[-1])
            if not ld.success:
                raise InputError(f"{d.get('_where', 'result')}: cannot end with a landing: {ld.message}; "
                                 "end with --end hover or rtl, or plan to a goal above open ground")
        f = fly(d, vehicle, dt=dt, world=w)
        if not f.success:
            raise InputError(f"{d.get('_where', 'result')}: cannot be flown: {f.message}")
        traj = f.trajectory
        mission.leg_speeds = leg_speeds(traj, mission.local)
    text = render(mission, fmt, trajectory=traj, **options)
    atomic_write_text(out, text)
    return mission


__all__ = ["export_result", "render", "build_mission", "load_result", "thin_path", "FORMATS", "Mission"]
