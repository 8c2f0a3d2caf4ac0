"""DP capability: what steady environmental load the thrusters can hold at all (docs/capability.md).

No simulation: the steady state of the model of docs/model.md, ``M nu_r' + D nu_r = tau + tau_env``, and the
thrusters' limits. Units: m/s, m, rad (degrees where a name ends in ``_deg``), kN, kNm. A *direction* is the
way the wind, the waves and the current all go *towards*, relative to the bow, positive towards starboard
(the convention of :mod:`asvdock.model.disturbances`, turned into the body frame): 0 pushes the ship ahead,
90 deg towards starboard, 180 deg astern (a head-on condition).

* :func:`station_keeping_demand`: the thrust ``tau`` [kN, kN, kNm] that holds the ship still over ground
  (``nu = 0``, so ``nu_r = -nu_c^b``) with ``nu_r' = 0``: ``tau = -D nu_c^b - tau_env``, with the library's
  own wind (:func:`~asvdock.model.disturbances.wind_load_of`, the vessel at rest over ground) and wave drift
  (:func:`~asvdock.model.disturbances.wave_drift_of`) and the current's damping through the relative velocity.
* :func:`capacity`: the largest ``lambda`` with ``lambda tau`` deliverable (``utilisation = 1 / lambda``):
  a linear programme (``scipy.optimize.linprog``, HiGHS) per convex piece of the thrust region.
* :func:`max_scale`: the largest scale ``s`` of a condition (wind ``s V``, Hs ``s H``, current ``s Vc``) that
  the thrusters can still hold, by root finding (Brent's method).
* :func:`capability_analysis`: all of these every few degrees; :meth:`Capability.write` writes
  ``capability.csv``, the figure and ``capability.json``.

**The thrust region.** An azimuth's force ``(f cos a, f sin a)`` with ``f in [f_low, f_high]``,
``a in [a_low, a_high]`` is the union of two circular sectors: forward thrust (radius ``f_high``, angles
``a_low..a_high``) and reverse thrust (radius ``-f_low``, the same angles turned by 180 deg). For the bundled
vessel these are a half-disk of 100 kN to the right and one of 70 kN to the left: their union is not convex.
Each sector with a span of at most 180 deg is convex; it is replaced by its inscribed polygon (vertices on the
arc every ``arc_step_deg``, plus the origin), and the best of the 2 x 2 combinations of the two azimuths'
pieces is taken. The inscribed polygon lies inside the sector and contains it scaled by ``cos(arc_step / 2)``,
so the exact ``lambda`` lies between the computed one and ``1 / cos(arc_step / 2)`` times it: the computed
``lambda`` is never too high, the utilisation never too low, each off by at most the relative
``1 / cos(arc_step / 2) - 1`` (3.8e-5 at 1 deg, :attr:`ThrustRegion.error_bound`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, fields, replace
from datetime import UTC, datetime
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from scipy.optimize import brentq, linprog

from asvdock.chart.plotting import save_figure
from asvdock.model.disturbances import hull_dimensions, wave_drift_of, wind_load_of, windage_areas
from asvdock.model.geometry import halfspaces_from_vertices
from asvdock.model.vessel import VesselParams, current_in_body_of, load_vessel
from asvdock.util.config import data_path
from asvdock.util.files import file_sha256, write_text_atomically
from asvdock.util.provenance import asvdock_version, git_commit

CAPABILITY_FILES = ("capability.csv", "capability.json", "capability.png", "capability.svg")
"""What :meth:`Capability.write` writes into its folder."""
DIRECTION_STEP_DEG = 5.0
"""[deg] Step of the relative directions of :func:`capability_analysis`."""
ARC_STEP_DEG = 1.0
"""[deg] Angular step of the inscribed polygons of the azimuth sectors (:func:`thrust_region`)."""
SCALE_TOLERANCE = 1e-4
"""[-] Absolute tolerance of :func:`max_scale`'s root."""
GUST_FACTOR = 2.0
"""[-] Gust allowance k of :func:`capability_analysis`: the design wind is ``V + k sigma_gust``. With the gusts'
correlation time of 30 s a 20-minute episode holds some 20 independent gusts, the largest of which is about 2
standard deviations."""


