"""Trajectory benchmark: time_parametrize against toppra, side by side in one run.

Paths: every world family of ``uavplan.world.families`` (the generated ones, the real
cities of ../shared/data at 10, 30 and 60 m, Moving AI) x ``--seeds`` family seeds, and the
30 paper cities x ``--seeds`` planner seeds (families: drrt_plus; paper cities: drrt).  For each, the geometry
``uavplan.fly`` flies (the smoothed path made flyable by ``densify``, flown along its rounded
curve with every sample chord checked free, as ``fly`` does) is time-parametrised

* by ``uavplan.flight.time_parametrize`` with the default vehicle (10 m/s, climb 2.5, descent
  1.5 m/s, 2.5 m/s^2, 5 m/s^3), and again without a jerk limit (the like-for-like comparison
  with toppra, which has none);
* the same at dt = 0.02 s, and with the samples on the polyline (``round_m=0``) at both
  rates: the flight time should not depend on the rate;
* by toppra (TOPP-RA, PyPI; the ``compare`` extra) at 1001 grid points on a cubic spline
  through the rounded curve's samples (arc-length parameter), with the horizontal speed norm written as
  per-axis bounds along the path's tangent (exact), vz within [-1.5, 2.5], and the
  acceleration norm as a 64-direction polytope (|d . a| <= 2.5 for 64 unit vectors d).  A
  toppra call is given at most ``--toppra-timeout`` seconds.

Timings: wall clock and the thread's CPU time (the machine is shared: the CPU time is the
steadier figure), every kernel warmed up before.  Every trajectory is checked by finite
differences of its samples at dt = 0.1 s (code written here, sharing nothing with the
parametriser): horizontal speed, climb, descent, acceleration norm, jerk norm, each against
its limit with 1 % slack.  toppra's time is also reported scaled to respect what it exceeded
(speed x r, acceleration x sqrt(r)); jerk is not scaled (toppra has no jerk limit).  Our
samples and the chords between them are checked exactly for collisions (tests/oracle.py),
and so is the landing descent below each goal (``--end land``), with the same oracle.

    python benchmarks/bench_trajectory.py [--seeds 10] [--cities 30] [--families all] [--out benchmarks/results/trajectory.md]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import uavplan  # noqa: E402
from _stats import fmt  # noqa: E402
from oracle import first_bad_segment  # noqa: E402
from uavplan.flight import Vehicle, load_vehicle, time_parametrize  # noqa: E402
from uavplan.flight.fly import ROUND_M, flight_geometry  # noqa: E402
from uavplan.world.endpoints import segments_clear  # noqa: E402
from uavplan.flight.landing import landing_descent  # noqa: E402
from uavplan.flight.trajectory import warmup  # noqa: E402
from uavplan.world.families import family_names, family_world  # noqa: E402

DT = 0.1
FINE_DT = 0.02
TOL = 0.01


def fd_ratios(p, dt, veh, jerk=True):
    vel = np.diff(p, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt
    jrk = np.diff(acc, axis=0) / dt
    r = {
        "speed": np.hypot(vel[:, 0], vel[:, 1]).max() / veh.max_speed_ms,
        "climb": max(vel[:, 2].max(), 0.0) / veh.max_climb_ms,
        "descent": max(-vel[:, 2].min(), 0.0) / veh.max_descent_ms,
        "accel": np.linalg.norm(acc, axis=1).max() / veh.max_accel_ms2,
    }
    if jerk:
        r["jerk"] = np.linalg.norm(jrk, axis=1).max() / veh.max_jerk_ms3
    return r


def sphere_directions(n=64):
    """Unit vectors spread evenly over the sphere (Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5 ** 0.5) * k
    r = np.sqrt(1 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def curve_points(P, h=0.2):
    """The flown curve (``Trajectory.path``) with points at most ``h`` apart.  Its straight
    stretches are single chords there (exact); toppra's spline through the points would
    bulge between a long chord and the dense points where the curve bends, so it gets the
    curve as densely as it got it before those stretches were thinned (every ~0.2 m)."""
    P = np.asarray(P, float)
    d = np.linalg.norm(np.diff(P, axis=0), axis=1)
    k = np.maximum(np.ceil(d / h).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(d)), k)
    j = np.arange(seg.size) - np.repeat(np.cumsum(k) - k, k)
    out = P[seg] + (j / k[seg])[:, None] * (P[seg + 1] - P[seg])
    return np.vstack((out, P[-1:]))


