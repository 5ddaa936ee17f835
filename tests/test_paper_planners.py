"""RRT and dRRT on 200 seeded random cities: every raw and smoothed path is exact-checked."""

import numpy as np
import pytest

import uavplan
from oracle import first_bad_segment

N_CITIES = 200


@pytest.mark.parametrize("method", ["drrt", "rrt"])
def test_paths_on_200_cities_are_collision_free(method):
    successes = 0
    for seed in range(N_CITIES):
        w = uavplan.paper_city(seed)
        r = uavplan.plan(w, method=method, seed=seed)
        if not r.success:
            assert r.path.shape == (0, 3) and r.smoothed_path is None
            continue
        successes += 1
        assert np.array_equal(r.path[0], w.start)
        assert np.linalg.norm(r.path[-1] - w.goal) <= 5.0
        assert first_bad_segment(w, r.path) == -1, f"{method} raw path collides, city {seed}"
        sm = r.smoothed_path
        assert sm is not None and np.allclose(sm[0], w.start)
        assert np.linalg.norm(sm[-1] - w.goal) <= 5.0
        assert first_bad_segment(w, sm) == -1, f"{method} smoothed path collides, city {seed}"
        m = r.metrics
        assert m["waypoints"] == len(r.path) and m["success"]
        assert m["smoothed_length_m"] <= m["length_m"] + 1e-9 or r.extra["smoothing"]["fallback"]
    # both planners solve nearly every paper city (measured: 200/200 for both)
    assert successes >= 0.97 * N_CITIES


def test_same_seed_same_path_different_seed_differs():
    w = uavplan.paper_city(7)
    for method in ("drrt", "rrt"):
        a = uavplan.plan(w, method=method, seed=11)
        b = uavplan.plan(w, method=method, seed=11)
        c = uavplan.plan(w, method=method, seed=12)
        assert np.array_equal(a.path, b.path) and np.array_equal(a.smoothed_path, b.smoothed_path)
        assert not (len(a.path) == len(c.path) and np.array_equal(a.path, c.path))


def test_same_city_seed_same_city():
    assert np.array_equal(uavplan.paper_city(3).boxes, uavplan.paper_city(3).boxes)
    assert not np.array_equal(uavplan.paper_city(3).boxes, uavplan.paper_city(4).boxes)


def test_city_keeps_start_and_goal_free_and_blocks_the_line():
    blocked = 0
    for seed in range(100):
        w = uavplan.paper_city(seed)
        assert w.point_free(w.start) and w.point_free(w.goal)
        h = w.boxes[:, 5] - w.boxes[:, 2]
        assert h.min() >= 18 and h.max() <= 270
        blocked += not w.segment_free(w.start, w.goal)
    assert blocked >= 90  # the straight line is blocked in most cities (measured: see docs/city.md)
