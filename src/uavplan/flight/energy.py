"""Power models of multirotors, energy along paths and trajectories, and energy as a cost.

Power is a function of the AIR-relative velocity (``v_air = v_ground - wind``, split into
its horizontal speed ``vh`` and its vertical speed ``vz``, climb positive) and of the
weight; energy is its integral over time.  The models are quasi-steady: each instant is
flown as if in steady flight at that velocity (accelerations are not charged), as in the
sources.  Built-in models (``Vehicle.energy_model``; ``Vehicle.energy_params`` overrides
coefficients by name):

``liu2017_iris`` and ``liu2017_m100`` - Z. Liu, R. Sengupta, A. Kurzhanskiy, "A power
consumption model for multi-rotor small unmanned aircraft systems", ICUAS 2017,
doi:10.1109/ICUAS.2017.7991310.  Thrust from weight, a lift-like term and drag,
``T = sqrt((W - c5 (vh cos a)^2)^2 + (c4 vh^2)^2)``, and power as induced (with climb),
profile and parasite parts::

    P = k1 T (vz/2 + sqrt((vz/2)^2 + T / k2^2)) + c2 T^1.5 + c3 (vh cos a)^2 T^0.5 + c4 vh^3

``a`` is the angle of attack of the rotor disc, here the steady tilt that balances drag
(``tan a = c4 vh^2 / (W - c5 (vh cos a)^2)``, solved by fixed-point iteration).
IRIS+ fit of the paper: k1 = 0.8554, k2 = 0.3051, c2 = 0.3177, c3 = 0, c4 = 0.0296,
c5 = 0.0279.  DJI Matrice 100 refit of the CMU energy-risk study (A. Choudhry, B. Moon,
J. Patrikar, C. Samaras, S. Scherer, "CVaR-based flight energy risk assessment for
multirotor UAVs using a deep energy model", ICRA 2021; coefficients published in
github.com/castacks/cvar-energy-risk-deep-model): k1 = 0.99545857, k2 = 100,
c2 = 2.06852797, c3 = 0, c4 = 0.02745631, c5 = 0.01473469, fitted on the M100 at
3.71 kg (g = 9.81).

``zeng2019`` - Y. Zeng, J. Xu, R. Zhang, "Energy minimization for wireless communication
with rotary-wing UAV", IEEE Trans. Wireless Commun. 18(4), 2019, eq. (12) with the
parameters of its Table I (a 20 N rotary-wing UAV): blade profile P0 = 79.86 W, induced
Pi = 88.63 W, tip speed U_tip = 120 m/s, mean induced velocity in hover v0 = 4.03 m/s,
fuselage drag ratio d0 = 0.6, air density 1.225 kg/m^3, rotor solidity 0.05, disc area
0.503 m^2::

    P = P0 (1 + 3 V^2 / U_tip^2) + Pi (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))^0.5
        + 0.5 d0 rho s A V^3 + W vz

A momentum-theory (blade-element) model of another kind than Liu's regression.  The
paper's model is for level flight; the climb term ``W vz`` (rate of potential energy, the
usual 3D extension) is added here, and the total is floored at zero.  For another weight
than the 20 N of the table, induced power and v0 scale as momentum theory says,
``Pi ~ W^1.5`` and ``v0 ~ W^0.5``.

See ``docs/energy.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..checks import is_finite_number
from ..errors import InputError
from .wind import CALM, Wind, parse_wind

G = 9.81
LIU, ZENG = 0, 1
_LIU_KEYS = ("k1", "k2", "c2", "c3", "c4", "c5")
_ZENG_KEYS = ("P0", "Pi", "U_tip", "v0", "d0", "rho", "s", "A", "W_ref")
_TILT_ITERS = 100  # cap of the tilt's fixed-point iteration (stops at 1e-12 rad; a few steps at cruise)


@dataclass(frozen=True)
class PowerModel:
    """A named power model with its coefficients (see the module docstring for sources)."""

    name: str
    kind: str  # "liu2017" or "zeng2019"
    coef: dict
    citation: str

    @property
    def _kind_id(self) -> int:
        return LIU if self.kind == "liu2017" else ZENG

    @property
    def _vector(self) -> np.ndarray:
        keys = _LIU_KEYS if self.kind == "liu2017" else _ZENG_KEYS
        return np.array([float(self.coef[k]) for k in keys])

    def with_params(self, overrides: dict) -> "PowerModel":
        if not overrides:
            return self
        bad = sorted(set(overrides) - set(self.coef))
        if bad:
            raise InputError(f"energy_params: unknown coefficient(s) {', '.join(bad)} of {self.name} "
                             f"(valid: {', '.join(self.coef)})")
        for k, v in overrides.items():
            if not is_finite_number(v):
                raise InputError(f"energy_params: {k} must be a finite number, got {v!r}")
        return PowerModel(self.name, self.kind, {**self.coef, **overrides}, self.citation)

    def power(self, vh, vz, mass_kg: float) -> np.ndarray:
        """Electrical power (W) at horizontal airspeed ``vh`` and vertical speed ``vz``
        (arrays of one shape, m/s) for a vehicle of ``mass_kg``."""
        vh = np.asarray(vh, float)
        vz = np.asarray(vz, float)
        shape = np.broadcast(vh, vz).shape
        vh, vz = (np.broadcast_to(a, shape).ravel().copy() for a in (vh, vz))
        return power_array(self._kind_id, self._vector, vh, vz, mass_kg * G).reshape(shape)

    def power_air(self, v_air, mass_kg: float) -> np.ndarray:
        """Power (W) at air-relative velocities ``v_air`` (K, 3)."""
        v = np.asarray(v_air, float).reshape(-1, 3)
        return self.power(np.hypot(v[:, 0], v[:, 1]), v[:, 2], mass_kg)


_LIU_CIT = ("Liu, Sengupta, Kurzhanskiy, 'A power consumption model for multi-rotor small unmanned "
            "aircraft systems', ICUAS 2017")
MODELS: dict[str, PowerModel] = {
    "liu2017_iris": PowerModel("liu2017_iris", "liu2017",
                               {"k1": 0.8554, "k2": 0.3051, "c2": 0.3177, "c3": 0.0, "c4": 0.0296,
                                "c5": 0.0279}, _LIU_CIT + ", IRIS+ fit"),
    "liu2017_m100": PowerModel("liu2017_m100", "liu2017",
                               {"k1": 0.99545857, "k2": 100.0, "c2": 2.06852797, "c3": 0.0,
                                "c4": 0.02745631, "c5": 0.01473469},
                               _LIU_CIT + "; DJI Matrice 100 refit of Choudhry et al., ICRA 2021 "
                               "(castacks/cvar-energy-risk-deep-model)"),
    "zeng2019": PowerModel("zeng2019", "zeng2019",
                           {"P0": 79.86, "Pi": 88.63, "U_tip": 120.0, "v0": 4.03, "d0": 0.6, "rho": 1.225,
                            "s": 0.05, "A": 0.503, "W_ref": 20.0},
                           "Zeng, Xu, Zhang, 'Energy minimization for wireless communication with "
                           "rotary-wing UAV', IEEE TWC 2019, Table I"),
}


def get_model(name: str) -> PowerModel:
    if name not in MODELS:
        raise InputError(f"unknown energy model {name!r} (built-ins: {', '.join(MODELS)})")
    return MODELS[name]


def model_for(vehicle) -> PowerModel:
    """The vehicle's power model with its ``energy_params`` overrides applied."""
    return get_model(vehicle.energy_model).with_params(vehicle.energy_params)


