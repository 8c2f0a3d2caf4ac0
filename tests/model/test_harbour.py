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
            r"bad.toml: docking_area.b\[4\]: must be a finite number, got nan",
        ),
        (
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [-1.0, 0.0]]",
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77]]",
            "docking_area: A has 4 rows but b has 5 entries",
        ),
        (
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [-1.0, 0.0]]",
            "A = [[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [0.0, 0.0]]",
            "docking_area: A: a row is all zeros",
        ),
        (
            "[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [-1.0, 0.0]]\nb = [-5163.85",
            "[-1.0, -8.57], [1.0, 0.0], [1.0, 0.52], [1.0, 2.77], [1.0, 0.0]]\nb = [-5163.85",
            "docking_area: .*bound",
        ),
        (
            "pose = [700.0, 529.5, -0.11635528346628864]",
            "pose = [700.0, 520.0, -0.11635528346628864]",
            r"berths\[0\].pose: berth 'berth-0' at \(700, 520\) is on land",
        ),
        (
            "pose = [700.0, 529.5, -0.11635528346628864]",
            "pose = [700.0, 525.0, -0.11635528346628864]",
            r"berths\[0\].pose: the safety hull berthed at 'berth-0' is not inside the water",
        ),
        (
            "pose = [700.0, 529.5, -0.11635528346628864]",
            "pose = [700.0, 529.5]",
            r"berths\[0\].pose: too few items: no item \[2\]",
        ),
        ("speed_limit = 2.5", "speed_limit = -1.0", r"speed_zone.speed_limit: must be more than 0.0, got -1.0"),
        ("length = 83.82", "length = 0.0", "berth_rectangle.length"),
        ("[berth_rectangle]\nlength = 83.82\nwidth = 15.4", "", "bad.toml: missing field 'berth_rectangle'"),
        (
            "[speed_zone]\nA",
            "[speed_zone]\nvertices = [[0, 0], [2, 0], [0, 2], [2, 2]]\nA",
            "speed_zone.vertices: self-intersecting polygon",
        ),
        ("[speed_zone]\nA", "[speed_zone]\nvertices = [[0, 0], [2, 0]]\nA", "speed_zone.vertices: a polygon needs"),
        ("[docking_area]\nA", "[docking_area]\nA = 3\nB", "docking_area.A: must be a list, got 3"),
        (
            "[docking_area]\nA",
            "[docking_area]\nvertex = [[0, 0], [1, 0], [0, 1]]\nA",
            "docking_area.vertex: unknown field; did you mean 'vertices'",
        ),
        ("[[berths]]", "[[berth]]\npose = [1.0, 2.0, 3.0]\n[[berths]]", "berth: unknown field; did you mean 'berths'"),
        (
            "[docking_area]",
            "[water]\nvertices = [[0, 0], [1, 0], [0, 1]]\n[docking_area]",
            "give .water. or its former name",
        ),
        ("[docking_area]", "[old_area]", "old_area: unknown field; did you mean 'docking_area'"),
        (
            "[berth_rectangle]",
            "[[obstacles]]\nname = 'rock'\nvertices = [[100, 0], [110, 0], [105, 5]]\n[berth_rectangle]",
            r"obstacles\[0\].vertices: obstacle 'rock' is not inside the docking_area",
        ),
        (
            "[berth_rectangle]",
            "[[obstacles]]\nvertices = [[900, 600], [950, 600], [950, 650]]\n"
            "[[obstacles]]\nvertices = [[940, 610], [990, 610], [990, 660]]\n[berth_rectangle]",
            r"obstacles\[1\].vertices: overlaps or touches obstacles\[0\] \('obstacle-0'\)",
        ),
        (
            "[berth_rectangle]",
            "[[obstacles]]\nname = 'buoy'\nvertices = [[690, 525], [710, 525], [710, 535], [690, 535]]\n"
            "[berth_rectangle]",
            r"berths\[0\].pose: berth 'berth-0' at \(700, 529.5\) is on land",
        ),
        (
            "b = [-5195.87, 1242.0, 1503.81, 2839.07, -500.0]",
            "b = [-5195.87, 1300.0, 1503.81, 2839.07, -500.0]",
            "speed_zone: reaches more than 1 m outside the docking_area",
        ),
        (
            "b = [-5195.87, 1242.0, 1503.81, 2839.07, -500.0]",
            "b = [-5195.87, 1242.0, 1503.81, 2839.07, -800.0]",
            r"berths\[0\].pose: the safety hull berthed at 'berth-0' is not inside the speed zone",
        ),
        (
            "[[berths]]",
            "[[berths]]\nname = 'a'\npose = [800.0, 517.8, -0.11635528346628864]\n[[berths]]\nname = 'a'",
            "berths: names must be unique",
        ),
    ],
)
def test_bad_files_are_rejected_naming_the_file_and_the_field(tmp_path, old, new, message):
    good = tmp_path / "good.toml"
    good.write_text(GOOD)
    load_harbour(good)
    assert old in GOOD
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(ConfigError, match=message) as error:
        load_harbour(bad)
    assert str(error.value).startswith(f"{bad}: ") and "\n" not in str(error.value)


