"""The input checks every layer repeats, written once: a seed, a 3-vector, a yes/no.

Each takes the value as a user gave it (a Python value, a JSON value or command-line text)
and ``what`` (the name the user knows it by, for the message), and returns it normalised or
raises :class:`uavplan.errors.InputError` with one line saying what was expected.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import InputError

#: seeds are 32-bit: every random generator of the package takes one in [0, SEED_LIMIT)
SEED_LIMIT = 2**32

_TRUE = ("true", "1", "yes")
_FALSE = ("false", "0", "no")


def is_finite_number(value) -> bool:
    """A real, finite number (numpy's too), and not a bool (True is an int to Python, never
    a length or a speed to a user)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)) and math.isfinite(value)


def check_seed(seed, what: str = "seed") -> int:
    """An integer in [0, 2**32); integer text ("7") is accepted, a bool or a fraction is not."""
    if isinstance(seed, str) and seed.strip().lstrip("-").isdigit():
        seed = int(seed)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise InputError(f"{what} must be an integer in [0, 2**32), got {seed!r}")
    seed = int(seed)
    if not 0 <= seed < SEED_LIMIT:
        raise InputError(f"{what} must be in [0, 2**32), got {seed}")
    return seed


def vec3(value, what: str = "point") -> np.ndarray:
    """Three finite numbers -> a (3,) float array.  ``value`` is a sequence or array of three
    numbers, or the text "X,Y,Z" (a command-line point)."""
    if isinstance(value, str):
        parts = [t.strip() for t in value.split(",")]
        if len(parts) != 3:
            raise InputError(f"{what} must be X,Y,Z (three comma-separated numbers), got {value!r}")
        try:
            a = np.array([float(t) for t in parts])
        except ValueError:
            raise InputError(f"{what} must be X,Y,Z numbers, got {value!r}") from None
    else:
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be three numbers, got {_short(value)}") from None
        except OverflowError:
            raise InputError(f"{what} has an integer too large for a float: {_short(value)}") from None
        if a.shape != (3,):
            raise InputError(f"{what} must be three numbers, got {_short(value)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be finite, got {_short(value)}")
    return a


def json_vec3(value, what: str = "point") -> np.ndarray:
    """A point read from a file: a JSON list of three numbers (not the command line's text
    "X,Y,Z", not numbers written as text, not true/false), checked as :func:`vec3`."""
    if isinstance(value, np.ndarray):
        ok = value.dtype.kind in "iuf"
    else:
        ok = isinstance(value, (list, tuple)) and all(
            isinstance(v, (numbers.Real, np.number)) and not isinstance(v, (bool, np.bool_)) for v in value)
    if not ok:
        raise InputError(f"{what} must be a list of three numbers, got {_short(value)}")
    return vec3(value, what)


def parse_bool(value, what: str) -> bool:
    """A yes/no: a bool, the integers 0 / 1, or the text true/false, yes/no, 1/0 (any case)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
        return value.strip().lower() in _TRUE
    raise InputError(f"{what} must be true or false, got {value!r}")


def _short(v, n: int = 80) -> str:
    t = repr(v)
    return t if len(t) <= n else t[: n - 3] + "..."

