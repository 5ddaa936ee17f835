"""Real ground from a DEM: ``plan(..., dem="ground.tif")`` (CLI ``--dem``), extra ``[terrain]``.

A GeoTIFF of ground elevation above mean sea level (any CRS rasterio and pyproj know; band
1; nodata respected) is read with rasterio: only the window of pixels under the world (and
a margin of a few pixels) is read.  In the world's local frame (z above the origin's
``alt_m``) the ground is ``ground_z(x, y) = dem(x, y) - alt_m``, ``dem`` the bilinear
interpolation between pixel centres.  :func:`terrain_world` then derives the world to plan
in:

* **buildings stand on the ground**: each obstacle is raised by the highest ground under
  its footprint's bounding box (top) and reaches down to the lowest (base);
* **the ground is an obstacle**: the world is cut into ``cell_m`` x ``cell_m`` cells
  (default 10 m); each cell's ground reaches from below the lowest ground up to the highest
  the interpolated ground can reach in the cell (the largest pixel value of the window of
  pixels around it: bilinear values never exceed the pixels they interpolate), so
  ``clearance_m`` grows around the ground too.  Neighbouring cells whose tops differ by less
  than ``MERGE_TOL_M`` become one box at their highest top (a greedy cover by rectangles):
  fewer boxes for the collision kernel, still conservative;
* **the ceiling is above the ground** (AGL, as the EU open category's 120 m): "sky" boxes
  from the lowest ground of each rectangle of cells + ``ceiling_m`` up to the world's top,
  and the top itself at the highest ground + the ceiling (or + the world's old top);
* AGL points (:class:`uavplan.GeoPoint`) are placed on ``ground_z``.

All three are conservative by at most the ground's rise within one cell plus
``MERGE_TOL_M``; a finer ``terrain_cell_m`` gives a closer fit and more boxes.  Exports use
the same ground: home is the ground under the start, relative altitudes are above it, AMSL
altitudes are ``alt_m + z``.  Without a DEM the ground is flat at ``alt_m`` and every
export says so.

A DEM file is known by its fingerprint (:func:`dem_fingerprint`, the SHA-256 of its
bytes): results store it, and ``view``, ``export`` and ``fly`` refuse a DEM that changed
since planning.  The terrain and the world on it are cached per (file fingerprint, origin,
world, cell, ceiling), so planning again, or exporting in the same process, does not
rebuild them.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np

from .checks import is_finite_number
from .errors import InputError, PointError

DEFAULT_CELL_M = 10.0
MERGE_TOL_M = 0.5
_MARGIN_PX = 3  # pixels read beyond the world's footprint: the bilinear stencil and the curvature of the mapping
_CACHE_SIZE = 4
_CURVE_PX = 0.01  # pixels added to each window for the curvature of the local -> raster mapping

#: the largest |elevation| a DEM may hold (m AMSL): the Earth's ground lies within -11 km..+9 km,
#: so a larger value is an undeclared no-data sentinel (1e30, -3.4e38, -32768 m...)
MAX_ELEVATION_M = 12_000.0


def dem_fingerprint(path) -> str:
    """``sha256:<hex>`` of the DEM file's bytes (what results store and are checked against)."""
    from .world.fingerprint import file_fingerprint

    return file_fingerprint(path)


def _cache_put(cache: OrderedDict, key, value):
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > _CACHE_SIZE:
        cache.popitem(last=False)


_TERRAIN_CACHE: OrderedDict = OrderedDict()
_WORLD_CACHE: OrderedDict = OrderedDict()