def toppra_run(P, veh, grid=1001):
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))))
    path = ta.SplineInterpolator(s, P)
    def vlim(s_):
        # the horizontal speed norm along the path as per-axis bounds: q' = p'(s) s', so
        # |q'_x| <= v |p'_x| / |p'_xy| (and y) is exactly s' |p'_xy| <= v
        d = path(s_, 1)
        h = max(float(np.hypot(d[0], d[1])), 1e-9)
        vx, vy = veh.max_speed_ms * abs(d[0]) / h + 1e-6, veh.max_speed_ms * abs(d[1]) / h + 1e-6
        return np.array([[-vx, vx], [-vy, vy], [-veh.max_descent_ms, veh.max_climb_ms]])

    D = sphere_directions()
    A = veh.max_accel_ms2
    pc_vel = constraint.JointVelocityConstraintVarying(vlim)
    pc_acc = constraint.SecondOrderConstraint(
        lambda q, qd, qdd: qdd, lambda q: D, lambda q: np.full(len(D), A), dof=3)
    inst = algo.TOPPRA([pc_vel, pc_acc], path, gridpoints=np.linspace(0, s[-1], grid),
                       parametrizer="ParametrizeConstAccel")
    jnt = inst.compute_trajectory(0, 0)
    return jnt


#: the kind of the A* routes: polylines of a few long legs (the energy routes' shape), where
#: the node grid is coarse along the legs' middles
ASTAR_KIND = "A* energy routes (paper cities)"


def paths(families, seeds, cities, astar_cities=0):
    """(family, seed, world, result) for every family x seed and paper city x planner seed,
    and the A* energy route (no smoothing) of the first ``astar_cities`` paper cities."""
    out, skipped = [], {}
    for name in families:
        for k in range(seeds):
            try:
                w = family_world(name, k)
            except Exception as e:  # a real city without its data: reported, not hidden
                skipped[name] = str(e)[:100]
                break
            r = uavplan.plan(w, method="drrt_plus", seed=k)  # the families' planner (robust on every family)
            print(f"  planned {name} seed {k}: {'ok' if r.success else r.message[:60]}", flush=True)
            if r.success:
                out.append((name, k, w, r))
    for c in range(cities):
        w = uavplan.paper_city(c)
        for k in range(seeds):
            r = uavplan.plan(w, method="drrt", seed=k)
            if r.success:
                out.append((f"paper city {c}", k, w, r))
        print(f"  planned paper city {c}", flush=True)
    for c in range(astar_cities):
        r = uavplan.plan(uavplan.paper_city(c), method="astar", cost="energy", smooth=False)
        print(f"  planned {ASTAR_KIND} {c}: {'ok' if r.success else r.message[:60]}", flush=True)
        if r.success:
            out.append((ASTAR_KIND, c, uavplan.paper_city(c), r))
    return out, skipped


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout()


def timed(fn):
    """(fn(), wall s, CPU s of this thread)."""
    c0, t0 = time.thread_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.thread_time() - c0


