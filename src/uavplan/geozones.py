"""UAS geographical zones (EU U-space) from ED-318 or ED-269 JSON, as planning obstacles.

``read_geozones(path) -> list[GeoZone]`` reads either format and checks it (a malformed
file gives one line naming the file and every problem found); ``zone_obstacles(zones,
world, at=..., avoid_conditional=False)`` turns the zones active at ``at`` into prisms
of the world's local frame, with a :class:`ZoneReport` of what was kept and why.

* **ED-318** (EUROCAE, 2023): a GeoJSON FeatureCollection; each Feature's ``geometry`` is
  a Polygon, MultiPolygon, a GeometryCollection of them, or a Point with
  ``extent: {"subType": "Circle", "radius": R}`` (metres); each geometry (or member of the
  collection) carries a ``layer`` ``{lower, lowerReference, upper, upperReference, uom}``;
  ``properties.type`` is the restriction, ``properties.limitedApplicability`` the time
  periods.
* **ED-269** (EUROCAE, 2020): ``features`` whose ``geometry`` is a list of
  ``{lowerLimit, lowerVerticalReference, upperLimit, upperVerticalReference, uomDimensions,
  horizontalProjection}`` (Polygon, or ``{"type": "Circle", "center": [lon, lat],
  "radius": R}``); ``restriction`` is the restriction, ``applicability`` the periods.

Restrictions: ``PROHIBITED`` zones are obstacles; ``REQ_AUTHORIZATION`` (ED-269:
``REQ_AUTHORISATION``) and ``CONDITIONAL`` zones are reported and become obstacles only
with ``avoid_conditional``; ``NO_RESTRICTION`` and ``USPACE`` zones are reported only.

Heights: local z is height above the world's ground (z = 0 at ``origin.alt_m`` above mean
sea level).  AGL limits are taken as local z directly (flat ground, or the DEM's ground
when one is given: then a zone's local z range is the union over its footprint, so it is
never smaller than the real one); AMSL limits as ``AMSL - ground AMSL``.  WGS84
(ellipsoidal) limits are refused: converting them needs a geoid model we do not carry.
Feet are 0.3048 m.

Circles become polygons that contain the circle (vertices on a radius enlarged by
1/cos(pi/64)); zones are clipped to the world's bounds grown by ``pad_m`` (so the
clearance grown around them later is unchanged inside the world).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from datetime import datetime, time, timezone
from pathlib import Path

import numpy as np

from .checks import is_finite_number
from .errors import InputError, file_error

FT = 0.3048
ZONE_TYPES = ("USPACE", "PROHIBITED", "REQ_AUTHORIZATION", "CONDITIONAL", "NO_RESTRICTION")
ED269_TYPES = {"PROHIBITED": "PROHIBITED", "REQ_AUTHORISATION": "REQ_AUTHORIZATION",
               "CONDITIONAL": "CONDITIONAL", "NO_RESTRICTION": "NO_RESTRICTION"}
OBSTACLE_TYPES = ("PROHIBITED",)
CONDITIONAL_TYPES = ("REQ_AUTHORIZATION", "CONDITIONAL")
REFERENCES = ("AGL", "AMSL", "WGS84")
DAYS = ("MON", "TUE", "WED", "THU", "FRI", "SAT", "SUN")
CIRCLE_QUAD_SEGS = 16
_DATETIME = re.compile(r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}(:\d{2}(\.\d+)?)?(Z|[+-]\d{2}:?\d{2})?$")
_TIME = re.compile(r"^\d{2}:\d{2}(:\d{2}(\.\d+)?)?(Z|[+-]\d{2}:?\d{2})?$")


@dataclass
class Period:
    """One applicability period: [start, end] date-times (None: open) and daily windows
    ``(days, start_time, end_time)`` in UTC (times None: the whole day, as for windows given
    by daylight events, which we do not compute: conservative)."""

    start: datetime | None = None
    end: datetime | None = None
    schedule: list = field(default_factory=list)

    def active(self, at: datetime) -> bool:
        if self.start is not None and at < self.start:
            return False
        if self.end is not None and at > self.end:
            return False
        if not self.schedule:
            return True
        day = DAYS[at.weekday()]
        t = at.time()
        for days, t0, t1 in self.schedule:
            if "ANY" not in days and day not in days:
                continue
            if t0 is None or t1 is None:
                return True
            if (t0 <= t <= t1) if t0 <= t1 else (t >= t0 or t <= t1):  # a window may wrap midnight
                return True
        return False


@dataclass
class Volume:
    """One horizontal shape (shapely, lon/lat) with its vertical limits (metres)."""

    shape: object  # shapely Polygon/MultiPolygon in lon/lat, or a Point for a circle
    radius_m: float | None  # circles: the radius; None for polygons
    lower_m: float
    lower_ref: str
    upper_m: float
    upper_ref: str


@dataclass
class GeoZone:
    identifier: str
    name: str
    type: str  # one of ZONE_TYPES
    volumes: list  # of Volume
    periods: list  # of Period; empty: always applicable

    def active(self, at: datetime) -> bool:
        return not self.periods or any(p.active(at) for p in self.periods)

    @property
    def is_obstacle_type(self) -> bool:
        return self.type in OBSTACLE_TYPES


# ---------------------------------------------------------------------------- reading
class _Problems:
    def __init__(self):
        self.items: list[str] = []

    def add(self, where: str, what: str):
        self.items.append(f"{where}: {what}" if where else what)


def parse_datetime(text, what: str = "--at") -> datetime:
    """An ISO 8601 date-time; without a zone it is taken as UTC."""
    if isinstance(text, datetime):
        dt = text
    else:
        if not isinstance(text, str) or not _DATETIME.match(text.strip()):
            raise InputError(f"{what} must be an ISO 8601 date-time like 2025-06-01T12:00:00Z, got {text!r}")
        try:
            dt = datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
        except ValueError:
            raise InputError(f"{what} is not a valid date-time: {text!r}") from None
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=timezone.utc)
    return dt.astimezone(timezone.utc)


def _time(text, where, probs) -> time | None:
    if not isinstance(text, str) or not _TIME.match(text):
        probs.add(where, f"must be a time like 16:00:00Z, got {text!r}")
        return None
    try:
        t = datetime.fromisoformat("2000-01-01T" + text.replace("Z", "+00:00"))
    except ValueError:
        probs.add(where, f"is not a valid time: {text!r}")
        return None
    if t.tzinfo is not None:
        t = t.astimezone(timezone.utc)
    return t.time().replace(tzinfo=None)


def _dt(v, where, probs):
    if v is None:
        return None
    if not isinstance(v, str) or not _DATETIME.match(v):
        probs.add(where, f"must be a date-time string, got {_short(v)}")
        return None
    try:
        return parse_datetime(v, where)
    except InputError:
        probs.add(where, f"is not a valid date-time: {v!r}")
        return None


def _short(v) -> str:
    s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


def parse_periods(items, where: str = "periods") -> list:
    """ED-318 ``limitedApplicability`` (or ED-269 ``applicability``) -> list of :class:`Period`."""
    probs = _Problems()
    out = _periods(items if isinstance(items, list) else [items], where, probs)
    if probs.items:
        raise InputError(f"{where}: " + "; ".join(probs.items[:4]))
    return out


def _periods(items, where, probs) -> list:
    if items is None:
        return []
    if not isinstance(items, list):
        probs.add(where, "must be a list of time periods")
        return []
    out = []
    for i, p in enumerate(items):
        w = f"{where}[{i}]"
        if not isinstance(p, dict):
            probs.add(w, "must be an object")
            continue
        if p.get("permanent") == "YES":  # ED-269: always applicable
            return []
        sched = []
        for j, s in enumerate(p.get("schedule") or []):
            ws = f"{w}.schedule[{j}]"
            if not isinstance(s, dict) or not isinstance(s.get("day"), list) or not s["day"]:
                probs.add(ws, "needs a non-empty 'day' list")
                continue
            days = [str(d).upper() for d in s["day"]]
            bad = [d for d in days if d not in DAYS + ("ANY",)]
            if bad:
                probs.add(ws, f"unknown day(s) {bad} (MON..SUN, ANY)")
            t0 = _time(s["startTime"], ws + ".startTime", probs) if "startTime" in s else None
            t1 = _time(s["endTime"], ws + ".endTime", probs) if "endTime" in s else None
            sched.append((days, t0, t1))
        t_start = _dt(p.get("startDateTime"), w + ".startDateTime", probs)
        t_end = _dt(p.get("endDateTime"), w + ".endDateTime", probs)
        if t_start is not None and t_end is not None and not t_end > t_start:
            # a period that ends before it starts is never active: a typo that would silently
            # switch a prohibited zone off
            probs.add(w, f"endDateTime {t_end.isoformat()} is not after startDateTime {t_start.isoformat()}")
        out.append(Period(t_start, t_end, sched))
    return out


def _layer(layer, where, probs, ed269=False):
    """(lower_m, lower_ref, upper_m, upper_ref) of an ED-318 layer or an ED-269 geometry."""
    if ed269:
        keys = ("lowerLimit", "lowerVerticalReference", "upperLimit", "upperVerticalReference", "uomDimensions")
    else:
        keys = ("lower", "lowerReference", "upper", "upperReference", "uom")
    if not isinstance(layer, dict):
        probs.add(where, "needs a 'layer' with lower/upper limits")
        return None
    uom = str(layer.get(keys[4], "m")).lower()
    if uom not in ("m", "ft"):
        probs.add(where + "." + keys[4], f"must be 'm' or 'ft', got {_short(layer.get(keys[4]))}")
        return None
    scale = FT if uom == "ft" else 1.0
    vals = []
    for k, ref_k in ((keys[0], keys[1]), (keys[2], keys[3])):
        v, ref = layer.get(k), layer.get(ref_k, "AGL")
        if v is None and k == keys[0]:
            v = 0.0  # no lower limit: from the ground
        if not is_finite_number(v):
            probs.add(f"{where}.{k}", f"must be a number, got {_short(v)}")
            return None
        if ref not in REFERENCES:
            probs.add(f"{where}.{ref_k}", f"must be one of {', '.join(REFERENCES)}, got {_short(ref)}")
            return None
        vals += [float(v) * scale, ref]
    return tuple(vals)


def _shape(geom, where, probs):
    from shapely.geometry import shape

    try:
        g = shape(geom)
    except Exception as e:  # shapely raises several types for bad coordinates
        probs.add(where, f"malformed geometry ({e})")
        return None
    if g.is_empty:
        probs.add(where, "empty geometry")
        return None
    if g.geom_type in ("Polygon", "MultiPolygon") and not g.area > 0:
        # repeated or collinear points: a zone that holds nothing (and read as "outside the
        # world" where its points lie inside it)
        from shapely.validation import explain_validity

        why = "" if g.is_valid else f" ({explain_validity(g)})"
        probs.add(where, f"polygon of zero area{why}")
        return None
    b = g.bounds
    if not (-180 <= b[0] <= b[2] <= 180 and -90 <= b[1] <= b[3] <= 90):
        probs.add(where, "coordinates are not longitude/latitude (WGS84 degrees)")
        return None
    return g


def _radius(r, where, probs):
    if not (is_finite_number(r) and 0 < r <= 1e6):
        # 1,000 km: a zone larger than a country is a unit slip (feet, or metres for km)
        probs.add(where, f"circle radius must be a positive number of metres up to 1e6, got {_short(r)}")
        return None
    return float(r)


def _ed318_volumes(geom, where, probs, parent_layer=None) -> list:
    if not isinstance(geom, dict):
        probs.add(where, "geometry must be an object")
        return []
    t = geom.get("type")
    layer = geom.get("layer", parent_layer)
    if t == "GeometryCollection":
        parts = geom.get("geometries")
        if not isinstance(parts, list) or not parts:
            probs.add(where, "a GeometryCollection needs a non-empty 'geometries' list")
            return []
        out = []
        for i, g in enumerate(parts):
            out += _ed318_volumes(g, f"{where}.geometries[{i}]", probs, layer)
        return out
    if t not in ("Polygon", "MultiPolygon", "Point"):
        probs.add(where, f"geometry type {t!r} is not a zone (Polygon, MultiPolygon, circle Point)")
        return []
    lim = _layer(layer, where, probs)
    radius = None
    if t == "Point":
        ext = geom.get("extent")
        if not isinstance(ext, dict) or ext.get("subType") != "Circle":
            probs.add(where, "a Point zone needs extent {'subType': 'Circle', 'radius': R}")
            return []
        radius = _radius(ext.get("radius"), where + ".extent.radius", probs)
    g = _shape({"type": t, "coordinates": geom.get("coordinates")}, where, probs)
    if lim is None or g is None or (t == "Point" and radius is None):
        return []
    return [Volume(g, radius, lim[0], lim[1], lim[2], lim[3])]


def _ed269_volumes(geoms, where, probs) -> list:
    out = []
    for i, g in enumerate(geoms):
        w = f"{where}[{i}]"
        if not isinstance(g, dict):
            probs.add(w, "must be an object")
            continue
        lim = _layer(g, w, probs, ed269=True)
        hp = g.get("horizontalProjection")
        if not isinstance(hp, dict):
            probs.add(w, "needs a 'horizontalProjection'")
            continue
        radius = None
        if hp.get("type") == "Circle":
            radius = _radius(hp.get("radius"), w + ".horizontalProjection.radius", probs)
            shp = _shape({"type": "Point", "coordinates": hp.get("center")}, w + ".horizontalProjection", probs)
        elif hp.get("type") in ("Polygon", "MultiPolygon"):
            shp = _shape(hp, w + ".horizontalProjection", probs)
        else:
            probs.add(w, f"horizontalProjection type {hp.get('type')!r} is not Polygon or Circle")
            continue
        if lim is not None and shp is not None and (hp.get("type") != "Circle" or radius is not None):
            out.append(Volume(shp, radius, lim[0], lim[1], lim[2], lim[3]))
    return out


def _text(v) -> str:
    if isinstance(v, list) and v and isinstance(v[0], dict):
        return str(v[0].get("text", ""))
    return "" if v is None else str(v)


def _check_texts(items, where, probs):
    if items is None:
        return
    if not isinstance(items, list):
        probs.add(where, "must be a list of {text, lang}")
        return
    for j, t in enumerate(items):
        if not isinstance(t, dict) or "lang" not in t:
            probs.add(f"{where}[{j}]", "a text needs 'lang'")


def parse_geozones(d, where: str = "geozones") -> list:
    """Zones of an ED-318 or ED-269 object (see the module docs); InputError lists every problem."""
    from .world.footprints import need_shapely

    need_shapely()
    probs = _Problems()
    if isinstance(d, dict) and d.get("type") == "Feature":
        d = {"type": "FeatureCollection", "features": [d]}
    if not isinstance(d, dict) or not isinstance(d.get("features"), list):
        keys = f" (its keys: {', '.join(sorted(d)[:5])}: an ED-318 fragment?)" if isinstance(d, dict) else ""
        raise file_error(where, f"not an ED-318 / ED-269 zone file: it needs a 'features' list{keys}")
    meta = d.get("metadata")
    if isinstance(meta, dict):
        for k in ("validFrom", "validTo", "issued", "creationDate", "updateDateTime"):
            if k in meta:
                _dt(meta[k], f"metadata.{k}", probs)
    zones, seen = [], {}
    for i, f in enumerate(d["features"]):
        w = f"features[{i}]"
        if not isinstance(f, dict):
            probs.add(w, "must be an object")
            continue
        ed269 = isinstance(f.get("geometry"), list)
        props = f if ed269 else f.get("properties")
        if not isinstance(props, dict):
            probs.add(w, "needs 'properties'")
            continue
        pw = w if ed269 else w + ".properties"
        ident = props.get("identifier")
        if not isinstance(ident, str) or not ident:
            probs.add(pw + ".identifier", "is required (a string)")
        elif ident in seen:  # reports, exports and "inside geozone X" errors name zones by it
            probs.add(pw + ".identifier", f"{_short(ident)} is already the identifier of {seen[ident]}")
        else:
            seen[ident] = w
        if ed269:
            ztype = ED269_TYPES.get(props.get("restriction"))
            if ztype is None:
                probs.add(pw + ".restriction", f"must be one of {', '.join(ED269_TYPES)}, "
                                               f"got {_short(props.get('restriction'))}")
        else:
            ztype = props.get("type")
            if ztype not in ZONE_TYPES:
                probs.add(pw + ".type", f"must be one of {', '.join(ZONE_TYPES)}, got {_short(ztype)}")
                ztype = None
            for k in ("country", "variant", "zoneAuthority"):
                if k not in props:
                    probs.add(f"{pw}.{k}", "is required")
            for k in ("name", "otherReasonInfo", "message"):
                _check_texts(props.get(k), f"{pw}.{k}", probs)
        if ed269:
            geoms = f["geometry"]
            if not geoms:  # a zone with no volume: dropped without a word before
                probs.add(w + ".geometry", "is empty (a zone needs at least one volume)")
            vols = _ed269_volumes(geoms, w + ".geometry", probs)
            periods = _periods(props.get("applicability"), pw + ".applicability", probs)
        else:
            vols = _ed318_volumes(f.get("geometry"), w + ".geometry", probs)
            periods = _periods(props.get("limitedApplicability"), pw + ".limitedApplicability", probs)
        for v in vols:
            if v.lower_ref == v.upper_ref and not v.upper_m > v.lower_m:
                probs.add(w, f"upper limit {v.upper_m:g} m must exceed lower limit {v.lower_m:g} m")
        if ztype is not None and vols:
            zones.append(GeoZone(str(ident), _text(props.get("name")), ztype, vols, periods))
    if probs.items:
        more = f" (and {len(probs.items) - 4} more)" if len(probs.items) > 4 else ""
        raise file_error(where, "invalid geozone file: " + "; ".join(probs.items[:4]) + more)
    if not zones:
        raise file_error(where, "the file holds no zones")
    return zones


def read_geozones(path) -> list:
    from ._io import read_json

    return parse_geozones(read_json(path), str(path))


# ---------------------------------------------------------------------------- to obstacles
@dataclass
class ZoneReport:
    """What ``zone_obstacles`` did with each zone: ``rows`` of (identifier, type, status)."""

    at: str
    rows: list = field(default_factory=list)
    ground_note: str = ""

    def lines(self) -> list[str]:
        out = [f"geozones at {self.at}: {len(self.rows)} zone(s)"]
        out += [f"  {i} ({t}): {s}" for i, t, s in self.rows]
        if self.ground_note:
            out.append(f"  note: {self.ground_note}")
        return out

    def to_dict(self) -> dict:
        return {"at": self.at, "zones": [{"identifier": i, "type": t, "status": s} for i, t, s in self.rows],
                "ground": self.ground_note}


def _local_z(v: float, ref: str, ground_amsl: float, where: str) -> float:
    if ref == "AGL":
        return v
    if ref == "AMSL":
        return v - ground_amsl
    raise InputError(f"{where}: WGS84 (ellipsoidal) heights are not supported; give AGL or AMSL limits")


def volume_local_polygon(vol: Volume, frame):
    """The volume's footprint as a shapely polygon in the local frame (circles: a polygon
    that contains the circle)."""
    import shapely
    from shapely.geometry import Point

    if vol.radius_m is not None:
        x, y = frame.lonlat_to_xy(vol.shape.x, vol.shape.y)
        r = vol.radius_m / math.cos(math.pi / (4 * CIRCLE_QUAD_SEGS))
        return Point(float(x), float(y)).buffer(r, quad_segs=CIRCLE_QUAD_SEGS)

    def to_local(a):
        return np.column_stack(frame.lonlat_to_xy(a[:, 0], a[:, 1]))

    return shapely.make_valid(shapely.transform(vol.shape, to_local))


def _need_origin(world) -> None:
    if world is None or not world.origin:
        raise InputError("geozones (lon/lat) need a geo-referenced world (with 'origin')")


def zone_obstacles(zones, world, at=None, avoid_conditional: bool = False, pad_m: float = 50.0,
                   ground_amsl_m: float | None = None):
    """(prisms, zone records, report): the zones that are obstacles at ``at`` (default now).

    ``zone records`` describe each obstacle zone for exporters (identifier, type, local
    z range, lon/lat polygon or circle)."""
    from shapely.geometry import box

    from .world.frame import LocalFrame
    from .world.footprints import polygonal_parts, prisms_from_polygon

    _need_origin(world)
    at = datetime.now(timezone.utc) if at is None else parse_datetime(at)
    frame = LocalFrame.from_origin(world.origin)
    ground = float(world.origin.get("alt_m", 0.0)) if ground_amsl_m is None else float(ground_amsl_m)
    report = ZoneReport(at.isoformat().replace("+00:00", "Z"))
    clip = box(world.lo[0] - pad_m, world.lo[1] - pad_m, world.hi[0] + pad_m, world.hi[1] + pad_m)
    top = float(world.hi[2])
    prisms, records = [], []
    uses_amsl = False
    terrain = getattr(world, "terrain", None)  # the world on a DEM (uavplan.terrain.terrain_world)
    for z in zones:
        if not z.active(at):
            report.rows.append((z.identifier, z.type, "not active at this time"))
            continue
        avoid = z.type in OBSTACLE_TYPES or (avoid_conditional and z.type in CONDITIONAL_TYPES)
        if not avoid:
            why = ("needs authorisation: reported, not avoided (use --avoid-conditional to avoid it)"
                   if z.type in CONDITIONAL_TYPES else "no restriction for planning")
            report.rows.append((z.identifier, z.type, "active, " + why))
            continue
        made = 0
        for vol in z.volumes:
            z0 = _local_z(vol.lower_m, vol.lower_ref, ground, z.identifier)
            z1 = _local_z(vol.upper_m, vol.upper_ref, ground, z.identifier)
            uses_amsl |= "AMSL" in (vol.lower_ref, vol.upper_ref)
            local = volume_local_polygon(vol, frame).intersection(clip)
            parts = polygonal_parts(local)
            if not parts:
                continue
            if terrain is not None and "AGL" in (vol.lower_ref, vol.upper_ref):
                # AGL over the real ground: the union over the footprint (within the world,
                # where the DEM is read), from its lowest ground to its highest
                g = _ground_range(terrain, local, world)
                if g is not None:
                    z0 += g[0] if vol.lower_ref == "AGL" else 0.0
                    z1 += g[1] if vol.upper_ref == "AGL" else 0.0
            z0 = max(z0, float(world.lo[2]) - pad_m)
            z1 = min(z1, top + pad_m)
            if not z1 > z0:
                continue  # wholly above or below the world
            ps = [pr for part in parts for pr in prisms_from_polygon(part, z0, z1)]
            rec = {"identifier": z.identifier, "type": z.type, "zmin": z0, "zmax": z1,
                   "prisms": [len(prisms), len(prisms) + len(ps)]}
            prisms += ps
            made += len(ps)
            if vol.radius_m is not None:
                rec.update(shape="circle", center=[vol.shape.y, vol.shape.x], radius_m=vol.radius_m)
            else:
                rec.update(shape="polygon", rings=[[[lat, lon] for lon, lat in
                                                    np.asarray(p.exterior.coords)[:-1, :2]]
                                                   for p in polygonal_parts(vol.shape)])
            records.append(rec)
        report.rows.append((z.identifier, z.type, f"active, avoided ({made} prism(s))" if made
                            else "active, outside the world (nothing to avoid)"))
    if terrain is not None:
        report.ground_note = (f"AGL limits above the DEM's ground ({Path(terrain.path).name}; each zone from the "
                              "lowest to the highest ground under it); AMSL limits with local z = AMSL - "
                              f"{float(world.origin.get('alt_m', 0.0)):.2f} m")
    elif uses_amsl:
        report.ground_note = (f"AMSL limits converted with the ground at {ground:.2f} m AMSL "
                              "(flat ground at the world's origin altitude)")
    return prisms, records, report


def _ground_range(terrain, local, world):
    """(lowest, highest) local ground z under the part of the footprint ``local`` inside the
    world's xy bounds, or None when no part is inside."""
    x0, y0, x1, y1 = local.bounds
    x0, y0 = max(x0, float(world.lo[0])), max(y0, float(world.lo[1]))
    x1, y1 = min(x1, float(world.hi[0])), min(y1, float(world.hi[1]))
    if not (x1 >= x0 and y1 >= y0):
        return None
    return terrain.box_range(x0, y0, x1, y1)


