"""Every data file the package and the repository ship loads through the reader users get: phases, harbours,
the vessel, the frozen suites, agents and their manifest, recipes and example sweeps."""

from __future__ import annotations

from pathlib import Path

import pytest

from asvdock.agents.files import load_agent
from asvdock.agents.registry import manifest
from asvdock.evaluation.scorecard import load_suite
from asvdock.model.harbour import load_harbour
from asvdock.model.vessel import load_vessel
from asvdock.rl.recipes import check_recipe, load_recipe
from asvdock.sim.phase import load_phase
from asvdock.util.config import data_path

REPOSITORY = Path(__file__).resolve().parents[1]


def _files(folder: Path, pattern: str) -> list[Path]:
    return sorted(folder.glob(pattern))


@pytest.mark.parametrize("path", _files(data_path("phases"), "*.toml"), ids=lambda p: p.stem)
def test_every_shipped_phase_loads(path):
    phase = load_phase(path)
    assert phase.observation_names and phase.actions


@pytest.mark.parametrize("path", _files(data_path("harbours"), "*.toml"), ids=lambda p: p.stem)
def test_every_shipped_harbour_loads(path):
    assert load_harbour(path).berths


def test_the_vessel_loads():
    assert load_vessel(data_path("vessel.toml")).time_step > 0


@pytest.mark.parametrize("path", _files(data_path("suites"), "*/suite.toml"), ids=lambda p: p.parent.name)
def test_every_suite_loads_with_its_starts(path):
    suite = load_suite(path.parent.name)
    assert all(suite.starts_file(phase).is_file() for phase in suite.phases)


@pytest.mark.parametrize("name", sorted(manifest().agents))
def test_every_shipped_agent_file_loads(name):
    assert load_agent(name).observation_names


@pytest.mark.parametrize("path", _files(REPOSITORY / "recipes", "*.toml"), ids=lambda p: p.stem)
def test_every_recipe_loads_and_checks(path):
    assert check_recipe(load_recipe(path))


@pytest.mark.parametrize("path", _files(REPOSITORY / "examples" / "sweeps", "*.toml"), ids=lambda p: p.stem)
def test_every_example_sweep_loads(path):
    pytest.importorskip("ray", reason="the sweep extra")
    from asvdock.rl.sweep import load_sweep_config

    assert load_sweep_config(path)
