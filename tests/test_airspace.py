"""Airspace limits for every planner: ceiling, clearance, no-fly zones; Python and CLI."""

import json

import numpy as np
import pytest

import uavplan
from cli_util import assert_one_line_error, run_cli
from oracle import first_bad_segment
from uavplan import planners
from uavplan.errors import InputError
from uavplan.world.model import Box, Prism, World

shapely = pytest.importorskip("shapely", reason="the prism clearance check uses shapely (extra [geo])")
from shapely.geometry import Polygon  # noqa: E402
from shapely_check import xy_piece_in_slab  # noqa: E402 - needs shapely

FAST = {"aco": {"n_ants": 10, "n_iterations": 10, "resolution": 2.0}, "astar": {"resolution": 2.0},
        "rrt_star": {"max_iterations": 3000}, "informed_rrt_star": {"max_iterations": 3000}}


def _opts(name):
    declared = {p.name for p in planners.get(name).params}
    return {k: v for k, v in FAST.get(name, {}).items() if k in declared}


def _world():
    return World((0, 0, 0), (120, 120, 80),
                 [Box((40, 20, 0), (60, 100, 60)),
                  Prism(([[75, 60], [90, 65], [85, 85], [72, 80]],), 0, 70)],
                 start=(10, 10, 5), goal=(110, 110, 5))


def _inflated(world, c):
    """The world with boxes grown by c along every axis (L-infinity): a path outside them
    keeps a Euclidean distance >= c from every box."""
    obs = [Box(b.lo - c, b.hi + c) for b in world.obstacles if isinstance(b, Box)]
    return World(world.lo - c, world.hi + c, obs)


def _prism_clearance_ok(path, prism, c):
    """The part of every segment within [zmin - c, zmax + c] keeps a horizontal distance
    >= c from the footprint (shapely): the rule the kernels enforce, which implies a 3D
    distance >= c."""
    poly = Polygon(prism.footprint)
    z0, z1 = prism.zmin - c, prism.zmax + c
    for p, q in zip(path[:-1], path[1:]):
        g = xy_piece_in_slab(p, q, z0, z1)
        if g is not None and g.distance(poly) < c - 1e-9:
            return False
    return True


@pytest.mark.parametrize("name", planners.names())
def test_every_planner_respects_ceiling_and_clearance(name):
    w = _world()
    c, ceiling = 3.0, 40.0
    r = uavplan.plan(w, method=name, seed=2, ceiling_m=ceiling, clearance_m=c, **_opts(name))
    assert r.success, (name, r.message)
    assert r.params["ceiling_m"] == ceiling and r.params["clearance_m"] == c
    for path in [r.path] + ([r.smoothed_path] if r.smoothed_path is not None else []):
        assert path[:, 2].max() <= ceiling
        assert first_bad_segment(_inflated(w, c), path) == -1, name
        assert _prism_clearance_ok(path, w.prisms[0], c), name
        assert first_bad_segment(w, path) == -1


def test_no_fly_zone_is_avoided_and_recorded(tmp_path):
    w = World((0, 0, 0), (100, 100, 60), [], start=(5, 50, 10), goal=(95, 50, 10))
    zone = {"type": "prism", "footprint": [[40, 20], [60, 20], [60, 80], [40, 80]], "zmin": 0, "zmax": 60}
    f = tmp_path / "zones.json"
    f.write_text(json.dumps({"zones": [zone]}))
    assert w.segment_free(w.start, w.goal)  # without the zone the straight line is free
    assert not w.replace(obstacles=[Prism((zone["footprint"],), 0, 60)]).segment_free(w.start, w.goal)
    for nf in (str(f), [zone], [Prism((zone["footprint"],), 0, 60)]):
        r = uavplan.plan(w, method="drrt", seed=0, no_fly=nf)
        assert r.success
        assert r.params["no_fly"] == [Prism((zone["footprint"],), 0, 60).to_dict()]
        wz = w.replace(obstacles=[Prism((zone["footprint"],), 0, 60)])
        assert first_bad_segment(wz, r.path) == -1 and first_bad_segment(wz, r.smoothed_path) == -1
    with pytest.raises(InputError, match="inside no-fly zone 0"):
        uavplan.plan(w, (50, 50, 10), (95, 50, 10), method="rrt", no_fly=[zone])


def test_limits_refuse_impossible_tasks():
    w = _world()
    with pytest.raises(InputError, match="above the ceiling"):
        uavplan.plan(w, (10, 10, 50), (110, 110, 5), method="rrt", ceiling_m=40)
    with pytest.raises(InputError, match="within the clearance"):
        uavplan.plan(w, (38, 50, 5), (110, 110, 5), method="rrt", clearance_m=3)
    with pytest.raises(InputError, match="ceiling_m"):
        uavplan.plan(w, method="rrt", ceiling_m=-5)
    with pytest.raises(InputError, match="clearance_m"):
        uavplan.plan(w, method="rrt", clearance_m="wide")
    with pytest.raises(InputError, match="no_fly zone 0"):
        uavplan.plan(w, method="rrt", no_fly=[{"type": "cone"}])