def test_a_harbour_needs_water_and_a_berth(tmp_path):
    path = tmp_path / "dry.toml"
    path.write_text(GOOD[GOOD.index("[speed_zone]") :])
    with pytest.raises(ConfigError, match=r"dry.toml: missing field 'water' \(or its former name 'docking_area'\)"):
        load_harbour(path)
    path.write_text("berths = []\n" + GOOD.replace("[[berths]]\npose = [700.0, 529.5, -0.11635528346628864]", ""))
    with pytest.raises(ConfigError, match=r"dry\.toml: berths: must hold at least 1 item, got 0"):
        load_harbour(path)


def test_without_a_speed_limit_the_zone_need_not_hold_the_berth(tmp_path):
    far = GOOD.replace(
        "b = [-5195.87, 1242.0, 1503.81, 2839.07, -500.0]", "b = [-5195.87, 1242.0, 1503.81, 2839.07, -800.0]"
    )
    path = tmp_path / "far.toml"
    path.write_text(far.replace("speed_limit = 2.5\n", ""))
    harbour = load_harbour(path)
    assert not harbour.has_speed_limit and harbour.speed_limit == np.inf


BASIN = """
[water]
vertices = [[0, 0], [0, 900], [350, 900], [350, 750], [900, 750], [900, 150], [350, 150], [350, 0], [0, 0]]
[[obstacles]]
name = "pier"
vertices = [[450, 560], [750, 560], [750, 590], [450, 590]]
[speed_zone]
vertices = [[250, 300], [250, 600], [350, 600], [350, 750], [900, 750], [900, 150], [350, 150], [350, 300]]
speed_limit = 2.5
[[berths]]
name = "west quay"
pose = [650.0, 158.6, 0.0]
[berth_rectangle]
length = 83.82
width = 15.4
"""


def test_a_non_convex_harbour_with_a_closed_ring_and_obstacles(tmp_path):
    path = tmp_path / "basin.toml"
    path.write_text(BASIN)
    basin = load_harbour(path)
    assert len(basin.docking_area.vertices) == 8  # the repeated first vertex dropped
    assert not basin.docking_area.convex and not basin.speed_zone.convex and not basin.is_convex
    assert basin.docking_area.area == pytest.approx(350 * 900 + 550 * 600)
    assert basin.free_water().area == pytest.approx(basin.docking_area.area - 300 * 30)
    assert len(basin.land_segments) == 8 + 4
    assert basin.docking_area.contains(np.array([[[100.0, 100.0], [800.0, 400.0]]])).item()
    assert not basin.docking_area.contains(np.array([[[100.0, 100.0], [800.0, 50.0]]])).item()
    assert basin.berth_index("west quay") == 0 and basin.berth_index(0) == 0
    with pytest.raises(ValueError, match="no berth 'east'"):
        basin.berth_index("east")
    bundled = load_harbour("basin")
    assert [o.name for o in bundled.obstacles] == ["pier", "moored ship"] and bundled.entrance_heading == 0.0
    assert [b.name for b in bundled.berths] == ["west quay", "north quay"]
    assert load_harbour().is_convex


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "[[0, 0], [0, 900], [350, 900]",
            "[[0, 0], [350, 900], [0, 900]",
            r"water.vertices: self-intersecting polygon",
        ),
        (
            "[[450, 560], [750, 560], [750, 590], [450, 590]]",
            "[[450, 560], [750, 590], [750, 560], [450, 590]]",
            r"obstacles\[0\].vertices: self-intersecting polygon",
        ),
        (
            "[[450, 560], [750, 560], [750, 590], [450, 590]]",
            "[[450, 560], [750, 560], [750, 760], [450, 760]]",
            r"obstacles\[0\].vertices: obstacle 'pier' is not inside the water clear of its outline",
        ),
        (
            "[[450, 560], [750, 560]",
            "[[450, 560], [450, 560], [750, 560]",
            r"obstacles\[0\].vertices: vertex 1 repeats",
        ),
        (
            "pose = [650.0, 158.6, 0.0]",
            "pose = [650.0, 158.6, 1.5707963267948966]",
            "safety hull berthed at 'west quay' is not inside the water",
        ),
        (
            "[[250, 300], [250, 600]",
            "[[200, 300], [200, 600], [250, 600], [250, 450], [240, 450], [240, 300]]\nx = [[250, 600]",
            "speed_zone.x: unknown field",
        ),
    ],
)
def test_bad_non_convex_harbours_are_rejected(tmp_path, old, new, message):
    assert old in BASIN
    path = tmp_path / "basin.toml"
    path.write_text(BASIN.replace(old, new, 1))
    with pytest.raises(ConfigError, match=message):
        load_harbour(path)


def test_missing_and_unparsable_files(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_harbour(tmp_path / "none.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[docking_area\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_harbour(broken)
