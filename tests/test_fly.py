"""Flying planned results: uavplan.fly / PlanResult.trajectory, `uavplan fly`, `uavplan
vehicles`, `uavplan plan --vehicle`, mission exports that carry the trajectory, and bad
vehicle files."""

import csv
import json

import numpy as np
import pytest

import uavplan
from cli_util import expect_error, run_cli
from oracle import first_bad_segment
from test_trajectory import M100, assert_limits, dist_to_polyline
from uavplan.errors import InputError
from uavplan.flight import densify, load_vehicle
from uavplan.world.model import Box, World


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    d = tmp_path_factory.mktemp("fly")
    w = uavplan.paper_city(2).replace(origin={"lat": 60.1699, "lon": 24.9384, "alt_m": 15.0})
    wf = d / "city.json"
    w.to_json(wf)
    r = uavplan.plan(w, method="drrt", seed=1)
    assert r.success
    rf = d / "r.json"
    r.save(rf, world=str(wf))
    return w, r, rf, d


def test_fly_densifies_within_the_free_space_and_respects_the_limits(planned):
    w, r, rf, d = planned
    f = uavplan.fly(r, world=w)
    assert f.success and f.trajectory is not None
    tr = f.trajectory
    # the flown geometry stays free (exact oracle, the chords between samples included) and
    # near the path: densify keeps within 0.25 m, the rounded curve within w sin(15 deg) / 3
    # of the densified polyline (w = ROUND_M; its pieces end at turns over 30 deg)
    from uavplan.flight.fly import ROUND_M

    assert first_bad_segment(w, tr.path) == -1
    assert first_bad_segment(w, tr.p) == -1
    assert dist_to_polyline(tr.p, r.smoothed_path).max() < 0.25 + ROUND_M * np.sin(np.radians(15)) / 3 + 1e-9
    assert f.extra["rounding"]["round_blocked"] == 0
    assert_limits(tr, M100)
    assert set(f.metrics) >= {"flight_time_s", "max_speed_ms", "max_accel_ms2", "climb_m", "descent_m"}
    # flown as a polyline, every vertex is a kink: much slower, same limits
    slow = r.trajectory()
    assert_limits(slow, M100)
    assert slow.duration > tr.duration
    assert r.trajectory(world=w).duration == pytest.approx(tr.duration)


def test_densify_keeps_a_chord_that_would_cut_into_a_building():
    # a gentle polyline bending around a box corner: the rounded span would clip the box
    w = World((0, 0, 0), (100, 100, 50), [Box((40, 0, 0), (60, 49.98, 40))])
    path = np.array([[0.0, 52, 10], [30, 50.5, 10], [40, 50, 10], [50, 50, 10], [60, 50, 10], [70, 50.5, 10],
                     [100, 52, 10]])
    assert w.path_free(path)
    dense, info = densify(w, path, max_offset_m=1.0)
    assert info.rounded > 0 and info.not_free >= 1 and first_bad_segment(w, dense) == -1
    unchecked, info2 = densify(None, path, max_offset_m=1.0)  # no world: every span rounded
    assert info2.not_free == 0 and first_bad_segment(w, unchecked) != -1


def test_fly_cli_csv_json_png(planned):
    w, r, rf, d = planned
    out = d / "t.csv"
    proc = run_cli("fly", rf, "--out", out, "--png", d / "f.png", "--vehicle", "iris_plus")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "lat", "lon", "alt"]
    assert float(rows[1]["t"]) == pytest.approx(0.1) and rows[0]["lat"] != ""
    assert (d / "f.png").stat().st_size > 10000
    proc = run_cli("fly", rf, "--out", d / "t.json", "--dt", "0.05")
    assert proc.returncode == 0, proc.stderr
    j = json.loads((d / "t.json").read_text())
    assert j["format"] == "uavplan.trajectory/1" and j["dt"] == pytest.approx(0.05)
    assert j["metrics"]["flight_time_s"] == pytest.approx(j["samples"]["t"][-1])


