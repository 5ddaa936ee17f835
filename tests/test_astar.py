"""A*: optimal on Moving AI maps and against an independent Dijkstra, never through an
obstacle, limits that end the search with a reason."""

import itertools
import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

import uavplan
from oracle import path_enters_obstacle
from uavplan.errors import InputError
from uavplan.planners._grid import MOVES, grid_for
from uavplan.planners.astar import search_cells
from uavplan.world import Box, VoxelGrid, World
from uavplan.world.movingai import read_3dmap, read_3dscen


def _voxel_world(occ):
    return World((0, 0, 0), occ.shape, voxels=VoxelGrid(occ))


def _check_cell_path(world, grid, cells, cost):
    """Unit 26-moves whose bounding cubes are free, summing to ``cost``; the world-space
    segments between consecutive centres are free."""
    d = np.diff(cells, axis=0)
    assert np.all(np.abs(d) <= 1) and np.all(np.abs(d).sum(axis=1) >= 1)
    assert math.isclose(np.sqrt(np.abs(d).sum(axis=1)).sum(), cost, abs_tol=1e-9)
    for c, m in zip(cells[:-1], d):
        for corner in itertools.product((0, 1), repeat=3):
            assert grid.free(c + m * np.array(corner))
    assert world.path_free(grid.centres(cells))


@pytest.mark.parametrize("name", ["Simple", "Complex"])
def test_movingai_optimal_costs(shared_data, name):
    base = shared_data / "movingai3d"
    world = read_3dmap(base / f"{name}.3dmap")
    scen = read_3dscen(base / f"{name}.3dmap.3dscen")
    grid, _ = grid_for(world, 0)
    picks = np.linspace(0, len(scen) - 1, 200).astype(int)  # 200 problems across the whole file
    for i in picks:
        why, cells, cost, expanded, _ = search_cells(grid, scen.start[i], scen.goal[i])
        assert why is None, (i, why)
        assert abs(cost - scen.optimal_cost[i]) <= 1e-4, (i, cost, scen.optimal_cost[i])
        assert np.array_equal(cells[0], scen.start[i]) and np.array_equal(cells[-1], scen.goal[i])
        assert expanded >= len(cells)
        if i % 10 == 0:
            _check_cell_path(world, grid, cells, cost)
    # a few of them through the front door, raw path checked exactly
    for i in picks[::50]:
        r = uavplan.plan(world, scen.start[i] + 0.5, scen.goal[i] + 0.5, method="astar", smooth=False)
        assert r.success and abs(r.metrics["length_m"] - scen.optimal_cost[i]) <= 1e-4
        assert not path_enters_obstacle(world, r.path)


def _dijkstra_cost(occ, s, t):
    """Independent reference: scipy Dijkstra over all allowed moves of the grid."""
    X, Y, Z = occ.shape
    idx = np.arange(occ.size).reshape(occ.shape)
    rows, cols, w = [], [], []
    free = occ == 0
    for m in MOVES:
        ok = free.copy()
        for corner in itertools.product((0, 1), repeat=3):
            sh = np.array(corner) * m
            if not sh.any():
                continue
            shifted = np.zeros_like(free)
            src = tuple(slice(max(0, -a), min(n, n - a)) for a, n in zip(sh, occ.shape))
            dst = tuple(slice(max(0, a), min(n, n + a)) for a, n in zip(sh, occ.shape))
            shifted[src] = free[dst]
            ok &= shifted
        a = np.argwhere(ok)
        rows.append(idx[tuple(a.T)])
        cols.append(idx[tuple((a + m).T)])
        w.append(np.full(len(a), np.sqrt(np.abs(m).sum())))
    g = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(occ.size,) * 2)
    d = dijkstra(g.tocsr(), indices=idx[tuple(s)])
    return d[idx[tuple(t)]]


def test_optimal_against_dijkstra_on_random_grids():
    rng = np.random.default_rng(7)
    for trial in range(6):
        occ = (rng.random((14, 12, 10)) < 0.3).astype(np.uint8)
        free = np.argwhere(occ == 0)
        s, t = free[rng.choice(len(free), 2, replace=False)]
        w = _voxel_world(occ)
        grid, _ = grid_for(w, 0)
        ref = _dijkstra_cost(occ, s, t)
        why, cells, cost, _, _ = search_cells(grid, s, t)
        if np.isinf(ref):
            assert cells is None and "no path" in why
        else:
            assert why is None and abs(cost - ref) <= 1e-9
            _check_cell_path(w, grid, cells, cost)


def test_no_path_where_cells_are_blocked():
    occ = np.zeros((9, 9, 9), np.uint8)
    occ[3:8, 3:8, 3:8] = 1
    occ[4:7, 4:7, 4:7] = 0  # a hollow shell around the goal
    w = _voxel_world(occ)
    r = uavplan.plan(w, (0.5, 0.5, 0.5), (5.5, 5.5, 5.5), method="astar")
    assert not r.success and "no path" in r.message and len(r.path) == 0
    assert r.metrics["searched"] == int((occ == 0).sum()) - 27  # every reachable cell, once
    with pytest.raises(InputError, match="inside an obstacle"):
        uavplan.plan(w, (3.5, 3.5, 3.5), (0.5, 0.5, 0.5), method="astar")


