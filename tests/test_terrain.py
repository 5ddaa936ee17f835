"""Terrain from a DEM: synthetic GeoTIFFs (a hill, a valley) in EPSG:3067; the path keeps
its clearance from the real ground, the AGL ceiling follows the ground, buildings stand on
it, exported AMSL altitudes match the DEM.  Checked against the analytic ground (pyproj and
numpy here, not uavplan's terrain code)."""

import json

import numpy as np
import pytest

import uavplan
from cli_util import run_cli
from uavplan.world.model import Prism, World

rasterio = pytest.importorskip("rasterio", reason="--dem needs rasterio (extra [terrain])")
pyproj = pytest.importorskip("pyproj", reason="geo-referencing needs pyproj (extra [geo])")
pytest.importorskip("shapely", reason="the building check uses shapely")
from affine import Affine  # noqa: E402  - rasterio's dependency
from shapely.geometry import Polygon  # noqa: E402

from shapely_check import xy_piece_in_slab  # noqa: E402

ORIGIN = {"lat": 60.17, "lon": 24.94, "alt_m": 10.0}
AEQD = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={ORIGIN['lat']!r} +lon_0={ORIGIN['lon']!r} +datum=WGS84 +units=m")
TO_LL = pyproj.Transformer.from_crs(AEQD, "EPSG:4326", always_xy=True)
LL_TO_TM = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:3067", always_xy=True)
X0, Y0 = LL_TO_TM.transform(ORIGIN["lon"], ORIGIN["lat"])


def _tm(xy):
    lon, lat = TO_LL.transform(xy[:, 0], xy[:, 1])
    return np.column_stack(LL_TO_TM.transform(lon, lat))


def hill(X, Y, amp):
    """Ground AMSL at EPSG:3067 X, Y: 10 m plus a Gaussian bump (amp < 0: a valley) at local (150, 100)."""
    return 10.0 + amp * np.exp(-((X - X0 - 150) ** 2 + (Y - Y0 - 100) ** 2) / (2 * 45.0 ** 2))


def _transform(west, north, px):
    return Affine(px, 0.0, west, 0.0, -px, north)  # north-up pixels of px metres


def write_dem(path, amp, px=5.0):
    west, north = X0 - 100, Y0 + 300
    cols, rows = int(500 / px), int(400 / px)
    cx = west + px * (np.arange(cols) + 0.5)
    cy = north - px * (np.arange(rows) + 0.5)
    Z = hill(cx[None, :], cy[:, None], amp).astype("float32")
    with rasterio.open(path, "w", driver="GTiff", height=rows, width=cols, count=1, dtype="float32",
                       crs="EPSG:3067", transform=_transform(west, north, px)) as ds:
        ds.write(Z, 1)
    return str(path)


def _ground(P, amp):
    T = _tm(np.asarray(P)[:, :2])
    return hill(T[:, 0], T[:, 1], amp) - ORIGIN["alt_m"]


