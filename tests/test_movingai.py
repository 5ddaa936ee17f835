"""Moving AI .3dmap / .3dscen readers and the `uavplan movingai` command."""

import csv

import numpy as np
import pytest

import uavplan
from cli_util import assert_one_line_error, run_cli
from oracle import path_enters_obstacle
from uavplan.errors import InputError
from uavplan.world.movingai import read_3dmap, read_3dscen


def _write(path, text):
    path.write_text(text)
    return path


def test_read_simple_map(shared_data):
    path = shared_data / "movingai3d" / "Simple.3dmap"
    w = uavplan.load_world(path)
    lines = path.read_text().split("\n")
    W, H, D = map(int, lines[0].split()[1:])
    assert w.voxels.shape == (W, H, D) and np.array_equal(w.hi, [W, H, D]) and w.voxels.res == 1.0
    xyz = np.array([ln.split() for ln in lines[1:] if ln.strip()], int)
    assert w.voxels.occ[tuple(xyz.T)].all() and w.voxels.occ.sum() == len(np.unique(xyz, axis=0))
    # the world answers point questions from the voxels: a blocked voxel's centre is not free
    x, y, z = xyz[0]
    assert not w.point_free((x + 0.5, y + 0.5, z + 0.5))


def test_read_scenario(shared_data):
    s = read_3dscen(shared_data / "movingai3d" / "Complex.3dmap.3dscen")
    assert len(s) == 10_000 and s.map_name == "Complex.3dmap"
    assert s.start.dtype == np.int64 and s.start.shape == (10_000, 3)
    assert np.all(s.optimal_cost > 0)


def test_small_map_round_trip_and_sampling_planner(tmp_path):
    p = _write(tmp_path / "wall.3dmap", "voxel 6 6 3\n" + "".join(f"3 {y} {z}\n" for y in range(5)
                                                                for z in range(3)))
    w = uavplan.load_world(p)
    assert w.voxels.occ.sum() == 15
    r = uavplan.plan(w, (1.5, 1.5, 1.5), (4.5, 1.5, 1.5), method="astar")
    assert r.success and not path_enters_obstacle(w, r.path)
    assert not path_enters_obstacle(w, r.smoothed_path)
    # the sampling planners ask the same voxel world (exact voxel traversal)
    r = uavplan.plan(w, (1.5, 1.5, 1.5), (4.5, 1.5, 1.5), method="rrt", step_size=1.0, goal_threshold=0.5)
    assert r.success and not path_enters_obstacle(w, r.path)
    assert r.metrics["length_m"] > 3.0 + 2 * 2.5  # it had to go round the wall (y = 0..5)


@pytest.mark.parametrize("text, where", [
    ("", "line 1"),
    ("voxel 3 3\n", "line 1"),
    ("voxel 3 3 x\n", "line 1"),
    ("voxel 3 3 3\n1 1 1\n1 1\n", "line 3"),
    ("voxel 3 3 3\n1 1 1\n1 1 q\n", "line 3: column 3"),
    ("voxel 3 3 3\n1 1 1\n2 2 3\n", "line 3: coordinate 3 is outside"),
    ("voxel 3 3 3\n-1 0 0\n", "line 2"),
])
def test_malformed_map(tmp_path, text, where):
    p = _write(tmp_path / "bad.3dmap", text)
    with pytest.raises(InputError) as e:
        read_3dmap(p)
    assert str(p) in str(e.value) and where in str(e.value)


@pytest.mark.parametrize("text, where", [
    ("", "line 1"),
    ("version 2\nm.3dmap\n", "line 1"),
    ("version 1\n", "line 2"),
    ("version 1\nm.3dmap\n0 0 0 1 1 1 1.7 1.0\n0 0 0 1 1 1.5 1 1\n", "line 4: column 6"),
    ("version 1\nm.3dmap\n0 0 0 1 1 1 1.7\n", "line 3: expected 8"),
    ("version 1\nm.3dmap\n0 -1 0 1 1 1 1.7 1\n", "line 3: column 2"),
    ("version 1\nm.3dmap\n0 0 0 1 1 1 nan 1\n", "line 3: column 7"),
])
def test_malformed_scenario(tmp_path, text, where):
    p = _write(tmp_path / "bad.3dscen", text)
    with pytest.raises(InputError) as e:
        read_3dscen(p)
    assert str(p) in str(e.value) and where in str(e.value)


def test_cli_runs_problems_and_writes_csv(shared_data, tmp_path):
    base = shared_data / "movingai3d"
    out = tmp_path / "res.csv"
    proc = run_cli("movingai", base / "Simple.3dmap", base / "Simple.3dmap.3dscen", "--limit", "40", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "40 problems, 0 mismatches" in proc.stdout and "median time" in proc.stdout
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 40 and list(rows[0]) == ["index", "start", "goal", "optimal_cost", "cost", "expanded",
                                                 "time_s"]
    scen = read_3dscen(base / "Simple.3dmap.3dscen")
    for i, row in enumerate(rows):
        assert int(row["index"]) == i and row["start"] == " ".join(map(str, scen.start[i]))
        assert abs(float(row["cost"]) - scen.optimal_cost[i]) <= 1e-4 and int(row["expanded"]) > 0


def test_cli_reports_no_path_and_mismatch(tmp_path):
    m = _write(tmp_path / "box.3dmap", "voxel 5 5 5\n" + "".join(
        f"{x} {y} {z}\n" for x in range(1, 4) for y in range(1, 4) for z in range(1, 4) if (x, y, z) != (2, 2, 2)))
    s = _write(tmp_path / "box.3dscen", "version 1\nbox.3dmap\n0 0 0 2 2 2 3.4 1\n0 0 0 4 0 0 4.0 1\n"
                                        "0 0 0 4 4 0 9.0 1\n")
    out = tmp_path / "r.csv"
    proc = run_cli("movingai", m, s, "--out", out)
    assert proc.returncode == 1
    assert "3 problems, 1 mismatches" in proc.stdout and "1 without a path" in proc.stdout
    rows = list(csv.DictReader(out.open()))
    assert rows[0]["cost"] == "" and float(rows[1]["cost"]) == 4.0


def test_cli_malformed_input_leaves_no_file(tmp_path, shared_data):
    out = tmp_path / "r.csv"
    bad = _write(tmp_path / "bad.3dscen", "version 1\nSimple.3dmap\n1 2 3 4 5 6 7.0\n")
    proc = run_cli("movingai", shared_data / "movingai3d" / "Simple.3dmap", bad, "--out", out)
    assert_one_line_error(proc, str(bad), "line 3")
    assert not out.exists() and not list(tmp_path.glob("*.tmp"))
    far = _write(tmp_path / "far.3dscen", "version 1\nSimple.3dmap\n1 2 3 400 5 6 7.0 1\n")
    proc = run_cli("movingai", shared_data / "movingai3d" / "Simple.3dmap", far, "--out", out)
    assert_one_line_error(proc, str(far), "line 3", "outside the map")
    proc = run_cli("movingai", tmp_path / "nope.3dmap", bad)
    assert_one_line_error(proc, "nope.3dmap")
