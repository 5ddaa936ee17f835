"""CityJSON import: small synthetic files for the rules, Rotterdam and Delft for real; paths
planned over them are checked against the ORIGINAL buildings with shapely, in the file's own
coordinate system (RD New + NAP), not with the project's geometry."""

import json

import numpy as np
import pytest

import uavplan
from cli_util import assert_one_line_error, run_cli
from uavplan.errors import InputError
from uavplan.world.importers import import_world

shapely = pytest.importorskip("shapely", reason="the importers need shapely (extra [geo])")
pyproj = pytest.importorskip("pyproj", reason="the importers need pyproj (extra [geo])")
from shapely.geometry import Polygon  # noqa: E402
from shapely_check import xy_piece_in_slab  # noqa: E402 - needs shapely

from uavplan.export.geo import LocalFrame  # noqa: E402

# the reprojection round trip local -> lon/lat -> RD costs well under a micrometre; footprints
# are shrunk by this much before the interior test so that touching a wall is not a hit
TOUCH_TOL_M = 1e-4


def _box_building(x0, y0, x1, y1, z0, z1, vbase):
    """Vertices and a Solid of a box building (indices from vbase)."""
    V = [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1],
         [x0, y1, z1]]
    f = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    shell = [[[vbase + i for i in face]] for face in f]
    return V, {"type": "Solid", "lod": "1", "boundaries": [shell]}


def _tiny_cityjson(with_crs=True):
    V1, g1 = _box_building(1000, 2000, 1010, 2020, 0, 12, 0)
    V2, g2 = _box_building(1030, 2000, 1040, 2005, 1, 31, 8)
    V = np.array(V1 + V2, float)
    scale, trans = 0.01, np.array([85000.0, 447000.0, 0.0])
    Vi = np.round(V / scale).astype(int).tolist()
    d = {"type": "CityJSON", "version": "1.1", "transform": {"scale": [scale] * 3, "translate": trans.tolist()},
         "CityObjects": {"a": {"type": "Building", "geometry": [g1]},
                         "b": {"type": "Building", "geometry": [g2]},
                         "road": {"type": "Road", "geometry": []}},
         "vertices": Vi}
    if with_crs:
        d["metadata"] = {"referenceSystem": "https://www.opengis.net/def/crs/EPSG/0/7415"}
    return d


def test_transform_solids_and_crs(tmp_path):
    f = tmp_path / "tiny.city.json"
    f.write_text(json.dumps(_tiny_cityjson()))
    w, rep = import_world("cityjson", f)
    assert (rep.read, rep.kept, sum(rep.skipped.values())) == (2, 2, 0)
    assert rep.crs == "EPSG:7415" and w.origin is not None
    assert len(w.prisms) == 2
    # footprint areas survive the reprojection (RD scale distortion is ~1e-4 here)
    areas = sorted(Polygon(p.footprint).area for p in w.prisms)
    assert areas == pytest.approx([50.0, 200.0], rel=5e-4)
    tops = sorted(p.zmax for p in w.prisms)
    assert tops == pytest.approx([12.0, 31.0])  # ground = lowest base (0)
    assert all(p.zmin == 0.0 for p in w.prisms)  # extended to the ground
    w2, _ = import_world("cityjson", f, to_ground=False)
    assert sorted(p.zmin for p in w2.prisms) == pytest.approx([0.0, 1.0])
    # the default task lies in the free border and is free
    assert w.point_free(w.start) and w.point_free(w.goal)
    assert w.meta["import"]["kept"] == 2


def test_no_crs_means_no_origin(tmp_path):
    f = tmp_path / "tiny.json"
    f.write_text(json.dumps(_tiny_cityjson(with_crs=False)))
    w, rep = import_world("cityjson", f)
    assert w.origin is None and rep.crs is None
    lo = np.min([p.bbox[0] for p in w.prisms], axis=0)
    assert lo[:2] == pytest.approx([20.0, 20.0])  # shifted by the 20 m pad only
    w3, _ = import_world("cityjson", f, crs="EPSG:28992")
    assert w3.origin is not None


