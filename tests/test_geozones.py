"""ED-318 / ED-269 UAS geographical zones: reading, time applicability, heights, and
planned paths that stay out of active prohibited zones (checked with shapely, in lon/lat
mapped by pyproj directly)."""

import json
import re

import numpy as np
import pytest

import uavplan
from cli_util import assert_one_line_error, run_cli
from uavplan.errors import InputError
from uavplan.world.model import Prism, World

pytest.importorskip("shapely", reason="geozones need shapely (extra [geo])")
pytest.importorskip("pyproj", reason="geozones need pyproj (extra [geo])")
from shapely.geometry import Point, Polygon  # noqa: E402

from geozone_util import circle_zone, layer, local_to_lonlat, polygon_zone, write_zones  # noqa: E402
from shapely_check import xy_piece_in_slab  # noqa: E402

from uavplan.geozones import (geozones_for_plan, parse_geozones, parse_periods, read_geozones,  # noqa: E402
                              zone_obstacles)

ORIGIN = {"lat": 60.1640, "lon": 24.9348, "alt_m": 12.0}
NOON, NIGHT = "2026-06-01T12:00:00Z", "2026-06-01T22:00:00Z"
DAYTIME = [{"startDateTime": "2026-01-01T00:00:00Z", "endDateTime": "2026-12-31T23:59:59Z",
            "schedule": [{"day": ["ANY"], "startTime": "08:00:00Z", "endTime": "18:00:00Z"}]}]


def _world():
    return World((0, 0, 0), (400, 400, 100), [Prism(([[180, 40], [220, 40], [220, 120], [180, 120]],), 0, 40)],
                 start=(20, 200, 20), goal=(380, 200, 20), origin=ORIGIN)


def _examples(shared_data):
    return shared_data / "geozones" / "ed318" / "examples"


def test_every_ed318_example(shared_data):
    ex = _examples(shared_data)
    files = sorted(p.name for p in ex.glob("*.json"))
    assert len(files) == 9
    got = {}
    for name in files:
        d = json.loads((ex / name).read_text())
        if name.startswith("PartialExample_TimePeriod"):
            got[name] = len(parse_periods(d))
        elif name.startswith(("PartialExample_GeoZoneProperties", "PartialExample_ZoneAuthority")):
            with pytest.raises(InputError, match="needs a 'features' list"):
                read_geozones(ex / name)  # fragments, not zone files: said so in one line
            got[name] = "fragment"
        elif name.startswith("Invalid"):
            with pytest.raises(InputError) as e:
                read_geozones(ex / name)
            msg = str(e.value)
            assert "\n" not in msg
            for needle in ("metadata.validFrom", "REQ_AUTHORISATION", "lang"):
                assert needle in msg, msg
            got[name] = "invalid"
        else:
            zs = read_geozones(ex / name)
            got[name] = [(z.identifier, z.type, len(z.volumes)) for z in zs]
    assert got["Example_Collection.json"] == [("NFZ6547", "REQ_AUTHORIZATION", 2), ("ABC1234", "PROHIBITED", 1)]
    assert got["Example_GeoZone_Circle.json"] == [("ABC1234", "PROHIBITED", 1)]
    assert got["PartialExample_TimePeriod.json"] == 1
    circle = read_geozones(ex / "Example_GeoZone_Circle.json")[0].volumes[0]
    assert circle.radius_m == 3500 and (circle.lower_m, circle.upper_m) == (50, 150)


def test_invalid_example_one_line_cli(shared_data, tmp_path):
    w = tmp_path / "w.json"
    _world().to_json(w)
    p = run_cli("import", "geozones", _examples(shared_data) / "InvalidExample_GeoZone_2_Layers.json",
                "--world", w, "--out", tmp_path / "z.json")
    assert_one_line_error(p, "validFrom", "REQ_AUTHORISATION")
    assert not (tmp_path / "z.json").exists()


def test_schedule_active_by_time(tmp_path):
    f = write_zones(tmp_path / "z.json", [polygon_zone("T1", ORIGIN, [(150, 150), (250, 150), (250, 250), (150, 250)],
                                                       layer(0, 120), periods=DAYTIME)])
    zs = read_geozones(f)
    w = _world()
    on, _, rep_on = zone_obstacles(zs, w, NOON)
    off, _, rep_off = zone_obstacles(zs, w, NIGHT)
    late, _, _ = zone_obstacles(zs, w, "2027-06-01T12:00:00Z")  # after the period's end
    assert len(on) == 1 and off == [] and late == []
    assert "not active" in rep_off.rows[0][2] and "avoided" in rep_on.rows[0][2]
    # a window wrapping midnight, on Sundays only (2026-06-07 is a Sunday)
    per = parse_periods({"schedule": [{"day": ["SUN"], "startTime": "22:00:00Z", "endTime": "02:00:00Z"}]})[0]
    from uavplan.geozones import parse_datetime as pd
    assert per.active(pd("2026-06-07T23:30:00Z")) and per.active(pd("2026-06-07T01:00:00Z"))
    assert not per.active(pd("2026-06-07T12:00:00Z")) and not per.active(pd("2026-06-08T23:30:00Z"))