def load_terrain(path, origin: dict, bounds=None) -> "Terrain":
    """The :class:`Terrain` of ``path`` for a world with ``origin`` (and xy ``bounds``
    ((x0, y0), (x1, y1)) to read only the pixels under them), cached per file fingerprint."""
    from .world.frame import check_origin

    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"a DEM is the path of a GeoTIFF, got {path!r:.60}")
    if not Path(path).is_file():
        raise InputError(f"{path}: no such file")
    if not origin:
        raise InputError("a DEM needs a geo-referenced world (with an 'origin')")
    origin = check_origin(origin, "origin")  # "LAT,LON,ALT" text too; unknown keys dropped
    b = None
    if bounds is not None:
        try:
            b = tuple(float(v) for v in np.asarray(bounds, float).reshape(4))
        except (TypeError, ValueError):
            b = ()
        if len(b) != 4 or not all(map(math.isfinite, b)):
            raise InputError(f"bounds must be ((x0, y0), (x1, y1)) of finite numbers, got {bounds!r:.80}")
    key = (dem_fingerprint(path), tuple(sorted((k, float(v)) for k, v in origin.items())), b)
    t = _TERRAIN_CACHE.get(key)
    if t is None or t.path != str(path):
        t = Terrain(path, origin, bounds)
        _cache_put(_TERRAIN_CACHE, key, t)
    return t