def test_no_corner_cutting_by_default():
    occ = np.zeros((2, 2, 1), np.uint8)
    occ[1, 0, 0] = 1  # the diagonal (0,0) -> (1,1) would graze this cell
    w = _voxel_world(occ)
    r = uavplan.plan(w, (0.5, 0.5, 0.5), (1.5, 1.5, 0.5), method="astar", smooth=False)
    assert r.success and np.isclose(r.metrics["length_m"], 2.0)
    # in a voxel world the cut diagonal touches the blocked voxel, so it stays refused
    r2 = uavplan.plan(w, (0.5, 0.5, 0.5), (1.5, 1.5, 0.5), method="astar", smooth=False,
                      allow_corner_cutting=True)
    assert np.isclose(r2.metrics["length_m"], 2.0)


def test_corner_cutting_when_the_segment_is_free():
    # a box that blocks a cell of the 2 m grid without reaching the diagonal
    w = World((0, 0, 0), (4, 4, 2), [Box((2.5, 0.0, 0.0), (4.0, 1.0, 2.0))])
    kw = dict(method="astar", smooth=False, resolution=2.0)
    cut = uavplan.plan(w, (1, 1, 1), (3, 3, 1), allow_corner_cutting=True, **kw)
    plain = uavplan.plan(w, (1, 1, 1), (3, 3, 1), **kw)
    assert np.isclose(cut.metrics["length_m"], 2 * math.sqrt(2)) and np.isclose(plain.metrics["length_m"], 4.0)
    assert not path_enters_obstacle(w, cut.path)


def test_limits_end_the_search_with_a_reason():
    occ = np.zeros((70, 70, 70), np.uint8)
    occ[60:, 60:, 60:] = 1
    occ[62:68, 62:68, 62:68] = 0  # unreachable pocket: the search floods ~330k cells
    w = _voxel_world(occ)
    r = uavplan.plan(w, (0.5, 0.5, 0.5), (65.5, 65.5, 65.5), method="astar", max_expansions=1000)
    assert not r.success and "node limit" in r.message and r.metrics["searched"] == 1000
    r = uavplan.plan(w, (0.5, 0.5, 0.5), (65.5, 65.5, 65.5), method="astar", time_limit_s=1e-6)
    assert not r.success and "time limit" in r.message
    with pytest.raises(InputError, match="max_expansions"):
        uavplan.plan(w, (0.5, 0.5, 0.5), (1.5, 1.5, 1.5), method="astar", max_expansions=0)


def test_memory_budget_refuses_huge_grids():
    w = World((0, 0, 0), (500, 500, 500))
    with pytest.raises(uavplan.errors.PlanningLimitError, match="budget"):
        uavplan.plan(w, (1, 1, 1), (400, 400, 400), method="astar", resolution=0.05)


@pytest.mark.parametrize("seed", [0, 3])
def test_paper_city_paths_are_free_and_exact_at_the_ends(seed):
    w = uavplan.paper_city(seed)
    r = uavplan.plan(w, method="astar")
    assert r.success, r.message
    assert np.array_equal(r.path[0], w.start) and np.array_equal(r.path[-1], w.goal)
    assert not path_enters_obstacle(w, r.path)
    assert r.smoothed_path is not None and not path_enters_obstacle(w, r.smoothed_path)
    assert r.metrics["searched"] > 0 and r.extra["resolution"] == 2.0
    # the grid is cached on the world; a second run is identical
    r2 = uavplan.plan(w, method="astar")
    assert r2.extra["grid_cached"] and np.array_equal(r.path, r2.path)
    # the raw path is no shorter than the straight line, and the grid cost matches it
    assert r.metrics["length_m"] >= np.linalg.norm(w.goal - w.start)


def test_endpoint_off_centre_in_a_blocked_cell_uses_a_neighbour():
    # the start is free but its 2 m cell is touched by a box: a neighbouring cell is used
    w = World((0, 0, 0), (20, 20, 20), [Box((0, 0, 0), (1.5, 20, 20))], start=(1.6, 5.0, 5.0),
              goal=(15, 15, 15))
    r = uavplan.plan(w, method="astar", resolution=2.0)
    assert r.success and np.array_equal(r.path[0], w.start)
    assert r.path[1][0] == 3.0  # centre of the first free column of cells
    assert not path_enters_obstacle(w, r.path)


def test_record_cells_returns_the_expanded_cells_for_viewers(tmp_path):
    import json

    from cli_util import run_cli

    w = uavplan.paper_city(4)
    plain = uavplan.plan(w, method="astar")
    rec = uavplan.plan(w, method="astar", record_cells=True)
    assert plain.tree is None and np.array_equal(plain.path, rec.path)
    cells = rec.tree["cells"]
    assert 0 < len(cells) <= min(rec.metrics["searched"], 20_000)
    assert w.points_free(cells).all()  # expanded cells are free cells (their centres)
    # the start cell is expanded first; with fewer expansions than the cap all are kept
    small = uavplan.World((0, 0, 0), (40, 40, 20))
    r = uavplan.plan(small, (1, 1, 1), (39, 39, 1), method="astar", record_cells=True)
    assert len(r.tree["cells"]) == r.metrics["searched"]
    # `uavplan plan --tree` asks for them, so they reach the result file (and the viewer)
    out = tmp_path / "a.json"
    p = run_cli("plan", "--planner", "astar", "--tree", "--out", out)
    assert p.returncode == 0, p.stderr
    assert len(json.loads(out.read_text())["tree"]["cells"]) > 0