@dataclass(frozen=True)
class LoadCondition:
    """Steady wind, waves and current, all from one direction (given separately)."""

    wind_speed: float = 0.0
    """Wind speed V_w [m/s] (mean, or mean plus a gust allowance)."""
    wave_height: float = 0.0
    """Significant wave height Hs [m] (the mean drift model does not use the period)."""
    current_speed: float = 0.0
    """Current speed Vc [m/s]."""

    def __post_init__(self) -> None:
        units = {"wind_speed": "m/s", "wave_height": "m", "current_speed": "m/s"}
        for item in fields(self):
            value = non_negative(f"capability: {item.name}", getattr(self, item.name), units[item.name])
            object.__setattr__(self, item.name, value)

    def scaled(self, scale: float) -> LoadCondition:
        """Wind ``s V_w``, Hs ``s Hs``, current ``s Vc`` (the loads are not linear in ``s``)."""
        return LoadCondition(scale * self.wind_speed, scale * self.wave_height, scale * self.current_speed)

    @property
    def calm(self) -> bool:
        return self.wind_speed == 0.0 and self.wave_height == 0.0 and self.current_speed == 0.0


def non_negative(name: str, value: float, unit: str) -> float:
    """``value`` as a float; ``ValueError`` naming ``name`` and its ``unit`` unless it is finite and >= 0."""
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0 {unit}, got {value}")
    return value


# ----------------------------------------------------------------------------- the demand
def environment_load(vessel: VesselParams, condition: LoadCondition, direction: float) -> np.ndarray:
    """``tau_env = [X, Y, N]`` [kN, kN, kNm] of the wind and the wave drift on the vessel at rest over ground,
    both going towards ``direction`` [rad, relative to the bow]: :func:`wind_load_of` (``u = v = 0``, so the
    relative wind is the wind) plus :func:`wave_drift_of`, with the simulator's hull dimensions and windage."""
    length, beam = hull_dimensions(vessel.hull)
    frontal, lateral = windage_areas(length, beam)
    wind = wind_load_of(0.0, 0.0, 0.0, condition.wind_speed, direction, frontal, lateral, length)
    waves = wave_drift_of(0.0, condition.wave_height, direction, length, beam)
    return np.add(wind, waves)


def current_damping(vessel: VesselParams, speed: float, direction: float) -> np.ndarray:
    """``D nu_r`` [kN, kN, kNm] of the vessel at rest over ground in a current of ``speed`` [m/s] going towards
    ``direction`` [rad, relative to the bow]: ``nu_r = nu - nu_c^b = -nu_c^b`` (:func:`current_in_body_of`)."""
    u_c, v_c = current_in_body_of(0.0, speed, direction)
    return vessel.damping @ np.array([-u_c, -v_c, 0.0])


def station_keeping_demand(vessel: VesselParams, condition: LoadCondition, direction: float) -> np.ndarray:
    """The thrust ``tau`` [kN, kN, kNm] that holds the vessel still over ground against ``condition`` going towards
    ``direction`` [rad, relative to the bow]: the steady state ``nu_r' = 0`` of
    ``M nu_r' = tau + tau_env - D nu_r`` at ``nu_r = -nu_c^b``, i.e. ``tau = D nu_r - tau_env``."""
    return current_damping(vessel, condition.current_speed, direction) - environment_load(vessel, condition, direction)


