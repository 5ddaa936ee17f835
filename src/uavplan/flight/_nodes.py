"""Grid kernels of the time parametrisation (one reason to change: where the speed profile is
evaluated along the path and what caps it there).

``grid`` lays the arc-length nodes: every vertex of the polyline, a regular spacing of
about ``h`` (at most ``1.5 h``) within each segment (on a long one only near its ends, about
``coarse`` between) and the ``extra`` arc lengths (around the slow kinks), merged in order.
``node_caps`` gives each node its speed cap (horizontal speed, climb and descent from the
direction of its segment, both segments' at a vertex; the turn ``v^2 kappa`` within a share
of the acceleration norm; the kink caps at their vertices) and its curvature ``kappa``
(the turning, ``2 sin(theta/2)`` per vertex, within a window of ``span`` metres around the
node, over ``span``).  Both O(nodes + vertices), sorted walks with no search.
"""

from __future__ import annotations

import numpy as np
from numba import njit




@njit(cache=True)
def _intervals(L, h, near, coarse, long, alone):
    """Intervals of a segment of length ``L``: of at most ``1.5 h`` (a short segment: one;
    ``alone``: at least two), or, where the segment is longer than ``long`` and ``2 near +
    coarse``, of that size within ``near`` of either end and of at most ``1.5 coarse``
    between."""
    if coarse > h and L > long and L > 2.0 * near + coarse:
        kn = max(int(np.ceil(near / h - 0.5)), 1)
        return kn, max(int(np.ceil((L - 2.0 * near) / coarse - 0.5)), 1), kn
    k = max(int(np.ceil(L / h - 0.5)), 1)
    if alone and k < 2:
        k = 2  # at least two intervals: rest, move, rest
    return k, 0, 0


@njit(cache=True)
def grid(S, L, h, extra, near=0.0, coarse=0.0, long=0.0, steady=None):
    """(s, seg, vertex): node arc lengths, the segment each node's interval lies on, and
    whether the node is a vertex.  ``extra``: sorted arc lengths within [0, S[-1]].
    ``coarse`` > ``h``: a segment (where ``steady``, per segment, is true; None: every one)
    longer than ``long`` and ``2 near + coarse`` has its nodes
    ``h`` apart only within ``near`` of its ends (where a curvature window or a kink at a
    vertex reaches) and about ``coarse`` apart between (along a straight segment long enough
    to reach its cruise the profile, linear in ``v^2`` between nodes, needs no finer grid;
    a shorter one may peak anywhere, and the peak's plateau needs the fine grid)."""
    m = L.shape[0]
    ka = np.empty(m, np.int64)
    kb = np.empty(m, np.int64)
    kc = np.empty(m, np.int64)
    total = 0
    for j in range(m):
        c = coarse if steady is None or steady[j] else 0.0
        ka[j], kb[j], kc[j] = _intervals(L[j], h, near, c, long, m == 1)
        total += ka[j] + kb[j] + kc[j]
    x_all = np.empty(total)
    q = 0
    for j in range(m):
        if kb[j] == 0:
            for i in range(ka[j]):
                x_all[q] = S[j] + (i / ka[j]) * L[j]
                q += 1
        else:
            for i in range(ka[j]):
                x_all[q] = S[j] + (i / ka[j]) * near
                q += 1
            a, b = S[j] + near, S[j + 1] - near
            for i in range(kb[j]):
                x_all[q] = a + (i / kb[j]) * (b - a)
                q += 1
            for i in range(kc[j]):
                x_all[q] = b + (i / kc[j]) * near
                q += 1
    ne = extra.shape[0]
    cap_n = total + 1 + ne
    s = np.empty(cap_n)
    n = 0
    e = 0
    for q in range(total):
        x = x_all[q]
        while e < ne and extra[e] < x:
            if n == 0 or extra[e] > s[n - 1]:
                s[n] = extra[e]
                n += 1
            e += 1
        if n == 0 or x > s[n - 1]:
            s[n] = x
            n += 1
    while e < ne:
        if extra[e] > s[n - 1] and extra[e] < S[m]:
            s[n] = extra[e]
            n += 1
        e += 1
    if S[m] > s[n - 1]:
        s[n] = S[m]
        n += 1
    s = s[:n].copy()
    seg = np.empty(n, np.int64)
    vertex = np.zeros(n, np.bool_)
    j = 0
    for i in range(n):
        while j + 1 < m and S[j + 1] <= s[i]:
            j += 1
        seg[i] = j
        vertex[i] = s[i] == S[j] or s[i] == S[m]
    return s, seg, vertex


