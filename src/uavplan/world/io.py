"""Reading worlds from files.  Readers register by file suffix, so new formats
(Moving AI ``.3dmap``, imported cities) plug in without touching callers."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from .._io import read_json
from ..errors import InputError, file_error
from .model import World

_READERS: dict[str, Callable[[Path], World]] = {}


def register_reader(suffix: str, func: Callable[[Path], World]) -> None:
    """Register ``func(path) -> World`` for files ending in ``suffix`` (e.g. ".3dmap")."""
    _READERS[suffix.lower()] = func


def _read_world_json(path: Path) -> World:
    d = read_json(path)
    return World.from_dict(d, where=str(path))


register_reader(".json", _read_world_json)


def load_world(path) -> World:
    """Load a world file: ``uavplan.world/1`` JSON, or any registered format."""
    if not isinstance(path, (str, Path)):
        raise InputError(f"a world file is named by a path, got {type(path).__name__}")
    path = Path(path)
    if not path.exists():
        raise file_error(path, "no such file")
    if path.is_dir():
        raise file_error(path, "is a directory, not a world file")
    name = path.name.lower()
    for suffix in sorted(_READERS, key=len, reverse=True):
        if name.endswith(suffix):
            return _READERS[suffix](path)
    raise file_error(path, f"unknown world format (known suffixes: {', '.join(sorted(_READERS))})")
