"""Tables from a hand-made CSV equal hand-computed figures; the OMPL log loads into OMPL's
own database tool (where the PyPI package `ompl` is installed) and parses back."""

import csv
import importlib.util
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from cli_util import expect_error, run_cli

from uavplan.experiments import tables
from uavplan.experiments.ompl_log import OMPL_STATUS, RUN_PROPERTIES, ompl_log_text, parse_ompl_log
from uavplan.experiments.rows import read_csv

# two planners; B has one run without a path and one that raised (no measurement)
HAND = """planner,params_hash,world,city_seed,seed,status,params,time_s,length_m,smoothed_length_m,waypoints,searched,success,acceptance_rate,max_turn_deg,smoothed_max_turn_deg,turns_over_45,smoothed_turns_over_45
A,h,paper_city,0,0,ok,{},0.5,100,90,10,200,true,0.5,30,20,1,0
A,h,paper_city,1,1,ok,{},1.5,200,180,20,400,true,1.0,60,40,3,2
A,h,paper_city,2,2,ok,{},1.0,300,270,30,600,true,0.75,90,60,5,1
A,h,paper_city,3,3,ok,{},3.0,400,360,40,800,true,0.25,120,80,7,3
B,g,paper_city,0,0,ok,{},0.2,150,,15,50,true,0.9,10,,0,
B,g,paper_city,1,1,no_path,{},0.4,,,,70,false,0.6,,,,
B,g,paper_city,2,2,error,{},,,,,,false,,,,,
"""




@pytest.fixture
def hand_csv(tmp_path):
    p = tmp_path / "hand.csv"
    p.write_text(HAND)
    return p


def test_means_medians_iqr_by_hand(hand_csv):
    s = tables.summarize(read_csv(hand_csv))
    assert s.planners == ["A", "B"]
    a, b = s.stats["A"], s.stats["B"]
    assert a["time_s"].mean == pytest.approx((0.5 + 1.5 + 1.0 + 3.0) / 4)
    assert a["length_m"].mean == pytest.approx(250.0)
    assert a["smoothed_length_m"].mean == pytest.approx(225.0)
    assert a["waypoints"].mean == pytest.approx(25.0)
    assert a["searched"].mean == pytest.approx(500.0)
    assert a["success"].mean == 1.0
    assert a["acceptance_rate"].mean == pytest.approx(0.625)
    assert a["max_turn_deg"].mean == pytest.approx(75.0)
    assert a["smoothed_max_turn_deg"].mean == pytest.approx(50.0)
    assert a["turns_over_45"].mean == pytest.approx(4.0)
    assert a["smoothed_turns_over_45"].mean == pytest.approx(1.5)
    # median and quartiles (linear interpolation) of 100, 200, 300, 400
    assert a["length_m"].median == pytest.approx(250.0)
    assert a["length_m"].q1 == pytest.approx(175.0) and a["length_m"].q3 == pytest.approx(325.0)
    assert a["length_m"].iqr == pytest.approx(150.0)
    # B: path metrics from its one path; t, m, acceptance from the two runs that ended; success of 3
    assert b["length_m"].mean == 150.0 and b["length_m"].n == 1
    assert b["smoothed_length_m"].mean is None
    assert b["time_s"].mean == pytest.approx(0.3) and b["time_s"].n == 2
    assert b["searched"].mean == pytest.approx(60.0)
    assert b["acceptance_rate"].mean == pytest.approx(0.75)
    assert b["success"].mean == pytest.approx(1 / 3)
    assert s.runs == {"A": 4, "B": 3} and s.failed == {"A": 0, "B": 1}


def test_markdown_csv_latex(hand_csv):
    s = tables.summarize(read_csv(hand_csv), ["B", "A"])
    md = tables.markdown(s)
    lines = md.splitlines()
    assert lines[0] == "| metric | B | A |"
    row = {ln.split("|")[1].strip(): [c.strip() for c in ln.split("|")[2:-1]] for ln in lines[2:]}
    assert row["l (m)"] == ["150", "250"]
    assert row["success rate"] == ["33.33 %", "100.00 %"]
    assert row["l' (m)"] == ["-", "225"]
    assert row["runs (failed)"] == ["3 (1)", "4 (0)"]
    med = tables.markdown(s, "median")
    assert "250 [175, 325]" in med
    rows = list(csv.DictReader(tables.to_csv(s).splitlines()))
    got = {(r["metric"], r["planner"]): r for r in rows}
    assert float(got[("time_s", "A")]["mean"]) == pytest.approx(1.5)
    assert float(got[("length_m", "A")]["iqr"]) == pytest.approx(150.0)
    assert got[("smoothed_length_m", "B")]["mean"] == ""
    tex = tables.latex(s, caption="Hand 100%", label="tab:x")
    for needle in (r"\toprule", r"\midrule", r"\bottomrule", r"\begin{tabular}{lrr}", r"Hand 100\%",
                   r"$l$ (m) & 150 & 250 \\", r"33.33 \%"):
        assert needle in tex, needle