@pytest.mark.parametrize("mutate, msg", [
    (lambda d: d.update(type="FeatureCollection"), "not a CityJSON file"),
    (lambda d: d.update(version="3.0"), "unsupported CityJSON version"),
    (lambda d: d.update(vertices="x"), "'vertices' must be"),
    (lambda d: d["CityObjects"]["a"]["geometry"][0]["boundaries"][0][0].__setitem__(0, [99999, 1, 2]),
     "vertex index 99999 out of range"),
    # the index out of range is named (it named the largest), a fraction is no index (1.5 was
    # vertex 1), a file without vertices is said to be so (an internal KeyError)
    (lambda d: d["CityObjects"]["a"]["geometry"][0]["boundaries"][0][0].__setitem__(0, [-1, 1, 2]),
     "vertex index -1 out of range"),
    (lambda d: d["CityObjects"]["a"]["geometry"][0]["boundaries"][0][0].__setitem__(0, [1.5, 1, 2]),
     "lists of vertex indices"),
    (lambda d: d.pop("vertices"), "no 'vertices'"),
    # a zero scale flattened every building ("no Building ... found"); a height beyond the
    # model's range named no file (the test names the file in the line)
    (lambda d: d["transform"].update(scale=[0, 0, 0]), "non-zero 'scale'"),
    (lambda d: d["vertices"][5].__setitem__(2, 10**32), "prism zmin/zmax value"),
    (lambda d: d["CityObjects"]["a"]["geometry"][0].update(type="Blob"), "unsupported geometry type 'Blob'"),
    (lambda d: d.update(CityObjects={}), "no Building or BuildingPart"),
    (lambda d: d.update(transform={"scale": [1, 1]}), "'transform' needs"),
    (lambda d: d["metadata"].update(referenceSystem="EPSG:99999999"), "unknown coordinate reference system"),
])
def test_malformed_cityjson_gives_one_line_error(tmp_path, mutate, msg):
    d = _tiny_cityjson()
    mutate(d)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    with pytest.raises(InputError, match=msg):
        import_world("cityjson", f)
    out = tmp_path / "w.json"
    proc = run_cli("import", "cityjson", f, "--out", out)
    assert_one_line_error(proc, str(f), msg.strip("'"))
    assert not out.exists()