# ---------------------------------------------------------------------------- kernels


@njit(cache=True)
def power_one(kind, c, vh, vz, weight):
    """Power (W) of model ``kind`` with coefficient vector ``c`` (see ``_LIU_KEYS`` /
    ``_ZENG_KEYS``) at horizontal airspeed vh, vertical speed vz and weight (N)."""
    if kind == LIU:
        k1, k2, c2, c3, c4, c5 = c[0], c[1], c[2], c[3], c[4], c[5]
        drag = c4 * vh * vh
        a = 0.0
        lz = weight
        vc = vh
        for _ in range(_TILT_ITERS):
            vc = vh * math.cos(a)
            lz = weight - c5 * vc * vc
            a_new = math.atan2(drag, lz)
            if abs(a_new - a) < 1e-12:
                a = a_new
                break
            a = a_new
        vc = vh * math.cos(a)
        lz = weight - c5 * vc * vc
        t = math.sqrt(lz * lz + drag * drag)
        half = 0.5 * vz
        p = (k1 * t * (half + math.sqrt(half * half + t / (k2 * k2))) + c2 * t ** 1.5
             + c3 * vc * vc * math.sqrt(t) + c4 * vh * vh * vh)
        return p
    p0, pi, ut, v0, d0, rho, s, area, wref = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8]
    r = weight / wref
    pi = pi * r ** 1.5
    v0 = v0 * math.sqrt(r)
    v2 = vh * vh
    q = math.sqrt(1.0 + v2 * v2 / (4.0 * v0 ** 4)) - v2 / (2.0 * v0 * v0)
    p = (p0 * (1.0 + 3.0 * v2 / (ut * ut)) + pi * math.sqrt(max(q, 0.0)) + 0.5 * d0 * rho * s * area * v2 * vh
         + weight * vz)
    return max(p, 0.0)


