"""Airspace limits, for every planner: a ceiling, a clearance from obstacles, no-fly zones.

``plan(..., ceiling_m=120, clearance_m=5, no_fly="zones.json")`` (CLI ``--ceiling``,
``--clearance``, ``--no-fly``) plans in a derived world:

* ``ceiling_m``: the top of the bounds is lowered to this height (local z, metres above
  the ground z = 0);
* ``no_fly``: extra obstacles (boxes or prisms, the ``uavplan.world/1`` obstacle format)
  from a file (a JSON list of obstacles, or an object with ``"zones"`` or ``"obstacles"``,
  e.g. a world file; or GeoJSON polygons in lon/lat for a geo-referenced world, see
  :func:`geojson_zones`), a list of obstacle dicts, or :class:`Box` / :class:`Prism` objects;
* ``clearance_m``: the world keeps that distance from every obstacle (no-fly zones
  included), through the world layer's one clearance mechanism,
  :meth:`uavplan.world.World.with_clearance`: every question the world answers, the
  collision kernels the sampling planners use as well as the occupancy grids of the grid
  planners, treats each obstacle as grown by the clearance (a box by a cube, a prism's
  footprint by a disc and its z range both ways, a voxel by a cube; the grids by whole
  cells), so a path that is free in the derived world keeps at least ``clearance_m`` from
  every obstacle, and the post-processor keeps (and checks) the same clearance.  It is
  conservative by at most a factor sqrt(3) at box and voxel corners (square, not rounded)
  and exact around prisms.  The bounds (and the ground) are not obstacles and get no
  clearance.

The result records ``ceiling_m``, ``clearance_m`` and the no-fly zones themselves (as
obstacle dicts), so an exporter can rebuild the same world.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError, PointError
from .params import Param
from .world.model import Box, Prism, obstacle_from_dict, obstacles_from_list

AIRSPACE_PARAMS = [
    Param("ceiling_m", None, float, 0.0, None, low_open=True,
          doc="highest allowed altitude, metres above the ground (z); default: the world's top"),
    Param("clearance_m", 0.0, float, 0.0, 1000.0,
          doc="keep at least this distance from every obstacle (conservative, see airspace docs)"),
]


GEOJSON_TYPES = ("FeatureCollection", "Feature", "Polygon", "MultiPolygon")


def load_no_fly(path, world=None) -> list:
    """Obstacles of a no-fly zone file, with one-line errors naming the file."""
    from ._io import read_json

    where = str(path)
    d = read_json(path)
    if isinstance(d, dict) and d.get("type") in GEOJSON_TYPES:
        return geojson_zones(d, world, where)
    if isinstance(d, dict):
        zones = d.get("zones", d.get("obstacles"))
        if zones is None:
            raise InputError(f"{where}: a no-fly file needs a 'zones' (or 'obstacles') list")
    else:
        zones = d
    return obstacles_from_list(zones, where, "the no-fly zones", "zone")


def geojson_zones(d: dict, world, where: str) -> list:
    """No-fly zones as GeoJSON polygons in WGS84 lon/lat (as aviation authorities publish
    them), mapped into the world's local frame with its ``origin``.  A feature's
    ``lower_m`` / ``upper_m`` properties (metres above the ground) bound the zone; without
    them it reaches from the ground to above the world's top."""
    try:
        from shapely.geometry import shape
    except ImportError:  # pragma: no cover - depends on the installation
        raise InputError(f"{where}: GeoJSON no-fly zones need shapely and pyproj: pip install 'uavplan[geo]'") from None
    import shapely

    from .world.frame import LocalFrame
    from .world.footprints import polygonal_parts, prisms_from_polygon
    from .world.importers.geojson import geojson_features, parse_length

    if world is None or not world.origin:
        raise InputError(f"{where}: GeoJSON (lon/lat) no-fly zones need a geo-referenced world (with 'origin')")
    frame = LocalFrame.from_origin(world.origin)
    out = []
    for i, f in enumerate(geojson_features(d, where)):
        if not isinstance(f, dict) or not isinstance(f.get("geometry"), dict):
            raise InputError(f"{where}: zone {i} is not a Feature with a geometry")
        props = f.get("properties") or {}
        try:
            geom = shape(f["geometry"])
        except Exception as e:  # shapely raises several types for bad coordinates
            raise InputError(f"{where}: zone {i}: malformed geometry ({e})") from None
        if geom.geom_type not in ("Polygon", "MultiPolygon"):
            raise InputError(f"{where}: zone {i}: a no-fly zone must be a Polygon or MultiPolygon")
        lo = parse_length(props.get("lower_m"))
        hi = parse_length(props.get("upper_m"))
        z0 = 0.0 if lo is None else lo
        z1 = float(world.hi[2]) + 1.0 if hi is None else hi
        if not z1 > z0:
            raise InputError(f"{where}: zone {i}: upper_m must exceed lower_m")
        to_local = lambda a: np.column_stack(frame.lonlat_to_xy(a[:, 0], a[:, 1]))  # noqa: E731
        local = shapely.make_valid(shapely.transform(geom, to_local))
        made = [pr for part in polygonal_parts(local) for pr in prisms_from_polygon(part, z0, z1)]
        if not made:
            raise InputError(f"{where}: zone {i}: the polygon has no area")
        out.extend(made)
    return out