def test_not_json_at_all(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text('{"type": "CityJSON", ')
    assert_one_line_error(run_cli("import", "cityjson", f, "--out", tmp_path / "w.json"), str(f), "malformed JSON")


# ----------------------------------------------------------------------------- real data


def original_buildings(path):
    """Each building of the file in its own CRS: (footprint polygon, zmin, zmax), computed
    here with shapely from the raw file: ground surfaces where the file labels them,
    else the union of all surfaces' projections."""
    d = json.loads(path.read_text())
    V = np.asarray(d["vertices"], float) * d["transform"]["scale"] + d["transform"]["translate"]
    out = []
    for o in d["CityObjects"].values():
        if o["type"] != "Building" or not o.get("geometry"):
            continue
        g = max(o["geometry"], key=lambda g: float(g["lod"]))
        surfaces = g["boundaries"] if g["type"] == "MultiSurface" else [s for sh in g["boundaries"] for s in sh]
        sem = g.get("semantics")
        ground = []
        if sem:
            vals = sem["values"] if g["type"] == "MultiSurface" else [v for sh in sem["values"] for v in sh]
            ground = [s for s, v in zip(surfaces, vals) if v is not None
                      and sem["surfaces"][v]["type"] == "GroundSurface"]
        use = ground or surfaces
        polys = [Polygon(V[s[0], :2]).buffer(0) for s in use if len(s[0]) >= 3]
        fp = shapely.union_all([p for p in polys if p.area > 0])
        idx = np.concatenate([np.asarray(r) for s in surfaces for r in s])
        out.append((fp, float(V[idx, 2].min()), float(V[idx, 2].max())))
    return out


def to_source_crs(world, path_local, crs="EPSG:28992"):
    """Local path -> (x, y) in the source CRS and z in its vertical datum."""
    frame = LocalFrame.from_origin(world.origin)
    g = frame.to_geo(path_local)
    tr = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    x, y = tr.transform(g[:, 1], g[:, 0])
    return np.c_[x, y, g[:, 2]]


def violations(path_src, buildings):
    """(segment, building) pairs where the segment enters a building's interior: the part of
    the segment strictly inside the building's z range, projected, meets the footprint's
    interior (shrunk by TOUCH_TOL_M)."""
    bad = []
    shrunk = [(fp.buffer(-TOUCH_TOL_M), z0, z1) for fp, z0, z1 in buildings]
    bb = np.array([fp.bounds for fp, _, _ in buildings])  # a pre-filter only: exact test below
    for i in range(len(path_src) - 1):
        p, q = path_src[i], path_src[i + 1]
        lo, hi = np.minimum(p, q), np.maximum(p, q)
        near = np.nonzero((bb[:, 0] <= hi[0]) & (bb[:, 2] >= lo[0]) & (bb[:, 1] <= hi[1]) & (bb[:, 3] >= lo[1]))[0]
        for k in near:
            fp, z0, z1 = shrunk[k]
            seg = xy_piece_in_slab(p, q, z0, z1)
            if seg is not None and seg.intersects(fp):
                bad.append((i, k))
    return bad


CITIES = [("rotterdam_subset.json", "EPSG:7415", 16), ("delft.json", None, 160)]


@pytest.mark.parametrize("fname, crs, n", CITIES)
def test_real_city_import_and_paths_avoid_the_original_buildings(shared_data, fname, crs, n):
    src = shared_data / "cityjson" / fname
    w, rep = import_world("cityjson", src, crs=crs)
    assert rep.read == n and rep.kept == n and not rep.skipped
    assert w.origin is not None and 50 < w.origin["lat"] < 53 and 3 < w.origin["lon"] < 6
    buildings = original_buildings(src)
    assert len(buildings) == n
    ground = w.meta["ground_height_in_source_m"]
    assert ground == pytest.approx(min(b[1] for b in buildings))
    # every original building lies inside the prisms (checked at an interior point of each)
    inside = []
    for fp, z0, z1 in buildings:
        c = fp.representative_point()
        x, y = pyproj.Transformer.from_crs("EPSG:28992", "EPSG:4326", always_xy=True).transform(c.x, c.y)
        loc = LocalFrame.from_origin(w.origin).from_geo([[y, x, 0.5 * (z0 + z1)]])[0]
        assert not w.point_free(loc)
        inside.append(loc)
    # plan at low altitude across the city, with two planners and several seeds
    z = 0.25 * w.hi[2]
    start = [w.lo[0] + 5, w.lo[1] + 5, z]
    goal = [w.hi[0] - 5, w.hi[1] - 5, z]
    checked = 0
    for method in ("drrt", "rrt"):
        for seed in range(3):
            r = uavplan.plan(w, start, goal, method=method, seed=seed)
            assert r.success, (method, seed, r.message)
            for path in (r.path, r.smoothed_path):
                src_path = to_source_crs(w, path)
                assert violations(src_path, buildings) == [], (fname, method, seed)
                checked += 1
    assert checked == 12
    # the check has teeth: a short leg through each building is caught
    for k, loc in enumerate(inside[:10]):
        leg = to_source_crs(w, np.array([loc - [0.05, 0, 0], loc + [0.05, 0, 0]]))
        assert (0, k) in violations(leg, buildings)


def test_cli_import_rotterdam(shared_data, tmp_path):
    out = tmp_path / "rot.json"
    proc = run_cli("import", "cityjson", shared_data / "cityjson" / "rotterdam_subset.json", "--out", out,
                   "--crs", "EPSG:7415")
    assert proc.returncode == 0, proc.stderr
    assert "read 16, kept 16" in proc.stdout and "origin lat 51.9" in proc.stdout
    w = uavplan.load_world(out)
    assert len(w.prisms) == 16 and w.origin is not None


def test_building_parts_count_for_their_parent_and_lod_choice(tmp_path):
    d = _tiny_cityjson()
    geo_a = d["CityObjects"]["a"].pop("geometry")
    d["CityObjects"]["a"]["children"] = ["a-part"]
    d["CityObjects"]["a-part"] = {"type": "BuildingPart", "parents": ["a"], "geometry": geo_a}
    f = tmp_path / "parts.json"
    f.write_text(json.dumps(d))
    w, rep = import_world("cityjson", f)
    assert (rep.read, rep.kept, len(w.prisms)) == (2, 2, 2)
    with pytest.raises(InputError, match="no Building or BuildingPart"):
        import_world("cityjson", f, lod="2")  # the file has LoD1 only
    proc = run_cli("import", "cityjson", f, "--out", tmp_path / "w.json", "--lod", "1")
    assert proc.returncode == 0, proc.stderr
    assert_one_line_error(run_cli("import", "geojson", f, "--out", tmp_path / "w.json", "--lod", "1"), "--lod")
