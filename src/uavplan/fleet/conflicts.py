"""The independent conflict checker: exact between samples.

It shares no code with the reservation structure (:mod:`.reservation`) that deconfliction
decides with; deconfliction, the tests and ``uavplan check-conflicts`` all audit with it.

Two drones are in conflict when, at the same instant, their horizontal distance is below
``horizontal_m`` AND their vertical distance below ``vertical_m`` (SPEC section 11); a drone
is airborne from its first sample to its last.  Between consecutive breakpoints (the union
of both drones' sample times over the common airborne window) both move linearly, so the
relative position is ``r(u) = r0 + u d`` for ``u`` in [0, 1]: the horizontal violation
``|r_h(u)|^2 < H^2`` is a quadratic inequality and the vertical one ``|r_z(u)| < V`` a
linear one.  Both are solved in closed form; a conflict is a sub-interval where both hold
(an open set, so a conflict always has a positive duration).  Exact up to floating-point
rounding of the roots.

Pairs are pre-selected by airborne-time overlap and bounding boxes grown by the minima
(a test that cannot drop a conflicting pair).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..world.endpoints import first_blocked_segment


@dataclass
class Conflict:
    a: str
    b: str
    t_start: float
    t_end: float
    where: list  # midpoint of the two drones at the start of the conflict
    min_horizontal_m: float  # at the sampled instants of the episode (start, middle, end)

    def to_dict(self) -> dict:
        return {"a": self.a, "b": self.b, "t_start": round(self.t_start, 3), "t_end": round(self.t_end, 3),
                "where": [round(v, 2) for v in self.where], "min_horizontal_m": round(self.min_horizontal_m, 3)}


@njit(cache=True, inline="always")
def _at(t, p, i, tau, out):
    # position on segment i (t[i] <= tau <= t[i+1]) of a piecewise-linear motion
    if tau <= t[i]:
        f = 0.0
    elif tau >= t[i + 1]:
        f = 1.0
    else:
        f = (tau - t[i]) / (t[i + 1] - t[i])
    for k in range(3):
        out[k] = p[i, k] + f * (p[i + 1, k] - p[i, k])


@njit(cache=True)
def _pair_intervals(ta, pa, tb, pb, h, v, out):
    """Append (t0, t1) of every sub-interval where both minima are violated; returns count."""
    n = 0
    w0 = max(ta[0], tb[0])
    w1 = min(ta[-1], tb[-1])
    if w0 >= w1:
        return 0
    ia = 0
    while ta[ia + 1] <= w0 and ia + 1 < len(ta) - 1:
        ia += 1
    ib = 0
    while tb[ib + 1] <= w0 and ib + 1 < len(tb) - 1:
        ib += 1
    xa0 = np.empty(3)
    xb0 = np.empty(3)
    xa1 = np.empty(3)
    xb1 = np.empty(3)
    tau0 = w0
    h2 = h * h
    while tau0 < w1:
        tau1 = min(ta[ia + 1], tb[ib + 1], w1)
        if tau1 > tau0:
            _at(ta, pa, ia, tau0, xa0)
            _at(tb, pb, ib, tau0, xb0)
            _at(ta, pa, ia, tau1, xa1)
            _at(tb, pb, ib, tau1, xb1)
            r0x = xa0[0] - xb0[0]
            r0y = xa0[1] - xb0[1]
            r0z = xa0[2] - xb0[2]
            dx = (xa1[0] - xb1[0]) - r0x
            dy = (xa1[1] - xb1[1]) - r0y
            dz = (xa1[2] - xb1[2]) - r0z
            # vertical: |r0z + u dz| < v
            if dz == 0.0:
                if abs(r0z) < v:
                    vlo, vhi = 0.0, 1.0
                else:
                    vlo, vhi = 1.0, 0.0
            else:
                u1 = (-v - r0z) / dz
                u2 = (v - r0z) / dz
                vlo, vhi = min(u1, u2), max(u1, u2)
            # horizontal: a u^2 + b u + c < 0
            a = dx * dx + dy * dy
            b = 2.0 * (r0x * dx + r0y * dy)
            c = r0x * r0x + r0y * r0y - h2
            if a == 0.0:
                if c < 0.0:
                    hlo, hhi = 0.0, 1.0
                else:
                    hlo, hhi = 1.0, 0.0
            else:
                disc = b * b - 4.0 * a * c
                if disc <= 0.0:
                    hlo, hhi = 1.0, 0.0
                else:
                    sq = math.sqrt(disc)
                    q = -0.5 * (b + sq) if b >= 0.0 else -0.5 * (b - sq)  # stable roots
                    r1 = q / a
                    r2 = c / q if q != 0.0 else r1
                    hlo, hhi = min(r1, r2), max(r1, r2)
            lo = max(0.0, max(vlo, hlo))
            hi = min(1.0, min(vhi, hhi))
            if lo < hi:
                s0 = tau0 + lo * (tau1 - tau0)
                s1 = tau0 + hi * (tau1 - tau0)
                if n > 0 and out[n - 1, 1] >= s0:  # continues the previous episode
                    out[n - 1, 1] = s1
                elif n < out.shape[0]:
                    out[n, 0] = s0
                    out[n, 1] = s1
                    n += 1
        tau0 = tau1
        if ia + 1 < len(ta) - 1 and ta[ia + 1] <= tau0:
            ia += 1
        if ib + 1 < len(tb) - 1 and tb[ib + 1] <= tau0:
            ib += 1
    return n


@njit(cache=True)
def _pairs_intervals(T, P, off, pairs, h, v, max_episodes):
    """Every pair's episodes in one compiled loop: (pair index, t0, t1) rows."""
    rows = np.empty((0, 3))
    buf = np.empty((max_episodes, 2))
    found = []
    for k in range(len(pairs)):
        i, j = pairs[k, 0], pairs[k, 1]
        n = _pair_intervals(T[off[i]:off[i + 1]], P[off[i]:off[i + 1]], T[off[j]:off[j + 1]], P[off[j]:off[j + 1]],
                            h, v, buf)
        for e in range(n):
            found.append((float(k), buf[e, 0], buf[e, 1]))
    if len(found):
        rows = np.empty((len(found), 3))
        for r in range(len(found)):
            rows[r, 0], rows[r, 1], rows[r, 2] = found[r]
    return rows


