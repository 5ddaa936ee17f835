"""Importers: real maps in, ``uavplan.world/1`` worlds out.

``import_world(fmt, path, **options) -> (World, ImportReport)`` for ``fmt`` in
``cityjson``, ``geojson``, ``osm`` and ``movingai``; ``uavplan import FORMAT FILE --out
WORLD.json`` is the same from the command line.  Every importer returns what it did in an
:class:`ImportReport` (buildings read, kept, repaired, skipped and why, height sources,
extent), printed by the command.  See ``docs/import.md``.
"""

from __future__ import annotations

import importlib

from ._build import ImportReport

FORMATS = {
    "cityjson": "CityJSON 1.x/2.0 buildings (LoD1/LoD2) as prisms",
    "geojson": "GeoJSON building footprints (lon/lat or a projected CRS) as prisms",
    "osm": "OpenStreetMap .pbf buildings through pyrosm (extra [osm]) as prisms",
    "movingai": "Moving AI .3dmap voxel map, merged into boxes",
}


def import_world(fmt: str, path, **options):
    """Read ``path`` in format ``fmt``; returns ``(world, report)``."""
    from ...errors import InputError

    if fmt not in FORMATS:
        raise InputError(f"unknown import format {fmt!r} (known: {', '.join(FORMATS)})")
    mod = importlib.import_module(f"{__name__}.{fmt}")
    try:
        return mod.read(path, **options)
    except InputError as e:  # the model's own checks (a coordinate beyond 1e9 m): the file is the cause
        raise e.in_file(path) from None


__all__ = ["import_world", "ImportReport", "FORMATS"]
