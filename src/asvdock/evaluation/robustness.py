"""Robustness sweeps (issue 30 item 4): an agent and the classical controller on the same seeded starts under
growing disturbances, one named *axis* at a time (docs/robustness.md).

An :class:`Axis` is a named part of the sweep: its unit, the magnitudes it sweeps and how a magnitude becomes
a :class:`Condition` (what the episodes meet besides the phase: a constant current, the disturbance
settings of :class:`asvdock.model.disturbances.Disturbances`, the sensor errors of
:class:`asvdock.model.sensing.Sensing` and a model error of the simulated vessel). :data:`AXES` holds them:

* ``wind``: mean wind speed V_w [m/s] with gusts of standard deviation :data:`GUST_INTENSITY` x V_w;
* ``waves``: significant wave height Hs [m] with the peak period Tp = :data:`PEAK_PERIOD_FACTOR` sqrt(Hs);
* ``current``: a constant current [m/s];
* ``gnss``: the GNSS position noise sigma_p [m] with the observer in the loop, its bias and the heading noise
  by :func:`gnss_sensing`;
* ``model_error``: a fraction f [-]: the simulated vessel's mass, damping and thruster force limits each
  scaled by its own factor drawn per episode from U[1 - f, 1 + f] (:func:`asvdock.model.plant.shorthand`),
  the controllers keeping the nominal model;
* ``combined``: the issue's combined condition scaled from 0 to 1 (:data:`COMBINED`: wind 10 m/s with its
  gusts, Hs 1 m, current 0.25 m/s, GNSS noise 0.5 m with its heading noise 0.5 deg, model error 0.2).

Every disturbance goes the same way, :func:`onshore_direction`: from the phase's target towards the nearest
point of the water's outline, onto the quay beside the berth (the worst case of a berthing). Magnitude 0 of
every axis is calm water, the phase as it is, so it gives exactly a plain evaluation's episodes.

:func:`robustness_sweep` evaluates every (axis, magnitude, controller) of the grid with the batched
:func:`~asvdock.evaluation.rollout.evaluate` on one set of starts drawn with the seed
(:func:`~asvdock.evaluation.scorecard.draw_starts`); a condition met twice (calm water, magnitude 0 of every
axis) is evaluated once per controller. :meth:`Robustness.write` writes ``robustness.csv`` (one row per
axis, magnitude and controller), the figure and ``robustness.json`` (settings and provenance);
``asvdock robustness AGENT`` does both.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from tqdm.auto import tqdm

from asvdock.agents.controllers import ControllerError, resolve_controller
from asvdock.chart.plotting import plt, save_figure
from asvdock.evaluation.compare import CLASSICAL, comparison_phase
from asvdock.evaluation.metrics import SuccessCriteria
from asvdock.evaluation.rollout import Evaluation, evaluate, json_ready, write_csv
from asvdock.evaluation.scorecard import agent_record, draw_starts
from asvdock.model.disturbances import Disturbances
from asvdock.model.sensing import Sensing
from asvdock.sim.phase import Phase
from asvdock.util.config import closest_name
from asvdock.util.files import write_text_atomically
from asvdock.util.provenance import asvdock_version, git_commit

ROBUSTNESS_FILES = ("robustness.csv", "robustness.json", "robustness.png", "robustness.svg")
"""What :meth:`Robustness.write` writes into its folder."""
GUST_INTENSITY = 0.15
"""[-] Gust standard deviation per m/s of mean wind: sigma_gust = 0.15 V_w (a turbulence intensity of 15 %,
typical near the sea surface); the gusts keep the model's correlation time of 30 s."""
PEAK_PERIOD_FACTOR = 4.0
"""[s / sqrt(m)] The peak period Tp = 4 sqrt(Hs) of a sea state of significant height Hs: inside the range
3.6 <= Tp / sqrt(Hs) <= 5 where DNV-RP-C205 finds the JONSWAP spectrum a reasonable model, the
short, steep seas of a fetch-limited harbour. Recorded; the mean-drift model does not use Tp."""
HEADING_PER_GNSS = 1.0
"""[deg/m] Heading noise per metre of GNSS noise on the ``gnss`` axis: sigma_psi = 1 deg/m x sigma_p (0.5 deg at
0.5 m, a GNSS compass whose two antennas share the position's errors; 2 deg at 2 m, a poor one)."""
GNSS_BIAS_SHARE = 0.5
"""[-] GNSS bias per unit of GNSS noise on the ``gnss`` axis: sigma_b = 0.5 sigma_p, correlation time
:data:`GNSS_BIAS_TIME` (the slow multipath and atmosphere part of a receiver's error)."""
GNSS_BIAS_TIME = 300.0
"""[s] Correlation time of the GNSS bias on the ``gnss`` axis (the model's default)."""
Direction = float | tuple[float, float]
"""A direction [rad, towards, from North], or a range ``(low, high)`` of them drawn uniformly per episode."""
DIRECTIONS = {
    "onshore": "every disturbance towards the nearest point of the water's outline from the target",
    "any": "the wind's, the waves' and the current's directions each drawn uniformly in [-180, 180) deg per episode",
}
"""The ways the disturbances go (``directions`` of :func:`robustness_sweep`), with their rule in words."""
COMBINED = {
    "wind_speed_m_s": 10.0,
    "wave_height_m": 1.0,
    "current_speed_m_s": 0.25,
    "gnss_sigma_m": 0.5,
    "model_error": 0.2,
}
"""The issue's combined condition at scale 1 (gusts by :data:`GUST_INTENSITY`, Tp by :data:`PEAK_PERIOD_FACTOR`,
the GNSS bias and the heading noise, 0.5 deg, by :func:`gnss_sensing`)."""


