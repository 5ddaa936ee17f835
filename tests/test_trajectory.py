"""Time parametrisation: limits (checked here by finite differences of the samples, sharing no
code with the parametriser), geometry kept, rest to rest, hand-computed flight times."""

import math

import numpy as np
import pytest

import uavplan
from uavplan import InputError
from uavplan.flight import Vehicle, load_vehicle, time_parametrize

from oracle import first_bad_segment

TOL = 0.01  # the goal: no excess beyond 1 %


def fd_excess(traj, veh):
    """Largest ratio to its limit of each finite-difference quantity of the samples."""
    p, dt = np.asarray(traj.p), float(traj.t[1] - traj.t[0])
    assert np.allclose(np.diff(traj.t), dt, rtol=0, atol=1e-9), "samples are not at a fixed dt"
    vel = (p[1:] - p[:-1]) / dt
    acc = (vel[1:] - vel[:-1]) / dt
    jerk = (acc[1:] - acc[:-1]) / dt
    return {
        "speed": np.hypot(vel[:, 0], vel[:, 1]).max() / veh.max_speed_ms,
        "climb": max(vel[:, 2].max(), 0) / veh.max_climb_ms,
        "descent": max(-vel[:, 2].min(), 0) / veh.max_descent_ms,
        "accel": np.sqrt((acc ** 2).sum(1)).max() / veh.max_accel_ms2,
        "jerk": np.sqrt((jerk ** 2).sum(1)).max() / veh.max_jerk_ms3,
    }


def assert_limits(traj, veh):
    ex = fd_excess(traj, veh)
    bad = {k: round(v, 4) for k, v in ex.items() if v > 1 + TOL}
    assert not bad, f"limits exceeded: {bad}"


def dist_to_polyline(pts, path):
    """Distance of each point to the polyline (brute force over segments)."""
    a, b = path[:-1], path[1:]
    d = b - a
    ll = np.maximum((d ** 2).sum(1), 1e-300)
    w = np.clip(((pts[:, None, :] - a[None]) * d[None]).sum(2) / ll[None], 0, 1)
    proj = a[None] + w[..., None] * d[None]
    return np.sqrt(((pts[:, None, :] - proj) ** 2).sum(2)).min(1)


def assert_rest_to_rest(traj, path):
    assert np.array_equal(traj.p[0], path[0]) and np.array_equal(traj.p[-1], path[-1])
    assert np.all(traj.v[0] == 0) and np.all(traj.v[-1] == 0)
    dt = traj.t[1] - traj.t[0]
    # the first and last finite-difference speeds are those of a jerk-limited start: tiny
    assert np.linalg.norm(traj.p[1] - traj.p[0]) / dt < 0.05
    assert np.linalg.norm(traj.p[-1] - traj.p[-2]) / dt < 0.05


M100 = load_vehicle()


def test_straight_1km_leg_takes_the_hand_computed_time():
    # 1 km at 10 m/s, 2.5 m/s^2, 5 m/s^3.  Jerk-limited start: the acceleration ramps up in
    # a/j = 0.5 s, holds, ramps down in 0.5 s; reaching v = 10 m/s takes v/a + a/j = 4.5 s
    # over v * 4.5 / 2 = 22.5 m (symmetric S-curve), braking the same.  Cruise: 1000 - 45 m at
    # 10 m/s = 95.5 s.  Total 4.5 + 95.5 + 4.5 = 104.5 s (= 100 s + v/a + a/j).
    path = np.array([[0.0, 0, 10], [1000.0, 0, 10]])
    tr = time_parametrize(path)
    assert tr.duration == pytest.approx(104.5, abs=0.15)
    assert tr.metrics["flight_time_s"] == tr.duration
    assert tr.metrics["max_speed_ms"] == pytest.approx(10.0, rel=0.01)
    assert_limits(tr, M100)
    assert_rest_to_rest(tr, path)
    # without a jerk limit it is the trapezoid: 100 s + v/a = 104 s
    fast = Vehicle(max_jerk_ms3=1e9)
    assert time_parametrize(path, fast).duration == pytest.approx(104.0, abs=0.15)


def test_short_leg_never_reaches_cruise():
    # 10 m: with a = 2.5 and j = 5 the fastest S-curve peaks below 10 m/s at v where the
    # two accelerating/braking phases (v/a + a/j each, over v (v/a + a/j) / 2) cover the leg:
    # v^2/2.5 + v/2 = 10 -> v = 4.41 m/s; t = 2 (v/a + a/j) = 4.53 s
    v = (-0.5 + math.sqrt(0.25 + 4 * 10 / 2.5)) / (2 / 2.5)
    tr = time_parametrize(np.array([[0.0, 0, 5], [10.0, 0, 5]]))
    assert tr.duration == pytest.approx(2 * (v / 2.5 + 0.5), abs=0.15)
    assert_limits(tr, M100)


