"""A deconflicted fleet (``uavplan.plans/1``) as a BlueSky ATM simulator scenario (``.scn``).

Each drone is created at its first sample time (timed creation, ``CRE`` with BlueSky's
``M600`` rotorcraft type), climbs vertically with ``ALT``/``VS``, then flies its cruise
waypoints (``ADDWPT`` with altitude, ``LNAV``/``VNAV`` on) with the plan's speed profile as
timed ``SPD`` commands, descends vertically when it reaches its descent point (``ATDIST``
conditional commands: BlueSky's aircraft run a few metres late, and a timed stop would
leave them short of the point) and is deleted when it is down (``ATALT``).  Units are BlueSky's: feet, knots, feet per
minute; positions are the world's local frame geo-referenced with its ``origin`` (or
``--origin``; without either, :data:`DEFAULT_ORIGIN` is used and said so).

Waypoints are the plan's samples thinned to where the direction or the speed changes.
BlueSky's own guidance flies them (turn anticipation, its acceleration model), so a replay
deviates from the plan by what that guidance does; :func:`replay` measures it.
"""

from __future__ import annotations

import numpy as np

from .._io import atomic_write_text
from ..errors import InputError

DEFAULT_ORIGIN = {"lat": 52.0, "lon": 4.37, "alt_m": 0.0}  # Delft (TU Delft, BlueSky's home); documented
FT, KT, FPM, NM = 0.3048, 0.514444, 0.3048 / 60.0, 1852.0
LANDING_APPROACH_MS = 2.0  # least commanded speed on the way to the descent point
SLOWDOWN_S = 20.0  # the plan's last seconds before the descent: speeds tied to distance, not time
LANDING_TRIGGER_M = 3.0  # the descent starts when the aircraft is this close to its point
LEAD_OUT_M = 100.0  # a waypoint this far past the descent point keeps LNAV on its line
#: reservation buffer (m) for plans meant to be flown by BlueSky's own guidance: its measured
#: tracking error (benchmarks/results/fleet.md) on top of the separation minima
TRACKING_MARGIN_M = 20.0
LATE_DELETE_S = 300.0  # an aircraft still airborne this long after its plan ends is removed
ACTYPE = "M600"  # DJI Matrice 600, BlueSky's OpenAP rotorcraft closest to the default vehicle


def _hms(t: float) -> str:
    t = max(0.0, float(t))
    h, rem = divmod(t, 3600.0)
    m, s = divmod(rem, 60.0)
    return f"{int(h):02d}:{int(m):02d}:{s:05.2f}"


def _phases(t, p, tol=0.5):
    """Indices where the vertical take-off ends and the vertical landing begins."""
    dh0 = np.hypot(p[:, 0] - p[0, 0], p[:, 1] - p[0, 1])
    dh1 = np.hypot(p[:, 0] - p[-1, 0], p[:, 1] - p[-1, 1])
    i0 = int(np.argmax(dh0 > tol)) - 1 if np.any(dh0 > tol) else 0
    i1 = len(p) - int(np.argmax(dh1[::-1] > tol)) if np.any(dh1 > tol) else len(p) - 1
    return max(i0, 0), min(max(i1, i0 + 1), len(p) - 1)


def _thin(t, p, i0, i1, turn_deg=3.0, dv=0.5):
    """Cruise waypoints: samples where the heading turns or the speed changes."""
    idx = list(range(i0, i1 + 1))
    if len(idx) <= 2:
        return idx
    keep = [idx[0]]
    v = np.diff(p, axis=0) / np.diff(t)[:, None]
    for k in idx[1:-1]:
        a, b = v[keep[-1] if keep[-1] < k else k - 1], v[k]
        na, nb = np.linalg.norm(a[:2]), np.linalg.norm(b[:2])
        ang = 0.0 if na < 1e-6 or nb < 1e-6 else np.degrees(np.arccos(np.clip(a[:2] @ b[:2] / (na * nb), -1, 1)))
        if ang > turn_deg or abs(nb - na) > dv or abs(b[2] - a[2]) > dv:
            keep.append(k)
    keep.append(idx[-1])
    return keep