def no_fly_obstacles(no_fly, world=None) -> list:
    """``no_fly`` as a file path, a list of obstacle dicts or of Box/Prism objects."""
    if no_fly is None:
        return []
    if isinstance(no_fly, (str, Path)):
        return load_no_fly(no_fly, world)
    if isinstance(no_fly, (Box, Prism)) or isinstance(no_fly, dict):
        no_fly = [no_fly]
    if not isinstance(no_fly, (list, tuple)):
        raise InputError(f"no_fly must be a file path or a list of zones, got {type(no_fly).__name__}")
    out = []
    for i, z in enumerate(no_fly):
        if isinstance(z, (Box, Prism)):
            out.append(z)
            continue
        try:
            out.append(obstacle_from_dict(z))
        except InputError as e:
            raise InputError(f"no_fly zone {i}: {e}") from None
    return out


def binding_top(world, ceiling) -> str:
    """Which limit caps the altitude: ``--ceiling``, or the top of the world's bounds (for
    an imported city: its tallest building + ``import --headroom``), with both figures."""
    top = float(world.hi[2])
    if ceiling is not None and float(ceiling) <= top:
        return f"the ceiling ({float(ceiling):g} m; the world's top is {top:g} m)"
    extra = f", below the ceiling {float(ceiling):g} m" if ceiling is not None else ""
    return (f"the world's top (z = {top:g} m{extra}; for an imported city that is the tallest building "
            "+ import --headroom: re-import with a larger --headroom to fly higher)")


def apply_airspace(world, params: dict, no_fly=None, start=None, goal=None):
    """The world to plan in, and the zones as obstacle dicts (for the result's params).

    ``params`` holds ``ceiling_m`` (None: no ceiling) and ``clearance_m``.  ``start`` and
    ``goal``, when given, are checked against each limit so that the error says which one
    they break."""
    ceiling = params.get("ceiling_m")
    clearance = max(float(params.get("clearance_m") or 0.0), world.clearance)
    zones = no_fly_obstacles(no_fly, world)
    if ceiling is None and clearance <= world.clearance and not zones:
        return world, None
    hi = world.hi.copy()
    if ceiling is not None:
        if ceiling <= world.lo[2]:
            raise InputError(f"ceiling_m {ceiling} is at or below the bottom of the world ({world.lo[2]})")
        hi[2] = min(hi[2], float(ceiling))
    for name, p in (("start", start), ("goal", goal)):
        if p is None:
            continue
        p = np.asarray(p, float)
        if p[2] > hi[2]:  # name the limit that binds: the ceiling, or the world's own top
            raise InputError(f"{name} {p.tolist()} is above {binding_top(world, ceiling)}")
        for i, z in enumerate(zones):
            lo_, hi_ = z.bbox
            probe = world.__class__(np.minimum(lo_, p) - 1, np.maximum(hi_, p) + 1, [z], margin=world.margin)
            if not probe.point_free(p):
                raise PointError(f"{name} {p.tolist()} is inside no-fly zone {i}", name=name, reason="no-fly")
    derived = world.replace(bounds_max=hi, obstacles=list(world.obstacles) + zones).with_clearance(clearance)
    if clearance > 0:
        for name, p in (("start", start), ("goal", goal)):
            if p is not None and derived.in_bounds(p) and not derived.point_free(p):
                raise PointError(f"{name} {np.asarray(p, float).tolist()} is within the clearance "
                                 f"({clearance} m) of an obstacle", name=name, reason="clearance")
    return derived, ([z.to_dict() for z in zones] if zones else None)
