"""Moving AI ``.3dmap`` -> ``uavplan.world/1`` with boxes.

A voxel world cannot be written as ``uavplan.world/1`` JSON (the format has boxes and
prisms only), so the blocked voxels are merged into axis-aligned boxes: runs along x, then
runs of equal x-runs along y into rectangles, then stacks of equal rectangles along z.
The union of the boxes is exactly the union of the closed voxel cubes, and so is its
inflation by the collision margin, so the converted world answers every point and
segment query as the voxel world does.  The map is read by :mod:`uavplan.world.movingai`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import file_error
from ..io import load_world
from ..model import Box, World
from ._build import ImportReport


def _runs_along_last(a: np.ndarray):
    """Runs of True along the last axis: (index tuple of the run's line, start, stop)."""
    pad = np.zeros(a.shape[:-1] + (1,), np.int8)
    d = np.diff(np.concatenate([pad, a.astype(np.int8), pad], axis=-1), axis=-1)
    s = np.nonzero(d == 1)
    e = np.nonzero(d == -1)
    # both come in C order, so the k-th start and the k-th stop belong to the same run
    return s[:-1], s[-1], e[-1]


def _merge(keys: np.ndarray, pos: np.ndarray, length: np.ndarray | None = None):
    """Merge items with equal ``keys`` rows whose ``pos`` follow each other (pos, pos + 1,
    ...).  Returns (keys, first pos, last pos + 1) of the merged groups."""
    order = np.lexsort((pos,) + tuple(keys[:, c] for c in reversed(range(keys.shape[1]))))
    k, p = keys[order], pos[order]
    brk = np.ones(len(p), bool)
    if len(p) > 1:
        brk[1:] = np.any(k[1:] != k[:-1], axis=1) | (p[1:] != p[:-1] + 1)
    first = np.nonzero(brk)[0]
    last = np.r_[first[1:], len(p)] - 1
    return k[first], p[first], p[last] + 1


def voxels_to_boxes(occ: np.ndarray) -> np.ndarray:
    """(N, 6) boxes in cell units (x0, y0, z0, x1, y1, z1) whose union is the blocked cells."""
    occ = np.asarray(occ, bool)
    if not occ.any():
        return np.zeros((0, 6))
    (y, z), x0, x1 = _runs_along_last(occ.transpose(1, 2, 0))
    # rectangles: equal (z, x0, x1) on consecutive y
    kz, ya, yb = _merge(np.column_stack([z, x0, x1]), y)
    # boxes: equal (x0, x1, y0, y1) on consecutive z
    kb, za, zb = _merge(np.column_stack([kz[:, 1], kz[:, 2], ya, yb]), kz[:, 0])
    return np.column_stack([kb[:, 0], kb[:, 2], za, kb[:, 1], kb[:, 3], zb]).astype(float)


def read(path, **_ignored):
    where = str(path)
    if not where.lower().endswith(".3dmap"):
        raise file_error(where, "the movingai importer reads .3dmap files")
    vw = load_world(path)
    v = vw.voxels
    if v is None:
        raise file_error(where, "no voxel grid in this map")
    cells = voxels_to_boxes(v.occ)
    boxes = np.tile(v.origin, 2)[None, :] + v.res * cells  # cell units -> metres (x0 y0 z0 x1 y1 z1)
    report = ImportReport("movingai", where)
    report.read = int(np.count_nonzero(v.occ))
    report.kept = report.read
    report.obstacles = len(boxes)
    report.extent = (vw.lo, vw.hi)
    report.notes.append(f"{report.read} blocked voxels merged into {len(boxes)} boxes")
    meta = dict(vw.meta)
    meta.update({"source": Path(where).name, "importer": "movingai",
                 "licence": "Open Data Commons Attribution (Brewer & Sturtevant, SoCS 2018)",
                 "import": report.to_dict()})
    world = World(vw.lo, vw.hi, [Box(b[:3], b[3:]) for b in boxes], start=vw.start, goal=vw.goal,
                  origin=vw.origin, meta=meta)
    return world, report
