"""Fleet files (``uavplan.fleet/1``) and plan files (``uavplan.plans/1``), SPEC section 11.

Every problem with a file is one :class:`InputError` naming the file and the field, so the
command line prints one line and exits 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import read_json
from ..checks import is_finite_number
from ..checks import json_vec3 as _point  # the one check of a point in a file
from ..errors import InputError
from ..world import World, load_world
from ..world.model import MAX_COORD

#: the latest time (s of the common clock) a mission or a plan may name: 1e10 s (317 years)
#: keeps float steps under 2 us, far below the trajectories' 0.1 s samples
MAX_CLOCK_S = 1e10

FLEET_FORMAT = "uavplan.fleet/1"
PLANS_FORMAT = "uavplan.plans/1"


@dataclass(frozen=True)
class Separation:
    """Two drones conflict when BOTH distances are below these minima at the same instant."""

    horizontal_m: float = 30.0
    vertical_m: float = 15.0

    def __post_init__(self):
        for name in ("horizontal_m", "vertical_m"):
            v = getattr(self, name)
            if not is_finite_number(v) or v <= 0:
                raise InputError(f"separation {name} must be a positive number, got {v!r}")
            if v > 1e5:  # 100 km: every pair of a city's drones would conflict
                raise InputError(f"separation {name} must be at most 1e5 m, got {v!r}")

    def to_dict(self) -> dict:
        return {"horizontal_m": float(self.horizontal_m), "vertical_m": float(self.vertical_m)}


@dataclass
class Mission:
    """One flight request: fly start -> (via ...) -> goal, departing no earlier than
    ``earliest_s`` and arriving no later than ``latest_s`` (seconds of the common clock)."""

    id: str
    start: np.ndarray
    goal: np.ndarray
    earliest_s: float = 0.0
    latest_s: float = 3600.0
    via: list = field(default_factory=list)
    vehicle: str | None = None

    def to_dict(self) -> dict:
        d = {"id": self.id, "start": np.round(self.start, 3).tolist(), "goal": np.round(self.goal, 3).tolist(),
             "earliest_s": self.earliest_s, "latest_s": self.latest_s}
        if self.via:
            d["via"] = [np.round(v, 3).tolist() for v in self.via]
        if self.vehicle is not None:
            d["vehicle"] = self.vehicle
        return d


@dataclass
class Fleet:
    world: World
    missions: list
    separation: Separation = field(default_factory=Separation)
    world_ref: str | None = None  # the path the file names, kept when writing plans

    def to_dict(self) -> dict:
        return {"format": FLEET_FORMAT, "world": self.world_ref if self.world_ref else self.world.to_dict(),
                "separation": self.separation.to_dict(), "missions": [m.to_dict() for m in self.missions]}

    def save(self, path) -> None:
        from .._io import write_json

        write_json(path, self.to_dict())


# ---------------------------------------------------------------------------- parsing
def _read_json(path) -> dict:
    return read_json(path, object_required=True)


def _number(v, what: str) -> float:
    if not is_finite_number(v):
        raise InputError(f"{what} must be a finite number, got {v!r}")
    return float(v)


def separation_from(d, where: str) -> Separation:
    if d is None:
        return Separation()
    if not isinstance(d, dict) or set(d) - {"horizontal_m", "vertical_m"}:
        raise InputError(f"{where}: 'separation' must be {{\"horizontal_m\": H, \"vertical_m\": V}}")
    try:
        return Separation(d.get("horizontal_m", 30.0), d.get("vertical_m", 15.0))
    except InputError as e:
        raise InputError(f"{where}: {e}") from None


def resolve_world(w, where: str, base_dir: Path | None) -> tuple[World, str | None]:
    """A world given as a path (relative to the current folder, else to the file's folder)
    or as an embedded ``uavplan.world/1`` object."""
    if isinstance(w, str):
        p = Path(w)
        if not p.exists() and base_dir is not None and (base_dir / p).exists():
            p = base_dir / p
        if not p.exists():
            raise InputError(f"{where}: world file {w!r} not found")
        return load_world(p), str(w)
    if isinstance(w, dict):
        return World.from_dict(w, where=f"{where}: world"), None
    raise InputError(f"{where}: 'world' must be a world file path or a world object")


def missions_from(items, where: str) -> list:
    if not isinstance(items, list) or not items:
        raise InputError(f"{where}: 'missions' must be a non-empty list")
    out, seen = [], {}  # id -> (given in the file, first index)
    known = {"id", "start", "goal", "via", "earliest_s", "latest_s", "vehicle"}
    for k, m in enumerate(items):
        w = f"{where}: missions[{k}]"
        if not isinstance(m, dict):
            raise InputError(f"{w} must be an object")
        unknown = sorted(set(m) - known)
        if unknown:
            raise InputError(f"{w}: unknown field(s) {', '.join(unknown)}")
        mid = m.get("id", f"m{k}")
        if not isinstance(mid, str) or not mid:
            raise InputError(f"{w}: 'id' must be a non-empty string")
        if mid in seen:
            named, first = seen[mid]
            raise InputError(f"{w}: " + (f"duplicate id {mid!r}" if "id" in m else
                                         f"its id by default, {mid!r}, is taken") + f" (missions[{first}]"
                             + ("" if named else ", by default") + ")")
        seen[mid] = ("id" in m, k)
        for req in ("start", "goal"):
            if req not in m:
                raise InputError(f"{w}: missing '{req}'")
        via = m.get("via", [])
        if not isinstance(via, list):
            raise InputError(f"{w}: 'via' must be a list of [x, y, z] points")
        e = _number(m.get("earliest_s", 0.0), f"{w}: earliest_s")
        lt = _number(m.get("latest_s", 3600.0), f"{w}: latest_s")
        if e < 0 or lt <= e:
            raise InputError(f"{w}: need 0 <= earliest_s < latest_s, got {e} and {lt}")
        veh = m.get("vehicle")
        if veh is not None and not isinstance(veh, str):
            raise InputError(f"{w}: 'vehicle' must be a vehicle file or built-in name")
        out.append(Mission(mid, _point(m["start"], f"{w}: start"), _point(m["goal"], f"{w}: goal"), e, lt,
                           [_point(v, f"{w}: via[{j}]") for j, v in enumerate(via)], veh))
    return out


def fleet_from_dict(d: dict, where: str = "fleet", base_dir: Path | None = None) -> Fleet:
    if not isinstance(d, dict):
        raise InputError(f"{where}: a fleet must be a JSON object")
    if d.get("format") != FLEET_FORMAT:
        raise InputError(f"{where}: 'format' must be {FLEET_FORMAT!r}, got {d.get('format')!r}")
    unknown = sorted(set(d) - {"format", "world", "separation", "missions", "meta"})
    if unknown:
        raise InputError(f"{where}: unknown field(s) {', '.join(unknown)}")
    if "world" not in d:
        raise InputError(f"{where}: missing 'world'")
    world, ref = resolve_world(d["world"], where, base_dir)
    sep = separation_from(d.get("separation"), where)
    missions = missions_from(d.get("missions"), where)
    for m in missions:
        for what, p in (("start", m.start), ("goal", m.goal)):
            if not world.in_bounds(p):
                raise InputError(f"{where}: mission {m.id}: {what} {p.tolist()} is outside the world bounds")
    return Fleet(world, missions, sep, ref)


def load_fleet(path) -> Fleet:
    """Read a ``uavplan.fleet/1`` file; any problem is one InputError."""
    return fleet_from_dict(_read_json(path), str(path), Path(path).parent)


# ---------------------------------------------------------------------------- plans
@dataclass
class Plan:
    """One drone's intent: in the airspace from t[0] to t[-1], linear between samples."""

    id: str
    depart_s: float
    t: np.ndarray  # (K,) seconds of the common clock, strictly increasing
    p: np.ndarray  # (K, 3)
    extra: dict = field(default_factory=dict)  # route, layer, speed factor, delay

    def to_dict(self) -> dict:
        d = {"id": self.id, "depart_s": round(float(self.depart_s), 6),
             # positions unrounded: a route wrapped tight round a corner stays free in the file
             # too (check_obstacles reads it exactly; 0.1 mm of rounding could enter the corner)
             "samples": {"t": np.round(self.t, 6).tolist(), "p": np.asarray(self.p, float).tolist()}}
        d.update(self.extra)
        return d


def plan_from_dict(d, where: str) -> Plan:
    if not isinstance(d, dict) or not isinstance(d.get("id"), str) or not isinstance(d.get("samples"), dict):
        raise InputError(f"{where} must be an object with 'id' and 'samples'")
    s = d["samples"]
    try:
        t = np.asarray(s.get("t"), dtype=float)
        p = np.asarray(s.get("p"), dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: samples 't' and 'p' must be numbers") from None
    if t.ndim != 1 or len(t) < 2 or p.shape != (len(t), 3):
        raise InputError(f"{where}: samples need >= 2 times 't' and as many [x, y, z] points 'p'")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
        raise InputError(f"{where}: samples must be finite")
    # the limits of the rest of the product: coordinates as a world's (MAX_COORD), times as a
    # mission's clock (a 1e300 m sample was exported as a waypoint round the Earth)
    if np.abs(p).max() > MAX_COORD or np.abs(t).max() > MAX_CLOCK_S:
        raise InputError(f"{where}: samples must lie within {MAX_COORD:g} m and {MAX_CLOCK_S:g} s")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"{where}: sample times must increase strictly")
    depart = _number(d.get("depart_s", float(t[0])), f"{where}: depart_s")
    extra = {k: v for k, v in d.items() if k not in ("id", "depart_s", "samples")}
    return Plan(d["id"], depart, t, p, extra)


@dataclass
class PlansFile:
    world_ref: object  # path string, world dict or None
    separation: Separation
    plans: list
    unplanned: list
    metrics: dict

    def to_dict(self) -> dict:
        return {"format": PLANS_FORMAT, "world": self.world_ref, "separation": self.separation.to_dict(),
                "plans": [p.to_dict() for p in self.plans], "unplanned": list(self.unplanned),
                "metrics": self.metrics}

    def world(self, base_dir: Path | None = None) -> World:
        if self.world_ref is None:
            raise InputError("the plans file names no world")
        return resolve_world(self.world_ref, "plans", base_dir)[0]


def plans_from_dict(d, where: str = "plans") -> PlansFile:
    if not isinstance(d, dict) or d.get("format") != PLANS_FORMAT:
        raise InputError(f"{where}: 'format' must be {PLANS_FORMAT!r}")
    items = d.get("plans")
    if not isinstance(items, list):
        raise InputError(f"{where}: 'plans' must be a list")
    plans = [plan_from_dict(x, f"{where}: plans[{k}]") for k, x in enumerate(items)]
    ids = [p.id for p in plans]
    if len(set(ids)) != len(ids):
        raise InputError(f"{where}: duplicate plan ids")
    un = d.get("unplanned", [])
    if not isinstance(un, list):
        raise InputError(f"{where}: 'unplanned' must be a list")
    return PlansFile(d.get("world"), separation_from(d.get("separation"), where), plans, un,
                     d.get("metrics") if isinstance(d.get("metrics"), dict) else {})


def load_plans(path) -> PlansFile:
    return plans_from_dict(_read_json(path), str(path))
