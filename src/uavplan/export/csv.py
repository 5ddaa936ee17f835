"""CSV of the thinned waypoints: local x, y, z (metres) and lat, lon, AMSL alt."""

from __future__ import annotations

import io

import csv as _csv

FIELDS = ["index", "x", "y", "z", "lat", "lon", "alt"]


def to_csv(mission) -> str:
    buf = io.StringIO()
    w = _csv.writer(buf, lineterminator="\n")
    w.writerow(FIELDS)
    for k, (p, g) in enumerate(zip(mission.local, mission.geo)):
        w.writerow([k, f"{p[0]:.4f}", f"{p[1]:.4f}", f"{p[2]:.4f}", f"{g[0]:.9f}", f"{g[1]:.9f}", f"{g[2]:.4f}"])
    return buf.getvalue()
