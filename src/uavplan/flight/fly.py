"""The front door of the flight layer: ``uavplan.fly(result, vehicle)`` -> :class:`FlightResult`.

``fly`` takes a planned result (a :class:`uavplan.PlanResult`, its ``uavplan.result/1`` dict or
file) or a bare (M, 3) path, makes its smoothed path flyable (:func:`.geometry.densify`, checked
free in the result's world with the airspace it was planned with) and time-parametrises it
along its rounded curve (:func:`.trajectory.time_parametrize` with ``round_m``; each sample
chord checked free in the same world).  Trajectory metrics: ``flight_time_s``,
``max_speed_ms``, ``max_accel_ms2``, ``climb_m``, ``descent_m`` (SPEC section 7); other layers
add theirs with :func:`register_metrics` (energy: issue 14).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .._io import read_result_file
from ..checks import is_finite_number
from ..errors import InputError
from ..world.endpoints import first_blocked_segment, segments_clear
from .geometry import densify as densify_path
from .trajectory import Trajectory, TrajectoryLimitError, time_parametrize
from .vehicle import load_vehicle
from .wind import Wind

#: the rounding window of the flown curve (``time_parametrize(round_m=)``) where a world checks
#: it: corners passed at speed with their curvature changing over a few metres
ROUND_M = 2.0

TRAJECTORY_METRICS = ("flight_time_s", "max_speed_ms", "max_accel_ms2", "climb_m", "descent_m")

#: functions (trajectory, vehicle, wind) -> dict of further metrics, called by ``fly``
_METRIC_HOOKS: list[Callable] = []


def register_metrics(fn: Callable) -> Callable:
    """Add ``fn(trajectory, vehicle, wind) -> dict`` to the metrics every flight reports."""
    if fn not in _METRIC_HOOKS:
        _METRIC_HOOKS.append(fn)
    return fn


@dataclass
class FlightResult:
    success: bool
    message: str
    trajectory: Trajectory | None
    metrics: dict
    extra: dict = field(default_factory=dict)  # geometry (densify) information

    def __bool__(self):
        return bool(self.success)

    def __repr__(self):
        if not self.success:
            return f"FlightResult(failed: {self.message})"
        m = self.metrics
        return (f"FlightResult({m['flight_time_s']:.1f} s, max {m['max_speed_ms']:.2f} m/s, "
                f"{m['climb_m']:.1f} m up, {m['descent_m']:.1f} m down)")


def airspeed_cap(wind, vehicle) -> Callable:
    """``speed_cap`` keeping the air-relative speed within ``vehicle.max_airspeed_ms`` in
    ``wind`` (anything with ``at(points) -> (K, 3)`` wind velocities): along the unit tangent
    ``u`` the ground speed ``v`` has air velocity ``v u - w``, so ``v <= u.w + sqrt((u.w)^2 -
    |w|^2 + va^2)``."""
    va = float(vehicle.max_airspeed_ms)

    def cap(points, tangents):
        w = np.asarray(wind.at(points), float).reshape(-1, 3)
        uw = np.einsum("ij,ij->i", tangents, w)
        disc = uw * uw - np.einsum("ij,ij->i", w, w) + va * va
        if np.any(disc <= 0) or np.any(uw + np.sqrt(np.maximum(disc, 0.0)) <= 0):
            raise InputError(f"the wind is stronger than the vehicle's airspeed ({va} m/s) along the path")
        return uw + np.sqrt(disc)

    # a uavplan Wind varies with the height alone (time_parametrize's speed_cap contract)
    cap.height_only = isinstance(wind, Wind)
    return cap


def _lower_of(a: Callable, b: Callable) -> Callable:
    """The smaller of two speed caps (height-only when both are)."""

    def cap(p, u):
        return np.minimum(a(p, u), b(p, u))

    cap.height_only = bool(getattr(a, "height_only", False) and getattr(b, "height_only", False))
    return cap


def read_result(obj) -> dict | None:
    if isinstance(obj, (str, Path)):
        return read_result_file(obj)
    if isinstance(obj, dict):
        return obj
    return None


def result_world(d: dict, world):
    """The result's world (``world`` wins), None where it names none or its file is gone."""
    from ..world.fingerprint import result_world as world_of

    return world_of(d, world, required=False)


