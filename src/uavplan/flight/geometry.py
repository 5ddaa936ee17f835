"""A flyable geometry from a smoothed path: its gentle vertices rounded, checked free in the world.

A smoothed path is a polyline sampling a curve (the B-spline's 8 samples per knot span, the
post-processor's arcs every 5 degrees).  Flown literally, each of its vertices is a kink: at
the resolution of the trajectory's samples (``dt`` = 0.1 s, about 1 m at cruise speed) a kink
of angle ``theta`` passed at ``v`` is a jerk of about ``2 v sin(theta/2) / dt^2``, so a path
sampled every 1-2 m must be flown at walking pace through every turn.  ``densify`` gives the
same curve sampled every ``spacing`` metres: each span between two vertices becomes a cubic
Hermite segment through both (tangents along the neighbours' chord, as in Catmull-Rom), so
the curve still passes through every vertex of the path.  Sharp corners (turning more than
``max_turn_deg``) stay corners, and every densified span is checked with the world's own
exact collision test: a span that is not free, or that strays more than ``max_offset_m``
from its chord, keeps its straight chord.  The result is therefore as free as the input.

Before that, centimetre-scale vertical reversals are levelled (:func:`level_reversals`): a
vertex where the path turns from up to down (or down to up) within ``max_level_m`` of the
straight line between its neighbours gets that line's height, where the world's test finds
the two new segments free.  Flown exactly, a 2 cm bump is a 2 cm vertical move that the jerk
limit lets take about half a second (``(32 h / j_max)^(1/3)``), during which the path may
advance only the bump's few centimetres: a near stop for nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass
class DensifyInfo:
    spans: int = 0  # spans of the input polyline
    rounded: int = 0  # spans replaced by a densified curve
    kept: int = 0  # spans that stay chords: straight, sharp corner, too far off, or not free
    not_free: int = 0  # rounded spans rejected by the world's collision check
    levelled: int = 0  # vertices of centimetre-scale vertical reversals moved onto their neighbours' line

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def level_reversals(world, P: np.ndarray, max_level_m: float = 0.05, passes: int = 3) -> tuple[np.ndarray, int]:
    """(path, vertices moved): each interior vertex where the height turns from rising to
    falling or back, and lies within ``max_level_m`` (vertically) of the line between its
    neighbours, gets that line's height at its horizontal position (never more than
    ``max_level_m`` from its planned height), where ``world`` (None:
    no check) finds both new segments free.  Every other vertex per step, so that each move
    is checked against neighbours that stay put."""
    P = np.array(P, float)
    z_planned = P[:, 2].copy()
    moved = 0
    if len(P) < 3 or not max_level_m > 0:
        return P, 0
    for _ in range(passes):
        changed = 0
        for parity in (1, 2):
            i = np.arange(parity, len(P) - 1, 2)
            if i.size == 0:
                continue
            dz0 = P[i, 2] - P[i - 1, 2]
            dz1 = P[i + 1, 2] - P[i, 2]
            h0 = np.linalg.norm(P[i, :2] - P[i - 1, :2], axis=1)
            h1 = np.linalg.norm(P[i + 1, :2] - P[i, :2], axis=1)
            w = np.where(h0 + h1 > 0, h0 / np.maximum(h0 + h1, 1e-300), 0.5)
            z = P[i - 1, 2] + w * (P[i + 1, 2] - P[i - 1, 2])
            cand = (dz0 * dz1 < 0) & (np.abs(z_planned[i] - z) <= max_level_m)
            idx, z = i[cand], z[cand]
            if idx.size == 0:
                continue
            Q = P[idx].copy()
            Q[:, 2] = z
            if world is not None:
                free = world.segments_free(np.vstack((P[idx - 1], Q)), np.vstack((Q, P[idx + 1])))
                ok = free[:len(idx)] & free[len(idx):]
                idx, Q = idx[ok], Q[ok]
            P[idx] = Q
            changed += len(idx)
        moved += changed
        if not changed:
            break
    return P, moved


class _Hermite:
    """The Hermite cubic of each span of a polyline (vertices ``P``, chords ``d`` of lengths
    ``L`` and directions ``U``) with end tangents ``t0``, ``t1`` per span."""

    def __init__(self, P, d, L, U, t0, t1):
        self.P, self.d, self.L, self.U, self.t0, self.t1 = P, d, L, U, t0, t1

    def samples(self, span: np.ndarray, j: np.ndarray, k: np.ndarray):
        """(points (K, 3), their distances from their chords (K,)): sample ``j`` of ``k``
        intervals on the cubic of each ``span`` (``u = j / k``, as ``np.linspace`` gives it)."""
        P, L, U = self.P, self.L, self.U
        u = (j * (1.0 / k))[:, None]
        h00, h10 = 2 * u ** 3 - 3 * u ** 2 + 1, u ** 3 - 2 * u ** 2 + u
        h01, h11 = -2 * u ** 3 + 3 * u ** 2, u ** 3 - u ** 2
        Ls = L[span, None]
        q = h00 * P[span] + h10 * (Ls * self.t0[span]) + h01 * P[span + 1] + h11 * (Ls * self.t1[span])
        w = np.clip(np.einsum("ij,ij->i", q - P[span], U[span]) / L[span], 0.0, 1.0)
        return q, np.linalg.norm(q - (P[span] + w[:, None] * self.d[span]), axis=1)


def densify(world, path, spacing: float = 0.25, max_turn_deg: float = 30.0,
            max_offset_m: float = 0.25, max_level_m: float = 0.05) -> tuple[np.ndarray, DensifyInfo]:
    """``path`` (M, 3) with its centimetre-scale vertical reversals levelled
    (:func:`level_reversals`, within ``max_level_m``; 0 keeps them) and resampled every
    ``spacing`` m along rounded spans (see module doc); ``world=None`` skips the collision
    check (only for paths with no world)."""
    P = np.asarray(path, float).reshape(-1, 3)
    if not np.all(np.isfinite(P)):
        raise InputError("path has a non-finite coordinate")
    if not (spacing > 0 and math.isfinite(spacing)):
        raise InputError(f"spacing must be > 0, got {spacing}")
    keep = np.concatenate(([True], np.any(np.diff(P, axis=0) != 0.0, axis=1)))
    P = P[keep]
    info = DensifyInfo(spans=max(len(P) - 1, 0))
    if len(P) < 3:
        info.kept = info.spans
        return P.copy(), info
    P, info.levelled = level_reversals(world, P, max_level_m)
    P = P[np.concatenate(([True], np.any(np.diff(P, axis=0) != 0.0, axis=1)))]
    if len(P) < 3:
        info.kept = max(len(P) - 1, 0)
        return P.copy(), info
    d = np.diff(P, axis=0)
    L = np.linalg.norm(d, axis=1)
    U = d / L[:, None]
    cosang = np.clip(np.einsum("ij,ij->i", U[:-1], U[1:]), -1.0, 1.0)
    gentle = np.concatenate(([False], cosang >= math.cos(math.radians(max_turn_deg)), [False]))
    # unit tangent at each vertex: along the chord of its two neighbours where the vertex is
    # gentle, else none (the span ends straight there)
    tang = np.zeros_like(P)
    c = P[2:] - P[:-2]
    n = np.linalg.norm(c, axis=1)
    tang[1:-1] = c / np.maximum(n, 1e-300)[:, None]
    # every span at once: spans between two sharp vertices, or too short for a sample,
    # stay chords; the others get k - 1 samples of their Hermite cubic (k = ceil(L / spacing))
    k = np.ceil(L / spacing).astype(np.int64)
    cand = (gentle[:-1] | gentle[1:]) & (k >= 2)
    t0 = np.where(gentle[:-1, None], tang[:-1], U)
    t1 = np.where(gentle[1:, None], tang[1:], U)
    hermite = _Hermite(P, d, L, U, t0, t1)
    spans = np.nonzero(cand)[0]
    # a span straying more than max_offset_m from its chord stays a chord: its middle sample
    # first (a long span next to a gentle vertex of a city route strays far), and only the
    # spans that pass that get all their samples computed (the same decision: the largest
    # offset of a span's samples is at least its middle one's)
    mid = k[spans] // 2
    spans = spans[hermite.samples(spans, mid, k[spans])[1] <= max_offset_m]
    n_in = k[spans] - 1  # samples inside each candidate span
    span = np.repeat(spans, n_in)  # the span of each sample
    first = np.cumsum(n_in) - n_in  # where each candidate span's samples start
    j = np.arange(span.size) - np.repeat(first, n_in) + 1  # 1 .. k - 1 within the span
    q, off = hermite.samples(span, j, k[span])
    ok = np.maximum.reduceat(off, first) <= max_offset_m if spans.size else np.zeros(0, bool)
    if world is not None and spans.size and ok.any():
        # one batched exact check of every rounded span's chords: per span P[i] -> q_1 ..
        # q_{k-1} -> P[i + 1]
        good = np.repeat(ok, n_in)
        qs, owner = q[good], span[good]
        firsts = np.r_[True, owner[1:] != owner[:-1]]  # the first sample of its span
        lasts = np.r_[owner[1:] != owner[:-1], True]  # the last
        prev = np.roll(qs, 1, axis=0)
        prev[firsts] = P[owner[firsts]]
        free = world.segments_free(np.vstack((prev, qs[lasts])), np.vstack((qs, P[owner[lasts] + 1])))
        bad = np.unique(np.concatenate((owner, owner[lasts]))[~free])
        ok &= ~np.isin(spans, bad)
        info.not_free = int(len(bad))
    cnt = np.zeros(len(L), np.int64)  # samples kept after each vertex
    cnt[spans[ok]] = n_in[ok]
    info.rounded = int(np.count_nonzero(ok))
    info.kept = len(L) - info.rounded
    # the path: every vertex, and after vertex i the samples of span i where it is rounded
    at = np.arange(len(P)) + np.r_[0, np.cumsum(cnt)]  # each vertex's place in the result
    out = np.empty((len(P) + int(cnt.sum()), 3))
    out[at] = P
    keep = np.repeat(ok, n_in)
    out[at[span[keep]] + j[keep]] = q[keep]
    return out, info
