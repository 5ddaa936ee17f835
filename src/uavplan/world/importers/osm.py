"""OpenStreetMap ``.pbf`` buildings -> prisms, through pyrosm (extra ``[osm]``).

pyrosm reads the buildings (ways and relations tagged ``building``) into WGS84 polygons;
heights and everything after that follow the GeoJSON importer
(:mod:`uavplan.world.importers.geojson`).  ``bounding_box=(lon0, lat0, lon1, lat1)``
restricts the read to a window (useful on large extracts); buildings cut by the window
keep their whole outline (pyrosm's ``complete_relations``).
"""

from __future__ import annotations

import warnings
from pathlib import Path

from ...errors import InputError, file_error
from . import _build as B
from .geojson import DEFAULT_HEIGHT_M, STOREY_M, build_from_features

TAGS = ("height", "building:height", "building:levels", "min_height", "building:min_level", "building")


def read(path, storey_m: float = STOREY_M, default_height_m: float = DEFAULT_HEIGHT_M,
         pad: float = B.DEFAULT_PAD_M, headroom: float = B.DEFAULT_HEADROOM_M, bounding_box=None,
         height_policy: str = "default", max_height_m: float | None = None, **_ignored):
    where = str(path)
    p = Path(path)
    if not p.is_file():
        raise file_error(where, "no such file")
    try:
        import pyrosm
    except ImportError:
        raise InputError("the osm importer needs pyrosm: pip install 'uavplan[osm]'") from None
    if bounding_box:
        lon0, lat0, lon1, lat1 = (float(v) for v in bounding_box)
        if not (-180 <= lon0 < lon1 <= 180 and -90 <= lat0 < lat1 <= 90):
            # pyrosm's own answer to a window off the map is a parse error: said as a bad file
            raise file_error(where, "the bounding box must be LON0,LAT0,LON1,LAT1 in degrees with "
                             f"lon0 < lon1 in [-180, 180] and lat0 < lat1 in [-90, 90], got {list(bounding_box)}")
    try:
        with warnings.catch_warnings():
            # pyrosm warns (several lines) where it finds nothing in the window: that is said below, in one
            warnings.simplefilter("ignore")
            if bounding_box:
                # complete relations: a building cut by the window keeps its whole outline
                osm = pyrosm.OSM(str(p), bounding_box=list(bounding_box), complete_relations=True)
            else:
                osm = pyrosm.OSM(str(p))
            gdf = osm.get_buildings()
    except Exception as e:  # pyrosm raises plain exceptions (and OSError) for bad files
        raise file_error(where, f"cannot read as OSM PBF ({type(e).__name__}: {e})") from None
    if gdf is None or len(gdf) == 0:
        raise file_error(where, "no buildings in this OSM file" + (f" within the bounding box {list(bounding_box)}"
                                                                       if bounding_box else ""))
    cols = [c for c in TAGS if c in gdf.columns]
    feats = []
    columns = {c: gdf[c].tolist() for c in cols}
    for i, geom in enumerate(gdf.geometry.tolist()):
        props = {c: columns[c][i] for c in cols}
        props = {k: (None if isinstance(v, float) and v != v else v) for k, v in props.items()}  # NaN: absent
        feats.append((props, geom))
    meta = {"source": p.name, "importer": "osm", "licence": "ODbL, (c) OpenStreetMap contributors"}
    return build_from_features(feats, where, "osm", "EPSG:4326", storey_m, default_height_m, pad, headroom, meta,
                               height_policy=height_policy, max_height_m=max_height_m)
