"""Errors carry what their callers act on (the file, the point, the mission), never only text.

A caller that adds context decides by these attributes: a message that happens to start with
a path or with "mission " must not change what the user is told."""

import copy
import json
import pickle

import pytest

from uavplan.errors import InputError, MissionError, PointError, file_error
from uavplan.world import World
from uavplan.world.model import Box


def test_in_file_names_the_file_once():
    e = InputError("coordinate 1e12 is beyond the largest")
    named = e.in_file("city.geojson")
    assert str(named) == "city.geojson: coordinate 1e12 is beyond the largest" and named.source == "city.geojson"
    assert named.in_file("other.json") is named  # already names its file
    f = file_error("a.json", "malformed")
    assert str(f) == "a.json: malformed" and f.in_file("a.json") is f


def test_a_message_that_starts_like_a_path_still_gets_its_file():
    # the text check this replaced took any message starting with the path for one naming it
    e = InputError("city: a bad value")
    assert str(e.in_file("city")) == "city: city: a bad value"


def test_reworded_keeps_type_and_attributes():
    e = PointError("start [1, 2, 3] is inside an obstacle", name="start", reason="obstacle")
    r = e.reworded(f"{e} (hint)")
    assert type(r) is PointError and (r.name, r.reason) == ("start", "obstacle")
    assert str(r) == "start [1, 2, 3] is inside an obstacle (hint)" and str(e).endswith("obstacle")
    m = MissionError("mission m1: bad", mission="m1").reworded("x")
    assert type(m) is MissionError and m.mission == "m1"
    for err in (e, m, file_error("p", "q")):  # the dask backend pickles errors back to the caller
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err) and back.__dict__ == err.__dict__
        assert copy.copy(err).__dict__ == err.__dict__


def test_endpoint_errors_say_which_point_and_why():
    w = World([0, 0, 0], [100, 100, 50], [Box([40, 40, 0], [60, 60, 30])])
    with pytest.raises(PointError) as ei:
        w.check_endpoint([50, 50, 10], "goal")
    assert (ei.value.name, ei.value.reason) == ("goal", "obstacle")
    with pytest.raises(PointError) as ei:
        w.check_endpoint([150, 50, 10], "start")
    assert (ei.value.name, ei.value.reason) == ("start", "bounds")
    wc = w.with_clearance(3.0)
    with pytest.raises(PointError) as ei:
        wc.check_endpoint([38, 50, 10], "start")
    assert (ei.value.name, ei.value.reason) == ("start", "clearance")


def test_plan_keeps_the_point_error():
    import uavplan

    w = World([0, 0, 0], [100, 100, 50], [Box([40, 40, 0], [60, 60, 30])])
    with pytest.raises(PointError) as ei:
        uavplan.plan(w, [50, 50, 10], [90, 90, 10], method="rrt_connect", seed=0)
    assert ei.value.name == "start" and ei.value.reason == "obstacle"


def test_deconflict_names_the_fleet_file_for_a_mission_error(tmp_path, capsys):
    from uavplan.cli import main

    World([0, 0, 0], [200, 200, 60], [Box([90, 90, 0], [110, 110, 40])]).to_json(tmp_path / "w.json")
    fleet = {"format": "uavplan.fleet/1", "world": "w.json", "separation": {"horizontal_m": 30, "vertical_m": 15},
             "missions": [{"id": "mission a", "start": [100, 100, 10], "goal": [180, 180, 10]}]}
    f = tmp_path / "fleet.json"
    f.write_text(json.dumps(fleet))
    try:
        rc = main(["deconflict", str(f), "--out", str(tmp_path / "plans.json")])
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert f"{f}: mission mission a: start [100.0, 100.0, 10.0] is inside an obstacle" in err
    assert not (tmp_path / "plans.json").exists()