@pytest.mark.parametrize("axis", [0, 2])
@pytest.mark.parametrize("d", [1e-9, 1e-3, 0.1, 0.5, 0.7, 0.9])
def test_legs_shorter_than_a_few_grid_nodes_are_flown_within_the_limits(d, axis):
    """A leg of a few 0.2 m grid nodes has one speed peak; the plateau pass cut it to the
    speed of an end at rest, which left no motion and a division by zero (2026-12-21: a
    0.5 m leg; `uavplan scenario` 1 cm apart then `simulate`: internal error).  Every one is
    flown from rest to rest within every limit, in a few seconds: no faster than the
    jerk limit alone allows (rest to rest over d in T needs T >= (32 d / j_max)^(1/3))."""
    e = np.zeros(3)
    e[axis] = d
    path = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 5.0] + e])
    tr = time_parametrize(path)
    assert_limits(tr, M100)
    assert_rest_to_rest(tr, path)
    assert (32 * d / M100.max_jerk_ms3) ** (1 / 3) <= tr.duration <= 3.0


@pytest.mark.parametrize("dz, rate", [(50.0, 2.5), (-50.0, 1.5)])
def test_vertical_climb_and_descent_hand_time(dz, rate):
    # a vertical leg flies at the climb (2.5) or descent (1.5) rate: 50/rate + rate/a + a/j
    path = np.array([[0.0, 0, 60 - max(dz, 0)], [0.0, 0, 60 - max(dz, 0) + dz]])
    tr = time_parametrize(path)
    assert tr.duration == pytest.approx(50 / rate + rate / 2.5 + 0.5, abs=0.15)
    assert_limits(tr, M100)
    assert_rest_to_rest(tr, path)


def test_climb_then_descent_diagonal_limits():
    path = np.array([[0.0, 0, 10], [100, 0, 60], [200, 0, 10], [300, 50, 10]])
    tr = time_parametrize(path)
    assert_limits(tr, M100)
    assert_rest_to_rest(tr, path)
    assert tr.metrics["climb_m"] == pytest.approx(50) and tr.metrics["descent_m"] == pytest.approx(50)
    assert dist_to_polyline(tr.p, path).max() < 1e-9


def test_right_angle_corner_slows_to_a_stop_and_keeps_the_corner():
    path = np.array([[0.0, 0, 10], [100, 0, 10], [100, 100, 10]])
    tr = time_parametrize(path)
    assert_limits(tr, M100)
    assert_rest_to_rest(tr, path)
    assert dist_to_polyline(tr.p, path).max() < 1e-9
    k = np.argmin(np.linalg.norm(tr.p - path[1], axis=1))
    assert np.linalg.norm(tr.v[k]) < 0.1  # a corner of a polyline is passed (almost) at rest
    assert tr.metrics["max_speed_ms"] == pytest.approx(10.0, rel=0.01)


def test_node_grid_is_fine_near_every_vertex_and_coarse_only_along_long_straight_middles():
    from uavplan.flight._nodes import grid

    S = np.array([0.0, 3.0, 103.0, 110.0, 400.0])
    L = np.diff(S)
    extra = np.array([50.0, 50.05, 250.0])
    h, near, coarse, long = 0.2, 2.0, 2.0, 45.0
    s, seg, vertex = grid(S, L, h, extra, near, coarse, long)
    assert np.all(np.diff(s) > 0) and s[0] == 0.0 and s[-1] == S[-1]
    assert np.all(np.isin(S, s)) and np.all(np.isin(extra, s))
    assert np.array_equal(vertex, np.isin(s, S))
    assert np.all(S[seg] <= s) and np.all(s <= S[seg + 1])
    gap = np.diff(s)
    mid = 0.5 * (s[1:] + s[:-1])
    d_vertex = np.abs(mid[:, None] - S[None]).min(axis=1)
    assert gap[d_vertex < near - 1.5 * h].max() <= 1.5 * h + 1e-9  # fine within `near` of a vertex
    assert gap.max() <= 1.5 * coarse + 1e-9
    assert gap.max() > 1.5 * h  # ... and coarse between on the long segments
    fine, _, _ = grid(S, L, h, extra)  # no coarse spacing: the uniform grid
    assert np.diff(fine).max() <= 1.5 * h + 1e-9
    assert len(s) < 0.2 * len(fine)
    # a segment shorter than `long` (7 m here, 103 -> 110) keeps the fine grid throughout
    short = s[(s >= 103.0) & (s <= 110.0)]
    assert np.diff(short).max() <= 1.5 * h + 1e-9