@njit(cache=True)
def node_caps(S, U, s, seg, vertex, kink, chord, v_max, climb_max, descent_max, a_turn, span):
    """(cap, kappa) at the nodes.  ``kink``: per vertex, the cap of an isolated kink (inf
    elsewhere); ``chord``: per interior vertex (1..m-1), its turning ``2 sin(theta/2)``;
    ``a_turn``: the share of the acceleration norm the turn may take."""
    m = U.shape[0]
    n = s.shape[0]
    dcap = np.empty(m)
    for j in range(m):
        hz = np.sqrt(U[j, 0] * U[j, 0] + U[j, 1] * U[j, 1])
        uz = U[j, 2]
        c = np.inf
        if hz > 1e-12:
            c = v_max / hz
        if uz > 1e-12 and climb_max / uz < c:
            c = climb_max / uz
        if uz < -1e-12 and descent_max / -uz < c:
            c = descent_max / -uz
        dcap[j] = c
    # cumulative turning of the interior vertices, isolated kinks excluded (passed slowly)
    cum = np.zeros(m)  # cum[k] = turning of vertices 1..k
    for v in range(1, m):
        c = 0.0 if np.isfinite(kink[v]) else chord[v - 1]
        cum[v] = cum[v - 1] + c
    cap = np.empty(n)
    kappa = np.zeros(n)
    lo = 1  # first interior vertex with S >= s - span/2
    hi = 1  # first interior vertex with S > s + span/2
    half = 0.5 * span
    for i in range(n):
        j = seg[i]
        c = dcap[j]
        if vertex[i] and 0 < i < n - 1 and j > 0 and dcap[j - 1] < c:
            c = dcap[j - 1]
        if m >= 2:
            while lo < m and S[lo] < s[i] - half:
                lo += 1
            while hi < m and S[hi] <= s[i] + half:
                hi += 1
            kap = (cum[hi - 1] - cum[lo - 1]) / span if hi > lo else 0.0
            kappa[i] = kap
            if kap > 0.0:
                t = np.sqrt(a_turn / kap)
                if t < c:
                    c = t
        if vertex[i]:
            vk = kink[m] if i == n - 1 else kink[j]
            if vk < c:
                c = vk
        cap[i] = c
    return cap, kappa


@njit(cache=True)
def fine_turn_caps(S, s, kink, chord, spans, floors, a_turn, jerk_turn):
    """Turn caps seen at shorter scales: at a low speed the finite-difference stencil spans
    less than the curvature window, and a tight turn inside it is not averaged away.  For
    each window ``spans[k]``, the curvature ``kappa_k`` (turning within the window over its
    length) caps the speed at ``sqrt(a_turn / kappa_k)`` and ``(jerk_turn / kappa_k^2)^(1/3)``
    (the rotation of the lateral acceleration), but never below ``floors[k]``: below that
    speed the stencil is shorter still, and the next smaller window speaks for it."""
    m = S.shape[0] - 1
    n = s.shape[0]
    out = np.full(n, np.inf)
    if m < 2:
        return out
    cum = np.zeros(m)
    for v in range(1, m):
        c = 0.0 if np.isfinite(kink[v]) else chord[v - 1]
        cum[v] = cum[v - 1] + c
    for k in range(spans.shape[0]):
        span = spans[k]
        half = 0.5 * span
        lo = 1
        hi = 1
        for i in range(n):
            while lo < m and S[lo] < s[i] - half:
                lo += 1
            while hi < m and S[hi] <= s[i] + half:
                hi += 1
            kap = (cum[hi - 1] - cum[lo - 1]) / span
            if kap <= 0.0:
                continue
            c = np.sqrt(a_turn / kap)
            cj = np.cbrt(jerk_turn / (kap * kap))
            if cj < c:
                c = cj
            if c < floors[k]:
                c = floors[k]
            if c < out[i]:
                out[i] = c
    return out


def warmup() -> None:
    """Compile (or load) the kernels once, outside any timed region."""
    S = np.array([0.0, 1.0, 2.0])
    L = np.array([1.0, 1.0])
    U = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    s, seg, vertex = grid(S, L, 0.5, np.array([0.9, 1.1]))
    # as the parametrisation calls it: every argument given, ``steady`` None or per segment
    grid(S, L, 0.5, np.array([0.9, 1.1]), 0.25, 0.6, 0.1, None)
    grid(S, L, 0.5, np.array([0.9, 1.1]), 0.25, 0.6, 0.1, np.ones(2, np.bool_))
    node_caps(S, U, s, seg, vertex, np.full(3, np.inf), np.array([1.4]), 1.0, 1.0, 1.0, 1.0, 1.0)
    fine_turn_caps(S, s, np.full(3, np.inf), np.array([1.4]), np.array([0.5]), np.array([1.0]), 1.0, 1.0)
