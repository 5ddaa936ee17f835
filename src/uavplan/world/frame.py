"""Local metric frame <-> WGS84 latitude/longitude.

A world's ``origin`` ``{"lat", "lon", "alt_m"}`` is the geo-reference of its local point
(0, 0, 0).  The local frame is an azimuthal equidistant projection centred on the origin
(WGS84 ellipsoid): x points east, y north, in metres, and z is height above the origin's
altitude (``alt = alt_m + z``, ground assumed flat at the origin's altitude).  Within a few
kilometres of the origin this is the east-north-up frame to well below a millimetre, and it
is the frame every importer of :mod:`uavplan.world.importers` writes, so exported
coordinates map back exactly to the planned ones.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import InputError


def _pyproj():
    try:
        import pyproj
    except ImportError:  # pragma: no cover - depends on the installation
        raise InputError("geo-referencing needs pyproj: pip install 'uavplan[geo]'") from None
    return pyproj


#: the altitudes (m AMSL) an origin on the ground may have: the Dead Sea shore is at -430 m,
#: Everest at 8,849 m
ORIGIN_ALT_M = (-1000.0, 10000.0)


def parse_origin(text: str, what: str = "--origin") -> dict:
    """'LAT,LON[,ALT]' -> origin dict, validated."""
    parts = [t.strip() for t in str(text).split(",")]
    if len(parts) not in (2, 3):
        raise InputError(f"{what} must be LAT,LON or LAT,LON,ALT, got {text!r}")
    try:
        vals = [float(t) for t in parts]
    except ValueError:
        raise InputError(f"{what} must be numbers LAT,LON[,ALT], got {text!r}") from None
    return check_origin({"lat": vals[0], "lon": vals[1], "alt_m": vals[2] if len(vals) == 3 else 0.0}, what)


def check_origin(origin, what: str = "origin") -> dict:
    """``origin``: a dict {"lat", "lon"[, "alt_m"]}, a "LAT,LON[,ALT]" string or a
    (lat, lon[, alt]) sequence -> the validated dict."""
    if isinstance(origin, str):
        return parse_origin(origin, what)
    if isinstance(origin, (list, tuple)) and len(origin) in (2, 3):
        return parse_origin(",".join(map(str, origin)), what)
    if not isinstance(origin, dict) or "lat" not in origin or "lon" not in origin:
        raise InputError(f"{what} must have 'lat' and 'lon'")
    try:
        o = {"lat": float(origin["lat"]), "lon": float(origin["lon"]), "alt_m": float(origin.get("alt_m", 0.0))}
    except (TypeError, ValueError):
        raise InputError(f"{what}: lat, lon and alt_m must be numbers") from None
    if not all(math.isfinite(v) for v in o.values()):
        raise InputError(f"{what} must be finite")
    if not (-90.0 < o["lat"] < 90.0 and -180.0 <= o["lon"] <= 180.0):
        raise InputError(f"{what}: latitude must be in (-90, 90) and longitude in [-180, 180], "
                         f"got {o['lat']}, {o['lon']}")
    if not (ORIGIN_ALT_M[0] <= o["alt_m"] <= ORIGIN_ALT_M[1]):  # the ground is between these
        raise InputError(f"{what}: altitude must be in [{ORIGIN_ALT_M[0]:g}, {ORIGIN_ALT_M[1]:g}] m AMSL, "
                         f"got {o['alt_m']:g}")
    return o


@functools.lru_cache(maxsize=32)
def _cached_frame(cls, lat, lon, alt_m):
    return cls(lat, lon, alt_m)


class LocalFrame:
    """The local east-north-up frame of a world: ``to_geo`` and ``from_geo``."""

    def __init__(self, lat: float, lon: float, alt_m: float = 0.0):
        o = check_origin({"lat": lat, "lon": lon, "alt_m": alt_m})
        self.lat, self.lon, self.alt_m = o["lat"], o["lon"], o["alt_m"]
        pyproj = _pyproj()
        aeqd = pyproj.CRS.from_proj4(
            f"+proj=aeqd +lat_0={self.lat!r} +lon_0={self.lon!r} +datum=WGS84 +units=m +no_defs")
        self._fwd = pyproj.Transformer.from_crs("EPSG:4326", aeqd, always_xy=True)
        self._inv = pyproj.Transformer.from_crs(aeqd, "EPSG:4326", always_xy=True)

    @classmethod
    def from_origin(cls, origin: dict) -> "LocalFrame":
        o = check_origin(origin)
        return _cached_frame(cls, o["lat"], o["lon"], o["alt_m"])  # building the pyproj transformers is slow

    @property
    def origin(self) -> dict:
        return {"lat": self.lat, "lon": self.lon, "alt_m": self.alt_m}

    def to_geo(self, xyz) -> np.ndarray:
        """(N, 3) local x, y, z -> (N, 3) lat, lon, alt (alt above mean sea level = alt_m + z)."""
        p = np.asarray(xyz, float).reshape(-1, 3)
        lon, lat = self._inv.transform(p[:, 0], p[:, 1])
        return np.column_stack([lat, lon, self.alt_m + p[:, 2]])

    def from_geo(self, lla) -> np.ndarray:
        """(N, 3) lat, lon, alt -> (N, 3) local x, y, z."""
        g = np.asarray(lla, float).reshape(-1, 3)
        x, y = self._fwd.transform(g[:, 1], g[:, 0])
        return np.column_stack([x, y, g[:, 2] - self.alt_m])

    def lonlat_to_xy(self, lon, lat):
        return self._fwd.transform(np.asarray(lon, float), np.asarray(lat, float))

    def xy_to_lonlat(self, x, y):
        return self._inv.transform(np.asarray(x, float), np.asarray(y, float))