@njit(cache=True)
def power_array(kind, c, vh, vz, weight):
    out = np.empty(vh.shape[0])
    for i in range(vh.shape[0]):
        out[i] = power_one(kind, c, vh[i], vz[i], weight)
    return out


@njit(cache=True)
def _cruise_energy(kind, c, weight, lim, u, w, out_speed, out_epm):
    """For unit directions u (K,3) in wind w (K,3): the cruise ground speed (the largest
    within the horizontal, climb, descent and airspeed limits ``lim``) and the energy per
    metre (J/m) at that speed; inf where the airspeed limit cannot be met."""
    vmax, vup, vdown, vair = lim[0], lim[1], lim[2], lim[3]
    for i in range(u.shape[0]):
        ux, uy, uz = u[i, 0], u[i, 1], u[i, 2]
        wx, wy, wz = w[i, 0], w[i, 1], w[i, 2]
        uh = math.sqrt(ux * ux + uy * uy)
        s = np.inf
        if uh > 1e-12:
            s = vmax / uh
        if uz > 1e-12:
            s = min(s, vup / uz)
        elif uz < -1e-12:
            s = min(s, vdown / -uz)
        b = ux * wx + uy * wy + uz * wz
        disc = b * b - (wx * wx + wy * wy + wz * wz) + vair * vair
        if disc < 0.0 or b + math.sqrt(disc) <= 0.0:
            out_speed[i] = 0.0
            out_epm[i] = np.inf
            continue
        s = min(s, b + math.sqrt(disc))
        ax, ay, az = s * ux - wx, s * uy - wy, s * uz - wz
        p = power_one(kind, c, math.sqrt(ax * ax + ay * ay), az, weight)
        out_speed[i] = s
        out_epm[i] = p / s


def warmup():
    """Compile the kernels (the planners' warm-ups call this when they use energy)."""
    u = np.array([[1.0, 0.0, 0.0]])
    for name in ("liu2017_m100", "zeng2019"):
        m = MODELS[name]
        m.power(np.zeros(1), np.zeros(1), 1.0)
        _cruise_energy(m._kind_id, m._vector, 10.0, np.array([10.0, 2.5, 1.5, 17.0]), u, np.zeros((1, 3)),
                       np.empty(1), np.empty(1))


# ---------------------------------------------------------------------------- speeds


def _limits(vehicle) -> np.ndarray:
    return np.array([vehicle.max_speed_ms, vehicle.max_climb_ms, vehicle.max_descent_ms, vehicle.max_airspeed_ms],
                    float)


def airspeed_cap(u, w, max_airspeed: float) -> np.ndarray:
    """Largest ground speed s along unit tangents u (K,3) with |s u - w| <= max_airspeed
    (the larger root of s^2 - 2 s u.w + |w|^2 - va^2 = 0); 0 where no s > 0 qualifies."""
    u = np.asarray(u, float).reshape(-1, 3)
    w = np.asarray(w, float).reshape(-1, 3)
    b = np.einsum("ij,ij->i", u, w)
    disc = b * b - np.einsum("ij,ij->i", w, w) + max_airspeed ** 2
    s = b + np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0) & (s > 0), s, 0.0)


def speed_cap(vehicle, wind):
    """The ``speed_cap`` callable of ``time_parametrize``: the airspeed limit in wind as a
    bound on the ground speed, ``(points (K,3), unit_tangents (K,3)) -> (K,)``."""
    wind = parse_wind(wind)
    va = float(vehicle.max_airspeed_ms)

    def cap(points, tangents):
        return airspeed_cap(tangents, wind.at(np.asarray(points, float).reshape(-1, 3)), va)

    cap.height_only = True  # a Wind varies with the height alone (time_parametrize's speed_cap)
    return cap


