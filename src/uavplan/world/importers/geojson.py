"""GeoJSON building footprints -> prisms.

Heights, per feature, first that applies (counted in the report):

1. ``height`` (or ``building:height``): metres; "12.5", "12.5 m", "40 ft" and "12,5" are read;
2. ``building:levels`` x ``storey_m`` (default 3.0 m per storey, a common residential figure);
3. ``default_height_m`` (default 10 m).

The base is ``min_height``, else ``building:min_level`` x ``storey_m``, else the ground.
Coordinates are WGS84 lon/lat (RFC 7946) unless the file's legacy ``crs`` member, or the
``crs`` option, names a projected CRS; they are reprojected with pyproj to the local frame
of :mod:`uavplan.world.frame` (azimuthal equidistant, centred on the world's origin,
20 m south-west of the data).  Invalid polygons are repaired with shapely's
``make_valid`` (counted); features with no polygonal geometry are skipped (counted).
A MultiPolygon gives one prism per polygon.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from ...errors import InputError, file_error
from . import _build as B
from ..._io import read_json

STOREY_M = 3.0
DEFAULT_HEIGHT_M = 10.0
_NUM = re.compile(r"^\s*([-+]?\d+(?:[.,]\d+)?)\s*(m|meters?|metres?|ft|feet|')?\s*$", re.I)


def parse_length(v) -> float | None:
    """Metres from an OSM-style length tag; None when absent or unreadable."""
    if v is None or isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        x = float(v)
    else:
        m = _NUM.match(str(v))
        if not m:
            return None
        x = float(m.group(1).replace(",", "."))
        if m.group(2) and m.group(2).lower() in ("ft", "feet", "'"):
            x *= 0.3048
    return x if math.isfinite(x) else None


#: the tallest top a height tag may give (the tallest building is 828 m): above it the tag is
#: a slip (1e308, a levels count in millimetres) and is not used
MAX_BUILDING_M = 10_000.0
#: the tags a building's top is read from, in order
HEIGHT_TAGS = ("height", "building:height", "building:levels")


def height_of(props: dict, storey_m: float, default_m: float) -> tuple[float, float, str]:
    """(zmin, zmax, source) of one feature, following the documented order.  Source
    "unusable": a height tag is there but says no usable height (unreadable, not positive,
    or above ``MAX_BUILDING_M``); the default is given, as for "default" (no tag)."""
    h = parse_length(props.get("height"))
    if h is None:
        h = parse_length(props.get("building:height"))
    lv = parse_length(props.get("building:levels"))
    if h is not None and 0 < h <= MAX_BUILDING_M:
        top, src = h, "height"
    elif lv is not None and 0 < lv * storey_m <= MAX_BUILDING_M:
        top, src = lv * storey_m, "building:levels"
    else:
        tagged = any(props.get(k) is not None for k in HEIGHT_TAGS)
        top, src = default_m, "unusable" if tagged else "default"
    base = parse_length(props.get("min_height"))
    if base is None:
        ml = parse_length(props.get("building:min_level"))
        base = ml * storey_m if ml is not None else 0.0
    return max(base, 0.0), top, src


def _legacy_crs(d) -> str | None:
    c = d.get("crs")
    if isinstance(c, dict) and isinstance(c.get("properties"), dict):
        name = c["properties"].get("name")
        if isinstance(name, str) and name:
            if name.upper().endswith("CRS84"):
                return "OGC:CRS84"
            return name
    return None


def geojson_features(d, where: str) -> list:
    """The features of a GeoJSON object (a FeatureCollection, a Feature or a bare polygon)."""
    if not isinstance(d, dict) or "type" not in d:
        raise file_error(where, "not a GeoJSON object (no 'type')")
    t = d["type"]
    if t == "FeatureCollection":
        feats = d.get("features")
        if not isinstance(feats, list):
            raise file_error(where, "'features' must be a list")
        return feats
    if t == "Feature":
        return [d]
    if t in ("Polygon", "MultiPolygon", "GeometryCollection"):
        return [{"type": "Feature", "properties": {}, "geometry": d}]
    raise file_error(where, f"GeoJSON type {t!r} holds no building footprints")


HEIGHT_POLICIES = ("default", "conservative")
NEARBY_M = 100.0  # conservative policy: "nearby" = footprint centroids within this distance


def conservative_heights(centres: np.ndarray, tops: np.ndarray, measured: np.ndarray, fallback: float):
    """Heights for the unmeasured buildings: the tallest measured building whose centroid
    lies within NEARBY_M, else ``fallback``; returns (tops, sources)."""
    from scipy.spatial import cKDTree

    tops = tops.copy()
    src = np.array(["measured"] * len(tops), dtype=object)
    idx = np.flatnonzero(measured)
    tree = cKDTree(centres[idx]) if len(idx) else None
    for k in np.flatnonzero(~measured):
        near = tree.query_ball_point(centres[k], NEARBY_M) if tree is not None else []
        if near:
            tops[k], src[k] = float(np.max(tops[idx[near]])), "conservative: tallest nearby"
        else:
            tops[k], src[k] = fallback, "conservative: stated maximum"
    return tops, src


def build_from_features(feats, where: str, fmt: str, crs: str, storey_m: float, default_height_m: float,
                        pad: float, headroom: float, meta: dict, building_only: bool = False,
                        height_policy: str = "default", max_height_m: float | None = None):
    """Shared by the GeoJSON and OSM importers: features (GeoJSON dicts or (props, shapely
    geometry) pairs) in ``crs`` -> (World, report)."""
    B.need_shapely()
    import shapely
    from shapely.geometry import shape

    if not (storey_m > 0 and default_height_m > 0):
        raise InputError("storey height and default height must be positive")
    report = B.ImportReport(fmt, where)
    found, unusable = [], []  # unusable: (feature index, its height tag) given the default
    for i, f in enumerate(feats):
        if isinstance(f, tuple):
            props, geom = f
        else:
            if not isinstance(f, dict) or f.get("type") != "Feature":
                raise file_error(where, f"feature {i} is not a GeoJSON Feature")
            props = f.get("properties") or {}
            if not isinstance(props, dict):
                raise file_error(where, f"feature {i}: 'properties' must be an object")
            g = f.get("geometry")
            if g is None:
                report.read += 1
                report.skipped["no geometry"] += 1
                continue
            try:
                with warnings.catch_warnings():  # NaN coordinates: reported below, in one line
                    warnings.simplefilter("ignore", RuntimeWarning)
                    geom = shape(g)
            except Exception as e:  # shapely raises several types for bad coordinates
                raise file_error(where, f"feature {i}: malformed geometry ({e})") from None
        if geom is not None and not np.all(np.isfinite(shapely.get_coordinates(geom))):
            raise file_error(where, f"feature {i}: a coordinate is not a finite number (NaN or infinity)")
        if building_only and props.get("building") in (None, "no"):
            continue
        report.read += 1
        if geom is None or geom.is_empty or geom.geom_type not in ("Polygon", "MultiPolygon", "GeometryCollection"):
            report.skipped["not a polygon"] += 1
            continue
        geom, fixed = B.repair(geom)
        if not B.polygonal_parts(geom):
            report.skipped["zero-area polygon"] += 1
            continue
        zmin, zmax, src = height_of(props, storey_m, default_height_m)
        if zmax <= zmin:
            report.skipped["base at or above top"] += 1
            continue
        if src == "unusable":
            unusable.append((i, next(f"{k} {props[k]!r:.20}" for k in HEIGHT_TAGS if props.get(k) is not None)))
        found.append((geom, zmin, zmax, src, fixed))
    if not found:
        raise file_error(where, f"no building footprints found (read {report.read}, "
                         f"skipped {dict(report.skipped)})")
    hcrs = B.horizontal_crs(crs, where)
    report.crs = crs
    bmin = np.min([f[0].bounds[:2] for f in found], axis=0)
    bmax = np.max([f[0].bounds[2:] for f in found], axis=0)
    if hcrs.is_geographic and (np.any(np.abs(bmin) > [180, 90]) or np.any(np.abs(bmax) > [180, 90])):
        raise file_error(where, f"coordinates are not longitude/latitude (CRS {crs}); "
                         f"name the projected CRS with --crs EPSG:NNNN")
    mapper = B.FrameMapper(hcrs, bmin, bmax, pad, where)
    if height_policy not in HEIGHT_POLICIES:
        raise InputError(f"height policy must be one of {', '.join(HEIGHT_POLICIES)}, got {height_policy!r}")
    if height_policy == "conservative":
        # an unmapped building may be a tower: give it the tallest measured height nearby
        measured = np.array([f[3] not in ("default", "unusable") for f in found])
        tops = np.array([f[2] for f in found], float)
        centres = mapper(np.array([f[0].representative_point().coords[0][:2] for f in found]))
        fallback = max_height_m if max_height_m is not None else max(
            [default_height_m] + tops[measured].tolist())
        tops, srcs = conservative_heights(centres, tops, measured, float(fallback))
        found = [(g, zmin, max(float(t), zmin + 0.1) if s != "measured" else zmax,
                  src if s == "measured" else s, fx)
                 for (g, zmin, zmax, src, fx), t, s in zip(found, tops, srcs)]
    prisms = []
    for geom, zmin, zmax, src, fixed in found:
        local, fixed2 = B.repair(B.map_geometry(geom, mapper))
        made = [pr for part in B.polygonal_parts(local) for pr in B.prisms_from_polygon(part, zmin, zmax)]
        if not made:
            report.skipped["empty after repair"] += 1
            continue
        report.kept += 1
        report.repaired += int(fixed or fixed2)
        report.heights[src] += 1
        prisms.extend(made)
    n_guess = sum(v for k, v in report.heights.items() if k in ("default", "unusable") or k.startswith("conservative"))
    if n_guess:
        what = ("given the default height" if height_policy == "default"
                else "given a conservative height (tallest measured nearby, or the stated maximum)")
        what += f" of {default_height_m:g} m" if height_policy == "default" else ""
        n_none = max(0, n_guess - len(unusable))
        if n_none:
            report.notes.append(f"{n_none} of {report.kept} buildings had no height or levels and were {what}")
        if unusable:  # a tag that is there but unusable is not "no height" (-10, "tall", 0, 1e308)
            shown = "; ".join(f"feature {i}: {t}" for i, t in unusable[:3]) + ("; ..." if len(unusable) > 3 else "")
            report.notes.append(f"{len(unusable)} of {report.kept} buildings had a height or levels that cannot be "
                                f"used ({shown}: not a positive number of metres up to {MAX_BUILDING_M:,.0f}) "
                                f"and were {what}")
        if n_guess > 0.5 * report.kept:
            report.notes.append(f"WARNING: most heights ({100 * n_guess / report.kept:.0f} %) are guesses"
                                + ("; an unmapped tower would be flown into: consider --height-policy conservative"
                                   if height_policy == "default" else ""))
    meta = dict(meta, storey_m=storey_m, default_height_m=default_height_m, source_crs=crs,
                height_policy=height_policy)
    return B.assemble_world(prisms, report, mapper.origin(0.0), meta, pad, headroom), report


def read(path, crs: str | None = None, storey_m: float = STOREY_M, default_height_m: float = DEFAULT_HEIGHT_M,
         pad: float = B.DEFAULT_PAD_M, headroom: float = B.DEFAULT_HEADROOM_M, height_policy: str = "default",
         max_height_m: float | None = None):
    where = str(path)
    d = read_json(path)
    feats = geojson_features(d, where)
    crs = crs or _legacy_crs(d) or "OGC:CRS84"
    meta = {"source": Path(where).name, "importer": "geojson"}
    return build_from_features(feats, where, "geojson", crs, storey_m, default_height_m, pad, headroom, meta,
                               height_policy=height_policy, max_height_m=max_height_m)
