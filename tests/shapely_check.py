"""Independent (shapely) check helper shared by the real-city and airspace tests."""

import numpy as np
from shapely.geometry import LineString, Point


def xy_piece_in_slab(p, q, z0, z1):
    """The XY projection (a shapely LineString or Point) of the part of segment pq that
    lies strictly inside the height slab (z0, z1), or None when no part does."""
    p = np.asarray(p, float)
    q = np.asarray(q, float)
    dz = q[2] - p[2]
    if dz == 0:
        if not (z0 < p[2] < z1):
            return None
        t0, t1 = 0.0, 1.0
    else:
        ta, tb = sorted(((z0 - p[2]) / dz, (z1 - p[2]) / dz))
        t0, t1 = max(0.0, ta), min(1.0, tb)
        if t0 >= t1:
            return None
    a, b = p[:2] + t0 * (q[:2] - p[:2]), p[:2] + t1 * (q[:2] - p[:2])
    return LineString([a, b]) if np.any(a != b) else Point(a)
