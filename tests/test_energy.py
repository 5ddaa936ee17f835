"""Power models against their sources, energy of a hand-computed profile, wind, energy A*
against a brute-force Dijkstra, and the battery check of the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from uavplan.errors import InputError
from uavplan.flight import load_vehicle
from uavplan.flight.energy import (MODELS, EnergyCost, airspeed_cap, battery_check, path_energy,
                                   trajectory_energy)
from uavplan.flight.wind import Wind, parse_wind

G = 9.81


def _liu_by_hand(c, m, vh, vz):
    """Liu et al. 2017 written out independently: tilt from the force balance, then the
    induced (with climb), profile and parasite terms."""
    W = m * G
    a = 0.0
    for _ in range(50):
        a = math.atan2(c["c4"] * vh ** 2, W - c["c5"] * (vh * math.cos(a)) ** 2)
    T = math.hypot(W - c["c5"] * (vh * math.cos(a)) ** 2, c["c4"] * vh ** 2)
    induced = c["k1"] * T * (vz / 2 + math.sqrt((vz / 2) ** 2 + T / c["k2"] ** 2))
    return induced + c["c2"] * T ** 1.5 + c["c3"] * (vh * math.cos(a)) ** 2 * math.sqrt(T) + c["c4"] * vh ** 3


def test_m100_refit_hover_power():
    # CMU refit (castacks/cvar-energy-risk-deep-model, optimum_values): hover of the 3.71 kg M100
    # = k1 T sqrt(T) / k2 + c2 T^1.5 with T = 3.71 * 9.81 N
    T = 3.71 * G
    expected = 0.99545857 * T * math.sqrt(T) / 100.0 + 2.06852797 * T ** 1.5
    got = float(MODELS["liu2017_m100"].power(0.0, 0.0, 3.71))
    assert got == pytest.approx(expected, rel=1e-9)
    assert got == pytest.approx(456.4, rel=0.02)


def test_liu_iris_hover_uses_published_c1():
    # Liu et al. 2017 give c1 = k1 / k2 = 2.8037 and hover power (c1 + c2) W^1.5
    W = 1.282 * G
    got = float(MODELS["liu2017_iris"].power(0.0, 0.0, 1.282))
    assert got == pytest.approx((2.8037 + 0.3177) * W ** 1.5, rel=1e-4)


@pytest.mark.parametrize("name,mass", [("liu2017_iris", 1.282), ("liu2017_m100", 3.71)])
def test_liu_matches_hand_formula_in_forward_flight_and_climb(name, mass):
    c = MODELS[name].coef
    for vh, vz in [(0, 0), (5, 0), (10, 0), (15, 0), (0, 2.5), (8, 1.0), (6, -1.5)]:
        assert float(MODELS[name].power(vh, vz, mass)) == pytest.approx(_liu_by_hand(c, mass, vh, vz), rel=1e-7)


def test_zeng_figures():
    # Zeng, Xu, Zhang 2019: hover power P0 + Pi = 168.49 W; their power-speed curve has its
    # minimum (maximum endurance) near 10.2 m/s and its maximum-range speed near 18.3 m/s
    m = MODELS["zeng2019"]
    mass = 20.0 / G
    assert float(m.power(0.0, 0.0, mass)) == pytest.approx(168.49, rel=1e-6)
    v = np.linspace(0.01, 30, 30000)
    P = m.power(v, np.zeros_like(v), mass)
    assert v[np.argmin(P)] == pytest.approx(10.2, rel=0.02)
    assert v[np.argmin(P / v)] == pytest.approx(18.3, rel=0.02)


def test_power_curve_is_u_shaped_with_a_minimum_below_hover():
    for name, mass in [("liu2017_iris", 1.282), ("liu2017_m100", 3.71)]:
        v = np.linspace(0, 20, 2001)
        P = MODELS[name].power(v, np.zeros_like(v), mass)
        i = int(np.argmin(P))
        assert 0 < i < len(v) - 1 and P[i] < P[0] and P[-1] > P[i]


class _Traj:
    def __init__(self, t, p, v):
        self.t, self.p, self.v = np.asarray(t, float), np.asarray(p, float), np.asarray(v, float)
        self.vehicle = None
        self.wind = None


def test_hover_climb_cruise_descent_energy_by_hand():
    """Hover 10 s, climb 2 m/s for 10 s, cruise 10 m/s for 30 s, descend 1 m/s for 20 s;
    samples twice at each switch (dt = 0) so the trapezoid is exact per phase."""
    veh = load_vehicle("matrice100")
    c = MODELS["liu2017_m100"].coef
    phases = [(10, (0, 0, 0)), (10, (0, 0, 2)), (30, (10, 0, 0)), (20, (0, 0, -1))]
    t, p, v = [], [], []
    now, pos = 0.0, np.zeros(3)
    for dur, vel in phases:
        vel = np.array(vel, float)
        for k in range(11):
            tt = now + dur * k / 10
            t.append(tt)
            p.append(pos + vel * (tt - now))
            v.append(vel)
        now += dur
        pos = pos + vel * dur
    E = trajectory_energy(_Traj(t, p, v), veh)
    by_hand = (10 * _liu_by_hand(c, 3.71, 0, 0) + 10 * _liu_by_hand(c, 3.71, 0, 2)
               + 30 * _liu_by_hand(c, 3.71, 10, 0) + 20 * _liu_by_hand(c, 3.71, 0, -1)) / 3600
    assert E["energy_wh"] == pytest.approx(by_hand, rel=1e-9)
    assert E["energy_wh_per_km"] == pytest.approx(by_hand / (20 + 300 + 20) * 1000, rel=1e-9)
    assert E["battery_used_fraction"] == pytest.approx(by_hand / veh.battery_wh)
    assert E["peak_power_w"] == pytest.approx(_liu_by_hand(c, 3.71, 0, 2), rel=1e-9)


def test_wind_parsing_and_profile():
    w = parse_wind("5@270")
    assert np.allclose(w.at([0, 0, 10]), [5, 0, 0])  # from the west: blows towards +x (east)
    assert np.allclose(parse_wind("4@0").at([0, 0, 3]), [0, -4, 0])  # from the north
    p = parse_wind("5@90,0.25")
    assert np.allclose(p.at([[0, 0, 10], [0, 0, 160]])[:, 0], [-5, -5 * 16 ** 0.25])
    assert parse_wind("calm").is_calm
    for bad in ("5", "a@3", "5@nan", "-1@0", "5@0,2", "5@1,2,3"):
        with pytest.raises(InputError):
            parse_wind(bad)


def test_upwind_costs_more_than_downwind_and_calm_is_symmetric():
    veh = load_vehicle("matrice100")
    east = np.array([[0, 0, 20], [200, 0, 20]], float)
    west = east[::-1]
    wind = Wind(5.0, 270.0)  # from the west
    assert path_energy(west, veh, wind)["energy_wh"] > 1.02 * path_energy(east, veh, wind)["energy_wh"]
    assert path_energy(west, veh, None)["energy_wh"] == pytest.approx(path_energy(east, veh, None)["energy_wh"],
                                                                       rel=1e-12)


def test_airspeed_cap_meets_the_limit_exactly():
    rng = np.random.default_rng(1)
    u = rng.normal(size=(200, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = rng.normal(size=(200, 3)) * 3
    w = w[np.linalg.norm(w, axis=1) < 11.0]
    u = u[:len(w)]
    s = airspeed_cap(u, w, 12.0)
    assert np.all(s > 0)
    assert np.allclose(np.linalg.norm(s[:, None] * u - w, axis=1), 12.0)


def _dijkstra_energy(grid, s, t, cost):
    """Brute force: every free cell a node, every allowed move (all cells of its bounding
    cube free) an edge weighted by its energy, scipy's Dijkstra."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    X, Y, Z = grid.shape
    occ = grid.occ.reshape(grid.padded)[1:-1, 1:-1, 1:-1].astype(bool)
    idx = np.arange(X * Y * Z).reshape(X, Y, Z)
    rows, cols, wts = [], [], []
    for d in [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)]:
        L = math.sqrt(sum(x * x for x in d)) * grid.res
        u = np.array(d, float) / math.sqrt(sum(x * x for x in d))
        for i in range(X):
            for j in range(Y):
                for k in range(Z):
                    a = (i + d[0], j + d[1], k + d[2])
                    if not (0 <= a[0] < X and 0 <= a[1] < Y and 0 <= a[2] < Z) or occ[i, j, k]:
                        continue
                    cube = occ[min(i, a[0]):max(i, a[0]) + 1, min(j, a[1]):max(j, a[1]) + 1,
                               min(k, a[2]):max(k, a[2]) + 1]
                    if cube.any():
                        continue
                    zmid = grid.origin[2] + grid.res * (k + 0.5 + 0.5 * d[2])
                    rows.append(idx[i, j, k])
                    cols.append(idx[a])
                    wts.append(L * float(cost.energy_per_metre(u[None], [zmid])[0]))
    M = coo_matrix((wts, (rows, cols)), shape=(X * Y * Z, X * Y * Z)).tocsr()
    return dijkstra(M, indices=idx[tuple(s)])[idx[tuple(t)]]


