"""Triangle meshes of a world's obstacles, for WebGL viewers.

Everything becomes ONE vertex array and ONE triangle array, so a browser draws a city
of thousands of buildings as a single mesh (one draw call, one legend entry) instead
of thousands of traces.

* boxes: 8 vertices and 12 triangles each, built for all boxes at once with numpy;
* prisms: footprint caps by ear clipping (holes are bridged into the outer ring
  first), walls as one quad per ring edge;
* voxel grids: only faces between a blocked and a free cell are emitted; a grid with
  too many such faces is coarsened by 2x2x2 blocks (a block shows as blocked when any
  of its voxels is) until it fits the budget.
"""

from __future__ import annotations

import numpy as np

# corner k of a box has x from bit 0, y from bit 1, z from bit 2
_BOX_TRIS = np.array([
    [0, 2, 1], [1, 2, 3],  # bottom (z0)
    [4, 5, 6], [5, 7, 6],  # top (z1)
    [0, 1, 4], [1, 5, 4],  # y0
    [2, 6, 3], [3, 6, 7],  # y1
    [0, 4, 2], [2, 4, 6],  # x0
    [1, 3, 5], [3, 7, 5],  # x1
], np.int64)


def boxes_mesh(boxes: np.ndarray):
    """(N, 6) boxes (x0, y0, z0, x1, y1, z1) -> vertices (8N, 3), triangles (12N, 3), owner (8N,)."""
    b = np.asarray(boxes, float).reshape(-1, 6)
    n = len(b)
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1  # (8, 3)
    lo, hi = b[:, None, :3], b[:, None, 3:]
    verts = np.where(bits[None] == 1, hi, lo).reshape(-1, 3)
    tris = (_BOX_TRIS[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
    owner = np.repeat(np.arange(n), 8)
    return verts, tris, owner


# ---------------------------------------------------------------------- polygons
def _area2(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p, q, A, B) -> np.ndarray:
    """Does the open segment pq properly cross each segment A[i]B[i]?"""
    def orient(a, b, c):
        return np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                       - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))

    o1, o2 = orient(p, q, A), orient(p, q, B)
    o3, o4 = orient(A, B, p[None]), orient(A, B, q[None])
    return (o1 * o2 < 0) & (o3 * o4 < 0)


def _ring_edges(P, ring):
    r = np.asarray(ring)
    return P[r], P[np.roll(r, -1)]


def _bridge_holes(P: np.ndarray, outer: list, holes: list) -> list:
    """Splice every hole into the outer ring through a visible vertex pair, giving one
    weakly simple polygon (each bridge is walked twice, once in each direction)."""
    poly = list(outer)
    # holes with the right-most vertex first, so that later bridges see the earlier ones
    holes = sorted(holes, key=lambda h: -P[h, 0].max())
    for k, hole in enumerate(holes):
        m = int(np.argmax(P[hole, 0]))
        hole = hole[m:] + hole[:m]
        M = P[hole[0]]
        edges = [_ring_edges(P, poly)] + [_ring_edges(P, h) for h in holes[k:]]
        A = np.concatenate([e[0] for e in edges])
        B = np.concatenate([e[1] for e in edges])
        cand = np.asarray(poly)
        order = np.argsort(np.linalg.norm(P[cand] - M, axis=1), kind="stable")
        pick = int(order[0])
        for j in order:
            Q = P[cand[j]]
            if not _segments_cross(M, Q, A, B).any():
                pick = int(j)
                break
        poly = poly[:pick + 1] + hole + [hole[0], poly[pick]] + poly[pick + 1:]
    return poly


def _ear_clip(P: np.ndarray, poly: list) -> list:
    """Triangulate a counter-clockwise (weakly) simple polygon given as vertex indices."""
    V = list(poly)
    tris = []
    i = 0
    while len(V) > 3:
        n = len(V)
        clipped = False
        for _ in range(n):
            ia, ib, ic = (i - 1) % n, i % n, (i + 1) % n
            a, b, c = P[V[ia]], P[V[ib]], P[V[ic]]
            cr = _cross(a, b, c)
            if cr == 0.0:  # collinear or repeated vertex: drop it, no triangle
                del V[ib]
                clipped = True
                break
            if cr > 0.0:
                Q = P[V]
                # other vertices strictly inside or on the ear block it (copies of the
                # ear's own corners, made by hole bridges, do not)
                d1 = (b[0] - a[0]) * (Q[:, 1] - a[1]) - (b[1] - a[1]) * (Q[:, 0] - a[0])
                d2 = (c[0] - b[0]) * (Q[:, 1] - b[1]) - (c[1] - b[1]) * (Q[:, 0] - b[0])
                d3 = (a[0] - c[0]) * (Q[:, 1] - c[1]) - (a[1] - c[1]) * (Q[:, 0] - c[0])
                inside = (d1 >= 0) & (d2 >= 0) & (d3 >= 0)
                corner = (np.all(Q == a, axis=1) | np.all(Q == b, axis=1) | np.all(Q == c, axis=1))
                if not np.any(inside & ~corner):
                    tris.append((V[ia], V[ib], V[ic]))
                    del V[ib]
                    clipped = True
                    break
            i += 1
        if not clipped:
            # no clean ear (only for degenerate input): clip the most convex vertex so the
            # loop always terminates; the picture may show a sliver, nothing worse
            n = len(V)
            crs = [_cross(P[V[(j - 1) % n]], P[V[j]], P[V[(j + 1) % n]]) for j in range(n)]
            j = int(np.argmax(crs))
            if crs[j] > 0:
                tris.append((V[(j - 1) % n], V[j], V[(j + 1) % n]))
            del V[j]
        i = max(i - 1, 0)
    if len(V) == 3 and _cross(P[V[0]], P[V[1]], P[V[2]]) > 0:
        tris.append(tuple(V))
    return tris


