"""QGroundControl .plan export: our validator, MAVSDK's importer (two in-process MAVSDK
instances, an autopilot and a ground station, talking MAVLink over 127.0.0.1 UDP), and the
lat/lon round trip."""

import copy
import os
import json
import socket
from pathlib import Path

import numpy as np
import pytest

import uavplan
import uavplan.airspace
from cli_util import assert_one_line_error, run_cli
from uavplan.export import export_result
from uavplan.export.validate import plan_errors

pytest.importorskip("pyproj", reason="geo-referencing needs pyproj (extra [geo])")
from uavplan.export.geo import LocalFrame  # noqa: E402

ORIGIN = {"lat": 52.0116, "lon": 4.3571, "alt_m": -0.5}
ROOT_SRC = Path(__file__).resolve().parents[1] / "src"


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    d = tmp_path_factory.mktemp("qgc")
    w = uavplan.paper_city(3).replace(origin=ORIGIN)
    wf = d / "city.json"
    w.to_json(wf)
    r = uavplan.plan(w, method="drrt", seed=0)
    assert r.success
    rf = d / "result.json"
    r.save(rf, world=str(wf))
    out = d / "mission.plan"
    proc = run_cli("export", rf, "--format", "plan", "--out", out)
    assert proc.returncode == 0, proc.stderr
    return w, r, rf, out


def test_plan_passes_our_validator_and_has_the_qgc_fields(planned):
    w, r, rf, out = planned
    d = json.loads(out.read_text())
    assert plan_errors(d) == []
    assert d["fileType"] == "Plan" and d["version"] == 1 and d["groundStation"]
    m = d["mission"]
    assert m["version"] == 2 and m["firmwareType"] == 12 and m["vehicleType"] == 2
    assert m["cruiseSpeed"] > 0 and m["hoverSpeed"] > 0
    items = m["items"]
    # take-off, then waypoints with a speed change before each leg whose speed changes, then
    # the default end: a landing at the goal
    cmds = [it["command"] for it in items]
    assert cmds[0] == 22 and cmds[-1] == 21 and set(cmds[1:-1]) <= {16, 178} and cmds[1] == 178
    assert all(it["frame"] == (2 if it["command"] == 178 else 3) and it["type"] == "SimpleItem"
               and len(it["params"]) == 7 for it in items)
    assert [it["doJumpId"] for it in items] == list(range(1, len(items) + 1))
    speeds = [it["params"][1] for it in items if it["command"] == 178]
    assert all(1.0 <= v <= 10.0 for v in speeds) and max(speeds) == m["cruiseSpeed"] == 10.0
    land = items[-1]
    wps = [it for it in items if it["command"] == 16]
    assert land["params"][4:6] == wps[-1]["params"][4:6]  # lands where the last leg ends: the goal
    assert d["geoFence"]["version"] == 2 and d["rallyPoints"]["version"] == 2
    # thinned: far fewer items than smoothed samples, at least one leg per raw turn is not required
    assert 2 <= len(wps) + 1 < len(r.smoothed_path)


def test_lat_lon_round_trip_within_a_decimetre(planned):
    w, r, rf, out = planned
    d = json.loads(out.read_text())
    frame = LocalFrame.from_origin(ORIGIN)
    items = [it for it in d["mission"]["items"] if it["command"] in (16, 22)]
    lla = np.array([[it["params"][4], it["params"][5], ORIGIN["alt_m"] + it["params"][6]] for it in items])
    local = frame.from_geo(lla)
    # each waypoint is a vertex of the smoothed path
    dist = np.linalg.norm(local[:, None, :] - r.smoothed_path[None, :, :], axis=2).min(axis=1)
    assert dist.max() < 0.1
    home = d["mission"]["plannedHomePosition"]
    hl = frame.from_geo([home])[0]
    assert np.allclose(hl, [r.start[0], r.start[1], 0.0], atol=0.1)
    # the thinned legs are collision-free and stay within the tolerance of the smoothed path
    assert w.path_free(local)


