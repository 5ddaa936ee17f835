"""A world's fingerprint: the SHA-256 of its canonical ``uavplan.world/1`` JSON.

``plan`` stores it in the result (``"world_fingerprint"``); ``view``, ``export`` and ``fly``
call :func:`check_world_fingerprint` before drawing, exporting or flying against a world
file named by the result, and refuse (one line, exit 2) a file that changed since
planning, unless the user names the world (``--world``) and so takes responsibility.
A result planned on a DEM (``params.dem``) also stores the DEM file's fingerprint
(``params.dem_fingerprint``, :func:`file_fingerprint`); :func:`result_world` refuses a DEM
that changed since planning in the same way (the ground under the path, and every AMSL
altitude exported, come from it).  Canonical: keys sorted, no spaces, floats as Python's shortest round-trip repr, so a world
written and read back has the same fingerprint.  Voxel worlds (no JSON form) have none.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..errors import InputError


def world_fingerprint(world) -> str | None:
    """``sha256:<hex>`` of the world's canonical JSON (cached on the world), None for voxel worlds."""
    fp = getattr(world, "_fingerprint", None)
    if fp is not None:
        return fp
    if getattr(world, "voxels", None) is not None:
        return None
    d = world if isinstance(world, dict) else world.to_dict()
    text = json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=False)
    fp = "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()
    if not isinstance(world, dict):
        world._fingerprint = fp
    return fp


_FILE_FP: dict = {}


def file_fingerprint(path) -> str:
    """``sha256:<hex>`` of a file's bytes (cached per resolved path, size and mtime)."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        raise InputError(f"{path}: no such file") from None
    key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
    fp = _FILE_FP.get(key)
    if fp is None:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        fp = "sha256:" + h.hexdigest()
        if len(_FILE_FP) > 32:
            _FILE_FP.clear()
        _FILE_FP[key] = fp
    return fp


def check_dem_fingerprint(result: dict, where: str = "result") -> None:
    """Raise InputError when the DEM a result was planned on (``params.dem``) changed since
    (its ``params.dem_fingerprint``).  A DEM file that is gone is not checked here (what
    needs it, the exporter, says so)."""
    params = result.get("params") or {}
    dem, expected = params.get("dem"), params.get("dem_fingerprint")
    if not dem or not expected or not Path(dem).is_file():
        return
    got = file_fingerprint(dem)
    if got != expected:
        raise InputError(f"{where}: DEM {dem} changed since planning (fingerprint {got[7:19]} != "
                         f"{expected[7:19]}); plan again")


def check_world_fingerprint(result: dict, world, where: str = "result", named_by_user: bool = False) -> None:
    """Raise InputError when ``world`` is not the world ``result`` was planned in.

    ``named_by_user``: the world was given explicitly (``--world``): no check.  Results
    without a fingerprint (older files) are not checked."""
    if named_by_user:
        return
    expected = result.get("world_fingerprint")
    if expected is None or expected == "":
        return
    if not isinstance(expected, str):
        raise InputError(f"{where}: 'world_fingerprint' must be a string, got {type(expected).__name__}")
    got = world_fingerprint(world)
    if got is not None and got != expected:
        name = result.get("world") if isinstance(result.get("world"), str) else "the embedded world"
        raise InputError(f"{where}: world {name} changed since planning (fingerprint {got[7:19]} != "
                         f"{expected[7:19]}); plan again, or pass --world to use it as it is")


def result_world(result: dict, world_arg=None, *, where: str | None = None, required: bool = True):
    """The world a result (a ``uavplan.result/1`` dict) was planned in.

    ``world_arg`` (a World or a world file: the user's choice, not checked) wins; else the
    embedded world object; else the world file the result names (as given, or relative to
    the result file), which must still be the world planned in (its fingerprint).  With
    ``required=False`` a result that names no world, or whose file is gone, gives None (a
    bare path is then used as it is); a changed file is refused all the same."""
    from . import World, load_world

    where = where or result.get("_where") or result.get("_source") or "result"
    check_dem_fingerprint(result, where)
    if world_arg is not None:
        return world_arg if isinstance(world_arg, World) else load_world(world_arg)
    w = result.get("world")
    if isinstance(w, dict):
        return World.from_dict(w, where=f"{where}: embedded world")
    if isinstance(w, str) and w:
        p = Path(w)
        src = result.get("_source") or result.get("_where")
        if not p.exists() and not p.is_absolute() and src:
            p = Path(src).resolve().parent / w  # a world file beside the result file
        if not p.exists():
            if not required:
                return None
            raise InputError(f"{where}: its world file {w} does not exist; pass --world (world= from Python)")
        world = load_world(p)
        check_world_fingerprint(result, world, where)  # a changed file is not the world planned in
        return world
    if w is not None and not isinstance(w, str):
        raise InputError(f"{where}: 'world' must be a file path or a world object")
    if not required:
        return None
    raise InputError(f"{where}: the result names no world; pass --world (world= from Python)")