def test_plan_with_vehicle_adds_the_trajectory_metrics(tmp_path):
    out = tmp_path / "r.json"
    proc = run_cli("plan", "--vehicle", "matrice100", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "flight" in proc.stdout
    m = json.loads(out.read_text())["metrics"]
    assert m["flight_time_s"] > m["smoothed_length_m"] / 10.0
    assert m["max_speed_ms"] <= 10.0 * 1.01 * np.sqrt(1 + 0.25 ** 2)


def test_vehicles_lists_the_builtins():
    proc = run_cli("vehicles")
    assert proc.returncode == 0 and "matrice100" in proc.stdout and "iris_plus" in proc.stdout
    proc = run_cli("vehicles", "--json")
    d = json.loads(proc.stdout)
    assert d["matrice100"]["max_speed_ms"] == 10.0 and d["matrice100"]["format"] == "uavplan.vehicle/1"


@pytest.mark.parametrize("text, needle", [
    ('{"max_speed_ms": -3}', "max_speed_ms must be > 0"),
    ('{"max_accel_ms2": 0}', "max_accel_ms2 must be > 0"),
    ('{"max_jerk_ms3": null}', "max_jerk_ms3 must be a finite number"),
    ('{"max_climb_ms": "fast"}', "max_climb_ms must be a finite number"),
    ('{"top_speed": 12}', "unknown field"),
    ('{"base": "dji_phantom"}', "unknown base vehicle"),
    ('{"format": "uavplan.vehicle/9"}', "format must be"),
    ('{"max_speed_ms": ', "not a vehicle JSON file"),
    ('[1, 2]', "must be a JSON object"),
    # beyond any multirotor: the trajectory divided by zero, the energy was NaN
    ('{"max_speed_ms": 1e300}', "max_speed_ms must be in [0.1, 150]"),
    ('{"max_speed_ms": 1e-300}', "max_speed_ms must be in [0.1, 150]"),
    ('{"mass_kg": 1e300}', "mass_kg must be in [0.001, 10000]"),
    # in still air the airspeed is the ground speed: a limit below the others' is not flown
    ('{"max_airspeed_ms": 1}', "max_airspeed_ms 1 is below the still-air speed"),
    ('{"max_speed_ms": 40}', "max_airspeed_ms 17 is below the still-air speed"),
])
def test_bad_vehicle_files_exit_2_with_one_line(tmp_path, capsys, planned, text, needle):
    vf = tmp_path / "v.json"
    vf.write_text(text)
    expect_error(capsys, ["fly", planned[2], "--vehicle", vf, "--out", tmp_path / "t.csv"], needle)
    expect_error(capsys, ["plan", "--vehicle", vf], needle)
    expect_error(capsys, ["export", planned[2], "--format", "plan", "--vehicle", vf, "--out", tmp_path / "m.plan"],
                 needle)
    assert not list(tmp_path.glob("t.csv")) and not list(tmp_path.glob("m.plan"))



def test_a_vehicle_object_is_checked_once_and_a_bad_one_every_time():
    from dataclasses import replace

    from uavplan.flight import Vehicle, load_vehicle

    v = Vehicle(name="light", mass_kg=2.0)
    assert load_vehicle(v) is v and load_vehicle(load_vehicle(v)) is v
    bad = Vehicle(name="bad", max_speed_ms=-1.0)
    for _ in range(2):  # never marked as checked: refused each time
        with pytest.raises(InputError, match="max_speed_ms must be > 0"):
            load_vehicle(bad)
    with pytest.raises(InputError, match="max_airspeed_ms 5 is below"):
        load_vehicle(replace(load_vehicle(v), max_airspeed_ms=5.0))  # a changed copy is checked anew
    assert load_vehicle(v).to_dict() == Vehicle(name="light", mass_kg=2.0).to_dict()

@pytest.mark.parametrize("over", [
    {"max_speed_ms": 100, "max_airspeed_ms": 150, "max_climb_ms": 100, "max_descent_ms": 100,
     "max_accel_ms2": 200, "max_jerk_ms3": 1e4},
    {"max_speed_ms": 0.1, "max_climb_ms": 0.1, "max_descent_ms": 0.1, "max_accel_ms2": 0.1, "max_jerk_ms3": 0.1},
])
def test_vehicles_at_the_ends_of_the_ranges_fly_within_their_limits(over):
    v = load_vehicle(over)
    path = np.array([[0.0, 0, 0], [30, 0, 0], [30, 20, 5], [60, 25, 5], [60, 25, 0]])
    f = uavplan.fly(path, v)
    assert f.success and np.all(np.isfinite(f.trajectory.p))
    assert np.allclose(f.trajectory.p[0], path[0]) and np.allclose(f.trajectory.p[-1], path[-1])
    assert_limits(f.trajectory, v)


def test_vehicle_file_with_a_base_and_overrides(tmp_path, planned):
    vf = tmp_path / "slow.json"
    vf.write_text('{"format": "uavplan.vehicle/1", "base": "iris_plus", "max_speed_ms": 4}')
    v = load_vehicle(vf)
    assert v.max_speed_ms == 4 and v.mass_kg == 1.282 and v.name == "slow"
    f = uavplan.fly(planned[1], v, world=planned[0])
    assert f.metrics["max_speed_ms"] < 4 * 1.3
    assert_limits(f.trajectory, v)


def test_export_end_and_setpoints(planned, tmp_path):
    w, r, rf, d = planned
    from uavplan.export.validate import plan_errors

    for end, last in (("rtl", 20), ("hover", 17), ("land", 21)):
        out = tmp_path / f"m_{end}.plan"
        proc = run_cli("export", rf, "--format", "plan", "--out", out, "--end", end, "--vehicle-type", "multirotor")
        assert proc.returncode == 0, proc.stderr
        p = json.loads(out.read_text())
        assert plan_errors(p) == [] and p["mission"]["items"][-1]["command"] == last
    sp = tmp_path / "sp.csv"
    proc = run_cli("export", rf, "--format", "setpoints", "--out", sp)
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(sp.open()))
    t = np.array([float(x["t"]) for x in rows])
    assert np.allclose(np.diff(t), 0.1)  # 10 Hz
    ned = np.array([[float(x["north_m"]), float(x["east_m"]), float(x["down_m"])] for x in rows])
    enu = np.array([[float(x["x"]), float(x["y"]), float(x["z"])] for x in rows])
    assert np.allclose(ned[:, 0], enu[:, 1] - enu[0, 1], atol=1e-3) and np.allclose(ned[:, 2], -enu[:, 2], atol=1e-3)
    v = np.array([[float(x["vn_ms"]), float(x["ve_ms"])] for x in rows])
    yaw = np.array([float(x["yaw_rad"]) for x in rows])
    fast = np.hypot(v[:, 0], v[:, 1]) > 1
    assert np.allclose(np.cos(yaw[fast]), v[fast, 0] / np.hypot(v[fast, 0], v[fast, 1]), atol=0.02)
    # the old meaning of --vehicle (QGC's vehicle type) is refused with a clear line
    proc = run_cli("export", rf, "--format", "plan", "--out", tmp_path / "x.plan", "--vehicle", "fixedwing")
    assert proc.returncode == 2 and "no such vehicle file" in proc.stderr


