"""Observation features by name: what a phase's agent sees, one registry entry per input.

A phase lists its inputs by name (``observations = ["SV1", "x_near", "y_near"]``); each name is a
:class:`Feature` of :data:`FEATURES` (its unit, what it is, and how the simulator fills it for N vessels at
once) or one of the thesis's state vectors of :data:`STATE_VECTORS`, which stands for its list of features
(spec table 4). Adding an input is one entry here: no flags, no combinations.

A feature with ``derive`` can be computed from others (``derived_from``), so that an agent trained with it
acts on an environment that does not give it (:meth:`asvdock.agents.files.Agent.act`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from difflib import get_close_matches
from functools import cache
from typing import Any

import numpy as np

from asvdock.model.scene import NEAR_FIELD_SCALE, near_field_of, near_fields
from asvdock.model.vessel import ACTION_NAMES
from asvdock.util.config import ConfigError

ZONE_RANGE = 200.0
"""[m] Saturation of ``zone_gap``: beyond full astern's stopping distance from sea (75-85 s, under 200 m)."""
WALL_RANGE = 20.0
"""[m] Distance from a docking-area edge beyond which the wall inputs of a vertex read 0."""
LOAD_FORCE_SCALE = 100.0
"""[kN] Unit of the ``load_x``, ``load_y`` inputs: about the sway force the bundled vessel's thrusters can hold."""
LOAD_MOMENT_SCALE = 4000.0
"""[kNm] Unit of the ``load_n`` input (100 kN at about half the bundled vessel's length)."""
WALL_VERTICES = 5
"""Safety-hull vertices the wall inputs describe (the bundled vessel's bow, starboard shoulder, starboard
stern, port stern, port shoulder)."""

Fill = Callable[[Any], np.ndarray]
"""``sim -> (N,)``: a feature's raw value for each vessel of a :class:`asvdock.sim.simulator.DockingSimulator`
(which imports this module, so the type is not named here), now."""


@dataclass(frozen=True)
class Feature:
    """One observation input: its name, unit, meaning and how it is computed for N vessels."""

    name: str
    unit: str
    doc: str
    fill: Fill
    low: float = -np.inf
    """Lower bound of the raw value (the observation space's); -inf: unbounded."""
    high: float = np.inf
    thesis: bool = True
    """False for the inputs that are not in the thesis."""
    derived_from: tuple[str, ...] = ()
    """Features this one can be computed from (with ``derive``), in the order ``derive`` takes them."""
    derive: Callable[[np.ndarray], np.ndarray] | None = None
    """``(N, len(derived_from)) -> (N,)``: this feature from the columns of ``derived_from``."""


def _table_row(row: int) -> Fill:
    """The measurement kernel's row ``row`` (asvdock.model.scene._MEASURED)."""
    return lambda sim: sim.measurements.table[row]


def _last_action(actuator: int) -> Fill:
    return lambda sim: sim.last_action[:, actuator]


def _action_change(actuator: int) -> Fill:
    return lambda sim: sim.action_change[:, actuator]


def _wall_nearness(vertex: int) -> Fill:
    return lambda sim: np.maximum(1.0 - sim.vertex_gaps()[0][:, vertex] / WALL_RANGE, 0.0)


def _wall_closing(vertex: int) -> Fill:
    def fill(sim: Any) -> np.ndarray:
        gaps, closing = sim.vertex_gaps()
        return np.where(1.0 - gaps[:, vertex] / WALL_RANGE > 0.0, closing[:, vertex], 0.0)

    return fill


def _unmodelled_load(axis: int, scale: float) -> Fill:
    return lambda sim: sim.unmodelled_loads()[:, axis] / scale


def _near_x(columns: np.ndarray) -> np.ndarray:
    return near_fields(columns[:, 0], columns[:, 1])[0]


def _near_y(columns: np.ndarray) -> np.ndarray:
    return near_fields(columns[:, 0], columns[:, 1])[1]


