"""Batched convex geometry (docs/model.md sections 3-4) against shapely, with hypothesis."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from asvdock.model.geometry import (
    all_inside,
    body_to_world,
    closest_obstacle,
    convex_intersection_area,
    counter_clockwise,
    halfspaces_from_vertices,
    is_bounded,
    is_strictly_convex,
    polygon_area,
    ray_to_boundary,
    signed_distances,
    vertices_from_halfspaces,
    wrap_angle,
)

SETTINGS = settings(max_examples=100, deadline=None)


@st.composite
def convex_polygons(draw, min_vertices=3, max_vertices=8, scale=100.0):
    """A strictly convex CCW polygon: points on an ellipse at sorted random angles, moved and rotated."""
    k = draw(st.integers(min_vertices, max_vertices))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=k, max_size=k)))
    angles = np.cumsum(gaps / gaps.sum() * 2 * np.pi)
    a = draw(st.floats(0.1, 1.0)) * scale
    b = draw(st.floats(0.1, 1.0)) * scale
    turn = draw(st.floats(-np.pi, np.pi))
    centre = np.array([draw(st.floats(-scale, scale)), draw(st.floats(-scale, scale))])
    points = np.stack([a * np.cos(angles), b * np.sin(angles)], axis=1)
    rotation = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    vertices = points @ rotation.T + centre
    if not is_strictly_convex(vertices) or Polygon(vertices).area < 1e-3 * scale * scale:
        from hypothesis import reject

        reject()
    return vertices


poses = st.tuples(st.floats(-150, 150), st.floats(-150, 150), st.floats(-np.pi, np.pi))


@SETTINGS
@given(convex_polygons())
def test_halfspaces_vertices_round_trip(vertices):
    A, b = halfspaces_from_vertices(vertices)
    np.testing.assert_allclose(np.linalg.norm(A, axis=1), 1.0)
    # every vertex lies on two of the lines and inside all
    d = signed_distances(vertices, A, b)
    assert np.all(d >= -1e-9)
    assert np.all(np.sum(np.abs(d) < 1e-9, axis=1) == 2)
    back = vertices_from_halfspaces(A, b)
    assert len(back) == len(vertices)
    assert polygon_area(back) == pytest.approx(Polygon(vertices).area, rel=1e-9)
    for point in vertices:
        assert np.min(np.linalg.norm(back - point, axis=1)) < 1e-7
    # rows in any order, with a redundant row and unnormalised rows
    order = np.random.default_rng(0).permutation(len(A))
    A2 = np.vstack([A[order] * 3.0, A[:1]])
    b2 = np.concatenate([b[order] * 3.0, b[:1] + 10.0])
    assert polygon_area(vertices_from_halfspaces(A2, b2)) == pytest.approx(Polygon(vertices).area, rel=1e-9)


@SETTINGS
@given(convex_polygons(), st.lists(st.tuples(st.floats(-200, 200), st.floats(-200, 200)), min_size=1, max_size=8))
def test_inside_and_edge_distances_match_shapely(vertices, points):
    A, b = halfspaces_from_vertices(vertices)
    shape = Polygon(vertices)
    points = np.array(points)
    d = signed_distances(points, A, b)
    for point, row in zip(points, d, strict=True):
        inside = shape.contains(Point(point)) or shape.boundary.distance(Point(point)) < 1e-9
        if shape.boundary.distance(Point(point)) > 1e-7:
            assert bool(np.all(row >= 0)) == inside
            assert all_inside(point[None, None], A, b).item() == inside
        # distance to each edge line, by shapely: the line through the edge, extended far
        for j in range(len(A)):
            p0, p1 = vertices_on_line(vertices, A[j], b[j])
            direction = (p1 - p0) / np.linalg.norm(p1 - p0)
            line = shapely.LineString([p0 - 1e4 * direction, p1 + 1e4 * direction])
            assert abs(row[j]) == pytest.approx(line.distance(Point(point)), abs=1e-7)
    shrunk = vertices.mean(axis=0) + 0.999 * (vertices - vertices.mean(axis=0))
    assert all_inside(shrunk[None], A, b).item()
    assert not all_inside((vertices.mean(axis=0) + 1.001 * (vertices - vertices.mean(axis=0)))[None], A, b).item()
    np.testing.assert_array_equal(all_inside(points[:, None], A, b), np.all(d >= 0, axis=1))


def vertices_on_line(vertices, a, b):
    on = np.abs(vertices @ a - b) < 1e-9
    pair = vertices[on]
    return pair[0], pair[1]


@SETTINGS
@given(convex_polygons(), convex_polygons())
def test_overlap_area_matches_shapely(first, second):
    expected = Polygon(first).intersection(Polygon(second)).area
    area = convex_intersection_area(first[None], second[None])[0]
    assert area == pytest.approx(expected, rel=1e-9, abs=1e-9 * Polygon(first).area)


@SETTINGS
@given(poses, st.floats(20, 120), st.floats(5, 40))
def test_hull_rectangle_overlap_matches_shapely(vessel, pose, length, width):
    hull = body_to_world(vessel.safety_hull, np.array([pose]))
    half_l, half_w = length / 2, width / 2
    box = np.array([[half_l, half_w], [-half_l, half_w], [-half_l, -half_w], [half_l, -half_w]])
    rectangle = body_to_world(box, np.array([[10.0, -5.0, 0.4]]))
    expected = Polygon(hull[0]).intersection(Polygon(rectangle[0])).area
    assert convex_intersection_area(hull, rectangle)[0] == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_overlap_touching_and_collinear_cases(vessel, harbour):
    hull_area = polygon_area(vessel.safety_hull)
    pose = harbour.berth.pose
    rectangle = harbour.berth_rectangle()[None]
    at_berth = body_to_world(vessel.safety_hull, pose[None])
    assert convex_intersection_area(at_berth, rectangle)[0] / hull_area == pytest.approx(1.0, abs=1e-9)
    # identical squares, a square inside another sharing two edges, squares touching along an edge or a corner
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cases = [
        (square, square, 1.0),
        (square * 0.5, square, 0.25),
        (square, square * 0.5, 0.25),
        (square, square + np.array([1.0, 0.0]), 0.0),
        (square, square + np.array([1.0, 1.0]), 0.0),
        (square, square + np.array([0.5, 0.0]), 0.5),
        (square, square + np.array([0.5, 0.5]), 0.25),
        (square, square + np.array([3.0, 0.0]), 0.0),
    ]
    for first, second, expected in cases:
        area = convex_intersection_area(first[None], second[None])[0]
        assert area == pytest.approx(expected, abs=1e-9), (first, second)
        assert area == pytest.approx(Polygon(first).intersection(Polygon(second)).area, abs=1e-9)


def test_overlap_is_batched():
    rng = np.random.default_rng(1)
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    shifts = rng.uniform(-1.5, 1.5, size=(50, 1, 2))
    areas = convex_intersection_area(np.broadcast_to(square, (50, 4, 2)), square + shifts)
    expected = [Polygon(square).intersection(Polygon(square + s)).area for s in shifts]
    np.testing.assert_allclose(areas, expected, atol=1e-12)


@SETTINGS
@given(convex_polygons(scale=200), st.lists(poses, min_size=1, max_size=6))
def test_closest_obstacle_is_the_nearest_vertex_edge_pair(vessel, area, pose_list):
    A, b = halfspaces_from_vertices(area)
    eta = np.array(pose_list)
    hulls = body_to_world(vessel.safety_hull, eta)
    obstacle = closest_obstacle(hulls, A, b)
    for hull, point in zip(hulls, obstacle, strict=True):
        d = np.maximum(signed_distances(hull, A, b), 0.0)  # (K, m)
        k, j = np.unravel_index(np.argmin(d.T), d.T.shape)[::-1]
        # the obstacle lies on the edge line j and is the orthogonal projection of vertex k
        assert A[j] @ point == pytest.approx(b[j], abs=1e-8)
        residual = hull[k] - point
        assert abs(residual[0] * A[j, 1] - residual[1] * A[j, 0]) < 1e-8
        assert np.linalg.norm(residual) == pytest.approx(abs(signed_distances(hull[k], A, b)[j]), abs=1e-8)
        # and no vertex is nearer to any edge line
        assert np.linalg.norm(residual) <= d.min() + 1e-8 or d.min() == 0.0


@SETTINGS
@given(st.floats(-np.pi, np.pi))
def test_ray_to_boundary_matches_shapely(vessel, angle):
    A, b = vessel.safety_hull_A, vessel.safety_hull_b
    direction = np.array([[np.cos(angle), np.sin(angle)]])
    distance = ray_to_boundary(A, b, direction)[0]
    ray = shapely.LineString([(0, 0), tuple(100.0 * direction[0])])
    hit = Polygon(vessel.safety_hull).boundary.intersection(ray)
    assert distance == pytest.approx(Point(0, 0).distance(hit), rel=1e-9)


def test_bounded_convex_and_area_helpers():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert polygon_area(square) == 1.0 and polygon_area(square[::-1]) == -1.0
    np.testing.assert_array_equal(counter_clockwise(square[::-1]), square[::-1][::-1])
    assert is_strictly_convex(square)
    assert not is_strictly_convex(np.array([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], dtype=float))
    assert not is_strictly_convex(np.array([[0, 0], [1, 0], [2, 0], [1, 1]], dtype=float))
    assert is_bounded(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]))
    assert not is_bounded(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="bound"):
        vertices_from_halfspaces(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]), np.ones(3))
    with pytest.raises(ValueError, match="no area"):
        vertices_from_halfspaces(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), [1, -2, 1, 1])


def test_wrap_angle():
    angles = np.array([0.0, np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 2 * np.pi, 7.0, -7.0, 1e-17])
    wrapped = wrap_angle(angles)
    assert np.all(wrapped > -np.pi) and np.all(wrapped <= np.pi)
    np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-12)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(angles), atol=1e-12)
    assert wrap_angle(-np.pi) == np.pi and wrap_angle(0.5) == 0.5
    rng = np.random.default_rng(0)
    many = rng.uniform(-100, 100, 10000)
    reference = np.remainder(many + np.pi, 2 * np.pi) - np.pi
    np.testing.assert_allclose(wrap_angle(many), reference, atol=1e-12)