def triangulate_polygon(rings) -> tuple[np.ndarray, np.ndarray]:
    """Rings (outer first, then holes; any orientation) -> (points (n, 2), triangles (m, 3)).
    Triangles are counter-clockwise and exactly cover the outer ring minus the holes."""
    rings = [np.asarray(r, float).reshape(-1, 2) for r in rings]
    P = np.concatenate(rings)
    starts = np.cumsum([0] + [len(r) for r in rings])
    idx = [list(range(starts[k], starts[k + 1])) for k in range(len(rings))]
    if _area2(rings[0]) < 0:
        idx[0].reverse()
    for k in range(1, len(rings)):
        if _area2(rings[k]) > 0:  # holes run clockwise
            idx[k].reverse()
    poly = _bridge_holes(P, idx[0], idx[1:]) if len(rings) > 1 else idx[0]
    tris = np.array(_ear_clip(P, poly), np.int64).reshape(-1, 3)
    return P, tris


def prism_mesh(prism):
    """One prism -> vertices (2n, 3) (bottom ring copies, then top), triangles."""
    P, caps = triangulate_polygon(prism.rings)
    n = len(P)
    verts = np.concatenate([np.column_stack([P, np.full(n, prism.zmin)]),
                            np.column_stack([P, np.full(n, prism.zmax)])])
    walls = []
    start = 0
    for r, ring in enumerate(prism.rings):
        k = np.arange(start, start + len(ring))
        # outward walls: walk the outer ring counter-clockwise and holes clockwise
        if (_area2(ring) > 0) != (r == 0):
            k = k[::-1]
        k1 = np.roll(k, -1)
        walls.append(np.column_stack([k, k1, k1 + n]))
        walls.append(np.column_stack([k, k1 + n, k + n]))
        start += len(ring)
    tris = np.concatenate([caps[:, ::-1], caps + n, *walls])
    return verts, tris


def obstacles_mesh(world):
    """All boxes and prisms of ``world`` -> vertices (V, 3), triangles (T, 3) and the top
    height of the obstacle each vertex belongs to (V,), for shading by height."""
    vs, ts, hs = [], [], []
    boxes = world.boxes
    offset = 0
    if len(boxes):
        v, t, owner = boxes_mesh(boxes)
        vs.append(v)
        ts.append(t)
        hs.append(boxes[owner, 5])
        offset = len(v)
    for p in world.prisms:
        v, t = prism_mesh(p)
        vs.append(v)
        ts.append(t + offset)
        hs.append(np.full(len(v), p.zmax))
        offset += len(v)
    if not vs:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0)
    return np.concatenate(vs), np.concatenate(ts), np.concatenate(hs)


# ---------------------------------------------------------------------- voxels
def _coarsen(occ: np.ndarray, f: int) -> np.ndarray:
    pad = [(0, (-s) % f) for s in occ.shape]
    o = np.pad(occ, pad)
    W, H, D = (s // f for s in o.shape)
    return o.reshape(W, f, H, f, D, f).any(axis=(1, 3, 5))


def _exposed_faces(occ: np.ndarray) -> list:
    """For each axis: (plane, u, v) integer lattice indices of faces between a blocked and
    a free (or outside) cell."""
    out = []
    for axis in range(3):
        o = np.moveaxis(occ, axis, 0)
        padded = np.pad(o, [(1, 1), (0, 0), (0, 0)])
        out.append((axis, np.argwhere(padded[1:] != padded[:-1])))
    return out


def count_exposed_faces(occ: np.ndarray) -> int:
    """Number of faces between a blocked and a free (or outside) cell, without copying."""
    total = 0
    for axis in range(3):
        o = np.moveaxis(occ, axis, 0)
        total += int(np.count_nonzero(o[1:] != o[:-1]) + np.count_nonzero(o[0]) + np.count_nonzero(o[-1]))
    return total


def voxel_mesh(voxels, max_faces: int = 200_000):
    """Blocked voxels -> vertices, triangles, vertex heights and the coarsening factor used."""
    occ = np.asarray(voxels.occ, bool)
    f = 1
    while count_exposed_faces(occ) > max_faces and max(occ.shape) > 1:
        f *= 2
        occ = _coarsen(np.asarray(voxels.occ, bool), f)
    corners = []
    for axis, faces in _exposed_faces(occ):
        u_ax, v_ax = [a for a in range(3) if a != axis]
        base = np.zeros((len(faces), 3), np.int64)
        base[:, axis] = faces[:, 0]
        base[:, u_ax] = faces[:, 1]
        base[:, v_ax] = faces[:, 2]
        du = np.zeros(3, np.int64)
        dv = np.zeros(3, np.int64)
        du[u_ax] = 1
        dv[v_ax] = 1
        corners.append(np.stack([base, base + du, base + du + dv, base + dv], axis=1))
    if not corners or sum(len(c) for c in corners) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0), f
    C = np.concatenate(corners).reshape(-1, 3)
    # faces share corners: store each lattice point once
    dims = np.asarray(occ.shape, np.int64) + 1
    key = (C[:, 0] * dims[1] + C[:, 1]) * dims[2] + C[:, 2]
    uniq, inv = np.unique(key, return_inverse=True)
    lattice = np.column_stack([uniq // (dims[1] * dims[2]), (uniq // dims[2]) % dims[1], uniq % dims[2]])
    quads = inv.reshape(-1, 4)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    verts = voxels.origin + lattice * (voxels.res * f)
    verts = np.minimum(verts, voxels.upper)  # padding of the last coarse block stays inside the grid
    return verts, tris, verts[:, 2].copy(), f