def scenario_lines(plans, frame) -> list:
    """(time, line) pairs of the scenario, sorted by time."""
    out = []
    for n, pl in enumerate(plans):
        t, p = pl.t, pl.p
        acid = f"D{n + 1}"  # BlueSky callsigns: short, upper case; the plan id is in the comment
        geo = frame.to_geo(p)
        i0, i1 = _phases(t, p)
        wps = _thin(t, p, i0, i1)
        j = wps[1] if len(wps) > 1 else len(p) - 1
        hdg = float(np.degrees(np.arctan2(p[j, 0] - p[0, 0], p[j, 1] - p[0, 1])) % 360.0)
        t0 = t[0]
        out.append((t0, f"# {acid} = plan {pl.id}"))
        out.append((t0, f"CRE {acid} {ACTYPE} {geo[0, 0]:.7f} {geo[0, 1]:.7f} {hdg:.1f} {geo[0, 2] / FT:.1f} 0"))
        if i0 > 0:  # vertical take-off
            vs = (p[i0, 2] - p[0, 2]) / max(t[i0] - t0, 1e-6)
            out.append((t0, f"VS {acid} {vs / FPM:.0f}"))
            out.append((t0, f"ALT {acid} {geo[i0, 2] / FT:.1f}"))
        tc = t[i0]
        sp = np.linalg.norm(np.diff(p, axis=0) / np.diff(t)[:, None], axis=1)
        for k in wps[1:]:
            out.append((tc, f"ADDWPT {acid} {geo[k, 0]:.7f} {geo[k, 1]:.7f} {geo[k, 2] / FT:.1f}"))
        if i1 < len(p) - 1 and len(wps) > 1:
            # a lead-out waypoint straight on past the descent point: BlueSky drops LNAV at a
            # route's last waypoint before reaching it and drifts aside; with one more ahead it
            # stays on the line through the descent point, where the landing trigger fires
            # (the aircraft stops there and never flies this leg)
            back = next((k for k in reversed(wps[:-1]) if np.hypot(*(p[k, :2] - p[i1, :2])) > 1.0), wps[0])
            d = p[i1, :2] - p[back, :2]
            lead = p[i1].copy()
            lead[:2] += LEAD_OUT_M * d / max(np.hypot(*d), 1e-9)
            g = frame.to_geo(lead[None])[0]
            out.append((tc, f"ADDWPT {acid} {g[0]:.7f} {g[1]:.7f} {g[2] / FT:.1f}"))
        if len(wps) > 1:
            out.append((tc, f"LNAV {acid} ON"))
            out.append((tc, f"VNAV {acid} ON"))
            # the plan's speed profile as timed speed commands (one per sample interval ahead),
            # except the final slow-down: there each speed is commanded where (not when) the plan
            # has it, by distance to the descent point (ATDIST), never below LANDING_APPROACH_MS,
            # so that an early aircraft is not sped up again after it stopped and a late one
            # still reaches the point
            landing = i1 < len(p) - 1
            for k in range(i0, i1):
                v = max(sp[k + 1] if k + 1 < len(sp) else sp[k], 0.0)
                if landing and t[k] >= t[i1] - SLOWDOWN_S:
                    r = float(np.hypot(*(p[k, :2] - p[i1, :2])))
                    if r > LANDING_TRIGGER_M:
                        out.append((tc, f"{acid} ATDIST {geo[i1, 0]:.7f} {geo[i1, 1]:.7f} {r / NM:.6f} "
                                        f"SPD {acid} {max(v, LANDING_APPROACH_MS) / KT:.2f}"))
                else:
                    out.append((t[k], f"SPD {acid} {v / KT:.2f}"))
        if i1 < len(p) - 1:  # vertical landing, once the aircraft is at the descent point
            vs = (p[-1, 2] - p[i1, 2]) / max(t[-1] - t[i1], 1e-6)
            near = f"{acid} ATDIST {geo[i1, 0]:.7f} {geo[i1, 1]:.7f} {LANDING_TRIGGER_M / NM:.6f}"
            for cmd in (f"LNAV {acid} OFF", f"VNAV {acid} OFF", f"SPD {acid} 0", f"VS {acid} {vs / FPM:.0f}",
                        f"ALT {acid} {geo[-1, 2] / FT:.1f}"):
                out.append((tc, f"{near} {cmd}"))
            # landed: deleted when it passes 0.3 m above its pad (a late aircraft stays in the
            # air, and in the loss-of-separation count, until it really is down)
            out.append((tc, f"{acid} ATALT {(geo[-1, 2] + 0.3) / FT:.2f} DEL {acid}"))
            out.append((t[-1] + LATE_DELETE_S, f"DEL {acid}"))
        else:
            out.append((t[-1], f"DEL {acid}"))
    out.sort(key=lambda x: x[0])
    return out