def _features() -> dict[str, Feature]:
    features = [
        Feature("x_tilde", "m", "Target's surge-axis offset in the body frame (spec eq. 3.12).", _table_row(0)),
        Feature("y_tilde", "m", "Target's sway-axis offset in the body frame (spec eq. 3.12).", _table_row(1)),
        Feature("psi_tilde", "rad", "Heading error psi - psi_d, wrapped to [-pi, pi).", _table_row(2)),
        Feature("u", "m/s", "Surge velocity over ground.", _table_row(3)),
        Feature("v", "m/s", "Sway velocity over ground.", _table_row(4)),
        Feature("r", "rad/s", "Yaw rate.", _table_row(5)),
        Feature("l", "-", "Contact: 1 where a safety-hull vertex is outside the docking area.", _table_row(6), 0, 1),
        Feature("d_obs", "m", "Distance from the safety hull to the closest obstacle (eq. 3.17).", _table_row(7)),
        Feature("psi_tilde_obs", "rad", "Heading relative to the closest obstacle's direction.", _table_row(8)),
        Feature("f_a", "-", "Share of the hull inside the berth rectangle.", lambda sim: sim.measurements.f_a, 0, 1),
        Feature("f_a_dot", "1/s", "Rate of change of f_a.", lambda sim: sim.f_a_dot),
        Feature("h", "-", "1 where the whole safety hull is inside the speed zone.", _table_row(12), 0, 1),
        *(
            Feature(f"last_{name}", "-", f"Last applied {name}, normalised to [-1, 1] (SV4).", _last_action(i))
            for i, name in enumerate(ACTION_NAMES)
        ),
        *(
            Feature(f"delta_{name}", "-", f"Change of {name} over the last step, normalised (SV4).", _action_change(i))
            for i, name in enumerate(ACTION_NAMES)
        ),
        Feature(
            "x_near",
            "m",
            f"x~ saturated, x~ / (1 + d_d / {NEAR_FIELD_SCALE:g} m): metres near the berth, the bearing far off.",
            _table_row(9),
            thesis=False,
            derived_from=("x_tilde", "y_tilde"),
            derive=_near_x,
        ),
        Feature(
            "y_near",
            "m",
            f"y~ saturated, y~ / (1 + d_d / {NEAR_FIELD_SCALE:g} m).",
            _table_row(10),
            thesis=False,
            derived_from=("x_tilde", "y_tilde"),
            derive=_near_y,
        ),
        Feature(
            "zone_gap",
            "m",
            f"How far the hull still has to go into the speed zone (0 inside), saturated at {ZONE_RANGE:g} m.",
            lambda sim: np.minimum(sim.measurements.zone_gap, ZONE_RANGE),
            0.0,
            ZONE_RANGE,
            thesis=False,
        ),
        Feature(
            "u_r", "m/s", "Surge through the water, as a speed log measures it.", lambda s: s.nu_r[:, 0], thesis=False
        ),
        Feature("v_r", "m/s", "Sway through the water.", lambda s: s.nu_r[:, 1], thesis=False),
        *(
            Feature(
                f"near_{k}",
                "-",
                f"Nearness of safety-hull vertex {k} to its closest docking-area edge, 1 - gap / {WALL_RANGE:g} m, "
                "at least 0.",
                _wall_nearness(k),
                thesis=False,
            )
            for k in range(WALL_VERTICES)
        ),
        *(
            Feature(
                f"closing_{k}",
                "m/s",
                f"Speed at which vertex {k} closes on that edge, yaw included (0 beyond {WALL_RANGE:g} m).",
                _wall_closing(k),
                thesis=False,
            )
            for k in range(WALL_VERTICES)
        ),
        *(
            Feature(
                f"load_{axis}",
                "-",
                f"Unmodelled {what} on the vessel (wind, waves, current: tau_env + D nu_c^b, body frame) per "
                f"{scale:g} {unit}; with sensing, the observer's bias estimate times M.",
                _unmodelled_load(k, scale),
                thesis=False,
            )
            for k, (axis, what, scale, unit) in enumerate(
                (
                    ("x", "surge force", LOAD_FORCE_SCALE, "kN"),
                    ("y", "sway force", LOAD_FORCE_SCALE, "kN"),
                    ("n", "yaw moment", LOAD_MOMENT_SCALE, "kNm"),
                )
            )
        ),
    ]
    return {feature.name: feature for feature in features}


FEATURES: dict[str, Feature] = _features()
"""Every observation input by name."""

STATE_VECTORS: dict[str, tuple[str, ...]] = {
    "SV1": ("x_tilde", "y_tilde", "psi_tilde", "u", "v", "r", "l", "d_obs", "psi_tilde_obs"),
    "SV2": ("x_tilde", "y_tilde", "psi_tilde", "u", "v", "r", "l", "d_obs", "psi_tilde_obs", "f_a", "f_a_dot"),
    "SV3": ("x_tilde", "y_tilde", "psi_tilde", "u", "v", "r", "l", "d_obs", "psi_tilde_obs", "h"),
    "SV4": (
        *("x_tilde", "y_tilde", "psi_tilde", "u", "v", "r", "l", "d_obs", "psi_tilde_obs"),
        *(f"last_{name}" for name in ACTION_NAMES),
        *(f"delta_{name}" for name in ACTION_NAMES),
    ),
}
"""The thesis's state vectors (spec table 4) as named feature lists."""

