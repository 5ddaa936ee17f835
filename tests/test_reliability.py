"""Issue 20: no input may switch off collision checking, destroy a file or hang a planner.

One regression test (or a few) per finding of the adversarial run; each failed before
its fix.  Paths are checked by the exact rational oracle (tests/oracle.py)."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import oracle
import uavplan
from cli_util import ROOT, expect_error, run_cli
from uavplan import Box, InputError, Prism, World

PLANNERS = uavplan.planners.names()


# ---------------------------------------------------------------- 2. huge coordinates


@pytest.mark.parametrize("make", [
    lambda: World((0, 0, 0), (1e155, 1e155, 1e155)),
    lambda: World((0, 0, 0), (100, 100, 60), [Box((-1e308, -1e308, 0), (1e308, 1e308, 1))]),
    lambda: World((0, 0, 0), (100, 100, 60), [Prism([[(0, 0), (3e9, 0), (0, 5)]], 0, 1)]),
    lambda: World((0, 0, 0), (100, 100, 60), [Prism([[(0, 0), (3, 0), (0, 5)]], 0, 1e300)]),
])
def test_huge_finite_coordinates_refuse_the_world_naming_the_value(make):
    with pytest.raises(InputError) as e:
        make()
    msg = str(e.value)
    assert "\n" not in msg and "e+" in msg and "largest coordinate" in msg


def test_world_file_with_huge_coordinates_is_one_line_bad_input(tmp_path, capsys):
    w = tmp_path / "w.json"
    w.write_text(json.dumps({"format": "uavplan.world/1", "bounds": {"min": [0, 0, 0], "max": [100, 100, 60]},
                             "obstacles": [{"type": "box", "min": [-1e308, -1e308, 0], "max": [1e308, 1e308, 1]}]}))
    expect_error(capsys, ["plan", "--world", w, "--start", "5,5,10", "--goal", "90,90,10"], "1e+308", str(w))


@pytest.mark.parametrize("method", ["rrt", "astar", "aco"])
def test_largest_accepted_coordinates_still_block_a_box(method):
    """At the limit, a point inside a box is never free and planners raise nothing."""
    big = uavplan.world.model.MAX_COORD
    w = World((big - 200, big - 200, 0), (big, big, 60), [Box((big - 120, big - 200, 0), (big - 80, big, 60))])
    assert not w.point_free((big - 100, big - 100, 30))
    r = uavplan.plan(w, (big - 190, big - 100, 30), (big - 10, big - 100, 30), method=method)
    assert not r.success and r.path.shape == (0, 3)
    assert "enclosed" in r.message  # the wall cuts the world in two


# ---------------------------------------------------------------- 3. outputs vs inputs


@pytest.fixture()
def result_file(tmp_path):
    w = tmp_path / "w.json"
    r = tmp_path / "r.json"
    assert run_cli("map", "--seed", 0, "--out", w).returncode == 0
    p = run_cli("plan", "--world", w, "--out", r, "--tree")
    assert p.returncode == 0, p.stderr
    return w, r


def _same_file_cases(tmp_path, w, r):
    link = tmp_path / "link.json"
    link.symlink_to(w)
    gif_link = tmp_path / "link.gif"
    gif_link.symlink_to(w)
    (tmp_path / "sub").mkdir(exist_ok=True)
    csv = tmp_path / "b.csv"
    csv.write_text("x\n")
    # outputs must be named for what they hold (.png, .html, .csv): links so named to the inputs
    links = {}
    for name, target in (("w.png", w), ("x.png", tmp_path / "x.json"), ("y.html", tmp_path / "y.json"),
                         ("r.csv", r), ("w.csv", w), ("r.html", r), ("w.html", w)):
        links[name] = tmp_path / "sub" / name
        links[name].symlink_to(target)  # x.json and y.json do not exist: links to new paths
    return [
        (["plan", "--world", w, "--out", w], w),
        (["plan", "--world", w, "--out", link], w),
        (["plan", "--world", w, "--png", tmp_path / "sub" / ".." / "sub" / "w.png"], w),
        (["plan", "--world", w, "--out", tmp_path / "x.json", "--png", links["x.png"]], None),
        (["plan", "--world", w, "--out", tmp_path / "y.json", "--html", links["y.html"]], None),
        (["table", csv, "--out", csv], csv),
        (["export", r, "--format", "csv", "--out", links["r.csv"]], r),
        (["export", r, "--format", "csv", "--out", links["w.csv"]], w),  # the world the result names
        (["export", r, "--format", "csv", "--world", w, "--out", links["w.csv"]], w),
        (["view", r, "--out", links["r.html"]], r),
        (["view", r, "--out", tmp_path / ".." / tmp_path.name / "sub" / "w.html"], w),  # the world r names, respelt
        (["animate", r, "--world", w, "--out", gif_link], w),
        (["import", "geojson", w, "--out", w], w),
        (["bench", "--planner", "drrt", "--out", tmp_path / "bb.csv", "--ompl-log", tmp_path / "bb.csv"], None),
        (["bench", "--planner", "drrt", "--world", w, "--out", tmp_path / "z.csv", "--ompl-log", w], w),
        (["bench", "--planner", "drrt", "--out", tmp_path / "c.csv", "--ompl-log", tmp_path / "c.jsonl"], None),
    ]


def test_an_output_that_is_an_input_or_another_output_is_refused(tmp_path, result_file, capsys):
    w, r = result_file
    before = {p: p.read_bytes() for p in (w, r)}
    for args, kept in _same_file_cases(tmp_path, w, r):
        expect_error(capsys, args, "same file")
        if kept is not None and kept in before:
            assert kept.read_bytes() == before[kept], args
    assert not (tmp_path / "x.json").exists() and not (tmp_path / "bb.csv").exists()


def test_map_and_plan_still_write_distinct_outputs(tmp_path):
    w = tmp_path / "w.json"
    assert run_cli("map", "--out", w).returncode == 0
    p = run_cli("plan", "--world", w, "--out", tmp_path / "r.json", "--png", tmp_path / "r.png")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "r.json").stat().st_size > 0 and (tmp_path / "r.png").stat().st_size > 0


# ---------------------------------------------------------------- 4. atomic writes


def test_atomic_write_refuses_fifos_devices_and_directories(tmp_path):
    from uavplan._io import write_json

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target in (fifo, Path("/dev/null"), tmp_path):
        with pytest.raises(InputError):
            write_json(target, {"a": 1})
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


def test_atomic_write_follows_a_symlink_and_keeps_it(tmp_path):
    from uavplan._io import write_json

    target = tmp_path / "real.json"
    target.write_text("{}\n")
    os.chmod(target, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to(target)
    write_json(link, {"a": 1})
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text()) == {"a": 1}
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640  # the replaced file keeps its mode


def test_cli_output_to_a_fifo_is_bad_input_before_any_work(tmp_path, capsys):
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    expect_error(capsys, ["map", "--out", fifo], "FIFO")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_temp_left_by_a_killed_writer_is_removed_by_the_next_write(tmp_path):
    from uavplan._io import write_json

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".out.json.{dead.pid}.abc123.tmp"
    stale.write_bytes(b"")
    write_json(tmp_path / "out.json", [1])
    assert not stale.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_killed_animate_leaves_no_temp_file(tmp_path, result_file):
    """kill -9 while the frames are rendered (as soon as a file appears beside the output,
    or after 25 s of a 2,000-frame animation): nothing is left beside the output."""
    _, r = result_file
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    out = tmp_path / "anim" / "a.gif"
    out.parent.mkdir()
    p = subprocess.Popen([sys.executable, "-m", "uavplan", "animate", r, "--out", out, "--frames", "2000",
                          "--dpi", "20"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 25
    while time.time() < deadline and not any(out.parent.iterdir()) and p.poll() is None:
        time.sleep(0.05)
    p.kill()
    p.wait()
    assert list(out.parent.iterdir()) == []


# ---------------------------------------------------------------- 5. bench workers


def test_pool_workers_exit_when_the_parent_is_killed():
    code = ("import sys, time; sys.path.insert(0, %r)\n"
            "from uavplan.experiments.pool import _Worker, _context\n"
            "ws = [_Worker(_context()) for _ in range(3)]\n"
            "print(' '.join(str(w.proc.pid) for w in ws), flush=True)\n"
            "time.sleep(120)\n") % str(ROOT / "src")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    pids = [int(x) for x in p.stdout.readline().split()]
    assert len(pids) == 3
    time.sleep(1.0)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()

    def alive(pid):
        try:
            with open(f"/proc/{pid}/status") as f:
                return "\nState:\tZ" not in f.read()
        except FileNotFoundError:
            return False

    deadline = time.time() + 10
    while time.time() < deadline and any(alive(q) for q in pids):
        time.sleep(0.2)
    left = [q for q in pids if alive(q)]
    for q in left:
        os.kill(q, signal.SIGKILL)
    assert not left, f"workers {left} outlived their parent"


# ---------------------------------------------------------------- 6. time limits, enclosed goals


def _sealed_goal_world():
    walls = [Box((40, 40, 10), (60, 60, 12)), Box((40, 40, 28), (60, 60, 30)), Box((40, 40, 12), (42, 60, 28)),
             Box((58, 40, 12), (60, 60, 28)), Box((42, 40, 12), (58, 42, 28)), Box((42, 58, 12), (58, 60, 28))]
    return World((0, 0, 0), (100, 100, 60), walls)


def test_every_planner_takes_a_time_limit():
    for name in PLANNERS:
        params = {p.name: p for p in uavplan.planners.get(name).params}
        assert "time_limit_s" in params, name
        with pytest.raises(InputError):
            uavplan.plan(World((0, 0, 0), (10, 10, 10)), (1, 1, 1), (9, 9, 9), method=name, time_limit_s=-1)


@pytest.mark.parametrize("method", PLANNERS)
def test_an_enclosed_goal_is_said_as_such_at_once(method):
    w = _sealed_goal_world()
    uavplan.api.warmup(method)  # compiling is not searching
    t0 = time.perf_counter()
    r = uavplan.plan(w, (5, 5, 5), (50, 50, 20), method=method)
    assert time.perf_counter() - t0 < 5.0
    assert not r.success and "goal is enclosed" in r.message, r.message
    r = uavplan.plan(w, (50, 50, 20), (5, 5, 5), method=method)
    assert not r.success and "start is enclosed" in r.message, r.message


@pytest.mark.parametrize("method", ["rrt", "drrt", "rrt_connect"])
def test_time_limit_stops_a_search_that_cannot_succeed(method):
    """A sealed goal among many boxes (too many for the quick proof): the search stops at
    its time limit, and the message still says why no path exists."""
    rng = np.random.default_rng(0)
    clutter = [Box(c, c + 2) for c in rng.uniform(0, 95, (300, 3))]
    clutter = [b for b in clutter if not (np.all(b.hi > 37) and np.all(b.lo < 63))]
    w = World((0, 0, 0), (100, 100, 60), _sealed_goal_world().obstacles + clutter)
    start = next(p for p in ([1, 1, 1], [1, 99, 1], [99, 1, 1]) if w.point_free(p))
    t0 = time.perf_counter()
    r = uavplan.plan(w, start, (50, 50, 20), method=method, time_limit_s=1.0,
                     max_failed=10_000_000, max_nodes=50_000_000)
    took = time.perf_counter() - t0
    assert not r.success and took < 10, (took, r.message)
    assert "time limit reached (1 s" in r.message or "enclosed" in r.message, r.message


def test_paper_defaults_unchanged_by_the_time_limit():
    """The paper-faithful planners find the same paths with their default limit as with
    an unlimited one (a huge limit): the limit never binds on the paper city."""
    city = uavplan.paper_city(0)
    for method in ("rrt", "drrt"):
        a = uavplan.plan(city, method=method, seed=3)
        b = uavplan.plan(city, method=method, seed=3, time_limit_s=1e9)
        assert a.success and np.array_equal(a.path, b.path)


# ---------------------------------------------------------------- 7. sweep sizes


def test_a_sweep_too_big_to_fit_is_refused_with_its_size(capsys, tmp_path):
    t0 = time.perf_counter()
    expect_error(capsys, ["bench", "--planner", "drrt", "--cities", "0-999999999", "--out", tmp_path / "b.csv"],
                 "1,000,000,000", "1,000,000")
    expect_error(capsys, ["bench", "--planner", "drrt", "--planner", "rrt", "--cities", "0-999", "--seeds", "0-999",
                          "--out", tmp_path / "b.csv"], "2,000,000 runs")
    assert time.perf_counter() - t0 < 5


# ---------------------------------------------------------------- 8. input at fault: one line


@pytest.mark.parametrize("goal", [(20, 20, 10), (22, 21, 10)])
def test_aco_with_goal_at_or_near_the_start(goal):
    w = World((0, 0, 0), (100, 100, 60), [Box((50, 50, 0), (60, 60, 30))])
    r = uavplan.plan(w, (20, 20, 10), goal, method="aco")
    assert r.success, r.message
    assert oracle.first_bad_segment(w, r.path) == -1
    assert np.array_equal(r.path[0], [20, 20, 10]) and np.array_equal(r.path[-1], goal)


def test_world_files_at_fault_give_one_line_naming_the_file(tmp_path, capsys):
    huge = tmp_path / "huge.json"
    huge.write_text('{"format": "uavplan.world/1", "bounds": {"min": [0, 0, 0], "max": [1' + "0" * 400 + ', 1, 1]}}')
    expect_error(capsys, ["plan", "--world", huge], str(huge), "too large")
    deep = tmp_path / "deep.json"
    deep.write_text('{"format": "uavplan.world/1", "meta": ' + "[" * 100_000 + "]" * 100_000 + "}")
    expect_error(capsys, ["plan", "--world", deep], str(deep), "nested too deeply")


def test_geojson_with_nan_coordinates_is_one_line(tmp_path):
    pytest.importorskip("shapely")
    pytest.importorskip("pyproj")
    g = tmp_path / "nan.geojson"
    g.write_text('{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"height":10},'
                 '"geometry":{"type":"Polygon","coordinates":[[[4.0,52.0],[NaN,52.0],[4.001,52.001],[4.0,52.0]]]}}]}')
    p = run_cli("import", "geojson", g, "--out", tmp_path / "w.json")
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert str(g) in p.stderr and "not a finite number" in p.stderr and "internal error" not in p.stderr


# ---------------------------------------------------------------- 9. endpoints on faces


def _face_world():
    return World((0, 0, 0), (100, 100, 60), [
        Box((20, 20, 0), (40, 40, 30)),
        Prism([[(60, 60), (80, 60), (80, 80), (60, 80)], [(63, 63), (77, 63), (77, 77), (63, 77)]], 0, 40),
    ])


FACE_TASKS = [
    ((30, 30, 30), (70, 61, 40)),  # box roof -> prism roof
    ((20, 30, 10), (60, 70, 20)),  # box wall -> prism outer wall
    ((40, 40, 30), (80, 80, 40)),  # box corner -> prism corner
    ((40, 30, 0), (63, 70, 36)),  # box edge on the ground -> prism courtyard wall
    ((5, 5, 0), (30, 40, 15)),  # ground (bounds face) -> box wall
]


@pytest.mark.parametrize("method", PLANNERS)
def test_endpoints_on_faces_edges_and_corners_are_accepted(method):
    w = _face_world()
    for s, g in FACE_TASKS:
        r = uavplan.plan(w, s, g, method=method, seed=1)
        assert r.success, (method, s, g, r.message)
        assert np.array_equal(r.path[0], s) and np.array_equal(r.path[-1], g)
        assert oracle.first_bad_segment(w, r.path) == -1, (method, s, g)
        if r.smoothed_path is not None:
            assert oracle.first_bad_segment(w, r.smoothed_path) == -1, (method, s, g)
            assert np.array_equal(r.smoothed_path[0], s) and np.array_equal(r.smoothed_path[-1], g)


@pytest.mark.parametrize("point", [(30, 30, 29.999), (25, 21, 1), (70, 61, 39.99), (61, 70, 20)])
def test_endpoints_in_the_interior_are_rejected(point):
    with pytest.raises(InputError, match="inside an obstacle"):
        uavplan.plan(_face_world(), point, (5, 5, 5))


def test_an_endpoint_on_faces_with_no_way_out_is_a_failed_plan():
    """A point on the shared face of two stacked boxes touches no interior but cannot move."""
    w = World((0, 0, 0), (100, 100, 60), [Box((20, 20, 0), (40, 40, 10)), Box((20, 20, 10), (40, 40, 30))])
    r = uavplan.plan(w, (30, 30, 10), (5, 5, 5), method="rrt")
    assert not r.success and "enclosed" in r.message


# ---------------------------------------------------------------- 10. smaller things


def test_broken_pipe_is_not_an_error():
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.run(f"{sys.executable} -m uavplan planners | head -1", shell=True, env=env,
                       capture_output=True, text=True, executable="/bin/bash",
                       timeout=300)
    assert p.stdout.count("\n") == 1 and p.stderr == "", p.stderr
    p = subprocess.run(f"set -o pipefail; {sys.executable} -m uavplan planners | head -1", shell=True, env=env,
                       capture_output=True, text=True, executable="/bin/bash", timeout=300)
    assert p.returncode == 0, p.stderr


def test_empty_start_is_not_ignored(capsys):
    expect_error(capsys, ["plan", "--start", ""], "--start")
    expect_error(capsys, ["plan", "--goal", ""], "--goal")


@pytest.mark.parametrize("value", ["true", "false"])
def test_a_boolean_for_a_count_is_refused(capsys, value):
    expect_error(capsys, ["plan", "-o", f"max_failed={value}"], "max_failed", "integer")
    with pytest.raises(InputError):
        uavplan.plan(uavplan.paper_city(0), method="drrt", step_size=True)


def test_bounds_must_be_three_numbers_not_nested_lists():
    with pytest.raises(InputError, match="three numbers"):
        World([[0], [0], [0]], (1, 1, 1))
    with pytest.raises(InputError, match="three numbers"):
        Box([[0, 0, 0]], (1, 1, 1))


def test_bench_with_an_unreadable_world_is_bad_input_before_the_sweep(tmp_path, capsys):
    bad = tmp_path / "truncated.json"
    bad.write_text('{"format": "uavplan.world/1", "bounds": {"min": [0, 0')
    out = tmp_path / "b.csv"
    expect_error(capsys, ["bench", "--planner", "drrt", "--world", bad, "--out", out, "--workers", "0"], str(bad))
    assert not out.exists()


def test_read_only_install_with_unwritable_home_falls_back_to_no_cache(tmp_path):
    """Every __pycache__ a file (so not writable, even for root) and ~/.cache a file."""
    import shutil

    pkg = tmp_path / "site" / "uavplan"
    shutil.copytree(ROOT / "src" / "uavplan", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    for d in [pkg, *[p for p in pkg.rglob("*") if p.is_dir()]]:
        (d / "__pycache__").write_text("")
    home = tmp_path / "home"
    home.mkdir()
    (home / ".cache").write_text("")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME=str(home), PYTHONPATH=str(tmp_path / "site"))
    p = subprocess.run([sys.executable, "-c", "import uavplan; print(uavplan.World((0,0,0),(1,1,1)).point_free((0.5,0.5,0.5)))"],
                       env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "True"
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uavplan: note: ") and "NUMBA_CACHE_DIR" in lines[0]


def test_a_grid_resolution_limit_is_a_failed_search_not_bad_input(tmp_path, capsys):
    """The start sits in a 2 m gap: a 5 m grid has no free cell that sees it (exit 1)."""
    w = World((0, 0, 0), (100, 100, 60), [Box((0, 0, 0), (10, 100, 60)), Box((12, 0, 0), (22, 100, 60))])
    r = uavplan.plan(w, (11, 50, 30), (80, 50, 30), method="astar")
    assert not r.success and "no free grid cell" in r.message
    f = tmp_path / "w.json"
    w.to_json(f)
    from uavplan.cli import main

    assert main(["plan", "--world", str(f), "--planner", "aco", "--start", "11,50,30", "--goal", "80,50,30"]) == 1
