"""Time parametrisation: the path flown in time within the vehicle's limits (SPEC section 7).

``time_parametrize(path, vehicle)`` keeps the geometry: every sample lies on the given
polyline (linear interpolation in arc length ``s``), so the trajectory is as collision-free as
the path.  With ``round_m`` the samples lie on its rounded curve instead (:mod:`._rounding`,
exact at every sample; the caps below are computed on the curve's samples at its own
arc-length parameter, only its corners being kinks), checked by the caller or by ``free``.
Only the timing ``s(t)`` is chosen:

1. caps on the speed along the path at every node of a fine arc-length grid
   (:mod:`._nodes`; coarse along the middle of a straight segment long enough for two full
   speed-ups, where the caps are constant and the profile, linear in ``v^2`` between
   nodes, needs no finer grid): horizontal speed, climb and descent rate (from the segment's
   direction), the turn (``v^2 kappa`` within a share of the acceleration norm; ``kappa`` is
   the turning of the polyline's vertices within a window as long as the finite-difference
   stencil at top speed, over its length, and again within shorter windows for the slow,
   tight turns that a long window averages away), the jerk of following the curve at
   constant speed (``v^3 sqrt(kappa'^2 + kappa^4)``), isolated kinks, and an optional
   ``speed_cap`` callable (ground speed);
2. the forward-backward pass (:mod:`._profile`) gives the fastest speed profile under those
   caps with the tangential acceleration budget left by the turn, from rest to rest;
3. the jerk limit: the arc length of that profile is averaged in time over a window ``T``
   (a moving-average, i.e. box, filter).  The filtered tangential jerk is ``(a(t+T/2) -
   a(t-T/2)) / T``, so ``T`` is the shortest window with ``|a(t+T) - a(t)| <= j_max T``
   everywhere; on a straight leg this turns the trapezoidal profile into the classical
   seven-phase jerk-limited S-curve with exactly its duration;
4. the result is sampled at the fixed ``dt`` (:mod:`._sampling`: one sorted walk over the
   nodes, no search) and checked by finite differences of the sample positions (speed,
   climb, descent, acceleration norm, jerk norm).  Where a limit is exceeded -- a turn's
   lateral acceleration mixed in by the filter, or a polyline kink seen at the resolution
   ``dt`` -- the caps of the stretch of path involved are lowered and the profile
   recomputed; if a dozen rounds do not clear every excess the whole trajectory is slowed
   uniformly (by ``c``: speeds divide by ``c``, the accelerations and jerks of smooth motion
   by ``c^2`` and ``c^3``, a kink's by ``c``; tried in that order), so the limits always hold.

Every step is a numba kernel, O(nodes + samples); :func:`warmup` compiles (or loads) them
all, and the library calls it before any timed region that flies a path.

A polyline corner has infinite curvature: the trajectory slows to a near stop there (the
finite-difference jerk of a kink of angle ``theta`` passed at speed ``v`` is about
``2 v sin(theta/2) / dt^2``).  A smoothed path (B-spline samples or the post-processor's
arcs) has small turns at every vertex and is flown at speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..checks import is_finite_number
from ..errors import InputError
from . import _nodes, _profile, _rounding, _sampling
from .vehicle import Vehicle, load_vehicle


class TrajectoryLimitError(RuntimeError):
    """The profile could not be brought within the limits (a degenerate geometry): the
    caller reports a failed flight, never a trajectory that breaks a limit."""


TRAJECTORY_FORMAT = "uavplan.trajectory/1"
CSV_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "lat", "lon", "alt")

#: samples a trajectory holds at most (at 10 Hz, 55 hours of flight): a longer one is refused
#: before its arrays are made (a 1e8 m path took 11 GB and went on growing)
MAX_SAMPLES = 2_000_000
_GRID_M = 0.2  # finest arc-length grid spacing (coarser on very long paths, at most ~_MAX_NODES)
_MAX_NODES = 12000
_COARSE_M = 2.0  # node spacing along the straight middle of a long segment (module doc step 1)
_TIGHTEN_ROUNDS = 16
_TURN_SHARE = 0.95  # of the acceleration norm, for the turn's v^2 kappa (the rest: speeding up)
_JERK_SHARE = 0.8  # of the jerk limit, for following the curve's changes at constant speed
_FINE_SPANS = (0.125, 0.25, 0.5)  # shorter curvature windows (shares of the main one) for slow turns
_MARGIN = 0.98  # kink caps: a little below the exact limit
_STEP = 0.995  # caps lowered a little below what would just clear an excess
_WINDOW_BISECTIONS = 7  # each jerk window to 1/128 of its bracket
_CRUISE_ACCEL = 1e-6  # m/s^2: a stretch this steady is a cruise, where the filters may switch
_SCALINGS = 12  # last-resort rounds (uniform slowing), after the tightening rounds
_GENTLE_SCALINGS = 3
# caps lowered for a jerk excess by ``r ** -power``: the jerk of following a curve goes with
# v^3, a kink's seen at the resolution dt with v; the later rounds assume the worse
_JERK_POWERS = (1 / 3, 1 / 3, 1 / 3, 0.5, 0.5, 0.5, 1.0)
# the split of jerk excesses (along the path: a longer window; across: slower) in the first
# rounds only, the later ones lower the speed for the whole excess; the share of the jerk
# limit left to the speed changes never below _MIN_BUDGET (windows at most ~3x longer)
_SPLIT_ROUNDS = 5
_MIN_BUDGET = 0.6
_ROUND_DIPS = (0.25, 0.0)  # the window where a sample chord was blocked: a quarter, then the polyline
_TOL = 0.002  # relative slack of the internal check (0.2 %; the goal is no excess beyond 1 %)


@dataclass
class Trajectory:
    """A path in time: samples at a common fixed ``dt`` (``t[k] = k * dt``), rest to rest."""

    t: np.ndarray  # (N,)
    p: np.ndarray  # (N, 3) positions on the path
    v: np.ndarray  # (N, 3) velocity (central differences of p; zero at both ends)
    a: np.ndarray  # (N, 3) acceleration (second differences of p; zero at both ends)
    vehicle: Vehicle
    metrics: dict
    wind: Any = None  # a wind object (issue 14) or None
    s: np.ndarray | None = None  # (N,) arc length along the path of each sample
    # (M, 3) the flown geometry: the polyline, or the rounded curve (every ~0.2 m where it bends)
    path: np.ndarray | None = None
    info: dict = field(default_factory=dict)  # how the profile was found (rounds, filter, scaling)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def __len__(self):
        return len(self.t)

    def __repr__(self):
        return (f"Trajectory({len(self.t)} samples, {self.duration:.2f} s, "
                f"max {self.metrics.get('max_speed_ms', 0.0):.2f} m/s, vehicle {self.vehicle.name})")

    def position_at(self, t) -> np.ndarray:
        """Position at time(s) ``t`` (linear between samples; held at rest outside)."""
        tt = np.asarray(t, float)
        out = np.stack([np.interp(tt, self.t, self.p[:, c]) for c in range(3)], axis=-1)
        return out

    def velocity_at(self, t) -> np.ndarray:
        tt = np.asarray(t, float)
        return np.stack([np.interp(tt, self.t, self.v[:, c]) for c in range(3)], axis=-1)

    def to_dict(self) -> dict:
        wind = self.wind
        if wind is not None and hasattr(wind, "to_dict"):
            wind = wind.to_dict()
        elif wind is not None and not isinstance(wind, (str, dict)):
            wind = str(wind)
        return {
            "format": TRAJECTORY_FORMAT,
            "vehicle": self.vehicle.to_dict(),
            "wind": wind,
            "dt": self.dt,
            "samples": {"t": self.t.tolist(), "p": self.p.tolist(), "v": self.v.tolist(),
                        "a": self.a.tolist()},
            "metrics": self.metrics,
        }

    def csv_text(self, frame=None) -> str:
        """SPEC section 7 CSV.  ``frame``: anything with ``to_geo((N, 3)) -> (N, 3) lat, lon, alt``
        (e.g. :class:`uavplan.world.frame.LocalFrame`) fills lat/lon/alt; without it they are empty."""
        geo = None if frame is None else np.asarray(frame.to_geo(self.p), float)
        lines = [",".join(CSV_COLUMNS)]
        for k in range(len(self.t)):
            row = [f"{self.t[k]:.4f}"] + [f"{x:.4f}" for x in self.p[k]] + [f"{x:.4f}" for x in self.v[k]] \
                + [f"{x:.4f}" for x in self.a[k]]
            row += ["", "", ""] if geo is None else [f"{geo[k, 0]:.8f}", f"{geo[k, 1]:.8f}", f"{geo[k, 2]:.3f}"]
            lines.append(",".join(row))
        return "\n".join(lines) + "\n"

    def save(self, path, frame=None) -> None:
        """``.json`` -> uavplan.trajectory/1, ``.csv`` -> SPEC section 7 columns (``frame``: see
        :meth:`csv_text`)."""
        from .._io import atomic_write_text, write_json

        ps = str(path).lower()
        if ps.endswith(".json"):
            write_json(path, self.to_dict())
        elif ps.endswith(".csv"):
            atomic_write_text(path, self.csv_text(frame))
        else:
            raise InputError(f"{path}: a trajectory is written as .json or .csv")


# --------------------------------------------------------------------------- geometry

class _Geometry:
    """The polyline with its arc length: vertex ``S``, segment lengths ``L``, unit tangents ``U``."""

    def __init__(self, P: np.ndarray, S: np.ndarray | None = None):
        """``S``: the vertices' arc lengths when they are not the chords' (the samples of a
        rounded curve at its own arc-length parameter)."""
        self.P = P
        d = np.diff(P, axis=0)
        chord = np.linalg.norm(d, axis=1)
        self.U = d / chord[:, None]
        self.S = np.concatenate(([0.0], np.cumsum(chord))) if S is None else S
        self.L = np.diff(self.S) if S is not None else chord
        self.length = float(self.S[-1])

    def at(self, s: np.ndarray) -> np.ndarray:
        """Points at arc lengths ``s`` (each on its segment, ends exact)."""
        j = np.clip(np.searchsorted(self.S, s, side="right") - 1, 0, len(self.L) - 1)
        w = np.clip((s - self.S[j]) / self.L[j], 0.0, 1.0)
        out = self.P[j] + w[:, None] * (self.P[j + 1] - self.P[j])
        out[s <= 0.0] = self.P[0]
        out[s >= self.length] = self.P[-1]
        return out


def _kink_nodes(g: _Geometry, kink: np.ndarray, hold: float) -> np.ndarray:
    """Arc lengths around each capped kink where its slow plateau ends and the profile leaves
    it (the regular grid is too coarse for a plateau of a few centimetres)."""
    idx = np.nonzero(np.isfinite(kink))[0]
    if idx.size == 0:
        return np.zeros(0)
    half = 0.5 * kink[idx] * hold
    room = 0.45 * np.minimum(g.L[idx - 1], g.L[idx])
    offs = np.minimum(half[:, None] * np.array([1.0, 1.01, 1.5, 2.5, 4.0, 7.0, 12.0, 20.0])[None], room[:, None])
    sv = g.S[idx][:, None]
    return np.concatenate(((sv - offs).ravel(), (sv + offs).ravel()))


def _chords(g: _Geometry) -> np.ndarray:
    """Per interior vertex (1..m-1): its turning chord ``2 sin(theta/2)``."""
    if len(g.L) < 2:
        return np.zeros(0)
    c = np.clip(np.einsum("ij,ij->i", g.U[:-1], g.U[1:]), -1.0, 1.0)
    return np.sqrt(np.maximum(2.0 - 2.0 * c, 0.0))


def _kink_caps(g: _Geometry, veh: Vehicle, dt: float, chord: np.ndarray) -> np.ndarray:
    """Per vertex: the speed at which an isolated kink stays within the limits at the
    resolution ``dt``.  Passing a kink of turning chord ``c = 2 sin(theta/2)`` at speed ``v``
    changes the velocity by ``v c`` within one sample step: the finite-difference acceleration
    is at most ``v c / dt`` and the jerk ``v c / dt^2``.  A kink counts as isolated when both
    its segments are longer than the jerk stencil (3 steps) at that speed; closer kinks are
    the samples of a curve and go by their curvature."""
    cap = np.full(len(g.P), np.inf)
    if len(g.L) < 2:
        return cap
    lim = veh.max_accel_ms2 * dt
    if math.isfinite(veh.max_jerk_ms3):
        lim = min(lim, veh.max_jerk_ms3 * dt * dt)
    with np.errstate(divide="ignore"):
        vk = _MARGIN * lim / chord
    isolated = np.minimum(g.L[:-1], g.L[1:]) >= 3.0 * vk * dt
    cap[1:-1] = np.where(isolated, vk, np.inf)
    return cap


def _curve_jerk_caps(s: np.ndarray, kappa: np.ndarray, j_max: float, d: float) -> np.ndarray:
    """Speed caps from the jerk of following the curve at constant speed: ``v^3 sqrt(kappa'^2
    + kappa^4)`` (the change of the turn's lateral acceleration and its rotation), with
    ``kappa'`` the change of the windowed curvature over ``2 d`` metres."""
    dk = (np.interp(s + d, s, kappa) - np.interp(s - d, s, kappa)) / (2.0 * d)
    q = np.sqrt(dk * dk + kappa ** 4)
    with np.errstate(divide="ignore", over="ignore"):
        return np.where(q > 0, np.cbrt(j_max / np.maximum(q, 1e-300)), np.inf)


def _node_tangents(g: _Geometry, seg: np.ndarray, vertex: np.ndarray) -> np.ndarray:
    u = g.U[seg].copy()
    inner = np.nonzero(vertex & (seg > 0))[0]
    inner = inner[inner < len(seg) - 1]
    if inner.size:
        b = g.U[seg[inner] - 1] + g.U[seg[inner]]
        n = np.linalg.norm(b, axis=1)
        ok = n > 1e-9
        u[inner[ok]] = b[ok] / n[ok, None]
    return u


# --------------------------------------------------------------------------- checks

def _check_path(path) -> np.ndarray:
    try:
        P = np.asarray(path, dtype=float)
    except (TypeError, ValueError):
        raise InputError("path must be an (M, 3) array of numbers") from None
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0:
        raise InputError(f"path must be an (M, 3) array with M >= 1, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise InputError("path has a non-finite coordinate")
    keep = np.concatenate(([True], np.any(np.diff(P, axis=0) != 0.0, axis=1)))
    return np.ascontiguousarray(P[keep])


def _check_dt(dt) -> float:
    if not (is_finite_number(dt) and 1e-3 <= dt <= 10.0):
        raise InputError(f"dt must be a number of seconds between 0.001 and 10, got {dt!r}")
    return float(dt)


def _user_caps(speed_cap: Callable, pts: np.ndarray, tang: np.ndarray) -> np.ndarray:
    c = np.asarray(speed_cap(pts, tang), dtype=float).reshape(-1)
    if c.shape != (len(pts),):
        raise InputError(f"speed_cap returned {c.shape[0]} values for {len(pts)} points")
    if not np.all(np.isfinite(c) | (c == np.inf)) or np.any(c <= 0.0) or np.any(np.isnan(c)):
        raise InputError("speed_cap must return positive speeds (the path cannot be flown where it is <= 0)")
    return c


# --------------------------------------------------------------------------- the front door

def path_metrics(p: np.ndarray) -> dict:
    dz = np.diff(p[:, 2])
    return {"climb_m": float(dz[dz > 0].sum()), "descent_m": float(-dz[dz < 0].sum())}


def _finish(g, P, s_samp, p, dt, veh, info, wind=None) -> Trajectory:
    p = np.repeat(P[:1], len(s_samp), axis=0) if p is None else p
    p[0], p[-1] = P[0], P[-1]
    n = len(p)
    t = np.arange(n) * dt
    v = np.zeros_like(p)
    a = np.zeros_like(p)
    if n >= 3:
        v[1:-1] = (p[2:] - p[:-2]) / (2.0 * dt)
        a[1:-1] = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / dt ** 2
    speed = np.linalg.norm(v, axis=1)
    metrics = {
        "flight_time_s": float(t[-1]),
        "length_m": float(g.length) if g is not None else 0.0,
        "max_speed_ms": float(speed.max()) if n else 0.0,
        "mean_speed_ms": float(g.length / t[-1]) if g is not None and t[-1] > 0 else 0.0,
        "max_accel_ms2": float(np.linalg.norm(a, axis=1).max()) if n else 0.0,
        "max_climb_ms": float(max(v[:, 2].max(), 0.0)) if n else 0.0,
        "max_descent_ms": float(max(-v[:, 2].min(), 0.0)) if n else 0.0,
        **path_metrics(P),
    }
    return Trajectory(t, p, v, a, veh, metrics, wind=wind, s=s_samp, path=P, info=info)


def _split_jerk(p: np.ndarray, dt: float, r3: np.ndarray, J: float):
    """(for the caps, for the filter): the jerk excesses split by their cause.  At a stencil
    whose finite-difference jerk exceeds the limit, the part along the path comes from the
    speed changes (the filter's window: widen it, through the tangential budget) and the part
    across from following the curve (``v^3``: lower the speed).  The part across may take
    ``_JERK_SHARE`` of the limit; the part along what is left of the norm."""
    bad = np.nonzero(r3 > 1.0 + _TOL)[0]
    if bad.size == 0 or not math.isfinite(J):
        return r3, None
    j = (p[bad + 3] - 3.0 * p[bad + 2] + 3.0 * p[bad + 1] - p[bad]) / dt ** 3
    u = p[bad + 2] - p[bad + 1]
    nu = np.linalg.norm(u, axis=1)
    u = np.where(nu[:, None] > 0, u / np.maximum(nu, 1e-300)[:, None], 0.0)
    jt = np.abs(np.einsum("ij,ij->i", j, u))
    jn = np.sqrt(np.maximum(np.einsum("ij,ij->i", j, j) - jt * jt, 0.0))
    across = jn / (_JERK_SHARE * J)
    along_room = np.sqrt(np.maximum(1.0 - np.minimum(jn / J, _JERK_SHARE) ** 2, 0.0)) * J
    along = jt / np.maximum(along_room, 1e-12)
    rc = np.zeros_like(r3)
    rb = np.zeros_like(r3)
    rc[bad] = np.where(across > 1.0, across, 0.0)
    rb[bad] = np.where(along > 1.0, along, 0.0)
    return rc, rb


def time_parametrize(path, vehicle=None, *, dt: float = 0.1,
                     speed_cap: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                     round_m: float = 0.0, free: Callable | None = None) -> Trajectory:
    """The polyline ``path`` (M, 3) flown from rest to rest within ``vehicle``'s limits.

    ``vehicle``: a :class:`Vehicle`, a built-in name, a vehicle file or ``None`` (the default).
    ``speed_cap(points (K, 3), unit_tangents (K, 3)) -> (K,)``: an extra limit on the ground
    speed along the path (e.g. the airspeed limit in wind); one whose attribute
    ``height_only`` is true promises that for a given direction it depends on the height
    alone (a wind that varies with height only), so that it is constant along a level
    straight segment.

    ``round_m`` = 0: the samples every ``dt`` seconds lie on the polyline.  ``round_m`` > 0:
    on its rounded curve (:mod:`._rounding`: C2 between the corners sharper than 30 deg,
    within about ``round_m / 3`` of the polyline), so that the limits hold between the samples
    too and the flight time no longer depends on ``dt``.  ``free(a (K, 3), b (K, 3)) -> (K,)
    bool`` (a world's ``segments_free``): the chords between consecutive samples are checked
    with it, and each stretch with blocked chords (and ``round_m`` either side) is flown again
    with a quarter of the window, then as the polyline, the window changing over
    ``_rounding.RAMP_M`` so that the curve stays C2; ``info["round_reduced"]`` counts those
    stretches and ``info["round_blocked"]`` the chords still blocked after that (0 unless the
    polyline itself is cut at the sample resolution).
    Without ``free`` the caller checks the samples.  Limits hold by finite differences of the
    samples (see the module doc).  Bad input raises :class:`uavplan.InputError`.
    """
    veh = load_vehicle(vehicle)
    dt = _check_dt(dt)
    P = _check_path(path)
    if not (is_finite_number(round_m) and 0.0 <= round_m <= 1e3):
        raise InputError(f"round_m must be a number of metres between 0 and 1000, got {round_m!r}")
    if len(P) == 1:
        return _finish(None, P, np.zeros(1), None, dt, veh, {"rounds": 0, "filter_s": 0.0, "pieces": 1, "time_scale": 1.0})
    if not (round_m > 0.0 and len(P) >= 3):
        tr = _parametrize(_Geometry(P), None, veh, dt, speed_cap)
        if free is not None:
            tr.info["round_blocked"] = _blocked(free, tr.p).size
        return tr
    S = _Geometry(P).S
    dips = []
    h = max(_GRID_M, float(S[-1]) / _MAX_NODES)
    for attempt in range(len(_ROUND_DIPS) + 1):
        curve = _rounding.RoundedCurve(P, S, float(round_m), dips=dips)
        sigma = curve.grid(h)
        pts = curve.at(sigma)
        if free is not None and attempt < len(_ROUND_DIPS):
            # the curve itself, chord by chord on its own grid (about 0.2 m where it bends, a
            # straight stretch one chord): where it enters an obstacle the samples would too,
            # and that stretch is reduced before any time is parametrised (the samples'
            # chords are still checked below: they are longer)
            near = _blocked(free, pts)
            if near.size:
                dips.extend((lo, hi, _ROUND_DIPS[attempt]) for lo, hi in
                            _stretches(sigma[near], sigma[near + 1], float(round_m)))
                continue
        tr = _parametrize(_Geometry(pts, sigma), curve, veh, dt, speed_cap, kinks=curve.kinks(sigma, h))
        tr.info["round_m"] = float(round_m)
        if free is None:
            return tr
        bad = _blocked(free, tr.p)
        tr.info["round_blocked"] = int(bad.size)
        # stretches flown with a smaller window (one reduced twice counts once)
        tr.info["round_reduced"] = len(_stretches(np.array([d[0] for d in dips]), np.array([d[1] for d in dips]),
                                                  0.0)) if dips else 0
        if bad.size == 0 or attempt == len(_ROUND_DIPS):
            return tr
        # each stretch holding blocked chords is flown again with a smaller window (a
        # quarter, then none), the rest of the curve as it was
        for lo, hi in _stretches(tr.s[bad], tr.s[bad + 1], float(round_m)):
            dips.append((lo, hi, _ROUND_DIPS[attempt]))
    return tr


def _stretches(a: np.ndarray, b: np.ndarray, pad: float) -> list:
    """The arc-length intervals [a_k - pad, b_k + pad] merged where they overlap."""
    out = []
    for lo, hi in sorted(zip(a - pad, b + pad)):
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return [(float(lo), float(hi)) for lo, hi in out]


def _blocked(free: Callable, p: np.ndarray) -> np.ndarray:
    """Indices k of the sample chords p[k] -> p[k + 1] that ``free`` refuses."""
    if len(p) < 2:
        return np.zeros(0, np.int64)
    ok = np.asarray(free(np.ascontiguousarray(p[:-1]), np.ascontiguousarray(p[1:])), bool)
    return np.nonzero(~ok)[0]


def _parametrize(g: _Geometry, curve, veh: Vehicle, dt: float, speed_cap, kinks=None) -> Trajectory:
    """The time parametrisation of the geometry ``g`` (the polyline, or the samples of the
    rounded ``curve`` at its arc-length parameter, positions then taken on the curve;
    ``kinks``: which of those samples may be kinks of what is flown)."""
    P = g.P
    chord = _chords(g)
    kink = _kink_caps(g, veh, dt, chord)
    if kinks is not None:
        # the samples of the rounded curve are not kinks of what is flown: only the corners
        # between its pieces and the vertices of a piece flown as the polyline are
        kink[~kinks] = np.inf
    hold_dip = veh.max_accel_ms2 / veh.max_jerk_ms3 + 4.0 * dt
    extra = np.sort(np.clip(_kink_nodes(g, kink, hold_dip), 0.0, g.length))
    span = max(2.0 * veh.max_speed_ms * dt, 1.0)  # the curvature window: the FD stencil's reach
    h = max(_GRID_M, g.length / _MAX_NODES)
    A, J = veh.max_accel_ms2, veh.max_jerk_ms3
    # fine nodes within a curvature window of every vertex; coarse ones along the middle of
    # a segment long enough for two full speed-ups (the jerk-limited S-curve from rest to top
    # speed), where the caps are constant and the profile cannot peak.  A caller's speed_cap
    # may vary anywhere (the fine grid throughout), unless it says that it varies with the
    # height alone (a wind profile's airspeed cap): then it is constant along a level segment
    speed_up = 0.5 * veh.max_speed_ms * (veh.max_speed_ms / A + (A / J if math.isfinite(J) else 0.0))
    steady = None
    if speed_cap is not None:
        steady = (np.abs(g.U[:, 2]) < 1e-9) & bool(getattr(speed_cap, "height_only", False))
    s, seg, vertex = _nodes.grid(g.S, g.L, h, extra, span, max(_COARSE_M, h), 2.0 * speed_up, steady)
    ds = np.diff(s)
    cap, kappa = _nodes.node_caps(g.S, g.U, s, seg, vertex, kink, chord, veh.max_speed_ms, veh.max_climb_ms,
                                  veh.max_descent_ms, _TURN_SHARE * A, span)
    spans = span * np.array(_FINE_SPANS)
    cap = np.minimum(cap, _nodes.fine_turn_caps(g.S, s, kink, chord, spans, spans / (2.0 * dt), _TURN_SHARE * A,
                                                _JERK_SHARE * J if math.isfinite(J) else np.inf))
    if math.isfinite(J) and _JERK_SHARE > 0:
        cap = np.minimum(cap, _curve_jerk_caps(s, kappa, _JERK_SHARE * J, 0.5 * span))
    kmax = np.maximum(kappa[:-1], kappa[1:])  # each interval's tighter turn
    user = None
    if speed_cap is not None:
        user = _user_caps(speed_cap, g.at(s), _node_tangents(g, seg, vertex))
        cap = np.minimum(cap, user)
    cap = np.minimum(cap, 1e6)  # a vertical-free, cap-free path is still finite
    floor = 1e-3 * min(veh.max_speed_ms, veh.max_climb_ms, veh.max_descent_ms)

    scale = 1.0
    lim = (veh.max_speed_ms, veh.max_climb_ms, veh.max_descent_ms, A, J if math.isfinite(J) else np.inf)
    info = {"rounds": 0, "filter_s": 0.0, "pieces": 1, "time_scale": 1.0}
    no_switch, no_window = np.zeros(0), np.zeros(1)
    budget = np.ones(len(s))  # per node: the share of the jerk limit the speed changes may take
    for rnd in range(_TIGHTEN_ROUNDS + _SCALINGS):
        if scale == 1.0:
            v1 = _profile.forward_backward(ds, cap, kmax, A)
            # plateaus on a copy: recomputed on each round's profile, never accumulated
            cap_p = cap.copy()
            if _profile.plateaus(s, v1, cap_p, A / J, hold_dip):
                v_p = _profile.forward_backward(ds, cap_p, kmax, A)
                # a leg too short for its grid has its peak cut to an end's rest: no motion;
                # it keeps its peak, and the jerk windows below spread its speed changes
                if v_p.max() > 0.0:
                    v1 = v_p
            vr = v1
            pt, pacc, pI = _sampling.profile(s, vr)
            # the jerk limit, locally: each stretch between two cruises gets the window its
            # own acceleration changes need
            if math.isfinite(J):
                switch, T = _sampling.piece_windows(pt, pacc, J, np.minimum(budget[:-1], budget[1:]), _WINDOW_BISECTIONS,
                                                    _CRUISE_ACCEL)
            else:
                switch, T = no_switch, no_window
            switch_1, T_1 = switch, T
        else:  # time scaled by `scale`: speeds / scale, times and windows * scale (jerk / scale^3)
            vr = v1 / scale
            pt, pacc, pI = _sampling.profile(s, vr)
            switch, T = switch_1 * scale, T_1 * scale
        tau0 = -0.5 * T[0]
        n = int(math.ceil((pt[-1] + 0.5 * T[-1] - tau0) / dt - 1e-9)) + 1
        if n > MAX_SAMPLES:
            raise InputError(f"the flight would take {pt[-1]:.3g} s: {n:.3g} samples at dt {dt:g} s, more than "
                             f"a trajectory holds ({MAX_SAMPLES:.0e}); fly a shorter path or a larger dt")
        sf, vf, wk = _sampling.filtered_samples(s, vr, pt, pacc, pI, switch, T, tau0, dt, n)
        sf[-1] = g.length
        p = _sampling.points_at(P, g.S, g.L, sf) if curve is None else curve.at(sf)
        r1, r2, r3 = _sampling.fd_ratios(p, dt, *lim)
        ru = None
        if user is not None:
            ru = vf / np.interp(sf, s, user)
        worst = max(r1.max(initial=0.0), r2.max(initial=0.0), r3.max(initial=0.0),
                    0.0 if ru is None else ru.max(initial=0.0))
        info = {"rounds": rnd, "filter_s": float(T.max()), "pieces": len(T), "windows_s": T.tolist(),
                "time_scale": float(scale)}
        if worst <= 1.0 + _TOL:
            return _finish(g, P, sf, p, dt, veh, info)
        if rnd < _TIGHTEN_ROUNDS:
            # lower the caps where the excess came from: the stretch of path the filter window
            # of each offending finite-difference stencil covered
            f = np.ones(len(s))
            jp = _JERK_POWERS[min(rnd, len(_JERK_POWERS) - 1)]
            r3c, r3b = _split_jerk(p, dt, r3, J) if rnd < _SPLIT_ROUNDS else (r3, None)
            for order, r, power in ((1, r1, 1.0), (2, r2, 0.5), (3, r3c, jp), (0, ru, 1.0)):
                if r is not None:
                    _profile.lower_where_exceeded(f, s, vr, pt, pacc, r, order, tau0, dt, wk, _TOL, _STEP, power)
            if r3b is not None:
                fb = np.ones(len(s))
                _profile.lower_where_exceeded(fb, s, vr, pt, pacc, r3b, 3, tau0, dt, wk, _TOL, _STEP, 1.0)
                budget = np.maximum(budget * fb, _MIN_BUDGET)
            low = f < 1.0
            cap[low] = np.maximum(np.minimum(cap[low], v1[low] * f[low]), floor)
        else:
            # last resort: slow the whole trajectory uniformly.  Slowed by ``c``, speeds
            # divide by ``c``, the accelerations and jerks of the motion along smooth
            # geometry by ``c^2`` and ``c^3`` (the filter window grows by ``c`` too), so the
            # first tries ask for no more than that; a polyline kink seen at the resolution
            # ``dt`` only scales as ``1 / c``, so the later tries slow by the whole excess
            # (always effective)
            if rnd < _TIGHTEN_ROUNDS + _GENTLE_SCALINGS:
                need = max(r1.max(initial=0.0), math.sqrt(r2.max(initial=0.0)), r3.max(initial=0.0) ** (1.0 / 3.0),
                           0.0 if ru is None else ru.max(initial=0.0))
            else:
                need = worst
            scale *= max(need, 1.0) * 1.01
    raise TrajectoryLimitError(f"the time parametrisation did not meet the vehicle's limits in "
                               f"{_TIGHTEN_ROUNDS + _SCALINGS} rounds (worst finite-difference excess x{worst:.3g})")


_WARM: list = []


def warmup() -> None:
    """Compile (or load) every kernel of the time parametrisation, once per process, and run
    it once on a small path (nothing is compiled or loaded inside a timed call)."""
    if _WARM:
        return
    _nodes.warmup()
    _profile.warmup()
    _sampling.warmup()
    _rounding.warmup()
    time_parametrize(np.array([[0.0, 0, 0], [10, 0, 0], [10, 10, 2], [12, 14, 2]]), round_m=1.0)
    time_parametrize(np.array([[0.0, 0, 0], [10, 0, 0], [10, 10, 2], [12, 14, 2]]))
    _WARM.append(True)


def warmup_once() -> float:
    """:func:`warmup`; returns the seconds it took (0 once warm)."""
    import time

    t0 = time.perf_counter()
    warmup()
    return time.perf_counter() - t0
