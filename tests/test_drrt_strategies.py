"""Each dRRT strategy, shown by its effect on small hand-made worlds."""

import numpy as np
import pytest

import uavplan
from uavplan import Box, World
from oracle import path_enters_obstacle

EMPTY = World((0, 0, 0), (400, 100, 100))


def steps(path):
    return np.linalg.norm(np.diff(path, axis=0), axis=1)


def test_target_bias_goes_straight_in_open_space():
    # P_target = 1: every sample is the goal, so the tree is the straight line
    r = uavplan.plan(EMPTY, (10, 50, 10), (390, 50, 10), method="drrt", p_target=1.0, smooth=False)
    assert r.success and np.allclose(r.path[:, 1], 50) and np.allclose(r.path[:, 2], 10)
    assert r.metrics["searched"] == len(r.path)  # nothing explored off the line


def test_dynamic_step_grows_in_open_space_up_to_the_maximum():
    r = uavplan.plan(EMPTY, (10, 50, 10), (390, 50, 10), method="drrt", p_target=1.0, smooth=False)
    s = steps(r.path)
    # 10, then x1.2 each free step (10 -> 12 -> 14.4), capped at StepSize_max = 15
    assert np.allclose(s[:4], [10, 12, 14.4, 15])
    assert np.allclose(s[3:-1], 15)
    fixed = uavplan.plan(EMPTY, (10, 50, 10), (390, 50, 10), method="drrt", p_target=1.0,
                         dynamic_step=False, smooth=False)
    assert np.allclose(steps(fixed.path)[:-1], 10)


WALL = World((0, 0, 0), (200, 200, 100), [Box((95, 60, 0), (105, 140, 80))])


def test_step_shrinks_after_a_collision():
    # straight at the wall, then sliding along it: every goal-directed step collides, so
    # each sideways detour is e = 1.2 times shorter than the one before (eq. 2)
    r = uavplan.plan(WALL, (20, 100, 10), (180, 100, 10), method="drrt", p_target=1.0, smooth=False, seed=0)
    assert r.success
    s = steps(r.path)
    sideways = np.nonzero(np.abs(np.diff(r.path[:, 1])) > 1e-9)[0]
    slide = s[sideways[:5]]
    assert np.allclose(slide[1:] / slide[:-1], 1 / 1.2)
    # and once past the wall the step grows again in open space
    assert s[-2] > slide.min() * 1.2


def test_detour_priority_goes_around_not_over():
    """A wall 80 m tall and 80 m wide: dRRT detours horizontally (stays low) where plain
    greedy growth without the strategy has to climb or fails."""
    start, goal = (20, 100, 10), (180, 100, 10)
    for seed in range(10):
        r = uavplan.plan(WALL, start, goal, method="drrt", p_target=1.0, smooth=False, seed=seed)
        assert r.success and not path_enters_obstacle(WALL, r.path)
        assert r.path[:, 2].max() == pytest.approx(10.0)  # horizontal detour only: never climbed
        assert np.abs(r.path[:, 1] - 100).max() >= 40  # it went round the wall's end
    # without detour priority, the goal-only growth is stuck at the wall
    stuck = uavplan.plan(WALL, start, goal, method="drrt", p_target=1.0, detour=False, max_failed=200)
    assert not stuck.success


def test_detour_climbs_when_no_horizontal_way_exists():
    # a wall across the whole width: no horizontal way round, so the path climbs over it
    w = World((0, 0, 0), (200, 60, 100), [Box((95, 0, 0), (105, 60, 40))])
    for seed in range(5):
        r = uavplan.plan(w, (20, 30, 10), (180, 30, 10), method="drrt", smooth=False, seed=seed)
        assert r.success and not path_enters_obstacle(w, r.path)
        assert r.path[:, 2].max() >= 40


def test_vertical_fallback_follows_the_goal_height():
    # boxed in horizontally (a narrow shaft): the detour moves up towards a higher goal
    w = World((0, 0, 0), (100, 100, 100), [Box((0, 0, 0), (45, 100, 30)), Box((55, 0, 0), (100, 100, 30)),
                                           Box((45, 0, 0), (55, 45, 30)), Box((45, 55, 0), (55, 100, 30))])
    r = uavplan.plan(w, (50, 50, 5), (90, 90, 60), method="drrt", p_target=1.0, smooth=False, seed=0)
    assert r.success and not path_enters_obstacle(w, r.path)
    z = r.path[:, 2]
    assert np.all(np.diff(z[: np.argmax(z >= 30)]) >= 0)  # it only climbed out of the shaft


def test_classic_rrt_climbs_more_than_drrt_on_paper_cities():
    """The paper's 'vertical ascension' of RRT: dRRT's paths stay lower on average."""
    zr, zd = [], []
    for seed in range(20):
        w = uavplan.paper_city(seed)
        zr.append(uavplan.plan(w, method="rrt", seed=seed).path[:, 2].max())
        zd.append(uavplan.plan(w, method="drrt", seed=seed).path[:, 2].max())
    assert np.median(zd) < np.median(zr)


def test_detour_frame_axes_moves_along_world_axes():
    r = uavplan.plan(WALL, (20, 100, 10), (180, 100, 10), method="drrt", p_target=1.0, smooth=False,
                     detour_frame="axes", seed=0)
    assert r.success and not path_enters_obstacle(WALL, r.path)