def test_cli_airspace_options(tmp_path):
    w = _world()
    wf = tmp_path / "w.json"
    w.to_json(wf)
    zones = tmp_path / "zones.json"
    zones.write_text(json.dumps([{"type": "box", "min": [90, 0, 0], "max": [100, 30, 80]}]))
    out = tmp_path / "r.json"
    proc = run_cli("plan", "--world", wf, "--planner", "rrt", "--ceiling", "45", "--clearance", "2",
                   "--no-fly", zones, "--out", out)
    assert proc.returncode == 0, proc.stderr
    d = json.loads(out.read_text())
    assert d["params"]["ceiling_m"] == 45 and d["params"]["clearance_m"] == 2
    assert d["params"]["no_fly"][0]["type"] == "box"
    assert max(p[2] for p in d["path"]) <= 45


@pytest.mark.parametrize("text, msg", [
    ('{"zones": [{"type": "prism", "footprint": [[0, 0], [1, 0]], "zmin": 0, "zmax": 5}]}', "zone 0: prism ring 0"),
    ('{"zones": [{"type": "box", "min": [0, 0, 0]}]}', "zone 0: a box needs"),
    ('{"areas": []}', "needs a 'zones'"),
    ('{"zones": 4}', "must be a list"),
    ('[{"type": "prism"', "malformed JSON"),
])
def test_malformed_no_fly_file_gives_one_line_error(tmp_path, text, msg):
    f = tmp_path / "zones.json"
    f.write_text(text)
    out = tmp_path / "r.json"
    proc = run_cli("plan", "--planner", "rrt", "--no-fly", f, "--out", out)
    assert_one_line_error(proc, str(f), msg)
    assert not out.exists()


def test_clearance_on_a_voxel_world():
    from uavplan.world.model import VoxelGrid

    occ = np.zeros((30, 30, 10), np.uint8)
    occ[10:20, 0:22, :] = 1  # a wall with a gap at the top end in y
    w = World((0, 0, 0), (30, 30, 10), voxels=VoxelGrid(occ), start=(3, 3, 2), goal=(27, 3, 2))
    c = 1.5
    r = uavplan.plan(w, method="rrt", seed=0, clearance_m=c)
    assert r.success
    cubes = [Box(np.array(ijk) - c, np.array(ijk) + 1 + c) for ijk in np.argwhere(occ)]
    grown = World((-5, -5, -5), (35, 35, 15), cubes)
    for path in (r.path, r.smoothed_path):
        assert first_bad_segment(grown, path) == -1
        assert path[:, 1].max() >= 22 + c  # it went round the end of the wall, clear of it


def test_geojson_no_fly_zones_in_lon_lat(tmp_path):
    pytest.importorskip("pyproj", reason="lon/lat zones need pyproj (extra [geo])")
    from uavplan.export.geo import LocalFrame

    origin = {"lat": 52.0, "lon": 4.36, "alt_m": 0.0}
    w = World((0, 0, 0), (100, 100, 60), [], start=(5, 50, 10), goal=(95, 50, 10), origin=origin)
    fr = LocalFrame.from_origin(origin)
    ring = [[40, 20], [60, 20], [60, 80], [40, 80], [40, 20]]
    lon, lat = fr.xy_to_lonlat([p[0] for p in ring], [p[1] for p in ring])
    gj = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "stadium", "upper_m": 45},
         "geometry": {"type": "Polygon", "coordinates": [[[a, b] for a, b in zip(lon, lat)]]}}]}
    f = tmp_path / "zones.geojson"
    f.write_text(json.dumps(gj))
    r = uavplan.plan(w, method="drrt", seed=0, no_fly=str(f))
    assert r.success
    (z,) = r.params["no_fly"]
    assert z["zmin"] == 0 and z["zmax"] == 45
    assert Polygon(z["footprint"]).area == pytest.approx(1200.0, rel=1e-6)
    wz = w.replace(obstacles=[Prism((z["footprint"],), 0, 45)])
    assert first_bad_segment(wz, r.path) == -1 and first_bad_segment(wz, r.smoothed_path) == -1
    with pytest.raises(InputError, match="geo-referenced world"):
        uavplan.plan(w.replace(origin=None), method="rrt", no_fly=str(f))
    gj["features"][0]["geometry"] = {"type": "Point", "coordinates": [4.36, 52.0]}
    f.write_text(json.dumps(gj))
    with pytest.raises(InputError, match="zone 0: a no-fly zone must be a Polygon"):
        uavplan.plan(w, method="rrt", no_fly=str(f))
