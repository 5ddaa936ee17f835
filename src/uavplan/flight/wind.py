"""Wind: a constant vector, or a power-law profile from one direction (SPEC section 8).

``w(z) = w_ref * (z / z_ref) ** alpha`` horizontally, blowing from ``from_deg`` (degrees
clockwise from north = +y, the meteorological convention: a wind "from 270" blows towards
+x).  ``alpha = 0`` is a constant wind.  Typical exponents: 1/7 (0.14) open country, about
0.3 over cities (the "power law" of the wind-engineering literature; e.g. Counihan 1975).
Below ``z_min`` (default 1 m) the profile is held at its value there, so the ground (z = 0)
is never a singular point.

The vehicle flies its ground track, so its air-relative velocity is
``v_air = v_ground - w(z)`` (see :mod:`uavplan.flight.energy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import is_finite_number
from ..errors import InputError

WIND_FORMAT_HELP = "SPEED@FROM_DEG[,ALPHA] (m/s at 10 m, direction it blows from, clockwise from north)"


@dataclass(frozen=True)
class Wind:
    """Horizontal wind; ``speed_ms`` at ``z_ref_m``, blowing FROM ``from_deg``."""

    speed_ms: float = 0.0
    from_deg: float = 0.0
    alpha: float = 0.0
    z_ref_m: float = 10.0
    z_min_m: float = 1.0

    def __post_init__(self):
        for name in ("speed_ms", "from_deg", "alpha", "z_ref_m", "z_min_m"):
            x = getattr(self, name)
            if not is_finite_number(x):
                raise InputError(f"wind: {name} must be a finite number, got {x!r}")
        if self.speed_ms < 0:
            raise InputError(f"wind: speed must be >= 0 m/s, got {self.speed_ms:g}")
        if not 0.0 <= self.alpha <= 1.0:
            raise InputError(f"wind: profile exponent alpha must be in [0, 1], got {self.alpha:g}")
        if self.z_ref_m <= 0 or self.z_min_m <= 0:
            raise InputError("wind: z_ref_m and z_min_m must be > 0")

    @property
    def direction(self) -> np.ndarray:
        """Unit vector the air moves TOWARDS (x east, y north)."""
        a = math.radians(self.from_deg)
        return np.array([-math.sin(a), -math.cos(a), 0.0])

    @property
    def is_calm(self) -> bool:
        return self.speed_ms == 0.0

    def speed_at(self, z) -> np.ndarray:
        """Wind speed (m/s) at heights ``z`` (any shape)."""
        z = np.asarray(z, float)
        if self.alpha == 0.0:
            return np.full(z.shape, float(self.speed_ms))
        return self.speed_ms * (np.maximum(z, self.z_min_m) / self.z_ref_m) ** self.alpha

    def at(self, points) -> np.ndarray:
        """Wind velocity (K, 3) at points (K, 3) (a single point (3,) gives (3,))."""
        p = np.asarray(points, float)
        s = self.speed_at(p[..., 2])
        return s[..., None] * self.direction

    def max_speed(self, z_top: float) -> float:
        """The largest wind speed at or below ``z_top`` (the profile grows with height)."""
        return float(self.speed_at(max(z_top, self.z_min_m)))

    def to_dict(self) -> dict:
        return {"speed_ms": self.speed_ms, "from_deg": self.from_deg, "alpha": self.alpha,
                "z_ref_m": self.z_ref_m}

    def __str__(self):
        s = f"{self.speed_ms:g}@{self.from_deg:g}"
        return s + (f",{self.alpha:g}" if self.alpha else "")


CALM = Wind()


def parse_wind(text) -> Wind:
    """``'SPEED@FROM_DEG[,ALPHA]'`` -> :class:`Wind` (``'0'`` or ``'calm'``: no wind)."""
    if isinstance(text, Wind):
        return text
    if text is None:
        return CALM
    if isinstance(text, dict):
        known = {"speed_ms", "from_deg", "alpha", "z_ref_m", "z_min_m"}
        bad = sorted(set(text) - known)
        if bad:
            raise InputError(f"wind: unknown field(s) {', '.join(bad)}")
        return Wind(**{k: float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
                       for k, v in text.items()})
    s = str(text).strip()
    if s.lower() in ("0", "calm", "none", ""):
        return CALM
    try:
        speed, rest = s.split("@", 1)
        parts = rest.split(",")
        if len(parts) > 2:
            raise ValueError
        vals = [float(speed), float(parts[0])] + ([float(parts[1])] if len(parts) == 2 else [0.0])
    except ValueError:
        raise InputError(f"wind: expected {WIND_FORMAT_HELP}, got {s!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"wind: expected finite numbers, got {s!r}")
    return Wind(vals[0], vals[1] % 360.0, vals[2])