class Terrain:
    """Ground elevation of a GeoTIFF in a world's local frame."""

    def __init__(self, path, origin: dict, bounds=None):
        try:
            import rasterio
            from rasterio.windows import Window
        except ImportError:  # pragma: no cover - depends on the installation
            raise InputError("--dem needs rasterio: pip install 'uavplan[terrain]'") from None
        import pyproj

        from .world.frame import LocalFrame

        self.path = str(path)
        if not Path(path).is_file():
            raise InputError(f"{path}: no such file")
        if not origin:
            raise InputError("a DEM needs a geo-referenced world (with an 'origin')")
        self.fingerprint = dem_fingerprint(path)
        self.frame = LocalFrame.from_origin(origin)
        self.alt0 = float(origin.get("alt_m", 0.0))
        try:
            with rasterio.open(path) as ds:
                crs = ds.crs
                if crs is None:
                    raise InputError(f"{path}: the DEM names no CRS")
                self._to_raster = pyproj.Transformer.from_crs("EPSG:4326", crs.to_wkt(), always_xy=True)
                self.shape_full = (ds.height, ds.width)
                self.transform = ds.transform
                self._inv = ~self.transform
                win = None
                if bounds is not None:
                    win = self._window_of(np.asarray(bounds, float).reshape(2, 2), ds.height, ds.width, Window)
                if win is not None:
                    z = ds.read(1, window=win).astype(float)
                    from affine import Affine  # rasterio's dependency

                    self.transform = ds.transform @ Affine.translation(win.col_off, win.row_off)
                    self._inv = ~self.transform
                else:
                    z = ds.read(1).astype(float)
                nodata = ds.nodata
        except rasterio.errors.RasterioError as e:
            raise InputError(f"{path}: not a readable GeoTIFF ({e})") from None
        if nodata is not None:
            z[z == nodata] = np.nan
        if not np.any(np.isfinite(z)):
            raise InputError(f"{path}: the DEM holds no elevation values")
        worst = float(np.nanmax(np.abs(z)))
        if worst > MAX_ELEVATION_M:
            v = float(z.flat[int(np.nanargmax(np.abs(z)))])
            raise InputError(f"{path}: the DEM holds an elevation of {v:.6g} m, beyond "
                             f"+-{MAX_ELEVATION_M:,.0f} m (a no-data value the file does not declare?)")
        self.z = z

    def _window_of(self, bounds, h, w, Window):
        """The pixel window under the local xy rectangle ``bounds`` (plus a margin), or None
        when the rectangle is not wholly on the DEM (the checks below then say where)."""
        (x0, y0), (x1, y1) = bounds
        s = np.linspace(0.0, 1.0, 65)
        edge = np.concatenate([np.column_stack([x0 + (x1 - x0) * s, np.full_like(s, y0)]),
                               np.column_stack([x0 + (x1 - x0) * s, np.full_like(s, y1)]),
                               np.column_stack([np.full_like(s, x0), y0 + (y1 - y0) * s]),
                               np.column_stack([np.full_like(s, x1), y0 + (y1 - y0) * s])])
        col, row = self._colrow(edge)
        r0 = int(math.floor(row.min())) - _MARGIN_PX
        r1 = int(math.ceil(row.max())) + _MARGIN_PX
        c0 = int(math.floor(col.min())) - _MARGIN_PX
        c1 = int(math.ceil(col.max())) + _MARGIN_PX
        r0, c0, r1, c1 = max(r0, 0), max(c0, 0), min(r1, h), min(c1, w)
        if r1 <= r0 or c1 <= c0:
            return None
        return Window(c0, r0, c1 - c0, r1 - r0)

    def _colrow(self, xy):
        xy = np.asarray(xy, float)
        xy = xy[:, :2] if xy.ndim == 2 and xy.shape[1] == 3 else xy.reshape(-1, 2)  # (K, 3) points too
        lon, lat = self.frame.xy_to_lonlat(xy[:, 0], xy[:, 1])
        X, Y = self._to_raster.transform(lon, lat)
        X, Y = np.asarray(X, float), np.asarray(Y, float)
        a, b, c, d, e, f = self._inv[:6]  # the inverse affine transform: raster CRS -> pixel edges
        return a * X + b * Y + c, d * X + e * Y + f

    def ground_amsl(self, xy) -> np.ndarray:
        """Bilinear ground elevation (m AMSL) at local (K, 2) points; InputError off the DEM."""
        from scipy.ndimage import map_coordinates

        col, row = self._colrow(xy)
        h, w = self.z.shape
        r, c = row - 0.5, col - 0.5  # pixel centres at integer positions
        if np.any((r < -0.5) | (r > h - 0.5) | (c < -0.5) | (c > w - 0.5)):
            raise InputError(f"{self.path}: a point of the world lies outside the DEM")
        g = map_coordinates(self.z, [np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)], order=1, mode="nearest")
        if not np.all(np.isfinite(g)):
            raise InputError(f"{self.path}: the DEM has no data under a point of the world")
        return g

    def ground_z(self, xy) -> np.ndarray:
        return self.ground_amsl(xy) - self.alt0

    def _pixel_windows(self, col, row, margin_px: float = 0.0):
        """(r0, r1, c0, c1) inclusive pixel windows around the pixel-edge coordinates (any
        shape: the min/max over the last axis): the pixels whose centres surround any point
        of the area (the bilinear stencil).  Within a cell the local -> raster mapping is
        affine to far below a pixel (its curvature over 10 m is ~1e-5 m), so the corners
        bound the area; ``_CURVE_PX`` covers the rest (``margin_px`` more for larger areas,
        such as a building's footprint, whose edges may bow by more).  InputError when the area reaches
        beyond the DEM."""
        h, w = self.z.shape
        rmin, rmax, cmin, cmax = row.min(-1), row.max(-1), col.min(-1), col.max(-1)
        if np.any(rmin < 0) or np.any(cmin < 0) or np.any(rmax > h) or np.any(cmax > w):
            raise InputError(f"{self.path}: the world reaches outside the DEM")
        r0 = np.maximum(np.floor(rmin - 0.5 - (_CURVE_PX + margin_px)).astype(np.int64), 0)
        r1 = np.minimum(np.ceil(rmax - 0.5 + (_CURVE_PX + margin_px)).astype(np.int64), h - 1)
        c0 = np.maximum(np.floor(cmin - 0.5 - (_CURVE_PX + margin_px)).astype(np.int64), 0)
        c1 = np.minimum(np.ceil(cmax - 0.5 + (_CURVE_PX + margin_px)).astype(np.int64), w - 1)
        return r0, r1, c0, c1

    def grid_ranges(self, xs, ys) -> np.ndarray:
        """(len(xs)-1, len(ys)-1, 2): :meth:`box_range` of every cell of the grid, at once
        (vectorised: each cell's pixel window lies inside a window of the largest size
        anchored at its corner, whose min / max are sliding-window reductions)."""
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        col, row = self._colrow(np.column_stack([X.ravel(), Y.ravel()]))
        col, row = col.reshape(X.shape), row.reshape(X.shape)

        def corners(a):  # (nx, ny, 4): the four corner values of every cell
            return np.stack([a[:-1, :-1], a[1:, :-1], a[:-1, 1:], a[1:, 1:]], axis=-1)

        r0, r1, c0, c1 = self._pixel_windows(corners(col), corners(row))
        kr, kc = int((r1 - r0).max()) + 1, int((c1 - c0).max()) + 1
        # a window reaching past the last row/column is clipped there: pad by repeating it
        zp = np.pad(self.z, ((0, kr - 1), (0, kc - 1)), mode="edge")
        hi = _slide(_slide(zp, kr, 0, np.maximum), kc, 1, np.maximum)
        lo = _slide(_slide(zp, kr, 0, np.minimum), kc, 1, np.minimum)
        out = np.stack([lo[r0, c0], hi[r0, c0]], axis=-1) - self.alt0
        if not np.all(np.isfinite(out)):
            raise InputError(f"{self.path}: the DEM has no data under part of the world")
        return out

    def box_ranges(self, boxes) -> np.ndarray:
        """(K, 2): (lowest, highest) local ground z the bilinear ground can take over each
        local xy box (x0, y0, x1, y1) of ``boxes`` (K, 4)."""
        b = np.asarray(boxes, float).reshape(-1, 4)
        x0, y0, x1, y1 = b.T
        pts = np.stack([np.column_stack(p) for p in ((x0, y0), (x1, y0), (x0, y1), (x1, y1),
                                                       ((x0 + x1) / 2, (y0 + y1) / 2))], axis=1)  # (K, 5, 2)
        col, row = self._colrow(pts.reshape(-1, 2))
        r0, r1, c0, c1 = self._pixel_windows(col.reshape(-1, 5), row.reshape(-1, 5), margin_px=1.0)
        out = np.empty((len(b), 2))
        for k in range(len(b)):
            win = self.z[r0[k]:r1[k] + 1, c0[k]:c1[k] + 1]
            out[k] = win.min(), win.max()
        if not np.all(np.isfinite(out)):
            raise InputError(f"{self.path}: the DEM has no data under part of the world")
        return out - self.alt0

    def box_range(self, x0, y0, x1, y1) -> tuple[float, float]:
        """(lowest, highest) local ground z the bilinear ground can take over the local box."""
        lo, hi = self.box_ranges([[x0, y0, x1, y1]])[0]
        return float(lo), float(hi)


