"""Shared fixtures: the default vessel, harbour, phases and the thesis's test table."""

from __future__ import annotations

import csv
import functools

import numpy as np
import pytest

from asvdock.model.harbour import load_harbour
from asvdock.model.vessel import load_vessel
from asvdock.sim.phase import load_phase
from asvdock.util.config import data_path


@functools.cache
def cached_phase(name: str):
    """A bundled phase, loaded once per test session (phases are immutable)."""
    return load_phase(name)


WALL_INPUTS = tuple(f"{kind}_{vertex}" for kind in ("near", "closing") for vertex in range(5))
"""The wall inputs of the five-vertex safety hull (clearance and closing speed per vertex)."""
SHIELD_TERM = {"reward": {"terms": ["dd", "obs", "ddot", "shield"], "C_shield": -2.0}}
"""LP3's reward with the shield term, as a phase override."""


def variant_phase(base: str, **table):
    """A bundled phase with ``table`` merged over it (a variant built in the test, not shipped), e.g.
    ``variant_phase("LP4-brake", observations=["SV1", "x_near", "y_near", "u_r", "v_r"])``."""
    return load_phase(base, overrides=table)


def thesis_rows() -> list[dict[str, str]]:
    """Rows of the bundled ``thesis_tables.csv`` (comment lines skipped)."""
    with data_path("thesis_tables.csv").open() as stream:
        return list(csv.DictReader(line for line in stream if not line.startswith("#")))


def thesis_state(row: dict[str, str]) -> np.ndarray:
    """The initial state [x, y, psi, u, v, r] of a test-table row."""
    return np.array([float(row[key]) for key in ("x", "y", "psi", "u", "v", "r")])


@pytest.fixture(scope="session")
def vessel():
    return load_vessel()


@pytest.fixture(scope="session")
def harbour():
    return load_harbour()
