"""Voxelization of box/prism worlds: conservative, exact on cell borders, budgeted."""

import itertools

import numpy as np
import pytest

from oracle import path_enters_obstacle
from uavplan.errors import InputError, PlanningLimitError
from uavplan.planners._grid import MOVES, grid_for
from uavplan.world import Box, Prism, VoxelGrid, World
from uavplan.world.voxelize import grid_shape, voxelize


def _brute_box_cells(shape, org, res, lo, hi):
    """Cells whose closed cube meets the closed box, by direct interval tests."""
    out = np.zeros(shape, bool)
    for idx in itertools.product(*(range(s) for s in shape)):
        c0 = org + res * np.asarray(idx)
        c1 = c0 + res
        out[idx] = bool(np.all(c0 <= hi) and np.all(lo <= c1))
    return out


def test_box_cells_are_exactly_the_touched_ones():
    lo, hi = np.array([2.0, 3.0, 0.0]), np.array([5.5, 4.0, 3.2])
    w = World((0, 0, 0), (8, 8, 6), [Box(lo, hi)])
    g = voxelize(w, 1.0)
    assert g.shape == (8, 8, 6)
    assert np.array_equal(g.occ.astype(bool), _brute_box_cells(g.shape, w.lo, 1.0, lo, hi))
    # a face exactly on a cell border blocks the cells on both sides (closed solids touch)
    assert g.occ[1, 3, 0] and g.occ[5, 3, 0] and g.occ[2, 2, 0] and g.occ[2, 4, 0]
    assert not g.occ[6, 3, 0] and not g.occ[2, 5, 0]


def test_prism_with_hole_matches_shapely():
    shapely = pytest.importorskip("shapely")
    from shapely.geometry import Polygon, box

    outer = [(1.3, 1.1), (9.2, 1.7), (8.1, 9.4), (4.0, 6.0), (1.0, 8.7)]
    hole = [(3.1, 2.9), (6.2, 3.05), (5.0, 5.2)]
    pr = Prism((outer, hole), 1.0, 4.0)
    w = World((0, 0, 0), (10, 10, 5), [pr])
    res = 0.5
    g = voxelize(w, res)
    poly = Polygon(outer, [hole])
    nx, ny, nz = g.shape
    want2d = np.zeros((nx, ny), bool)
    for i in range(nx):
        for j in range(ny):
            want2d[i, j] = poly.intersects(box(i * res, j * res, (i + 1) * res, (j + 1) * res))
    for k in range(nz):
        touches_z = k * res <= 4.0 and 1.0 <= (k + 1) * res
        assert np.array_equal(g.occ[:, :, k].astype(bool), want2d & touches_z), k
    assert shapely is not None


def test_free_cell_moves_never_enter_an_obstacle():
    """The guarantee the grid planners rely on: a move between free cells whose bounding
    cube is free stays out of every obstacle (exact rational check)."""
    rng = np.random.default_rng(3)
    boxes = [Box(c, c + rng.uniform(0.3, 3.0, 3)) for c in rng.uniform(0, 9, (12, 3))]
    pr = Prism(([(2.2, 6.1), (5.3, 7.7), (3.1, 9.6)],), 0.4, 7.3)
    w = World((0, 0, 0), (12, 12, 10), boxes + [pr])
    grid, _ = grid_for(w, 0.7)
    free = np.argwhere(grid.occ.reshape(grid.padded) == 0) - 1
    picks = free[rng.choice(len(free), 300, replace=False)]
    checked = 0
    for c in picks:
        for m in MOVES[rng.choice(26, 4, replace=False)]:
            cube = [c + np.array(d) * m for d in itertools.product((0, 1), repeat=3)]
            if not all(np.all(x >= 0) and np.all(x < grid.shape) and grid.free(x) for x in cube):
                continue
            seg = grid.centres(np.array([c, c + m]))
            assert not path_enters_obstacle(w, seg)
            checked += 1
    assert checked > 200


def test_extent_not_a_multiple_blocks_the_overhang():
    w = World((0, 0, 0), (5, 4, 4))
    g = voxelize(w, 2.0)
    assert g.shape == (3, 2, 2)
    assert g.occ[2].all() and not g.occ[:2].any()


def test_voxel_world_same_grid_is_copied_and_other_grids_touch():
    occ = np.zeros((4, 4, 4), np.uint8)
    occ[1, 2, 3] = 1
    w = World((0, 0, 0), (4, 4, 4), voxels=VoxelGrid(occ))
    assert np.array_equal(voxelize(w, 1.0).occ, occ)
    g2 = voxelize(w, 2.0)
    # voxel [1, 2] x [2, 3] x [3, 4] touches x = 2 and y = 2, the borders of the 2 m cells
    assert g2.occ[:, :, 1].all() and not g2.occ[:, :, 0].any()


def test_budget_is_checked_before_allocating():
    w = World((0, 0, 0), (500, 500, 500))
    with pytest.raises(PlanningLimitError, match="budget"):
        voxelize(w, 0.01)  # 1.25e11 cells: refused at once, not an out-of-memory crash
    with pytest.raises(PlanningLimitError, match="budget"):
        voxelize(w, 5.0, budget_bytes=1000)
    assert grid_shape(w, 5.0) == (100, 100, 100)


@pytest.mark.parametrize("res", [0, -1, float("nan"), "x"])
def test_bad_resolution(res):
    with pytest.raises(InputError, match="resolution"):
        voxelize(World((0, 0, 0), (1, 1, 1)), res)