def test_agl_amsl_feet(tmp_path):
    sq = [(150, 150), (250, 150), (250, 250), (150, 250)]
    f = write_zones(tmp_path / "z.json", [
        polygon_zone("AGL", ORIGIN, sq, layer(10, 60)),
        polygon_zone("AMSL", ORIGIN, sq, layer(10, 60, "AMSL")),
        polygon_zone("FT", ORIGIN, sq, layer(0, 200, uom="ft")),
        polygon_zone("MIX", ORIGIN, sq, layer(5, 70, "AGL", upper_ref="AMSL"))])
    prisms, recs, rep = zone_obstacles(read_geozones(f), _world(), NOON)
    z = {r["identifier"]: (r["zmin"], r["zmax"]) for r in recs}
    assert z["AGL"] == (10, 60)
    assert z["AMSL"] == pytest.approx((10 - 12.0, 60 - 12.0))  # ground at the origin's 12 m AMSL
    assert z["FT"] == pytest.approx((0, 200 * 0.3048))
    assert z["MIX"] == pytest.approx((5, 70 - 12.0))
    assert "12.00 m AMSL" in rep.ground_note


def test_circle_contains_the_true_circle(tmp_path):
    f = write_zones(tmp_path / "z.json", [circle_zone("C", ORIGIN, (200, 200), 50, layer(0, 120))])
    prisms, recs, _ = zone_obstacles(read_geozones(f), _world(), NOON)
    poly = Polygon(prisms[0].rings[0])
    assert poly.contains(Point(200, 200).buffer(49.99, quad_segs=64))
    assert Point(200, 200).buffer(51.0).contains(poly)
    assert recs[0]["shape"] == "circle" and recs[0]["radius_m"] == 50


def test_conditional_reported_then_avoided(tmp_path):
    f = write_zones(tmp_path / "z.json", [polygon_zone("A", ORIGIN, [(150, 150), (250, 150), (250, 250), (150, 250)],
                                                       layer(0, 120), ztype="REQ_AUTHORIZATION")])
    zs = read_geozones(f)
    p0, _, rep = zone_obstacles(zs, _world(), NOON)
    p1, _, _ = zone_obstacles(zs, _world(), NOON, avoid_conditional=True)
    assert p0 == [] and "authorisation" in rep.rows[0][2] and len(p1) == 1


