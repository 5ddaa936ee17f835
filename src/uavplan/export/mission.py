"""What every exporter starts from: a planned result -> geo-referenced mission waypoints."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from .._io import read_result_file
from ..errors import InputError
from ..world.frame import LocalFrame, check_origin
from .thinning import DEFAULT_TOLERANCE_M, thin_path

def load_result(path) -> dict:
    """A result file to export: it must hold a path of finite points."""
    where = str(path)
    d = read_result_file(path)
    if not d.get("success"):
        # (its message is the planner's; a hand-edited file may pair "reached goal" with it)
        raise InputError(f"{where}: the result is a failed plan (success false, message {d.get('message')!r}): "
                         "no path to export")
    for key in ("path", "smoothed_path"):
        v = d.get(key)
        if v is None:
            continue
        try:
            a = np.asarray(v, float)
        except (TypeError, ValueError):
            raise InputError(f"{where}: '{key}' must be a list of [x, y, z]") from None
        if a.ndim != 2 or a.shape[1] != 3 or len(a) == 0 or not np.all(np.isfinite(a)):
            raise InputError(f"{where}: '{key}' must be a non-empty list of finite [x, y, z]")
    if d.get("path") is None:
        raise InputError(f"{where}: the result has no 'path'")
    legs = ((d.get("extra") or {}).get("mission") or {}).get("legs")
    if legs is not None:  # a mission's legs are exported leg by leg: each a path of finite points
        if not isinstance(legs, list) or not all(isinstance(leg, dict) for leg in legs):
            raise InputError(f"{where}: 'extra.mission.legs' must be a list of objects")
        for k, leg in enumerate(legs):
            for key in ("path", "smoothed_path"):
                v = leg.get(key)
                if v is None and key == "smoothed_path":
                    continue
                try:
                    a = np.asarray(v, float)
                except (TypeError, ValueError):
                    a = np.zeros((0, 3))
                if a.ndim != 2 or a.shape[1:] != (3,) or len(a) == 0 or not np.all(np.isfinite(a)):
                    raise InputError(f"{where}: 'extra.mission.legs[{k}].{key}' must be a non-empty list of "
                                     "finite [x, y, z]")
        if legs:
            # the legs are what is exported: they must run from the result's start to its goal
            first = np.asarray(legs[0]["path"], float)[0]
            last = np.asarray(legs[-1]["path"], float)[-1]
            P = np.asarray(d["path"], float)
            if not (np.allclose(first, P[0], atol=1e-6) and np.allclose(last, P[-1], atol=1e-6)):
                raise InputError(f"{where}: the mission's legs run from {first.tolist()} to {last.tolist()}, "
                                 f"its path from {P[0].tolist()} to {P[-1].tolist()}: they do not agree")
    return d


def result_world(result: dict, world_arg=None):
    """The world a result was planned in (needed to check the thinned legs); see
    :func:`uavplan.world.fingerprint.result_world`."""
    from ..world.fingerprint import result_world as world_of

    return world_of(result, world_arg)


@dataclass
class Mission:
    """Geo-referenced mission: ``local`` (K, 3) thinned waypoints (start first), ``geo``
    (K, 3) lat, lon, AMSL alt; ``home`` lat, lon, alt of the ground below the start."""

    local: np.ndarray
    geo: np.ndarray
    home: np.ndarray
    frame: LocalFrame
    planner: str
    tolerance_m: float
    fence: object = None  # uavplan.export.fence.Fence of the zones planned around, or None
    home_z: float = 0.0  # local z of home (the ground under the start: 0 on flat ground)
    ground_note: str = ("ground assumed flat at the origin's altitude (no DEM): AMSL altitudes are "
                        "origin alt_m + local z")
    leg_speeds: np.ndarray | None = None  # (K - 1,) m/s per leg, from the trajectory (see .speeds)
    end: str = "hover"  # how the mission ends: land (at the goal), rtl, hover

    @property
    def rel_alt(self) -> np.ndarray:
        """Heights above home (frame 3, MAV_FRAME_GLOBAL_RELATIVE_ALT): local z minus the
        ground's z under the start."""
        return self.local[:, 2] - self.home_z


def build_mission(result: dict, world=None, origin=None, tolerance_m: float = DEFAULT_TOLERANCE_M) -> Mission:
    """Thin the result's smoothed path (its raw path when not smoothed) in the world it was
    planned in, with the same airspace limits, and geo-reference it."""
    from ..airspace import apply_airspace

    where = result.get("_where", "result")
    w = result_world(result, world)
    params = result.get("params") or {}
    ceiling, terrain = params.get("ceiling_m"), None
    if params.get("dem"):  # planned on a DEM: the same ground, ceiling above it
        from ..terrain import load_terrain, terrain_world

        terrain = load_terrain(params["dem"], w.origin, (w.lo[:2], w.hi[:2]))
        w = terrain_world(w, terrain, ceiling, params.get("terrain_cell_m", 10.0))
        ceiling = None
    w, _ = apply_airspace(w, {"ceiling_m": ceiling, "clearance_m": params.get("clearance_m", 0.0)},
                          params.get("no_fly"))
    if origin is None:
        origin = w.origin
        if not origin:
            raise InputError(f"{where}: the world has no geo-reference ('origin'); pass --origin LAT,LON,ALT "
                             "(origin= from Python)")
    origin = check_origin(origin, "origin")
    try:  # the path's own errors (not collision-free in this world) name the result
        pts = thin_path(w, result.get("smoothed_path") or result["path"], tolerance_m)
        legs = ((result.get("extra") or {}).get("mission") or {}).get("legs")
        if legs:  # a mission with stops: each leg thinned alone, so every stop stays a waypoint
            parts = [thin_path(w, leg.get("smoothed_path") or leg["path"], tolerance_m) for leg in legs]
            pts = np.concatenate([parts[0]] + [p[1:] for p in parts[1:]])
    except InputError as e:
        raise InputError(f"{where}: {e}") from None
    start = pts[0]
    ground = np.array([start[0], start[1], max(w.lo[2], 0.0)])
    probe = ground.copy()
    if terrain is not None:
        ground[2] = float(terrain.ground_z(start[:2])[0])
        probe[2] = ground[2]
        while probe[2] < start[2] and not w.point_free(probe):  # above the conservative ground model
            probe[2] = min(probe[2] + 0.25, start[2])
    if start[2] > probe[2] and not w.segment_free(probe, start):
        raise InputError(f"{where}: the vertical take-off from the ground to the start {start.tolist()} is blocked")
    frame = LocalFrame.from_origin(origin)
    fence = None
    if params.get("no_fly"):
        from .fence import build_fence

        fence = build_fence(params, pts, frame)
    m = Mission(pts, frame.to_geo(pts), frame.to_geo(ground[None, :])[0], frame,
                str(result.get("planner", "")), float(tolerance_m), fence, float(ground[2]))
    if terrain is not None:
        m.ground_note = f"ground from the DEM {terrain.path}: AMSL altitudes are origin alt_m + local z"
    return m


def dumps(obj) -> str:
    return json.dumps(obj, indent=2, allow_nan=False) + "\n"