@pytest.mark.parametrize("seed,wind", [(0, None), (1, "5@225,0.3"), (2, "6@10")])
def test_energy_astar_is_exact_against_dijkstra(seed, wind):
    from uavplan.planners._grid import endpoint_cell, grid_for
    from uavplan.planners.astar import PARAMS, solve
    from uavplan.planners.base import Problem
    from uavplan.world.city import random_city

    w = random_city(seed, size=(24, 24, 14), start=(1, 1, 1), goal=(22, 22, 6))
    cost = EnergyCost("matrice100", wind)
    params = {p.name: p.default for p in PARAMS} | {"cost": "energy", "resolution": 2.0}
    out = solve(Problem(w, w.start, w.goal, edge_cost=cost), params, 0)
    assert out.success
    grid, _ = grid_for(w, 2.0)
    s = endpoint_cell(w, grid, w.start, "start")
    t = endpoint_cell(w, grid, w.goal, "goal")
    ref = _dijkstra_energy(grid, s, t, cost)
    assert out.extra["grid_energy_j"] == pytest.approx(ref, rel=1e-6)


def test_energy_astar_prefers_going_round_to_climbing_over():
    """A wall with a gap at one end: over the wall is shorter, round it uses less energy (at
    cruise speed, the cost A* minimises; along issue 13's trajectories the grid path's many
    kinks slow the detour down, see docs/energy.md)."""
    from uavplan.planners.astar import PARAMS, solve
    from uavplan.planners.base import Problem
    from uavplan.world.model import Box, World

    w = World((0, 0, 0), (100, 100, 30), [Box((45, 0, 0), (55, 80, 12))], start=(20, 30, 2), goal=(80, 30, 2))
    params = {p.name: p.default for p in PARAMS}
    L = solve(Problem(w, w.start, w.goal), params, 0)
    E = solve(Problem(w, w.start, w.goal, edge_cost=EnergyCost("matrice100")), params | {"cost": "energy"}, 0)
    assert L.success and E.success
    assert E.path[:, 2].max() < 12 <= L.path[:, 2].max()  # round vs over
    assert path_energy(E.path)["energy_wh"] < 0.9 * path_energy(L.path)["energy_wh"]
    lens = [np.linalg.norm(np.diff(x.path, axis=0), axis=1).sum() for x in (L, E)]
    assert lens[1] > lens[0]