def test_bad_zone_files(tmp_path):
    w = _world()
    base = polygon_zone("B", ORIGIN, [(150, 150), (250, 150), (250, 250)], layer(0, 120))
    for mutate, needle in ((lambda f: f["geometry"]["layer"].update(uom="yd"), "uom"),
                           (lambda f: f["geometry"]["layer"].update(upper=float("nan")), "upper"),
                           (lambda f: f["geometry"]["layer"].update(upperReference="FL"), "upperReference"),
                           (lambda f: f["geometry"].update(type="LineString"), "LineString"),
                           (lambda f: f["properties"].pop("identifier"), "identifier"),
                           (lambda f: f["geometry"]["layer"].update(lower=200), "must exceed"),
                           # silently "not active" or "outside the world" before: a prohibited
                           # zone switched off by a typo
                           (lambda f: f["properties"].update(limitedApplicability=[
                               {"startDateTime": "2030-01-01T00:00:00Z", "endDateTime": "2020-01-01T00:00:00Z"}]),
                            "endDateTime 2020-01-01T00:00:00[+]00:00 is not after startDateTime"),
                           (lambda f: f["geometry"].update(coordinates=[[f["geometry"]["coordinates"][0][0]] * 4]),
                            "polygon of zero area"),
                           (lambda f: f["geometry"].update(coordinates=[[[24.94, 60.16], [24.95, 60.17], [24.95, 60.16],
                                                                         [24.94, 60.17], [24.94, 60.16]]]),
                            "polygon of zero area [(]Self-intersection")):
        f = json.loads(json.dumps(base))
        mutate(f)
        with pytest.raises(InputError, match=needle):
            parse_geozones({"type": "FeatureCollection", "features": [f]}, "z.json")
    # two zones under one identifier: accepted before, so the zone report, the exports and
    # "inside geozone X" named either by the same name
    twin = polygon_zone("B", ORIGIN, [(300, 300), (350, 300), (350, 350)], layer(0, 120))
    with pytest.raises(InputError, match=r"features\[1\].properties.identifier: 'B' is already the identifier "
                                         r"of features\[0\]"):
        parse_geozones({"type": "FeatureCollection", "features": [base, twin]}, "z.json")
    f = json.loads(json.dumps(base))
    f["geometry"]["layer"].update(lowerReference="WGS84", upperReference="WGS84")
    with pytest.raises(InputError, match="WGS84"):
        zone_obstacles(parse_geozones({"type": "FeatureCollection", "features": [f]}), w, NOON)
    # through a plan, the error names the file as well as the zone (it did not)
    bad = tmp_path / "wgs84.json"
    bad.write_text(json.dumps({"type": "FeatureCollection", "features": [f]}))
    with pytest.raises(InputError, match=f"^{re.escape(str(bad))}: .*WGS84"):
        geozones_for_plan(str(bad), w, NOON)
    with pytest.raises(InputError, match="^--at must be"):  # not the file's error
        geozones_for_plan(str(bad), w, "tomorrow")
    with pytest.raises(InputError, match="origin"):
        zone_obstacles(parse_geozones({"type": "FeatureCollection", "features": [base]}),
                       World((0, 0, 0), (10, 10, 10)), NOON)
    with pytest.raises(InputError, match="--at"):
        zone_obstacles(parse_geozones({"type": "FeatureCollection", "features": [base]}), w, "tomorrow")


def test_ed269_reader():
    d = {"title": "x", "features": [{
        "identifier": "E1", "country": "FIN", "name": "E1", "type": "COMMON", "restriction": "REQ_AUTHORISATION",
        "geometry": [{"uomDimensions": "FT", "lowerLimit": 0, "lowerVerticalReference": "AGL", "upperLimit": 300,
                      "upperVerticalReference": "AGL",
                      "horizontalProjection": {"type": "Circle", "center": [24.94, 60.165], "radius": 40}}],
        "applicability": [{"permanent": "NO", "startDateTime": "2026-01-01T00:00:00Z",
                           "endDateTime": "2026-02-01T00:00:00Z"}]}]}
    big = json.loads(json.dumps(d))
    big["features"][0]["geometry"][0]["horizontalProjection"]["radius"] = 1e12
    with pytest.raises(InputError, match="circle radius must be a positive number of metres up to 1e6"):
        parse_geozones(big)
    z = parse_geozones(d)[0]
    assert z.type == "REQ_AUTHORIZATION" and z.volumes[0].upper_m == pytest.approx(300 * 0.3048)
    # a feature with no volume beside a good one: refused, not dropped without a word
    empty = json.loads(json.dumps(d["features"][0]))
    empty.update(identifier="E0", geometry=[])
    with pytest.raises(InputError, match=r"features\[0\].geometry: is empty"):
        parse_geozones({"features": [empty, d["features"][0]]})
    from uavplan.geozones import parse_datetime as pd
    assert z.active(pd("2026-01-15T00:00:00Z")) and not z.active(pd("2026-03-01T00:00:00Z"))


def _zones_of_test(origin):
    """Five zones: a wall across the direct line, a circle, a time-limited one, an
    authorisation-required one (not avoided), one with AMSL limits."""
    return [polygon_zone("WALL", origin, [(120, 60), (160, 60), (160, 340), (120, 340)], layer(0, 80)),
            circle_zone("RING", origin, (260, 200), 40, layer(0, 300, uom="ft")),
            polygon_zone("DAY", origin, [(300, 120), (340, 120), (340, 280), (300, 280)], layer(0, 120),
                         periods=DAYTIME),
            polygon_zone("AUTH", origin, [(60, 150), (90, 150), (90, 250), (60, 250)], layer(0, 120),
                         ztype="REQ_AUTHORIZATION"),
            polygon_zone("HIGH", origin, [(200, 250), (240, 250), (240, 300), (200, 300)], layer(10, 70, "AMSL"))]


