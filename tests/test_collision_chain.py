"""The collision layer's shortcuts give the answers of the plain tests (issue 12, i12p).

* ``chain_free`` (a short arc tested against the obstacles of the cells round it, looked
  up once) equals ``segment_free`` on every segment, on box, prism and voxel worlds, with
  and without clearance, for arcs at box corners and for long chains (segment by segment).
* The segment test's comparisons-only reject of boxes keeps the kernels sound: a segment
  called free enters no box (exact oracle) and, in a world keeping a clearance, keeps it
  (exact distance), on segments made to touch faces, run along them and stop at them.
* ``build_model`` builds one index: the model is what two builds gave, the boxes in the
  index's tile order, every cell listing its boxes.
"""

from __future__ import annotations

from fractions import Fraction as Fr

import numpy as np
import pytest

import oracle
from uavplan import Box, Prism, World
from uavplan.postprocess.geometry import ARC_STEP_RAD, arc_points, corner
from uavplan.world import collision as C
from uavplan.world.families import family_world


def _plain(cm, pts):
    return all(C.segment_free(cm, *pts[i], *pts[i + 1]) for i in range(len(pts) - 1))


def _near_box_point(rng, w):
    B = w.boxes
    k = rng.integers(len(B))
    lo, hi = B[k, :3], B[k, 3:]
    p = lo + (hi - lo) * rng.uniform(-0.2, 1.2, 3)
    if rng.random() < 0.5:  # on a face or an edge
        for a in rng.choice(3, rng.integers(1, 3), replace=False):
            p[a] = (lo if rng.random() < 0.5 else hi)[a]
    return p


@pytest.mark.parametrize("family, seed, clearance", [("manhattan", 0, 0.0), ("manhattan", 1, 2.0),
                                                     ("helsinki-10", 0, 0.0), ("helsinki-10", 1, 1.5),
                                                     ("movingai", 0, 0.0), ("overhang", 2, 1.0),
                                                     ("dense", 3, 0.0)])
def test_chain_free_is_segment_free_on_every_segment(family, seed, clearance):
    w = family_world(family, seed).with_clearance(clearance)
    cm = w.model
    rng = np.random.default_rng(seed + 17)
    u_in, u_out, buf = np.empty(3), np.empty(3), np.empty((int(np.pi / ARC_STEP_RAD) + 4, 3))
    kinds = {"arc": [0, 0], "walk": [0, 0]}
    for t in range(1500):
        if t % 2 == 0:  # an arc at a corner, as the post-processor asks
            v = _near_box_point(rng, w) if len(w.boxes) and rng.random() < 0.7 else rng.uniform(w.lo, w.hi)
            a = v + rng.normal(0, 1, 3) * [30, 30, 3]
            c = v + rng.normal(0, 1, 3) * [30, 30, 3]
            phi = corner(a, v, c, u_in, u_out)
            n = arc_points(v, u_in, u_out, phi, rng.uniform(2, 20), ARC_STEP_RAD, buf)
            if n == 0:
                continue
            pts, kind = np.ascontiguousarray(buf[:n]), "arc"
        else:  # a random walk, short steps to long ones (long: segment by segment)
            n = int(rng.integers(2, 12))
            step = rng.choice([0.5, 3.0, 40.0, 300.0])
            pts = rng.uniform(w.lo, w.hi) + np.cumsum(rng.normal(0, 1, (n, 3)) * step * [1, 1, 0.2], axis=0)
            pts, kind = np.ascontiguousarray(pts), "walk"
        got = bool(C.chain_free(cm, pts, 0, len(pts)))
        assert got == _plain(cm, pts), (family, seed, clearance, pts.tolist())
        kinds[kind][got] += 1
    # both answers were exercised for both kinds of chain
    assert min(kinds["arc"]) > 20 and min(kinds["walk"]) > 20, kinds


def test_chain_free_sub_range_and_bounds():
    w = World((0, 0, 0), (100, 100, 50), [Box((40, 40, 0), (60, 60, 30))])
    cm = w.model
    pts = np.array([[10.0, 10, 5], [30, 30, 5], [50, 50, 5], [90, 90, 5], [95, 95, 5]])
    assert not C.chain_free(cm, pts, 0, 5)
    assert C.chain_free(cm, pts, 0, 2) and C.chain_free(cm, pts, 3, 5)
    assert C.chain_free(cm, pts, 2, 3)  # one point: no segment (a point inside is segment_free's question)
    out = pts.copy()
    out[4, 2] = 60.0  # above the bounds
    assert not C.chain_free(cm, out, 3, 5) and not C.segment_free(cm, *out[3], *out[4])


@pytest.mark.parametrize("clearance", [0.0, 2.0])
def test_box_reject_keeps_the_segment_test_sound(clearance):
    rng = np.random.default_rng(5)
    boxes = []
    for _ in range(12):
        lo = rng.uniform(0, 180, 3) * [1, 1, 0.2]
        boxes.append(Box(lo, lo + rng.uniform(2, 25, 3)))
    w = World((0, 0, 0), (220, 220, 80), boxes).with_clearance(clearance)
    free = blocked = 0
    for _ in range(1500):
        p = _near_box_point(rng, w)
        if rng.random() < 0.5:  # along a face: one coordinate kept
            q = p.copy()
            a = rng.integers(3)
            q[(a + 1) % 3] += rng.uniform(-15, 15)
        else:
            q = _near_box_point(rng, w) if rng.random() < 0.5 else p + rng.normal(0, 6, 3)
        p, q = np.clip(p, w.lo, w.hi), np.clip(q, w.lo, w.hi)
        if w.segment_free(p, q):
            free += 1
            assert oracle.first_bad_segment(w, [p, q]) == -1, (p.tolist(), q.tolist())
            if clearance:
                assert oracle.min_box_distance2(w, [p, q], 2 * clearance) >= Fr(clearance) ** 2, (p, q)
        else:
            blocked += 1
    assert free > 100 and blocked > 100, (free, blocked)


