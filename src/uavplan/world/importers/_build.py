"""What every footprint importer shares: polygons in a source CRS -> prisms in the local
frame (see :mod:`uavplan.world.frame`), the world's bounds and default task, the report."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError, file_error
from ..footprints import need_shapely, polygonal_parts, prisms_from_polygon  # noqa: F401 - B.<name> in the importers
from ..model import World

DEFAULT_PAD_M = 20.0  # free border around the data, horizontally
DEFAULT_HEADROOM_M = 30.0  # free sky above the tallest building
DEFAULT_TASK_Z_M = 10.0  # height of the default start and goal


@dataclass
class ImportReport:
    """What an import did; ``lines()`` is what the command prints."""

    fmt: str
    source: str
    read: int = 0  # buildings (features, city objects) read
    kept: int = 0  # buildings that became obstacles
    repaired: int = 0  # invalid footprints repaired with make_valid
    skipped: Counter = field(default_factory=Counter)  # reason -> count
    heights: Counter = field(default_factory=Counter)  # height source -> count
    obstacles: int = 0  # prisms or boxes written (a multipolygon gives several)
    extent: tuple | None = None  # (lo, hi) of the world bounds
    crs: str | None = None
    origin: dict | None = None
    notes: list = field(default_factory=list)

    def lines(self) -> list[str]:
        out = [f"{self.fmt}: {self.source}",
               f"  read {self.read}, kept {self.kept}, repaired {self.repaired}, "
               f"skipped {sum(self.skipped.values())}"
               + (f" ({', '.join(f'{k}: {v}' for k, v in sorted(self.skipped.items()))})" if self.skipped else "")
               + f"; {self.obstacles} obstacles"]
        if self.heights:
            out.append("  heights: " + ", ".join(f"{k} {v}" for k, v in sorted(self.heights.items())))
        if self.extent is not None:
            lo, hi = self.extent
            out.append(f"  extent {hi[0] - lo[0]:.1f} x {hi[1] - lo[1]:.1f} x {hi[2] - lo[2]:.1f} m, "
                       f"bounds {np.round(lo, 3).tolist()}..{np.round(hi, 3).tolist()}")
        if self.crs:
            out.append(f"  source CRS {self.crs}")
        out.append("  origin " + (f"lat {self.origin['lat']:.7f}, lon {self.origin['lon']:.7f}, "
                                  f"alt {self.origin['alt_m']:.2f} m" if self.origin
                                  else "not set (no CRS): exports need --origin"))
        out.extend(f"  note: {n}" for n in self.notes)
        return out

    def to_dict(self) -> dict:
        return {"format": self.fmt, "source": self.source, "read": self.read, "kept": self.kept,
                "repaired": self.repaired, "skipped": dict(self.skipped), "heights": dict(self.heights),
                "obstacles": self.obstacles, "crs": self.crs}


def horizontal_crs(crs_text: str, where: str):
    """A pyproj CRS for ``crs_text``; the horizontal part of a compound CRS (e.g. EPSG:7415)."""
    import pyproj

    try:
        crs = pyproj.CRS.from_user_input(crs_text)
    except pyproj.exceptions.CRSError:
        raise file_error(where, f"unknown coordinate reference system {crs_text!r}") from None
    if crs.is_compound:
        crs = crs.sub_crs_list[0]
    if not (crs.is_geographic or crs.is_projected):
        raise file_error(where, f"CRS {crs_text!r} is neither geographic nor projected")
    return crs


#: a city world wider than this (degrees of latitude, ~110 km) is taken for a CRS mix-up
MAX_SPAN_DEG = 1.0
#: lon/lat degrees read as metres make a world this small (metres) at most
DEGREES_AS_METRES_SPAN_M = 10.0


def _looks_like_degrees(xy_min, xy_max) -> bool:
    return bool(np.all(np.abs(xy_min) <= [180, 90]) and np.all(np.abs(xy_max) <= [180, 90]))


def check_plausible(crs, to_lonlat, xy_min, xy_max, where: str) -> None:
    """InputError when the data cannot be in ``crs``: lon/lat degrees read as metres of a
    projected CRS (a world of a few metres near the CRS's false origin, often outside its
    area of use), or metres read as lon/lat (a world hundreds of km wide)."""
    name = crs.to_string()
    span = xy_max - xy_min
    if crs.is_geographic:
        if np.any(span > MAX_SPAN_DEG):
            km = span * [111.32 * np.cos(np.radians(np.clip(0.5 * (xy_min[1] + xy_max[1]), -89, 89))), 110.57]
            raise file_error(where, f"with CRS {name} (longitude/latitude) the data would be "
                             f"{km[0]:.0f} x {km[1]:.0f} km wide; the coordinates look like metres of a "
                             f"projected CRS: name it with --crs EPSG:NNNN (crs= from Python)")
        return
    degrees = _looks_like_degrees(xy_min, xy_max)
    if degrees and float(np.max(span)) <= DEGREES_AS_METRES_SPAN_M:
        raise file_error(where, f"with the projected CRS {name} the data would be "
                         f"{span[0]:.3g} x {span[1]:.3g} m wide; the coordinates look like "
                         f"longitude/latitude degrees: leave out --crs (GeoJSON is lon/lat by default) "
                         f"or pass --crs EPSG:4326")
    area = crs.area_of_use
    if area is None:
        return
    corners = np.array([[xy_min[0], xy_min[1]], [xy_min[0], xy_max[1]], [xy_max[0], xy_min[1]],
                        [xy_max[0], xy_max[1]]])
    lon, lat = to_lonlat.transform(corners[:, 0], corners[:, 1])
    w, s_, e, n = area.bounds
    slack = 2.0  # degrees: a CRS is still usable a little outside its official area
    inside = (np.isfinite(lon) & np.isfinite(lat) & (lat >= s_ - slack) & (lat <= n + slack)
              & (((lon >= w - slack) & (lon <= e + slack)) if w <= e else ((lon >= w - slack) | (lon <= e + slack))))
    if not np.all(inside):
        hint = ("the coordinates look like longitude/latitude degrees: leave out --crs or pass --crs EPSG:4326"
                if degrees else "name the CRS the file's coordinates are in with --crs EPSG:NNNN")
        where_ll = (f"lon {np.nanmean(lon):.4f}, lat {np.nanmean(lat):.4f}" if np.any(np.isfinite(lon))
                    else "no valid position")
        raise file_error(where, f"the data fall outside the area of use of CRS {name} ({area.name}): "
                         f"{where_ll}; {hint}")


class FrameMapper:
    """Maps source-CRS x, y to the local frame whose (0, 0) lies ``pad`` metres south-west
    of the data.  ``crs=None`` means the data are already metric with no geo-reference:
    coordinates are only shifted and no origin is known."""

    def __init__(self, crs, xy_min, xy_max, pad: float, where: str = "input"):
        from ..frame import LocalFrame
        import pyproj

        self.crs = crs
        xy_min = np.asarray(xy_min, float)
        xy_max = np.asarray(xy_max, float)
        if crs is None:
            self.shift = xy_min - pad
            self.frame = None
            return
        self._to_ll = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
        check_plausible(crs, self._to_ll, xy_min, xy_max, where)
        c = 0.5 * (xy_min + xy_max)
        lon_c, lat_c = self._to_ll.transform(c[0], c[1])
        centre = LocalFrame(lat_c, lon_c)
        # the south-west corner (pad metres out) in a frame centred on the data, then the
        # final frame centred on that corner: its (0, 0) is the world's origin
        corners = np.array([[xy_min[0], xy_min[1]], [xy_min[0], xy_max[1]],
                            [xy_max[0], xy_min[1]], [xy_max[0], xy_max[1]]])
        lon, lat = self._to_ll.transform(corners[:, 0], corners[:, 1])
        cx, cy = centre.lonlat_to_xy(lon, lat)
        lon0, lat0 = centre.xy_to_lonlat(np.min(cx) - pad, np.min(cy) - pad)
        self.frame = LocalFrame(float(lat0), float(lon0))

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, float).reshape(-1, 2)
        if self.frame is None:
            return xy - self.shift
        lon, lat = self._to_ll.transform(xy[:, 0], xy[:, 1])
        x, y = self.frame.lonlat_to_xy(lon, lat)
        return np.column_stack([x, y])

    def origin(self, alt_m: float):
        if self.frame is None:
            return None
        return {"lat": self.frame.lat, "lon": self.frame.lon, "alt_m": float(alt_m)}


def map_geometry(geom, mapper: FrameMapper):
    """A shapely geometry with every coordinate mapped by ``mapper``."""
    shapely = need_shapely()
    return shapely.transform(geom, lambda a: mapper(a))


def repair(geom):
    """(valid geometry, was_repaired).  Invalid footprints go through make_valid."""
    shapely = need_shapely()
    if geom.is_valid:
        return geom, False
    return shapely.make_valid(geom), True


def assemble_world(prisms: list, report: ImportReport, origin: dict | None, meta: dict,
                   pad: float = DEFAULT_PAD_M, headroom: float = DEFAULT_HEADROOM_M) -> World:
    """Bounds = data extent + ``pad`` horizontally, z from 0 to the tallest top + ``headroom``;
    default task: the south-west to the north-east corner of the free border, at 10 m."""
    if not prisms:
        raise file_error(report.source, "no buildings could be imported "
                         f"(read {report.read}, skipped {dict(report.skipped)})")
    if not (pad > 0 and headroom > 0):
        raise InputError("pad and headroom must be positive")
    los = np.array([p.bbox[0] for p in prisms])
    his = np.array([p.bbox[1] for p in prisms])
    dlo, dhi = los.min(axis=0), his.max(axis=0)
    lo = np.array([min(0.0, dlo[0] - pad), min(0.0, dlo[1] - pad), 0.0])
    hi = np.array([dhi[0] + pad, dhi[1] + pad, dhi[2] + headroom])
    z = min(DEFAULT_TASK_Z_M, 0.5 * hi[2])
    start = [lo[0] + 0.5 * pad, lo[1] + 0.5 * pad, z]
    goal = [hi[0] - 0.5 * pad, hi[1] - 0.5 * pad, z]
    report.obstacles = len(prisms)
    report.extent = (lo, hi)
    report.origin = origin
    meta = dict(meta)
    meta["import"] = report.to_dict()
    return World(lo, hi, prisms, start=start, goal=goal, origin=origin, meta=meta)
