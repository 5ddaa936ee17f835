"""Points given in geography: ``GeoPoint(lat, lon, alt, ref="AGL")``.

Anywhere ``plan`` takes a point (start, goal, via points) it also takes a
:class:`GeoPoint` (CLI: ``--start-geo LAT,LON,ALT``, ``--goal-geo``, ``--via-geo``),
for any world with an ``origin``.  The altitude is above the ground (``AGL``, the
default) or above mean sea level (``AMSL``: ``LAT,LON,ALT,AMSL`` or ``LAT,LON,120AMSL``).
In the local frame (:mod:`uavplan.world.frame`) z is height above the origin's altitude
``alt_m``: AGL gives ``z = ground(x, y) + alt`` (the ground is z = 0 on flat ground, the
DEM's ground when the world carries one), AMSL gives ``z = alt - alt_m``.

Mix-ups are caught when they are plain: a metric point far outside the world that, read
as latitude, longitude, falls inside it (or the reverse) gets a hint naming the other
option.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .checks import is_finite_number
from .errors import InputError

REFS = ("AGL", "AMSL")
_ALT = re.compile(r"^\s*([-+]?[0-9.eE+-]+)\s*(AGL|AMSL)?\s*$", re.I)


@dataclass(frozen=True)
class GeoPoint:
    """WGS84 latitude and longitude (degrees) and an altitude (metres, ``ref`` AGL or AMSL)."""

    lat: float
    lon: float
    alt: float
    ref: str = "AGL"

    def __post_init__(self):
        for k in ("lat", "lon", "alt"):
            v = getattr(self, k)
            if not is_finite_number(v):
                raise InputError(f"GeoPoint {k} must be a finite number, got {v!r}")
        ref = str(self.ref).upper()
        if ref not in REFS:
            raise InputError(f"GeoPoint ref must be AGL or AMSL, got {self.ref!r}")
        object.__setattr__(self, "ref", ref)
        if not (-90 <= self.lat <= 90 and -180 <= self.lon <= 180):
            raise InputError(f"GeoPoint latitude {self.lat} / longitude {self.lon} out of range "
                             "(did you give local metres? use X,Y,Z points instead)")

    def to_local(self, world) -> np.ndarray:
        """The local x, y, z of this point in ``world`` (needs its ``origin``)."""
        from .world.frame import LocalFrame

        if world is None or not getattr(world, "origin", None):
            raise InputError(f"{self} needs a geo-referenced world (with an 'origin'); this world has none: "
                             "give X,Y,Z metres instead")
        frame = LocalFrame.from_origin(world.origin)
        x, y = frame.lonlat_to_xy(self.lon, self.lat)
        x, y = float(x), float(y)
        if self.ref == "AGL":
            z = ground_z(world, x, y) + float(self.alt)
        else:
            z = float(self.alt) - float(world.origin.get("alt_m", 0.0))
        return np.array([x, y, z])

    def __str__(self):
        return f"GeoPoint({self.lat}, {self.lon}, {self.alt} m {self.ref})"


def ground_z(world, x: float, y: float) -> float:
    """Local z of the ground at (x, y): 0 on flat ground, the DEM's where the world has one."""
    terrain = getattr(world, "terrain", None)
    if terrain is not None:
        return float(terrain.ground_z(np.array([[x, y]]))[0])
    return 0.0


def parse_geo(text: str, what: str = "--start-geo") -> GeoPoint:
    """'LAT,LON,ALT' (AGL), 'LAT,LON,ALT,AMSL' or 'LAT,LON,ALTAMSL' -> GeoPoint."""
    parts = [t.strip() for t in str(text).split(",")]
    ref = "AGL"
    if len(parts) == 4 and parts[3].upper() in REFS:
        ref = parts.pop().upper()
    if len(parts) != 3:
        raise InputError(f"{what} must be LAT,LON,ALT (metres AGL; add ,AMSL for above sea level), got {text!r}")
    m = _ALT.match(parts[2])
    try:
        lat, lon = float(parts[0]), float(parts[1])
        if not m:
            raise ValueError
        alt = float(m.group(1))
    except ValueError:
        raise InputError(f"{what} must be numbers LAT,LON,ALT, got {text!r}") from None
    if m.group(2):
        ref = m.group(2).upper()
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise InputError(f"{what} must be finite, got {text!r}")
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise InputError(f"{what}: latitude {lat} / longitude {lon} out of range; if these are local metres, "
                         f"use {what.replace('-geo', '')} X,Y,Z")
    return GeoPoint(lat, lon, alt, ref)


def to_local_point(p, world, what: str) -> np.ndarray:
    """A GeoPoint or an X,Y,Z point as a local (3,) array; plain mix-ups get a hint."""
    if isinstance(p, GeoPoint):
        q = p.to_local(world)
        if not world.in_bounds(q):
            hint = ""
            if world.in_bounds(np.array([p.lat, p.lon, p.alt])):
                hint = (f"; read as metres X,Y,Z it would be inside: did you mean the local point "
                        f"{p.lat},{p.lon},{p.alt} (--start/--goal/--via X,Y,Z)?")
            raise InputError(f"{what} {p} is at local {np.round(q, 2).tolist()}, outside the world bounds "
                             f"{np.round(world.lo, 2).tolist()}..{np.round(world.hi, 2).tolist()}{hint}")
        return q
    return p


def degree_hint(world, p, what: str) -> str:
    """A hint for a metric point that failed and reads as latitude, longitude: outside the
    world but inside it as lat/lon, or within a degree of the origin's lat/lon."""
    try:
        q = np.asarray(p, float).reshape(3)
    except (TypeError, ValueError):
        return ""
    if not world.origin or not (-90 <= q[0] <= 90 and -180 <= q[1] <= 180):
        return ""
    near_origin = abs(q[0] - world.origin["lat"]) < 1.0 and abs(q[1] - world.origin["lon"]) < 1.0
    if world.in_bounds(q) and not near_origin:
        return ""  # a point in the world that merely failed (an obstacle): no mix-up to point out
    try:
        g = GeoPoint(float(q[0]), float(q[1]), float(q[2])).to_local(world)
    except InputError:
        return ""
    lo, hi = world.lo, world.hi
    if near_origin or (lo[0] - 1000 <= g[0] <= hi[0] + 1000 and lo[1] - 1000 <= g[1] <= hi[1] + 1000):
        return (" (it looks like latitude, longitude: give geographic points with --start-geo, "
                "--goal-geo, --via-geo LAT,LON,ALT, in Python uavplan.GeoPoint)")
    return ""
