"""Moving obstacles: spheres and vertical cylinders on piecewise-linear trajectories in time.

A trajectory is held at its first point before its first time and at its last point after
its last time (SPEC section 10).  A cylinder's position is the centre of its base."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import is_finite_number
from ..errors import InputError
from ..world.model import MAX_COORD
from .kernels import f64, mover_positions, mover_velocities, step_mover_clearances

SHAPES = ("sphere", "cylinder")


@dataclass(frozen=True)
class Mover:
    id: str
    shape: str  # "sphere" | "cylinder"
    radius: float
    height: float  # cylinders only (0 for spheres)
    t: np.ndarray  # (K,) strictly increasing
    p: np.ndarray  # (K, 3)

    def position(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.t, self.p[:, a]) for a in range(3)])

    def velocity(self, t: float) -> np.ndarray:
        """Velocity on the piece that starts at ``t`` (zero when held)."""
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        if k < 0 or k >= len(self.t) - 1:
            return np.zeros(3)
        return (self.p[k + 1] - self.p[k]) / (self.t[k + 1] - self.t[k])

    def to_dict(self) -> dict:
        d = {"id": self.id, "shape": self.shape, "radius": self.radius}
        if self.shape == "cylinder":
            d["height"] = self.height
        d["trajectory"] = {"t": self.t.tolist(), "p": self.p.tolist()}
        return d


#: the largest mover (radius, height) and trajectory time a scenario may name
MAX_MOVER_M = 1e4
MAX_TIME_S = 1e10


def _num(v, what: str, positive: bool = True) -> float:
    if not is_finite_number(v):
        raise InputError(f"{what} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise InputError(f"{what} must be > 0, got {v!r}")
    return float(v)


def mover_from_dict(d, where: str) -> Mover:
    if not isinstance(d, dict):
        raise InputError(f"{where}: must be an object")
    mid = str(d.get("id", where))
    shape = d.get("shape")
    if shape not in SHAPES:
        raise InputError(f"{where}: shape must be 'sphere' or 'cylinder', got {shape!r}")
    radius = _num(d.get("radius"), f"{where}: radius")
    height = _num(d.get("height"), f"{where}: height") if shape == "cylinder" else 0.0
    # a mover as big as a city is a typo (a 1e300 m sphere reported a clearance of -1e300 m)
    if radius > MAX_MOVER_M or height > MAX_MOVER_M:
        raise InputError(f"{where}: radius and height must be at most {MAX_MOVER_M:g} m")
    tr = d.get("trajectory")
    if not isinstance(tr, dict) or "t" not in tr or "p" not in tr:
        raise InputError(f"{where}: trajectory must be an object with 't' and 'p'")
    try:
        t = np.asarray(tr["t"], dtype=float)
        p = np.asarray(tr["p"], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: trajectory 't' must be numbers and 'p' [x, y, z] points") from None
    if t.ndim != 1 or len(t) < 1 or p.shape != (len(t), 3):
        raise InputError(f"{where}: trajectory needs as many [x, y, z] points as times (at least one)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
        raise InputError(f"{where}: trajectory has a non-finite value")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"{where}: trajectory times must increase strictly")
    if np.abs(p).max() > MAX_COORD or np.abs(t).max() > MAX_TIME_S:
        raise InputError(f"{where}: trajectory must lie within {MAX_COORD:g} m and {MAX_TIME_S:g} s")
    return Mover(mid, shape, radius, height, t, p)


class MoverSet:
    """All movers at once: positions and velocities at a time, in a compiled loop (the accounting
    asks for them at every mover knot of every step: a loop over the movers was most of a
    flight's time).  The arithmetic is :class:`Mover`'s, element by element, so the answers are
    the same to the last bit."""

    def __init__(self, movers: list[Mover]):
        self.movers = list(movers)
        self.ids = [m.id for m in movers]
        self.radius = np.array([m.radius for m in movers], float)
        self.height = np.array([m.height for m in movers], float)
        self.is_cyl = np.array([m.shape == "cylinder" for m in movers], bool)
        knots = np.concatenate([m.t for m in movers]) if movers else np.zeros(0)
        self.knots = np.unique(knots)  # times at which some mover changes velocity
        # the trajectories padded to one length: times with +inf (never reached), points with
        # the last point (so the piece after a trajectory's last knot is never used)
        n = len(self.movers)
        K = max([len(m.t) for m in movers], default=1)
        self._T = np.full((n, K + 1), np.inf)
        self._P = np.zeros((n, K + 1, 3))
        self._count = np.array([len(m.t) for m in movers], np.int64)
        for i, m in enumerate(movers):
            self._T[i, :len(m.t)] = m.t
            self._P[i, :len(m.t)] = m.p
            self._P[i, len(m.t):] = m.p[-1]
        self._rows = np.arange(n)
        self._first = self._P[:, 0].copy()
        self._last = self._P[self._rows, np.maximum(self._count - 1, 0)].copy()

    def __len__(self):
        return len(self.movers)

    def positions(self, t: float) -> np.ndarray:
        if not len(self.movers):
            return np.zeros((0, 3))
        return mover_positions(self._T, self._P, self._count, self._first, self._last, float(t))

    def velocities(self, t: float) -> np.ndarray:
        """Velocity on the piece that starts at ``t`` (zero when held)."""
        if not len(self.movers):
            return np.zeros((0, 3))
        return mover_velocities(self._T, self._P, self._count, float(t))

    def step_clearances(self, cuts, t0: float, t1: float, p0, p1, R, zlo, zhi) -> np.ndarray:
        """Each mover's clearance (zone radius ``R``, a cylinder's zone from ``zlo`` to ``zhi``
        above its base) over each piece between consecutive ``cuts`` of a step, the UAV moving
        linearly from ``p0`` at ``t0`` to ``p1`` at ``t1``: (pieces, M)."""
        return step_mover_clearances(f64(cuts), float(t0), float(t1), f64(p0), f64(p1), self._T, self._P,
                                     self._count, self._first, self._last, f64(R), f64(zlo), f64(zhi), self.is_cyl)

    def knots_between(self, t0: float, t1: float) -> np.ndarray:
        i0, i1 = np.searchsorted(self.knots, [t0, t1], side="right")
        k = self.knots[i0:i1]
        return k[k < t1]