@pytest.mark.parametrize("seed, wind", [(0, None), (1, None), (2, None), (3, "6@200,0.3"), (4, "5@20")])
def test_coarse_nodes_on_straight_legs_fly_as_the_fine_grid_does(seed, wind, monkeypatch):
    """A city polyline (long legs, corners both sharp and gentle; level legs in wind, where
    the airspeed cap is constant along a leg), flown as fly flies it (its rounded curve) on
    the coarse grid and, with the coarse spacing switched off, on the fine one: the limits
    (and the airspeed limit, from the samples) hold on both, and the flight times agree
    within 1 %."""
    from uavplan.flight import trajectory
    from uavplan.flight.fly import airspeed_cap
    from uavplan.flight.wind import parse_wind

    rng = np.random.default_rng(seed)
    legs = rng.uniform(20.0, 150.0, 6)
    ang = np.cumsum(rng.choice([-1.6, -0.8, -0.35, 0.35, 0.8, 1.6], 6))
    dz = rng.uniform(-10, 10, 6) * (wind is None)
    P = np.vstack(([0.0, 0, 20], np.cumsum(np.stack([legs * np.cos(ang), legs * np.sin(ang), dz], axis=1),
                                           axis=0) + [0, 0, 20]))
    w = None if wind is None else parse_wind(wind)
    cap = None if w is None else airspeed_cap(w, M100)
    assert cap is None or cap.height_only
    coarse = time_parametrize(P, round_m=2.0, speed_cap=cap)
    monkeypatch.setattr(trajectory, "_COARSE_M", 0.0)
    fine = time_parametrize(P, round_m=2.0, speed_cap=cap)
    for tr in (coarse, fine):
        assert_limits(tr, M100)
        assert_rest_to_rest(tr, P)
        if w is not None:
            p = np.asarray(tr.p)
            v = (p[1:] - p[:-1]) / tr.dt
            air = v - w.at(0.5 * (p[1:] + p[:-1]))
            assert np.linalg.norm(air, axis=1).max() <= M100.max_airspeed_ms * (1 + TOL)
    assert coarse.duration == pytest.approx(fine.duration, rel=0.01)


def test_dense_arc_flies_at_the_turn_speed():
    # a 30 m radius half circle sampled every ~0.16 m: lateral acceleration v^2/R within the
    # norm (the parametriser keeps 5 % for braking/accelerating: v <= sqrt(0.95 a R) = 8.44 m/s)
    th = np.linspace(0, np.pi, 600)
    path = np.c_[30 * np.cos(th), 30 * np.sin(th), np.full_like(th, 20.0)]
    tr = time_parametrize(path)
    assert_limits(tr, M100)
    assert 8.0 < tr.metrics["max_speed_ms"] <= math.sqrt(2.5 * 30) * 1.01
    assert dist_to_polyline(tr.p, path).max() < 1e-9


def test_speed_cap_callable_is_respected():
    path = np.array([[0.0, 0, 10], [300, 0, 10], [300, 300, 40]])
    seen = {}

    def cap(pts, tang):
        seen["shape"] = (pts.shape, tang.shape)
        assert np.allclose(np.linalg.norm(tang, axis=1), 1.0)
        return np.where(pts[:, 0] < 150, 4.0, 20.0)

    tr = time_parametrize(path, speed_cap=cap)
    assert seen["shape"][0] == seen["shape"][1]
    vel = np.diff(tr.p, axis=0) / 0.1
    mid = 0.5 * (tr.p[1:] + tr.p[:-1])
    slow = mid[:, 0] < 140
    assert np.linalg.norm(vel[slow], axis=1).max() <= 4.0 * 1.01
    assert_limits(tr, M100)


@pytest.mark.parametrize("dt", [0.05, 0.1, 0.2])
def test_fixed_dt_and_other_vehicles(dt):
    veh = load_vehicle("iris_plus")
    path = np.array([[0.0, 0, 10], [50, 10, 20], [80, 60, 20], [150, 60, 5]])
    tr = time_parametrize(path, veh, dt=dt)
    assert np.allclose(np.diff(tr.t), dt)
    assert tr.vehicle is veh
    assert_limits(tr, veh)


