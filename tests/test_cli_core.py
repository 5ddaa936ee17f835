"""`uavplan map` and `uavplan plan`: outputs, summaries, exit codes, one-line errors."""

import json

import pytest

from cli_util import assert_one_line_error, expect_error, run_cli


def test_map_then_plan(tmp_path):
    w = tmp_path / "city.json"
    p = run_cli("map", "--seed", 3, "--out", w)
    assert p.returncode == 0, p.stderr
    d = json.loads(w.read_text())
    assert d["format"] == "uavplan.world/1" and d["start"] == [10, 10, 1] and d["goal"] == [470, 420, 50]
    out = tmp_path / "r.json"
    png = tmp_path / "r.png"
    p = run_cli("plan", "--world", w, "--planner", "drrt", "--seed", 1, "--out", out, "--png", png)
    assert p.returncode == 0, p.stderr
    assert "reached goal" in p.stdout and "smoothed" in p.stdout
    r = json.loads(out.read_text())
    assert r["format"] == "uavplan.result/1" and r["success"] and r["planner"] == "drrt"
    assert r["world"] == str(w) and len(r["path"]) == r["metrics"]["waypoints"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_default_city_and_options(tmp_path):
    p = run_cli("plan", "--planner", "rrt", "-o", "step_size=8", "--out", tmp_path / "r.json")
    assert p.returncode == 0, p.stderr
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["params"]["step_size"] == 8 and r["world"]["format"] == "uavplan.world/1"


def test_no_path_exits_1(tmp_path):
    w = tmp_path / "wall.json"
    w.write_text(json.dumps({"format": "uavplan.world/1", "bounds": {"min": [0, 0, 0], "max": [100, 100, 100]},
                             "obstacles": [{"type": "box", "min": [40, 0, 0], "max": [60, 100, 100]}]}))
    p = run_cli("plan", "--world", w, "--planner", "rrt", "--start", "10,50,10", "--goal", "90,50,10",
                "-o", "max_failed=100")
    assert p.returncode == 1 and "FAILED" in p.stdout


BAD = [
    (["plan", "--start", "250,250,1e9"], "outside the bounds"),
    (["plan", "--start", "nan,10,1"], "finite"),
    (["plan", "--goal", "1,2"], "X,Y,Z"),
    (["plan", "--planner", "teleport"], "unknown planner"),
    (["plan", "--world", "missing.json"], "no such file"),
    (["plan", "-o", "step_min=20", "-o", "step_max=15"], "step_min"),
    (["plan", "-o", "p_target=2"], "p_target"),
    (["plan", "-o", "bogus=1"], "unknown option"),
    (["plan", "--seed", "-3"], "seed"),
    (["plan", "--frobnicate"], "uavplan: error: unrecognized arguments: --frobnicate"),  # the prefix once
    (["map", "--seed", "1"], "--out"),
]


@pytest.mark.parametrize("args, needle", BAD)
def test_bad_input_exit_2_one_line_no_output(tmp_path, args, needle):
    out = tmp_path / "out.json"
    extra = ["--out", out] if args[0] == "plan" else []
    p = run_cli(*args, *extra, cwd=tmp_path)
    assert_one_line_error(p, needle)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no half-written or temporary file either


def test_start_inside_a_building(tmp_path):
    import uavplan

    b = uavplan.paper_city(0).boxes[0]
    c = ",".join(str(v) for v in (b[:3] + b[3:]) / 2)
    p = run_cli("plan", "--start", c, "--out", tmp_path / "o.json", cwd=tmp_path)
    assert_one_line_error(p, "inside an obstacle")
    assert not (tmp_path / "o.json").exists()


@pytest.mark.parametrize("content, needle", [
    ("{oops", "malformed JSON"),
    ('{"format": "uavplan.world/1", "bounds": {"min": [0,0,0], "max": [1,1,1]}, "obstacles": 5}', "obstacles"),
    ("", "malformed JSON"),
])
def test_malformed_world_file(tmp_path, content, needle):
    w = tmp_path / "bad.json"
    w.write_text(content)
    p = run_cli("plan", "--world", w, "--out", tmp_path / "o.json")
    assert_one_line_error(p, needle, "bad.json")
    assert not (tmp_path / "o.json").exists()


def test_output_folder_missing(tmp_path):
    p = run_cli("map", "--out", tmp_path / "no" / "such" / "dir" / "w.json")
    assert_one_line_error(p, "does not exist")


def test_planners_listing():
    p = run_cli("planners")
    assert p.returncode == 0 and "drrt" in p.stdout and "p_target" in p.stdout
    p = run_cli("planners", "--json")
    assert json.loads(p.stdout)["planners"]


def test_negative_coordinates_need_no_equals_sign(tmp_path):
    # argparse took "-50,-40,10" for an option ("expected one argument"): only --start=-50,... worked
    from uavplan.world.model import Box, World

    wf = tmp_path / "w.json"
    World((-100, -100, 0), (100, 100, 50), [Box((-10, -10, 0), (10, 10, 30))]).to_json(wf)
    p = run_cli("plan", "--world", wf, "--start", "-50,-40,10", "--goal", "50,-0.5e1,10",
                "--out", tmp_path / "r.json")
    assert p.returncode == 0, p.stderr
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["start"] == [-50.0, -40.0, 10.0] and r["goal"] == [50.0, -5.0, 10.0]
    p = run_cli("plan", "--world", wf, "--start", "-500,-40,10", "--goal", "50,-5,10", "--out", tmp_path / "s.json")
    assert_one_line_error(p, "start [-500.0, -40.0, 10.0] is outside the bounds")


@pytest.mark.parametrize("args, needle", [
    (["view", "r.json", "--out", "v.png"], "--out v.png: a page is written as .html or .htm"),
    (["map", "--seed", "1", "--out", "w.txt"], "a world file is written as .json"),
    (["map", "--seed", "1", "--out", "w"], "not a name without a suffix"),
    (["plan", "--png", "p.html"], "--png p.html: the figure is written as .png or .svg"),
    (["plan", "--html", "p.png"], "--html p.png"),
    (["plan", "--out", "r.plan"], "a result is written as .json"),
    (["fly", "r.json", "--out", "t.json", "--png", "t.jpg"], "--png t.jpg"),
    (["fly", "r.json", "--out", "t.txt"], "a trajectory is written as .csv or .json"),
    (["export", "r.json", "--format", "kml", "--out", "m.plan"], "kml output is written as .kml, not .plan"),
    (["export", "r.json", "--format", "plan", "--out", "m.PLAN.json"], "plan output is written as .plan"),
    (["scenario", "--out", "s.html"], "a scenario is written as .json"),
    (["simulate", "s.json", "--out", "log.csv"], "a flight log is written as .json"),
    (["fleet", "--world", "w.json", "--missions", "2", "--window", "9", "--out", "f.csv"], "a fleet file"),
    (["deconflict", "f.json", "--out", "p.csv"], "a plans file is written as .json"),
    (["bench", "--out", "b.json"], "the results table is written as .csv"),
])
def test_an_output_named_for_another_format_is_refused(tmp_path, monkeypatch, capsys, args, needle):
    monkeypatch.chdir(tmp_path)
    expect_error(capsys, args, needle)
    assert list(tmp_path.iterdir()) == []


def test_output_suffixes_in_any_case(tmp_path):
    p = run_cli("map", "--seed", "1", "--out", tmp_path / "W.JSON")
    assert p.returncode == 0 and (tmp_path / "W.JSON").is_file()
