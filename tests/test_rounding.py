"""The rounded curve a path is flown along (flight/_rounding.py, time_parametrize(round_m=),
fly): exact against a convolution written here, through its corners, checked free sample
chord by sample chord, and a flight time that no longer depends on the sample rate."""

import json

import numpy as np
import pytest

import uavplan
from oracle import first_bad_segment
from test_trajectory import M100, assert_limits
from uavplan.errors import InputError
from uavplan.flight._rounding import RoundedCurve
from uavplan.flight.fly import ROUND_M
from uavplan.flight.trajectory import time_parametrize
from uavplan.world.endpoints import segments_clear
from uavplan.world.model import Box, World


def _arc_lengths(P):
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))))


def _convolved(P, S, w, x):
    """The triangle-window convolution of the polyline at arc length x, by quadrature, with
    the polyline extended past both ends by odd reflection (no code shared with the kernel)."""
    u = np.linspace(-w, w, 40001)
    K = (w - np.abs(u)) / w ** 2
    y = x + u
    a, b = S[0], S[-1]
    yr = np.where(y < a, 2 * a - y, np.where(y > b, 2 * b - y, y))
    p = np.stack([np.interp(yr, S, P[:, c]) for c in range(3)], axis=-1)
    p = np.where((y < a)[:, None], 2 * P[0] - p, p)
    p = np.where((y > b)[:, None], 2 * P[-1] - p, p)
    return np.trapezoid(K[:, None] * p, u, axis=0)


def test_the_curve_is_the_convolution_and_passes_through_its_corners():
    rng = np.random.default_rng(3)
    P = np.cumsum(rng.normal(size=(25, 3)), axis=0) * 4.0
    S = _arc_lengths(P)
    one = RoundedCurve(P, S, 1.5, split_deg=180.0)  # one piece: every vertex rounded
    assert len(one.win) == 1 and one.win[0] == 1.5
    xs = np.sort(np.concatenate((rng.uniform(0, S[-1], 40), [0.0, 0.4, S[-1] - 0.3, S[-1]])))
    ref = np.array([_convolved(P, S, 1.5, x) for x in xs])
    assert np.abs(one.at(xs) - ref).max() < 1e-6
    # pieces end at the corners sharper than the threshold: those stay exact vertices
    cut = RoundedCurve(P, S, 1.5, split_deg=60.0)
    assert len(cut.win) > 1
    assert np.abs(cut.at(cut.starts) - P[cut.bounds]).max() < 1e-9


@pytest.mark.parametrize("split_deg", [180.0, 60.0, 20.0])
def test_the_grid_is_fine_where_the_curve_bends_and_exact_along_its_straight_chords(split_deg):
    """The curve's grid keeps only the two ends of a stretch whose window sees one straight
    segment: between any two consecutive grid points farther apart than the spacing, the
    convolution written here (no code shared) lies on their chord; everywhere else they are
    at most the spacing apart, and every piece bound is a grid point."""
    rng = np.random.default_rng(11)
    legs = rng.uniform(0.5, 60.0, 14) * np.array([1.0, 0.3] * 7)  # long legs and short ones
    ang = np.cumsum(rng.uniform(-1.2, 1.2, 14))
    P = np.vstack(([0.0, 0, 10], np.cumsum(np.stack([legs * np.cos(ang), legs * np.sin(ang),
                                                      rng.uniform(-2, 2, 14)], axis=1), axis=0) + [0, 0, 10]))
    S = _arc_lengths(P)
    c = RoundedCurve(P, S, 2.0, split_deg=split_deg)
    h = 0.2
    x = c.grid(h)
    assert x[0] == 0.0 and x[-1] == S[-1] and np.all(np.diff(x) > 0)
    assert np.all(np.isin(c.starts, x))
    gaps = np.nonzero(np.diff(x) > h * (1 + 1e-9))[0]
    assert gaps.size > 0  # the long legs have straight middles
    pts = c.at(x)
    for k in gaps:
        a, b = pts[k], pts[k + 1]
        for y in np.linspace(x[k], x[k + 1], 7)[1:-1]:
            # one piece: the convolution written here; several: the kernel itself (the
            # reference has no pieces), which the first test checks against it
            q = _convolved(P, S, 2.0, y) if len(c.win) == 1 else c.at(np.array([y]))[0]
            t = np.dot(q - a, b - a) / np.dot(b - a, b - a)
            assert 0.0 < t < 1.0
            assert np.linalg.norm(q - (a + t * (b - a))) < 1e-6
        # and no vertex of the polyline lies inside the gap: one straight segment spans it
        assert not np.any((S > x[k]) & (S < x[k + 1]))


def test_a_single_kink_is_cut_by_a_third_of_the_window_times_its_half_angle_sine():
    theta = np.radians(20.0)
    P = np.array([[0.0, 0, 10], [50, 0, 10], [50 + 50 * np.cos(theta), 50 * np.sin(theta), 10]])
    S = _arc_lengths(P)
    w = 2.0
    c = RoundedCurve(P, S, w)
    q = c.at(np.array([50.0]))[0]
    assert np.linalg.norm(q - P[1]) == pytest.approx(w / 3 * np.sin(theta / 2), rel=1e-9)
    # straight far from the kink: the curve is the polyline there
    far = np.array([10.0, 47.9, 52.1, 90.0])
    exact = np.stack([np.interp(far, S, P[:, k]) for k in range(3)], axis=-1)
    assert np.abs(c.at(far) - exact).max() < 1e-9