def check_wind(vehicle, wind, z_top: float) -> None:
    """InputError when the wind below ``z_top`` is as fast as the vehicle's airspeed limit
    (it could not hold its track in some direction)."""
    wind = parse_wind(wind)
    w = wind.max_speed(z_top)
    if w >= vehicle.max_airspeed_ms:
        raise InputError(f"wind {w:.3g} m/s at {z_top:g} m is not below the vehicle's max airspeed "
                         f"{vehicle.max_airspeed_ms:g} m/s")


def cruise(vehicle, wind, dirs, points):
    """Cruise ground speed (K,) and energy per metre (K,, J/m) along unit ``dirs`` (K,3)
    at ``points`` (K,3)."""
    m = model_for(vehicle)
    u = np.ascontiguousarray(np.asarray(dirs, float).reshape(-1, 3))
    w = np.ascontiguousarray(parse_wind(wind).at(np.asarray(points, float).reshape(-1, 3)))
    s, e = np.empty(len(u)), np.empty(len(u))
    _cruise_energy(m._kind_id, m._vector, vehicle.total_mass_kg * G, _limits(vehicle), u, w, s, e)
    return s, e


# ---------------------------------------------------------------------------- energy


#: the keys of :func:`energy_metrics`
ENERGY_METRICS = ("energy_wh", "energy_wh_per_km", "peak_power_w", "battery_used_fraction")


def energy_metrics(energy_j: float, length_m: float, peak_w: float, vehicle) -> dict:
    """The SPEC section 7 energy metrics from an energy (J), a ground length and a peak power."""
    wh = energy_j / 3600.0
    return {
        "energy_wh": wh,
        "energy_wh_per_km": wh / (length_m / 1000.0) if length_m > 0 else 0.0,
        "peak_power_w": float(peak_w),
        "battery_used_fraction": wh / vehicle.battery_wh,
    }


def path_energy(path, vehicle=None, wind=None) -> dict:
    """Energy of flying a polyline segment by segment at the cruise speed (no
    acceleration phases: the cost the planners minimise).  Adds ``flight_time_s``."""
    from .vehicle import load_vehicle

    vehicle = load_vehicle(vehicle)
    p = np.asarray(path, float).reshape(-1, 3)
    d = np.diff(p, axis=0)
    L = np.linalg.norm(d, axis=1)
    keep = L > 0
    d, L, mid = d[keep], L[keep], 0.5 * (p[:-1] + p[1:])[keep]
    if len(L) == 0:
        return {**energy_metrics(0.0, 0.0, 0.0, vehicle), "flight_time_s": 0.0}
    s, e = cruise(vehicle, wind, d / L[:, None], mid)
    if not np.all(np.isfinite(e)):
        raise InputError("wind: the vehicle cannot hold its track against this wind (airspeed limit)")
    E = float(np.sum(e * L))
    peak = float(np.max(e * s))
    return {**energy_metrics(E, float(L.sum()), peak, vehicle), "flight_time_s": float(np.sum(L / s))}


def power_along(t, p, v, vehicle, wind=None) -> np.ndarray:
    """Power (W) at trajectory samples: positions p (N,3), ground velocities v (N,3);
    ``wind``: a Wind, its text, or anything with ``at(points) -> (K,3)``."""
    if wind is not None and not hasattr(wind, "at"):
        wind = parse_wind(wind)
    va = np.asarray(v, float)
    if wind is not None:
        va = va - np.asarray(wind.at(np.asarray(p, float)), float).reshape(-1, 3)
    return model_for(vehicle).power_air(va, vehicle.total_mass_kg)