def _dense(path, step=0.5):
    P = np.asarray(path, float)
    out = [P[:1]]
    for a, b in zip(P[:-1], P[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


FOOT = [[140, 85], [160, 85], [160, 115], [140, 115]]


def _world():
    return World((0, 0, 0), (300, 200, 60), [Prism((FOOT,), 0, 15)], origin=ORIGIN)


def _geo(x, y, alt):
    lon, lat = TO_LL.transform(x, y)
    return uavplan.GeoPoint(lat, lon, alt)


def test_hill_clearance_buildings_and_export(tmp_path):
    dem = write_dem(tmp_path / "hill.tif", 40.0)
    w = _world()
    r = uavplan.plan(w, _geo(10, 100, 10), _geo(290, 100, 10), method="drrt_plus", seed=1, dem=dem,
                     clearance_m=2.0, ceiling_m=100)
    assert r.success, r.message
    g_start = _ground(r.start[None], 40.0)[0]
    assert r.start[2] == pytest.approx(g_start + 10, abs=0.05)  # AGL start on the real ground
    for path in (r.path, r.smoothed_path):
        D = _dense(path)
        assert np.all(D[:, 2] >= _ground(D, 40.0) + 2.0 - 0.1)
        # the building stands on the hill: its top is 15 m above the highest ground under it
        top = 15 + _ground(np.array(FOOT, float), 40.0).max() + 1.0
        foot = Polygon(FOOT)
        for a, b in zip(path[:-1], path[1:]):
            piece = xy_piece_in_slab(a, b, -100, top)
            assert piece is None or piece.distance(foot) > 1.99
    line = _dense(np.array([r.start, r.goal]))
    assert np.any(line[:, 2] < _ground(line, 40.0))  # the check has teeth: the straight line is in the hill
    # export: AMSL = DEM + AGL at the start; relative altitudes above the ground under the start
    rf = tmp_path / "r.json"
    r.save(rf, world=w)
    for fmt in ("csv", "plan", "kml"):
        p = run_cli("export", rf, "--format", fmt, "--out", tmp_path / f"m.{fmt}")
        assert p.returncode == 0, p.stderr
    rows = np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1, usecols=(4, 5, 6))
    X, Y = LL_TO_TM.transform(rows[0, 1], rows[0, 0])
    assert rows[0, 2] == pytest.approx(hill(X, Y, 40.0) + 10, abs=0.1)
    plan = json.loads((tmp_path / "m.plan").read_text())
    assert plan["mission"]["plannedHomePosition"][2] == pytest.approx(hill(X, Y, 40.0), abs=0.1)
    assert plan["mission"]["items"][0]["Altitude"] == pytest.approx(10, abs=0.05)
    assert "DEM" in (tmp_path / "m.kml").read_text()


def test_valley_ceiling_follows_the_ground(tmp_path):
    dem = write_dem(tmp_path / "valley.tif", -30.0)
    w = World((0, 0, 0), (300, 200, 60), [Prism(([[120, 0], [180, 0], [180, 200], [120, 200]],), 0, 12)],
              origin=ORIGIN)  # a long block across the valley floor: it must be flown over
    r = uavplan.plan(w, _geo(10, 100, 20), _geo(290, 100, 20), method="drrt_plus", seed=2, dem=dem,
                     ceiling_m=25, clearance_m=1.0)
    assert r.success, r.message
    for path in (r.path, r.smoothed_path):
        D = _dense(path)
        agl = D[:, 2] - _ground(D, -30.0)
        assert np.all(agl <= 25 + 0.1) and np.all(agl >= 1.0 - 0.1)
    assert r.params["ceiling_reference"].startswith("AGL")


def test_fly_keeps_off_the_ground(tmp_path):
    """The flown curve (corners rounded by fly) is checked in the world on the DEM: every
    sample and every chord between samples keeps the clearance above the analytic ground;
    a result whose DEM is gone cannot be flown unchecked (exit 2, no file)."""
    dem = write_dem(tmp_path / "hill.tif", 40.0)
    w = _world()
    r = uavplan.plan(w, _geo(10, 100, 10), _geo(290, 100, 10), method="drrt_plus", seed=1, dem=dem,
                     clearance_m=2.0, ceiling_m=100)
    assert r.success, r.message
    f = uavplan.fly(r, world=w)
    assert f.success, f.message
    D = _dense(f.trajectory.p, 0.5)
    assert np.all(D[:, 2] >= _ground(D, 40.0) + 2.0 - 0.1)
    # the world fly rounds corners in holds the hill: 1 m above its top is not free there
    from uavplan.flight.fly import _airspace_world

    q = np.array([[100.0, 100.0, _ground(np.array([[100.0, 100.0]]), 40.0)[0] + 1.0]])
    assert w.points_free(q).all() and not _airspace_world(w, r.params).points_free(q).any()
    rf = tmp_path / "r.json"
    r.save(rf, world=w)
    assert run_cli("fly", rf, "--out", tmp_path / "ok.csv").returncode == 0
    (tmp_path / "hill.tif").unlink()
    p = run_cli("fly", rf, "--out", tmp_path / "t.csv")
    assert p.returncode == 2 and "does not exist" in p.stderr and not (tmp_path / "t.csv").exists()
    assert len(p.stderr.strip().splitlines()) == 1


def test_flat_ground_stated_without_dem(tmp_path):
    w = _world()
    r = uavplan.plan(w, (10, 100, 20), (290, 100, 20), method="drrt_plus")
    rf = tmp_path / "r.json"
    r.save(rf, world=w)
    p = run_cli("export", rf, "--format", "kml", "--out", tmp_path / "m.kml")
    assert p.returncode == 0 and "flat" in p.stdout
    assert "flat" in (tmp_path / "m.kml").read_text()
    p = run_cli("export", rf, "--format", "geojson", "--out", tmp_path / "m.geojson")
    assert "flat" in json.loads((tmp_path / "m.geojson").read_text())["features"][0]["properties"]["ground"]


def test_bad_dem(tmp_path):
    f = tmp_path / "x.tif"
    f.write_text("not a tiff")
    with pytest.raises(uavplan.InputError, match="GeoTIFF"):
        uavplan.plan(_world(), (10, 100, 20), (290, 100, 20), method="drrt_plus", dem=f)
    small = tmp_path / "s.tif"
    with rasterio.open(small, "w", driver="GTiff", height=4, width=4, count=1, dtype="float32", crs="EPSG:3067",
                       transform=_transform(X0, Y0 + 20, 5)) as ds:
        ds.write(np.zeros((4, 4), "float32"), 1)
    with pytest.raises(uavplan.InputError, match="outside the DEM"):
        uavplan.plan(_world(), (10, 100, 20), (290, 100, 20), method="drrt_plus", dem=small)


def _hill_view(tmp_path):
    """A hill mission with a via point and a no-fly box, planned on the DEM, saved, and its
    viewer figure; returns (result dict, figure, csv rows, dem)."""
    from uavplan.viz import viewer

    dem = write_dem(tmp_path / "hill.tif", 40.0)
    w = _world()
    zone = {"type": "box", "min": [200, 140, -50], "max": [240, 200, 200]}
    r = uavplan.plan(w, _geo(10, 100, 10), _geo(290, 100, 10), method="drrt_plus", seed=1, dem=dem,
                     clearance_m=2.0, ceiling_m=100, via=[(150, 170, 70)], no_fly=[zone])
    assert r.success, r.message
    wf = tmp_path / "w.json"
    w.to_json(wf)
    rf = tmp_path / "r.json"
    r.save(rf, world=str(wf))
    assert run_cli("export", rf, "--format", "csv", "--out", tmp_path / "m.csv").returncode == 0
    rows = np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1, usecols=(4, 5, 6))
    d = viewer.load_result(rf)
    return d, viewer.build_figure(w, [d]), rows, w