def _two_build_model(w):
    """The model as it was built before (issue 12, i12p): an index on the boxes in their
    given order, then a second one on the boxes in tile order with the first's cell."""
    prisms = w.prisms
    pb = np.array([[*p.bbox[0][:2], *p.bbox[1][:2]] for p in prisms], float).reshape(-1, 4)
    boxes = np.asarray(w.boxes, float).reshape(-1, 6)
    bb2 = np.concatenate([boxes[:, [0, 1, 3, 4]], pb])
    margin = w.model[0][C.F_MARGIN]  # the round-off margin (no clearance)
    org, cell, dims, start, items = C.build_index(bb2, w.lo, w.hi, margin)
    if len(boxes) > 1 and dims[0] > 0:
        ci = np.clip(((boxes[:, 0] + boxes[:, 3]) / 2 - org[0]) // cell, 0, dims[0] - 1).astype(np.int64)
        cj = np.clip(((boxes[:, 1] + boxes[:, 4]) / 2 - org[1]) // cell, 0, dims[1] - 1).astype(np.int64)
        perm = np.argsort(C.index_cell(ci, cj, int(dims[1])), kind="stable")
        boxes = boxes[perm]
        bb2 = np.concatenate([boxes[:, [0, 1, 3, 4]], pb])
        org, cell, dims, start, items = C.build_index(bb2, w.lo, w.hi, margin, cell)
    return boxes, cell, dims, start, items


@pytest.mark.parametrize("family, seed", [("manhattan", 0), ("dense", 1), ("helsinki-10", 0), ("paper", 2),
                                          ("metropolis", 0)])
def test_one_index_build_gives_the_two_build_model(family, seed):
    w = family_world(family, seed)
    F, I = w.model
    boxes, cell, dims, start, items = _two_build_model(w)
    nb = int(I[C.I_NBOX])
    assert F[C.F_CELL] == cell and [int(I[C.I_NX]), int(I[C.I_NY])] == dims.tolist()
    assert np.array_equal(F[int(I[C.I_BOXES]): int(I[C.I_BOXES]) + 6 * nb], boxes.ravel())
    s0, i0 = int(I[C.I_IXSTART]), int(I[C.I_IXITEMS])
    assert np.array_equal(I[s0: s0 + len(start)], start)
    assert np.array_equal(I[i0: i0 + len(items)], items)


def test_small_worlds_index_every_obstacle_in_its_cells():
    """Worlds of 0 to 7 obstacles (the replanner's pop-up worlds): the grid's cell is 1.5x
    the median footprint size, and every cell lists exactly the obstacles whose padded
    footprint box overlaps it, in increasing order."""
    rng = np.random.default_rng(9)
    for n in range(8):
        obs = []
        for _ in range(n):
            lo = rng.uniform(0, 300, 3) * [1, 1, 0]
            obs.append(Box(lo, lo + rng.uniform(1, 40, 3)))
        if n % 3 == 2:
            obs.append(Prism(([[10, 10], [50, 12], [30, 45]],), 0, 20))
        w = World((0, 0, 0), (400, 350, 100), obs)
        F, I = w.model
        nx, ny = int(I[C.I_NX]), int(I[C.I_NY])
        if not obs:
            assert nx == ny == 0
            continue
        nb = int(I[C.I_NBOX])
        boxes = F[int(I[C.I_BOXES]): int(I[C.I_BOXES]) + 6 * nb].reshape(-1, 6)
        pb = F[int(I[C.I_PBBOX]): int(I[C.I_PBBOX]) + 4 * int(I[C.I_NPRISM])].reshape(-1, 4)
        bb = np.concatenate([boxes[:, [0, 1, 3, 4]], pb])
        sizes = np.maximum(bb[:, 2:] - bb[:, :2], 1e-9)
        assert F[C.F_CELL] == max(float(np.median(sizes)) * 1.5, float(np.sqrt(400 * 350 / 4e6)), 1e-3)
        cell, ox, oy = F[C.F_CELL], F[C.F_IXORG], F[C.F_IXORG + 1]
        slack = 1e-9 * cell + F[C.F_MARGIN]
        st, it = int(I[C.I_IXSTART]), int(I[C.I_IXITEMS])
        for i in range(nx):
            for j in range(ny):
                c = int(C.index_cell(i, j, ny))
                listed = I[it + I[st + c]: it + I[st + c + 1]].tolist()
                assert listed == sorted(listed)
                x0, x1 = ox + i * cell, ox + (i + 1) * cell
                y0, y1 = oy + j * cell, oy + (j + 1) * cell
                e = 1e-6  # cells at the edge of the grid also list what lies beyond it
                loose = {k for k, b in enumerate(bb)
                         if (b[0] - slack <= x1 + e or i == nx - 1) and (b[2] + slack >= x0 - e or i == 0)
                         and (b[1] - slack <= y1 + e or j == ny - 1) and (b[3] + slack >= y0 - e or j == 0)}
                strict = {k for k, b in enumerate(bb) if b[0] - slack < x1 - e and b[2] + slack > x0 + e
                          and b[1] - slack < y1 - e and b[3] + slack > y0 + e}
                assert strict <= set(listed) <= loose, (n, i, j)
