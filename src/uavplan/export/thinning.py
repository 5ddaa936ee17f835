"""Thinning a smoothed path to the waypoints a flight controller needs.

The smoothed path is a dense polyline (several samples per B-spline span).  A flight
controller flies straight legs between waypoints, so we keep only the vertices needed to
stay close to the curve: greedily, from the current kept vertex, the farthest later
vertex such that

* every skipped vertex lies within ``tolerance_m`` (default 1.0 m) of the straight leg, and
* the leg is collision-free in the world (``world.segment_free``: the same margin-inflated
  exact test the planners use, so with airspace limits also ceiling, clearance and
  no-fly zones).

Kept waypoints are a subset of the input vertices, first and last always kept.  The
smoothed path itself is checked first, leg by leg (a leg off a roof, where a start, goal or
stop lies on a face, exactly: ``uavplan.world.endpoints.first_blocked_segment``), so the
greedy step can always fall back to the next vertex: thinning never cuts through a building,
and it refuses a path that is not free.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..world.endpoints import first_blocked_segment

DEFAULT_TOLERANCE_M = 1.0


def _max_dev(P: np.ndarray, i: int, j: int) -> float:
    """Largest distance of P[i+1:j] from the segment P[i] P[j]."""
    if j <= i + 1:
        return 0.0
    a, b = P[i], P[j]
    ab = b - a
    L = float(ab @ ab)
    Q = P[i + 1:j] - a
    if L == 0.0:
        return float(np.sqrt(np.max(np.sum(Q * Q, axis=1))))
    t = np.clip(Q @ ab / L, 0.0, 1.0)
    d = Q - t[:, None] * ab
    return float(np.sqrt(np.max(np.sum(d * d, axis=1))))


def thin_path(world, path, tolerance_m: float = DEFAULT_TOLERANCE_M) -> np.ndarray:
    """The thinned waypoints (K, 3), a subset of ``path`` (see the module docs)."""
    P = np.asarray(path, float).reshape(-1, 3)
    if not (isinstance(tolerance_m, (int, float)) and np.isfinite(tolerance_m) and tolerance_m >= 0):
        raise InputError(f"thinning tolerance must be a non-negative number, got {tolerance_m!r}")
    if len(P) == 0:
        raise InputError("the path to export is empty")
    # drop exact repeats (zero-length legs mean nothing to a flight controller)
    keep = np.ones(len(P), bool)
    keep[1:] = np.any(P[1:] != P[:-1], axis=1)
    P = P[keep]
    bad = first_blocked_segment(world, P)  # every leg; a leg off a roof (start, goal, stop) exactly
    if bad >= 0:
        raise InputError(f"the path to export is not collision-free in its world (leg {bad})")
    if len(P) <= 2:
        return P.copy()
    out = [0]
    i = 0
    n = len(P)
    while i < n - 1:
        best = i + 1  # free, checked above
        for j in range(i + 2, n):
            if _max_dev(P, i, j) > tolerance_m or not world.segment_free(P[i], P[j]):
                break
            best = j
        out.append(best)
        i = best
    return P[out]
