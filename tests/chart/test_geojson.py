"""The GeoJSON importer: projection to NED metres against pyproj's geodesic distances, local metres kept,
holes and extra polygons as obstacles, berths on their quay."""

from __future__ import annotations

import json
import math

import numpy as np
import pyproj
import pytest

from asvdock.chart.geojson import BerthPoint, import_geojson
from asvdock.model.harbour import load_harbour
from asvdock.model.harbour_family import QUAY_OFFSET, harbour_toml
from asvdock.util.config import ConfigError

LON, LAT = 10.39, 63.44
"""South-west corner of the test basin (near Trondheim)."""
GEOD = pyproj.Geod(ellps="WGS84")


def _box(lon: float, lat: float, east_m: float, north_m: float) -> list[list[float]]:
    """A closed lon/lat ring about ``east_m`` x ``north_m`` metres from its south-west corner."""
    dlat = north_m / 111_200.0
    dlon = east_m / (111_200.0 * math.cos(math.radians(lat)))
    return [[lon, lat], [lon + dlon, lat], [lon + dlon, lat + dlat], [lon, lat + dlat], [lon, lat]]


def _write(tmp_path, geometry_or_features, **extra) -> str:
    if isinstance(geometry_or_features, list):
        document = {"type": "FeatureCollection", "features": geometry_or_features, **extra}
    else:
        document = {**geometry_or_features, **extra}
    path = tmp_path / "quay.geojson"
    path.write_text(json.dumps(document))
    return str(path)


def _feature(name: str, rings: list) -> dict:
    return {"type": "Feature", "properties": {"name": name}, "geometry": {"type": "Polygon", "coordinates": rings}}


def test_lonlat_outline_keeps_geodesic_distances(tmp_path):
    ring = _box(LON, LAT, 400.0, 600.0)
    hole = _box(LON + 0.003, LAT + 0.0025, 40.0, 40.0)
    path = _write(tmp_path, [_feature("basin", [ring, hole])])
    imported = import_geojson(path, [BerthPoint("west", (LON, LAT + 0.0027))], simplify=0.0)
    water = np.array(imported.table["water"]["vertices"])
    assert len(water) == 4
    for a, b in [(0, 1), (1, 2), (0, 2), (2, 3)]:
        (lon0, lat0), (lon1, lat1) = ring[a], ring[b]
        _, _, geodesic = GEOD.inv(lon0, lat0, lon1, lat1)
        projected = _matching(water, ring[a], ring, imported), _matching(water, ring[b], ring, imported)
        assert np.linalg.norm(projected[0] - projected[1]) == pytest.approx(geodesic, abs=0.05)
    (obstacle,) = imported.harbour.obstacles
    assert obstacle.name == "features[0] (basin) hole 0"
    (berth,) = imported.harbour.berths
    # 8.57 m east of the west quay (whose projected line leans a few centimetres over 600 m)
    assert berth.pose[1] - water[:, 1].min() == pytest.approx(QUAY_OFFSET, abs=0.05)
    assert abs(berth.pose[2]) < 0.01  # heading north along the west quay, the quay to port


def _matching(water: np.ndarray, corner, ring, imported) -> np.ndarray:
    """The projected vertex of a lon/lat corner: north and east of the origin as pyproj's geodesic says."""
    origin = imported.header.split("lon ")[1].split(",")
    lon0, lat0 = float(origin[0]), float(origin[1].split("lat ")[1])
    azimuth, _, distance = GEOD.inv(lon0, lat0, *corner)
    guess = distance * np.array([math.cos(math.radians(azimuth)), math.sin(math.radians(azimuth))])
    nearest = water[np.argmin(np.linalg.norm(water - guess, axis=1))]
    assert np.linalg.norm(nearest - guess) < 0.05  # azimuthal equidistant: true distance and bearing
    return nearest


