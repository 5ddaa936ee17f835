"""`uavplan bench` sweeps: rows, failed runs, timeouts, --resume, TOML and flags."""

import json
import os
import time

import numpy as np
import pytest

from cli_util import assert_one_line_error, expect_error, run_cli
from oracle import path_enters_obstacle

import uavplan
from uavplan import planners
from uavplan.errors import InputError
from uavplan.experiments import run_sweep, sweep_from_dict
from uavplan.experiments.rows import COLUMNS, jsonl_path, read_csv, read_jsonl, row_key
from uavplan.experiments.spec import parse_seeds
from uavplan.metrics import METRIC_KEYS
from uavplan.planners.base import PlannerSpec

CALLS = []  # solve() calls of the test planners made in this process




def _rrt_solve(problem, params, seed):
    return planners.get("rrt").solve(problem, {**planners.get("rrt").defaults(), "max_failed": 2000}, seed)


def _flaky(problem, params, seed):
    CALLS.append(seed)
    if seed == params["fail_seed"]:
        raise RuntimeError(f"planned failure on seed {seed}")
    if seed == params["sleep_seed"]:
        time.sleep(60)
    if seed == params["die_seed"]:
        os._exit(3)
    return _rrt_solve(problem, params, seed)


@pytest.fixture
def flaky():
    """A test-only planner (registered here, removed after): RRT that raises, hangs or
    kills its process on chosen seeds."""
    spec = PlannerSpec("test_flaky", _flaky, [
        planners.Param("fail_seed", -1, int), planners.Param("sleep_seed", -1, int),
        planners.Param("die_seed", -1, int)], "test planner", warmup=planners.get("rrt").warmup)
    planners.register(spec)
    CALLS.clear()
    yield "test_flaky"
    planners._REGISTRY.pop("test_flaky", None)


def _sweep(planner_list, seeds=(0, 1, 2, 3), timeout=None, cities=(0,)):
    return sweep_from_dict({"planner": planner_list, "seeds": list(seeds), "timeout": timeout,
                            "world": [{"kind": "paper_city", "seeds": list(cities)}]}
                           if timeout else
                           {"planner": planner_list, "seeds": list(seeds),
                            "world": [{"kind": "paper_city", "seeds": list(cities)}]})


def test_three_planners_four_seeds_one_raises(tmp_path, flaky):
    sw = _sweep(["rrt", "drrt", {"name": flaky, "options": {"fail_seed": 2}}])
    out = tmp_path / "r.csv"
    res = run_sweep(sw, out, workers=2, progress=False)
    rows = read_csv(out)
    assert len(rows) == 12 and res.ran == 12 and res.failed == 1
    for c in COLUMNS:
        assert c in rows[0]
    assert set(METRIC_KEYS) <= set(rows[0])
    bad = [r for r in rows if r["status"] != "ok"]
    assert len(bad) == 1
    assert bad[0]["planner"] == flaky and bad[0]["seed"] == 2 and bad[0]["status"] == "error"
    assert "RuntimeError: planned failure on seed 2" in bad[0]["error"]
    assert bad[0]["success"] is False and bad[0]["length_m"] is None
    good = [r for r in rows if r["status"] == "ok"]
    assert len(good) == 11
    for r in good:
        assert r["success"] is True
        for k in METRIC_KEYS:
            assert r[k] is not None, (r["planner"], k)
    # rows are in task order whatever order they finished in, and JSON lines say the same
    assert [r["run"] for r in rows] == list(range(12))
    jl = read_jsonl(jsonl_path(out))
    assert [row_key(r) for r in jl] == [row_key(r) for r in rows]
    assert [r["length_m"] for r in jl] == [r["length_m"] for r in rows]


def test_row_is_the_plan_it_names(tmp_path):
    """A row's metrics are exactly what uavplan.plan gives for its planner, city and seed,
    and that path passes the exact oracle."""
    sw = _sweep(["drrt", "rrt"], seeds=(3,), cities=(1, 2))
    rows = run_sweep(sw, tmp_path / "r.csv", workers=0, progress=False).rows
    assert len(rows) == 4
    for r in rows:
        world = uavplan.paper_city(r["city_seed"])
        params = {k: v for k, v in json.loads(r["params"]).items() if v is not None}
        res = uavplan.plan(world, method=r["method"], seed=r["seed"], **params)
        assert res.success and r["status"] == "ok"
        assert not path_enters_obstacle(world, res.path)
        assert not path_enters_obstacle(world, res.smoothed_path)
        for k in ("length_m", "smoothed_length_m", "waypoints", "searched", "max_turn_deg",
                  "turns_over_45", "smoothed_turns_over_45"):
            assert r[k] == res.metrics[k], k