@pytest.mark.parametrize("mutate, msg", [
    (lambda d: d.update(fileType="Mission"), "fileType"),
    (lambda d: d["mission"].update(version=1), "mission.version"),
    (lambda d: d["mission"]["items"][2].pop("doJumpId"), "lacks doJumpId"),
    (lambda d: d["mission"]["items"][2].update(doJumpId=7), "doJumpId must be 3"),
    (lambda d: d["mission"]["items"][2].pop("AMSLAltAboveTerrain"), "together"),
    (lambda d: d["mission"]["items"][2]["params"].pop(), "7 numbers"),
    (lambda d: d["mission"]["items"][2].update(frame=0), "frame must be 3"),
    (lambda d: d["mission"]["items"][0].update(command=16), "take-off"),
    (lambda d: d["mission"]["items"][2]["params"].__setitem__(4, 123.0), "out of range"),
    (lambda d: d["mission"]["items"][2].update(Altitude=-999.0), "Altitude == param 7"),
    (lambda d: d["mission"]["items"][1].update(frame=3), "frame must be 2"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(1, -3.0), "positive speed"),
    (lambda d: d["mission"]["items"].insert(3, dict(d["mission"]["items"][-1])), "at most one end"),
    (lambda d: d["mission"]["items"][-1].update(command=31), "must be waypoints"),
    (lambda d: d.pop("rallyPoints"), "rallyPoints"),
    (lambda d: d["geoFence"].update(version=1), "geoFence"),
    (lambda d: d["mission"].update(plannedHomePosition=[1, 2]), "plannedHomePosition"),
    (lambda d: d["mission"].update(cruiseSpeed=0), "cruiseSpeed"),
])
def test_validator_catches_each_rule(planned, mutate, msg):
    d = json.loads(planned[3].read_text())
    bad = copy.deepcopy(d)
    mutate(bad)
    errs = plan_errors(bad)
    assert errs and any(msg in e for e in errs), errs


