"""Cubic B-spline smoothing that never cuts a corner into a building.

The raw waypoints are the control points of a clamped cubic B-spline (paper eq. 3,
k = 3), so the curve starts at the start and ends at the goal.  The curve is sampled
``samples_per_span`` times per knot span (knots included) and the samples form the
smoothed polyline, which is what a vehicle would fly and what is collision-checked.

Repair: a cubic span lies in the convex hull of its four control points; repeating a
control point pulls the curve towards it, and a control point repeated three times is
interpolated with straight pieces on either side.  So when a sampled chord enters an
obstacle, the multiplicity of the control points supporting that span is raised (up to
three) and the curve re-sampled.  With every control point tripled the curve is the raw
polyline itself, which is free; if round-off still leaves a chord in collision, the
smoother returns the raw polyline.  A colliding smoothed path is never returned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .metrics import dedupe


@dataclass
class SmoothingInfo:
    repaired: bool = False  # at least one repair round was needed
    rounds: int = 0  # repair rounds used
    raised: int = 0  # control points whose multiplicity was raised
    fallback: bool = False  # the raw polyline was returned

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@njit(cache=True)
def _deboor_clamped_uniform(ctrl, samples_per_span):
    """Sample the clamped uniform cubic B-spline of ``ctrl`` (n >= 4 points) at
    ``samples_per_span`` equal parameter steps per knot span (knots included), by de Boor's
    algorithm.  Written out here (and checked against scipy's BSpline in the tests) so that
    planning does not pay scipy.interpolate's import time."""
    n = ctrl.shape[0]
    k = 3
    spans = n - k
    # knots: k+1 zeros, the interior 1/spans ... (spans-1)/spans, k+1 ones
    t = np.empty(n + k + 1)
    for i in range(k + 1):
        t[i] = 0.0
        t[n + i] = 1.0
    for i in range(1, spans):
        t[k + i] = i / spans
    m = spans * samples_per_span + 1
    out = np.empty((m, 3))
    d = np.empty((k + 1, 3))
    for s in range(m):
        span = min(s // samples_per_span, spans - 1)
        u = (span + (s - span * samples_per_span) / samples_per_span) / spans
        if s == m - 1:
            u = 1.0
        j = span + k  # t[j] <= u < t[j + 1]
        for a in range(k + 1):
            for c in range(3):
                d[a, c] = ctrl[j - k + a, c]
        for r in range(1, k + 1):
            for a in range(k, r - 1, -1):
                i = j - k + a
                den = t[i + k + 1 - r] - t[i]
                alpha = 0.0 if den == 0.0 else (u - t[i]) / den
                for c in range(3):
                    d[a, c] = (1.0 - alpha) * d[a - 1, c] + alpha * d[a, c]
        for c in range(3):
            out[s, c] = d[k, c]
    return out


def _evaluate(ctrl: np.ndarray, samples_per_span: int) -> tuple[np.ndarray, np.ndarray]:
    """Sample the clamped cubic B-spline of ``ctrl``; also return each chord's span."""
    spans = len(ctrl) - 3
    pts = _deboor_clamped_uniform(np.ascontiguousarray(ctrl, np.float64), samples_per_span)
    pts[0] = ctrl[0]
    pts[-1] = ctrl[-1]
    chord_span = np.minimum(np.arange(len(pts) - 1) // samples_per_span, spans - 1)
    return pts, chord_span


def bspline_smooth(world, path, samples_per_span: int = 8, max_rounds: int = 8):
    """Smooth ``path`` (N x 3) in ``world``; returns (smoothed (M x 3), SmoothingInfo)."""
    info = SmoothingInfo()
    raw = dedupe(np.asarray(path, float).reshape(-1, 3))
    if len(raw) < 3:
        return raw.copy(), info
    mult = np.ones(len(raw), np.int64)
    for rnd in range(max_rounds + 1):
        ctrl_idx = np.repeat(np.arange(len(raw)), mult)
        ctrl = raw[ctrl_idx]
        if len(ctrl) < 4:  # a cubic needs four control points: the quadratic case is a line
            ctrl_idx = np.repeat(ctrl_idx, 2)
            ctrl = raw[ctrl_idx]
        pts, chord_span = _evaluate(ctrl, samples_per_span)
        ok = world.segments_free(pts[:-1], pts[1:])
        if ok.all():
            info.rounds = rnd
            return pts, info
        info.repaired = True
        if rnd == max_rounds:
            break
        bad_spans = np.unique(chord_span[~ok])
        support = np.unique(ctrl_idx[(bad_spans[:, None] + np.arange(4)[None, :]).ravel()])
        room = support[mult[support] < 3]
        if room.size == 0:
            break  # already the polyline there: only round-off is left
        mult[room] += 1
        info.raised += int(room.size)
    info.rounds = max_rounds
    info.fallback = True
    return raw.copy(), info
