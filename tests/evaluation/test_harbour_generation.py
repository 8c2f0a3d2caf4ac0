"""Dockability of generated harbours: the open starts, and a generation's index."""

from __future__ import annotations

import numpy as np
import shapely

from asvdock.evaluation.harbours import DockabilityRule, generate_harbours, open_starts
from asvdock.model.harbour import harbour_from_table
from asvdock.model.harbour_family import CLEAR_RADIUS, FAMILIES, generate_harbour
from asvdock.sim.phase import load_phase


def test_open_starts_are_inside_and_clear_of_the_obstacles():
    table = generate_harbour(FAMILIES["moored"], np.random.default_rng(5), "m")
    harbour = harbour_from_table(table, "m")
    phase = load_phase("LP4", harbour=harbour)
    starts, targets = open_starts(phase, 20, np.random.default_rng(0))
    assert starts.shape == (20, 6) and targets.shape == (20, 3)
    water = harbour.docking_area
    assert np.all(water.b[None] - starts[:, :2] @ water.A.T >= CLEAR_RADIUS)
    ships = shapely.union_all([shapely.Polygon(o.vertices) for o in harbour.obstacles])
    assert all(ships.distance(shapely.Point(x, y)) >= CLEAR_RADIUS for x, y in starts[:, :2])


def test_generation_reports_each_harbour_and_its_dockability():
    lines = []
    (made,) = generate_harbours(1, 7, "convex", DockabilityRule(starts=2), report=lines.append)
    assert made.file == "convex-7-000.toml" and made.row["family"] == "convex"
    assert made.row["dockable"] >= 0.75 and made.row["draws"] >= 1
    assert len(lines) == 1 and "convex-7-000.toml" in lines[0]