def _local_xyz(world, terrain, p, what):
    """(3,) local point of ``p`` (X,Y,Z or a GeoPoint, AGL above the DEM's ground) when it
    lies over the world's footprint, else None (plan()'s own checks then say what is wrong)."""
    from .checks import vec3
    from .geopoint import GeoPoint

    if isinstance(p, GeoPoint):
        xy = p.to_local(world)[:2]
        if not (np.all(xy >= world.lo[:2]) and np.all(xy <= world.hi[:2])):
            return None
        g = float(terrain.ground_z(xy[None])[0])
        return np.array([xy[0], xy[1], g + float(p.alt) if p.ref == "AGL" else float(p.alt) - terrain.alt0])
    try:
        q = vec3(p, what)
    except InputError:
        return None
    return q if np.all(q[:2] >= world.lo[:2]) and np.all(q[:2] <= world.hi[:2]) else None


def check_on_terrain(world, terrain, p, what: str, ceiling_m=None) -> None:
    """A start, goal or stop under the DEM's ground, or over the ceiling above it, is
    refused by name: the world on the ground would call it "outside the bounds" or "inside
    an obstacle" (the ground cells and the sky boxes are obstacles there)."""
    q = _local_xyz(world, terrain, p, what)
    if q is None:
        return
    ground = float(terrain.ground_z(q[None, :2])[0])
    name = Path(terrain.path).name
    if q[2] < ground:
        raise InputError(f"{what} {np.round(q, 6).tolist()} is {ground - q[2]:.3g} m below the ground of the DEM "
                         f"{name} (ground at z = {ground:.3g} m there)")
    if ceiling_m is not None and q[2] > ground + float(ceiling_m):
        raise InputError(f"{what} {np.round(q, 6).tolist()} is {q[2] - ground:.3g} m above the ground of the DEM "
                         f"{name}, over the ceiling of {float(ceiling_m):g} m above it")