def to_scn(plans, origin=None) -> str:
    from ..world.frame import LocalFrame, check_origin

    frame = LocalFrame.from_origin(check_origin(origin if origin else DEFAULT_ORIGIN))
    head = [f"# uavplan fleet: {len(plans)} drones, origin lat {frame.lat:.7f} lon {frame.lon:.7f}",
            "00:00:00.00>ASAS OFF", "00:00:00.00>RESO OFF"]
    body = [f"{_hms(t)}>{line}" if not line.startswith("#") else line for t, line in scenario_lines(plans, frame)]
    return "\n".join(head + body) + "\n"


class ConflictsError(Exception):
    """The plans to export lose separation: the message says where (the CLI exits 1)."""


def export_bluesky(plans_path, out, origin=None, world=None) -> dict:
    """Write the scenario of a plans file; returns {"drones", "origin", "default_origin"}.
    Plans that lose separation raise :class:`ConflictsError` and nothing is written."""
    from ..fleet import check_conflicts, check_obstacles, load_plans
    from pathlib import Path

    pf = load_plans(plans_path)
    if not pf.plans:
        raise InputError(f"{plans_path}: no plans to export")
    # a scenario is what the fleet will fly: plans that lose separation (the independent
    # exact check of check-conflicts) are refused, as an over-budget mission is
    found = check_conflicts(pf.plans, pf.separation)
    if found:
        c = found[0]
        raise ConflictsError(f"{plans_path}: the plans lose separation ({len(found)} conflict(s); first {c.a} - {c.b} "
                             f"at t {c.t_start:.2f}..{c.t_end:.2f} s, horizontal {c.min_horizontal_m:.1f} m, minima "
                             f"{pf.separation.horizontal_m:g} m / {pf.separation.vertical_m:g} m); nothing written")
    w = None
    if world is not None:
        from ..world import load_world

        w = load_world(world)
    elif pf.world_ref is not None:
        w = pf.world(Path(plans_path).parent)
    if w is not None:  # and a plan through a building is no scenario to fly either
        entered = check_obstacles(pf.plans, w)
        if entered:
            raise InputError(f"{plans_path}: plan {entered[0].describe()} of its world"
                             + (f" ({len(entered)} plans do)" if len(entered) > 1 else "") + "; nothing written")
    used_default = False
    if origin is None:
        origin = w.origin if w is not None else None
        if origin is None:
            origin, used_default = DEFAULT_ORIGIN, True
    atomic_write_text(out, to_scn(pf.plans, origin))
    return {"drones": len(pf.plans), "origin": origin, "default_origin": used_default}