def test_viewer_draws_the_ground_profile_and_the_exported_waypoints(tmp_path):
    from uavplan.export.geo import LocalFrame

    d, fig, rows, w = _hill_view(tmp_path)
    names = [t.name for t in fig.data]
    assert "ground (DEM)" in names and any(n.endswith("ground profile") for n in names), names
    # the ground profile is the analytic ground under the track (bilinear between 5 m pixels
    # of a 45 m Gaussian: within 0.15 m), and it follows the track
    prof = next(t for t in fig.data if t.name.endswith("ground profile"))
    P = np.column_stack([prof.x, prof.y])
    assert np.abs(np.asarray(prof.z) - _ground(P, 40.0)).max() < 0.15
    track = np.asarray(d["smoothed_path"])[:, :2]
    assert np.linalg.norm(P[0] - track[0]) < 1e-6 and np.linalg.norm(P[-1] - track[-1]) < 1e-6
    assert len(P) > 2 * len(track)  # sampled between the vertices, where the hill is
    # the hill surface spans the world and matches the analytic ground at its nodes
    surf = next(t for t in fig.data if t.name == "ground (DEM)")
    X, Y = np.meshgrid(surf.x, surf.y)
    Z = np.asarray(surf.z)
    assert np.abs(Z - _ground(np.column_stack([X.ravel(), Y.ravel()]), 40.0).reshape(Z.shape)).max() < 0.15
    # the building is drawn standing on the hill, as it was planned around
    b = next(t for t in fig.data if t.name.startswith("buildings"))
    top = 15 + _ground(np.array(FOOT + [[150, 100]], float), 40.0).max()  # the hill's top is under it
    assert top - 0.15 <= max(b.z) <= top + 1.0
    # the exported waypoint markers are the CSV's waypoints (lat/lon/AMSL back to local)
    wp = next(t for t in fig.data if t.name.endswith("exported waypoints"))
    local = LocalFrame.from_origin(ORIGIN).from_geo(rows)
    assert np.allclose(np.column_stack([wp.x, wp.y, wp.z]), local, atol=0.01)
    assert any(n.endswith("via points (flown order)") for n in names) and any("no-fly" in n for n in names)


