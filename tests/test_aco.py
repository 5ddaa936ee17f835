"""ACO: paths that never enter a building, reproducible by seed, dead ends survived."""

import numpy as np
import pytest

import uavplan
from oracle import path_enters_obstacle
from uavplan.errors import InputError
from uavplan.world import VoxelGrid, World


def _voxel_world(occ):
    return World((0, 0, 0), occ.shape, voxels=VoxelGrid(occ))


@pytest.mark.parametrize("seed", [0, 5])
def test_paper_city_raw_and_smoothed_paths_are_free(seed):
    w = uavplan.paper_city(seed)
    r = uavplan.plan(w, method="aco", seed=seed)
    assert r.success, r.message
    assert np.array_equal(r.path[0], w.start) and np.array_equal(r.path[-1], w.goal)
    assert not path_enters_obstacle(w, r.path)
    assert not path_enters_obstacle(w, r.smoothed_path)
    assert r.extra["resolution"] == 5.0 and r.extra["arrivals"] > 0
    assert r.metrics["searched"] >= r.extra["arrivals"] * len(r.path) / 2
    best = [c for c in r.extra["best_length_per_iteration_m"] if c is not None]
    assert best == sorted(best, reverse=True)  # the best path is kept, never lost
    assert np.isclose(best[-1], r.extra["grid_cost_m"])


def test_reproducible_by_seed():
    w = uavplan.paper_city(2)
    a = uavplan.plan(w, method="aco", seed=11, n_iterations=5)
    b = uavplan.plan(w, method="aco", seed=11, n_iterations=5)
    c = uavplan.plan(w, method="aco", seed=12, n_iterations=5)
    assert a.success and np.array_equal(a.path, b.path) and a.metrics["searched"] == b.metrics["searched"]
    assert not (len(a.path) == len(c.path) and np.array_equal(a.path, c.path))


def test_dead_end_pocket_is_backed_out_of():
    # a cup open away from the goal sits right on the greedy line: ants walk into it and
    # must step back out (the cup is 1 cell thick, corner cutting is not allowed)
    occ = np.zeros((16, 9, 9), np.uint8)
    occ[8, 1:8, 1:8] = 1  # the cup's bottom faces the start
    occ[3:9, 1, 1:8] = 1
    occ[3:9, 7, 1:8] = 1
    occ[3:9, 1:8, 1] = 1
    occ[3:9, 1:8, 7] = 1
    w = _voxel_world(occ)
    r = uavplan.plan(w, (4.5, 4.5, 4.5), (14.5, 4.5, 4.5), method="aco", seed=0, n_ants=10, n_iterations=10)
    assert r.success and not path_enters_obstacle(w, r.path)
    assert r.extra["backtracks"] > 0  # some ants did get stuck and stepped back
    cells = np.floor(r.path).astype(int)
    assert len(np.unique(cells, axis=0)) == len(cells)  # a simple path (visited cells are tabu)


def test_unreachable_goal_fails_with_a_reason():
    occ = np.zeros((8, 8, 8), np.uint8)
    occ[4:7, 4:7, 4:7] = 1
    occ[5, 5, 5] = 0
    r = uavplan.plan(_voxel_world(occ), (0.5, 0.5, 0.5), (5.5, 5.5, 5.5), method="aco", n_iterations=2)
    assert not r.success and "no ant reached the goal" in r.message and len(r.path) == 0
    assert r.metrics["searched"] > 0


@pytest.mark.parametrize("opt", [{"rho": 0.0}, {"n_ants": 0}, {"beta": -1.0}, {"resolution": -2.0}])
def test_bad_parameters(opt):
    with pytest.raises(InputError):
        uavplan.plan(uavplan.paper_city(0), method="aco", **opt)


def test_reused_workspaces_leave_no_trace():
    """Scratch arrays are pooled per process: a search after another one (other world,
    same grid size) must give exactly what it gives on fresh arrays."""
    from uavplan.planners import _grid

    a, b = uavplan.paper_city(1), uavplan.paper_city(4)
    _grid._POOL.clear()
    fresh = {m: uavplan.plan(b, method=m, seed=3, smooth=False) for m in ("astar", "aco")}
    _grid._POOL.clear()
    for m in ("astar", "aco"):
        uavplan.plan(a, method=m, seed=3, smooth=False)
        again = uavplan.plan(uavplan.paper_city(4), method=m, seed=3, smooth=False)
        assert np.array_equal(again.path, fresh[m].path), m
        assert again.metrics["searched"] == fresh[m].metrics["searched"], m
