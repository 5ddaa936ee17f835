"""Start and goal points on an obstacle's boundary (a drone on a roof, at a wall).

Obstacles are closed solids and a path may touch a face, so an endpoint on a face, edge
or corner is valid; only the interior is not.  The compiled kernels cannot say so: they
inflate every obstacle by the collision margin, so a point on a face is "not free" to
them.  This module decides in exact rational arithmetic (floats are dyadic rationals,
so ``Fraction(x)`` is exact) and only for the few obstacles around one point:

* :func:`in_interior` - is the point strictly inside some obstacle?
* :func:`escape_leg` - a short axis-parallel leg from a boundary point to a point the
  kernels call free, whose every point but the first lies outside every *closed*
  obstacle (so the leg neither enters a solid nor slides along a face).  Planners start
  (or end) at the far end of the leg; the front door adds the leg to the path.
"""

from __future__ import annotations

from fractions import Fraction as Fr

import numpy as np

#: leg lengths tried, shortest first (m); each in the six axis directions, up first
LEG_LENGTHS = (0.05, 0.25, 1.0, 3.0)
DIRECTIONS = ((0, 0, 1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, -1))


def _near(world, lo, hi):
    """Boxes (lo, hi) and prisms whose bounding box meets the closed box [lo, hi]; voxels
    as boxes."""
    boxes, prisms = [], []
    for o in world.obstacles:
        olo, ohi = o.bbox
        if np.all(olo <= hi) and np.all(ohi >= lo):
            if hasattr(o, "rings"):
                prisms.append(o)
            else:
                boxes.append((o.lo, o.hi))
    v = world.voxels
    if v is not None:
        shape = np.array(v.occ.shape)
        i0 = np.clip(np.floor((lo - v.origin) / v.res).astype(np.int64) - 1, 0, shape - 1)
        i1 = np.clip(np.floor((hi - v.origin) / v.res).astype(np.int64) + 1, 0, shape - 1)
        sub = v.occ[i0[0]:i1[0] + 1, i0[1]:i1[1] + 1, i0[2]:i1[2] + 1]
        for c in np.argwhere(sub) + i0:
            b = v.origin + c * v.res
            boxes.append((b, b + v.res))
    return boxes, prisms


def _on_edge(x, y, a, b) -> bool:
    (ax, ay), (bx, by) = a, b
    return ((bx - ax) * (y - ay) - (by - ay) * (x - ax) == 0
            and min(ax, bx) <= x <= max(ax, bx) and min(ay, by) <= y <= max(ay, by))


def _rings(prism):
    return [[(Fr(float(x)), Fr(float(y))) for x, y in r] for r in prism.rings]


def _polygon_side(x, y, rings) -> int:
    """+1 strictly inside the footprint (even-odd), 0 on its boundary, -1 outside."""
    inside = False
    for r in rings:
        n = len(r)
        for i in range(n):
            a, b = r[i], r[(i + 1) % n]
            if _on_edge(x, y, a, b):
                return 0
            if (a[1] > y) != (b[1] > y):
                if x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]):
                    inside = not inside
    return 1 if inside else -1


def in_interior(world, p) -> bool:
    """True when ``p`` lies strictly inside an obstacle (exact)."""
    p = np.asarray(p, float)
    boxes, prisms = _near(world, p, p)
    if any(np.all(lo < p) and np.all(p < hi) for lo, hi in boxes):  # float comparisons are exact
        return True
    x, y, z = (Fr(float(c)) for c in p)
    return any(Fr(pr.zmin) < z < Fr(pr.zmax) and _polygon_side(x, y, _rings(pr)) == 1 for pr in prisms)


def _halfopen_meets_closed_box(P, D, lo, hi) -> bool:
    """Does {P + t D : 0 < t <= 1} meet the closed box [lo, hi]?  Exact."""
    L, U = Fr(-1), Fr(2)
    for a in range(3):
        la, ha = Fr(float(lo[a])), Fr(float(hi[a]))
        if D[a] == 0:
            if not la <= P[a] <= ha:
                return False
            continue
        ta, tb = (la - P[a]) / D[a], (ha - P[a]) / D[a]
        if ta > tb:
            ta, tb = tb, ta
        L, U = max(L, ta), min(U, tb)
    return L <= U and U > 0 and L <= 1