# ----------------------------------------------------------------------------- the thrust region
@dataclass(frozen=True)
class ThrustRegion:
    """What the thrusters can deliver, as convex pieces: ``tau = G^T [f_x1, f_x2, f_y1, f_y2, f_3]``."""

    configuration: np.ndarray
    """G (5, 3): the vessel's ``thrust_matrix``, ``tau = [f_x1, f_x2, f_y1, f_y2, f_3] @ G``."""
    pieces: tuple[tuple[tuple[np.ndarray, np.ndarray], ...], ...]
    """Per azimuth, its convex pieces (forward, reverse) as half-spaces ``A [f_x, f_y] <= b`` [kN]."""
    tunnel: tuple[float, float]
    """[low, high] tunnel force [kN]."""
    arc_step: float
    """[rad] Angular step of the inscribed polygons."""

    @property
    def error_bound(self) -> float:
        """[-] ``1 / cos(arc_step / 2) - 1``: the exact ``lambda`` is at most ``1 + error_bound`` times
        :func:`capacity`'s, and never below it."""
        return 1.0 / math.cos(0.5 * self.arc_step) - 1.0


def sector_halfspaces(radius: float, low: float, high: float, arc_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-spaces ``(A, b)`` of the polygon inscribed in the sector of ``radius`` [kN] between the angles ``low``
    and ``high`` [rad] (``0 < high - low <= pi``): the origin and vertices on the arc at most ``arc_step`` [rad]
    apart. A sector of radius 0 is the origin alone."""
    if radius == 0.0:
        return np.vstack([np.eye(2), -np.eye(2)]), np.zeros(4)
    angles = np.linspace(low, high, math.ceil((high - low) / arc_step - 1e-9) + 1)
    arc = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    return halfspaces_from_vertices(np.vstack([[0.0, 0.0], arc]))


def thrust_region(vessel: VesselParams, arc_step_deg: float = ARC_STEP_DEG) -> ThrustRegion:
    """The :class:`ThrustRegion` of ``vessel``'s action limits (``action_low``, ``action_high``: f1, f2, f3 [kN],
    a1, a2 [rad]). ``ValueError`` for limits it cannot represent: a force range without 0 kN or an azimuth
    angle range wider than 180 deg (or empty)."""
    low, high = vessel.action_low, vessel.action_high
    for name, index in (("f1", 0), ("f2", 1), ("f3", 2)):
        if not low[index] <= 0.0 <= high[index]:
            raise ValueError(f"capability: the {name} range [{low[index]}, {high[index]}] kN must include 0 kN")
    arc_step = math.radians(arc_step_deg)
    pieces = []
    for index in (0, 1):
        a_low, a_high = low[3 + index], high[3 + index]
        if not 0.0 < a_high - a_low <= math.pi + 1e-12:
            raise ValueError(
                f"capability: the azimuth angle range [{math.degrees(a_low):g}, {math.degrees(a_high):g}] deg "
                "must span more than 0 and at most 180 deg"
            )
        forward = sector_halfspaces(high[index], a_low, a_high, arc_step)
        reverse = sector_halfspaces(-low[index], a_low + math.pi, a_high + math.pi, arc_step)
        pieces.append((forward, reverse))
    return ThrustRegion(vessel.thrust_matrix, tuple(pieces), (float(low[2]), float(high[2])), arc_step)


# ----------------------------------------------------------------------------- capacity
@dataclass(frozen=True)
class Capacity:
    """How far a demand fits the thrusters."""

    factor: float
    """The largest ``lambda`` with ``lambda tau`` deliverable [-]; inf for a zero demand."""
    forces: np.ndarray
    """(5,): ``[f_x1, f_x2, f_y1, f_y2, f_3]`` [kN] that deliver ``factor tau`` (zeros for a zero demand)."""

    @property
    def utilisation(self) -> float:
        """``1 / lambda`` [-]: the share of the thrusters' reach in the demand's direction that it uses; at most 1:
        the thrusters hold it."""
        return 1.0 / self.factor


def capacity(region: ThrustRegion, demand: np.ndarray) -> Capacity:
    """The largest ``lambda >= 0`` such that ``lambda demand`` [kN, kN, kNm] is deliverable within ``region``.

    For each combination of the azimuths' pieces, the linear programme: maximise ``lambda`` over
    ``z = [f_x1, f_x2, f_y1, f_y2, f_3, lambda]`` subject to ``G^T f - lambda demand = 0``,
    ``A_i [f_xi, f_yi] <= b_i`` (azimuth i in its piece), ``f_3`` within the tunnel's range, ``lambda >= 0``;
    the best of the four."""
    demand = np.asarray(demand, dtype=float)
    if not np.any(demand):
        return Capacity(math.inf, np.zeros(5))
    equality = np.hstack([region.configuration.T, -demand[:, None]])
    bounds = [(None, None)] * 4 + [region.tunnel, (0.0, None)]
    objective = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -1.0])
    best = None
    for (A1, b1), (A2, b2) in product(*region.pieces):
        inequality = np.zeros((len(A1) + len(A2), 6))
        inequality[: len(A1), [0, 2]] = A1
        inequality[len(A1) :, [1, 3]] = A2
        result = linprog(
            objective, A_ub=inequality, b_ub=np.concatenate([b1, b2]), A_eq=equality, b_eq=np.zeros(3), bounds=bounds
        )
        if result.status != 0:
            raise RuntimeError(f"capability: linprog failed for demand {demand.tolist()}: {result.message}")
        if best is None or result.x[5] > best[5]:
            best = result.x
    return Capacity(float(best[5]), best[:5])


def utilisation(region: ThrustRegion, demand: np.ndarray) -> float:
    """:attr:`Capacity.utilisation` of ``demand`` [kN, kN, kNm]: 0 for no demand, above 1 where it cannot be held."""
    return capacity(region, demand).utilisation


def max_scale(
    vessel: VesselParams,
    region: ThrustRegion,
    condition: LoadCondition,
    direction: float,
    tolerance: float = SCALE_TOLERANCE,
) -> float:
    """The largest scale ``s`` [-] of ``condition`` going towards ``direction`` [rad, relative to the bow] that the
    thrusters hold: the root of ``utilisation(station_keeping_demand(condition.scaled(s))) = 1``.

    Bracketed by doubling from ``s = 1``, then found by Brent's method (``scipy.optimize.brentq``) to
    ``tolerance``; inf for a calm condition. It takes the utilisation to grow with ``s`` (0 at ``s = 0``), as it
    does when the loads' parts push the same way (one direction for all)."""
    if condition.calm:
        return math.inf

    def excess(scale: float) -> float:
        return utilisation(region, station_keeping_demand(vessel, condition.scaled(scale), direction)) - 1.0

    low, high = 0.0, 1.0
    while excess(high) <= 0.0:
        low, high = high, 2.0 * high
    return float(brentq(excess, low, high, xtol=tolerance))