def test_flight_time_no_longer_depends_on_the_sample_rate():
    """A planned and densified path: flown along the rounded curve, 10 Hz and 50 Hz give
    flight times within 5 % and each meets the limits at its own rate; on the polyline
    the finer rate is several times slower (every densified vertex a kink)."""
    w = uavplan.paper_city(1)
    r = uavplan.plan(w, method="drrt_plus", seed=1)
    f10 = uavplan.fly(r, world=w, dt=0.1)
    f50 = uavplan.fly(r, world=w, dt=0.02)
    assert f10.success and f50.success
    t10, t50 = f10.trajectory.duration, f50.trajectory.duration
    assert abs(t50 / t10 - 1.0) < 0.05
    assert_limits(f10.trajectory, M100)
    assert_limits(f50.trajectory, M100)
    for f in (f10, f50):
        assert first_bad_segment(w, f.trajectory.p) == -1
        assert f.extra["rounding"]["round_blocked"] == 0
    from uavplan.flight.fly import flight_geometry

    P, _, _ = flight_geometry(r, w)
    poly10, poly50 = time_parametrize(P, dt=0.1), time_parametrize(P, dt=0.02)
    assert poly50.duration > 2.0 * poly10.duration > 2.0 * t10


def test_a_rounded_piece_that_would_enter_a_building_is_flown_with_a_smaller_window():
    # a 10 deg crest over a thin pillar 5 cm below it: the 2 m window cuts the crest by
    # 5.8 cm and enters the pillar, a quarter of it does not
    h = 50 * np.tan(np.radians(5.0))
    w = World((0, 0, 0), (100, 100, 50), [Box((49.9, 0, 0), (50.1, 49.95, 40))])
    P = np.array([[0.0, 50 - h, 10], [50, 50, 10], [100, 50 - h, 10]])
    assert first_bad_segment(w, P) == -1
    unchecked = time_parametrize(P, round_m=2.0)
    assert first_bad_segment(w, unchecked.p) != -1  # what the check is for
    tr = time_parametrize(P, round_m=2.0, free=lambda a, b: segments_clear(w, a, b))
    assert tr.info["round_reduced"] == 1 and tr.info["round_blocked"] == 0  # one stretch
    assert first_bad_segment(w, tr.p) == -1
    f = uavplan.fly(P, world=w)
    assert f.success and f.extra["rounding"]["round_reduced"] == 1
    assert first_bad_segment(w, f.trajectory.p) == -1
    assert_limits(f.trajectory, M100)


def test_a_goal_on_a_roof_is_flown_along_its_escape_leg():
    w = World((0, 0, 0), (200, 100, 60), [Box((120, 30, 0), (160, 70, 30))])
    r = uavplan.plan(w, (10, 50, 10), (140, 50, 30), method="drrt_plus", seed=0)
    assert r.success
    f = uavplan.fly(r, world=w, dt=0.05)
    assert f.success, f.message
    assert f.extra["rounding"]["round_blocked"] == 0
    assert np.allclose(f.trajectory.p[-1], [140, 50, 30])
    # exact: no sample strictly inside the box, every chord but the last (on the roof) above it
    p = f.trajectory.p
    inside = np.all((p > [120, 30, 0]) & (p < [160, 70, 30]), axis=1)
    assert not inside.any()


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "2", True, 1e9])
def test_bad_round_m(bad):
    with pytest.raises(InputError, match="round_m"):
        time_parametrize([[0, 0, 0], [10, 0, 0], [10, 10, 0]], round_m=bad)



def test_samples_whose_chord_cuts_into_a_building_are_not_flown():
    # the crest over a thin pillar 1-2 mm below it: at dt = 1 s the chord between the two samples
    # either side of the crest sags by centimetres, on the polyline too
    h = 50 * np.tan(np.radians(5.0))
    w = World((0, 0, 0), (100, 100, 50), [Box((49.99, 0, 0), (50.01, 49.998, 40))])
    P = np.array([[0.0, 50 - h, 10], [50, 50, 10], [100, 50 - h, 10]])
    assert first_bad_segment(w, P) == -1
    f = uavplan.fly(P, world=w, dt=1.0)
    assert not f.success and f.trajectory is None
    assert "enters an obstacle" in f.message and "smaller dt" in f.message
    assert f.extra["rounding"]["round_blocked"] >= 1 and f.extra["rounding"]["round_reduced"] == 1  # reduced twice
    unchecked = time_parametrize(P, dt=1.0)  # the samples on the polyline, as flown before
    assert first_bad_segment(w, unchecked.p) != -1
    fine = uavplan.fly(P, world=w, dt=0.02)  # fine enough: flown, and free
    assert fine.success and first_bad_segment(w, fine.trajectory.p) == -1


def test_fly_cli_round_m(tmp_path, capsys):
    from cli_util import expect_error, run_cli

    w = uavplan.paper_city(0)
    r = uavplan.plan(w, method="drrt_plus", seed=0)
    wf, rf = tmp_path / "w.json", tmp_path / "r.json"
    w.to_json(wf)
    r.save(rf, world=str(wf))
    times = {}
    for m in ("0", "2"):
        out = tmp_path / f"t{m}.json"
        proc = run_cli("fly", rf, "--out", out, "--round-m", m, "--dt", "0.05")
        assert proc.returncode == 0, proc.stderr
        times[m] = json.loads(out.read_text())["metrics"]["flight_time_s"]
    assert times["2"] < times["0"]  # at 20 Hz the polyline's vertices already cost time
    for bad in ("-1", "nan", "1e9"):
        expect_error(capsys, ["fly", rf, "--out", tmp_path / "x.json", "--round-m", bad], "round_m")
        assert not (tmp_path / "x.json").exists()
