"""The path planner (asvdock.control.planning) and the guidance that follows its path."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from typer.testing import CliRunner

from asvdock.cli import app
from asvdock.control.guidance import quay_inward
from asvdock.control.planning import PathPlanner, hull_reach
from asvdock.evaluation.rollout import evaluate
from asvdock.model.harbour import harbour_from_table, load_harbour
from asvdock.model.vessel import load_vessel
from asvdock.sim.phase import load_phase

REFERENCE = Path(__file__).parent / "data" / "classical-LP4-seed0-20.csv"
"""``asvdock evaluate classical --phase LP4 --episodes 20 --seed 0``'s metrics.csv at commit 19ecfe0, before
the planner: the guidance in a convex harbour must not change."""
RADIUS = 50.0


def _square_harbour(obstacles: list, name: str = "square") -> object:
    """A 1000 m square of water (x north, y east) with ``obstacles``, one berth on the south quay."""
    return harbour_from_table(
        {
            "name": name,
            "water": {"vertices": [[0, 0], [1000, 0], [1000, 1000], [0, 1000]]},
            "obstacles": [{"name": f"o{k}", "vertices": v} for k, v in enumerate(obstacles)],
            "berths": [{"name": "south", "pose": [8.57, 500.0, math.pi / 2]}],
            "berth_rectangle": {"length": 83.82, "width": 15.4},
        },
        name,
    )


@pytest.fixture(scope="module")
def planner():
    return PathPlanner(_square_harbour([[[400, 400], [600, 400], [600, 600], [400, 600]]]), RADIUS)


def test_path_round_a_square_is_the_tangent_path(planner):
    path = planner.path(np.array([500.0, 200.0]), np.array([500.0, 800.0]))
    # the square inflated by 50 m (mitred corners) spans [350, 650]: round one of its corners on each side
    length = np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))
    assert length == pytest.approx(300.0 + 2 * math.hypot(150.0, 150.0), abs=1e-6)
    assert len(path) == 4
    square = shapely.Polygon([[400, 400], [600, 400], [600, 600], [400, 600]])
    assert shapely.LineString(path).distance(square) >= RADIUS - 1e-6


def test_path_is_straight_where_the_line_is_free(planner):
    start, goal = np.array([100.0, 100.0]), np.array([900.0, 150.0])
    assert np.array_equal(planner.path(start, goal), [start, goal])
    assert planner.waypoints(start, goal).shape == (0, 2)


def test_path_keeps_the_hull_off_every_obstacle_and_the_shore():
    obstacles = [
        [[300, 200], [700, 200], [700, 260], [300, 260]],
        [[300, 600], [700, 600], [700, 660], [300, 660]],
        [[480, 380], [520, 380], [520, 480], [480, 480]],
    ]
    harbour = _square_harbour(obstacles, "three")
    radius = hull_reach(load_vessel()) + 10.0
    planner = PathPlanner(harbour, radius)
    land = shapely.union_all([shapely.Polygon(v) for v in obstacles] + [harbour.docking_area.polygon.exterior])
    rng = np.random.default_rng(0)
    for start, goal in rng.uniform(60.0, 940.0, size=(20, 2, 2)):
        try:
            path = planner.path(start, goal)
        except ValueError:
            continue  # an end inside an inflated obstacle's pocket that no free path reaches
        assert shapely.LineString(path).distance(land) >= radius - 1e-3  # the ends are entries of the free space
        assert shapely.LineString(path).length >= np.linalg.norm(path[-1] - path[0]) - 1e-9


def test_convex_harbour_free_space_never_bends(planner):
    trondheim = PathPlanner(load_harbour("trondheim"), hull_reach(load_vessel()) + 10.0)
    assert trondheim.waypoints(np.array([320.0, 660.0]), np.array([640.0, 420.0])).shape == (0, 2)


def test_quay_is_the_nearest_edge_not_the_nearest_edge_line():
    # a pier from the south shore at y = 600..640: its west flank's line y = 600 passes 3 m from a berth on
    # the north quay (8.57 m off it), which the edge-line rule took for the quay
    harbour = harbour_from_table(
        {
            "name": "flank",
            "water": {
                "vertices": [[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 640], [200, 640], [200, 600], [0, 600]]
            },
            "berths": [{"name": "north", "pose": [991.43, 603.0, math.pi / 2]}],
            "berth_rectangle": {"length": 83.82, "width": 15.4},
        },
        "flank",
    )
    water, berth = harbour.docking_area, harbour.berth.pose[None, :2]
    assert quay_inward(water, berth) == pytest.approx(np.array([[-1.0, 0.0]]))
    edge_line = np.argmin(water.b - berth @ water.A.T)  # the former rule took a flank (normal along y)
    assert abs(water.A[edge_line][1]) == pytest.approx(1.0)


def test_trondheim_classical_evaluation_is_unchanged(tmp_path):
    out = tmp_path / "eval"
    args = ["evaluate", "classical", "--phase", "LP4", "--episodes", "20", "--seed", "0", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (out / "metrics.csv").read_bytes() == REFERENCE.read_bytes()


def test_guidance_follows_the_path_round_the_pier_to_the_approach_point():
    # basin: from east of the detached pier to the west quay, the straight leg crosses the pier
    phase = load_phase("LP4", harbour="basin", overrides={"target": {"berth": "west quay"}})
    start = np.array([[600.0, 700.0, 0.0, 0.0, 0.0, 0.0]])
    result = evaluate("classical", phase, starts=start, max_steps=1100, keep=1)
    trajectory = result.trajectories[0]
    assert not np.any(trajectory.l)
    approach = np.array([770.0, 218.6])  # 120 m ahead of the berth (650, 158.6), 60 m off the quay
    assert np.min(np.linalg.norm(trajectory.eta[:, :2] - approach, axis=1)) < 5.0
    pier = shapely.Polygon(load_harbour("basin").obstacles[0].vertices)
    assert shapely.LineString(trajectory.eta[:, :2]).distance(pier) > hull_reach(load_vessel())
