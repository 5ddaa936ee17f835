"""The :class:`World`: bounds, obstacles, and the questions planners may ask of them.

Planners never look at obstacles.  They ask ``point_free`` / ``segment_free`` (or, in
compiled code, the kernels of :mod:`uavplan.world.collision` on ``world.model``).  New
obstacle kinds are added here and in the kernels, never in a planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np
from numba import njit

from ..checks import json_vec3, vec3
from ..errors import InputError, PointError
from . import collision as C

FORMAT = "uavplan.world/1"
DEFAULT_MARGIN = 1e-6


#: largest coordinate magnitude (m) a world may use.  The kernels' arithmetic is sound far
#: beyond any real map (1e9 m is 25 times round the Earth) but not to the end of the float
#: range: squared extents overflow near 1e154 and grid cell numbers leave int64 near 1e18.
MAX_COORD = 1e9

#: the collision margin never falls below this fraction of the world's largest coordinate
#: (~4,000 units in the last place): round-off grows with the coordinates, and the margin
#: is what keeps it from turning an interior crossing into "free".  Below ~1e6 m the
#: default margin is the larger, so ordinary worlds are unaffected.
RELATIVE_MARGIN = 2.0 ** -40


def _too_big(a: np.ndarray, what: str):
    big = np.abs(a) > MAX_COORD
    if np.any(big):
        raise InputError(f"{what} value {float(a[np.argmax(big)])!r} is beyond the largest coordinate "
                         f"accepted (+-{MAX_COORD:g} m)")


def _vec3(v, what: str) -> np.ndarray:
    """Three finite numbers within the coordinates a world accepts."""
    a = vec3(v, what)
    _too_big(a, what)
    return a


@dataclass(frozen=True)
class Box:
    """A closed axis-aligned box ``[lo, hi]``."""

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self):
        lo = _vec3(self.lo, "box min")
        hi = _vec3(self.hi, "box max")
        if np.any(hi <= lo):
            raise InputError(f"box max must exceed min on every axis, got min {lo.tolist()} max {hi.tolist()}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    def to_dict(self) -> dict:
        return {"type": "box", "min": self.lo.tolist(), "max": self.hi.tolist()}

    @property
    def bbox(self):
        return self.lo, self.hi


def _ring_area2(r: np.ndarray) -> float:
    x, y = r[:, 0], r[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _edges_touch(a0, a1, b0, b1) -> np.ndarray:
    """For edge arrays (n, 2) / (m, 2): (n, m) bool, True where edge a_i and edge b_j
    share a point (proper crossing, or a touch / collinear overlap): orientation tests,
    vectorised (tests/test_prism.py checks them against the exact pairwise oracle)."""
    def orient(p, q, r):
        v = ((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
             - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))
        return np.sign(v)

    def on(p, q, r):  # r within the bbox of pq (collinearity tested by the caller)
        return ((np.minimum(p[..., 0], q[..., 0]) <= r[..., 0]) & (r[..., 0] <= np.maximum(p[..., 0], q[..., 0]))
                & (np.minimum(p[..., 1], q[..., 1]) <= r[..., 1]) & (r[..., 1] <= np.maximum(p[..., 1], q[..., 1])))

    A0, A1 = a0[:, None, :], a1[:, None, :]
    B0, B1 = b0[None, :, :], b1[None, :, :]
    A0, A1, B0, B1 = np.broadcast_arrays(A0, A1, B0, B1)
    o1, o2, o3, o4 = orient(A0, A1, B0), orient(A0, A1, B1), orient(B0, B1, A0), orient(B0, B1, A1)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    return (proper | ((o1 == 0) & on(A0, A1, B0)) | ((o2 == 0) & on(A0, A1, B1))
            | ((o3 == 0) & on(B0, B1, A0)) | ((o4 == 0) & on(B0, B1, A1)))


@njit(cache=True)
def _orient(px, py, qx, qy, rx, ry):
    v = (qx - px) * (ry - py) - (qy - py) * (rx - px)
    return (v > 0.0) - (v < 0.0)


@njit(cache=True)
def _on_box(px, py, qx, qy, rx, ry):
    return min(px, qx) <= rx <= max(px, qx) and min(py, qy) <= ry <= max(py, qy)


@njit(cache=True)
def _ring_simple_kernel(r):
    n = r.shape[0]
    for i in range(n):
        ax, ay = r[i, 0], r[i, 1]
        bx, by = r[(i + 1) % n, 0], r[(i + 1) % n, 1]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # neighbours through the closing vertex
            cx, cy = r[j, 0], r[j, 1]
            dx, dy = r[(j + 1) % n, 0], r[(j + 1) % n, 1]
            if (max(cx, dx) < min(ax, bx) or min(cx, dx) > max(ax, bx)
                    or max(cy, dy) < min(ay, by) or min(cy, dy) > max(ay, by)):
                continue
            o1 = _orient(ax, ay, bx, by, cx, cy)
            o2 = _orient(ax, ay, bx, by, dx, dy)
            o3 = _orient(cx, cy, dx, dy, ax, ay)
            o4 = _orient(cx, cy, dx, dy, bx, by)
            if o1 * o2 < 0 and o3 * o4 < 0:
                return False
            if ((o1 == 0 and _on_box(ax, ay, bx, by, cx, cy)) or (o2 == 0 and _on_box(ax, ay, bx, by, dx, dy))
                    or (o3 == 0 and _on_box(cx, cy, dx, dy, ax, ay))
                    or (o4 == 0 and _on_box(cx, cy, dx, dy, bx, by))):
                return False
    return True


def ring_is_simple(r: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the closed ring touch (a touch as in
    :func:`_edges_touch`; compiled, with a bounding-box reject, as imported footprints
    can have thousands of vertices)."""
    r = np.ascontiguousarray(r, dtype=np.float64)
    if len(r) < 4:
        return True  # a triangle with non-zero area is simple
    return bool(_ring_simple_kernel(r))