def _halfopen_meets_closed_prism(P, D, prism) -> bool:
    """Does the axis-parallel {P + t D : 0 < t <= 1} meet the closed prism?  Exact."""
    z0, z1 = Fr(prism.zmin), Fr(prism.zmax)
    R = _rings(prism)
    if D[0] == 0 and D[1] == 0:  # vertical: one footprint point, a z interval
        if _polygon_side(P[0], P[1], R) < 0:
            return False
        lo_t, hi_t = sorted(((z0 - P[2]) / D[2], (z1 - P[2]) / D[2]))
        return hi_t > 0 and lo_t <= 1
    if not z0 <= P[2] <= z1:  # horizontal at a fixed height
        return False
    ax, ay = P[0], P[1]
    ux, uy = D[0], D[1]
    if _polygon_side(ax + ux, ay + uy, R) >= 0:
        return True  # the far end is in the closed footprint
    for r in R:  # otherwise (0, 1] meets the footprint only where it meets its boundary
        n = len(r)
        for i in range(n):
            (cx, cy), (dx, dy) = r[i], r[(i + 1) % n]
            ex, ey = dx - cx, dy - cy
            den = ux * ey - uy * ex
            if den != 0:
                t = ((cx - ax) * ey - (cy - ay) * ex) / den
                s = ((cx - ax) * uy - (cy - ay) * ux) / den
                if 0 < t <= 1 and 0 <= s <= 1:
                    return True
            elif (cx - ax) * uy - (cy - ay) * ux == 0:  # collinear: overlap beyond t = 0?
                k = 0 if ux != 0 else 1
                ta = ((cx, cy)[k] - (ax, ay)[k]) / (ux, uy)[k]
                tb = ((dx, dy)[k] - (ax, ay)[k]) / (ux, uy)[k]
                if max(ta, tb) > 0 and min(ta, tb) <= 1:
                    return True
    return False


def leg_clear(world, p, q) -> bool:
    """True when every point of the axis-parallel leg p -> q but p lies in the bounds and
    outside every closed obstacle (exact)."""
    p = np.asarray(p, float)
    q = np.asarray(q, float)
    if not world.in_bounds(q):
        return False
    P = [Fr(float(c)) for c in p]
    D = [Fr(float(b)) - a for a, b in zip(P, q)]
    boxes, prisms = _near(world, np.minimum(p, q), np.maximum(p, q))
    return not (any(_halfopen_meets_closed_box(P, D, lo, hi) for lo, hi in boxes)
                or any(_halfopen_meets_closed_prism(P, D, pr) for pr in prisms))


def escape_leg(world, p):
    """``p`` itself when the kernels call it free; else the far end of a short leg from
    ``p`` (see the module doc), or None when every leg tried is blocked (the point is
    walled in)."""
    p = np.asarray(p, float)
    if world.point_free(p):
        return p
    for length in LEG_LENGTHS:
        for d in DIRECTIONS:
            q = p + length * np.asarray(d, float)
            if world.point_free(q) and leg_clear(world, p, q):
                return q
    return None


def _exact_leg(world, a, b) -> bool:
    """An escape leg (see :func:`escape_leg`) either way round: axis-parallel, one end
    kernel-free and the leg exactly clear from the other.  Only without clearance: with one,
    endpoints on faces are refused, so no path holds such a leg."""
    if world.clearance > 0 or np.count_nonzero(a != b) != 1:
        return False
    return bool((world.point_free(b) and leg_clear(world, a, b)) or (world.point_free(a) and leg_clear(world, b, a)))


def segments_clear(world, A, B) -> np.ndarray:
    """(K,) bool: the segments A[k] -> B[k] free as :func:`first_blocked_segment` takes them
    (the kernels' test, escape legs exactly), for checking what is flown along a path."""
    A = np.ascontiguousarray(np.asarray(A, float).reshape(-1, 3))
    B = np.ascontiguousarray(np.asarray(B, float).reshape(-1, 3))
    ok = np.asarray(world.segments_free(A, B), bool).copy()
    if world.clearance > 0:
        return ok
    for k in np.nonzero(~ok)[0]:
        # a piece of an escape leg: axis-parallel, exactly clear but for one end (on the face
        # the leg leaves; the samples next to it lie within the kernels' margin of it)
        a, b = A[k], B[k]
        ok[k] = np.count_nonzero(a != b) == 1 and (leg_clear(world, a, b) or leg_clear(world, b, a))
    return ok


def first_blocked_segment(world, path) -> int:
    """Index of the first segment of ``path`` that is not free, or -1.  The kernels' test,
    except that a segment they refuse is taken as free when it is an escape leg (a start,
    goal or mission stop on a roof or at a wall: the leg the front door added, which touches
    the face at one end only).  For checking a delivered path again (``fly``, exports, fleet
    plans): the kernels alone call every path ending on a roof blocked."""
    P = np.ascontiguousarray(np.asarray(path, float).reshape(-1, 3))
    first = 0
    while first < len(P) - 1:
        k = world.first_collision(P[first:])
        if k < 0:
            return -1
        k += first
        if not _exact_leg(world, P[k], P[k + 1]):
            return k
        first = k + 1
    return -1
