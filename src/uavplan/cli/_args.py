"""Argument helpers shared by the sub-commands."""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import InputError


def point3(text: str, what: str = "point"):
    """Parse 'X,Y,Z' into three finite floats."""
    parts = [t.strip() for t in str(text).split(",")]
    if len(parts) != 3:
        raise InputError(f"{what} must be X,Y,Z (three comma-separated numbers), got {text!r}")
    try:
        v = [float(t) for t in parts]
    except ValueError:
        raise InputError(f"{what} must be X,Y,Z numbers, got {text!r}") from None
    if not all(math.isfinite(x) for x in v):
        raise InputError(f"{what} must be finite, got {text!r}")
    return v


def parse_value(text: str):
    """A planner option value from the command line: bool, int, float or string."""
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def options(pairs) -> dict:
    """``-o name=value`` pairs -> dict."""
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise InputError(f"option must be NAME=VALUE, got {pair!r}")
        k, v = pair.split("=", 1)
        out[k.strip().replace("-", "_")] = parse_value(v.strip())
    return out


def check_out_path(path) -> Path:
    """An output path whose folder exists (so failures happen before any work)."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{p}: folder {parent} does not exist")
    if p.is_dir():
        raise InputError(f"{p}: is a directory")
    return p


def load_world_arg(path, seed: int = 0):
    """--world FILE, or the paper city of ``seed`` when no file is given."""
    from ..world import load_world, paper_city

    if path is None:
        return paper_city(seed), None
    return load_world(path), str(path)