def test_resume_runs_nothing_twice(tmp_path, flaky):
    out = tmp_path / "r.csv"
    sw = _sweep([flaky, {"name": flaky, "label": "other", "options": {"fail_seed": 1}}])
    first = run_sweep(sw, out, workers=0, progress=False)
    assert first.ran == 8 and sorted(CALLS) == sorted([0, 1, 2, 3] * 2)
    # resume with everything done: no call at all
    CALLS.clear()
    again = run_sweep(sw, out, workers=0, resume=True, progress=False)
    assert again.ran == 0 and again.skipped == 8 and CALLS == []
    assert [row_key(r) for r in again.rows] == [row_key(r) for r in first.rows]
    # drop two rows (an interrupted sweep): exactly those two run again
    rows = read_csv(out)
    kept = [r for r in rows if not (r["planner"] == flaky and r["seed"] in (1, 3))]
    from uavplan.experiments.rows import write_csv

    write_csv(out, kept)
    CALLS.clear()
    part = run_sweep(sw, out, workers=0, resume=True, progress=False)
    assert part.ran == 2 and sorted(CALLS) == [1, 3]
    assert len(read_csv(out)) == 8
    # the failed row is kept by --resume and run again only with retry_failed
    CALLS.clear()
    assert run_sweep(sw, out, workers=0, resume=True, progress=False).ran == 0
    retry = run_sweep(sw, out, workers=0, resume=True, retry_failed=True, progress=False)
    assert retry.ran == 1 and CALLS == [1]
    # a changed parameter is a different run
    sw2 = _sweep([{"name": flaky, "options": {"fail_seed": 9}}])
    with pytest.raises(InputError, match="exists"):
        run_sweep(sw2, out, workers=0, progress=False)
    assert run_sweep(sw2, out, workers=0, resume=True, progress=False).ran == 4


def test_timeout_and_dead_worker_become_failed_rows(tmp_path, flaky):
    sw = _sweep([{"name": flaky, "options": {"sleep_seed": 1, "die_seed": 2}}], timeout=3.0)
    t0 = time.perf_counter()
    res = run_sweep(sw, tmp_path / "r.csv", workers=2, progress=False)
    assert time.perf_counter() - t0 < 40  # the 60 s sleep was cut short
    by_seed = {r["seed"]: r for r in res.rows}
    assert by_seed[1]["status"] == "timeout" and "timeout of 3 s" in by_seed[1]["error"]
    assert by_seed[2]["status"] == "error" and "worker process died (exit code 3)" in by_seed[2]["error"]
    assert by_seed[0]["status"] == by_seed[3]["status"] == "ok"


def test_progress_bar_reports_eta(tmp_path):
    import io

    buf = io.StringIO()
    run_sweep(_sweep(["drrt"], seeds=(0, 1)), tmp_path / "r.csv", workers=0, progress_stream=buf)
    text = buf.getvalue()
    assert "2/2 100%" in text and "ETA" in text


def test_parse_seeds():
    assert parse_seeds("0-3", "s") == [0, 1, 2, 3]
    assert parse_seeds("0,5,7-8", "s") == [0, 5, 7, 8]
    assert parse_seeds(3, "s") == [0, 1, 2]
    assert parse_seeds([4, 2], "s") == [4, 2]
    for bad in ("3-1", "a", "", "1,1", [1.5], -1, True):
        with pytest.raises(InputError):
            parse_seeds(bad, "s")


def test_sweep_spec_errors(tmp_path):
    with pytest.raises(InputError, match="unknown planner"):
        sweep_from_dict({"planner": ["nope"]})
    with pytest.raises(InputError, match="step_size"):
        sweep_from_dict({"planner": [{"name": "drrt", "options": {"step_size": -1}}]})
    with pytest.raises(InputError, match="used twice"):
        sweep_from_dict({"planner": ["drrt", "drrt"]})
    with pytest.raises(InputError, match="unknown key"):
        sweep_from_dict({"planner": ["drrt"], "worlds": []})
    with pytest.raises(InputError, match="does not exist"):
        sweep_from_dict({"planner": ["drrt"], "world": [{"kind": "file", "path": str(tmp_path / "x.json")}]})
    with pytest.raises(InputError, match="zip"):
        sweep_from_dict({"planner": ["drrt"], "pairing": "zip", "seeds": [0, 1],
                         "world": [{"kind": "paper_city", "seeds": [0, 1, 2]}]})