@dataclass(frozen=True)
class Condition:
    """What the episodes of one point of the sweep meet besides the phase; calm water by default."""

    current: tuple[float, Direction] | None = None
    """Constant current (speed [m/s], direction [rad, towards] or a range of them drawn per episode); None:
    the phase's (none)."""
    disturbances: Disturbances | None = None
    """Wind, gusts and wave drift; None: the phase's (none)."""
    sensing: Sensing | None = None
    """GNSS and heading errors with the observer in the loop; None: the phase's (none: the true state)."""
    model_error: float = 0.0
    """Fraction f [-] of the simulated vessel's model error (:func:`asvdock.model.plant.shorthand`); 0: the
    vessel file's own (the bundled vessel has none)."""

    def options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`~asvdock.evaluation.rollout.evaluate` for this condition."""
        settings = None if self.disturbances is None else asdict(self.disturbances)
        sensing = None if self.sensing is None else self.sensing.model_dump()
        return {
            "current": self.current,
            "disturbances": settings,
            "sensing": sensing,
            "model_error": self.model_error or None,
        }

    def columns(self) -> dict[str, float]:
        """The condition as CSV columns: wind, gust [m/s], Hs [m], Tp [s] (0 without waves), current [m/s],
        GNSS noise and bias [m], heading noise [deg], model error fraction [-]."""
        d = self.disturbances or Disturbances()
        s = self.sensing or Sensing()
        return {
            "wind_speed_m_s": d.wind_speed,
            "gust_sigma_m_s": d.gust_sigma,
            "wave_height_m": d.wave_height,
            "wave_period_s": d.wave_period if d.wave_height > 0 else 0.0,
            "current_speed_m_s": self.current[0] if self.current else 0.0,
            "gnss_sigma_m": s.gnss_sigma_m,
            "gnss_bias_sigma_m": s.gnss_bias_sigma_m,
            "heading_sigma_deg": s.heading_sigma_deg,
            "model_error": self.model_error,
        }


def gnss_sensing(sigma: float) -> Sensing | None:
    """The sensor errors of GNSS noise ``sigma`` sigma_p [m]: a bias of :data:`GNSS_BIAS_SHARE` x sigma_p
    (correlation time :data:`GNSS_BIAS_TIME`), heading noise :data:`HEADING_PER_GNSS` x sigma_p [deg], no
    compass offset and no dropouts; None (the true state seen) at 0."""
    if sigma <= 0:
        return None
    return Sensing(
        gnss_sigma_m=sigma,
        gnss_bias_sigma_m=GNSS_BIAS_SHARE * sigma,
        gnss_bias_time_constant_s=GNSS_BIAS_TIME,
        heading_sigma_deg=HEADING_PER_GNSS * sigma,
    )


def disturbed(
    direction: Direction,
    wind: float = 0.0,
    wave_height: float = 0.0,
    current: float = 0.0,
    gnss: float = 0.0,
    model_error: float = 0.0,
) -> Condition:
    """The condition of a mean ``wind`` [m/s] with its gusts, a sea state of ``wave_height`` Hs [m] and a
    constant ``current`` [m/s], all towards ``direction`` [rad] (a range ``(low, high)``: each one's direction
    drawn uniformly per episode, independently), GNSS noise ``gnss`` [m] by
    :func:`gnss_sensing` and a ``model_error`` fraction [-]; calm (the phase as it is) where all are 0."""
    settings: dict[str, float] = {}
    if wind > 0:
        settings |= {"wind_speed": wind, "wind_direction": direction, "gust_sigma": GUST_INTENSITY * wind}
    if wave_height > 0:
        period = PEAK_PERIOD_FACTOR * math.sqrt(wave_height)
        settings |= {"wave_height": wave_height, "wave_period": period, "wave_direction": direction}
    return Condition(
        current=(float(current), direction) if current > 0 else None,
        disturbances=Disturbances(**settings) if settings else None,
        sensing=gnss_sensing(gnss),
        model_error=float(model_error),
    )


def wind_condition(speed: float, direction: float) -> Condition:
    """Mean wind ``speed`` [m/s] towards ``direction`` [rad], gusts sigma = :data:`GUST_INTENSITY` x speed."""
    return disturbed(direction, wind=speed)


def wave_condition(height: float, direction: float) -> Condition:
    """Waves of significant ``height`` [m] towards ``direction`` [rad], Tp = :data:`PEAK_PERIOD_FACTOR` sqrt(Hs)."""
    return disturbed(direction, wave_height=height)


def current_condition(speed: float, direction: float) -> Condition:
    """A constant current of ``speed`` [m/s] towards ``direction`` [rad]."""
    return disturbed(direction, current=speed)


def gnss_condition(sigma: float, direction: float) -> Condition:
    """GNSS noise ``sigma`` [m] by :func:`gnss_sensing`, in calm water (``direction`` unused)."""
    return disturbed(direction, gnss=sigma)


def model_error_condition(fraction: float, direction: float) -> Condition:
    """Model error of ``fraction`` f [-] (mass, damping, force limits by U[1 - f, 1 + f]); ``direction`` unused."""
    return disturbed(direction, model_error=fraction)


def combined_condition(scale: float, direction: float) -> Condition:
    """:data:`COMBINED` times ``scale`` [-]: wind, waves and current together, towards ``direction`` [rad],
    GNSS noise with its heading noise (:func:`gnss_sensing`) and model error."""
    return disturbed(
        direction,
        wind=scale * COMBINED["wind_speed_m_s"],
        wave_height=scale * COMBINED["wave_height_m"],
        current=scale * COMBINED["current_speed_m_s"],
        gnss=scale * COMBINED["gnss_sigma_m"],
        model_error=scale * COMBINED["model_error"],
    )


@dataclass(frozen=True)
class Axis:
    """A named disturbance swept from calm (magnitude 0) upwards."""

    name: str
    quantity: str
    """What the magnitude is, in words (the figure's axis label)."""
    unit: str
    """Unit of the magnitude (``-`` for a scale)."""
    magnitudes: tuple[float, ...]
    rule: str
    """How a magnitude becomes the condition, in words (robustness.json, docs/robustness.md)."""
    condition: Callable[[float, float], Condition]
    """(magnitude, direction [rad, towards]) -> the condition."""

    def describe(self) -> dict[str, Any]:
        """The axis as robustness.json records it."""
        return {
            "quantity": self.quantity,
            "unit": self.unit,
            "magnitudes": list(self.magnitudes),
            "rule": self.rule,
        }


AXES: dict[str, Axis] = {
    axis.name: axis
    for axis in (
        Axis(
            "wind",
            "mean wind speed V_w",
            "m/s",
            (0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0),
            f"mean wind V_w onto the quay with gusts sigma = {GUST_INTENSITY} V_w (correlation time 30 s)",
            wind_condition,
        ),
        Axis(
            "waves",
            "significant wave height Hs",
            "m",
            (0.0, 0.25, 0.5, 1.0, 1.5, 2.0),
            f"mean wave drift of a sea state of height Hs onto the quay, Tp = {PEAK_PERIOD_FACTOR:g} sqrt(Hs) s",
            wave_condition,
        ),
        Axis(
            "current",
            "current speed",
            "m/s",
            (0.0, 0.05, 0.1, 0.15, 0.25, 0.35, 0.5),
            "constant current onto the quay",
            current_condition,
        ),
        Axis(
            "gnss",
            "GNSS position noise sigma_p",
            "m",
            (0.0, 0.25, 0.5, 1.0, 1.5, 2.0),
            f"GNSS white noise sigma_p per axis with a Gauss-Markov bias of {GNSS_BIAS_SHARE:g} sigma_p "
            f"({GNSS_BIAS_TIME:g} s) and heading noise {HEADING_PER_GNSS:g} deg/m x sigma_p, the passive observer in "
            "the loop, calm water",
            gnss_condition,
        ),
        Axis(
            "model_error",
            "model error fraction f",
            "-",
            (0.0, 0.05, 0.1, 0.2, 0.3, 0.4),
            "the simulated vessel's mass, damping and thruster force limits each scaled by its own factor drawn "
            "per episode from U[1 - f, 1 + f]; the controllers, the action map and the shield keep the nominal "
            "model",
            model_error_condition,
        ),
        Axis(
            "combined",
            "scale of the combined condition",
            "-",
            (0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0),
            "scale s of wind 10 s m/s with its gusts, Hs 1 s m and current 0.25 s m/s, all onto the quay, GNSS "
            "noise 0.5 s m with the gnss axis' bias and heading noise (0.5 s deg), and model error 0.2 s",
            combined_condition,
        ),
    )
}
"""The axes that exist, by name, in the order they are swept."""


def axes_named(names: str | Sequence[str] | None) -> list[Axis]:
    """The axes of a comma-separated string or a list of names (None: all of :data:`AXES`), each once, in
    the order given; ``ValueError`` naming an unknown axis (with the closest name)."""
    if names is None:
        return list(AXES.values())
    listed = names.split(",") if isinstance(names, str) else list(names)
    chosen = list(dict.fromkeys(name.strip() for name in listed if name.strip()))
    if not chosen:
        raise ValueError(f"--axes: give at least one of {', '.join(AXES)}")
    for name in chosen:
        if name not in AXES:
            close = closest_name(name, list(AXES))
            hint = f"did you mean '{close}'?" if close else f"known: {', '.join(AXES)}"
            raise ValueError(f"--axes: unknown axis '{name}'; {hint}")
    return [AXES[name] for name in chosen]


def onshore_direction(phase: Phase) -> float:
    """The direction [rad, towards, from North] from the phase's target position to the nearest point of its
    water's outline: onto the quay beside the berth. In Trondheim -96.7 deg, beam-on to the berth heading
    (-6.7 deg), pushing a berthed ship onto the quay."""
    outline = phase.harbour.docking_area.polygon.exterior
    target = shapely.Point(phase.target_pose[:2])
    nearest = outline.interpolate(outline.project(target))
    return math.atan2(nearest.y - target.y, nearest.x - target.x)


# ----------------------------------------------------------------------------- the sweep
@dataclass
class Cell:
    """One (axis, magnitude, controller) of the grid and its evaluation."""

    axis: Axis
    magnitude: float
    controller: str
    """The CONTROLLER string (the agent as given, or ``classical``)."""
    condition: Condition
    evaluation: Evaluation

    def row(self) -> dict[str, Any]:
        """The CSV row: axis, unit, magnitude, controller, the condition (:meth:`Condition.columns`), success
        rate with its 95 % Wilson interval, contact and speed-violation rates, median and p95 final position
        error [m], median final heading error [rad] and median time to berth [s] (NaN where none berthed)."""
        s = self.evaluation.summary
        low, high = s["success_ci95"]
        return {
            "axis": self.axis.name,
            "unit": self.axis.unit,
            "magnitude": self.magnitude,
            "controller": self.controller,
            **self.condition.columns(),
            "episodes": s["episodes"],
            "success_rate": s["success_rate"],
            "success_ci95_low": low,
            "success_ci95_high": high,
            "contact_rate": s["contact_rate"],
            "violation_rate": s["violation_rate"],
            "median_final_position_error_m": s["final_position_error_m"]["median"],
            "p95_final_position_error_m": s["final_position_error_m"]["p95"],
            "median_final_heading_error_rad": s["final_heading_error_rad"]["median"],
            "median_time_to_berth_s": s["time_to_berth_s"]["median"],
        }


@dataclass
class Robustness:
    """A finished sweep: its cells in grid order and its settings."""

    phase: str
    cells: list[Cell]
    settings: dict[str, Any]

    def rows(self) -> list[dict[str, Any]]:
        """One :meth:`Cell.row` per axis, magnitude and controller."""
        return [cell.row() for cell in self.cells]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN as null): settings, provenance and per row its numbers and the evaluation's
        summary."""
        rows = [{**cell.row(), "summary": cell.evaluation.summary} for cell in self.cells]
        return json_ready(
            {
                "phase": self.phase,
                "settings": self.settings,
                "asvdock": {"version": asvdock_version(), "git_commit": git_commit()},
                "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                "rows": rows,
            }
        )

    def write(self, directory: str | Path, figure: plt.Figure) -> list[Path]:
        """Write ``robustness.csv``, ``figure`` (``robustness.png`` and ``.svg``) and ``robustness.json`` into
        ``directory``, each atomically; an earlier ``robustness.json`` goes first and the new one is written
        last, so that a ``robustness.json`` always has the CSV and figure of its run beside it; their paths."""
        folder = Path(directory)
        csv_path, json_path = folder / ROBUSTNESS_FILES[0], folder / ROBUSTNESS_FILES[1]
        json_path.unlink(missing_ok=True)
        write_csv(csv_path, self.rows())
        figures = save_figure(figure, folder / "robustness")
        write_text_atomically(json_path, json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n")
        return [csv_path, *figures, json_path]


def robustness_sweep(
    agent: str,
    phase: str | Path | Phase | None = None,
    *,
    episodes: int = 100,
    seed: int = 0,
    axes: str | Sequence[str] | None = None,
    max_steps: int | None = None,
    criteria: SuccessCriteria | None = None,
    directions: str = "onshore",
    progress: bool = False,
) -> Robustness:
    """Evaluate ``agent`` (a shipped agent's name or alias, an agent file or a run directory) and the classical
    controller on the same ``episodes`` starts of ``phase`` (default: the agent's) drawn with ``seed``, under
    every magnitude of every axis of ``axes`` (names, or a comma-separated string; default all of
    :data:`AXES`), episodes of ``max_steps`` steps (default the phase's). ``directions`` (:data:`DIRECTIONS`):
    ``onshore``, every disturbance towards :func:`onshore_direction`; ``any``, the wind's, the waves' and the
    current's directions each drawn uniformly per episode. ``progress`` shows a bar over the grid on stderr.

    Raises ``ValueError`` (bad episodes, axes or steps), :class:`ControllerError` (an agent that cannot be
    loaded or does not fit the phase, or ``classical`` as the agent) or
    :class:`~asvdock.util.config.ConfigError` (an unknown phase), all before the first rollout."""
    if str(agent).strip() == CLASSICAL:
        raise ControllerError("AGENT: give an agent; the classical controller runs beside it in every condition")
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"--max-steps must be at least 1, got {max_steps}")
    chosen = axes_named(axes)
    if directions not in DIRECTIONS:
        raise ValueError(f"--directions must be one of {', '.join(DIRECTIONS)}, got '{directions}'")
    phase_obj = comparison_phase([agent], phase)
    controllers = {
        str(agent): resolve_controller(agent, phase_obj),
        CLASSICAL: resolve_controller(CLASSICAL, phase_obj),
    }
    starts, targets = draw_starts(phase_obj, episodes, seed)
    direction = onshore_direction(phase_obj) if directions == "onshore" else (-math.pi, math.pi)
    grid = [(axis, magnitude, name) for axis in chosen for magnitude in axis.magnitudes for name in controllers]
    done: dict[tuple[str, Condition], Evaluation] = {}
    cells: list[Cell] = []
    began = time.perf_counter()
    with tqdm(total=len(grid), desc="robustness", unit="run", disable=not progress) as bar:
        for axis, magnitude, name in grid:
            bar.set_postfix_str(f"{axis.name} {magnitude:g} {axis.unit}, {name}")
            condition = axis.condition(magnitude, direction)
            if (name, condition) not in done:
                done[name, condition] = evaluate(
                    controllers[name],
                    phase_obj,
                    starts=starts,
                    targets=targets,
                    seed=seed,
                    max_steps=max_steps,
                    criteria=criteria,
                    **condition.options(),
                )
            cells.append(Cell(axis, magnitude, name, condition, done[name, condition]))
            bar.update()
    settings = {
        "agent": agent_record(str(agent), controllers[str(agent)]),
        "controllers": list(controllers),
        "phase": phase_obj.name,
        "episodes": episodes,
        "seed": seed,
        "starts_sha256": hashlib.sha256(np.ascontiguousarray(np.hstack([starts, targets])).tobytes()).hexdigest(),
        "max_steps": phase_obj.episode_steps if max_steps is None else max_steps,
        "criteria": vars(criteria or SuccessCriteria()),
        "directions": directions,
        "direction_rad": direction,
        "direction_deg": math.degrees(direction) if directions == "onshore" else [-180.0, 180.0],
        "direction_rule": DIRECTIONS[directions],
        "axes": {axis.name: axis.describe() for axis in chosen},
        "evaluations": len(done),
        "wall_seconds": time.perf_counter() - began,
    }
    return Robustness(phase_obj.name, cells, settings)


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The sweep as a markdown table, one line per axis and magnitude with the controllers side by side: each
    one's success rate (95 % Wilson interval), contact and speed-violation rates [%] and median final
    position error d_d [m]."""
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    header = ["axis", "magnitude"]
    for name in controllers:
        header += [f"{name} success (95 % CI)", f"{name} contact", f"{name} speeding", f"{name} median d_d [m]"]
    lines = ["| " + " | ".join(header) + " |", "|---|---:|" + "---:|" * (4 * len(controllers))]
    points = list(dict.fromkeys((r["axis"], r["magnitude"]) for r in rows))
    for axis, magnitude in points:
        same = {r["controller"]: r for r in rows if (r["axis"], r["magnitude"]) == (axis, magnitude)}
        cells = [axis, f"{magnitude:g} {same[controllers[0]]['unit']}"]
        for name in controllers:
            r = same[name]
            low, high = 100 * r["success_ci95_low"], 100 * r["success_ci95_high"]
            cells += [
                f"{100 * r['success_rate']:.0f} % ({low:.0f}-{high:.0f})",
                f"{100 * r['contact_rate']:.0f} %",
                f"{100 * r['violation_rate']:.0f} %",
                f"{r['median_final_position_error_m']:.2f}",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