def test_plan_energy_keeps_the_route_cheaper_along_its_trajectory():
    """plan(cost="energy") flies both its energy route and the shortest route and keeps the
    one with less energy along the trajectory; never more than the shortest route."""
    import uavplan
    from uavplan.flight.energy import energy_shortcut, route_energy

    w = uavplan.paper_city(2)
    for wind in (None, "5@45,0.3"):
        E = uavplan.plan(w, method="astar", vehicle="matrice100", wind=wind, cost="energy", smooth=False)
        L = uavplan.plan(w, method="astar", vehicle="matrice100", wind=wind, smooth=False)
        short = route_energy(energy_shortcut(w, L.path, cost="length"), "matrice100", wind)["energy_wh"]
        assert E.success and E.metrics["energy_wh"] <= short * (1 + 1e-9)
        assert E.extra["energy_choice"]["chosen"] in ("energy", "shortest")


def test_battery_check_figures():
    veh = load_vehicle({"battery_wh": 480.0})
    ok, msg = battery_check(409.6, veh)
    assert not ok and msg == "needs 512 Wh with 20 % reserve, battery 480 Wh"
    assert battery_check(380.0, veh)[0]  # 475 Wh with the reserve


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "uavplan", *args], capture_output=True, text=True, cwd=cwd)


