"""The vehicle: the limits a trajectory must respect and the figures energy needs.

A vehicle file (``uavplan.vehicle/1``, JSON) may name a built-in as its ``base`` and give only
the fields that differ; every missing field comes from that base (default ``matrice100``).

Sources of the built-in figures
-------------------------------
``matrice100`` (the default, SPEC section 7): DJI Matrice 100 as flown in the CMU energy-risk
study (Rodrigues et al., "In-flight positional and energy use data set of a DJI Matrice 100
quadcopter for small package delivery", Sci. Data 8, 155, 2021): 3.71 kg with its TB48D battery
and mounts; TB48D: 5700 mAh at 22.8 V = 129.96 Wh (DJI specification sheet).  DJI gives 17 m/s
(GPS mode) as the top airspeed; the operational speed, climb, descent, acceleration and jerk
limits are SPEC section 7's conservative defaults (10, 2.5, 1.5 m/s, 2.5 m/s^2, 5 m/s^3), well
inside what the airframe can do, so that a tracking controller has margin.  Rotor-tip-to-tip
span 0.65 m (DJI: 650 mm wheelbase) gives the 0.5 m body radius used for clearance.

``iris_plus``: 3DR IRIS+ as in Liu et al. 2017 (ICUAS, the source of the power model's IRIS+
fit): 1.282 kg with its 5100 mAh 3S LiPo (11.1 V, 56.6 Wh, 3DR specification); limits as above
with a 15 m/s top airspeed; 0.28 m body radius (550 mm motor-to-motor).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from ..checks import is_finite_number
from ..errors import InputError

VEHICLE_FORMAT = "uavplan.vehicle/1"


@dataclass(frozen=True)
class Vehicle:
    """Limits and figures of one vehicle (SI units; speeds in m/s)."""

    name: str = "matrice100"
    mass_kg: float = 3.71  # airframe with battery
    payload_kg: float = 0.0
    max_speed_ms: float = 10.0  # horizontal ground speed
    max_airspeed_ms: float = 17.0  # air-relative speed (matters in wind)
    max_climb_ms: float = 2.5
    max_descent_ms: float = 1.5
    max_accel_ms2: float = 2.5  # norm of the acceleration vector, turns included
    max_jerk_ms3: float = 5.0  # norm of the jerk vector
    battery_wh: float = 129.96
    reserve_fraction: float = 0.2
    radius_m: float = 0.5  # body radius for clearance / collision accounting
    energy_model: str = "liu2017_m100"
    energy_params: dict = field(default_factory=dict)  # overrides of the model's coefficients

    @property
    def total_mass_kg(self) -> float:
        return self.mass_kg + self.payload_kg

    @property
    def usable_wh(self) -> float:
        """Energy available before the reserve: battery_wh * (1 - reserve_fraction)."""
        return self.battery_wh * (1.0 - self.reserve_fraction)

    def to_dict(self) -> dict:
        d = asdict(self)
        return {"format": VEHICLE_FORMAT, **d}

    def save(self, path) -> None:
        from .._io import write_json

        write_json(path, self.to_dict(), indent=1)


_POSITIVE = ("mass_kg", "max_speed_ms", "max_airspeed_ms", "max_climb_ms", "max_descent_ms",
             "max_accel_ms2", "max_jerk_ms3", "battery_wh")
_NON_NEGATIVE = ("payload_kg", "radius_m")
#: the accepted range of each figure: wide enough for any multirotor, narrow enough that
#: the trajectory and the energy stay finite numbers (a 1e300 kg vehicle's energy is NaN,
#: a 1e-300 m/s limit divides by zero); a jerk of 1e9 m/s^3 is "no jerk limit" (tests, bench_trajectory)
_RANGE = {"mass_kg": (1e-3, 1e4), "payload_kg": (0.0, 1e4), "max_speed_ms": (0.1, 150.0),
          "max_airspeed_ms": (0.1, 150.0), "max_climb_ms": (0.1, 100.0), "max_descent_ms": (0.1, 100.0),
          "max_accel_ms2": (0.1, 200.0), "max_jerk_ms3": (0.1, 1e9), "battery_wh": (1e-3, 1e6),
          "radius_m": (0.0, 100.0)}

BUILTINS: dict[str, Vehicle] = {
    "matrice100": Vehicle(),
    "iris_plus": Vehicle(name="iris_plus", mass_kg=1.282, max_airspeed_ms=15.0, battery_wh=56.61,
                         radius_m=0.28, energy_model="liu2017_iris"),
}
DEFAULT_VEHICLE = "matrice100"


def _check(v: Vehicle, where: str) -> Vehicle:
    for name in _POSITIVE + _NON_NEGATIVE:
        x = getattr(v, name)
        if not is_finite_number(x):
            raise InputError(f"{where}: {name} must be a finite number, got {x!r}")
        if name in _POSITIVE and x <= 0:
            raise InputError(f"{where}: {name} must be > 0, got {x!r}")
        if name in _NON_NEGATIVE and x < 0:
            raise InputError(f"{where}: {name} must be >= 0, got {x!r}")
        lo, hi = _RANGE[name]
        if not lo <= x <= hi:
            raise InputError(f"{where}: {name} must be in [{lo:g}, {hi:g}], got {x!r}")
    # in still air the airspeed is the ground speed: the fastest the other limits allow (full
    # horizontal speed on a climbing or descending leg) must be within the airspeed limit,
    # which the trajectory applies only as a cap in wind
    fastest = math.hypot(v.max_speed_ms, max(v.max_climb_ms, v.max_descent_ms))
    if v.max_airspeed_ms < fastest:
        raise InputError(f"{where}: max_airspeed_ms {v.max_airspeed_ms:g} is below the still-air speed the other "
                         f"limits allow ({fastest:.3g} m/s: max_speed_ms {v.max_speed_ms:g} with climb "
                         f"{v.max_climb_ms:g} / descent {v.max_descent_ms:g}); lower those or raise max_airspeed_ms")
    r = v.reserve_fraction
    if isinstance(r, bool) or not isinstance(r, (int, float)) or not (0.0 <= r < 1.0):
        raise InputError(f"{where}: reserve_fraction must be in [0, 1), got {r!r}")
    if not isinstance(v.energy_model, str) or not v.energy_model:
        raise InputError(f"{where}: energy_model must be a model name, got {v.energy_model!r}")
    if not isinstance(v.energy_params, dict):
        raise InputError(f"{where}: energy_params must be an object, got {v.energy_params!r}")
    # checked once: the instance is frozen, so a flight's layers (route_energy -> fly ->
    # time_parametrize) need not check it again
    object.__setattr__(v, "_checked", True)
    return v


def vehicle_from_dict(d: dict, where: str = "vehicle") -> Vehicle:
    """A vehicle from a ``uavplan.vehicle/1`` object: ``base`` (a built-in) plus overrides."""
    if not isinstance(d, dict):
        raise InputError(f"{where}: a vehicle must be a JSON object")
    fmt = d.get("format", VEHICLE_FORMAT)
    if fmt != VEHICLE_FORMAT:
        raise InputError(f"{where}: format must be {VEHICLE_FORMAT!r}, got {fmt!r}")
    base_name = d.get("base", DEFAULT_VEHICLE)
    if base_name not in BUILTINS:
        raise InputError(f"{where}: unknown base vehicle {base_name!r} (built-ins: {', '.join(BUILTINS)})")
    known = {f.name for f in fields(Vehicle)}
    unknown = sorted(set(d) - known - {"format", "base"})
    if unknown:
        raise InputError(f"{where}: unknown field(s) {', '.join(unknown)}")
    over = {k: v for k, v in d.items() if k in known}
    if "name" not in over:
        over["name"] = base_name if where == "vehicle" else Path(where).stem
    return _check(replace(BUILTINS[base_name], **over), where)


def load_vehicle(spec=None) -> Vehicle:
    """``None`` (the default vehicle), a built-in name, a Vehicle, a dict, or a JSON file path."""
    if spec is None:
        return BUILTINS[DEFAULT_VEHICLE]
    if isinstance(spec, Vehicle):
        return spec if vars(spec).get("_checked") else _check(spec, spec.name)
    if isinstance(spec, dict):
        return vehicle_from_dict(spec)
    s = str(spec)
    if s in BUILTINS:
        return BUILTINS[s]
    p = Path(s)
    if not p.is_file():
        raise InputError(f"{s}: no such vehicle file or built-in vehicle (built-ins: {', '.join(BUILTINS)})")
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as e:
        raise InputError(f"{s}: not a vehicle JSON file ({type(e).__name__})") from None
    return vehicle_from_dict(d, where=s)