def test_planned_paths_keep_geometry_and_stay_free():
    """Smoothed planned paths of two paper cities: every sample on the path, every chord
    between consecutive samples exactly free (oracle), limits by finite differences."""
    for seed, method in ((0, "drrt"), (3, "drrt")):
        w = uavplan.paper_city(seed)
        r = uavplan.plan(w, method=method, seed=seed)
        assert r.success
        tr = time_parametrize(r.smoothed_path)
        assert_limits(tr, M100)
        assert dist_to_polyline(tr.p, r.smoothed_path).max() < 1e-6
        assert first_bad_segment(w, tr.p) == -1
        assert first_bad_segment(w, r.smoothed_path) == -1


def test_single_point_and_duplicates():
    tr = time_parametrize([[1.0, 2, 3]])
    assert tr.duration == 0 and tr.p.shape == (1, 3)
    tr = time_parametrize([[0.0, 0, 5], [0, 0, 5], [10, 0, 5], [10, 0, 5]])
    assert tr.p[-1].tolist() == [10, 0, 5]


def test_trajectory_files(tmp_path):
    tr = time_parametrize(np.array([[0.0, 0, 10], [30, 0, 10]]))
    tr.save(tmp_path / "t.csv")
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[0] == "t,x,y,z,vx,vy,vz,ax,ay,az,lat,lon,alt"
    assert len(lines) == len(tr.t) + 1 and lines[1].endswith(",,,")
    tr.save(tmp_path / "t.json")
    import json

    d = json.loads((tmp_path / "t.json").read_text())
    assert d["format"] == "uavplan.trajectory/1" and len(d["samples"]["t"]) == len(tr.t)
    assert d["vehicle"]["name"] == "matrice100"
    assert np.allclose(tr.position_at([0.0, tr.duration, 1e9]), [[0, 0, 10], [30, 0, 10], [30, 0, 10]])
    with pytest.raises(InputError):
        tr.save(tmp_path / "t.txt")


@pytest.mark.parametrize("bad", [
    dict(path=[[0, 0, np.nan], [1, 1, 1]]),
    dict(path=[[0, 0], [1, 1]]),
    dict(path=[]),
    dict(path=[[0, 0, 0], [1, 0, 0]], dt=0.0),
    dict(path=[[0, 0, 0], [1, 0, 0]], dt=float("nan")),
    dict(path=[[0, 0, 0], [1, 0, 0]], speed_cap=lambda p, t: np.zeros(len(p))),
    dict(path=[[0, 0, 0], [1, 0, 0]], speed_cap=lambda p, t: np.ones(3)),
    dict(path=[[0, 0, 0], [1, 0, 0]], vehicle="no_such_vehicle"),
])
def test_bad_input(bad):
    kw = dict(bad)
    path = kw.pop("path")
    with pytest.raises(InputError):
        time_parametrize(path, **kw)


def test_a_flight_too_long_for_a_trajectory_is_refused_before_its_arrays_are_made():
    # a 1.27e8 m path (in a valid 1e8 m world) took 11 GB of memory and went on growing
    from uavplan.flight.trajectory import MAX_SAMPLES

    with pytest.raises(InputError, match="more than a trajectory holds"):
        time_parametrize([[1, 1, 1], [9e7, 9e7, 500]])
    fast = load_vehicle("matrice100")
    n = time_parametrize([[0, 0, 10], [20_000, 0, 10]], fast, dt=1.0).metrics  # well inside: flown
    assert MAX_SAMPLES >= 2_000_000 and n["flight_time_s"] > 0


def test_jerk_window_kernel_against_brute_force():
    # max |a(x + T) - a(x)| of a piecewise-constant acceleration, against a dense scan
    from uavplan.flight import _sampling

    rng = np.random.default_rng(5)
    for _ in range(20):
        n = int(rng.integers(2, 40))
        t = np.concatenate(([0.0], np.cumsum(rng.uniform(0.05, 1.0, n))))
        acc = rng.uniform(-2.5, 2.5, n)
        T = float(rng.uniform(0.05, 2.0))
        x = np.concatenate((np.linspace(t[0] - T - 0.1, t[-1] + 0.1, 20001), t, t - T))

        def a_at(y):
            i = np.clip(np.searchsorted(t, y, side="right") - 1, 0, n - 1)
            return np.where((y < t[0]) | (y >= t[-1]), 0.0, acc[i])

        brute = np.abs(a_at(x + T) - a_at(x)).max()
        assert _sampling.window_jump(t, acc, T) == pytest.approx(brute, abs=1e-12)
        w = _sampling.jerk_window(t, acc, 5.0, 7)
        assert _sampling.window_jump(t, acc, w) <= 5.0 * w * (1 + 1e-9)



