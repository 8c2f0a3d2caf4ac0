"""Pieces shared by the single and the batched environment: building the core, spaces, options."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from gymnasium import spaces

from asvdock.model.harbour import Harbour, load_harbour
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.safety import shielded_simulator
from asvdock.sim.observations import FEATURES
from asvdock.sim.phase import Phase, load_phase
from asvdock.sim.simulator import DockingSimulator


def build_simulator(
    phase: str | Path | Phase,
    num_vessels: int,
    harbour: str | Path | Harbour | None,
    current: tuple[float, float] | None,
    vessel: str | Path | VesselParams | None,
) -> DockingSimulator:
    """The batched core for a phase given by name, file or object, with scene overrides."""
    if not isinstance(phase, Phase):
        phase = load_phase(phase, harbour=harbour)
    elif harbour is not None:
        phase = replace(phase, harbour=harbour if isinstance(harbour, Harbour) else load_harbour(harbour))
    if not isinstance(vessel, VesselParams):
        vessel = load_vessel(vessel)
    if current is not None:
        speed, direction = (float(c) for c in current)
        if not (np.isfinite(speed) and np.isfinite(direction)) or speed < 0:
            raise ValueError(f"current must be (speed >= 0 m/s, direction rad), got {current}")
        current = (speed, direction)
    return shielded_simulator(phase, num_vessels, vessel, current)


def observation_space(names: tuple[str, ...]) -> spaces.Box:
    """Box of raw observations, each feature within its bounds (``Feature.low``, ``Feature.high``)."""
    low = np.array([FEATURES[n].low for n in names], dtype=np.float32)
    high = np.array([FEATURES[n].high for n in names], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def action_space(phase: Phase) -> spaces.Box:
    """Normalised actions in [-1, 1]^k (spec section 5)."""
    return spaces.Box(-1.0, 1.0, shape=(len(phase.actions),), dtype=np.float32)


def reset_options(options: dict | None, n: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``options["state"]`` ``(6,)`` or ``(n, 6)`` and ``options["target"]`` ``(3,)`` or ``(n, 3)`` as arrays."""
    options = options or {}
    unknown = set(options) - {"state", "target"}
    if unknown:
        raise ValueError(f"unknown reset option(s) {sorted(unknown)}; use 'state' and/or 'target'")
    return _option_rows(options.get("state"), n, 6, "state"), _option_rows(options.get("target"), n, 3, "target")


def _option_rows(value, n: int, width: int, name: str) -> np.ndarray | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    if array.shape == (width,):
        array = np.tile(array, (n, 1))
    if array.shape != (n, width):
        raise ValueError(f"options['{name}'] must have shape ({width},) or ({n}, {width}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"options['{name}'] contains NaN or infinity")
    return array
