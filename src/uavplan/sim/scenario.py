"""Scenarios (``uavplan.scenario/1``, SPEC section 10): a world, a task, a vehicle, moving
obstacles and pop-up obstacles.  Loading checks everything and fails with one line naming
the file and the item."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import read_json
from ..checks import is_finite_number, json_vec3
from ..errors import InputError
from ..flight.vehicle import Vehicle, load_vehicle
from ..world import World, load_world
from ..world.model import Box, Prism, obstacle_from_dict
from .movers import Mover, mover_from_dict

SCENARIO_FORMAT = "uavplan.scenario/1"
DEFAULT_PLAN = {"method": "drrt_plus", "seed": 0, "clearance_m": 2.0}


@dataclass(frozen=True)
class Popup:
    """An obstacle that exists from ``appear_s`` on, unknown to the planner until sensed."""

    appear_s: float
    obstacle: Box | Prism

    def to_dict(self) -> dict:
        return {"appear_s": self.appear_s, "obstacle": self.obstacle.to_dict()}


@dataclass
class Scenario:
    world: World
    start: np.ndarray
    goal: np.ndarray
    vehicle: Vehicle
    movers: list[Mover] = field(default_factory=list)
    popups: list[Popup] = field(default_factory=list)
    sensor_range_m: float = 40.0
    rate_hz: float = 10.0
    #: how the static plan is made (the generator made the movers cross this plan)
    plan: dict = field(default_factory=lambda: dict(DEFAULT_PLAN))
    max_time_s: float | None = None  # None: 3 x the static plan's flight time + 60 s
    world_ref: str | None = None  # the world file as written in the scenario, if any
    vehicle_ref: str | dict | None = None
    meta: dict = field(default_factory=dict)

    def to_dict(self, embed_world: bool = False) -> dict:
        world = self.world.to_dict() if (embed_world or self.world_ref is None) else self.world_ref
        d = {"format": SCENARIO_FORMAT, "world": world, "start": self.start.tolist(),
             "goal": self.goal.tolist()}
        if self.vehicle_ref is not None and not embed_world:
            d["vehicle"] = self.vehicle_ref
        else:
            d["vehicle"] = self.vehicle.to_dict()
        d["moving_obstacles"] = [m.to_dict() for m in self.movers]
        d["popups"] = [p.to_dict() for p in self.popups]
        d["sensor_range_m"] = self.sensor_range_m
        d["rate_hz"] = self.rate_hz
        d["plan"] = dict(self.plan)
        if self.max_time_s is not None:
            d["max_time_s"] = self.max_time_s
        if self.meta:
            d["meta"] = self.meta
        return d

    def save(self, path, embed_world: bool = False) -> None:
        from .._io import write_json

        write_json(path, self.to_dict(embed_world))


def _positive(d: dict, key: str, default: float, where: str, high: float | None = None) -> float:
    v = d.get(key, default)
    if not is_finite_number(v) or v <= 0:
        raise InputError(f"{where}: {key!r} must be a positive number, got {v!r}")
    if high is not None and v > high:
        raise InputError(f"{where}: {key!r} must be <= {high}, got {v!r}")
    return float(v)


#: the fields of a scenario file (Scenario.to_dict writes them)
def _file_point(d: dict, key: str, default):
    """The scenario's ``key`` point: a list of three numbers when given, else ``default``."""
    return json_vec3(d[key], key) if key in d else default


SCENARIO_KEYS = {"format", "world", "start", "goal", "vehicle", "moving_obstacles", "popups", "sensor_range_m",
                 "rate_hz", "plan", "max_time_s", "meta"}


def scenario_from_dict(d, where: str = "scenario", base_dir: Path | None = None) -> Scenario:
    if not isinstance(d, dict):
        raise InputError(f"{where}: expected a JSON object")
    if d.get("format") != SCENARIO_FORMAT:
        raise InputError(f"{where}: 'format' must be {SCENARIO_FORMAT!r}, got {d.get('format')!r}")
    unknown = sorted(set(d) - SCENARIO_KEYS)  # a misspelt field would be silently left at its default
    if unknown:
        raise InputError(f"{where}: unknown field(s) {', '.join(unknown)}")
    w = d.get("world")
    world_ref = None
    if isinstance(w, str):
        wp = Path(w)
        if not wp.is_absolute() and base_dir is not None:
            wp = base_dir / wp
        try:
            world = load_world(wp)
        except InputError as e:
            raise InputError(f"{where}: world: {e}") from None
        world_ref = w
    elif isinstance(w, dict):
        world = World.from_dict(w, where=f"{where}: world")
    else:
        raise InputError(f"{where}: 'world' must be a world file path or a uavplan.world/1 object")
    try:
        start = world.check_endpoint(_file_point(d, "start", world.start), "start")
        goal = world.check_endpoint(_file_point(d, "goal", world.goal), "goal")
    except InputError as e:
        raise InputError(f"{where}: {e}") from None
    vref = d.get("vehicle")
    if isinstance(vref, str) and not Path(vref).is_absolute() and base_dir is not None \
            and (base_dir / vref).is_file():
        vpath = str(base_dir / vref)
    else:
        vpath = vref
    try:
        vehicle = load_vehicle(vpath)
    except InputError as e:
        raise InputError(f"{where}: vehicle: {e}") from None
    movers_raw = d.get("moving_obstacles", [])
    if not isinstance(movers_raw, list):
        raise InputError(f"{where}: 'moving_obstacles' must be a list")
    movers = [mover_from_dict(m, f"{where}: moving obstacle {i}") for i, m in enumerate(movers_raw)]
    ids = [m.id for m in movers]
    if len(set(ids)) != len(ids):
        raise InputError(f"{where}: moving obstacle ids must be unique")
    popups_raw = d.get("popups", [])
    if not isinstance(popups_raw, list):
        raise InputError(f"{where}: 'popups' must be a list")
    popups = []
    for i, p in enumerate(popups_raw):
        if not isinstance(p, dict) or "appear_s" not in p or "obstacle" not in p:
            raise InputError(f"{where}: popup {i}: needs 'appear_s' and 'obstacle'")
        a = p["appear_s"]
        if not is_finite_number(a) or a < 0:
            raise InputError(f"{where}: popup {i}: 'appear_s' must be a number >= 0, got {a!r}")
        try:
            ob = obstacle_from_dict(p["obstacle"])
        except InputError as e:
            raise InputError(f"{where}: popup {i}: {e}") from None
        popups.append(Popup(float(a), ob))
    sensor = _positive(d, "sensor_range_m", 40.0, where, 1e4)
    rate = _positive(d, "rate_hz", 10.0, where, 1000.0)
    plan = d.get("plan", DEFAULT_PLAN)
    if not isinstance(plan, dict):
        raise InputError(f"{where}: 'plan' must be an object of planner options")
    plan = {**DEFAULT_PLAN, **plan}
    max_time = d.get("max_time_s")
    if max_time is not None:
        max_time = _positive(d, "max_time_s", 1.0, where, 1e6)
    meta = d.get("meta") if isinstance(d.get("meta"), dict) else {}
    return Scenario(world, start, goal, vehicle, movers, popups, sensor, rate, plan, max_time,
                    world_ref, vref, meta)


def load_scenario(path) -> Scenario:
    """Read a ``uavplan.scenario/1`` file (a world path in it is relative to the file)."""
    path = Path(path)
    d = read_json(path)
    return scenario_from_dict(d, where=str(path), base_dir=path.parent)