def _point_in_ring(pt, r) -> bool:
    """Even-odd test of one point against one ring (the point is off the ring's edges)."""
    x, y = pt
    xi, yi = r[:, 0], r[:, 1]
    xj, yj = np.roll(xi, -1), np.roll(yi, -1)
    cross = (yi > y) != (yj > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = xi + (y - yi) * (xj - xi) / (yj - yi)
    return bool(np.count_nonzero(cross & (x < xc)) % 2)


def check_holes(rings: list) -> None:
    """Holes must not touch the outer ring or each other, must lie inside the outer ring
    and not inside another hole: then the even-odd rule of the kernels means exactly
    'outer minus holes'."""
    for k in range(1, len(rings)):
        h = rings[k]
        for m in range(k):
            o = rings[m]
            if _edges_touch(h, np.roll(h, -1, axis=0), o, np.roll(o, -1, axis=0)).any():
                what = "the outer ring" if m == 0 else f"ring {m}"
                raise InputError(f"prism ring {k} (a hole) touches or crosses {what}")
        if not _point_in_ring(h[0], rings[0]):
            raise InputError(f"prism ring {k} (a hole) lies outside the outer ring")
        for m in range(1, len(rings)):
            if m != k and _point_in_ring(h[0], rings[m]):
                raise InputError(f"prism ring {k} (a hole) lies inside hole {m}")


@dataclass(frozen=True)
class Prism:
    """A vertical prism: footprint ``rings`` (first the outer ring, then holes; even-odd
    rule) extruded from ``zmin`` to ``zmax``.  Closed, like a box."""

    rings: tuple
    zmin: float
    zmax: float

    def __post_init__(self):
        rings = []
        for k, r in enumerate(self.rings):
            try:
                a = np.asarray(r, dtype=float)
            except (TypeError, ValueError):
                raise InputError(f"prism ring {k} must be a list of [x, y] pairs") from None
            except OverflowError:
                raise InputError(f"prism ring {k} has an integer too large for a float") from None
            if a.ndim != 2 or a.shape[1] != 2:
                raise InputError(f"prism ring {k} must be a list of [x, y] pairs")
            if not np.all(np.isfinite(a)):
                raise InputError(f"prism ring {k} has a non-finite coordinate")
            _too_big(a.ravel(), f"prism ring {k}")
            if len(a) >= 2 and np.array_equal(a[0], a[-1]):
                a = a[:-1]  # closed rings (GeoJSON style) are accepted
            # drop consecutive duplicate vertices
            keep = np.ones(len(a), bool)
            keep[1:] = np.any(a[1:] != a[:-1], axis=1)
            a = a[keep]
            if len(a) < 3 or abs(_ring_area2(a)) <= 0.0:
                raise InputError(f"prism ring {k} needs at least 3 distinct vertices and a non-zero area")
            if not ring_is_simple(a):
                raise InputError(f"prism ring {k} intersects itself")
            rings.append(a)
        if not rings:
            raise InputError("a prism needs a footprint")
        check_holes(rings)
        try:
            zmin, zmax = float(self.zmin), float(self.zmax)
        except (TypeError, ValueError, OverflowError):
            raise InputError("prism zmin/zmax must be numbers that fit a float") from None
        if (isinstance(self.zmin, (bool, np.bool_)) or isinstance(self.zmax, (bool, np.bool_))
                or not (math.isfinite(zmin) and math.isfinite(zmax)) or zmax <= zmin):
            raise InputError(f"prism needs finite zmin < zmax, got {self.zmin!r}, {self.zmax!r}")
        _too_big(np.array([zmin, zmax]), "prism zmin/zmax")
        object.__setattr__(self, "rings", tuple(rings))
        object.__setattr__(self, "zmin", zmin)
        object.__setattr__(self, "zmax", zmax)

    @property
    def footprint(self) -> np.ndarray:
        return self.rings[0]

    @property
    def bbox(self):
        allv = np.concatenate(self.rings)
        lo = np.array([allv[:, 0].min(), allv[:, 1].min(), self.zmin])
        hi = np.array([allv[:, 0].max(), allv[:, 1].max(), self.zmax])
        return lo, hi

    def to_dict(self) -> dict:
        d = {"type": "prism", "footprint": self.rings[0].tolist(), "zmin": self.zmin, "zmax": self.zmax}
        if len(self.rings) > 1:
            d["holes"] = [r.tolist() for r in self.rings[1:]]
        return d


@dataclass
class VoxelGrid:
    """Occupancy grid: ``occ[i, j, k]`` true means the closed cube
    ``origin + res * [i, i+1] x [j, j+1] x [k, k+1]`` is blocked."""

    occ: np.ndarray
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    res: float = 1.0

    def __post_init__(self):
        self.occ = np.ascontiguousarray(self.occ, dtype=np.uint8)
        if self.occ.ndim != 3:
            raise InputError("voxel grid must be 3D")
        self.origin = _vec3(self.origin, "voxel origin")
        try:
            self.res = float(self.res)
        except (TypeError, ValueError, OverflowError):
            raise InputError(f"voxel size must be a number, got {self.res!r}") from None
        if not (self.res > 0 and math.isfinite(self.res)):
            raise InputError("voxel size must be positive")
        _too_big(self.upper, "voxel grid corner")

    @property
    def shape(self):
        return self.occ.shape

    @property
    def upper(self) -> np.ndarray:
        return self.origin + self.res * np.asarray(self.occ.shape, float)


#: the caches a World keeps of its obstacles (dropped when the obstacle list is replaced)
_DERIVED = ("_boxes", "_prisms", "_clearance_cache", "_grid_cache", "_enclosure_boxes", "_round_off_margin",
            "_shortest_cache")


class ObstacleList(list):
    """A list that cannot change in place: a world's obstacles (see ``World.obstacles``)."""

    def _fixed(self, *args, **kwargs):
        raise TypeError("a World's obstacles cannot change in place: make a new world, "
                        "world.replace(obstacles=list(world.obstacles) + [...])")

    append = extend = insert = pop = remove = clear = sort = reverse = _fixed
    __setitem__ = __delitem__ = __iadd__ = __imul__ = _fixed

    def __reduce__(self):
        return ObstacleList, (list(self),)


class World:
    """Bounds plus obstacles; answers whether points and segments are free.

    ``bounds`` is a closed box that every point of a path must stay in.  Obstacles are
    closed :class:`Box` and :class:`Prism` solids and, optionally, one
    :class:`VoxelGrid`.  ``start``/``goal`` are an optional default task,
    ``origin`` an optional geo-reference ``{"lat", "lon", "alt_m"}`` of (0, 0, 0).
    ``clearance`` (m) is the distance every answer keeps from the obstacles: see
    :meth:`with_clearance`.
    """

    def __init__(
        self,
        bounds_min: Sequence[float],
        bounds_max: Sequence[float],
        obstacles: Iterable = (),
        voxels: VoxelGrid | None = None,
        start=None,
        goal=None,
        origin: dict | None = None,
        meta: dict | None = None,
        margin: float = DEFAULT_MARGIN,
        clearance: float = 0.0,
    ):
        self.lo = _vec3(bounds_min, "bounds min")
        self.hi = _vec3(bounds_max, "bounds max")
        if np.any(self.hi <= self.lo):
            raise InputError("bounds max must exceed bounds min on every axis")
        self.obstacles = obstacles
        self.voxels = voxels
        self.start = None if start is None else _vec3(start, "start")
        self.goal = None if goal is None else _vec3(goal, "goal")
        self.origin = dict(origin) if origin else None
        self.meta = dict(meta or {})
        self.margin = float(margin)
        if not (self.margin >= 0 and math.isfinite(self.margin)):
            raise InputError("margin must be a non-negative number")
        self.clearance = _clearance(clearance)
        self._model = None

    # ------------------------------------------------------------------ structure
    @property
    def obstacles(self) -> "ObstacleList":
        """The obstacles, as a list that refuses changes in place (``+`` and slices give
        plain lists): what the world answers is built from them once and cached, so a
        changed world is a new one (:meth:`replace`).  Assigning a new list is allowed
        and drops every cache built from the old one."""
        return self._obstacles

    @obstacles.setter
    def obstacles(self, obstacles: Iterable):
        try:
            obs = ObstacleList(obstacles)
        except TypeError:  # None, a number: not a list of obstacles
            raise InputError(f"obstacles must be a list of Box / Prism, got {type(obstacles).__name__}") from None
        for ob in obs:
            if not isinstance(ob, (Box, Prism)):
                raise InputError(f"unknown obstacle {ob!r}")
        self._obstacles = obs
        for k in _DERIVED:  # caches of this world's geometry (kernels' model, grids, arrays)
            self.__dict__.pop(k, None)
        self._model = None

    @property
    def boxes(self) -> np.ndarray:
        """(N, 6) array of the box obstacles: x0, y0, z0, x1, y1, z1 (built once; read-only)."""
        b = self.__dict__.get("_boxes")
        if b is None:
            bs = [np.concatenate([o.lo, o.hi]) for o in self._obstacles if isinstance(o, Box)]
            b = np.array(bs, float).reshape(-1, 6)
            b.setflags(write=False)
            self._boxes = b
        return b

    @property
    def prisms(self) -> list:
        p = self.__dict__.get("_prisms")
        if p is None:
            p = self._prisms = tuple(o for o in self._obstacles if isinstance(o, Prism))
        return list(p)

    def __getstate__(self):
        d = dict(self.__dict__)
        d.pop("_boxes", None)  # rebuilt read-only on demand (an unpickled array is writeable)
        # the obstacles as a plain list under "obstacles", the layout of earlier versions,
        # so that a world pickled here loads in them (a benchmark's worker) and back
        d["obstacles"] = list(d.pop("_obstacles"))
        # the kernels' model is this version's layout of the geometry (collision.py's
        # header): a process of another version (a benchmark's worker) would misread it,
        # so it is rebuilt on demand where the world is loaded
        d["_model"] = None
        return d

    def __setstate__(self, d):
        d = dict(d)
        obs = d.pop("obstacles", None)
        obs = d.pop("_obstacles", None) if obs is None else obs
        self.__dict__.update(d)
        self._obstacles = ObstacleList(obs)

    @property
    def size(self) -> np.ndarray:
        return self.hi - self.lo

    def __repr__(self):
        v = "" if self.voxels is None else f", voxels={self.voxels.shape}"
        c = f", clearance={self.clearance:g}" if self.clearance else ""
        return (f"World(bounds={self.lo.tolist()}..{self.hi.tolist()}, boxes={len(self.boxes)}, "
                f"prisms={len(self.prisms)}{v}{c})")

    @property
    def model(self):
        """The compiled-query form of this world (built once, then cached)."""
        if self._model is None:
            self._model = self._build_model()
        return self._model

    def _build_model(self):
        prisms = self.prisms
        P = len(prisms)
        prism_z = np.zeros((P, 2))
        prism_bbox = np.zeros((P, 4))
        ring_start = np.zeros(P + 1, np.int64)
        vstart = [0]
        verts = []
        for k, p in enumerate(prisms):
            prism_z[k] = (p.zmin, p.zmax)
            lo, hi = p.bbox
            prism_bbox[k] = (lo[0], lo[1], hi[0], hi[1])
            for r in p.rings:
                verts.append(r)
                vstart.append(vstart[-1] + len(r))
            ring_start[k + 1] = ring_start[k] + len(p.rings)
        verts_a = np.concatenate(verts) if verts else np.zeros((0, 2))
        v = self.voxels
        margin = self.margin
        if margin > 0.0:
            scale = max(float(np.max(np.abs(np.concatenate([self.lo, self.hi])))),
                        float(np.max(np.abs(self.boxes), initial=0.0)),
                        float(np.max(np.abs(verts_a), initial=0.0)),
                        float(np.max(np.abs(prism_z), initial=0.0)),
                        0.0 if v is None else float(np.max(np.abs(np.concatenate([v.origin, v.upper])))))
            margin = max(margin, RELATIVE_MARGIN * scale)
        self._round_off_margin = margin
        model = C.build_model(self.lo, self.hi, margin, self.boxes, prism_z, prism_bbox, ring_start,
                              np.asarray(vstart, np.int64), verts_a,
                              None if v is None else v.occ, None if v is None else v.origin,
                              1.0 if v is None else v.res)
        return self._with_clearance_margin(model)

    def _with_clearance_margin(self, model):
        """``model`` (built with the round-off margin) keeping this world's clearance.

        The clearance goes into the kernels' margin, which pads every obstacle test and the
        cells a query visits, with the round-off margin on top (so "free" keeps the
        clearance exactly).  The cell index itself needs only the round-off margin: an
        obstacle within the clearance of a query is listed in a cell the query visits.  So
        a world that differs by its clearance alone shares the index: no rebuild."""
        if self.clearance == 0:
            return model
        F, I = model
        F = F.copy()
        F[C.F_MARGIN] = self.clearance + self._round_off_margin
        return (F, I)

    # ------------------------------------------------------------------ queries
    def in_bounds(self, p) -> bool:
        p = np.asarray(p, float)
        return bool(np.all(p >= self.lo) and np.all(p <= self.hi))

    def point_free(self, p) -> bool:
        p = np.asarray(p, float)
        return bool(C.point_free(self.model, p[0], p[1], p[2]))

    def points_free(self, P) -> np.ndarray:
        P = np.ascontiguousarray(np.asarray(P, float).reshape(-1, 3))
        out = np.zeros(len(P), np.bool_)
        C.points_free_batch(self.model, P, out)
        return out

    def segment_free(self, p, q) -> bool:
        p = np.asarray(p, float)
        q = np.asarray(q, float)
        return bool(C.segment_free(self.model, p[0], p[1], p[2], q[0], q[1], q[2]))

    def segments_free(self, P, Q) -> np.ndarray:
        P = np.ascontiguousarray(np.asarray(P, float).reshape(-1, 3))
        Q = np.ascontiguousarray(np.asarray(Q, float).reshape(-1, 3))
        if P.shape != Q.shape:
            raise ValueError("P and Q must have the same shape")
        out = np.zeros(len(P), np.bool_)
        C.segments_free_batch(self.model, P, Q, out)
        return out

    def first_collision(self, path) -> int:
        """Index of the first non-free segment of a polyline, or -1 when all are free."""
        path = np.ascontiguousarray(np.asarray(path, float).reshape(-1, 3))
        if len(path) == 0:
            return -1
        return int(C.polyline_first_collision(self.model, path))

    def path_free(self, path) -> bool:
        return self.first_collision(path) == -1

    def check_endpoint(self, p, what: str) -> np.ndarray:
        """Validate a start or goal: finite, in bounds, not inside an obstacle (on its
        boundary is fine: obstacles are closed and a path may touch them)."""
        p = _vec3(p, what)
        if not self.in_bounds(p):
            raise PointError(f"{what} {p.tolist()} is outside the bounds {self.lo.tolist()}..{self.hi.tolist()}",
                             name=what, reason="bounds")
        if not self.point_free(p):
            from .endpoints import in_interior  # exact: a point on a face, edge or corner is valid

            if in_interior(self, p):
                raise PointError(f"{what} {p.tolist()} is inside an obstacle", name=what, reason="obstacle")
            if self.clearance > 0:
                raise PointError(f"{what} {p.tolist()} is within the clearance ({self.clearance:g} m) "
                                 "of an obstacle", name=what, reason="clearance")
        return p

    # ------------------------------------------------------------------ derived worlds
    def replace(self, **changes) -> "World":
        kw = dict(bounds_min=self.lo, bounds_max=self.hi, obstacles=self.obstacles, voxels=self.voxels,
                  start=self.start, goal=self.goal, origin=self.origin, meta=self.meta, margin=self.margin,
                  clearance=self.clearance)
        kw.update(changes)
        return World(**kw)

    def with_clearance(self, clearance_m: float) -> "World":
        """This world keeping ``clearance_m`` metres from every obstacle: the one clearance
        mechanism, used by the front door (``plan(..., clearance_m=)``, through the airspace)
        and by the post-processor alike.

        The obstacles stay what they are; every question the world answers (``point_free``,
        ``segment_free``, ``model`` for the compiled kernels, the grid planners' occupancy,
        the enclosure proof) treats each obstacle as grown by the clearance: the kernels'
        margin becomes ``clearance_m`` plus the round-off margin they always keep, and they
        add it to every obstacle test (a box grows by a cube, a prism's footprint by a disc
        and its z range both ways, a voxel by a cube), so a path free here keeps at least
        ``clearance_m`` Euclidean distance from every obstacle, exactly (conservative by
        sqrt(3) at most, at box and voxel corners).  It needs no extra (no polygon
        buffering).  The bounds (and the ground) are not obstacles and get
        none.  Returns ``self`` when the clearance is already ``clearance_m``; derived
        worlds are cached, so asking again costs nothing."""
        c = _clearance(clearance_m)
        if c == self.clearance:
            return self
        cache = self.__dict__.setdefault("_clearance_cache", {})
        w = cache.get(c)
        if w is None:
            w = cache[c] = self.replace(clearance=c)
            if self._model is not None:  # the same geometry: share the built index
                w._round_off_margin = self._round_off_margin
                w._model = w._with_clearance_margin(self._model)
        return w

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict:
        if self.voxels is not None:
            raise InputError("a voxel world cannot be written as uavplan.world/1; keep its .3dmap")
        d = {
            "format": FORMAT,
            "bounds": {"min": self.lo.tolist(), "max": self.hi.tolist()},
            "obstacles": [o.to_dict() for o in self.obstacles],
        }
        if self.start is not None:
            d["start"] = self.start.tolist()
        if self.goal is not None:
            d["goal"] = self.goal.tolist()
        if self.origin:
            d["origin"] = self.origin
        if self.meta:
            d["meta"] = self.meta
        return d

    def to_json(self, path) -> None:
        from .._io import write_json

        write_json(path, self.to_dict())

    @classmethod
    def from_dict(cls, d: dict, where: str = "world") -> "World":
        if not isinstance(d, dict):
            raise InputError(f"{where}: expected a JSON object")
        if d.get("format") != FORMAT:
            raise InputError(f"{where}: 'format' must be {FORMAT!r}, got {d.get('format')!r}")
        b = d.get("bounds")
        if not isinstance(b, dict) or "min" not in b or "max" not in b:
            raise InputError(f"{where}: 'bounds' must be an object with 'min' and 'max'")
        obstacles = obstacles_from_list(d.get("obstacles", []), where, "'obstacles'", "obstacle")
        origin = d.get("origin")
        if origin is not None:
            if not isinstance(origin, dict) or not {"lat", "lon"} <= set(origin):
                raise InputError(f"{where}: 'origin' must be an object with 'lat', 'lon' (and 'alt_m')")
            try:
                origin = {"lat": float(origin["lat"]), "lon": float(origin["lon"]),
                          "alt_m": float(origin.get("alt_m", 0.0))}
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"{where}: 'origin' values must be numbers") from None
            if not all(math.isfinite(v) for v in origin.values()) or abs(origin["lat"]) > 90:
                raise InputError(f"{where}: 'origin' is not a valid geographic position")
        try:
            for k, v in (("bounds.min", b["min"]), ("bounds.max", b["max"]), ("start", d.get("start")),
                         ("goal", d.get("goal"))):
                if v is not None:
                    json_vec3(v, k)  # a list of three numbers, not the command line's "X,Y,Z"
            return cls(b["min"], b["max"], obstacles, start=d.get("start"), goal=d.get("goal"),
                       origin=origin, meta=d.get("meta") if isinstance(d.get("meta"), dict) else None)
        except InputError as e:
            raise InputError(f"{where}: {e}") from None