def test_jerk_window_is_local_to_the_sharp_spot():
    # two 300 m legs joined by a tight half turn (5 m radius): the turn needs a longer jerk
    # window than the legs' plain S-curves, and the legs keep theirs.  From rest, the first
    # 250 m take the seven-phase S-curve's time, 4.5 s to reach 10 m/s over 22.5 m, then
    # cruise: 27.25 s (no jerk limit: 4 s over 20 m, 27.0 s); one window for the whole path
    # would start the legs later by half the difference of the windows
    th = np.linspace(0, np.pi, 40)
    arc = np.c_[300 + 5 * np.sin(th), 5 - 5 * np.cos(th), np.full_like(th, 10.0)]
    P = np.vstack(([[0.0, 0, 10]], arc, [[0.0, 10, 10]]))
    tr = time_parametrize(P)
    assert_limits(tr, M100)
    assert_rest_to_rest(tr, P)
    windows = tr.info["windows_s"]
    assert windows[0] == pytest.approx(0.5, abs=1e-6) and windows[-1] == pytest.approx(0.5, abs=1e-6)
    assert max(windows) > 0.6  # the turn's own window
    assert np.interp(250.0, tr.s, tr.t) == pytest.approx(27.25, abs=0.02)
    back = tr.duration - np.interp(tr.s[-1] - 250.0, tr.s, tr.t)
    assert back == pytest.approx(27.25, abs=0.1)
    nj = time_parametrize(P, Vehicle(name="no jerk", max_jerk_ms3=1e9))
    assert np.interp(250.0, nj.s, nj.t) == pytest.approx(27.0, abs=0.02)


def test_piece_windows_switch_only_in_cruises_long_enough():
    # a cruise separates two stretches only if it lasts at least the window on either side
    from uavplan.flight import _sampling

    t = np.array([0.0, 1.0, 2.0, 5.0, 6.0, 6.2, 7.0])
    acc = np.array([2.0, 0.0, 0.0, -2.0, 0.0, 2.0])  # a cruise of 4 s (1 to 5 s), then one of 0.2 s
    switch, T = _sampling.piece_windows(t, acc, 5.0, np.ones(len(acc)), 7, 1e-6)
    assert len(T) == 2 and switch[0] == pytest.approx(3.0)
    for k, (lo, hi) in enumerate(((0, 1), (3, 6))):
        assert T[k] == pytest.approx(_sampling.jerk_window(t[lo:hi + 1], acc[lo:hi], 5.0, 7))
    assert all(T <= 4.0) and T[1] > 0.2  # the short cruise could not separate


FIRST_CALL = r"""
import json, statistics, sys, time
import numpy as np
from uavplan.flight import load_vehicle
from uavplan.flight.fly import airspeed_cap
from uavplan.flight.trajectory import time_parametrize, warmup
from uavplan.flight.wind import parse_wind
warmup()
th = np.linspace(0, 6 * np.pi, 3000)
path = np.c_[40 * np.cos(th) + th, 40 * np.sin(th), 10 + 2 * th]
legs = np.array([[0.0, 0, 20], [150, 0, 20], [150, 120, 20], [300, 200, 20], [420, 200, 35]])
wind = airspeed_cap(parse_wind("6@200,0.3"), load_vehicle())
anywhere = lambda p, u: np.full(len(p), 9.0)  # a cap that may vary anywhere: no height_only
calls = [lambda: time_parametrize(path), lambda: time_parametrize(legs, round_m=2.0),
         lambda: time_parametrize(legs, round_m=2.0, speed_cap=wind),
         lambda: time_parametrize(legs, round_m=2.0, speed_cap=anywhere)]
out = []
for call in calls:
    cpu = []
    for _ in range(6):
        c0 = time.thread_time()
        call()
        cpu.append(time.thread_time() - c0)
    out.append(cpu)
print(json.dumps(out))
"""


def test_first_call_after_warmup_compiles_nothing(tmp_path):
    # a fresh process: after warmup() the first call costs what the later ones do (loading one
    # kernel from the cache alone takes 5-10 ms of CPU)
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    # each kind of call (polyline; rounded curve; with a height-only cap, whose level legs
    # keep the coarse node grid; with a cap that may vary anywhere): its own kernel variants
    for attempt in range(3):
        p = subprocess.run([sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, env=env,
                           timeout=600, cwd=tmp_path)
        assert p.returncode == 0, p.stderr[-2000:]
        runs = json.loads(p.stdout.strip().splitlines()[-1])
        slow = [(k, cpu[0], float(np.median(cpu[1:]))) for k, cpu in enumerate(runs)
                if cpu[0] > 2.0 * max(float(np.median(cpu[1:])), 2.5e-3)]
        if not slow:
            return
    raise AssertionError("first calls slower than the later ones (kind, first s, later s): " + repr(slow))