def test_fly_cli_errors(planned, tmp_path, capsys):
    failed = tmp_path / "f.json"
    failed.write_text(json.dumps({"format": "uavplan.result/1", "success": False, "message": "no path", "path": []}))
    proc = run_cli("fly", failed, "--out", tmp_path / "t.csv")
    assert proc.returncode == 1 and "no path" in proc.stdout
    expect_error(capsys, ["fly", planned[2], "--out", tmp_path / "t.txt"], ".csv or .json")
    expect_error(capsys, ["fly", planned[2], "--out", tmp_path / "t.csv", "--dt", "0"], "dt must be")
    expect_error(capsys, ["fly", tmp_path / "none.json", "--out", tmp_path / "t.csv"], "no such file")
    assert not list(tmp_path.glob("t.*"))


# ------------------------------------------------------------------ the landing descent

def _descent_free_oracle(world, goal):
    """Independent exact check of the vertical descent goal -> ground (tests/oracle.py)."""
    return first_bad_segment(world, np.array([goal, [goal[0], goal[1], 0.0]])) == -1


@pytest.mark.parametrize("obstacle, goal, blocked_z", [
    (Box((40, 40, 0), (60, 60, 25)), (50, 50, 30), 25.0),      # a roof below the goal
    (Box((40, 40, 12), (60, 60, 18)), (50, 50, 30), 18.0),     # an overhang (nothing below it)
    (Box((40, 40, 12), (60, 60, 18)), (59.5, 40.5, 30), 18.0),  # near its corner, still above it
    (Box((40, 40, 12), (60, 60, 18)), (50, 50, 8), None),      # under the overhang: down is free
    (Box((40, 40, 0), (60, 60, 25)), (61, 50, 30), None),      # beside the building
])
def test_landing_descent_is_checked_exactly(obstacle, goal, blocked_z):
    from uavplan.flight.landing import landing_descent

    w = World((0, 0, 0), (100, 100, 50), [obstacle])
    ld = landing_descent(w, goal)
    assert ld.success == _descent_free_oracle(w, goal) == (blocked_z is None)
    assert ld.bottom.tolist() == [goal[0], goal[1], 0.0]
    if blocked_z is not None:
        assert ld.blocked_at_z == pytest.approx(blocked_z, abs=0.02) and "meets a building" in ld.message


