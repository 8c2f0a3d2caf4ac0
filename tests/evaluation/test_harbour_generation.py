"""Dockability of generated harbours: the phase's starts, and a generation's index."""

from __future__ import annotations

import numpy as np

from asvdock.evaluation.harbours import DockabilityRule, generate_harbours, phase_draws
from asvdock.model.harbour import harbour_from_table
from asvdock.model.harbour_family import CLEAR_RADIUS, FAMILIES, generate_harbour
from asvdock.sim.phase import load_phase


def test_dockability_draws_the_phase_starts_unfiltered():
    table = generate_harbour(FAMILIES["piers"], np.random.default_rng(5), "p")
    phase = load_phase("LP4", harbour=harbour_from_table(table, "p"))
    starts, targets = phase_draws(phase, 20, np.random.default_rng(0))
    assert starts.shape == (20, 6) and targets.shape == (20, 3)
    again, _ = phase_draws(phase, 20, np.random.default_rng(0))
    assert np.array_equal(starts, again)
    # the former filter kept only starts 47 m inside every edge line of the water; these are not all
    water = phase.harbour.docking_area
    assert not np.all(water.b[None] - starts[:, :2] @ water.A.T >= CLEAR_RADIUS)


def test_generation_reports_each_harbour_and_its_dockability():
    lines = []
    (made,) = generate_harbours(1, 7, "convex", DockabilityRule(starts=2), report=lines.append)
    assert made.file == "convex-7-000.toml" and made.row["family"] == "convex"
    assert made.row["dockable"] >= 0.75 and made.row["draws"] >= 1
    assert len(lines) == 1 and "convex-7-000.toml" in lines[0]