def pair_conflicts(ta, pa, tb, pb, h: float, v: float, max_episodes: int = 64) -> np.ndarray:
    """(K, 2) start/end times of the conflict episodes of two sampled motions."""
    out = np.empty((max_episodes, 2))
    n = _pair_intervals(np.ascontiguousarray(ta, float), np.ascontiguousarray(pa, float),
                        np.ascontiguousarray(tb, float), np.ascontiguousarray(pb, float), float(h), float(v), out)
    return out[:n].copy()


def _interp(t, p, tau):
    return np.array([np.interp(tau, t, p[:, k]) for k in range(3)])


def candidate_pairs(plans, h: float, v: float) -> list:
    """Pairs whose airborne times overlap and whose bounding boxes, grown by the minima, meet."""
    n = len(plans)
    if n < 2:
        return []
    t0 = np.array([p.t[0] for p in plans])
    t1 = np.array([p.t[-1] for p in plans])
    lo = np.array([p.p.min(axis=0) for p in plans])
    hi = np.array([p.p.max(axis=0) for p in plans])
    grow = np.array([h, h, v])
    out = []
    for i in range(n - 1):
        j = np.arange(i + 1, n)
        ok = (t0[j] <= t1[i]) & (t0[i] <= t1[j])
        ok &= np.all((lo[j] - grow <= hi[i]) & (lo[i] - grow <= hi[j]), axis=1)
        out.extend((i, int(k)) for k in j[ok])
    return out


def check_conflicts(plans, separation) -> list:
    """Every conflict episode between the plans (objects with ``id``, ``t``, ``p``)."""
    h, v = float(separation.horizontal_m), float(separation.vertical_m)
    found = []
    pairs = np.array(candidate_pairs(plans, h, v), np.int64).reshape(-1, 2)
    if not len(pairs):
        return found
    T = np.ascontiguousarray(np.concatenate([np.asarray(p.t, float) for p in plans]))
    P = np.ascontiguousarray(np.vstack([np.asarray(p.p, float).reshape(-1, 3) for p in plans]))
    off = np.r_[0, np.cumsum([len(p.t) for p in plans])].astype(np.int64)
    for k, s0, s1 in _pairs_intervals(T, P, off, pairs, h, v, 64):
        a, b = plans[pairs[int(k), 0]], plans[pairs[int(k), 1]]
        xa, xb = _interp(a.t, a.p, s0), _interp(b.t, b.p, s0)
        hd = [float(np.hypot(*(_interp(a.t, a.p, s)[:2] - _interp(b.t, b.p, s)[:2])))
              for s in (s0, 0.5 * (s0 + s1), s1)]
        found.append(Conflict(a.id, b.id, float(s0), float(s1), ((xa + xb) / 2).tolist(), min(hd)))
    found.sort(key=lambda c: (c.t_start, c.a, c.b))
    return found


def warmup() -> None:
    """Compile the kernel (once per process) outside any timed region."""
    t = np.array([0.0, 1.0])
    p = np.zeros((2, 3))
    pair_conflicts(t, p, t, p + 1.0, 30.0, 15.0)
    from .io import Plan

    check_conflicts([Plan("a", 0.0, t, p), Plan("b", 0.0, t, p + 1.0)], _Minima(30.0, 15.0))


@dataclass
class _Minima:
    horizontal_m: float
    vertical_m: float


@dataclass(frozen=True)
class ObstacleEntry:
    """A plan whose linear motion between two samples is not free in the world."""

    id: str
    segment: int  # samples segment, segment + 1
    a: tuple
    b: tuple

    def describe(self) -> str:
        xyz = lambda q: "(" + ", ".join(f"{v:.6g}" for v in q) + ")"  # noqa: E731
        return f"{self.id} enters an obstacle in segment {self.segment} ({xyz(self.a)} to {xyz(self.b)})"


def check_obstacles(plans, world) -> list:
    """The plans (objects with ``id``, ``p``) whose sample polyline is not free in ``world``
    (its segment test, clearance and airspace included when the world carries them; a leg
    off a roof checked exactly, :func:`uavplan.world.endpoints.first_blocked_segment`):
    a plans file edited by hand, or planned in another world.  One entry per plan, its
    first blocked segment."""
    out = []
    for pl in plans:
        P = np.ascontiguousarray(np.asarray(pl.p, float).reshape(-1, 3))
        k = first_blocked_segment(world, P)  # a pad on a roof: its escape leg touches the roof
        if k >= 0:
            out.append(ObstacleEntry(pl.id, int(k), tuple(P[k].tolist()), tuple(P[k + 1].tolist())))
    return out