def test_view_fly_export_refuse_a_changed_dem(tmp_path):
    d, _, _, _ = _hill_view(tmp_path)
    rf = tmp_path / "r.json"
    assert json.loads(rf.read_text())["params"]["dem_fingerprint"].startswith("sha256:")
    with rasterio.open(tmp_path / "hill.tif", "r+") as ds:
        ds.write(ds.read(1) + 0.5, 1)
    for args in (("export", rf, "--format", "kml", "--out", tmp_path / "x.kml"),
                 ("view", rf, "--out", tmp_path / "x.html"),
                 ("view", rf, "--world", tmp_path / "w.json", "--out", tmp_path / "x.html"),
                 ("fly", rf, "--out", tmp_path / "x.json")):
        p = run_cli(*args)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, (args, p.stderr)
        assert "DEM" in p.stderr and "changed since planning" in p.stderr, p.stderr
    assert not any((tmp_path / f).exists() for f in ("x.kml", "x.html", "x.json"))


def test_ground_cells_are_merged_and_stay_conservative(tmp_path):
    """The ground's boxes cover every cell at or above the highest bilinear ground in it
    (checked on a dense sample against the analytic ground), with far fewer boxes than cells."""
    from uavplan.terrain import load_terrain, terrain_world

    dem = write_dem(tmp_path / "hill.tif", 40.0)
    w = _world()
    t = load_terrain(dem, ORIGIN, (w.lo[:2], w.hi[:2]))
    tw = terrain_world(w, t, None, 5.0)
    assert terrain_world(w, t, None, 5.0) is tw  # cached
    ground = [o for o in tw.obstacles[len(w.obstacles):]]
    n_cells = 60 * 40
    assert len(ground) < n_cells / 2, len(ground)  # (a steep 40 m hill: the flat around it merges)
    xs, ys = np.meshgrid(np.linspace(0.2, 299.8, 301), np.linspace(0.2, 199.8, 201))
    P = np.column_stack([xs.ravel(), ys.ravel()])
    g = _ground(P, 40.0)
    top = np.full(len(P), -np.inf)
    for b in ground:
        inside = (P[:, 0] >= b.lo[0]) & (P[:, 0] <= b.hi[0]) & (P[:, 1] >= b.lo[1]) & (P[:, 1] <= b.hi[1])
        top[inside] = np.maximum(top[inside], b.hi[2])
    assert np.all(top >= g - 0.15), (top - g).min()  # bilinear vs analytic: 0.15 m
    assert np.median(top - g) < 2.0  # and not wildly above it


from test_viewer import _check_page, chromium, needs_chromium  # noqa: E402,F401  (the Chromium helpers)


@needs_chromium
def test_airspace_and_ground_render_in_headless_chromium(chromium, tmp_path):  # noqa: F811
    from uavplan.viz import viewer

    d, fig, _, w = _hill_view(tmp_path)
    out = tmp_path / "view.html"
    viewer.write_view(out, w, [d], clearance_tube=True)
    n = len(viewer.build_figure(w, [d], clearance_tube=True).data)
    rep = _check_page(chromium, out, n)
    for name in ("ground (DEM)", "ground profile", "exported waypoints", "via points", "no-fly zones",
                 "clearance 2 m"):
        assert name in rep.probe["text"], name  # each layer has its legend entry on the page