def trajectory_energy(traj, vehicle=None, wind=None) -> dict:
    """Energy metrics of a trajectory (``t``, ``p``, ``v`` arrays): the trapezoidal
    integral of the power at its samples.  ``vehicle``/``wind`` default to the
    trajectory's own.  Returns energy_wh, energy_wh_per_km, peak_power_w,
    battery_used_fraction (and ``power_w``, the samples, under key ``_power``)."""
    vehicle = vehicle if vehicle is not None else getattr(traj, "vehicle", None)
    if vehicle is None:
        from .vehicle import load_vehicle

        vehicle = load_vehicle(None)
    if wind is None:
        wind = getattr(traj, "wind", None)
    t = np.asarray(traj.t, float)
    p = np.asarray(traj.p, float)
    P = power_along(t, p, traj.v, vehicle, wind)
    E = float(np.sum(0.5 * (P[1:] + P[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
    L = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0
    return energy_metrics(E, L, float(P.max()) if len(P) else 0.0, vehicle)


def battery_check(energy_wh: float, vehicle) -> tuple[bool, str]:
    """(fits, message): the mission fits when energy_wh <= battery_wh (1 - reserve)."""
    need = energy_wh / (1.0 - vehicle.reserve_fraction)
    r = 100.0 * vehicle.reserve_fraction
    msg = f"needs {need:.0f} Wh with {r:g} % reserve, battery {vehicle.battery_wh:.0f} Wh"
    return need <= vehicle.battery_wh, msg


# ---------------------------------------------------------------------------- planner cost


class EnergyCost:
    """Energy as a planning cost: what the planners are given (they know nothing else of
    the physics).  ``energy_per_metre(dirs, z)`` is the energy (J/m) of flying unit
    directions (K,3) at heights z (K,) at the cruise speed in the wind; ``varies_with_z``
    tells whether it depends on z (a power-law wind) at all."""

    def __init__(self, vehicle=None, wind=None):
        from .vehicle import load_vehicle

        self.vehicle = load_vehicle(vehicle)
        self.wind: Wind = parse_wind(wind) if wind is not None else CALM
        self.model = model_for(self.vehicle)
        self.varies_with_z = (not self.wind.is_calm) and self.wind.alpha != 0.0

    def energy_per_metre(self, dirs, z) -> np.ndarray:
        dirs = np.asarray(dirs, float).reshape(-1, 3)
        z = np.broadcast_to(np.asarray(z, float), (len(dirs),))
        pts = np.zeros((len(dirs), 3))
        pts[:, 2] = z
        return cruise(self.vehicle, self.wind, dirs, pts)[1]

    def turn_energy(self, d_in, d_out) -> np.ndarray:
        """Energy (J, >= 0) a corner from unit direction ``d_in`` to ``d_out`` (K,3 each)
        adds to flying its two legs at cruise speed: :func:`corner_energy` (still air)."""
        return corner_energy(self.vehicle, d_in, d_out)

    def describe(self) -> dict:
        return {"model": self.model.name, "vehicle": self.vehicle.name, "wind": str(self.wind)}


#: leg length (m) of the two-leg flights that measure a corner (long enough to reach cruise
#: speed on either side: 10 m/s at 2.5 m/s^2 takes 20 m, the climb's 2.5 m/s less)
CORNER_LEG_M = 60.0
_CORNERS: dict = {}


def _flown_j(vehicle, pts) -> float:
    """Energy (J) of flying ``pts`` as ``uavplan.fly`` does in an empty world (gentle
    corners rounded by ``densify``, then ``time_parametrize`` along the rounded curve, which
    an empty world never refuses), still air."""
    from .fly import ROUND_M
    from .geometry import densify
    from .trajectory import time_parametrize

    P, _ = densify(None, np.asarray(pts, float))
    return trajectory_energy(time_parametrize(P, vehicle, round_m=ROUND_M), vehicle, None)["energy_wh"] * 3600.0


def _corner_key(a, b):
    ah, bh = math.hypot(a[0], a[1]), math.hypot(b[0], b[1])
    c = 1.0 if ah < 1e-9 or bh < 1e-9 else (a[0] * b[0] + a[1] * b[1]) / (ah * bh)
    return tuple(round(float(x), 9) for x in (a[2], b[2], ah, bh, min(1.0, max(-1.0, c))))


def corner_energy(vehicle, d_in, d_out) -> np.ndarray:
    """What a corner costs along the trajectory layer's flight, still air (J, (K,)): the
    energy of flying two ``CORNER_LEG_M`` legs along ``d_in`` then ``d_out`` as
    :func:`uavplan.fly` flies them (the corner rounded, the slow-down to the speed the turn
    allows, the acceleration back), less the mean of the two straight flights of the same
    length along each direction (which carry the same start and stop); floored at 0 (below
    1e-9 of the straight flights' energy).
    Still air and level ground are rotation-symmetric, so one flight serves every pair
    with the same climb components, horizontal sizes and horizontal angle (cached per vehicle)."""
    a = np.asarray(d_in, float).reshape(-1, 3)
    b = np.asarray(d_out, float).reshape(-1, 3)
    cache = _CORNERS.setdefault(repr(vehicle.to_dict()), {})
    out = np.empty(len(a))
    L = CORNER_LEG_M
    for i in range(len(a)):
        key = _corner_key(a[i], b[i])
        if key not in cache:
            az, bz, ah, bh, c = key
            u = np.array([ah, 0.0, az])
            v = np.array([bh * c, bh * math.sqrt(max(0.0, 1.0 - c * c)), bz])
            o = np.array([0.0, 0.0, 2.0 * L])  # off the ground: a descent has room
            pair = _flown_j(vehicle, [o, o + L * u, o + L * (u + v)])
            straight = 0.5 * (_flown_j(vehicle, [o, o + 2 * L * u]) + _flown_j(vehicle, [o, o + 2 * L * v]))
            # round-off of the rounded curve leaves ~1e-12 J on a straight "corner"
            cache[key] = pair - straight if pair - straight > 1e-9 * straight else 0.0
        out[i] = cache[key]
    return out


def route_energy(path, vehicle=None, wind=None, world=None) -> dict:
    """Energy metrics of flying ``path``: along its time-parametrised trajectory (speeds,
    accelerations and the airspeed limit in the wind) when the trajectory layer is
    available, else segment by segment at cruise speed (:func:`path_energy`).  Adds
    ``energy_basis`` ("trajectory" or "cruise") and ``flight_time_s``."""
    from .vehicle import load_vehicle

    vehicle = load_vehicle(vehicle)
    wind = parse_wind(wind)
    try:
        from .trajectory import time_parametrize
    except ImportError:
        return {**path_energy(path, vehicle, wind), "energy_basis": "cruise"}
    from .fly import fly

    # what `uavplan fly` flies: the same geometry (made flyable in ``world``) and speed caps
    f = fly(np.asarray(path, float), vehicle, wind=None if wind.is_calm else wind, world=world)
    if not f.success:
        raise InputError(f.message)
    # fly's metrics hook (registered below) integrated the power along this trajectory in
    # this wind already: taken, not computed twice
    energy = {k: f.metrics[k] for k in ENERGY_METRICS}
    return {**energy, "flight_time_s": float(f.trajectory.duration), "energy_basis": "trajectory"}


def flight_trajectory(path, vehicle=None, wind=None, dt: float = 0.1):
    """``time_parametrize`` of ``path`` with the airspeed limit in ``wind`` as its speed
    cap; the trajectory carries the wind."""
    from .trajectory import time_parametrize
    from .vehicle import load_vehicle

    vehicle = load_vehicle(vehicle)
    wind = parse_wind(wind)
    traj = time_parametrize(np.asarray(path, float), vehicle, dt=dt,
                            speed_cap=None if wind.is_calm else speed_cap(vehicle, wind))
    traj.wind = None if wind.is_calm else wind
    return traj


_WARM = []


def warmup_once() -> float:
    """Compile the kernels once per process; returns the seconds it took."""
    if _WARM:
        return 0.0
    import time

    t0 = time.perf_counter()
    warmup()
    _WARM.append(True)
    return time.perf_counter() - t0


def prepare(vehicle, wind, z_top=None):
    """(Vehicle, Wind) from what a caller gave, checked against each other: the wind up to
    ``z_top`` (the higher end of the mission) must stay below the vehicle's airspeed limit."""
    from .vehicle import load_vehicle

    vehicle = load_vehicle(vehicle)
    wind = parse_wind(wind)
    model_for(vehicle)  # unknown model / coefficients fail here, not mid-search
    if z_top is not None:
        check_wind(vehicle, wind, float(z_top))
    return vehicle, wind


def result_energy(d: dict, vehicle=None):
    """For a ``uavplan.result/1`` dict planned with a vehicle (``extra.vehicle``, written by
    ``uavplan.plan``), or with ``vehicle`` given: (metrics, fits, figures); else None."""
    from .vehicle import load_vehicle, vehicle_from_dict

    extra = d.get("extra") or {}
    if vehicle is not None:
        vehicle = load_vehicle(vehicle)
    elif isinstance(extra.get("vehicle"), dict):
        vdict = {k: v for k, v in extra["vehicle"].items() if k != "base"}
        vehicle = vehicle_from_dict(vdict, where="result vehicle")
    else:
        return None
    wind = parse_wind(extra.get("wind"))
    path = d.get("smoothed_path") or d.get("path")
    if not path:
        return None
    from .fly import result_world

    try:
        world = result_world(d, None)  # fly the geometry `uavplan fly` would
    except InputError:
        world = None
    m = route_energy(np.asarray(path, float), vehicle, wind, world)
    m.pop("energy_basis", None)
    fits, figures = battery_check(m["energy_wh"], vehicle)
    return m, fits, figures


def add_energy_metrics(traj, vehicle=None, wind=None) -> dict:
    """Put the energy metrics (SPEC section 7) into ``traj.metrics``; returns them."""
    m = trajectory_energy(traj, vehicle, wind)
    traj.metrics.update(m)
    return m


def energy_series(traj, vehicle=None, wind=None):
    """(t (N,), power W (N,), cumulative energy Wh (N,)) along a trajectory, for figures."""
    vehicle = vehicle if vehicle is not None else traj.vehicle
    wind = wind if wind is not None else getattr(traj, "wind", None)
    t = np.asarray(traj.t, float)
    P = power_along(t, traj.p, traj.v, vehicle, wind)
    E = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t))]) / 3600.0
    return t, P, E