def test_pairing_zip_and_world_sources(tmp_path):
    wfile = tmp_path / "w.json"
    uavplan.paper_city(5).to_json(wfile)
    sw = sweep_from_dict({"planner": ["drrt"], "pairing": "zip", "seeds": "0-1",
                          "world": [{"kind": "paper_city", "seeds": [7]}, {"kind": "file", "path": str(wfile)}]})
    rows = run_sweep(sw, tmp_path / "r.csv", workers=0, progress=False).rows
    assert [(r["world"], r["city_seed"], r["seed"]) for r in rows] == [("paper_city", 7, 0), (str(wfile), None, 1)]
    # a random_city with its own options, and a task inside a building is an error row, not a crash
    sw = sweep_from_dict({"planner": ["drrt"], "world": [
        {"kind": "random_city", "seeds": [1], "options": {"size": [200, 200, 200], "fill": 0.3},
         "start": [5, 5, 1], "goal": [180, 180, 20]},
        {"kind": "paper_city", "seeds": [0], "start": [-50, 0, 0]}]})
    rows = run_sweep(sw, tmp_path / "r2.csv", workers=0, progress=False).rows
    assert rows[0]["status"] == "ok" and rows[0]["world"].startswith("random_city:")
    assert rows[1]["status"] == "error" and "start" in rows[1]["error"]


def test_bench_cli_flags_and_config(tmp_path):
    out = tmp_path / "b.csv"
    log = tmp_path / "b.log"
    p = run_cli("bench", "--planner", "rrt", "--planner", "drrt:step_size=8", "--cities", "0-1", "--seeds", "0",
                "--out", out, "--ompl-log", log, "--quiet")
    assert p.returncode == 0, p.stderr
    rows = read_csv(out)
    assert [r["planner"] for r in rows] == ["rrt", "drrt[step_size=8]"] * 2
    assert json.loads(rows[1]["params"])["step_size"] == 8.0
    assert log.read_text().startswith("uavplan version")
    assert "| t (s) |" in p.stdout
    # an existing CSV is not overwritten by accident
    assert_one_line_error(run_cli("bench", "--planner", "rrt", "--out", out), "exists", "--resume")
    p = run_cli("bench", "--planner", "rrt", "--planner", "drrt:step_size=8", "--cities", "0-1",
                "--out", out, "--resume", "--quiet")
    assert p.returncode == 0 and "ran 0 run(s)" in p.stdout and "skipped 4" in p.stdout
    cfg = tmp_path / "s.toml"
    cfg.write_text('name = "t"\nseeds = "0-1"\n[[planner]]\nname = "drrt"\nlabel = "D"\n'
                   'options = { p_target = 0.5 }\n[[world]]\nkind = "paper_city"\nseeds = [3]\n')
    p = run_cli("bench", "--config", cfg, "--out", tmp_path / "c.csv", "--workers", "1", "--quiet")
    assert p.returncode == 0, p.stderr
    rows = read_csv(tmp_path / "c.csv")
    assert [(r["planner"], r["city_seed"], r["seed"]) for r in rows] == [("D", 3, 0), ("D", 3, 1)]
    assert np.isclose(json.loads(rows[0]["params"])["p_target"], 0.5)


def test_bench_cli_bad_input(capsys, tmp_path):
    out = tmp_path / "x.csv"
    expect_error(capsys, ["bench", "--planner", "nope", "--out", out], "unknown planner")
    expect_error(capsys, ["bench", "--planner", "drrt", "--seeds", "3-1", "--out", out], "--seeds")
    expect_error(capsys, ["bench", "--planner", "drrt:p_target=2", "--out", out], "p_target")
    expect_error(capsys, ["bench", "--out", out], "--planner")
    expect_error(capsys, ["bench", "--planner", "drrt", "--out", tmp_path / "no" / "x.csv"], "does not exist")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[planner]]\nname = 'drrt'\nbogus = 1\n")
    expect_error(capsys, ["bench", "--config", bad, "--out", out], "bad.toml", "bogus")
    bad.write_text("[[planner\n")
    expect_error(capsys, ["bench", "--config", bad, "--out", out], "malformed TOML")
    assert not out.exists()


def test_docs_sweep_example_is_valid(tmp_path):
    """The TOML example of docs/experiments.md loads and expands as described."""
    import re
    from pathlib import Path

    from uavplan.experiments import load_sweep

    doc = (Path(__file__).resolve().parents[1] / "docs" / "experiments.md").read_text()
    cfg = tmp_path / "doc.toml"
    cfg.write_text(re.search(r"```toml\n(.*?)```", doc, re.S).group(1))
    sw = load_sweep(cfg)
    assert [p.label for p in sw.planners] == ["dRRT", "no detour"]
    assert sw.pairing == "zip" and sw.timeout == 60 and len(sw.tasks()) == 60
    assert sw.planners[1].params["detour"] is False
