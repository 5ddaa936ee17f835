"""Rounding kernels of the time parametrisation (one reason to change: the smooth curve a
polyline is flown along).

A polyline has infinite curvature at every vertex, so a motion that follows it exactly at a
non-zero speed breaks any acceleration and jerk limit *between* samples; finite differences
see it only at their resolution ``dt``, and the finer ``dt``, the slower every vertex must be
passed (a densified turn of 0.25 m vertices flown at 100 Hz crawls).  The rounded curve is
the polyline ``p(sigma)`` (``sigma``: its arc length) convolved with a triangle window
``K(u) = (w - |u|) / w^2`` on ``[-w, w]`` -- a box of width ``w`` applied twice -- piece by
piece between the corners that stay corners (their turning above a threshold: passed slowly,
as kinks) and the path's ends:

* each piece is extended past its ends by odd reflection (``p(a - u) = 2 p(a) - p(a + u)``),
  so the curve passes exactly through both ends, with the end segment's direction and zero
  curvature there;
* the curve is C2: its second derivative ``(p(sigma + w) - 2 p(sigma) + p(sigma - w)) / w^2``
  is continuous and its third is bounded, so speed, acceleration and jerk caps computed on
  it converge as ``dt`` shrinks;
* a piece shorter than ``2 w`` gets half its length as its window, a single segment none;
  on a straight stretch the curve is the stretch itself;
* a stretch may be flown with a smaller window (``dips``: where the full one was not free),
  the window changing over ``RAMP_M`` by a quintic step, so the curve stays C2.

The curve leaves the polyline by at most about ``w sin(theta/2) / 3`` at a vertex of turning
``theta`` and ``w^2 / (12 R)`` on an arc of radius ``R`` (inwards): the caller checks what is
flown in its world (:func:`uavplan.flight.fly`), never this module.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: vertices turning more than this stay corners (pieces end there): a corner that sharp is
#: passed slowly anyway, and rounding it would cut into what it turns round
SPLIT_DEG = 30.0
#: a piece whose window would be shorter than this is flown as the polyline
MIN_WINDOW_M = 1e-3


def pieces(P: np.ndarray, S: np.ndarray, w: float, split_deg: float = SPLIT_DEG):
    """(bounds (k + 1,) vertex indices, windows (k,)): the pieces between the path's ends and
    its vertices turning more than ``split_deg``, each with its window ``min(w, length / 2)``
    (0: flown as the polyline)."""
    m = len(P)
    cut = [0]
    if m >= 3:
        d = np.diff(P, axis=0)
        u = d / np.linalg.norm(d, axis=1)[:, None]
        cos = np.einsum("ij,ij->i", u[:-1], u[1:])
        sharp = np.nonzero(cos < math.cos(math.radians(split_deg)))[0] + 1
        cut.extend(int(i) for i in sharp)
    cut.append(m - 1)
    bounds = np.array(cut, np.int64)
    lengths = S[bounds[1:]] - S[bounds[:-1]]
    win = np.minimum(float(w), 0.5 * lengths)
    win[np.diff(bounds) == 1] = 0.0  # a single segment is straight: flown exactly as it is
    win[win < MIN_WINDOW_M] = 0.0
    return bounds, win


def extended(P: np.ndarray, S: np.ndarray, bounds: np.ndarray, win: np.ndarray):
    """(sigma, points, offsets): each piece's vertices with their odd reflections past both
    ends over its window, concatenated (piece ``k`` is ``offsets[k]:offsets[k + 1]``)."""
    sig, pts, off = [], [], [0]
    for k in range(len(win)):
        a, b = int(bounds[k]), int(bounds[k + 1])
        s, p = S[a:b + 1], P[a:b + 1]
        w = float(win[k])
        if w > 0.0:
            sa, sb = s[0], s[-1]
            # the points within w of each end, closed by the point at exactly w
            ia = np.nonzero(s[1:] < sa + w)[0] + 1
            ib = np.nonzero(s[:-1] > sb - w)[0]
            pa = _at(s, p, sa + w)
            pb = _at(s, p, sb - w)
            head_s = np.concatenate(([sa + w], s[ia][::-1]))
            head_p = np.vstack((pa[None], p[ia][::-1]))
            tail_s = np.concatenate((s[ib][::-1], [sb - w]))
            tail_p = np.vstack((p[ib][::-1], pb[None]))
            s = np.concatenate((2 * sa - head_s, s, 2 * sb - tail_s))
            p = np.vstack((2 * p[0] - head_p, p, 2 * p[-1] - tail_p))
        sig.append(s)
        pts.append(p)
        off.append(off[-1] + len(s))
    return np.concatenate(sig), np.ascontiguousarray(np.vstack(pts)), np.array(off, np.int64)


def _at(s, p, x):
    j = int(np.clip(np.searchsorted(s, x, side="right") - 1, 0, len(s) - 2))
    t = (x - s[j]) / (s[j + 1] - s[j])
    return p[j] + t * (p[j + 1] - p[j])


@njit(cache=True)
def rounded_points(sig, pts, off, starts, wq, sq):
    """Points of the rounded curve at the arc lengths ``sq`` (sorted), each with its window
    ``wq`` (at most its piece's).  ``starts`` (k + 1,): the pieces' arc-length bounds; piece
    ``j`` holds ``sq`` in ``[starts[j], starts[j+1]]``.
    Exact: on each stretch of a segment on one side of the query the window and the
    segment are both linear, integrated in closed form in the local coordinate ``u``."""
    nq = sq.shape[0]
    out = np.empty((nq, 3))
    k = 0
    npieces = starts.shape[0] - 1
    for q in range(nq):
        x = sq[q]
        while k + 1 < npieces and x > starts[k + 1]:
            k += 1
        lo, hi = off[k], off[k + 1]
        w = wq[q]
        if w <= 0.0:
            j = lo + np.searchsorted(sig[lo:hi], x, side="right") - 1
            if j < lo:
                j = lo
            if j > hi - 2:
                j = hi - 2
            t = (x - sig[j]) / (sig[j + 1] - sig[j])
            t = min(max(t, 0.0), 1.0)
            for c in range(3):
                out[q, c] = pts[j, c] + t * (pts[j + 1, c] - pts[j, c])
            continue
        j = lo + np.searchsorted(sig[lo:hi], x - w, side="right") - 1
        if j < lo:
            j = lo
        acc0 = 0.0
        acc1 = 0.0
        acc2 = 0.0
        while j < hi - 1 and sig[j] < x + w:
            sa, sb = sig[j], sig[j + 1]
            if sb > sa:
                u_a = max(sa - x, -w)
                u_b = min(sb - x, w)
                if u_b > u_a:
                    inv = 1.0 / (sb - sa)
                    # on each side of u = 0 the window is (w - side u) / w^2
                    for side in (-1.0, 1.0):
                        u0 = max(u_a, 0.0) if side > 0 else u_a
                        u1 = u_b if side > 0 else min(u_b, 0.0)
                        if u1 <= u0:
                            continue
                        d1 = u1 - u0
                        d2 = 0.5 * (u1 * u1 - u0 * u0)
                        d3 = (u1 * u1 * u1 - u0 * u0 * u0) / 3.0
                        # p(x + u) = A + B u on this segment
                        for c in range(3):
                            B = (pts[j + 1, c] - pts[j, c]) * inv
                            A = pts[j, c] + (x - sa) * B
                            val = w * A * d1 + (w * B - side * A) * d2 - side * B * d3
                            if c == 0:
                                acc0 += val
                            elif c == 1:
                                acc1 += val
                            else:
                                acc2 += val
            j += 1
        iw = 1.0 / (w * w)
        out[q, 0] = acc0 * iw
        out[q, 1] = acc1 * iw
        out[q, 2] = acc2 * iw
    return out


def _sorted_union(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The sorted distinct values of two sorted arrays (a stable sort of two sorted runs is
    a merge: linear)."""
    x = np.sort(np.concatenate((a, b)), kind="stable")
    return x[np.concatenate(([True], x[1:] > x[:-1]))]


#: a stretch flown with a smaller window reaches it over this many metres on each side (a C2
#: quintic step), so that the curve stays C2 through the change
RAMP_M = 5.0


def _smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


class RoundedCurve:
    """The rounded curve of a polyline (see the module doc) with window ``w`` metres.

    ``dips``: stretches ``(s_lo, s_hi, factor)`` flown with the window times ``factor`` (0:
    the polyline itself), reached over ``RAMP_M`` on each side; where several overlap the
    smallest factor holds."""

    def __init__(self, P: np.ndarray, S: np.ndarray, w: float, split_deg: float = SPLIT_DEG, dips=()):
        self.P = P
        self.S = S
        self.bounds, self.win = pieces(P, S, w, split_deg)
        self.sig, self.pts, self.off = extended(P, S, self.bounds, self.win)
        self.starts = np.ascontiguousarray(S[self.bounds])
        self.length = float(S[-1])
        self.dips = [tuple(map(float, d)) for d in dips]

    def window_at(self, sq: np.ndarray) -> np.ndarray:
        """The window used at each arc length of ``sq``."""
        f = np.ones(len(sq))
        for lo, hi, factor in self.dips:
            # 1 - (1 - factor) * (inside the ramped stretch)
            ramp = np.minimum(_smoothstep((sq - (lo - RAMP_M)) / RAMP_M), _smoothstep(((hi + RAMP_M) - sq) / RAMP_M))
            f = np.minimum(f, 1.0 - (1.0 - factor) * ramp)
        w = self.win[self.piece_of(sq)] * f
        w[w < MIN_WINDOW_M] = 0.0
        return w

    def at(self, sq: np.ndarray) -> np.ndarray:
        """Points at the arc lengths ``sq`` (sorted; ends exact)."""
        sq = np.clip(np.ascontiguousarray(sq, dtype=float), 0.0, self.length)
        out = rounded_points(self.sig, self.pts, self.off, self.starts, self.window_at(sq), sq)
        out[sq <= 0.0] = self.P[0]
        out[sq >= self.length] = self.P[-1]
        return out

    def piece_of(self, sq: np.ndarray) -> np.ndarray:
        """The piece each arc length of ``sq`` lies in (a bound between two pieces: the
        earlier one, as :func:`rounded_points` takes it)."""
        k = np.searchsorted(self.starts, sq, side="left") - 1
        return np.clip(k, 0, len(self.win) - 1)

    def grid(self, h: float) -> np.ndarray:
        """Arc lengths at most ``h`` apart where the curve bends (within the window of an
        interior vertex of its piece), only the two ends of each stretch between (there the
        window sees one straight segment, and the curve is that segment), both bounds of every
        piece, and the polyline's vertices where the window is too small for that spacing to
        see (they may be kinks there)."""
        los, his = [], []
        for k in range(len(self.win)):
            w = float(self.win[k])
            inner = self.S[self.bounds[k] + 1:self.bounds[k + 1]]
            if w <= 0.0 or inner.size == 0:
                continue  # the piece is its polyline: its vertices (below) are all there is
            a, b = self.starts[k], self.starts[k + 1]
            # one window for the piece: both ends of the vertices' zones rise with the
            # vertices, and the zones merge where one starts before the last ends
            lo, hi = np.maximum(inner - w, a), np.minimum(inner + w, b)
            gap = lo[1:] > hi[:-1]
            los.append(lo[np.concatenate(([True], gap))])
            his.append(hi[np.concatenate((gap, [True]))])
        x = self.starts
        if los:
            lo, hi = np.concatenate(los), np.concatenate(his)
            n = np.maximum(np.ceil((hi - lo) / h).astype(np.int64), 1)
            zone = np.repeat(np.arange(len(n)), n + 1)
            j = np.arange(zone.size) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)
            pts = lo[zone] + (hi - lo)[zone] * (j / n[zone])
            pts[np.cumsum(n + 1) - 1] = hi  # each zone's end exact: no near-duplicate of it
            x = _sorted_union(x, pts)
        if self.dips or np.any(self.win == 0.0):
            x = _sorted_union(x, self.S[self.window_at(self.S) < 2.0 * h])
        return x

    def kinks(self, sigma: np.ndarray, h: float) -> np.ndarray:
        """Which of the arc lengths ``sigma`` (from :meth:`grid` with spacing ``h``) may be
        kinks of what is flown: the pieces' bounds, and the points where the window is too
        small for a grid of spacing ``h`` to see its rounding."""
        at = np.minimum(np.searchsorted(self.starts, sigma), len(self.starts) - 1)
        return (self.starts[at] == sigma) | (self.window_at(sigma) < 2.0 * float(h))


def warmup() -> None:
    """Compile (or load) the kernel once, outside any timed region."""
    P = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [3, 1, 0]])
    S = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))))
    RoundedCurve(P, S, 0.3, 100.0).at(np.linspace(0.0, S[-1], 7))
    RoundedCurve(P, S, 0.3, 10.0, dips=[(1.0, 1.5, 0.0)]).at(np.linspace(0.0, S[-1], 7))
