"""Every experiment phase and training config here still loads (run from the repository root:
pytest experiments/training-studies), so that the runs of configs/README.md can be rerun."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from asvdock.rl.config import load_train_config
from asvdock.sim.phase import load_phase

HERE = Path(__file__).parent
PHASES = sorted((HERE / "phases").glob("*.toml"))
CONFIGS = sorted((HERE / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", PHASES, ids=lambda path: path.stem)
def test_experiment_phase_loads(path):
    assert load_phase(path).observation_names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda path: path.stem)
def test_training_config_validates(path):
    if "chain" in tomllib.loads(path.read_text()):  # a curriculum: its phases must load
        for phase, _ in tomllib.loads(path.read_text())["chain"]:
            load_phase(phase)
        return
    load_train_config(path).validate()