def test_landing_descent_on_prisms_matches_the_oracle():
    # an L-shaped prism with a notch, goals over the building, the notch and outside
    from uavplan.flight.landing import landing_descent
    from uavplan.world.model import Prism

    ring = np.array([[20.0, 20], [80, 20], [80, 80], [50, 80], [50, 50], [20, 50]])
    w = World((0, 0, 0), (100, 100, 60), [Prism([ring], 10.0, 30.0)])
    rng = np.random.default_rng(3)
    goals = np.column_stack([rng.uniform(10, 90, 200), rng.uniform(10, 90, 200), rng.uniform(1, 55, 200)])
    goals = np.vstack([goals, [[35, 65, 40], [65, 65, 40], [35, 35, 5]]])  # notch, over, under
    seen = set()
    for g in goals:
        ld = landing_descent(w, g)
        assert ld.success == _descent_free_oracle(w, g), g
        seen.add(ld.success)
        if not ld.success:
            assert ld.blocked_at_z == pytest.approx(min(30.0, g[2]), abs=0.02)
    assert seen == {True, False}


def test_export_refuses_a_landing_into_a_roof(tmp_path, capsys):
    # the goal hovers above an overhang: the path is free, the descent below the goal is not
    w = World((0, 0, 0), (200, 100, 60), [Box((150, 30, 15), (190, 70, 20))], start=(10, 50, 30),
              goal=(170, 50, 30), origin={"lat": 60.17, "lon": 24.94, "alt_m": 10.0})
    wf = tmp_path / "w.json"
    w.to_json(wf)
    r = uavplan.plan(w, method="drrt", seed=0)
    assert r.success
    rf = tmp_path / "r.json"
    r.save(rf, world=str(wf))
    for fmt in ("plan", "wpl"):
        out = tmp_path / f"m.{fmt}"
        expect_error(capsys, ["export", rf, "--format", fmt, "--out", out], "landing descent", "z=20.0")
        assert not out.exists()
    for end in ("hover", "rtl"):  # the other ends do not descend: written
        from uavplan.cli import main

        assert main(["export", str(rf), "--format", "plan", "--out", str(tmp_path / f"{end}.plan"),
                     "--end", end]) == 0
    # formats with no mission end: an end other than landing was ignored without a word before
    for fmt in ("kml", "csv", "geojson", "setpoints"):
        out = tmp_path / f"rtl.{fmt}"
        expect_error(capsys, ["export", rf, "--format", fmt, "--out", out, "--end", "rtl"],
                     f"--end rtl applies to the plan and wpl formats only: {fmt} carries the path")
        assert not out.exists()
    # the same goal moved off the overhang lands
    w2 = w.replace(goal=(120, 50, 30))
    r2 = uavplan.plan(w2, method="drrt", seed=0)
    from uavplan.export import export_result

    m = export_result(r2, "plan", tmp_path / "ok.plan", world=w2)
    assert m.end == "land" and json.loads((tmp_path / "ok.plan").read_text())["mission"]["items"][-1]["command"] == 21