def _airspace_world(world, params: dict):
    """The world with the clearance / ceiling / no-fly zones the path was planned with, on the
    real ground where it was planned on a DEM (``params.dem``): a rounded corner must keep
    off the terrain as the path did."""
    from ..airspace import apply_airspace

    params = params or {}
    ceiling = params.get("ceiling_m")
    if params.get("dem"):
        world, ceiling = _terrain_world(world, params), None  # the ceiling is AGL: in the terrain world
    w, _ = apply_airspace(world, {"ceiling_m": ceiling,
                                  "clearance_m": params.get("clearance_m", 0.0) or 0.0},
                          params.get("no_fly"))
    return w


def _terrain_world(world, params: dict):
    """The world on the DEM the result was planned on (as ``plan(dem=...)`` built it)."""
    from ..terrain import DEFAULT_CELL_M, load_terrain, terrain_world

    dem = params["dem"]
    if not Path(dem).is_file():
        raise InputError(f"the DEM {dem} the result was planned on does not exist: the flight cannot be "
                         "checked against the ground")
    terrain = load_terrain(dem, world.origin, (world.lo[:2], world.hi[:2]))
    return terrain_world(world, terrain, params.get("ceiling_m"), params.get("terrain_cell_m", DEFAULT_CELL_M))


def flight_geometry(result, world=None, *, densify: bool = True):
    """(path to fly (M, 3), the world it is checked in (with the result's airspace) or None,
    info dict) for a result or a bare path."""
    d = read_result(result)
    params = {}
    if d is not None:
        if not d.get("success", True):
            return None, None, {"message": f"the result holds no path ({d.get('message')})"}
        src = d.get("smoothed_path") or d.get("path")
        w = result_world(d, world)
        params = d.get("params") or {}
    elif hasattr(result, "smoothed_path") and hasattr(result, "path"):  # a PlanResult
        if not result.success:
            return None, None, {"message": f"the result holds no path ({result.message})"}
        src = result.smoothed_path if result.smoothed_path is not None else result.path
        params = result.params or {}
        from ..world import World, load_world

        w = None if world is None else (world if isinstance(world, World) else load_world(world))
    else:
        src = result
        from ..world import World, load_world

        w = None if world is None else (world if isinstance(world, World) else load_world(world))
    try:
        P = np.asarray(src, float).reshape(-1, 3)
    except (TypeError, ValueError):
        raise InputError("the path must be a list of [x, y, z]") from None
    if len(P) == 0 or not np.all(np.isfinite(P)):
        raise InputError("the path must be a non-empty list of finite [x, y, z]")
    info = {}
    if w is not None:
        aw = _airspace_world(w, params)
        # a planner's path is free in the world it was planned in; an edited or foreign one
        # may not be, and flying it would give a trajectory through a building
        k = first_blocked_segment(aw, P)
        if k >= 0:
            clr = float(params.get("clearance_m") or 0.0)
            return None, None, {"message": (
                f"segment {k} of the path ({_xyz(P[k])} to {_xyz(P[k + 1])}) enters an obstacle"
                + (f" or its {clr:g} m clearance" if clr > 0 else "")
                + (", a no-fly zone or the ceiling" if params.get("no_fly") or params.get("ceiling_m") is not None
                   else "") + " of the world: not flown")}
        if densify:
            P, dinfo = densify_path(aw, P)
            info["densify"] = dinfo.to_dict()
        return P, aw, info
    return P, None, info


def _xyz(p) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in p) + ")"