def pure_capacities(region: ThrustRegion) -> dict[str, float]:
    """The largest pure surge ahead and astern and pure sway to starboard and port [kN] (the other two components
    held at 0, the yaw moment balanced), and the largest pure yaw moment either way [kNm]."""
    unit = {
        "surge_ahead_kN": (1.0, 0.0, 0.0),
        "surge_astern_kN": (-1.0, 0.0, 0.0),
        "sway_starboard_kN": (0.0, 1.0, 0.0),
        "sway_port_kN": (0.0, -1.0, 0.0),
        "yaw_clockwise_kNm": (0.0, 0.0, 1.0),
        "yaw_anticlockwise_kNm": (0.0, 0.0, -1.0),
    }
    return {name: capacity(region, np.array(direction)).factor for name, direction in unit.items()}


# ----------------------------------------------------------------------------- the analysis
@dataclass
class Capability:
    """A capability analysis: one row per relative direction, and its settings."""

    rows: list[dict[str, float]]
    settings: dict[str, Any]
    capacities: dict[str, float]
    """:func:`pure_capacities` [kN, kNm]."""

    def holdable_directions(self, column: str = "utilisation") -> list[tuple[float, float]]:
        """The ranges ``(first, last)`` [deg] of consecutive directions whose ``column`` is at most 1, on the
        analysis' grid; a range across 0 deg starts at its negative end (e.g. ``(-45, 45)``)."""
        directions = [row["direction_deg"] for row in self.rows]
        held = [row[column] <= 1.0 for row in self.rows]
        if all(held):
            return [(directions[0], directions[-1])]
        start = held.index(False)  # rotate so that the list starts with a direction that is not held
        order = list(range(start, len(held))) + list(range(start))
        ranges: list[tuple[float, float]] = []
        for previous, index in zip([None, *order], order, strict=False):
            if not held[index]:
                continue
            if previous is None or not held[previous]:
                ranges.append((directions[index], directions[index]))
            else:
                ranges[-1] = (ranges[-1][0], directions[index])
        return sorted((first - 360.0 if first > last else first, last) for first, last in ranges)

    def to_json(self) -> dict[str, Any]:
        """Settings, provenance, the pure capacities, the holdable ranges and the rows."""
        return {
            "settings": self.settings,
            "asvdock": {"version": asvdock_version(), "git_commit": git_commit()},
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "capacities": self.capacities,
            "holdable_directions_deg": {
                "mean_wind": self.holdable_directions("utilisation"),
                "gust_allowance": self.holdable_directions("utilisation_gust"),
            },
            "rows": self.rows,
        }

    def write(self, directory: str | Path, figure: Figure) -> list[Path]:
        """Write ``capability.csv``, ``figure`` (``capability.png`` and ``.svg``) and ``capability.json`` into
        ``directory``, each atomically, the JSON last (an earlier one removed first), so that a
        ``capability.json`` always has the CSV and figure of its run beside it; their paths."""
        folder = Path(directory)
        csv_path, json_path = folder / CAPABILITY_FILES[0], folder / CAPABILITY_FILES[1]
        json_path.unlink(missing_ok=True)
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=list(self.rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows)
        write_text_atomically(csv_path, text.getvalue())
        figures = save_figure(figure, folder / "capability")
        write_text_atomically(json_path, json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n")
        return [csv_path, *figures, json_path]


def capability_row(
    vessel: VesselParams, region: ThrustRegion, condition: LoadCondition, gusty: LoadCondition, direction_deg: float
) -> dict[str, float]:
    """One direction [deg, relative to the bow]: the demand [kN, kN, kNm], utilisation and max scale [-] at the
    mean ``condition`` and at ``gusty`` (the same with the gust allowance on the wind)."""
    direction = math.radians(direction_deg)
    row: dict[str, float] = {"direction_deg": direction_deg}
    for suffix, weather in (("", condition), ("_gust", gusty)):
        demand = station_keeping_demand(vessel, weather, direction)
        row |= {
            f"demand_X_kN{suffix}": float(demand[0]) + 0.0,  # + 0.0: no -0.0 in the files
            f"demand_Y_kN{suffix}": float(demand[1]) + 0.0,
            f"demand_N_kNm{suffix}": float(demand[2]) + 0.0,
            f"utilisation{suffix}": utilisation(region, demand),
            f"max_scale{suffix}": max_scale(vessel, region, weather, direction),
        }
    return row


def capability_analysis(
    condition: LoadCondition,
    vessel_file: str | Path | None = None,
    gust_sigma: float = 0.0,
    gust_factor: float = GUST_FACTOR,
    step_deg: float = DIRECTION_STEP_DEG,
    arc_step_deg: float = ARC_STEP_DEG,
) -> Capability:
    """The demand, utilisation and largest holdable scale of ``condition`` at every relative direction
    ``0, step_deg, ... < 360`` [deg] for the vessel of ``vessel_file`` (default the bundled one), at the mean wind
    and with the gust allowance ``V_w + k sigma_gust`` (``gust_sigma`` [m/s], ``gust_factor`` k [-]).

    ``ValueError`` for a calm condition, a negative or non-finite gust setting, a step outside (0, 360) deg or a
    vessel :func:`thrust_region` cannot represent; ``ConfigError`` (a ``ValueError``) for a bad vessel file."""
    if condition.calm:
        raise ValueError("capability: the condition is calm (no wind, waves or current): nothing to hold")
    gust_sigma = non_negative("capability: gust_sigma", gust_sigma, "m/s")
    gust_factor = non_negative("capability: gust_factor", gust_factor, "-")
    if not (math.isfinite(step_deg) and 0.0 < step_deg < 360.0):
        raise ValueError(f"capability: step_deg must be within (0, 360) deg, got {step_deg}")
    path = Path(vessel_file) if vessel_file is not None else data_path("vessel.toml")
    vessel = load_vessel(path)
    region = thrust_region(vessel, arc_step_deg)
    gusty = replace(condition, wind_speed=condition.wind_speed + gust_factor * gust_sigma)
    directions = np.arange(0.0, 360.0 - 1e-9, step_deg)
    rows = [capability_row(vessel, region, condition, gusty, float(d)) for d in directions]
    settings = {
        "condition": {
            "wind_speed_m_s": condition.wind_speed,
            "wave_height_m": condition.wave_height,
            "current_speed_m_s": condition.current_speed,
            "gust_sigma_m_s": gust_sigma,
            "gust_factor": gust_factor,
            "design_wind_speed_m_s": gusty.wind_speed,
        },
        "direction": "the way wind, waves and current all go towards, relative to the bow, positive to starboard",
        "direction_step_deg": step_deg,
        "arc_step_deg": arc_step_deg,
        "capacity_relative_error_bound": region.error_bound,
        "scale_tolerance": SCALE_TOLERANCE,
        "vessel": {
            "name": vessel.name,
            "file": str(vessel_file) if vessel_file is not None else "bundled (asvdock/data/vessel.toml)",
            "sha256": file_sha256(path),
            "azimuth_positions_m": vessel.azimuth_positions.tolist(),
            "tunnel_position_m": vessel.tunnel_position.tolist(),
            "force_low_kN": vessel.action_low[:3].tolist(),
            "force_high_kN": vessel.action_high[:3].tolist(),
            "azimuth_angle_deg": np.degrees([vessel.action_low[3:], vessel.action_high[3:]]).T.tolist(),
        },
    }
    return Capability(rows, settings, pure_capacities(region))


DEMAND_DIGITS = {"demand_X_kN": 1, "demand_Y_kN": 1, "demand_N_kNm": 0}
"""Decimals of the demand's columns in :func:`markdown_table`."""


def markdown_table(capability: Capability, every_deg: float = 45.0) -> str:
    """The rows at the directions that are multiples of ``every_deg`` [deg] as a markdown table: demand, utilisation
    and largest holdable scale, at the mean wind and with the gust allowance."""
    lines = [
        "| direction [deg] | X [kN] | Y [kN] | N [kNm] | utilisation | max scale | utilisation (gusts) "
        "| max scale (gusts) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in capability.rows:
        if math.remainder(row["direction_deg"], every_deg) == 0.0:
            demand = [round(row[key], digits) + 0.0 for key, digits in DEMAND_DIGITS.items()]  # + 0.0: no "-0.0"
            lines.append(
                f"| {row['direction_deg']:g} | {demand[0]:.1f} | {demand[1]:.1f} | {demand[2]:.0f} "
                f"| {row['utilisation']:.3f} | {row['max_scale']:.3f} | {row['utilisation_gust']:.3f} "
                f"| {row['max_scale_gust']:.3f} |"
            )
    return "\n".join(lines)
