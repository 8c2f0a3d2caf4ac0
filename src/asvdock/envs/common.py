"""Pieces shared by the single and the batched environment: building the core, spaces, options."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from gymnasium import spaces

from asvdock.model.disturbances import Disturbances, disturbances_from
from asvdock.model.harbour import Harbour, load_harbour
from asvdock.model.plant import with_model_error
from asvdock.model.sensing import Sensing, sensing_from
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.model.vessel_file import Uncertainty
from asvdock.safety import ContactShield
from asvdock.sim.observations import FEATURES
from asvdock.sim.phase import Phase, load_phase
from asvdock.sim.simulator import DockingSimulator

HarbourOption = str | Path | Harbour
"""A harbour given by bundled name, file or object."""


def build_simulator(
    phase: str | Path | Phase,
    num_vessels: int,
    harbour: HarbourOption | list[HarbourOption] | tuple[HarbourOption, ...] | None,
    current: tuple[float, float] | None,
    vessel: str | Path | VesselParams | None,
    disturbances: Disturbances | dict | None = None,
    sensing: Sensing | dict | None = None,
    model_error: float | dict | Uncertainty | None = None,
) -> DockingSimulator:
    """The batched core for a phase given by name, file or object, with scene overrides; ``harbour`` may
    be a list: then each episode is in one of them (``DockingSimulator(harbours=...)``), the phase in the
    first. A contact shield is attached where the phase needs one (as ``asvdock.safety.shielded_simulator``).
    ``disturbances``: wind, waves and a varying current (:class:`asvdock.model.disturbances.Disturbances` or a
    mapping of its fields: m/s, s, m, rad), instead of the phase's ``[disturbances]``; ``None``: the phase's.
    ``sensing``: GNSS and heading errors with the observer in the loop (:class:`asvdock.model.sensing.Sensing`
    or a mapping of its fields: m, s, deg as the keys say), instead of the phase's ``[sensing]``.
    ``vessel``: bundled default, a vessel file or parameters; ``model_error``: the plant's per-episode error
    instead of the vessel file's ``[uncertainty]`` (a fraction f: mass, damping and force limits each by its
    own U[1 - f, 1 + f]; a mapping of ``[uncertainty]`` keys; 0: none), :func:`asvdock.model.plant.uncertainty_from`."""
    if not isinstance(vessel, VesselParams):
        vessel = load_vessel(vessel)
    vessel = with_model_error(vessel, model_error)
    harbours = None
    if isinstance(harbour, list | tuple):
        harbours = [h if isinstance(h, Harbour) else load_harbour(h, vessel) for h in harbour]
        harbour = harbours[0] if harbours else None
    elif harbour is not None and not isinstance(harbour, Harbour):
        harbour = load_harbour(harbour, vessel)
    if not isinstance(phase, Phase):
        phase = load_phase(phase, harbour=harbour)
    elif harbour is not None:
        phase = replace(phase, harbour=harbour)
    disturbances = disturbances_from(disturbances)  # ValueError naming the key and its unit
    sensing = sensing_from(sensing)  # a one-line ConfigError naming the key
    simulator = DockingSimulator(
        phase, num_vessels, vessel, current, harbours=harbours, disturbances=disturbances, sensing=sensing
    )
    if simulator.needs_shield:
        simulator.attach_shield(ContactShield(simulator))
    return simulator


def observation_space(names: tuple[str, ...]) -> spaces.Box:
    """Box of raw observations, each feature within its bounds (``Feature.low``, ``Feature.high``)."""
    low = np.array([FEATURES[n].low for n in names], dtype=np.float32)
    high = np.array([FEATURES[n].high for n in names], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def action_space(phase: Phase) -> spaces.Box:
    """Normalised actions in [-1, 1]^k (spec section 5)."""
    return spaces.Box(-1.0, 1.0, shape=(len(phase.actions),), dtype=np.float32)


RESET_OPTIONS = ("state", "target", "harbour", "berth")


def reset_options(options: dict | None, n: int) -> dict:
    """The keyword arguments of ``DockingSimulator.reset`` from a reset's ``options``: ``"state"`` ``(6,)`` or
    ``(n, 6)`` and ``"target"`` ``(3,)`` or ``(n, 3)`` as arrays; ``"harbour"`` (a name or index of the
    simulator's harbours) and ``"berth"`` (a berth name or index of each episode's harbour), one or one per
    episode, as given."""
    options = options or {}
    unknown = set(options) - set(RESET_OPTIONS)
    if unknown:
        raise ValueError(f"unknown reset option(s) {sorted(unknown)}; use {', '.join(RESET_OPTIONS)}")
    return {
        "states": _option_rows(options.get("state"), n, 6, "state"),
        "targets": _option_rows(options.get("target"), n, 3, "target"),
        "harbours": options.get("harbour"),
        "berths": options.get("berth"),
    }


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