def _clearance(c) -> float:
    try:
        c = float(c)
    except (TypeError, ValueError):
        raise InputError(f"clearance must be a number of metres, got {c!r}") from None
    if not (c >= 0 and math.isfinite(c)):
        raise InputError(f"clearance must be a non-negative number of metres, got {c!r}")
    return c


def obstacles_from_list(items, where: str, what: str, item: str) -> list:
    """Parse a JSON list of obstacle objects; errors name ``where`` and the item's index."""
    if not isinstance(items, list):
        raise InputError(f"{where}: {what} must be a list of obstacles")
    out = []
    for i, o in enumerate(items):
        try:
            out.append(obstacle_from_dict(o))
        except InputError as e:
            raise InputError(f"{where}: {item} {i}: {e}") from None
    return out


def obstacle_from_dict(o) -> Box | Prism:
    if not isinstance(o, dict):
        raise InputError("must be an object")
    t = o.get("type")
    if t == "box":
        if "min" not in o or "max" not in o:
            raise InputError("a box needs 'min' and 'max'")
        return Box(json_vec3(o["min"], "box min"), json_vec3(o["max"], "box max"))
    if t == "prism":
        if "footprint" not in o or "zmin" not in o or "zmax" not in o:
            raise InputError("a prism needs 'footprint', 'zmin' and 'zmax'")
        holes = o.get("holes", [])
        if not isinstance(holes, list):
            raise InputError("'holes' must be a list of rings")
        return Prism((o["footprint"], *holes), o["zmin"], o["zmax"])
    raise InputError(f"unknown obstacle type {t!r} (expected 'box' or 'prism')")
