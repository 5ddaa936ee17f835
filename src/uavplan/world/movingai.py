"""Moving AI 3D voxel benchmarks (Brewer & Sturtevant, SoCS 2018): ``.3dmap`` worlds and
``.3dscen`` problem lists.

``X.3dmap``: a header ``voxel W H D``, then one ``x y z`` line per blocked voxel.  Voxel
(x, y, z) is the closed unit cube [x, x+1] x [y, y+1] x [z, z+1]; the world is the box
[0, W] x [0, H] x [0, D] with that :class:`VoxelGrid` (resolution 1, origin 0).

``X.3dscen``: ``version 1``, the map's file name, then one problem per line,
``sx sy sz gx gy gz optimal_cost ratio`` in cell indices (26-connected moves of cost 1,
sqrt 2, sqrt 3, no corner cutting).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import file_error
from .io import register_reader
from .model import VoxelGrid, World

#: refuse maps whose grid alone would exceed this many cells (about 2 GiB at one byte)
MAX_MAP_CELLS = 2 * 1024**3


def _read_lines(path: Path) -> list[str]:
    try:
        return path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise file_error(path, "not a UTF-8 text file") from None
    except FileNotFoundError:
        raise file_error(path, "no such file") from None


def _first_bad_line(path, lines, first: int, ncols: int, kinds, ranges=None) -> None:
    """Find and report the first line from index ``first`` that is not ``ncols`` numbers of
    ``kinds`` (int or float) within ``ranges``; called only when the fast parse failed."""
    for ln in range(first, len(lines)):
        parts = lines[ln].split()
        if not parts:
            continue
        if len(parts) != ncols:
            raise file_error(path, f"line {ln + 1}: expected {ncols} numbers, got {lines[ln]!r}")
        for c, (t, kind) in enumerate(zip(parts, kinds)):
            try:
                v = kind(t)
            except ValueError:
                what = "an integer" if kind is int else "a number"
                raise file_error(path, f"line {ln + 1}: column {c + 1} must be {what}, got {t!r}") from None
            if kind is float and not np.isfinite(v):
                raise file_error(path, f"line {ln + 1}: column {c + 1} must be finite, got {t!r}")
            if ranges is not None and c < len(ranges) and not (0 <= v < ranges[c]):
                if ranges[c] == np.inf:
                    raise file_error(path, f"line {ln + 1}: column {c + 1} must be a non-negative "
                                     f"cell index, got {t}")
                raise file_error(path, f"line {ln + 1}: coordinate {t} is outside 0..{ranges[c] - 1}")
    raise file_error(path, "malformed file")  # not reached when the fast parse was right to fail


def read_3dmap(path) -> World:
    """Read a Moving AI ``.3dmap`` into a voxel :class:`World` (see the module doc)."""
    path = Path(path)
    lines = _read_lines(path)
    if not lines:
        raise file_error(path, "line 1: empty file, expected 'voxel W H D'")
    head = lines[0].split()
    if len(head) != 4 or head[0].lower() != "voxel":
        raise file_error(path, f"line 1: expected 'voxel W H D', got {lines[0]!r}")
    try:
        dims = tuple(int(t) for t in head[1:])
    except ValueError:
        raise file_error(path, f"line 1: W H D must be integers, got {lines[0]!r}") from None
    if min(dims) < 1:
        raise file_error(path, f"line 1: W H D must be positive, got {lines[0]!r}")
    cells = dims[0] * dims[1] * dims[2]
    if cells > MAX_MAP_CELLS:
        raise file_error(path, f"line 1: a {dims[0]}x{dims[1]}x{dims[2]} grid ({cells:,} cells) "
                         f"exceeds the limit of {MAX_MAP_CELLS:,} cells")
    body = " ".join(lines[1:]).split()
    try:
        xyz = np.array(body, dtype=np.int64).reshape(-1, 3) if body else np.zeros((0, 3), np.int64)
        ok = len(body) % 3 == 0 and bool(np.all((xyz >= 0) & (xyz < np.array(dims))))
    except ValueError:
        ok = False
    if not ok or any(len(ln.split()) not in (0, 3) for ln in lines[1:]):
        _first_bad_line(path, lines, 1, 3, (int, int, int), dims)
    occ = np.zeros(dims, np.uint8)
    occ[xyz[:, 0], xyz[:, 1], xyz[:, 2]] = 1
    meta = {"source": str(path), "format": "movingai-3dmap", "blocked_voxels": int(occ.sum())}
    return World((0, 0, 0), dims, voxels=VoxelGrid(occ, np.zeros(3), 1.0), meta=meta)


@dataclass
class Scenario:
    """The problems of a ``.3dscen`` file, as arrays in file order."""

    map_name: str
    start: np.ndarray  # (N, 3) int64 cell indices
    goal: np.ndarray  # (N, 3) int64
    optimal_cost: np.ndarray  # (N,) float
    ratio: np.ndarray  # (N,) float: optimal cost / straight-line distance (as given)

    def __len__(self):
        return len(self.optimal_cost)


def read_3dscen(path) -> Scenario:
    """Read a Moving AI ``.3dscen`` problem list (see the module doc)."""
    path = Path(path)
    lines = _read_lines(path)
    if not lines or lines[0].split()[:1] != ["version"]:
        raise file_error(path, "line 1: expected 'version 1'")
    if lines[0].split() != ["version", "1"]:
        raise file_error(path, f"line 1: unsupported scenario version {lines[0]!r} (expected 'version 1')")
    if len(lines) < 2 or not lines[1].strip():
        raise file_error(path, "line 2: expected the map file name")
    map_name = lines[1].strip()
    rows = [ln for ln in lines[2:] if ln.strip()]
    kinds = (int,) * 6 + (float, float)
    try:
        a = np.array(" ".join(rows).split(), dtype=float)
        ok = all(len(r.split()) == 8 for r in rows) and bool(np.all(np.isfinite(a)))
        a = a.reshape(-1, 8)
        ok = ok and bool(np.all(a[:, :6] == np.round(a[:, :6]))) and bool(np.all(a[:, :6] >= 0))
        ok = ok and all("." not in t and "e" not in t.lower() for r in rows for t in r.split()[:6])
    except ValueError:
        ok = False
    if not ok:
        _first_bad_line(path, lines, 2, 8, kinds, (np.inf,) * 6)
    ints = a[:, :6].astype(np.int64)
    return Scenario(map_name, ints[:, :3], ints[:, 3:], a[:, 6].copy(), a[:, 7].copy())


register_reader(".3dmap", read_3dmap)
