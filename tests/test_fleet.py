"""Fleets: files, generator, deconfliction, the independent checker, BlueSky and the viewer."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import uavplan
from uavplan.fleet import (Mission, Plan, Separation, check_conflicts, deconflict, generate_fleet, load_fleet,
                           load_plans)
from uavplan.fleet.conflicts import pair_conflicts

from cli_util import ROOT, expect_error, run_cli
from oracle import first_bad_segment

SEP = Separation(30.0, 15.0)


def street_world():
    """One 20 m wide street along x between two 60 m high rows of buildings, ceiling 80 m."""
    obstacles = [uavplan.Box((0, 0, 0), (400, 40, 60)), uavplan.Box((0, 60, 0), (400, 100, 60))]
    return uavplan.World((-20, 0, 0), (420, 100, 80), obstacles)


def head_on(latest=600.0):
    return [Mission("east", np.array([-10.0, 50, 5]), np.array([410.0, 50, 5]), 0.0, latest),
            Mission("west", np.array([410.0, 50, 5]), np.array([-10.0, 50, 5]), 0.0, latest)]


def dense_conflict(a, b, sep, step=0.01):
    """Brute force: sample both motions on a fine common grid."""
    w0, w1 = max(a.t[0], b.t[0]), min(a.t[-1], b.t[-1])
    if w0 >= w1:
        return False, []
    ts = np.arange(w0, w1, step)
    pa = np.column_stack([np.interp(ts, a.t, a.p[:, k]) for k in range(3)])
    pb = np.column_stack([np.interp(ts, b.t, b.p[:, k]) for k in range(3)])
    bad = (np.hypot(*(pa - pb)[:, :2].T) < sep.horizontal_m) & (np.abs(pa[:, 2] - pb[:, 2]) < sep.vertical_m)
    return bool(bad.any()), ts[bad]


def assert_free(world, plans):
    for p in plans:
        assert first_bad_segment(world, p.p) == -1, p.id


@pytest.mark.parametrize("layers", [None, []], ids=["layers", "street-only"])
def test_head_on_deconflicted_by_delay_or_layer(layers):
    world = street_world()
    r = deconflict(world, head_on(), SEP, layers=layers)
    assert r.success, r.message
    assert len(check_conflicts(r.before, SEP)) >= 1  # the checker sees the head-on conflict before
    assert any(dense_conflict(r.before[0], r.before[1], SEP)[0] for _ in [0])
    assert check_conflicts(r.plans, SEP) == []  # and none after
    assert not dense_conflict(r.plans[0], r.plans[1], SEP)[0]
    assert r.metrics["conflicts"] == 0 and r.metrics["conflicts_before"] >= 1
    west = next(p for p in r.plans if p.id == "west")
    if layers == []:  # one street, one altitude: only time can separate them
        assert west.extra["depart_delay_s"] > 0 or west.extra["speed_factor"] > 1
    else:
        assert west.extra["depart_delay_s"] > 0 or west.extra["route_rank"] > 0
    assert_free(world, r.plans)  # alternative layers are collision-free too (exact oracle)
    assert r.metrics["max_delay_s"] >= r.metrics["median_delay_s"] >= 0


def test_mission_that_cannot_fit_its_window_is_reported():
    world = street_world()
    missions = head_on() + [Mission("late", np.array([-10.0, 50, 5]), np.array([410.0, 50, 5]), 100.0, 130.0)]
    r = deconflict(world, missions, SEP)
    assert not r.success
    assert [u["id"] for u in r.unplanned] == ["late"]
    assert "window" in r.unplanned[0]["reason"]
    assert sorted(p.id for p in r.plans) == ["east", "west"]
    assert r.metrics["fitted_fraction"] == pytest.approx(2 / 3)
    assert check_conflicts(r.plans, SEP) == []


def test_crowded_window_reported_and_rest_planned():
    # five drones from the same pad into the same street, with 4 s of slack: a follower needs
    # about 3 s (30 m at 10 m/s), so not all of them fit
    world = street_world()
    one = deconflict(world, head_on()[:1], SEP, layers=[])
    dur = one.plans[0].t[-1] - one.plans[0].t[0]
    ms = [Mission(f"m{k}", np.array([-10.0, 50, 5]), np.array([410.0, 50, 5]), 0.0, dur + 4.0) for k in range(5)]
    r = deconflict(world, ms, SEP, layers=[], speed_factors=(1.0,), repair=False)
    assert r.unplanned and all("no conflict-free slot" in u["reason"] for u in r.unplanned)
    assert len(r.plans) + len(r.unplanned) == 5 and len(r.plans) >= 1
    assert check_conflicts(r.plans, SEP) == []


def test_conflict_based_search_solves_what_prioritised_planning_cannot():
    # one street, one altitude: time alone separates.  "first" departs first (earliest 0, a
    # wide window) and takes delay 0; "tight" (earliest 0.5) must leave at once (its window
    # has under 1 s of slack) and cannot follow 0.5 s behind: prioritised planning (first
    # come, first served) cannot fit it.  The conflict-based search lifts both, finds the
    # first conflict and branches until "first" waits behind "tight".
    world = street_world()
    one = deconflict(world, head_on()[:1], SEP, layers=[])
    dur = one.plans[0].t[-1] - one.plans[0].t[0]
    a, b, z = np.array([-10.0, 50, 5]), np.array([410.0, 50, 5]), np.array([410.0, 50, 5])
    ms = [Mission("first", a, b, 0.0, 600.0), Mission("tight", a.copy(), z, 0.5, 0.5 + dur + 0.9),
          Mission("other", b.copy(), a.copy(), 300.0, 900.0)]
    pp = deconflict(world, ms, SEP, layers=[], speed_factors=(1.0,), repair=False)
    assert [u["id"] for u in pp.unplanned] == ["tight"]  # prioritised planning alone fails
    r = deconflict(world, ms, SEP, layers=[], speed_factors=(1.0,))
    assert r.success, r.unplanned
    assert r.metrics["repaired"] == 1 and r.metrics["cbs_nodes"] >= 2
    first, tight = (next(p for p in r.plans if p.id == k) for k in ("first", "tight"))
    assert tight.extra["depart_delay_s"] == 0 and first.extra["depart_delay_s"] > 0
    assert check_conflicts(r.plans, SEP) == []  # the independent exact checker agrees
    assert not any(dense_conflict(x, y, SEP)[0] for x in r.plans for y in r.plans if x.id < y.id)
    assert_free(world, r.plans)


def test_conflict_based_search_with_three_agents():
    # "c" must leave at once and "b" within 3 s; both start behind "a" (which departs
    # first): the search must re-order all three (c, then b, then a)
    world = street_world()
    one = deconflict(world, head_on()[:1], SEP, layers=[])
    dur = one.plans[0].t[-1] - one.plans[0].t[0]
    a, b = np.array([-10.0, 50, 5]), np.array([410.0, 50, 5])
    ms = [Mission("a", a, b, 0.0, 600.0), Mission("b", a.copy(), b.copy(), 0.2, 0.2 + dur + 12.5),
          Mission("c", a.copy(), b.copy(), 0.4, 0.4 + dur + 0.5)]
    pp = deconflict(world, ms, SEP, layers=[], speed_factors=(1.0,), repair=False)
    assert pp.unplanned
    r = deconflict(world, ms, SEP, layers=[], speed_factors=(1.0,))
    assert r.success, r.unplanned
    dep = {p.id: p.t[0] for p in r.plans}
    assert dep["c"] < dep["b"] < dep["a"], dep
    assert check_conflicts(r.plans, SEP) == []
    assert not any(dense_conflict(x, y, SEP)[0] for x in r.plans for y in r.plans if x.id < y.id)


def test_same_seed_same_fleet_and_plans(tmp_path):
    world = uavplan.random_city(seed=4, size=(600, 600, 120), height_m=(10, 60))
    f1 = generate_fleet(world, 25, 120, seed=7)
    f2 = generate_fleet(world, 25, 120, seed=7)
    assert f1.to_dict() == f2.to_dict()
    assert generate_fleet(world, 25, 120, seed=8).to_dict() != f1.to_dict()
    r1 = deconflict(world, f1.missions, SEP, seed=3)
    r2 = deconflict(world, f2.missions, SEP, seed=3)
    d1 = [p.to_dict() for p in r1.plans]
    assert d1 == [p.to_dict() for p in r2.plans]
    assert check_conflicts(r1.plans, SEP) == []
    assert_free(world, r1.plans)
    assert r1.metrics["fitted_fraction"] >= 0.96


def test_checker_matches_dense_sampling_on_random_pairs():
    rng = np.random.default_rng(0)
    sep = Separation(30.0, 15.0)
    found_any = 0
    for k in range(150):
        n = int(rng.integers(2, 8))
        ta = np.sort(rng.uniform(0, 60, n))
        tb = np.sort(rng.uniform(0, 60, int(rng.integers(2, 8))))
        pa = rng.uniform([0, 0, 0], [120, 120, 40], (len(ta), 3))
        pb = rng.uniform([0, 0, 0], [120, 120, 40], (len(tb), 3))
        a, b = Plan("a", ta[0], ta, pa), Plan("b", tb[0], tb, pb)
        step = 0.002
        dense, bad_t = dense_conflict(a, b, sep, step)
        exact = pair_conflicts(ta, pa, tb, pb, sep.horizontal_m, sep.vertical_m)
        if dense:  # every sampled violation lies inside an exact interval
            found_any += 1
            assert len(exact), k
            inside = np.zeros(len(bad_t), bool)
            for s0, s1 in exact:
                inside |= (bad_t >= s0 - 1e-9) & (bad_t <= s1 + 1e-9)
            assert inside.all(), k
        for s0, s1 in exact:  # and every exact interval longer than the step is seen densely
            if s1 - s0 > 3 * step:
                mid = (np.ceil(s0 / step) * step, np.floor(s1 / step) * step)
                assert dense and np.any((bad_t >= mid[0]) & (bad_t <= mid[1])), (k, s0, s1)
    assert found_any >= 10  # the random pairs do exercise conflicts


def test_reservation_table_never_misses_a_conflict_the_checker_finds():
    # the reservations decide, the independent exact checker audits: every pair the checker
    # flags must be a blocker for the table (conservative), on random motions
    from uavplan.fleet.reservation import ReservationTable, max_speeds

    rng = np.random.default_rng(1)
    caught = 0
    for k in range(120):
        table = ReservationTable(SEP.horizontal_m, SEP.vertical_m, 0.25)
        others = []
        for j in range(4):
            n = int(rng.integers(2, 8))
            t = np.sort(rng.uniform(0, 60, n)) + np.arange(n) * 1e-3
            p = rng.uniform([0, 0, 0], [150, 150, 40], (n, 3))
            table.add(j, t, p, max_speeds(t, p))
            others.append((t, p))
        n = int(rng.integers(2, 8))
        t = np.sort(rng.uniform(0, 60, n)) + np.arange(n) * 1e-3
        p = rng.uniform([0, 0, 0], [150, 150, 40], (n, 3))
        flagged = set(table.blockers(t, p, max_speeds(t, p), first_only=False))
        for j, (tj, pj) in enumerate(others):
            if len(pair_conflicts(t, p, tj, pj, SEP.horizontal_m, SEP.vertical_m)):
                caught += 1
                assert j in flagged, (k, j)
        if flagged:
            assert table.blockers(t, p, max_speeds(t, p))[0] == min(flagged)  # first in placing order
    assert caught >= 20


def test_checker_finds_a_short_graze_between_samples():
    # two drones pass at 29 m only around t = 5 s, between their samples at 0 and 10 s
    ta, tb = np.array([0.0, 10.0]), np.array([0.0, 10.0])
    pa = np.array([[0.0, 0, 20], [100.0, 0, 20]])
    pb = np.array([[100.0, 29, 25], [0.0, 29, 25]])
    iv = pair_conflicts(ta, pa, tb, pb, 30.0, 15.0)
    assert len(iv) == 1
    # |dx| < sqrt(30^2 - 29^2) = 7.68 m, closing at 20 m/s: 0.768 s centred on t = 5
    half = np.sqrt(30.0**2 - 29.0**2) / 20.0
    assert iv[0] == pytest.approx([5 - half, 5 + half], abs=1e-9)
    assert len(pair_conflicts(ta, pa, tb, pb + [0, 0, 15.0], 30.0, 15.0)) == 0  # 20 m apart vertically


def _write_fleet(tmp_path, world_name="street.json", **over):
    world = street_world()
    world.to_json(tmp_path / world_name)
    d = {"format": "uavplan.fleet/1", "world": world_name, "separation": {"horizontal_m": 30, "vertical_m": 15},
         "missions": [m.to_dict() for m in head_on()]}
    d.update(over)
    path = tmp_path / "fleet.json"
    path.write_text(json.dumps(d))
    return path


def test_cli_deconflict_check_and_export(tmp_path):
    fleet = _write_fleet(tmp_path)
    out = tmp_path / "plans.json"
    p = run_cli("deconflict", fleet, "--out", out, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "0 conflicts" in p.stdout
    c = run_cli("check-conflicts", out, cwd=tmp_path)
    assert c.returncode == 0 and "0 conflict(s)" in c.stdout, c.stdout + c.stderr
    # the same file with the second drone put back on the first one's departure: exit 1, pair and times
    d = json.loads(out.read_text())
    before = load_plans(out)
    a, b = before.plans
    d["plans"][1]["samples"] = {"t": (a.t).tolist(), "p": a.p[::-1].tolist()}
    bad = tmp_path / "bad_plans.json"
    bad.write_text(json.dumps(d))
    c = run_cli("check-conflicts", bad, cwd=tmp_path)
    assert c.returncode == 1, c.stdout + c.stderr
    assert "east - west" in c.stdout and "t " in c.stdout
    scn = tmp_path / "fleet.scn"
    e = run_cli("export", out, "--format", "bluesky", "--out", scn, "--origin", "60.17,24.94", cwd=tmp_path)
    assert e.returncode == 0, e.stderr
    text = scn.read_text()
    assert text.count(">CRE ") == 2 and ">ADDWPT " in text and ">DEL " in text and "ASAS OFF" in text
    # each drone lands on reaching its descent point and is deleted once down
    assert text.count(" ATDIST ") >= 10 and text.count(" ATALT ") == 2
    e = run_cli("export", out, "--format", "bluesky", "--out", tmp_path / "d.scn", cwd=tmp_path)
    assert e.returncode == 0 and "default" in e.stderr  # no origin in the world: the documented default
    # the plans check-conflicts refused are not exported either: exit 1, one line, no scenario
    e = run_cli("export", bad, "--format", "bluesky", "--out", tmp_path / "c.scn", cwd=tmp_path)
    assert e.returncode == 1 and not (tmp_path / "c.scn").exists(), e.stdout + e.stderr
    assert len(e.stderr.strip().splitlines()) == 1 and "lose separation" in e.stderr and "east - west" in e.stderr


def test_cli_fleet_generator(tmp_path):
    world = uavplan.random_city(seed=1, size=(500, 500, 120), height_m=(10, 60))
    world.to_json(tmp_path / "w.json")
    a = run_cli("fleet", "--world", "w.json", "--missions", "12", "--window", "60", "--seed", "5", "--out", "f1.json",
                cwd=tmp_path)
    b = run_cli("fleet", "--world", "w.json", "--missions", "12", "--window", "60", "--seed", "5", "--out", "f2.json",
                cwd=tmp_path)
    assert a.returncode == 0 and b.returncode == 0, a.stderr
    assert (tmp_path / "f1.json").read_text() == (tmp_path / "f2.json").read_text()
    f = load_fleet(tmp_path / "f1.json")
    assert len(f.missions) == 12
    assert all(0 <= m.earliest_s <= 60 and m.latest_s > m.earliest_s for m in f.missions)
    assert all(world.point_free(m.start) and world.point_free(m.goal) for m in f.missions)


@pytest.mark.parametrize("change, needle", [
    ({"format": "uavplan.fleet/9"}, "format"),
    ({"missions": []}, "missions"),
    ({"missions": [{"id": "a", "start": [0, 50, 5]}]}, "goal"),
    ({"missions": [{"id": "a", "start": [0, 50, "x"], "goal": [10, 50, 5]}]}, "start"),
    # numbers as text, the command line's "X,Y,Z" text: read as points before
    ({"missions": [{"id": "a", "start": [0, 50, "5"], "goal": [10, 50, 5]}]},
     "missions[0]: start must be a list of three numbers, got [0, 50, '5']"),
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": "10,50,5"}]},
     "missions[0]: goal must be a list of three numbers, got '10,50,5'"),
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": [1e9, 50, 5]}]}, "outside"),
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": [10, 50, 5], "earliest_s": 50, "latest_s": 10}]},
     "earliest_s"),
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": [10, 50, 5]}] * 2},
     "missions[1]: duplicate id 'a' (missions[0])"),
    # an id left out is m<index>: one a user gave first is named as taken (it said "duplicate id")
    ({"missions": [{"id": "m2", "start": [0, 50, 5], "goal": [10, 50, 5]}, {"start": [0, 50, 5], "goal": [9, 50, 5]},
                   {"start": [0, 50, 5], "goal": [8, 50, 5]}]}, "missions[2]: its id by default, 'm2', is taken "
                                                                  "(missions[0])"),
    ({"separation": {"horizontal_m": -1}}, "separation"),
    ({"separation": {"horizontal_m": 1e300}}, "separation horizontal_m must be at most 1e5 m"),
    # a clock too large for 0.1 s samples: plans its own check refused were written (exit 0)
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": [10, 50, 5], "earliest_s": 1e300, "latest_s": 1e301}]},
     "latest_s <= 1e+10"),
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": [10, 50, 5], "earliest_s": 1e16, "latest_s": 2e16}]},
     "latest_s <= 1e+10"),
    # a vehicle that is none, a start or a stop inside a building: bad input, not "unplanned" (exit 1)
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": [10, 50, 5], "vehicle": "matrice1OO"}]},
     "mission a: matrice1OO: no such vehicle"),
    ({"missions": [{"id": "a", "start": [0, 20, 5], "goal": [10, 50, 5]}]},
     "fleet.json: mission a: start [0.0, 20.0, 5.0] is inside"),  # the file named (it was not)
    ({"missions": [{"id": "a", "start": [0, 50, 5], "goal": [10, 50, 5], "via": [[5, 80, 5]]}]},
     "mission a: via[0] [5.0, 80.0, 5.0] is inside an obstacle"),
    ({"world": "nowhere.json"}, "nowhere.json"),
    ({"wings": 2}, "wings"),
])
def test_bad_fleet_files_exit_2_with_one_line(tmp_path, capsys, change, needle):
    fleet = _write_fleet(tmp_path, **change)
    out = tmp_path / "plans.json"
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        expect_error(capsys, ["deconflict", fleet, "--out", out], needle)
    finally:
        os.chdir(cwd)
    assert not out.exists()


def test_an_unknown_vehicle_option_exits_2_and_writes_nothing(tmp_path, capsys):
    fleet = _write_fleet(tmp_path)
    expect_error(capsys, ["deconflict", fleet, "--out", tmp_path / "o.json", "--vehicle", "nosuch"],
                 "nosuch: no such vehicle")
    assert not (tmp_path / "o.json").exists()


def test_bad_seed_and_limit_exit_2(tmp_path, capsys):
    # accepted before, where plan, fleet, scenario and simulate refuse a negative seed
    fleet = _write_fleet(tmp_path)
    expect_error(capsys, ["deconflict", fleet, "--out", tmp_path / "o.json", "--seed", "-5"], "seed")
    assert not (tmp_path / "o.json").exists()
    plans = tmp_path / "p.json"
    plans.write_text(json.dumps({"format": "uavplan.plans/1", "plans": [
        {"id": "a", "samples": {"t": [0, 1], "p": [[0, 0, 0], [1, 1, 1]]}}]}))
    expect_error(capsys, ["check-conflicts", plans, "--limit", "-1"], "--limit")


def test_bad_buffer_exits_2(tmp_path, capsys):
    fleet = _write_fleet(tmp_path)
    expect_error(capsys, ["deconflict", fleet, "--out", tmp_path / "o.json", "--buffer", "nan"], "buffer_m")
    expect_error(capsys, ["deconflict", fleet, "--out", tmp_path / "o.json", "--buffer", "-3"], "buffer_m")
    # 1,000 km: every mission was "unplanned" (exit 1) where a 1e6 m separation is bad input
    expect_error(capsys, ["deconflict", fleet, "--out", tmp_path / "o.json", "--buffer", "1e9"], "up to 1e5")
    # an empty --layers was taken for "not given" (the default layers)
    expect_error(capsys, ["deconflict", fleet, "--out", tmp_path / "o.json", "--layers", ""], "--layers")
    assert not (tmp_path / "o.json").exists()


def test_a_layer_outside_the_world_exits_2(tmp_path, capsys):
    # below the ground or above the top: a typo, not missions that cannot be fitted (which
    # wrote a plans file of none and exit 1, "base and layers blocked")
    fleet = _write_fleet(tmp_path)
    top = street_world().hi[2]
    for layers in ("-5", f"{top + 10:g}", "nan", f"40,{top:g}"):
        expect_error(capsys, ["deconflict", fleet, "--out", tmp_path / "o.json", "--layers", layers],
                     "outside the world's heights")
    assert not (tmp_path / "o.json").exists()


def test_malformed_json_and_bad_plans_exit_2(tmp_path, capsys):
    bad = tmp_path / "f.json"
    bad.write_text("{ not json")
    expect_error(capsys, ["deconflict", bad, "--out", tmp_path / "o.json"], "malformed JSON")
    expect_error(capsys, ["check-conflicts", bad], "malformed JSON")
    bad.write_text(json.dumps({"format": "uavplan.plans/1", "plans": [{"id": "a", "samples": {"t": [1, 0],
                                                                                          "p": [[0, 0, 0]] * 2}}]}))
    expect_error(capsys, ["check-conflicts", bad], "increase")
    # a sample round the Earth or a clock past 1e10 s: exported as waypoints before
    for t, p in (([0, 1], [[0, 0, 0], [1e300, 1, 1]]), ([0, 1e16], [[0, 0, 0], [1, 1, 1]])):
        bad.write_text(json.dumps({"format": "uavplan.plans/1", "plans": [{"id": "a", "samples": {"t": t, "p": p}}]}))
        expect_error(capsys, ["check-conflicts", bad], "samples must lie within 1e+09 m and 1e+10 s")
        expect_error(capsys, ["export", bad, "--format", "bluesky", "--out", tmp_path / "o.scn"], "samples must lie")
        assert not (tmp_path / "o.scn").exists()
    expect_error(capsys, ["fleet", "--world", bad, "--missions", "0", "--window", "5", "--out", tmp_path / "x.json"])


def test_fleet_viewer_marks_conflicts(tmp_path):
    pytest.importorskip("plotly", reason="the viewer needs the [viewer] extra (plotly)")
    fleet = _write_fleet(tmp_path)
    r = deconflict(street_world(), head_on(), SEP)
    r.save(tmp_path / "plans.json", world_ref="street.json")
    p = run_cli("view", "plans.json", "--out", "fleet.html", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    html = (tmp_path / "fleet.html").read_text()
    assert "conflicts before deconfliction (" in html and "drones at the slider" in html and "sliders" in html
    assert fleet.exists()


def test_dask_route_planning_matches_local():
    distributed = pytest.importorskip("distributed", reason="needs the [dask] extra")
    world = street_world()
    from uavplan.experiments.dask_backend import dask_map

    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as client:
        rd = deconflict(world, head_on(), SEP, mapper=dask_map(client))
    rl = deconflict(world, head_on(), SEP)
    assert [p.to_dict() for p in rd.plans] == [p.to_dict() for p in rl.plans]


def test_bluesky_replay_has_no_loss_of_separation(tmp_path):
    pytest.importorskip("bluesky", reason="needs the [bluesky] extra (PyPI bluesky-simulator)")
    pytest.importorskip("pyproj", reason="geo-referencing needs the [geo] extra")
    r = deconflict(street_world(), head_on(), SEP)
    r.save(tmp_path / "plans.json")
    from uavplan.export.bluesky import export_bluesky

    origin = {"lat": 60.17, "lon": 24.94, "alt_m": 0.0}
    export_bluesky(tmp_path / "plans.json", tmp_path / "fleet.scn", origin=origin)
    home = tmp_path / "home"
    home.mkdir()
    code = textwrap.dedent(f"""
        import json
        from uavplan.export.bluesky import replay
        from uavplan.fleet import Separation, load_plans
        r = replay({str(tmp_path / 'fleet.scn')!r}, Separation(30, 15), home={str(home)!r}, origin={origin!r},
                   plans=load_plans({str(tmp_path / 'plans.json')!r}).plans)
        print("RESULT", json.dumps({{k: v for k, v in r.items() if k != "pairs"}}))
    """)
    env = dict(os.environ, HOME=str(home), PYTHONPATH=str(ROOT / "src"))
    p = subprocess.run([sys.executable, "-c", code], cwd=home, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads(p.stdout.split("RESULT", 1)[1])
    assert res["max_aircraft"] == 2 and res["samples"] > 10
    assert res["los_pairs"] == 0, res


def test_a_plan_through_a_building_is_found_and_not_exported(tmp_path):
    # a plans file edited by hand (one sample moved into a building) passed check-conflicts
    # (exit 0) and was exported to BlueSky: a scenario that flies a drone through a wall
    fleet = _write_fleet(tmp_path)
    out = tmp_path / "plans.json"
    assert run_cli("deconflict", fleet, "--out", out, cwd=tmp_path).returncode == 0
    c = run_cli("check-conflicts", out, cwd=tmp_path)
    assert c.returncode == 0 and "0 plan(s) enter an obstacle" in c.stdout, c.stdout + c.stderr
    d = json.loads(out.read_text())
    p = d["plans"][0]["samples"]["p"]
    k = len(p) // 2
    p[k] = [200.0, 20.0, 30.0]  # the middle of the south row of buildings (street_world)
    box_lo, box_hi = np.array([0, 0, 0]), np.array([400, 40, 60])
    assert np.all(box_lo < p[k]) and np.all(np.array(p[k]) < box_hi)
    bad = tmp_path / "through.json"
    bad.write_text(json.dumps(d))
    c = run_cli("check-conflicts", bad, cwd=tmp_path)
    assert c.returncode == 1 and f"east enters an obstacle in segment {k - 1}" in c.stdout, c.stdout + c.stderr
    e = run_cli("export", bad, "--format", "bluesky", "--out", tmp_path / "t.scn", "--origin", "60.17,24.94",
                cwd=tmp_path)
    assert e.returncode == 2 and not (tmp_path / "t.scn").exists(), e.stdout + e.stderr
    assert len(e.stderr.strip().splitlines()) == 1 and "plan east enters an obstacle" in e.stderr
    # the file's positions are the planner's own (unrounded): every plan is free under the exact oracle
    assert_free(street_world(), load_plans(out).plans)
