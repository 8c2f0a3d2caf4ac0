"""Harbour layouts as data (docs/model.md section 3): the default, a user's file, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from asvdock.model.harbour import load_harbour
from asvdock.util.config import ConfigError

SPEC_AREA_VERTICES = [(120, 588.5), (1242, 457.6), (1242, 503.5), (1193.5, 596.8), (120, 984.3)]
SPEC_ZONE_VERTICES = [(500, 543.5), (1242, 457.6), (1242, 503.5), (1193.8, 596.1), (500, 847.5)]


def assert_same_vertices(found, expected, tolerance):
    assert len(found) == len(expected)
    for point in expected:
        assert np.min(np.linalg.norm(found - np.array(point), axis=1)) < tolerance, point


def test_default_is_the_spec_trondheim_layout(harbour):
    assert_same_vertices(harbour.docking_area.vertices, SPEC_AREA_VERTICES, 0.5)
    assert_same_vertices(harbour.speed_zone.vertices, SPEC_ZONE_VERTICES, 0.5)
    assert harbour.docking_area.area == pytest.approx(0.288e6, rel=2e-3)
    assert harbour.speed_limit == 2.5
    np.testing.assert_allclose(harbour.berth.pose, [700, 529.5, -np.pi / 27])
    assert (harbour.berth_length, harbour.berth_width) == (83.82, 15.4)
    np.testing.assert_allclose(np.linalg.norm(harbour.docking_area.A, axis=1), 1.0)
    # the berth is 8.6 m from the quay line (0.9 m of clearance for the 7.7 m safety half-beam)
    quay = np.argmin(harbour.docking_area.A @ [0.0, -1.0] * -1)
    gap = harbour.docking_area.b[quay] - harbour.docking_area.A[quay] @ harbour.berth.pose[:2]
    assert gap == pytest.approx(8.6, abs=0.05)


def transformed_layout(angle: float, shift: tuple[float, float], harbour) -> str:
    """The default layout turned by ``angle`` about the origin and shifted, as TOML text (vertices form)."""
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def move(points):
        return (np.asarray(points) @ rotation.T + shift).tolist()

    pose = harbour.berth.pose
    berth = [*move(pose[None, :2])[0], float(pose[2] + angle)]
    return f"""
name = "moved"
[docking_area]
vertices = {move(harbour.docking_area.vertices)}
[speed_zone]
vertices = {move(harbour.speed_zone.vertices)}
speed_limit = 3.0
[[berths]]
pose = {berth}
[[berths]]
name = "second"
pose = {[*move([[800.0, 517.8]])[0], float(pose[2] + angle)]}
[berth_rectangle]
length = 83.82
width = 15.4
"""


def test_a_users_file_works_without_code_changes(tmp_path, harbour):
    path = tmp_path / "moved.toml"
    path.write_text(transformed_layout(0.7, (-300.0, 2000.0), harbour))
    moved = load_harbour(path)
    assert moved.name == "moved" and moved.speed_limit == 3.0 and len(moved.berths) == 2
    assert moved.docking_area.area == pytest.approx(harbour.docking_area.area, rel=1e-9)
    assert moved.speed_zone.area == pytest.approx(harbour.speed_zone.area, rel=1e-9)
    rectangle = moved.berth_rectangle()
    assert moved.docking_area.contains(rectangle[None]).item()
    assert load_harbour(str(path)).docking_area.area == pytest.approx(moved.docking_area.area)
    assert load_harbour("trondheim").docking_area.area == harbour.docking_area.area


GOOD = """
[docking_area]
A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [-1.0, 0.0]]
b = [-5163.85, 1242.0, 1503.81, 2846.56, -120.0]
[speed_zone]
A = [[-1.0, -8.64], [1.0, 0.0], [1.0, 0.52], [1.0, 2.76], [-1.0, 0.0]]
b = [-5195.87, 1242.0, 1503.81, 2839.07, -500.0]
speed_limit = 2.5
[[berths]]
pose = [700.0, 529.5, -0.11635528346628864]
[berth_rectangle]
length = 83.82
width = 15.4
"""


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "b = [-5163.85, 1242.0, 1503.81, 2846.56, -120.0]",
            "b = [-5163.85, 1242.0, 1503.81, 2846.56, nan]",
            "docking_area.b: contains NaN",
        ),
        (
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [-1.0, 0.0]]",
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77]]",
            "docking_area.b: expected an array of shape 4",
        ),
        (
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [-1.0, 0.0]]",
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [0.0, 0.0]]",
            "docking_area.A: a row is all zeros",
        ),
        (
            "[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [-1.0, 0.0]]\nb = [-5163.85",
            "[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [1.0, 0.0]]\nb = [-5163.85",
            "docking_area: .*bound",
        ),
        (
            "pose = [700.0, 529.5, -0.11635528346628864]",
            "pose = [700.0, 520.0, -0.11635528346628864]",
            r"berths\[0\].pose: the berth rectangle .* not inside",
        ),
        ("pose = [700.0, 529.5, -0.11635528346628864]", "pose = [700.0, 529.5]", r"berths\[0\].pose: expected"),
        ("speed_limit = 2.5", "", "speed_zone: missing field 'speed_limit'"),
        ("speed_limit = 2.5", "speed_limit = -1.0", "speed_zone.speed_limit"),
        ("length = 83.82", "length = 0.0", "berth_rectangle"),
        ("[berth_rectangle]\nlength = 83.82\nwidth = 15.4", "", "missing field 'berth_rectangle'"),
        ("[[berths]]\npose = [700.0, 529.5, -0.11635528346628864]", "berths = []", "berths"),
        (
            "[speed_zone]\nA",
            "[speed_zone]\nvertices = [[0, 0], [2, 0], [1, 0.1], [2, 2], [0, 2]]\nA",
            "speed_zone.vertices: the polygon is not convex",
        ),
        ("[speed_zone]\nA", "[speed_zone]\nvertices = [[0, 0], [2, 0]]\nA", "speed_zone.vertices"),
        ("[docking_area]\nA", "[docking_area]\nA = 3\nB", "docking_area"),
    ],
)
def test_bad_files_are_rejected_naming_the_field(tmp_path, old, new, message):
    good = tmp_path / "good.toml"
    good.write_text(GOOD)
    load_harbour(good)
    assert old in GOOD
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace(old, new))
    with pytest.raises(ConfigError, match=message):
        load_harbour(bad)


def test_missing_and_unparsable_files(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_harbour(tmp_path / "none.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[docking_area\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_harbour(broken)