def descent_blocked_oracle(world, goal):
    """The landing descent goal -> ground, by the exact oracle (shares nothing with flight.landing)."""
    g = np.asarray(goal, float)
    return first_bad_segment(world, np.array([g, [g[0], g[1], max(0.0, float(world.lo[2]))]])) != -1


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--cities", type=int, default=30, help="paper cities (each x --seeds planner seeds)")
    ap.add_argument("--families", default="all", help="comma-separated family names, or all")
    ap.add_argument("--toppra-timeout", type=float, default=20.0)
    ap.add_argument("--astar-cities", type=int, default=10,
                    help="paper cities whose A* energy route (a polyline of long legs) is flown too")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "trajectory.md"))
    a = ap.parse_args(argv)
    fams = family_names() if a.families == "all" else [f for f in a.families.split(",") if f]
    veh = load_vehicle()
    nojerk = Vehicle(name="no jerk limit", max_jerk_ms3=1e9)
    warmup()
    time_parametrize(np.array([[0.0, 0, 0], [10, 0, 0], [10, 10, 0]]), nojerk)
    toppra_run(np.array([[0.0, 0, 0], [10, 0, 0], [10, 10, 2], [20, 10, 2]]), veh)
    t0 = time.time()
    cases, skipped = paths(fams, a.seeds, a.cities, a.astar_cities)
    print(f"{len(cases)} paths planned in {time.time() - t0:.0f} s", flush=True)
    signal.signal(signal.SIGALRM, _alarm)
    rows = []
    for kind, seed, w, r in cases:
        P, aw, info = flight_geometry(r, w)  # the geometry fly() flies (densified where free)
        free = (lambda a_, b_, aw=aw: segments_clear(aw, a_, b_))
        # as fly() flies it: the rounded curve, checked free sample chord by sample chord
        tr, t_ours, c_ours = timed(lambda: time_parametrize(P, veh, dt=DT, round_m=ROUND_M, free=free))
        tr_poly, t_poly, c_poly = timed(lambda: time_parametrize(P, veh, dt=DT))  # samples on the polyline
        planned = r.smoothed_path if r.smoothed_path is not None else r.path  # as planned (A*: no smoothing)
        tr_raw, t_raw, c_raw = timed(lambda: time_parametrize(planned, veh, dt=DT))
        tr_nj = time_parametrize(P, nojerk, dt=DT, round_m=ROUND_M, free=free)
        # the same at dt = FINE_DT (50 Hz): the flight time should not depend on the rate
        tr_f = time_parametrize(P, veh, dt=FINE_DT, round_m=ROUND_M, free=free)
        tr_pf = time_parametrize(P, veh, dt=FINE_DT)
        ld = landing_descent(w, P[-1])
        row = {"kind": kind, "family": "paper cities" if kind.startswith("paper city") else kind, "seed": seed,
               "len": float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))), "n": len(P), "n_curve": len(tr.path),
               "ours_ms": 1e3 * t_ours, "ours_cpu_ms": 1e3 * c_ours, "raw_ms": 1e3 * t_raw,
               "raw_cpu_ms": 1e3 * c_raw, "rounds": tr.info["rounds"], "time_scale": tr.info["time_scale"],
               "T": tr.duration, "T_raw": tr_raw.duration, "T_poly": tr_poly.duration,
               "poly_cpu_ms": 1e3 * c_poly, "T_fine": tr_f.duration, "T_poly_fine": tr_pf.duration,
               "r_fine": fd_ratios(tr_f.p, FINE_DT, veh), "r_poly": fd_ratios(tr_poly.p, DT, veh),
               "round_reduced": tr.info.get("round_reduced", 0), "round_blocked": tr.info.get("round_blocked", 0),
               "T_nj": tr_nj.duration, "r": fd_ratios(tr.p, DT, veh), "r_raw": fd_ratios(tr_raw.p, DT, veh),
               "r_nj": fd_ratios(tr_nj.p, DT, veh, jerk=False),
               "coll": (first_bad_segment(w, tr.p) != -1 or first_bad_segment(w, tr_raw.p) != -1
                        or first_bad_segment(w, tr_f.p) != -1),
               "land_free": bool(ld.success), "land_oracle_blocked": descent_blocked_oracle(w, P[-1])}
        try:
            signal.setitimer(signal.ITIMER_REAL, a.toppra_timeout)
            try:
                curve = curve_points(tr.path)  # the curve we fly, at toppra's density of before
                jnt, t_tp, c_tp = timed(lambda: toppra_run(curve, veh))
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            row["toppra_ms"], row["toppra_cpu_ms"] = 1e3 * t_tp, 1e3 * c_tp
            Tt = float(jnt.duration)
            ts = np.arange(0.0, Tt + 1e-9, DT)
            pt = jnt(ts)
            rt = fd_ratios(pt, DT, veh)
            scale = max(1.0, rt["speed"], rt["climb"], rt["descent"], np.sqrt(rt["accel"]))
            # toppra limits no jerk; slowed uniformly by k, jerk falls as k^-3: the time at which
            # its path would respect every limit of the vehicle, jerk included
            scale_all = max(scale, float(np.cbrt(rt["jerk"])))
            row.update(T_toppra=Tt, T_toppra_scaled=Tt * scale, T_toppra_all=Tt * scale_all, r_toppra=rt)
        except _Timeout:
            row.update(T_toppra=None, T_toppra_scaled=None, T_toppra_all=None, r_toppra=None,
                       toppra_error=f"timeout after {a.toppra_timeout:.0f} s")
        except Exception as e:  # toppra failing on a path is a figure too
            row.update(T_toppra=None, T_toppra_scaled=None, T_toppra_all=None, r_toppra=None,
                       toppra_error=str(e)[:80])
        rows.append(row)
        print(f"{kind} {seed}: {row['len']:.0f} m, ours {row['T']:.1f} s ({row['ours_ms']:.1f} ms wall, "
              f"{row['ours_cpu_ms']:.1f} ms CPU, {row['rounds']} rounds), no-jerk {row['T_nj']:.1f} s, "
              f"toppra {row.get('T_toppra') or float('nan'):.1f} s scaled {row.get('T_toppra_scaled') or float('nan'):.1f} s "
              f"({row.get('toppra_ms', float('nan')):.0f} ms)", flush=True)
    report(rows, a, skipped)


