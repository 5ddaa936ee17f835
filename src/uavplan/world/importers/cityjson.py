"""CityJSON 1.x / 2.0 buildings -> prisms.

Each ``Building`` / ``BuildingPart`` with geometry becomes one prism per polygon of its
footprint.  The footprint is the 2D union of the projections of *all* surfaces of its
highest-LoD geometry (not only the ground surfaces): a LoD2 roof may overhang the walls,
and the projection of every surface is the smallest vertical prism that still contains
the whole building.  The height range is the min..max z of that geometry's vertices.
Vertices are decoded with the file's ``transform`` (scale, translate) when present.

Coordinates are reprojected from the file's CRS (``metadata.referenceSystem``, or the
``crs`` option when the file names none) to the local frame of
:mod:`uavplan.world.frame`; z becomes height above the lowest building base of the data,
whose height in the file's vertical datum (e.g. NAP, about mean sea level) is the origin's
``alt_m``.  Without any CRS the coordinates are only shifted and the world has no origin.
With ``to_ground=True`` (default) every prism is extended down to z = 0 so that no
planner flies through the centimetre gaps that terrain differences leave under buildings.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from ...errors import file_error
from . import _build as B
from ..._io import read_json

BUILDING_TYPES = ("Building", "BuildingPart")


def _lod_key(g) -> float:
    try:
        return float(g.get("lod", 0))
    except (TypeError, ValueError):
        return 0.0


def _surfaces(g, where: str, what: str):
    """The surfaces (lists of rings of vertex indices) of one geometry."""
    t = g.get("type")
    b = g.get("boundaries")
    if not isinstance(b, list):
        raise file_error(where, f"{what}: geometry has no 'boundaries' list")
    if t in ("MultiSurface", "CompositeSurface"):
        return b
    if t == "Solid":
        return [s for shell in b for s in shell]
    if t in ("MultiSolid", "CompositeSolid"):
        return [s for solid in b for shell in solid for s in shell]
    raise file_error(where, f"{what}: unsupported geometry type {t!r}")


def _crs_of(d, crs_option):
    if crs_option:
        return crs_option
    rs = (d.get("metadata") or {}).get("referenceSystem") if isinstance(d.get("metadata"), dict) else None
    if isinstance(rs, str) and rs:
        # CityJSON 1.1+: an OGC URL ".../def/crs/EPSG/0/7415"; 1.0: "urn:ogc:def:crs:EPSG::7415"
        parts = [p for p in rs.replace("::", ":").replace(":", "/").split("/") if p]
        if "EPSG" in parts and parts[-1].isdigit():
            return f"EPSG:{parts[-1]}"
        return rs
    return None


def _vertices(d, where: str) -> np.ndarray:
    if "vertices" not in d:
        raise file_error(where, "no 'vertices' (a CityJSON file lists every vertex there)")
    try:
        V = np.asarray(d["vertices"], float)
    except (TypeError, ValueError):
        raise file_error(where, "'vertices' must be a list of [x, y, z] numbers") from None
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
        raise file_error(where, "'vertices' must be a non-empty list of [x, y, z]")
    tr = d.get("transform")
    if tr is not None:
        try:
            scale = np.asarray(tr["scale"], float).reshape(3)
            trans = np.asarray(tr["translate"], float).reshape(3)
        except (TypeError, ValueError, KeyError):
            raise file_error(where, "'transform' needs 'scale' and 'translate' (3 numbers each)") from None
        if not (np.all(np.isfinite(scale)) and np.all(scale != 0) and np.all(np.isfinite(trans))
                and np.all(np.abs(trans) <= 1e9)):  # a zero scale made every building flat: "none found"
            raise file_error(where, "'transform' must have finite, non-zero 'scale' and a finite 'translate' "
                             f"(within +-1e9), got scale {scale.tolist()}, translate {trans.tolist()}")
        V = V * scale + trans
    if not np.all(np.isfinite(V)):
        raise file_error(where, "non-finite vertex coordinates")
    return V


def read(path, crs: str | None = None, pad: float = B.DEFAULT_PAD_M, headroom: float = B.DEFAULT_HEADROOM_M,
         to_ground: bool = True, lod: str | None = None):
    shapely = B.need_shapely()
    from shapely.geometry import Polygon

    where = str(path)
    d = read_json(path)
    if not isinstance(d, dict) or d.get("type") != "CityJSON":
        raise file_error(where, "not a CityJSON file ('type' must be 'CityJSON')")
    ver = str(d.get("version", ""))
    if not ver[:1] in ("1", "2"):
        raise file_error(where, f"unsupported CityJSON version {ver!r} (1.x and 2.0 are read)")
    objs = d.get("CityObjects")
    if not isinstance(objs, dict):
        raise file_error(where, "'CityObjects' must be an object")
    V = _vertices(d, where)
    report = B.ImportReport("cityjson", where)

    found = []  # (id, footprint geometry in source CRS, zmin, zmax)
    for oid, o in objs.items():
        if not isinstance(o, dict) or o.get("type") not in BUILDING_TYPES:
            continue
        ow = f"city object {oid!r}"
        geoms = o.get("geometry") or []
        if not isinstance(geoms, list):
            raise file_error(where, f"{ow}: 'geometry' must be a list")
        if o.get("type") == "Building":
            report.read += 1
        geoms = [g for g in geoms if isinstance(g, dict) and g.get("type") != "GeometryInstance"
                 and (lod is None or str(g.get("lod")) == str(lod))]
        if not geoms:
            if o.get("type") == "Building" and not o.get("children"):
                report.skipped["no usable geometry"] += 1
            continue
        g = max(geoms, key=_lod_key)
        polys, idx = [], []
        for s in _surfaces(g, where, ow):
            if not isinstance(s, list) or not s:
                raise file_error(where, f"{ow}: a surface must be a list of rings")
            try:  # integers only: int64 would cut 1.5 to vertex 1
                if any(isinstance(v, bool) or not isinstance(v, (int, np.integer))
                       for r in s for v in (r if isinstance(r, list) else [r])):
                    raise TypeError
                rings = [np.asarray(r, dtype=np.int64).reshape(-1) for r in s]
            except (TypeError, ValueError, OverflowError):
                raise file_error(where, f"{ow}: rings must be lists of vertex indices (integers)") from None
            for r in rings:
                bad = r[(r < 0) | (r >= len(V))]
                if bad.size:
                    raise file_error(where, f"{ow}: vertex index {int(bad[0])} out of range (file has {len(V)})")
                idx.append(r)
            if len(rings[0]) < 3:
                continue
            x, y = V[rings[0], 0], V[rings[0], 1]
            if abs(x[:-1] @ y[1:] - x[1:] @ y[:-1] + x[-1] * y[0] - x[0] * y[-1]) <= 2e-9:
                continue  # a vertical wall projects to nothing (and would need make_valid)
            p = Polygon(V[rings[0], :2], [V[h, :2] for h in rings[1:] if len(h) >= 3])
            if not p.is_valid:
                p = shapely.make_valid(p)
            if p.area > 1e-9:  # vertical walls project to nothing
                polys.append(p)
        if not polys or not idx:
            report.skipped["no footprint (zero area)"] += 1
            continue
        allidx = np.concatenate(idx)
        z = V[allidx, 2]
        # a BuildingPart counts for its parent building in the report
        owner = oid if o.get("type") == "Building" else ((o.get("parents") or [oid])[0])
        found.append((owner, shapely.union_all(polys), float(z.min()), float(z.max()), o.get("type")))
    if not found:
        raise file_error(where, "no Building or BuildingPart with geometry found")

    src_crs = _crs_of(d, crs)
    hcrs = B.horizontal_crs(src_crs, where) if src_crs else None
    if hcrs is not None and hcrs.is_geographic:
        raise file_error(where, f"CRS {src_crs} is geographic; CityJSON buildings need a projected CRS")
    report.crs = src_crs
    bmin = np.min([f[1].bounds[:2] for f in found], axis=0)
    bmax = np.max([f[1].bounds[2:] for f in found], axis=0)
    mapper = B.FrameMapper(hcrs, bmin, bmax, pad, where)
    ground = min(f[2] for f in found)
    prisms = []
    kept = set()
    for owner, fp, zmin, zmax, typ in found:
        fp_local = B.map_geometry(fp, mapper)
        fp_local, fixed = B.repair(fp_local)
        report.repaired += int(fixed)
        parts = B.polygonal_parts(fp_local)
        z0 = 0.0 if to_ground else zmin - ground
        z1 = zmax - ground
        if z1 <= z0 or not parts:
            report.skipped["flat (zmin == zmax)" if z1 <= z0 else "no footprint (zero area)"] += 1
            continue
        made = [pr for part in parts for pr in B.prisms_from_polygon(part, z0, z1)]
        if not made:
            report.skipped["no footprint (zero area)"] += 1
            continue
        prisms.extend(made)
        kept.add(owner)
    report.kept = len(kept)
    report.heights = Counter({"vertices": report.kept})
    if hcrs is None:
        report.notes.append("the file names no CRS (pass crs=/--crs EPSG:NNNN to geo-reference it)")
    if to_ground:
        report.notes.append("prisms extended down to the ground (z = 0)")
    origin = mapper.origin(ground)
    meta = {"source": Path(where).name, "importer": "cityjson", "cityjson_version": ver,
            "ground_height_in_source_m": ground, "source_crs": src_crs}
    return B.assemble_world(prisms, report, origin, meta, pad, headroom), report
