"""The general harbour geometry (docs/harbours.md) against shapely, with hypothesis: random convex and
non-convex water polygons with obstacles, the safety hull at random poses."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from asvdock.model.boundary import hull_against_land, hull_in_zone, ring_segments
from asvdock.model.geometry import body_to_world, wrap_angle
from asvdock.model.harbour import load_harbour
from asvdock.model.scene import Scene

SETTINGS = settings(max_examples=60, deadline=None)
CLEAR = 1e-6
"""[m^2, m] Cases closer than this to touching are left out of the exact comparisons."""


@st.composite
def star_polygons(draw, centre=(0.0, 0.0), radius=(150.0, 500.0), vertices=(3, 12), convex=False):
    """A simple polygon: vertices at sorted random angles about ``centre``, at random radii (star-shaped, so
    simple; every radius equal when ``convex``, points on a circle)."""
    k = draw(st.integers(*vertices))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=k, max_size=k)))
    angles = np.cumsum(gaps / gaps.sum() * 2 * np.pi) + draw(st.floats(0, 2 * np.pi))
    if convex:
        radii = np.full(k, draw(st.floats(*radius)))
    else:
        radii = np.array(draw(st.lists(st.floats(*radius), min_size=k, max_size=k)))
    points = np.asarray(centre) + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    shape = Polygon(points)
    assume(shape.is_valid and shape.area > 100.0)
    return points


@st.composite
def harbours(draw, convex=False):
    """(water vertices, [obstacle vertices ...]) with the obstacles inside the water, apart."""
    water = draw(star_polygons(convex=convex))
    obstacles: list[np.ndarray] = []
    if not convex:
        for _ in range(draw(st.integers(0, 3))):
            centre = (draw(st.floats(-300, 300)), draw(st.floats(-300, 300)))
            shape = draw(star_polygons(centre=centre, radius=(5.0, 60.0), vertices=(3, 7)))
            inside = Polygon(water).buffer(-1.0).contains(Polygon(shape))
            if inside and all(Polygon(shape).distance(Polygon(o)) > 1.0 for o in obstacles):
                obstacles.append(shape)
    return water, obstacles


poses = st.lists(
    st.tuples(st.floats(-450, 450), st.floats(-450, 450), st.floats(-np.pi, np.pi)), min_size=1, max_size=6
)


def land_of(water, obstacles) -> np.ndarray:
    return np.vstack([ring_segments(ring) for ring in (water, *obstacles)])


def check_land(vessel, water, obstacles, eta):
    free = Polygon(water, [o for o in obstacles])
    found = hull_against_land(vessel.safety_hull, eta, land_of(water, obstacles))
    hulls = body_to_world(vessel.safety_hull, np.asarray(eta))
    for i, hull in enumerate(hulls):
        shape = Polygon(hull)
        on_land = shape.difference(free).area
        gap = shape.distance(free.boundary)
        if on_land > CLEAR:
            assert found["contact"][i]
        elif gap > CLEAR and free.covers(shape):
            assert not found["contact"][i]
            # d_obs: the least distance between the hull and any land or obstacle edge
            assert found["distance"][i] == pytest.approx(gap, rel=1e-9, abs=1e-7)
            obstacle = Point(found["obstacle"][i])
            assert free.boundary.distance(obstacle) < 1e-7
            assert shape.distance(obstacle) == pytest.approx(gap, rel=1e-9, abs=1e-7)
            assert shape.boundary.distance(Point(found["hull_point"][i])) < 1e-7
        elif gap > CLEAR:  # wholly on land or inside an obstacle, touching no edge
            assert found["contact"][i]


@SETTINGS
@given(harbours(), poses)
def test_contact_and_distance_match_shapely_in_non_convex_harbours(vessel, harbour, pose_list):
    check_land(vessel, *harbour, pose_list)


@SETTINGS
@given(harbours(convex=True), poses)
def test_contact_and_distance_match_shapely_in_convex_harbours(vessel, harbour, pose_list):
    check_land(vessel, *harbour, pose_list)


@SETTINGS
@given(star_polygons(), poses)
def test_speed_zone_and_its_gap_match_shapely(vessel, zone, pose_list):
    inside, gap = hull_in_zone(vessel.safety_hull, pose_list, ring_segments(zone))
    zone_shape = Polygon(zone)
    for i, hull in enumerate(body_to_world(vessel.safety_hull, np.asarray(pose_list))):
        shape = Polygon(hull)
        expected_gap = max(zone_shape.distance(Point(v)) for v in hull)
        assert gap[i] == pytest.approx(expected_gap, rel=1e-9, abs=1e-7)
        if shape.difference(zone_shape).area > CLEAR:
            assert not inside[i]
        elif shape.boundary.distance(zone_shape.boundary) > CLEAR:
            assert inside[i] == zone_shape.covers(shape)


def test_a_pier_through_the_hull_is_a_contact_though_no_vertex_is_on_land(vessel):
    water = np.array([[-500.0, -500.0], [500.0, -500.0], [500.0, 500.0], [-500.0, 500.0]])
    pier = np.array([[-2.0, -100.0], [2.0, -100.0], [2.0, 100.0], [-2.0, 100.0]])  # crosses the hull amidships
    found = hull_against_land(vessel.safety_hull, [[0.0, 0.0, 0.0]], land_of(water, [pier]))
    assert found["contact"][0] and found["distance"][0] == 0.0
    clear = hull_against_land(vessel.safety_hull, [[0.0, 0.0, 0.0]], land_of(water, [pier + np.array([0.0, 109.7])]))
    assert not clear["contact"][0]
    assert clear["distance"][0] == pytest.approx(2.0)  # the pier's end 2 m off the hull's side


def test_an_obstacle_corner_closest_to_a_hull_side_is_found_both_ways(vessel):
    """A buoy's corner near the hull's side: no hull vertex is near it, so only the edge-vertex-to-hull-side
    distance finds it (alternative 2 of the thesis would miss it)."""
    water = np.array([[-500.0, -500.0], [500.0, -500.0], [500.0, 500.0], [-500.0, 500.0]])
    buoy = np.array([[0.0, 10.0], [3.0, 14.0], [-3.0, 14.0]])  # corner 2.3 m off the starboard side (7.7 m)
    found = hull_against_land(vessel.safety_hull, [[0.0, 0.0, 0.0]], land_of(water, [buoy]))
    assert found["distance"][0] == pytest.approx(10.0 - 7.7)
    np.testing.assert_allclose(found["obstacle"][0], [0.0, 10.0])
    np.testing.assert_allclose(found["hull_point"][0], [0.0, 7.7])


def test_the_scene_measures_the_basin_as_shapely_does(vessel):
    harbour = load_harbour("basin")
    scene = Scene(vessel, harbour, zone_gap=True)
    rng = np.random.default_rng(0)
    eta = np.column_stack([rng.uniform(-50, 950, 3000), rng.uniform(-50, 950, 3000), rng.uniform(-4, 4, 3000)])
    nu = rng.normal(0.0, 1.0, (3000, 3))
    m = scene.measure(eta, nu, np.tile(harbour.berth.pose, (3000, 1)))
    free, zone = harbour.free_water(), harbour.speed_zone.polygon
    checked = 0
    for i, hull in enumerate(body_to_world(vessel.safety_hull, eta)):
        shape = Polygon(hull)
        if shape.distance(free.boundary) > CLEAR and free.covers(shape):
            checked += 1
            assert m.l[i] == 0.0
            assert m.d_obs[i] == pytest.approx(shape.distance(free.boundary), abs=1e-7)
        elif shape.difference(free).area > CLEAR:
            assert m.l[i] == 1.0 and m.d_obs[i] == 0.0
        if shape.boundary.distance(zone.boundary) > CLEAR:
            assert m.h[i] == float(zone.covers(shape))
        assert m.zone_gap[i] == pytest.approx(max(zone.distance(Point(v)) for v in hull), abs=1e-7)
    assert checked > 300
    # psi~_obs is the bearing of the obstacle point, as in eq. 3.16b
    found = hull_against_land(vessel.safety_hull, eta, harbour.land_segments)
    bearing = np.arctan2(found["obstacle"][:, 1] - eta[:, 1], found["obstacle"][:, 0] - eta[:, 0])
    np.testing.assert_allclose(np.cos(m.psi_tilde_obs), np.cos(wrap_angle(eta[:, 2] - bearing)), atol=1e-9)
    np.testing.assert_allclose(np.sin(m.psi_tilde_obs), np.sin(wrap_angle(eta[:, 2] - bearing)), atol=1e-9)
    # clearance, contact and zone agree with the measurement
    contact, in_zone = scene.contact_and_zone_at(eta)
    np.testing.assert_array_equal(contact, m.l > 0.5)
    np.testing.assert_array_equal(in_zone, m.h > 0.5)
    clearance = scene.clearance(eta)
    np.testing.assert_allclose(clearance[~contact], m.d_obs[~contact], rtol=1e-12)
    assert np.all(clearance[contact] <= 0.0)


def test_hull_closing_is_the_closest_points_speed_towards_the_obstacle(vessel):
    harbour = load_harbour("basin")
    scene = Scene(vessel, harbour)
    eta = np.array([[650.0, 170.0, 0.0], [650.0, 170.0, 0.0], [650.0, 170.0, 0.0]])  # 4.3 m off the west quay
    nu = np.array([[0.0, -0.5, 0.0], [0.0, 0.5, 0.0], [1.0, 0.0, 0.0]])  # sway to port (west), to starboard, ahead
    m = scene.measure(eta, nu, np.tile(harbour.berth.pose, (3, 1)))
    np.testing.assert_allclose(m.d_obs, 170.0 - 7.7 - 150.0)
    np.testing.assert_allclose(m.hull_closing, [0.5, -0.5, 0.0], atol=1e-12)
    # the port side is parallel to the quay: the first closest pair is the port stern corner's, whose
    # projection on the quay lies 41.91 m astern and 20 m to port
    np.testing.assert_allclose(m.psi_tilde_obs, -np.arctan2(-20.0, -41.91))


def test_general_vertex_gaps_are_signed_distances_to_the_closest_land_edge(vessel):
    harbour = load_harbour("basin")
    scene = Scene(vessel, harbour)
    eta = np.array([[650.0, 170.0, 0.0], [650.0, 152.0, 0.0]])  # clear of the quay, and across it
    gaps, closing = scene.vertex_gaps(eta, np.array([[0.0, -0.5, 0.0], [0.0, -0.5, 0.0]]))
    # vertex order: bow, starboard shoulder, starboard stern, port stern, port shoulder
    np.testing.assert_allclose(gaps[0], [20.0, 27.7, 27.7, 12.3, 12.3])
    np.testing.assert_allclose(gaps[1], [2.0, 9.7, 9.7, -5.7, -5.7])
    np.testing.assert_allclose(closing[1, 3:], 0.5)  # the port corners beyond the quay move on into it


def test_a_convex_harbour_in_a_batch_of_several_is_measured_bit_for_bit_as_alone(vessel, harbour):
    from dataclasses import replace

    basin = load_harbour("basin")
    alone = Scene(vessel, harbour, overlap=True, zone_gap=True)
    mixed = Scene(vessel, [basin, replace(harbour, name="copy"), harbour], overlap=True, zone_gap=True)
    rng = np.random.default_rng(2)
    n = 5000
    eta = np.column_stack([rng.uniform(0, 1400, n), rng.uniform(350, 1100, n), rng.uniform(-4, 4, n)])
    nu, target = rng.normal(0, 1, (n, 3)), np.tile(harbour.berth.pose, (n, 1))
    index = rng.integers(1, 3, size=n)
    one, many = alone.measure(eta, nu, target), mixed.measure(eta, nu, target, index)
    np.testing.assert_array_equal(one.table, many.table)
    np.testing.assert_array_equal(one.f_a, many.f_a)
    np.testing.assert_array_equal(alone.clearance(eta), mixed.clearance(eta, index))
    for a, b in zip(alone.contact_and_zone_at(eta), mixed.contact_and_zone_at(eta, index), strict=True):
        np.testing.assert_array_equal(a, b)
    assert alone.single_convex and not mixed.single_convex


def test_a_measurement_without_the_speed_zone_is_the_full_one_less_h_and_zone_gap(vessel, harbour):
    basin = load_harbour("basin")
    rng = np.random.default_rng(3)
    n = 2000
    eta = np.column_stack([rng.uniform(0, 1400, n), rng.uniform(0, 1100, n), rng.uniform(-4, 4, n)])
    nu, target = rng.normal(0, 1, (n, 3)), np.tile(harbour.berth.pose, (n, 1))
    single = Scene(vessel, harbour, overlap=True, zone_gap=True)
    mixed = Scene(vessel, [basin, harbour], overlap=True, zone_gap=True)
    index = rng.integers(0, 2, size=n)
    for full, without in (
        (single.measure(eta, nu, target), single.measure(eta, nu, target, zone=False)),
        (mixed.measure(eta, nu, target, index), mixed.measure(eta, nu, target, index, zone=False)),
    ):
        zone_rows = [12, 13]  # h, zone_gap
        others = np.setdiff1d(np.arange(len(full.table)), zone_rows)
        np.testing.assert_array_equal(without.table[others], full.table[others])
        np.testing.assert_array_equal(without.f_a, full.f_a)
        assert np.isnan(without.table[zone_rows]).all() and np.isnan(without.h).all() and without.zone_gap is None
        assert not np.isnan(full.table).any()


def test_polygon_outlines_as_segments():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    segments = ring_segments(square)
    np.testing.assert_array_equal(segments[-1], [0.0, 1.0, 0.0, 0.0])
    assert shapely.LinearRing(square).length == pytest.approx(np.hypot(*(segments[:, 2:] - segments[:, :2]).T).sum())