def geozones_for_plan(path_or_zones, world, at=None, avoid_conditional=False, pad_m=50.0, start=None, goal=None,
                      stops=()):
    """What ``plan(..., geozones=...)`` uses: (prisms, params record).  A start or goal (or
    any of ``stops``, ``(name, point)`` pairs: a mission's via points) inside an avoided zone
    is an InputError naming the zone."""
    zones = read_geozones(path_or_zones) if not isinstance(path_or_zones, list) else path_or_zones
    _need_origin(world)  # the world's and --at's errors first: they are not the file's
    at = None if at is None else parse_datetime(at)
    try:
        prisms, records, report = zone_obstacles(zones, world, at, avoid_conditional, pad_m)
    except InputError as e:  # a zone the file holds but the world cannot take: name the file too
        if isinstance(path_or_zones, list):
            raise
        raise e.in_file(path_or_zones) from None
    for name, p in (("start", start), ("goal", goal), *stops):
        if p is None:
            continue
        p = np.asarray(p, float)
        for pr, rec in _prism_records(prisms, records):
            if pr.zmin <= p[2] <= pr.zmax and _in_rings(p[:2], pr.rings):
                raise InputError(f"{name} {p.tolist()} is inside geozone {rec['identifier']} ({rec['type']})"
                                 + ("" if isinstance(path_or_zones, list) else f" of {path_or_zones}"))
    info = report.to_dict()
    info["obstacles"] = records
    info["source"] = None if isinstance(path_or_zones, list) else str(path_or_zones)
    info["avoid_conditional"] = bool(avoid_conditional)
    return prisms, info