def test_over_budget_mission_exits_1_with_figures_and_writes_nothing(tmp_path):
    (tmp_path / "tiny.json").write_text(json.dumps({"format": "uavplan.vehicle/1", "battery_wh": 0.5}))
    out = tmp_path / "r.json"
    r = _cli("plan", "--planner", "astar", "--vehicle", str(tmp_path / "tiny.json"), "--wind", "5@270",
             "--out", str(out), cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    lines = [ln for ln in r.stdout.splitlines() if "battery" in ln]
    assert len(lines) == 1 and "needs" in lines[0] and "with 20 % reserve, battery 0 Wh" in lines[0]
    assert not out.exists()
    # a result that fits is written; made unflyable by hand, export refuses it (exit 1, no file)
    r = _cli("plan", "--planner", "astar", "--vehicle", "matrice100", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "energy" in r.stdout and "% of the battery" in r.stdout
    d = json.loads(out.read_text())
    d["extra"]["vehicle"]["battery_wh"] = 0.5
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    mission = tmp_path / "m.plan"
    r = _cli("export", str(bad), "--format", "plan", "--out", str(mission), "--origin", "47.0,8.0,400", cwd=tmp_path)
    assert r.returncode == 1 and "needs" in r.stderr and "battery 0 Wh" in r.stderr
    assert not mission.exists()
    r = _cli("export", str(out), "--format", "plan", "--out", str(mission), "--origin", "47.0,8.0,400", cwd=tmp_path)
    assert r.returncode == 0 and mission.exists() and "energy" in r.stdout


def test_bad_wind_is_exit_2(tmp_path):
    r = _cli("plan", "--planner", "astar", "--wind", "5@x", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("uavplan: error: wind")
    r = _cli("plan", "--planner", "astar", "--wind", "30@0", cwd=tmp_path)
    assert r.returncode == 2 and "airspeed" in r.stderr


def test_dual_heuristic_is_the_exact_free_space_cost():
    """With the geometric move costs the dual-vertex heuristic is the octile distance; with
    energy costs it equals the LP optimum (scipy linprog) of the free-space path cost."""
    from scipy.optimize import linprog

    from uavplan.planners._grid import MOVE_COST, MOVES
    from uavplan.planners.astar import dual_vertices, octile

    rng = np.random.default_rng(0)
    D = rng.integers(-15, 16, (200, 3)).astype(float)
    Y = dual_vertices(MOVE_COST)
    assert np.allclose(np.max(D @ Y.T, axis=1), [octile(*d) for d in D], atol=1e-9)
    c = MOVE_COST * (1 + rng.random(26) * 3)
    Y = dual_vertices(c)
    for d in D[:40]:
        lp = linprog(c, A_eq=MOVES.T.astype(float), b_eq=d, bounds=(0, None)).fun
        assert max(0.0, float(np.max(Y @ d))) == pytest.approx(lp, rel=1e-9, abs=1e-9)


def test_trajectory_in_wind_respects_the_airspeed_limit_and_costs_more_upwind():
    from uavplan.flight.energy import flight_trajectory

    veh = load_vehicle({"max_airspeed_ms": 12.0})
    wind = Wind(6.0, 270.0, 0.3)  # from the west, stronger higher up
    path = np.array([[0, 0, 5], [150, 0, 40], [300, 0, 40], [300, 100, 20]], float)
    up = flight_trajectory(path[::-1], veh, wind)
    down = flight_trajectory(path, veh, wind)
    for tr in (up, down):
        air = np.linalg.norm(tr.v - wind.at(tr.p), axis=1)
        assert air.max() <= 12.0 * (1 + 1e-3)  # v: central differences of the samples (issue 13 allows 1 %)
        assert np.all(np.linalg.norm(tr.v[:, :2], axis=1) <= veh.max_speed_ms * 1.01)
    assert up.duration > down.duration
    assert trajectory_energy(up, veh, wind)["energy_wh"] > trajectory_energy(down, veh, wind)["energy_wh"]
    level = np.array([[0, 0, 30], [300, 0, 30], [300, 100, 30]], float)
    calm_a = trajectory_energy(flight_trajectory(level, veh, None), veh, None)["energy_wh"]
    calm_b = trajectory_energy(flight_trajectory(level[::-1], veh, None), veh, None)["energy_wh"]
    assert calm_a == pytest.approx(calm_b, rel=1e-2)  # mirror profiles: equal up to the sampling


def test_energy_figure_is_written(tmp_path):
    from uavplan.flight.energy import flight_trajectory
    from uavplan.viz.energy import energy_figure

    tr = flight_trajectory(np.array([[0, 0, 0], [0, 0, 30], [200, 0, 30], [200, 0, 0]], float))
    m = energy_figure(tr, tmp_path / "e.png")
    assert (tmp_path / "e.png").stat().st_size > 5000 and m["energy_wh"] > 0


def test_plan_reports_trajectory_energy_and_energy_rrt_star_is_free():
    import uavplan

    w = uavplan.paper_city(2)
    r = uavplan.plan(w, method="informed_rrt_star", cost="energy", vehicle="matrice100", wind="5@45,0.3",
                     time_limit_s=0.5, seed=1)
    assert r.success and r.extra["energy_basis"] == "trajectory"
    assert 0 < r.metrics["battery_used_fraction"] < 1 and r.metrics["peak_power_w"] > 400
    assert w.first_collision(r.path) == -1 and w.first_collision(r.smoothed_path) == -1


@pytest.mark.parametrize("wind", [None, "5@45,0.3"])
def test_energy_shortcut_never_raises_the_cost_and_stays_free(wind):
    import uavplan
    from oracle import path_enters_obstacle

    from uavplan.flight.energy import energy_shortcut

    w = uavplan.paper_city(3)
    r = uavplan.plan(w, method="astar", smooth=False)
    for cost in ("energy", "length"):
        cut = energy_shortcut(w, r.path, "matrice100", wind, cost=cost)
        assert len(cut) < len(r.path) and np.allclose(cut[0], r.path[0]) and np.allclose(cut[-1], r.path[-1])
        assert not path_enters_obstacle(w, cut)
        if cost == "energy":
            assert path_energy(cut, "matrice100", wind)["energy_wh"] <= path_energy(r.path, "matrice100", wind)[
                "energy_wh"] * (1 + 1e-9)
        else:
            assert np.linalg.norm(np.diff(cut, axis=0), axis=1).sum() <= r.metrics["length_m"] + 1e-9
    e = uavplan.plan(w, method="astar", cost="energy", vehicle="matrice100", wind=wind)
    assert e.success and not path_enters_obstacle(w, e.path) and not path_enters_obstacle(w, e.smoothed_path)


def test_fly_cli_wind_energy_and_png(tmp_path):
    r = _cli("plan", "--planner", "astar", "--out", str(tmp_path / "r.json"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = {}
    for wind in ("0", "5@45"):
        r = _cli("fly", str(tmp_path / "r.json"), "--wind", wind, "--out", str(tmp_path / "t.json"),
                 "--png", str(tmp_path / "f.png"), cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        line = [ln for ln in r.stdout.splitlines() if "energy" in ln][0]
        out[wind] = float(line.split()[1])
        assert (tmp_path / "f.png").stat().st_size > 20000
    assert out["5@45"] > out["0"]  # the route runs north-east: a headwind
    d = json.loads((tmp_path / "t.json").read_text())
    assert d["metrics"]["energy_wh"] == pytest.approx(out["5@45"], abs=0.01) and d["wind"]["speed_ms"] == 5.0


@pytest.mark.parametrize("wind", [None, "5@0,0.3", "6@135"])
def test_route_energy_is_the_integral_of_the_flown_trajectory(wind):
    """route_energy takes fly's energy figures instead of integrating twice: they must be
    exactly the trapezoidal integral of the power at the samples of the trajectory fly
    flies, written out here apart from both."""
    import uavplan
    from uavplan.flight.energy import model_for, route_energy
    from uavplan.world.city import random_city

    w = random_city(7, size=(200, 200, 60), start=(10, 10, 5), goal=(190, 180, 20), lot_m=40.0, fill=0.5,
                    side_m=(10.0, 25.0), height_m=(10.0, 40.0))
    r = uavplan.plan(w, method="drrt_plus", seed=3)
    assert r.success
    veh = load_vehicle("matrice100")
    got = route_energy(r.smoothed_path, veh, wind, w)
    tr = uavplan.fly(r.smoothed_path, veh, wind=wind, world=w).trajectory
    wv = np.zeros_like(tr.p) if wind is None else parse_wind(wind).at(tr.p)
    va = tr.v - wv
    p = model_for(veh).power(np.hypot(va[:, 0], va[:, 1]), va[:, 2], veh.total_mass_kg)
    e_wh = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(tr.t))) / 3600.0
    assert got["energy_basis"] == "trajectory"
    assert got["flight_time_s"] == tr.duration
    assert got["energy_wh"] == pytest.approx(e_wh, rel=1e-12)
    assert got["peak_power_w"] == pytest.approx(float(p.max()), rel=1e-12)
    assert got["battery_used_fraction"] == pytest.approx(e_wh / veh.battery_wh, rel=1e-12)