def test_dem_sentinel_values_and_points_below_the_ground(tmp_path):
    # a no-data value the file does not declare (1e30 here) was taken for ground: the error
    # then blamed a building's height ("prism zmin/zmax ... beyond the largest coordinate")
    west, north = X0 - 100, Y0 + 300
    z = np.full((80, 100), 10.0, "float32")
    z[40, 50] = 1e30
    bad = tmp_path / "sentinel.tif"
    with rasterio.open(bad, "w", driver="GTiff", height=80, width=100, count=1, dtype="float32", crs="EPSG:3067",
                       transform=_transform(west, north, 5.0)) as ds:
        ds.write(z, 1)
    with pytest.raises(uavplan.InputError, match=r"sentinel.tif: the DEM holds an elevation of 1e\+30 m"):
        uavplan.plan(_world(), (10, 100, 20), (290, 100, 20), method="drrt_plus", dem=bad)
    # a start under the hill was "inside an obstacle", or "outside the bounds" below the world's old floor
    dem = write_dem(tmp_path / "hill.tif", 30.0)
    ground = float(_ground([(150.0, 100.0)], 30.0)[0])
    import re

    for z0 in (5.0, -5.0):
        with pytest.raises(uavplan.InputError, match=rf"start \[150.0, 100.0, {z0}\] is [0-9.]+ m below "
                                                     rf"the ground of the DEM hill.tif") as e:
            uavplan.plan(_world(), (150, 100, z0), (290, 100, 20), method="drrt_plus", dem=dem)
        depth = float(re.search(r"is ([0-9.]+) m below", str(e.value)).group(1))
        assert depth == pytest.approx(ground - z0, abs=0.2)  # bilinear on 5 m pixels against the analytic hill
    with pytest.raises(uavplan.InputError, match="goal .* below the ground"):
        uavplan.plan(_world(), (10, 100, 20), (150, 100, ground - 0.5), method="drrt_plus", dem=dem)
    # an AMSL geo point under the ground: it said "outside the world bounds", with a hint to
    # read it as metres
    lon, lat = TO_LL.transform(150.0, 100.0)
    with pytest.raises(uavplan.InputError, match=r"start \[.*\] is [0-9.]+ m below the ground of the DEM"):
        uavplan.plan(_world(), uavplan.GeoPoint(lat, lon, 5.0, "AMSL"), (290, 100, 20), dem=dem)
    # over the AGL ceiling: it said "inside an obstacle" (the sky boxes)
    with pytest.raises(uavplan.InputError, match=r"is [0-9.]+ m above the ground of the DEM hill.tif, over the "
                                                 r"ceiling of 60 m above it"):
        uavplan.plan(_world(), (10, 100, _ground([(10.0, 100.0)], 30.0)[0] + 70), (290, 100, 20), dem=dem,
                     ceiling_m=60)
    # just above the ground on the slope but inside its terrain cell's block: the cause is said
    from uavplan.terrain import load_terrain

    g = float(load_terrain(dem, ORIGIN).ground_z([[122.0, 65.0]])[0])
    with pytest.raises(uavplan.InputError, match=r"inside an obstacle \(the ground as modelled: the 10 m terrain "
                                                 r"cell under it is a block up to its highest ground"):
        uavplan.plan(_world(), (122, 65, g + 0.05), (290, 100, 20), dem=dem)