def test_table_cli(capsys, hand_csv, tmp_path):
    p = run_cli("table", hand_csv)
    assert p.returncode == 0, p.stderr
    assert "| t (s) | 1.5 | 0.3 |" in p.stdout and "Median [Q1, Q3]" in p.stdout
    out = tmp_path / "t.tex"
    p = run_cli("table", hand_csv, "--format", "latex", "--planners", "A", "--out", out)
    assert p.returncode == 0 and r"\toprule" in out.read_text() and " B " not in out.read_text()
    expect_error(capsys, ["table", tmp_path / "none.csv"], "none.csv")
    expect_error(capsys, ["table", hand_csv, "--planners", "Z"], "Z")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    expect_error(capsys, ["table", bad], "not a results CSV")
    bad.write_text(HAND.replace("0.5,100", "fast,100"))
    expect_error(capsys, ["table", bad], "time_s", "line 2")


def _rows(hand_csv):
    return read_csv(hand_csv)


def test_ompl_log_parses_back(hand_csv):
    rows = _rows(hand_csv)
    text = ompl_log_text(rows, experiment="hand", setup="a\nb", timeout=9.0, total_time_s=3.5)
    log = parse_ompl_log(text)
    assert log["experiment"] == "hand" and log["timelimit"] == 9.0 and log["totaltime"] == 3.5
    assert log["enums"]["status"] == list(OMPL_STATUS)
    assert "runs_per_planner" not in log  # A has 4 runs, B 3
    a = log["planners"]["uavplan_A"]
    names = [n for n, _ in a["properties"]]
    assert names == [p[0] for p in RUN_PROPERTIES]
    col = {n: i for i, n in enumerate(names)}
    assert [float(r[col["solution length"]]) for r in a["runs"]] == [100, 200, 300, 400]
    b = log["planners"]["uavplan_B"]["runs"]
    status = [OMPL_STATUS[int(r[col["status"]])] for r in b]
    assert status == ["Exact solution", "Abort", "Crash"]
    assert [r[col["solved"]] for r in b] == ["1", "0", "0"]
    assert b[2][col["time"]] == ""  # no measurement stays empty (NULL in the database)


def _ompl_statistics_cmd():
    exe = Path(sys.executable).with_name("ompl_benchmark_statistics")
    if exe.exists():
        return [str(exe)]
    if shutil.which("ompl_benchmark_statistics"):
        return ["ompl_benchmark_statistics"]
    return None


def test_ompl_benchmark_statistics_builds_database(hand_csv, tmp_path):
    if importlib.util.find_spec("ompl") is None:
        pytest.skip("the PyPI package ompl is not installed (pip install 'uavplan[compare]')")
    cmd = _ompl_statistics_cmd()
    if cmd is None:
        pytest.skip("ompl is installed but its ompl_benchmark_statistics script is not on PATH")
    log = tmp_path / "hand.log"
    log.write_text(ompl_log_text(_rows(hand_csv), experiment="hand", timeout=9.0))
    db = tmp_path / "hand.db"
    p = subprocess.run(cmd + [str(log), "-d", str(db)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    con = sqlite3.connect(db)
    try:
        assert con.execute("select name, timelimit from experiments").fetchall() == [("hand", 9.0)]
        planners = dict(con.execute("select id, name from plannerConfigs").fetchall())
        got = con.execute("select plannerid, solution_length, solved, status, time, graph_states "
                          "from runs order by id").fetchall()
    finally:
        con.close()
    assert [planners[g[0]] for g in got] == ["uavplan_A"] * 4 + ["uavplan_B"] * 3
    assert [g[1] for g in got] == [100, 200, 300, 400, 150, None, None]
    assert [g[2] for g in got] == [1, 1, 1, 1, 1, 0, 0]
    assert [OMPL_STATUS[g[3]] for g in got[4:]] == ["Exact solution", "Abort", "Crash"]
    assert got[6][4] is None and got[5][5] == 70