MEASUREMENT_PREFIX = (
    "x_tilde",
    "y_tilde",
    "psi_tilde",
    "u",
    "v",
    "r",
    "l",
    "d_obs",
    "psi_tilde_obs",
    "x_near",
    "y_near",
)
"""Features in the order of the measurement kernel's first rows: a list that starts them is a slice of it."""


def expand(names: Sequence[str], where: str = "observations") -> tuple[str, ...]:
    """Feature names with each state-vector name replaced by its features; unknown names are refused with
    the closest known one."""
    expanded: list[str] = []
    for name in names:
        if not isinstance(name, str):
            raise ConfigError(f"{where}: feature names are strings, got {name!r}")
        if name in STATE_VECTORS:
            expanded.extend(STATE_VECTORS[name])
        elif name in FEATURES:
            expanded.append(name)
        else:
            close = get_close_matches(name, [*STATE_VECTORS, *FEATURES], n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f"; known: {', '.join([*STATE_VECTORS, *FEATURES])}"
            raise ConfigError(f"{where}: unknown feature '{name}'{hint}")
    if not expanded:
        raise ConfigError(f"{where}: must name at least one feature")
    repeated = sorted({name for name in expanded if expanded.count(name) > 1})
    if repeated:
        raise ConfigError(f"{where}: feature(s) {', '.join(repeated)} listed twice")
    return tuple(expanded)


def state_vector_of(names: Sequence[str]) -> str:
    """The thesis state vector a feature list starts with, and ``+ n`` for the inputs after it (``SV1 + 2``)."""
    for vector, features in sorted(STATE_VECTORS.items(), key=lambda item: -len(item[1])):
        if tuple(names[: len(features)]) == features:
            extra = len(names) - len(features)
            return vector + (f" + {extra}" if extra else "")
    return "custom"


@cache
def _measured_prefix(names: tuple[str, ...]) -> int:
    """How many of ``names`` are, from the start, the measurement kernel's rows in its order."""
    count = 0
    while count < min(len(names), len(MEASUREMENT_PREFIX)) and names[count] == MEASUREMENT_PREFIX[count]:
        count += 1
    return count


def fill_observations(sim: Any, names: tuple[str, ...]) -> np.ndarray:
    """Raw observations ``(N, len(names))`` of the simulator's vessels, in the order of ``names``: the leading
    features that are the measurement kernel's rows copied as one block, the rest filled one by one."""
    table, prefix = sim.measurements.table, _measured_prefix(names)
    if prefix == len(names):
        return np.ascontiguousarray(table[:prefix].T)
    obs = np.empty((len(names), sim.num_vessels))
    obs[:prefix] = table[:prefix]
    for row in range(prefix, len(names)):
        obs[row] = FEATURES[names[row]].fill(sim)
    return np.ascontiguousarray(obs.T)


@dataclass(frozen=True)
class Derivation:
    """How to build observations of ``target`` names from observations of ``source`` names."""

    source: tuple[str, ...]
    target: tuple[str, ...]
    steps: tuple[tuple[str, tuple[int, ...]], ...]
    """Per target feature: its name and the source columns it is taken (one) or derived (several) from."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        out = np.empty((len(obs), len(self.target)))
        for column, (name, columns) in enumerate(self.steps):
            derive = FEATURES[name].derive
            out[:, column] = obs[:, columns[0]] if derive is None else derive(obs[:, list(columns)])
        return out


def derivation(source: Sequence[str], target: Sequence[str]) -> Derivation:
    """The :class:`Derivation` of ``target`` features from ``source`` ones; a ``ValueError`` names the first
    target feature that is neither in ``source`` nor derivable from it."""
    source, target = tuple(source), tuple(target)
    steps = []
    for name in target:
        feature = FEATURES[name]
        if name in source:
            steps.append((name, (source.index(name),)))
        elif feature.derive is not None and all(base in source for base in feature.derived_from):
            steps.append((name, tuple(source.index(base) for base in feature.derived_from)))
        else:
            raise ValueError(f"input '{name}' is neither observed nor derivable from {', '.join(source)}")
    return Derivation(source, target, tuple(steps))


__all__ = [
    "FEATURES",
    "STATE_VECTORS",
    "WALL_RANGE",
    "ZONE_RANGE",
    "Derivation",
    "Feature",
    "derivation",
    "expand",
    "fill_observations",
    "near_field_of",
    "state_vector_of",
]