def ground_cell_note(world, terrain, points, error, cell_m: float, clearance_m: float = 0.0) -> str:
    """What to add to plan()'s error ``error`` that a named point (of ``points``) is inside an
    obstacle or within the clearance, when that point lies under the top of its terrain cell
    (each cell is a block up to the highest ground in it, :func:`terrain_world`): the cause,
    and the way out.  "" otherwise."""
    if not isinstance(error, PointError) or error.reason not in ("obstacle", "clearance"):
        return ""
    for what, p in points:
        if what != error.name:
            continue
        q = _local_xyz(world, terrain, p, what)
        if q is None or any(np.all(ob.bbox[0][:2] <= q[:2]) and np.all(q[:2] <= ob.bbox[1][:2])
                            for ob in world.obstacles):
            return ""  # over a building (raised onto the ground): that may be what it is in
        edges = cell_edges(world, cell_m)
        i, j = (int(np.clip(np.searchsorted(e, q[k], side="right") - 1, 0, len(e) - 2)) for k, e in enumerate(edges))
        top = terrain.box_range(edges[0][i], edges[1][j], edges[0][i + 1], edges[1][j + 1])[1]
        if q[2] > top + MERGE_TOL_M + float(clearance_m or 0.0):
            return ""
        return (f" (the ground as modelled: the {cell_m:g} m terrain cell under it is a block up to its highest "
                f"ground, z = {top:.3g} m; raise the point or give a finer terrain_cell_m)")
    return ""


def _slide(a: np.ndarray, k: int, axis: int, op) -> np.ndarray:
    """out[i] = op over a[i : i + k] along ``axis`` (k shifted, contiguous passes; NaN
    propagates), for the first len - k + 1 positions."""
    n = a.shape[axis] - k + 1
    take = (lambda s: a[s:s + n]) if axis == 0 else (lambda s: a[:, s:s + n])
    out = take(0).copy()
    for s in range(1, k):
        op(out, take(s), out=out)
    return out


def _rects(vals: np.ndarray, tol: float, top: bool):
    """A greedy cover of the (nx, ny) cell grid by rectangles (i0, i1, j0, j1, value) whose
    cells' values differ by less than ``tol``; value = their max (``top``) or min.  Each
    rectangle grows along x from its first free cell, then along y while a whole row fits."""
    nx, ny = vals.shape
    done = np.zeros((nx, ny), bool)
    v = vals.tolist()
    out = []
    for j in range(ny):
        i = 0
        while i < nx:
            if done[i, j]:
                i += 1
                continue
            lo = hi = v[i][j]
            i1 = i + 1
            while i1 < nx and not done[i1, j]:
                x = v[i1][j]
                nlo, nhi = min(lo, x), max(hi, x)
                if nhi - nlo >= tol:
                    break
                lo, hi = nlo, nhi
                i1 += 1
            j1 = j + 1
            while j1 < ny and not done[i:i1, j1].any():
                seg = vals[i:i1, j1]
                nlo, nhi = min(lo, float(seg.min())), max(hi, float(seg.max()))
                if nhi - nlo >= tol:
                    break
                lo, hi = nlo, nhi
                j1 += 1
            done[i:i1, j:j1] = True
            out.append((i, i1, j, j1, hi if top else lo))
            i = i1
    return out


def terrain_world(world, terrain: Terrain, ceiling_m=None, cell_m: float = DEFAULT_CELL_M):
    """The world on the real ground (see the module docs); ``world.terrain`` is set on it.
    Cached per (DEM fingerprint, world fingerprint, ceiling, cell)."""
    from .world.fingerprint import world_fingerprint

    if not (is_finite_number(cell_m) and cell_m > 0):  # numpy numbers too; True is no cell size
        raise InputError(f"terrain_cell_m must be a positive number of metres, got {cell_m!r}")
    wfp = world_fingerprint(world)
    key = None
    if wfp is not None:
        key = (terrain.fingerprint, id(terrain), wfp, None if ceiling_m is None else float(ceiling_m), float(cell_m))
        hit = _WORLD_CACHE.get(key)
        if hit is not None and hit[0] is terrain:
            return hit[1]
    w = _build_terrain_world(world, terrain, ceiling_m, float(cell_m))
    if key is not None:
        _cache_put(_WORLD_CACHE, key, (terrain, w))
    return w