def test_projected_crs_member_gives_the_same_harbour(tmp_path):
    ring = _box(LON, LAT, 400.0, 600.0)
    utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:25832", always_xy=True)
    ring_utm = [list(utm.transform(lon, lat)) for lon, lat in ring]
    berth = (LON, LAT + 0.0027)
    lonlat = import_geojson(_write(tmp_path, [_feature("a", [ring])]), [BerthPoint("b", berth)], simplify=0.0)
    crs = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::25832"}}
    path = _write(tmp_path, [_feature("a", [ring_utm])], crs=crs)
    projected = import_geojson(path, [BerthPoint("b", utm.transform(*berth))], simplify=0.0)
    assert np.allclose(lonlat.table["water"]["vertices"], projected.table["water"]["vertices"], atol=0.05)


def test_local_metres_are_kept_and_extra_polygons_are_obstacles(tmp_path):
    water = [[0, 0], [500, 0], [500, 700], [0, 700], [0, 0]]  # east, north [m]
    ship = [[200, 300], [220, 300], [220, 380], [200, 380], [200, 300]]
    path = _write(tmp_path, [_feature("basin", [water]), _feature("barge", [ship])])
    imported = import_geojson(path, [BerthPoint("south", (250.0, 0.0))], crs="local", name="local-basin")
    harbour = imported.harbour
    assert harbour.name == "local-basin"
    assert sorted(map(tuple, harbour.docking_area.vertices)) == [(0, 0), (0, 500), (700, 0), (700, 500)]
    assert [obstacle.name for obstacle in harbour.obstacles] == ["features[1] (barge)"]
    assert np.allclose(harbour.berths[0].pose[:2], [QUAY_OFFSET, 250.0])


def test_simplify_drops_vertices_within_the_tolerance(tmp_path):
    water = [[0, 0], [250, 0.3], [500, 0], [500, 700], [0, 700], [0, 0]]
    path = _write(tmp_path, {"type": "Polygon", "coordinates": [water]})
    kept = import_geojson(path, [BerthPoint("w", (0.0, 350.0))], crs="local", simplify=0.1)
    simplified = import_geojson(path, [BerthPoint("w", (0.0, 350.0))], crs="local", simplify=1.0)
    assert len(kept.table["water"]["vertices"]) == 5 and len(simplified.table["water"]["vertices"]) == 4


def test_a_berth_point_must_lie_by_a_quay(tmp_path):
    water = [[0, 0], [500, 0], [500, 700], [0, 700], [0, 0]]
    path = _write(tmp_path, {"type": "Polygon", "coordinates": [water]})
    with pytest.raises(ConfigError, match=r"berth 'mid' .* is off any quay"):
        import_geojson(path, [BerthPoint("mid", (250.0, 350.0))], crs="local")
    with pytest.raises(ConfigError, match=r"berth 'far' .* is on land"):
        import_geojson(path, [BerthPoint("far", (-100.0, 350.0))], crs="local")


def test_the_charts_credits_go_into_the_header(tmp_path):
    water = [[0, 0], [500, 0], [500, 700], [0, 700], [0, 0]]
    credits = {"attribution": "© Kartverket", "license": "CC BY 4.0", "source": "Sjøkart -\n  Dybdedata"}
    feature = {**_feature("basin", [water]), "properties": {"name": "basin", **credits}}
    path = _write(tmp_path, [feature, _feature("barge", [[[200, 300], [220, 300], [220, 380], [200, 300]]])],
                  attribution="© Kartverket")  # fmt: skip
    imported = import_geojson(path, [BerthPoint("w", (0.0, 350.0))], crs="local")
    lines = imported.header.splitlines()
    assert lines[1:] == ["Attribution: © Kartverket", "License: CC BY 4.0", "Source: Sjøkart - Dybdedata"]
    toml = tmp_path / "h.toml"
    toml.write_text(harbour_toml(imported.table, imported.header), encoding="utf-8")
    assert load_harbour(toml).name == "quay" and "# Attribution: © Kartverket" in toml.read_text(encoding="utf-8")
    bare_path = _write(tmp_path, {"type": "Polygon", "coordinates": [water]})
    bare = import_geojson(bare_path, [BerthPoint("w", (0.0, 350.0))], crs="local")
    assert len(bare.header.splitlines()) == 1