def _viol(rows, key):
    n = 0
    for r in rows:
        if r[key] is not None and any(v > 1 + TOL for v in r[key].values()):
            n += 1
    return n


def _excess(r, skip=()):
    return r is not None and any(v > 1 + TOL for k, v in r.items() if k not in skip)


def _rounded(x):
    """The rows with every number at 5 significant digits (a readable, small record)."""
    if isinstance(x, dict):
        return {k: _rounded(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_rounded(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (float, np.floating)):
        return float(f"{float(x):.5g}")
    if isinstance(x, np.integer):
        return int(x)
    return x


def report(rows, a, skipped):
    ok = [r for r in rows if r.get("T_toppra") is not None]
    fams = list(dict.fromkeys(r["family"] for r in rows))
    cmd = (f"python benchmarks/bench_trajectory.py --seeds {a.seeds} --cities {a.cities} --families {a.families} "
           f"--astar-cities {a.astar_cities}")
    lines = ["# Trajectory benchmark (time_parametrize vs toppra)", "",
             f"`{cmd}`: {len(rows)} paths ({len(fams)} kinds: every world family x seeds 0-{a.seeds - 1} and the "
             f"paper cities x planner seeds 0-{a.seeds - 1}; families planned with drrt_plus, paper cities with drrt; "
             + (f"the A* energy routes of paper cities 0-{a.astar_cities - 1}, polylines of a few long legs, "
                "as planned" if a.astar_cities else "no A* routes")
             + "), flown as `uavplan.fly` flies them (smoothed path "
             f"densified where the world confirms it free, then its rounded curve, window {ROUND_M:g} m, every sample chord "
             "checked free). Default vehicle (matrice100: 10 m/s, climb 2.5, "
             "descent 1.5 m/s, 2.5 m/s^2, 5 m/s^3), dt = 0.1 s. toppra at 1001 grid points in the same run, on "
             "the same curve (the rounded curve's points, at most 0.2 m apart). Timings on a shared 2-core machine (load average at the end of the run, 1 / 5 / 15 "
             f"min: {' / '.join(f'{x:.1f}' for x in os.getloadavg())}): the thread CPU times are the steadier "
             "figures; compare ratios.", "",
             "| figure | value |", "|---|---|",
             f"| paths | {len(rows)} (toppra succeeded on {len(ok)}) |",
             f"| ours: paths with a finite-difference excess > 1 % (speed/climb/descent/accel/jerk) | "
             f"{sum(_excess(r['r']) for r in rows)} |",
             f"| ours at dt = {FINE_DT:g} s: paths with an excess > 1 % at that dt | {sum(_excess(r['r_fine']) for r in rows)} |",
             f"| ours, samples on the polyline (round_m = 0): paths with an excess > 1 % | "
             f"{sum(_excess(r['r_poly']) for r in rows)} |",
             f"| ours: pieces of the rounded curve flown with a smaller window (a sample chord was blocked) | "
             f"{fmt([r['round_reduced'] for r in rows], 1, 0)}, on {sum(r['round_reduced'] > 0 for r in rows)} paths |",
             f"| ours: sample chords still blocked after that (flown as the polyline there) | "
             f"{sum(r['round_blocked'] for r in rows)} |",
             f"| ours without a jerk limit: paths with an excess > 1 % (speed/climb/descent/accel) | "
             f"{sum(_excess(r['r_nj']) for r in rows)} |",
             f"| ours on the smoothed polyline as planned (no densify): paths with an excess > 1 % | "
             f"{sum(_excess(r['r_raw']) for r in rows)} |",
             f"| ours: paths with a sample or chord in collision (exact oracle) | {sum(r['coll'] for r in rows)} |",
             f"| landing descent below the goal: blocked (flight.landing) / blocked (exact oracle) / disagreeing | "
             f"{sum(not r['land_free'] for r in rows)} / {sum(r['land_oracle_blocked'] for r in rows)} / "
             f"{sum(r['land_free'] == r['land_oracle_blocked'] for r in rows)} |",
             f"| toppra (1001 grid points): paths with an excess > 1 % (speed/accel; jerk not limited) | "
             f"{sum(_excess(r['r_toppra'], ('jerk',)) for r in ok)} |",
             f"| toppra: largest accel ratio | {fmt([r['r_toppra']['accel'] for r in ok], 1, 3)} |",
             f"| toppra: largest jerk ratio (no jerk limit in toppra) | {fmt([r['r_toppra']['jerk'] for r in ok], 1, 1)} |",
             f"| vertices of the flown geometry | {fmt([r['n'] for r in rows], 1, 0)} |",
             f"| points of its rounded curve's grid (fine where it bends, one chord per straight stretch) | "
             f"{fmt([r['n_curve'] for r in rows], 1, 0)} |",
             f"| ours: time per path, ms CPU | {fmt([r['ours_cpu_ms'] for r in rows], 1, 2)} |",
             f"| ours: time per path, ms wall | {fmt([r['ours_ms'] for r in rows], 1, 2)} |",
             f"| ours: tightening rounds | {fmt([r['rounds'] for r in rows], 1, 0)} |",
             f"| ours: paths slowed uniformly (last resort) | {sum(r['time_scale'] > 1 for r in rows)} |",
             f"| ours: time per path, ms CPU, smoothed polyline as planned | {fmt([r['raw_cpu_ms'] for r in rows], 1, 2)} |",
             f"| toppra: time per path, ms CPU | {fmt([r['toppra_cpu_ms'] for r in ok], 1, 1)} |",
             f"| toppra: time per path, ms wall | {fmt([r['toppra_ms'] for r in ok], 1, 1)} |",
             f"| CPU time ratio ours / toppra (same path) | {fmt([r['ours_cpu_ms'] / r['toppra_cpu_ms'] for r in ok], 1, 3)} |",
             f"| wall time ratio ours / toppra (same path) | {fmt([r['ours_ms'] / r['toppra_ms'] for r in ok], 1, 3)} |",
             f"| flight time ours (jerk-limited) / toppra scaled to its limits (speed, climb, accel; not jerk) | "
             f"{fmt([r['T'] / r['T_toppra_scaled'] for r in ok], 1, 3)} |",
             f"| flight time ours (jerk-limited) / toppra scaled to every limit, jerk included | "
             f"{fmt([r['T'] / r['T_toppra_all'] for r in ok], 1, 3)} |",
             f"| flight time ours without jerk limit / toppra scaled (like for like) | "
             f"{fmt([r['T_nj'] / r['T_toppra_scaled'] for r in ok], 1, 3)} |",
             f"| flight time ours without jerk limit / toppra unscaled | {fmt([r['T_nj'] / r['T_toppra'] for r in ok], 1, 3)} |",
             f"| flight time on the smoothed polyline as planned / on the flown geometry | "
             f"{fmt([r['T_raw'] / r['T'] for r in rows], 1, 2)} |",
             f"| flight time ours, s | {fmt([r['T'] for r in rows], 1, 1)} |",
             f"| flight time, samples on the polyline (round_m = 0) / ours | {fmt([r['T_poly'] / r['T'] for r in rows], 1, 3)} |",
             f"| flight time at dt = {FINE_DT:g} s / at dt = {DT:g} s, ours (rounded curve) | "
             f"{fmt([r['T_fine'] / r['T'] for r in rows], 1, 3)} |",
             f"| flight time at dt = {FINE_DT:g} s / at dt = {DT:g} s, samples on the polyline | "
             f"{fmt([r['T_poly_fine'] / r['T_poly'] for r in rows], 1, 3)} |",
             f"| path length, m | {fmt([r['len'] for r in rows], 1, 0)} |", "",
             "Per kind (medians [IQR]; ratios against toppra on the same paths):", "",
             "| kind | paths | ours ms CPU | toppra ms CPU | CPU ratio | flight ours/toppra scaled | "
             f"no-jerk/toppra scaled | excess ours | collisions | landing blocked | polyline / ours | "
             f"dt {FINE_DT:g} / {DT:g} ours | dt {FINE_DT:g} / {DT:g} polyline |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def med(vals, d=2):
        v = [x for x in vals if x is not None]
        if not v:
            return "n/a"
        return f"{np.median(v):.{d}f} [{np.percentile(v, 25):.{d}f}-{np.percentile(v, 75):.{d}f}]"

    for fam in fams:
        sub = [r for r in rows if r["family"] == fam]
        so = [r for r in sub if r.get("T_toppra") is not None]
        lines.append(f"| {fam} | {len(sub)} | {med([r['ours_cpu_ms'] for r in sub])} | "
                     f"{med([r['toppra_cpu_ms'] for r in so], 0)} | {med([r['ours_cpu_ms'] / r['toppra_cpu_ms'] for r in so], 3)} | "
                     f"{med([r['T'] / r['T_toppra_scaled'] for r in so], 3)} | "
                     f"{med([r['T_nj'] / r['T_toppra_scaled'] for r in so], 3)} | {sum(_excess(r['r']) for r in sub)} | "
                     f"{sum(r['coll'] for r in sub)} | {sum(not r['land_free'] for r in sub)} | "
                     f"{med([r['T_poly'] / r['T'] for r in sub], 3)} | {med([r['T_fine'] / r['T'] for r in sub], 3)} | "
                     f"{med([r['T_poly_fine'] / r['T_poly'] for r in sub], 3)} |")
    errs = [r["toppra_error"] for r in rows if r.get("toppra_error")]
    if errs:
        lines.append("")
        lines.append(f"- toppra failed on {len(errs)} paths (first: {errs[0]})")
    for name, why in skipped.items():
        lines.append(f"- family {name} skipped: {why}")
    Path(a.out).write_text("\n".join(lines) + "\n")
    Path(a.out).with_suffix(".json").write_text(json.dumps(_rounded(rows), separators=(",", ":")))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