def cell_edges(world, cell_m: float):
    """(xs, ys): the edges of the ground cells over the world's footprint, at most ``cell_m``
    apart (the footprint in equal cells)."""
    lo, hi = world.lo, world.hi
    return tuple(np.linspace(lo[k], hi[k], max(1, int(math.ceil((hi[k] - lo[k]) / cell_m))) + 1) for k in (0, 1))


def _build_terrain_world(world, terrain, ceiling_m, cell_m):
    from .world.model import Box, Prism

    lo, hi = world.lo.copy(), world.hi.copy()
    xs, ys = cell_edges(world, cell_m)
    nx, ny = len(xs) - 1, len(ys) - 1
    ranges = terrain.grid_ranges(xs, ys)  # (nx, ny, 2)
    gmin, gmax = float(ranges[..., 0].min()), float(ranges[..., 1].max())
    bottom = gmin - 1.0
    top = gmax + (float(ceiling_m) if ceiling_m is not None else float(hi[2] - max(lo[2], 0.0)))
    obstacles = []
    if world.obstacles:
        bbs = np.array([np.r_[ob.bbox[0][:2], ob.bbox[1][:2]] for ob in world.obstacles])
        under = terrain.box_ranges(bbs)
        for ob, (zlo, zhi) in zip(world.obstacles, under.tolist()):
            if isinstance(ob, Box):
                obstacles.append(Box((ob.lo[0], ob.lo[1], ob.lo[2] + zlo), (ob.hi[0], ob.hi[1], ob.hi[2] + zhi)))
            else:
                obstacles.append(Prism(ob.rings, ob.zmin + zlo, ob.zmax + zhi))
    for i0, i1, j0, j1, g in _rects(ranges[..., 1], MERGE_TOL_M, top=True):
        obstacles.append(Box((xs[i0], ys[j0], bottom), (xs[i1], ys[j1], g)))
    if ceiling_m is not None:
        for i0, i1, j0, j1, g in _rects(ranges[..., 0], MERGE_TOL_M, top=False):
            if g + ceiling_m < top:
                obstacles.append(Box((xs[i0], ys[j0], g + float(ceiling_m)), (xs[i1], ys[j1], top + 1.0)))
    start = goal = None
    if world.start is not None and world.goal is not None:  # the default task, lifted onto the ground
        start, goal = [np.array([p[0], p[1], p[2] - max(lo[2], 0.0) + float(terrain.ground_z(p[:2])[0])])
                       for p in (world.start, world.goal)]
    w = world.replace(bounds_min=(lo[0], lo[1], bottom), bounds_max=(hi[0], hi[1], top), obstacles=obstacles,
                      start=start, goal=goal)
    w.terrain = terrain
    return w


def ground_profile(terrain: Terrain, path, step_m: float = 5.0) -> np.ndarray:
    """(M, 4) samples along the xy track of ``path``: distance along the track (m), x, y and
    the local ground z under it (for the viewer's ground profile)."""
    p = np.asarray(path, float).reshape(-1, 3)
    seg = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    pts, dist, acc = [p[:1, :2]], [np.zeros(1)], 0.0
    for a, b, L in zip(p[:-1, :2], p[1:, :2], seg):
        n = max(1, int(math.ceil(L / step_m)))
        s = np.arange(1, n + 1) / n
        pts.append(a + (b - a) * s[:, None])
        dist.append(acc + L * s)
        acc += L
    xy = np.concatenate(pts)
    return np.column_stack([np.concatenate(dist), xy, terrain.ground_z(xy)])