def fly(result_or_path, vehicle=None, *, dt: float = 0.1, wind=None, world=None, densify: bool = True,
        speed_cap: Callable | None = None, round_m: float = ROUND_M) -> FlightResult:
    """Fly a planned result (or an (M, 3) path) with ``vehicle``: the trajectory and its metrics.

    ``world``: the world to check the flyable geometry in (default: the one the result names
    or embeds; a bare path or a PlanResult needs it given, else its smoothed path is flown
    as it is).  With a world the path is densified and flown along its rounded curve
    (window ``round_m``, default ``ROUND_M``; 0: the densified polyline), every sample chord
    checked free in the world (``extra["rounding"]``; ``docs/trajectory.md``);
    ``densify=False`` flies the polyline as it is.  ``wind`` (with ``at(points)``) limits the ground speed so that the airspeed
    stays within ``vehicle.max_airspeed_ms``; ``speed_cap`` adds any other ground-speed limit.
    Bad input raises :class:`uavplan.InputError`; a result without a path gives
    ``success=False``.
    """
    veh = load_vehicle(vehicle)
    if not (is_finite_number(round_m) and 0.0 <= round_m <= 1e3):
        raise InputError(f"round_m must be a number of metres between 0 and 1000, got {round_m!r}")
    if isinstance(wind, str):
        from .wind import parse_wind

        wind = parse_wind(wind)
    elif wind is not None and not callable(getattr(wind, "at", None)):
        raise InputError(f"wind must be a Wind or 'SPEED@FROM_DEG[,ALPHA]', got {wind!r:.60}")
    P, aw, info = flight_geometry(result_or_path, world, densify=densify)
    if P is None:
        return FlightResult(False, info["message"], None, {}, {})
    caps = [c for c in (speed_cap, airspeed_cap(wind, veh) if wind is not None else None) if c is not None]
    cap = caps[0] if len(caps) == 1 else (_lower_of(*caps) if caps else None)
    try:
        if aw is None or not densify:  # nothing to check a rounded curve in, or asked for the polyline
            traj = time_parametrize(P, veh, dt=dt, speed_cap=cap)
        else:
            traj = time_parametrize(P, veh, dt=dt, speed_cap=cap, round_m=round_m,
                                    free=lambda a, b: segments_clear(aw, a, b))
            info["rounding"] = {k: traj.info[k] for k in ("round_m", "round_reduced", "round_blocked")
                                if k in traj.info}
            if traj.info.get("round_blocked"):
                # even on the polyline, a chord between two samples cuts a corner into an
                # obstacle: a controller tracking the samples would fly it
                k = int(np.nonzero(~segments_clear(aw, traj.p[:-1], traj.p[1:]))[0][0])
                return FlightResult(False, (
                    f"the trajectory's samples {k} and {k + 1} (t = {traj.t[k]:.2f} s, {_xyz(traj.p[k])} to "
                    f"{_xyz(traj.p[k + 1])}) are {dt:g} s apart and the chord between them enters an obstacle of "
                    f"the world: not flown; fly with a smaller dt"), None, {}, info)
    except TrajectoryLimitError as e:
        return FlightResult(False, str(e), None, {}, info)
    traj.wind = wind
    metrics = {k: traj.metrics[k] for k in TRAJECTORY_METRICS}
    for hook in _METRIC_HOOKS:
        metrics.update(hook(traj, veh, wind))
    traj.metrics.update(metrics)
    msg = f"{metrics['flight_time_s']:.1f} s flight"
    if "densify" in info:
        di = info["densify"]
        msg += f" (geometry: {di['rounded']} of {di['spans']} spans rounded"
        k = info.get("rounding", {}).get("round_reduced", 0)
        if k:
            msg += f"; {k} stretch{'es' if k > 1 else ''} of its {round_m:g} m curve flown with a smaller window"
        msg += ")"
    return FlightResult(True, msg, traj, metrics, info)


__all__ = ["fly", "FlightResult", "airspeed_cap", "register_metrics", "flight_geometry", "TRAJECTORY_METRICS"]