def _track_distance(track, q) -> float:
    """Horizontal distance from ``q`` to the polyline ``track`` (K, 2)."""
    a, b = track[:-1], track[1:]
    d = b - a
    L2 = np.einsum("ij,ij->i", d, d)
    u = np.clip(np.einsum("ij,ij->i", q - a, d) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return float(np.min(np.hypot(*(a + u[:, None] * d - q).T))) if len(a) else float(np.hypot(*(track[0] - q)))


def replay(scn_path, separation, *, home, origin, sim_dt: float = 0.1, sample_s: float = 1.0,
           until_s: float | None = None, plans=None) -> dict:
    """Run a scenario in BlueSky headless (detached simulation node, no networking) with its
    conflict detection and resolution switched off, and count losses of separation from the
    simulated aircraft states every ``sample_s`` seconds.  ``home``: a temporary folder
    BlueSky uses as its working directory (it writes its settings and output there).
    With ``plans`` (the exported list, in order) it also reports how far BlueSky's aircraft
    strayed from their plans (``track_error_h_m``/``_v_m``: maxima and 95th percentiles).
    Needs the extra ``uavplan[bluesky]`` (PyPI ``bluesky-simulator``)."""
    import os

    try:
        import bluesky as bs
    except ImportError:
        raise InputError("the BlueSky replay needs the PyPI package bluesky-simulator: "
                         "pip install 'uavplan[bluesky]'") from None
    from ..world.frame import LocalFrame, check_origin

    os.environ["HOME"] = str(home)
    bs.init(mode="sim", detached=True, workdir=str(home))
    frame = LocalFrame.from_origin(check_origin(origin))
    bs.stack.stack(f"DT {sim_dt}")
    bs.stack.stack(f"IC {scn_path}")
    h, v = float(separation.horizontal_m), float(separation.vertical_m)
    los_pairs: set = set()
    samples = los_samples = 0
    max_aircraft = 0
    next_sample = 0.0
    seen_any = False
    err_h: list = []
    err_v: list = []
    err_x: list = []  # cross-track: horizontal distance to the plan's ground track, whenever flown
    while True:
        bs.sim.step()
        bs.net.update() if hasattr(bs.net, "update") else None
        simt = float(bs.sim.simt)
        n = bs.traf.ntraf
        max_aircraft = max(max_aircraft, n)
        seen_any = seen_any or n > 0
        if simt >= next_sample:
            next_sample += sample_s
            if n >= 2:
                xyz = frame.from_geo(np.column_stack([bs.traf.lat, bs.traf.lon, bs.traf.alt]))
                dx = xyz[:, None, :2] - xyz[None, :, :2]
                dh = np.hypot(dx[..., 0], dx[..., 1])
                dv = np.abs(xyz[:, None, 2] - xyz[None, :, 2])
                i, j = np.nonzero(np.triu((dh < h) & (dv < v), 1))
                samples += 1
                if plans is not None:
                    for a, name in enumerate(bs.traf.id):
                        pl = plans[int(name[1:]) - 1]
                        q = np.array([np.interp(simt, pl.t, pl.p[:, k]) for k in range(3)])
                        err_h.append(float(np.hypot(*(xyz[a, :2] - q[:2]))))
                        err_v.append(float(abs(xyz[a, 2] - q[2])))
                        err_x.append(_track_distance(pl.p[:, :2], xyz[a, :2]))
                if len(i):
                    los_samples += 1
                    ids = list(bs.traf.id)
                    los_pairs.update((ids[a], ids[b]) for a, b in zip(i, j))
        if until_s is not None and simt >= until_s:
            break
        if seen_any and n == 0 and bs.stack.get_scendata()[0] == []:
            break
        if simt > 86400:
            break
    track = {}
    if err_h:
        track = {"track_error_h_max_m": max(err_h), "track_error_h_p95_m": float(np.percentile(err_h, 95)),
                 "track_error_v_max_m": max(err_v), "track_error_v_p95_m": float(np.percentile(err_v, 95)),
                 "cross_track_max_m": max(err_x), "cross_track_p95_m": float(np.percentile(err_x, 95))}
    return {**track, "los_pairs": len(los_pairs), "los_samples": los_samples, "samples": samples,
            "max_aircraft": max_aircraft, "sim_time_s": simt, "pairs": sorted(los_pairs)}