def _check_outside(path, features, origin, at_noon=True):
    """Exact: no part of any segment lies inside an avoided zone (shapely, zone geometry
    rebuilt from the file's lon/lat with pyproj)."""
    import pyproj

    aeqd = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={origin['lat']!r} +lon_0={origin['lon']!r} "
                                 "+datum=WGS84 +units=m +no_defs")
    fwd = pyproj.Transformer.from_crs("EPSG:4326", aeqd, always_xy=True)
    checked = 0
    for f in features:
        pr = f["properties"]
        if pr["type"] != "PROHIBITED" or (pr.get("limitedApplicability") and not at_noon):
            continue
        g, lay = f["geometry"], f["geometry"]["layer"]
        s = 0.3048 if lay["uom"] == "ft" else 1.0
        z0 = lay["lower"] * s - (origin["alt_m"] if lay["lowerReference"] == "AMSL" else 0)
        z1 = lay["upper"] * s - (origin["alt_m"] if lay["upperReference"] == "AMSL" else 0)
        if g["type"] == "Point":
            x, y = fwd.transform(*g["coordinates"])
            shape = Point(x, y).buffer(g["extent"]["radius"], quad_segs=64)
        else:
            ring = np.array(g["coordinates"][0])
            x, y = fwd.transform(ring[:, 0], ring[:, 1])
            shape = Polygon(np.column_stack([x, y]))
        for a, b in zip(path[:-1], path[1:]):
            piece = xy_piece_in_slab(a, b, z0, z1)
            assert piece is None or not piece.intersects(shape), (pr["identifier"], a, b)
        checked += 1
    return checked


@pytest.mark.parametrize("at", [NOON, NIGHT])
def test_planned_path_stays_out_of_active_zones(tmp_path, at):
    w = _world()
    feats = _zones_of_test(ORIGIN)
    f = write_zones(tmp_path / "z.json", feats)
    r = uavplan.plan(w, method="drrt_plus", seed=3, geozones=f, at=at, clearance_m=2.0)
    assert r.success, r.message
    for p in (r.path, r.smoothed_path):
        n = _check_outside(np.asarray(p), feats, ORIGIN, at_noon=(at == NOON))
        assert n == (4 if at == NOON else 3)
    st = {z["identifier"]: z["status"] for z in r.params["geozones"]["zones"]}
    assert st["DAY"].startswith("active" if at == NOON else "not active")
    assert "authorisation" in st["AUTH"]


def test_start_inside_zone_names_it(tmp_path):
    f = write_zones(tmp_path / "z.json", _zones_of_test(ORIGIN))
    with pytest.raises(InputError, match=r"inside geozone WALL \(PROHIBITED\) of .*z.json"):  # and its file
        uavplan.plan(_world(), start=(140, 200, 20), method="drrt_plus", geozones=f, at=NOON)
    # a mission's via point too (it said "inside an obstacle or a no-fly zone", no zone named)
    with pytest.raises(InputError, match=r"via 1 \[140.0, 200.0, 20.0\] is inside geozone WALL"):
        uavplan.plan(_world(), via=[(140, 200, 20)], method="drrt_plus", geozones=f, at=NOON)


def test_cli_plan_and_import_geozones(tmp_path):
    w = tmp_path / "w.json"
    _world().to_json(w)
    f = write_zones(tmp_path / "z.json", _zones_of_test(ORIGIN))
    p = run_cli("plan", "--world", w, "--planner", "drrt_plus", "--geozones", f, "--at", NOON,
                "--out", tmp_path / "r.json")
    assert p.returncode == 0, p.stderr
    assert "DAY (PROHIBITED): active, avoided" in p.stdout and "AUTH (REQ_AUTHORIZATION)" in p.stdout
    p = run_cli("import", "geozones", f, "--world", w, "--at", NIGHT, "--out", tmp_path / "nf.json")
    assert p.returncode == 0, p.stderr
    d = json.loads((tmp_path / "nf.json").read_text())
    assert len(d["zones"]) == 3  # WALL, RING, HIGH: DAY is off at night, AUTH is not avoided
    p = run_cli("import", "geozones", f, "--out", tmp_path / "summary.json")  # no world: checked summary
    assert p.returncode == 0, p.stderr
    summ = json.loads((tmp_path / "summary.json").read_text())
    assert [z["identifier"] for z in summ["zones"]] == ["WALL", "RING", "DAY", "AUTH", "HIGH"]
    assert summ["zones"][1]["volumes"][0]["shape"] == "circle"
    with pytest.raises(InputError, match="geozones= only"):
        uavplan.plan(_world(), method="drrt_plus", at=NOON)
    p = run_cli("plan", "--world", w, "--at", NOON)
    assert_one_line_error(p, "--geozones")
    p = run_cli("plan", "--world", w, "--geozones", f, "--at", "noon")
    assert_one_line_error(p, "--at")