def _free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_mavsdk_imports_the_plan(planned):
    mavsdk = pytest.importorskip("mavsdk", reason="needs the PyPI package mavsdk (extra [mission])")
    from mavsdk.plugins.mission_raw import MissionRaw

    w, r, rf, out = planned
    text = out.read_text()
    d = json.loads(text)
    port = _free_udp_port()
    autopilot = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT))
    station = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    try:
        assert autopilot.add_any_connection(f"udpout://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
        assert station.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
        system = station.first_autopilot(10.0)
        assert system is not None, "the ground station saw no autopilot over UDP"
        data = MissionRaw(system).import_qgroundcontrol_mission_from_string(text)
    finally:
        station.destroy()
        autopilot.destroy()
    items = data.mission_items
    ours = d["mission"]["items"]
    assert len(items) == len(ours)
    for got, want in zip(items, ours):
        assert got.command == want["command"] and got.frame == want["frame"]
        assert got.x == round(want["params"][4] * 1e7) and got.y == round(want["params"][5] * 1e7)
        assert got.z == pytest.approx(want["params"][6], abs=1e-4)
        if got.command == 178:  # a speed change: ground speed (1), the leg's speed
            assert got.param1 == 1 and got.param2 == pytest.approx(want["params"][1])
    cmds = [it.command for it in items]
    assert cmds[0] == 22 and cmds[1] == 178 and cmds[-1] == 21 and cmds.count(178) >= 2


def test_export_needs_a_geo_reference(tmp_path):
    w = uavplan.paper_city(1)  # no origin
    r = uavplan.plan(w, method="rrt", seed=0)
    rf = tmp_path / "r.json"
    r.save(rf, world=w)
    out = tmp_path / "m.plan"
    assert_one_line_error(run_cli("export", rf, "--format", "plan", "--out", out), str(rf), "--origin")
    assert not out.exists()
    proc = run_cli("export", rf, "--format", "plan", "--out", out, "--origin", "60.17,24.94,12")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(out.read_text())
    assert d["mission"]["plannedHomePosition"][2] == 12.0
    assert_one_line_error(run_cli("export", rf, "--format", "plan", "--out", out, "--origin", "91,0"), "--origin")
    m = export_result(rf, "plan", tmp_path / "p.plan", origin={"lat": 10, "lon": 20, "alt_m": 0},
                      firmware="ardupilot")
    assert json.loads((tmp_path / "p.plan").read_text())["mission"]["firmwareType"] == 3
    assert len(m.local) >= 2


def test_export_refuses_failed_and_malformed_results(tmp_path):
    failed = tmp_path / "f.json"
    failed.write_text(json.dumps({"format": "uavplan.result/1", "success": False, "message": "no path",
                                  "path": []}))
    assert_one_line_error(run_cli("export", failed, "--format", "plan", "--out", tmp_path / "m.plan"),
                          "a failed plan", "no path to export")
    bad = tmp_path / "b.json"
    bad.write_text('{"format": "uavplan.world/1"}')
    assert_one_line_error(run_cli("export", bad, "--format", "wpl", "--out", tmp_path / "m.wpl"), "not a uavplan.result/1")
    bad.write_text('{"format": "uavplan.result/1", "success": true, "path": [[0, 0]]}')
    assert_one_line_error(run_cli("export", bad, "--format", "csv", "--out", tmp_path / "m.csv"), "'path'")
    assert not any(p.suffix in (".plan", ".wpl", ".csv") for p in tmp_path.iterdir())


def test_export_refuses_badly_typed_result_fields(tmp_path):
    # each was an internal error (TypeError, AttributeError, ValueError) where it was first used,
    # or (legs that do not agree with the path) a mission exported from the wrong points
    rf = tmp_path / "r.json"
    proc = run_cli("plan", "--via", "200,300,20", "--out", rf)
    assert proc.returncode == 0, proc.stderr
    good = json.loads(rf.read_text())
    legs = good["extra"]["mission"]["legs"]
    cases = [(lambda d: d.update(world_fingerprint=5), "'world_fingerprint' must be a string, got int"),
             (lambda d: d.update(params="x"), "'params' must be an object, got str"),
             (lambda d: d["params"].update(geozones="x"), "'params.geozones' must be an object"),
             (lambda d: d["extra"].update(mission="x"), "'extra.mission' must be an object"),
             (lambda d: d["extra"]["mission"].update(legs=[{"path": "x"}] + legs[1:]),
              "'extra.mission.legs[0].path' must be a non-empty list of finite"),
             (lambda d: d["extra"]["mission"]["legs"][1].update(smoothed_path=[[0, 0, float("nan")]]),
              "'extra.mission.legs[1].smoothed_path'"),
             (lambda d: d.update(path=d["path"][:1], smoothed_path=None), "do not agree")]
    out = tmp_path / "m.plan"
    for change, needle in cases:
        d = json.loads(json.dumps(good))
        change(d)
        bad = tmp_path / "b.json"
        bad.write_text(json.dumps(d))
        assert_one_line_error(run_cli("export", bad, "--format", "plan", "--origin", "60,24,0", "--out", out), needle)
        assert not out.exists()
    d = json.loads(json.dumps(good))
    d["world_fingerprint"] = 5
    (tmp_path / "b.json").write_text(json.dumps(d))
    assert_one_line_error(run_cli("fly", tmp_path / "b.json", "--out", tmp_path / "t.csv"), "'world_fingerprint'")
    # an origin off the ground's altitudes, a speed no multirotor flies: exported as given before
    for opts, needle in ((["--origin", "60,24,1e12"], "altitude must be in [-1000, 10000] m AMSL"),
                         (["--origin", "60,24,0", "--cruise-speed", "1e9"], "cruise speed must be in (0, 150] m/s"),
                         (["--origin", "60,24,0", "--hover-speed", "0"], "hover speed must be in (0, 150] m/s"),
                         (["--origin", "60,24,0", "--tolerance", "1e12"], "--tolerance must be a number of metres in [0, 1e6)")):
        assert_one_line_error(run_cli("export", rf, "--format", "plan", *opts, "--out", out), needle)
        assert not out.exists()
    assert run_cli("export", rf, "--format", "plan", "--origin", "60,24,0", "--out", out).returncode == 0


def test_end_to_end_import_plan_export_on_delft(shared_data, tmp_path):
    import subprocess
    import sys

    world = tmp_path / "delft.json"
    proc = run_cli("import", "cityjson", shared_data / "cityjson" / "delft.json", "--out", world)
    assert proc.returncode == 0, proc.stderr
    res = tmp_path / "r.json"
    proc = run_cli("plan", "--world", world, "--planner", "rrt", "--clearance", "2", "--ceiling", "35", "--out", res)
    assert proc.returncode == 0, proc.stderr
    plan = tmp_path / "m.plan"
    proc = run_cli("export", res, "--format", "plan", "--out", plan)
    assert proc.returncode == 0, proc.stderr
    d = json.loads(plan.read_text())
    assert plan_errors(d) == []
    val = subprocess.run([sys.executable, "-m", "uavplan.export.validate", str(plan)], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT_SRC)}, timeout=120)
    assert val.returncode == 0 and val.stdout.strip().endswith("ok"), val.stdout + val.stderr
    w = uavplan.load_world(world)
    frame = LocalFrame.from_origin(w.origin)
    items = [it for it in d["mission"]["items"] if it["command"] in (16, 22)]
    local = frame.from_geo([[it["params"][4], it["params"][5], w.origin["alt_m"] + it["params"][6]] for it in items])
    grown, _ = uavplan.airspace.apply_airspace(w, {"ceiling_m": 35, "clearance_m": 2})
    assert grown.path_free(local)  # every leg of the flown mission keeps the clearance
    assert local[:, 2].max() <= 35 + 1e-6
    d["mission"]["items"][0]["command"] = 16
    plan.write_text(json.dumps(d))
    val = subprocess.run([sys.executable, "-m", "uavplan.export.validate", str(plan)], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT_SRC)}, timeout=120)
    assert val.returncode == 2 and "take-off" in val.stdout