def test_centimetre_vertical_reversals_are_levelled_where_free():
    # a level 200 m leg with a 2 cm bump and a 1 cm zigzag: flown exactly each is a near stop
    # (a 2 cm vertical move takes the jerk limit about 0.5 s); levelled, the leg is flown as
    # the straight leg it is.  Where the levelled segments would touch a roof (a box top
    # 1 cm below the zigzag) the vertices stay
    x = np.arange(0.0, 201.0, 5.0)
    pts = [[v, 0, 20.0] for v in x if v < 100] + [[99.7, 0, 20.0], [100.0, 0, 20.02], [100.3, 0, 20.0]] \
        + [[v, 0, 20.0] for v in x if 100 < v < 150] + [[149.9, 0, 20.0], [150.0, 0, 20.01], [150.1, 0, 19.99],
                                                        [150.2, 0, 20.0]] + [[v, 0, 20.0] for v in x if v > 150]
    P = np.array(pts)
    straight = uavplan.flight.time_parametrize(np.array([[0.0, 0, 20], [200, 0, 20]]))
    w = World((-10, -10, 0), (210, 10, 50), [Box((0, 5, 0), (10, 8, 30))])
    dense, info = densify(w, P)
    assert info.levelled >= 3 and first_bad_segment(w, dense) == -1
    assert np.abs(dense[:, 2] - 20.0).max() < 1e-3  # the zigzag converges pass by pass
    tr = uavplan.fly(P, world=w).trajectory
    assert_limits(tr, M100)
    assert tr.duration == pytest.approx(straight.duration, abs=0.3)
    slow = uavplan.fly(P).trajectory  # no world: flown as given
    assert slow.duration > straight.duration + 5.0
    # a roof just under the zigzag's low vertex: levelling it would not cut it, but lowering
    # the high one would touch a roof at 20.0
    w2 = World((-10, -10, 0), (210, 10, 50), [Box((149.98, -1, 0), (150.02, 1, 20.005))])
    assert w2.path_free(P)
    dense2, _ = densify(w2, P)
    assert first_bad_segment(w2, dense2) == -1
    assert dense2[np.argmin(np.abs(dense2[:, 0] - 150.0)), 2] == pytest.approx(20.01)


def test_a_path_through_a_building_is_not_flown(planned, tmp_path):
    # a result edited by hand (or planned in another world) was flown as given: a trajectory
    # through a building, written to a file with exit 0
    w, r, rf, d = planned
    b = np.asarray(w.boxes[0], float)
    lo, hi = b[:3], b[3:]
    mid = (lo + hi) / 2
    z = (lo[2] + hi[2]) / 2
    a = np.array([lo[0] - 5.0, mid[1], z])
    c = np.array([hi[0] + 5.0, mid[1], z])  # straight through the box's middle
    assert lo[0] < mid[0] < hi[0] and lo[1] < mid[1] < hi[1] and lo[2] < z < hi[2]
    bad = json.loads(rf.read_text())
    bad["smoothed_path"] = [a.tolist(), c.tolist()]
    bf = tmp_path / "through.json"
    bf.write_text(json.dumps(bad))
    p = run_cli("fly", bf, "--out", tmp_path / "t.csv")
    assert p.returncode == 1 and "segment 0 of the path" in p.stdout and "not flown" in p.stdout, p.stdout
    assert not (tmp_path / "t.csv").exists()
    # export refused it already; its message now names the file (it named none)
    p = run_cli("export", bf, "--format", "csv", "--out", tmp_path / "m.csv")
    assert p.returncode == 2 and "through.json: the path to export is not collision-free" in p.stderr, p.stderr
    assert not (tmp_path / "m.csv").exists()
    f = uavplan.fly(np.array([a, c]), world=w)
    assert not f.success and f.trajectory is None and "enters an obstacle" in f.message
    import dataclasses

    with pytest.raises(uavplan.InputError, match="enters an obstacle"):
        dataclasses.replace(r, smoothed_path=np.array([a, c])).trajectory(world=w)
    # without a world there is nothing to check against: flown as given (documented)
    assert uavplan.fly(np.array([a, c])).success


def test_a_path_ending_on_a_roof_is_flown_and_exported():
    # the check above took the leg off the roof (it touches the face) for a collision:
    # fly and export refused every plan to a goal on a roof, which plan() accepts
    w = World((0, 0, 0), (300, 200, 60), [Box((140, 80, 0), (160, 120, 15))])
    r = uavplan.plan(w, (10, 100, 25), (150, 100, 15), method="drrt_plus", seed=0)
    assert r.success and tuple(r.smoothed_path[-1]) == (150.0, 100.0, 15.0)
    assert first_bad_segment(w, r.smoothed_path) == -1  # the exact oracle: touching the roof only
    f = uavplan.fly(r, world=w)
    assert f.success, f.message
    assert first_bad_segment(w, f.trajectory.p) == -1 and np.allclose(f.trajectory.p[-1], (150, 100, 15))
    from uavplan.export import build_mission

    m = build_mission(r.to_dict(w), w, origin={"lat": 60.17, "lon": 24.94, "alt_m": 5.0})
    assert np.allclose(m.local[-1], (150, 100, 15)) and first_bad_segment(w, m.local) == -1
    # a leg that is not the planner's (slanted, into the roof's middle) is still refused
    bad = np.array([[10.0, 100, 25], [150, 100, 14.5], [150, 100, 15]])
    assert not uavplan.fly(bad, world=w).success
