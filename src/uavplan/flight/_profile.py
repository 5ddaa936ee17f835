"""Speed-profile kernels of the time parametrisation (one reason to change: the profile pass).

``forward_backward`` is the classical two-pass speed profile over arc length (as in TOPP and
CNC feed-rate planning): the forward pass accelerates as hard as the tangential budget allows,
the backward pass brakes in time for every cap ahead.  The tangential budget shares the
acceleration norm with the lateral acceleration of the turn, ``sqrt(a_t^2 + (v^2 kappa)^2) <=
a_max``, so a vehicle in a turn has less left to speed up or brake with.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def forward_backward(ds, cap, kmax, a_max):
    """Speeds at the ``n + 1`` nodes of a grid with ``n`` interval lengths ``ds``: at most
    ``cap`` (rest at both ends), tangential acceleration within the budget left by
    ``v^2 * kmax`` (``kmax[i]``: the larger curvature of the interval's two nodes; the budget
    is taken at the speed a step leaves and, where tighter, at the speed it reaches).
    Works in ``u = v^2`` (``u`` is linear in ``s`` at constant acceleration)."""
    n1 = cap.shape[0]
    u = np.empty(n1)
    a2 = a_max * a_max
    u[0] = 0.0
    for i in range(n1 - 1):
        c2 = cap[i + 1] * cap[i + 1]
        k = kmax[i]
        if k == 0.0:  # straight: the whole budget
            w = u[i] + 2.0 * a_max * ds[i]
        else:
            lat = u[i] * k
            bud = a2 - lat * lat
            at = np.sqrt(bud) if bud > 0.0 else 0.0
            w = u[i] + 2.0 * at * ds[i]
            lat = (w if w < c2 else c2) * k  # ... and at the speed reached
            bud2 = a2 - lat * lat
            if bud2 < bud:
                at2 = np.sqrt(bud2) if bud2 > 0.0 else 0.0
                w = u[i] + 2.0 * at2 * ds[i]
        u[i + 1] = w if w < c2 else c2
    u[n1 - 1] = 0.0
    for i in range(n1 - 2, -1, -1):
        k = kmax[i]
        if k == 0.0:
            w = u[i + 1] + 2.0 * a_max * ds[i]
        else:
            lat = u[i + 1] * k
            bud = a2 - lat * lat
            at = np.sqrt(bud) if bud > 0.0 else 0.0
            w = u[i + 1] + 2.0 * at * ds[i]
            lat = (w if w < u[i] else u[i]) * k
            bud2 = a2 - lat * lat
            if bud2 < bud:
                at2 = np.sqrt(bud2) if bud2 > 0.0 else 0.0
                w = u[i + 1] + 2.0 * at2 * ds[i]
        if w < u[i]:
            u[i] = w
    u[0] = 0.0
    return np.sqrt(u)


@njit(cache=True)
def _pos_at(s, v, t, acc, x):
    """Arc length of the unfiltered profile at time ``x`` (binary search)."""
    n = acc.shape[0]
    if x <= 0.0:
        return 0.0
    if x >= t[n]:
        return s[n]
    i = np.searchsorted(t, x, side="right") - 1
    if i < 0:
        i = 0
    if i > n - 1:
        i = n - 1
    y = x - t[i]
    if y > t[i + 1] - t[i]:
        y = t[i + 1] - t[i]
    out = s[i] + v[i] * y + 0.5 * acc[i] * y * y
    return min(max(out, 0.0), s[n])


@njit(cache=True)
def lower_where_exceeded(f, s, v, t, acc, r, order, tau0, dt, window, tol, step, power):
    """For each sample stencil with ``r > 1 + tol`` (``order``: the difference it comes from,
    0 for a cap on the filtered speed), lower ``f`` to ``step / r`` (``step / sqrt(r)`` for an
    acceleration: it goes with the speed squared; at most a factor 3) over the nodes the
    filter window of the stencil covered (``window[k]``: the width the sample ``k`` at time
    ``tau0 + k dt`` was filtered with).  Returns the number of such stencils."""
    n = r.shape[0]
    n_samples = n + order
    count = 0
    for k in range(n):
        if r[k] <= 1.0 + tol:
            continue
        count += 1
        k0 = k - 1 if k >= 1 else 0
        k1 = k + order + 1
        if k1 > n_samples - 1:
            k1 = n_samples - 1
        lo = _pos_at(s, v, t, acc, tau0 + k0 * dt - 0.5 * window[k0])
        hi = _pos_at(s, v, t, acc, tau0 + k1 * dt + 0.5 * window[k1])
        fac = step / r[k] ** power
        if fac < 0.3:
            fac = 0.3  # stretches found at the old speeds are wide
        i0 = np.searchsorted(s, lo, side="left")
        i1 = np.searchsorted(s, hi, side="right")
        if i1 <= i0:  # a stretch between two nodes (a coarse grid): both nodes around it
            i0 = max(i1 - 1, 0)
            i1 = min(i0 + 2, s.shape[0])
        for i in range(i0, i1):
            if fac < f[i]:
                f[i] = fac
    return count


@njit(cache=True)
def plateaus(s, v, cap, T, T_dip):
    """Give every speed peak and every dip a plateau lasting at least ``T`` (in place on ``cap``).

    A box filter of width ``T = a_max / j_max`` turns a profile whose acceleration only
    steps between 0 and +-a_max into a jerk-limited one; a peak (+a_max straight to -a_max)
    or a dip (-a_max to +a_max) would need twice the window.  Cutting a peak to the level
    ``c`` where the profile spends ``T`` above it (``length >= c T``) is what the
    time-optimal jerk-limited profile of a short leg does (accelerate, cruise ``a/j``, brake).
    A dip is held for ``T_dip`` (``T`` plus the span of the finite-difference stencil, so
    that a kink of the polyline at the dip is passed at exactly the dip's speed).
    Returns the number of caps lowered."""
    n = v.shape[0]
    changed = 0
    for i in range(1, n - 1):
        if v[i] > v[i - 1] and v[i] >= v[i + 1] and v[i] > 0.0:  # a peak (left edge of a plateau)
            r = i
            while r + 1 < n - 1 and v[r + 1] == v[i]:
                r += 1
            if r + 1 < n and v[r + 1] == v[i]:
                continue
            lo, hi = i, r
            while True:
                c = min(v[lo], v[hi])
                if s[hi] - s[lo] >= c * T or (lo == 0 and hi == n - 1):
                    break
                left = v[lo - 1] if lo > 0 else -1.0
                right = v[hi + 1] if hi < n - 1 else -1.0
                if left >= right:
                    lo -= 1
                else:
                    hi += 1
            c = min(v[lo], v[hi])
            if lo == i and hi == r:
                continue  # already a long enough plateau
            for k in range(lo, hi + 1):
                if cap[k] > c:
                    cap[k] = c
                    changed += 1
        elif v[i] < v[i - 1] and v[i] <= v[i + 1] and v[i] > 0.0:  # a dip: hold its speed for T
            half = 0.5 * v[i] * T_dip * (1.0 + 1e-9)
            k = i - 1
            while k >= 0 and s[i] - s[k] <= half:
                if cap[k] > v[i]:
                    cap[k] = v[i]
                    changed += 1
                k -= 1
            k = i + 1
            while k < n and s[k] - s[i] <= half:
                if cap[k] > v[i]:
                    cap[k] = v[i]
                    changed += 1
                k += 1
    return changed


def warmup() -> None:
    """Compile (or load) the kernels once, outside any timed region."""
    forward_backward(np.ones(2), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.5]), 1.0)
    lower_where_exceeded(np.ones(3), np.arange(3.0), np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 2.0]),
                         np.array([1.0, -1.0]), np.array([1.0, 2.0]), 1, -0.25, 0.1, np.full(3, 0.5), 0.002, 0.995, 0.5)
    plateaus(np.arange(3.0), np.array([0.0, 1.0, 0.0]), np.ones(3), 0.5, 0.9)
