"""B-spline smoothing never cuts into a building; metrics match hand computation."""

import numpy as np
import pytest

import uavplan
from uavplan import Box, World
from uavplan.metrics import path_metrics, resample, turning_angles
from uavplan.smoothing import bspline_smooth
from oracle import path_enters_obstacle


def test_smoothing_repairs_a_corner_cut():
    # an L-shaped path hugging a building's corner: the plain spline would cut the corner
    w = World((0, 0, 0), (100, 100, 50), [Box((20, 20, 0), (80, 80, 40))])
    path = np.array([[10, 50, 10], [19.9, 50, 10], [19.9, 19.9, 10], [50, 19.9, 10], [50, 5, 10]], float)
    assert not path_enters_obstacle(w, path)
    sm, info = bspline_smooth(w, path)
    assert not path_enters_obstacle(w, sm)
    assert info.repaired and info.raised > 0
    assert np.allclose(sm[0], path[0]) and np.allclose(sm[-1], path[-1])


def test_smoothing_without_obstacles_needs_no_repair():
    w = World((0, 0, 0), (100, 100, 50))
    path = np.array([[10, 10, 10], [50, 10, 10], [50, 50, 10], [90, 50, 20]], float)
    sm, info = bspline_smooth(w, path)
    assert not info.repaired and len(sm) > len(path)
    assert path_metrics(path, sm)["smoothed_length_m"] < path_metrics(path)["length_m"]


def test_smoothing_random_paths_never_collide():
    w = uavplan.paper_city(2)
    fallbacks = 0
    for seed in range(30):
        r = uavplan.plan(w, method="rrt", seed=seed, smooth=False)
        sm, info = bspline_smooth(w, r.path)
        assert not path_enters_obstacle(w, sm)
        fallbacks += info.fallback
    assert fallbacks <= 3


def test_turning_angles_by_hand():
    p = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [10, 10, 0], [20, 20, 0]], float)
    # 90 deg at (10,0), the duplicate point is skipped, 45 deg at (10,10)
    assert np.allclose(turning_angles(p), [90, 45])
    m = path_metrics(p)
    assert m["max_turn_deg"] == pytest.approx(90) and m["turns_over_45"] == 1
    assert m["length_m"] == pytest.approx(20 + np.sqrt(200))
    assert m["waypoints"] == 5


def test_yaw_ignores_climbs():
    p = np.array([[0, 0, 0], [10, 0, 0], [10, 0, 10], [20, 0, 10]], float)
    m = path_metrics(p)
    assert m["max_turn_deg"] == pytest.approx(90)
    assert m["max_yaw_change_deg"] == pytest.approx(0)  # heading never changed


def test_resample_spacing():
    p = np.array([[0, 0, 0], [25, 0, 0]], float)
    q = resample(p, 10)
    assert np.allclose(q[:, 0], [0, 10, 20, 25])


def test_spline_evaluator_matches_scipy():
    from scipy.interpolate import BSpline

    from uavplan.smoothing import _evaluate

    rng = np.random.default_rng(4)
    for n in (4, 5, 9, 40):
        ctrl = rng.uniform(0, 100, (n, 3))
        pts, _ = _evaluate(ctrl, 7)
        spans = n - 3
        t = np.concatenate([np.zeros(4), np.arange(1, spans) / spans, np.ones(4)])
        ref = BSpline(t, ctrl, 3)(np.linspace(0, 1, spans * 7 + 1))
        assert np.allclose(pts, ref, atol=1e-9)