def _prism_records(prisms, records):
    for rec in records:
        a, b = rec["prisms"]
        for pr in prisms[a:b]:
            yield pr, rec


def _in_rings(xy, rings) -> bool:
    from shapely.geometry import Point, Polygon

    return Polygon(rings[0], list(rings[1:])).covers(Point(float(xy[0]), float(xy[1])))


def report_lines(info: dict) -> list[str]:
    """The lines of a ``params["geozones"]`` record (as ``ZoneReport.lines``)."""
    rep = ZoneReport(info["at"], [(z["identifier"], z["type"], z["status"]) for z in info["zones"]],
                     info.get("ground", ""))
    return rep.lines()


def summary_dict(zones) -> dict:
    """A world-independent, checked summary of zones (``uavplan import geozones`` without --world)."""
    def per(p):
        return {"start": None if p.start is None else p.start.isoformat(),
                "end": None if p.end is None else p.end.isoformat(),
                "schedule": [{"days": d, "start": None if a is None else a.isoformat(),
                              "end": None if b is None else b.isoformat()} for d, a, b in p.schedule]}

    return {"format": "uavplan.geozones/1", "zones": [
        {"identifier": z.identifier, "name": z.name, "type": z.type, "periods": [per(p) for p in z.periods],
         "volumes": [{"shape": "circle" if v.radius_m is not None else "polygon", "radius_m": v.radius_m,
                      "bounds_lonlat": list(v.shape.bounds), "lower_m": v.lower_m, "lower_ref": v.lower_ref,
                      "upper_m": v.upper_m, "upper_ref": v.upper_ref} for v in z.volumes]} for z in zones]}