@pytest.mark.parametrize("lay", [(0, 30, "AGL", None), (20, 60, "AGL", None), (0, 60, "AMSL", "AGL")])
def test_geozone_agl_limits_stand_on_the_dem_ground(tmp_path, lay):
    # AGL limits were measured from the origin's flat ground: over a 40 m hill a 0-30 m AGL
    # prohibited strip ended 10 m above the origin while the ground rose to 50 m, and the
    # planned path flew through it (found by the fuzzing helper, exit 0)
    from geozone_util import layer, polygon_zone, write_zones

    lower, upper, ref, upper_ref = lay
    dem = write_dem(tmp_path / "hill.tif", 40.0)
    w = World((0, 0, 0), (300, 200, 120), [], origin=ORIGIN)
    strip = [(130, -10), (170, -10), (170, 210), (130, 210)]  # across the whole world, over the hill
    zf = write_zones(tmp_path / "z.json", [polygon_zone("HILL", ORIGIN, strip, layer(lower, upper, ref,
                                                                                     upper_ref=upper_ref))])
    r = uavplan.plan(w, (10, 100, 10), (290, 100, 30), method="drrt_plus", seed=0, dem=dem, geozones=zf,
                     at="2025-06-01T12:00:00Z")
    assert r.success, r.message
    for path in (r.path, r.smoothed_path):
        D = _dense(path, 0.1)
        g = _ground(D, 40.0)  # the analytic hill (the DEM samples it on 5 m pixels)
        agl_or_amsl = lambda ref_: D[:, 2] - g if ref_ == "AGL" else D[:, 2] + ORIGIN["alt_m"]  # noqa: E731
        in_strip = (D[:, 0] > 130) & (D[:, 0] < 170)
        inside = in_strip & (agl_or_amsl(ref) > lower + 0.3) & (agl_or_amsl(upper_ref or ref) < upper - 0.3)
        assert not inside.any(), D[inside][:3]
        assert np.all(D[:, 2] >= g - 0.1)  # and above the ground
    note = r.params["geozones"]["ground"]
    assert "DEM" in note and "hill.tif" in note


def test_odd_api_inputs_on_a_dem_are_input_errors(tmp_path):
    # each was a bare TypeError / ValueError / AttributeError, or accepted
    from uavplan.terrain import load_terrain

    dem = write_dem(tmp_path / "hill.tif", 40.0)
    w = _world()
    for bad in (3, ["hill.tif"], b"hill.tif"):
        with pytest.raises(uavplan.InputError, match="dem must be the path of a GeoTIFF"):
            uavplan.plan(w, (10, 100, 60), (290, 100, 60), dem=bad)
    for bad in (5, None):
        with pytest.raises(uavplan.InputError, match="a DEM is the path of a GeoTIFF"):
            load_terrain(bad, ORIGIN)
    for bounds in ((1, 2, 3), ((0, 0), (float("nan"), 1))):
        with pytest.raises(uavplan.InputError, match="bounds must be"):
            load_terrain(dem, ORIGIN, bounds)
    with pytest.raises(uavplan.InputError, match="lat, lon and alt_m must be numbers"):
        load_terrain(dem, {**ORIGIN, "alt_m": "y"})
    t = load_terrain(dem, f"{ORIGIN['lat']},{ORIGIN['lon']},{ORIGIN['alt_m']}")  # an origin as text
    assert t.ground_z([[150.0, 100.0, 7.0]])[0] == pytest.approx(t.ground_z([[150.0, 100.0]])[0])
    with pytest.raises(uavplan.InputError, match="terrain_cell_m"):
        uavplan.plan(w, (10, 100, 60), (290, 100, 60), dem=dem, terrain_cell_m=True)
    r = uavplan.plan(w, (10, 100, 60), (290, 100, 60), dem=dem, terrain_cell_m=np.float32(20))
    assert r.success and r.params["terrain_cell_m"] == 20.0
    # a via point under the hill is named as start and goal are (it was "inside an obstacle")
    with pytest.raises(uavplan.InputError, match=r"via 1 \[150.0, 100.0, 20.0\] is [0-9.]+ m below the ground"):
        uavplan.plan(w, (10, 100, 60), (290, 100, 60), dem=dem, via=[(150, 100, 20)])
    # via as an array (its truth was ambiguous), return_home as text (taken for True)
    r = uavplan.plan(w, (10, 100, 60), (290, 100, 60), dem=dem, via=np.array([[150.0, 30.0, 70.0]]))
    assert r.success and r.extra["mission"]["stop_names"][1] == "via 1"
    with pytest.raises(uavplan.InputError, match="return_home must be True or False"):
        uavplan.plan(w, (10, 100, 60), (290, 100, 60), return_home="no")