def segment_costs(P, Q, vehicle=None, wind=None) -> np.ndarray:
    """Cruise energy (J) of the straight segments P[k] -> Q[k] (inf where unflyable)."""
    from .vehicle import load_vehicle

    vehicle = load_vehicle(vehicle)
    P = np.asarray(P, float).reshape(-1, 3)
    d = np.asarray(Q, float).reshape(-1, 3) - P
    L = np.linalg.norm(d, axis=1)
    out = np.zeros(len(P))
    nz = L > 0
    if nz.any():
        _, e = cruise(vehicle, wind, d[nz] / L[nz, None], P[nz] + 0.5 * d[nz])
        out[nz] = e * L[nz]
    return out


def energy_shortcut(world, path, vehicle=None, wind=None, cost: str = "energy") -> np.ndarray:
    """Greedy line-of-sight shortcuts of ``path`` that never raise its cost: from each kept
    vertex, jump to the farthest later vertex whose straight segment is free in ``world``
    and costs (cruise energy, or length with ``cost="length"``) no more than the path
    between them.  Removes a grid path's staircase (each kink slows a trajectory down)
    without undoing what the energy search chose (a climb it avoided stays avoided)."""
    p = np.asarray(path, float).reshape(-1, 3)
    if len(p) < 3:
        return p.copy()

    def seg_cost(P, Q):
        if cost == "length":
            return np.linalg.norm(np.asarray(Q) - np.asarray(P), axis=1)
        return segment_costs(P, Q, vehicle, wind)

    cum = np.concatenate([[0.0], np.cumsum(seg_cost(p[:-1], p[1:]))])
    out = [p[0]]
    i = 0
    n = len(p)
    while i < n - 1:
        js = np.arange(i + 2, n)
        best = i + 1
        if len(js):
            P = np.repeat(p[i:i + 1], len(js), axis=0)
            direct = seg_cost(P, p[js])
            ok = direct <= (cum[js] - cum[i]) * (1 + 1e-12)
            cand = js[ok][::-1]
            if len(cand):
                free = world.segments_free(P[:len(cand)], p[cand])
                if free.any():
                    best = int(cand[np.argmax(free)])
        out.append(p[best])
        i = best
    return np.array(out)


def cheaper_route(paths, vehicle=None, wind=None, world=None) -> dict:
    """Index of the path with the least energy along its trajectory (route_energy), and
    each one's energy; unflyable ones (a wind beyond the airspeed limit) count as inf.
    Also each path as flown (``flown``) and its route_energy metrics (``metrics``, None
    where unflyable), so that a caller need not fly the chosen one again."""
    from .vehicle import load_vehicle

    es, flown, metrics = [], [], []
    for p in paths:
        p = np.asarray(p, float)
        flown.append(p)
        try:
            check_wind(load_vehicle(vehicle), parse_wind(wind), float(p[:, 2].max()))
            metrics.append(route_energy(p, vehicle, wind, world))
            es.append(metrics[-1]["energy_wh"])
        except InputError:
            es.append(math.inf)
            metrics.append(None)
    return {"index": int(np.argmin(es)), "energy_wh": es, "flown": flown, "metrics": metrics}


def _flight_energy_metrics(traj, vehicle, wind) -> dict:
    """fly()'s metrics hook: the energy metrics of every flight."""
    return trajectory_energy(traj, vehicle, wind)


from .fly import register_metrics  # noqa: E402  (fly does not import this module: no cycle)

register_metrics(_flight_energy_metrics)
