"""Evaluating a controller over many episodes: batched rollouts, per-episode metrics and their summary.

A rollout steps one :class:`~asvdock.sim.simulator.DockingSimulator` holding N vessels, without
autoreset: every vessel runs one episode from its own start, and its recording stops when it
touches land (``l = 1`` ends the episode, spec section 7). Each episode becomes a
:class:`Trajectory`; :func:`episode_metrics` turns a trajectory into numbers and is a pure
function, so hand-built trajectories can be checked. :func:`summarise` aggregates episodes
(success rate with a 95 % Wilson interval, medians and 95th percentiles).

Metrics per episode (issue 4; thesis tables 4.1-4.8 for min/mean |d_d|, |psi~| and the
actuator rates of table 4.8):

===========================  =========================================================================
``success``                  no contact, no speed-limit violation, final position error <= 1.0 m and
                             final heading error <= 0.05 rad (position only for position-only phases)
``contact``                  ``l = 1`` at some step (the safety hull left the docking area)
``fender_touch_s``           seconds the safety hull rested on the quay's fenders, a contact that is not
                             one (phases with ``fender_speed``; 0 without)
``contact_speed_m_s``        speed over ground sqrt(u^2 + v^2) at the first contact (NaN without one)
``speed_violation_s``        seconds with surge u > the harbour's limit while h = 1
``final_position_error_m``   mean d_d over the last 100 s
``final_heading_error_rad``  mean |psi~| over the last 100 s
``time_to_berth_s``          first time with d_d <= 1 m and |psi~| <= 0.05 rad (NaN if never)
``min_d_d_m`` ...            min and mean of d_d [m] and |psi~| [rad] over the episode
``mean_f_rate``              mean over steps and controlled thrusters of |Δf_i| / range(f_i) (table 4.8)
``mean_alpha_rate``          the same for the azimuth angles, |Δα_j| / range(α_j)
``thrust_energy_kNs``        sum over steps of (|f1| + |f2| + |f3|) h  [kN s]
``return``                   sum of rewards
``min_clearance_m``          minimum d_obs, the distance from the safety hull to land
===========================  =========================================================================
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import binomtest

from asvdock.agents.controllers import BatchedController, check_compatible, resolve_controller
from asvdock.envs.common import build_simulator
from asvdock.envs.wrappers import SteadyStateCompensator, compensator
from asvdock.model.geometry import wrap_angle
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import ACTION_NAMES, VesselParams
from asvdock.safety.shield import ContactShield
from asvdock.sim.phase import Phase, load_phase, observing
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError, data_path

THESIS_CURRENT = (0.25, math.pi / 4)
"""The thesis's robustness current: 0.25 m/s towards 45 degrees (spec section 2)."""
THESIS_ACTION_RANGE = np.array([170.0, 170.0, 100.0, math.pi, math.pi])
"""Ranges of [f1, f2, f3] [kN] and [a1, a2] [rad] of the thesis vessel (spec section 2)."""
DEFAULT_CHUNK = 500
"""Vessels simulated together; bounds the memory of the recordings (about 60 MB for 1200 steps)."""


@dataclass(frozen=True)
class SuccessCriteria:
    """When an episode counts as a success (issue 4); every threshold is an option."""

    position_tolerance: float = 1.0
    """Largest final position error [m]."""
    heading_tolerance: float = 0.05
    """Largest final heading error [rad] (ignored for position-only phases)."""
    max_violation_s: float = 0.0
    """Largest time above the speed limit inside the harbour [s]."""
    final_window_s: float = 100.0
    """The final errors are means over this last part of the episode [s]."""


@dataclass
class Trajectory:
    """One recorded episode of T steps of h seconds.

    State-like arrays have T + 1 rows (row 0 is the start, row k the state after step k);
    action-like arrays have T rows (row k - 1 is the action of step k).
    """

    eta: np.ndarray
    """(T+1, 3): pose [m, m, rad] in NED."""
    nu: np.ndarray
    """(T+1, 3): body velocity over ground [m/s, m/s, rad/s]."""
    target: np.ndarray
    """(3,): target pose [m, m, rad]."""
    action: np.ndarray
    """(T, 5): applied physical action [f1, f2, f3 kN, a1, a2 rad]."""
    reward: np.ndarray
    """(T,): reward of each step."""
    l: np.ndarray  # noqa: E741 - the thesis's name
    """(T+1,): 1 where the safety hull is outside the docking area (contact)."""
    h: np.ndarray
    """(T+1,): 1 where the safety hull is inside the harbour (speed limit applies)."""
    d_obs: np.ndarray
    """(T+1,): distance from the safety hull to the closest obstacle [m] (eq. 3.17)."""
    fender: np.ndarray | None = None
    """(T+1,): 1 where the safety hull rests on the quay's fenders (``Phase.fender_speed``); None: no fenders."""
    components: dict[str, np.ndarray] = field(default_factory=dict)
    """Reward components (``r_obs`` ...) ``(T,)`` by name."""
    start: np.ndarray | None = None
    """(6,): start state [x, y, psi, u, v, r] with the velocity relative to the water."""
    time_step: float = 1.0
    """h [s]."""
    speed_limit: float = 2.5
    """Surge limit inside the harbour [m/s]."""
    controlled: tuple[str, ...] = ACTION_NAMES
    """Names of the actions the controller sets (the others stay 0)."""
    action_range: np.ndarray = field(default_factory=lambda: THESIS_ACTION_RANGE.copy())
    """(5,): range (high - low) of each physical action [kN, rad]."""
    position_only: bool = False
    """True if only the position is the objective (LP3)."""
    current: tuple[float, float] = (0.0, 0.0)
    """Ocean current (speed [m/s], direction [rad])."""
    phase: str = ""

    @property
    def steps(self) -> int:
        """T, the number of steps."""
        return len(self.action)

    @property
    def times(self) -> np.ndarray:
        """(T+1,): time of each state row [s]."""
        return np.arange(self.steps + 1) * self.time_step

    @property
    def d_d(self) -> np.ndarray:
        """(T+1,): distance to the target position [m]."""
        return np.hypot(self.target[0] - self.eta[:, 0], self.target[1] - self.eta[:, 1])

    @property
    def psi_tilde(self) -> np.ndarray:
        """(T+1,): heading error psi - psi_d wrapped to (-pi, pi] [rad]."""
        return wrap_angle(self.eta[:, 2] - self.target[2])

    @property
    def body_error(self) -> np.ndarray:
        """(T+1, 2): target position in the body frame, (x~, y~) [m] (spec section 4)."""
        dx, dy = self.target[0] - self.eta[:, 0], self.target[1] - self.eta[:, 1]
        cos, sin = np.cos(self.eta[:, 2]), np.sin(self.eta[:, 2])
        return np.stack([cos * dx + sin * dy, cos * dy - sin * dx], axis=1)


# ----------------------------------------------------------------------------- metrics
def episode_metrics(trajectory: Trajectory, criteria: SuccessCriteria | None = None) -> dict[str, Any]:
    """The metrics of one episode (see the module docstring); NaN where a metric does not apply."""
    c = criteria or SuccessCriteria()
    tr, dt = trajectory, trajectory.time_step
    d_d, psi_abs = tr.d_d, np.abs(tr.psi_tilde)
    contact_rows = np.flatnonzero(tr.l[1:] > 0.5) + 1
    contact = len(contact_rows) > 0
    contact_speed = float(np.hypot(*tr.nu[contact_rows[0], :2])) if contact else math.nan
    violating = (tr.h[1:] > 0.5) & (tr.nu[1:, 0] > tr.speed_limit)
    violation_s = float(violating.sum() * dt)
    fender_s = float(tr.fender[1:].sum() * dt) if tr.fender is not None else 0.0
    final = tr.times > tr.times[-1] - c.final_window_s + 1e-9 * dt  # the last window_s / h states
    final_position = float(d_d[final].mean())
    final_heading = float(psi_abs[final].mean())
    berthed = d_d <= c.position_tolerance
    if not tr.position_only:
        berthed &= psi_abs <= c.heading_tolerance
    berth_rows = np.flatnonzero(berthed)
    f_rate, alpha_rate = actuator_rates(tr)
    success = (
        not contact
        and violation_s <= c.max_violation_s
        and final_position <= c.position_tolerance
        and (tr.position_only or final_heading <= c.heading_tolerance)
    )
    start = tr.start if tr.start is not None else np.concatenate([tr.eta[0], tr.nu[0]])
    record: dict[str, Any] = {"phase": tr.phase, "steps": tr.steps, "duration_s": tr.steps * dt}
    record |= {
        f"start_{name}": float(value) for name, value in zip(("x", "y", "psi", "u", "v", "r"), start, strict=True)
    }
    record |= {f"target_{name}": float(value) for name, value in zip(("x", "y", "psi"), tr.target, strict=True)}
    record |= {
        "current_speed_m_s": float(tr.current[0]),
        "current_direction_rad": float(tr.current[1]),
        "success": bool(success),
        "contact": bool(contact),
        "contact_time_s": float(contact_rows[0] * dt) if contact else math.nan,
        "contact_speed_m_s": contact_speed,
        "fender_touch_s": fender_s,
        "speed_violation_s": violation_s,
        "final_position_error_m": final_position,
        "final_heading_error_rad": final_heading,
        "time_to_berth_s": float(berth_rows[0] * dt) if len(berth_rows) else math.nan,
        "min_d_d_m": float(d_d.min()),
        "mean_d_d_m": float(d_d.mean()),
        "min_abs_psi_tilde_rad": float(psi_abs.min()),
        "mean_abs_psi_tilde_rad": float(psi_abs.mean()),
        "mean_f_rate": f_rate,
        "mean_alpha_rate": alpha_rate,
        "thrust_energy_kNs": float(np.abs(tr.action[:, :3]).sum() * dt),
        "return": float(tr.reward.sum()),
        "min_clearance_m": float(tr.d_obs.min()),
        "final_x_m": float(tr.eta[-1, 0]),
        "final_y_m": float(tr.eta[-1, 1]),
        "final_psi_rad": float(tr.eta[-1, 2]),
    }
    return record


def actuator_rates(trajectory: Trajectory) -> tuple[float, float]:
    """Mean |Δf| / f_range and |Δα| / α_range over steps and controlled actuators (thesis table 4.8).

    Δ is the change between consecutive steps' actions; 0 for an episode of one step.
    """
    if trajectory.steps < 2:
        return 0.0, 0.0
    relative = np.abs(np.diff(trajectory.action, axis=0)) / trajectory.action_range
    forces = [ACTION_NAMES.index(n) for n in trajectory.controlled if n.startswith("f")]
    angles = [ACTION_NAMES.index(n) for n in trajectory.controlled if n.startswith("a")]
    f_rate = float(relative[:, forces].mean()) if forces else 0.0
    alpha_rate = float(relative[:, angles].mean()) if angles else 0.0
    return f_rate, alpha_rate


SUMMARY_METRICS = (
    "final_position_error_m",
    "final_heading_error_rad",
    "time_to_berth_s",
    "speed_violation_s",
    "min_d_d_m",
    "mean_d_d_m",
    "min_abs_psi_tilde_rad",
    "mean_abs_psi_tilde_rad",
    "mean_f_rate",
    "mean_alpha_rate",
    "thrust_energy_kNs",
    "return",
    "min_clearance_m",
    "contact_speed_m_s",
)
"""Metrics summarised by median and 95th percentile (over the episodes where they are defined)."""


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (scipy's ``binomtest``)."""
    if trials == 0:
        return math.nan, math.nan
    interval = binomtest(successes, trials).proportion_ci(confidence_level=confidence, method="wilson")
    return float(interval.low), float(interval.high)


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate with its 95 % Wilson interval, rates of contact and violation, medians and p95s."""
    n = len(records)
    successes = sum(bool(r["success"]) for r in records)
    contacts = sum(bool(r["contact"]) for r in records)
    violations = sum(r["speed_violation_s"] > 0 for r in records)
    fender_touches = sum(r.get("fender_touch_s", 0.0) > 0 for r in records)
    berthed = sum(not math.isnan(r["time_to_berth_s"]) for r in records)
    summary: dict[str, Any] = {
        "episodes": n,
        "successes": successes,
        "success_rate": successes / n if n else math.nan,
        "success_ci95": list(wilson_interval(successes, n)),
        "contact_rate": contacts / n if n else math.nan,
        "violation_rate": violations / n if n else math.nan,
        "fender_touch_rate": fender_touches / n if n else math.nan,
        "berthed_rate": berthed / n if n else math.nan,
    }
    if records and "shield_steps" in records[0]:
        summary["shielded_rate"] = sum(r["shield_steps"] > 0 for r in records) / n
    for name in SUMMARY_METRICS:
        values = np.array([r[name] for r in records], dtype=float)
        values = values[np.isfinite(values)]
        summary[name] = {
            "median": float(np.median(values)) if len(values) else math.nan,
            "p95": float(np.percentile(values, 95)) if len(values) else math.nan,
            "mean": float(values.mean()) if len(values) else math.nan,
            "defined": len(values),
        }
    return summary


# ----------------------------------------------------------------------------- rollouts
def rollout(
    controller: BatchedController,
    simulator: DockingSimulator,
    rng: np.random.Generator,
    steps: int,
    states: np.ndarray | None = None,
    targets: np.ndarray | None = None,
    compensator: SteadyStateCompensator | None = None,
    shield: ContactShield | None = None,
) -> list[Trajectory]:
    """One episode per vessel of ``simulator``, at most ``steps`` steps, without autoreset.

    ``states`` ``(N, 6)`` and ``targets`` ``(N, 3)`` fix the starts (else drawn with ``rng``);
    ``compensator`` shifts the observations the controller sees (steady-state compensation,
    spec section 8); ``shield`` (built on ``simulator``) filters its actions (asvdock.safety.shield).
    A vessel's recording stops at its first contact.
    """
    sim, n = simulator, simulator.num_vessels
    obs = sim.reset(rng, states=states, targets=targets)
    start = np.hstack([sim.eta, sim.nu_r])
    controller.reset(n)
    if compensator is not None:
        compensator.reset()
    if shield is not None:
        shield.reset()
    rec = _Recorder(steps, n, list(sim.phase.reward.terms))
    rec.record_state(0, sim)
    length = np.full(n, steps)
    alive = np.ones(n, dtype=bool)
    num_actions = len(sim.action_indices)
    for t in range(steps):
        seen = compensator(obs) if compensator is not None else obs
        m = sim.measurements
        action = controller.act(seen.astype(np.float32), sim.eta.copy(), m.nu.copy(), sim.target.copy(), num_actions)
        action = np.where(alive[:, None], action, 0.0)
        if shield is not None:
            action = shield(action, active=alive)
        obs, reward, terminated, _, info = sim.step(action)
        rec.record_step(t, sim, reward, info)
        ended = alive & terminated
        length[ended] = t + 1
        alive &= ~terminated
        if not alive.any():
            break
    return rec.trajectories(sim, start, length)


class _Recorder:
    """Preallocated (float32) recordings of N vessels over a rollout."""

    def __init__(self, steps: int, n: int, terms: list[str]) -> None:
        self.terms = [f"r_{term}" for term in terms]
        self.eta = np.zeros((steps + 1, n, 3))
        self.nu = np.zeros((steps + 1, n, 3), np.float32)
        self.flags = np.zeros((steps + 1, n, 4), np.float32)
        """l, h, d_obs, fender."""
        self.action = np.zeros((steps, n, 5), np.float32)
        self.reward = np.zeros((steps, n))
        self.components = np.zeros((steps, n, len(self.terms)), np.float32)

    def record_state(self, row: int, sim: DockingSimulator) -> None:
        m = sim.measurements
        self.eta[row] = sim.eta
        self.nu[row] = m.nu
        self.flags[row, :, :3] = np.stack([m.l, m.h, m.d_obs], axis=1)
        if m.fender is not None:  # without fenders the column stays 0
            self.flags[row, :, 3] = m.fender

    def record_step(self, t: int, sim: DockingSimulator, reward: np.ndarray, info: dict) -> None:
        self.record_state(t + 1, sim)
        self.action[t] = info["action"]
        self.reward[t] = reward
        if self.terms:
            self.components[t] = np.stack([info[name] for name in self.terms], axis=1)

    def trajectories(self, sim: DockingSimulator, start: np.ndarray, length: np.ndarray) -> list[Trajectory]:
        phase, vessel = sim.phase, sim.vessel
        out = []
        for i, steps in enumerate(length):
            states = slice(0, steps + 1)
            out.append(
                Trajectory(
                    eta=self.eta[states, i].copy(),
                    nu=self.nu[states, i].astype(float),
                    target=sim.target[i].copy(),
                    action=self.action[:steps, i].astype(float),
                    reward=self.reward[:steps, i].copy(),
                    l=self.flags[states, i, 0].astype(float),
                    h=self.flags[states, i, 1].astype(float),
                    d_obs=self.flags[states, i, 2].astype(float),
                    fender=self.flags[states, i, 3].astype(float) if phase.fender_speed > 0 else None,
                    components={name: self.components[:steps, i, k].astype(float) for k, name in enumerate(self.terms)},
                    start=start[i],
                    time_step=vessel.time_step,
                    speed_limit=phase.harbour.speed_limit,
                    controlled=phase.actions,
                    action_range=vessel.action_high - vessel.action_low,
                    position_only=phase.position_only,
                    current=(float(sim.current_speed[i]), float(sim.current_direction[i])),
                    phase=phase.name,
                )
            )
        return out


# ----------------------------------------------------------------------------- evaluation
@dataclass
class Evaluation:
    """Per-episode records, their summary and (some of) the trajectories of one evaluation."""

    phase: str
    controller: str
    records: list[dict[str, Any]]
    summary: dict[str, Any]
    trajectories: list[Trajectory]
    settings: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN written as null)."""
        return _json_ready(
            {
                "phase": self.phase,
                "controller": self.controller,
                "settings": self.settings,
                "summary": self.summary,
                "episodes": self.records,
            }
        )

    def write(self, directory: str | Path) -> tuple[Path, Path]:
        """Write ``metrics.json`` and ``metrics.csv`` into ``directory``; returns their paths."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        json_path, csv_path = directory / "metrics.json", directory / "metrics.csv"
        json_path.write_text(json.dumps(self.to_json(), indent=2, allow_nan=False))
        write_csv(csv_path, self.records)
        return json_path, csv_path

    def write_failed_starts(self, path: str | Path) -> Path:
        """Write the metrics.csv rows of the failed episodes to ``path`` (start states that a training
        phase can practise again: ``replay_file`` of :class:`asvdock.sim.phase.StartConfig`)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_csv(path, [record for record in self.records if not record["success"]])
        return path


def write_csv(path: Path, records: list[dict[str, Any]]) -> None:
    """One row per record, its keys the columns (NaN written as an empty field): metrics.csv and replay files."""
    with path.open("w", newline="") as handle:
        names = list(records[0]) if records else []
        writer = csv.DictWriter(handle, fieldnames=names)
        writer.writeheader()
        for record in records:
            writer.writerow({k: "" if isinstance(v, float) and math.isnan(v) else v for k, v in record.items()})


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(item) for item in value]
    if isinstance(value, float | np.floating):
        return None if math.isnan(value) else float(value)
    if isinstance(value, np.integer | np.bool_):
        return value.item()
    return value


def closest_targets(phase: Phase, states: np.ndarray) -> np.ndarray:
    """Target poses ``(N, 3)`` for given starts: the phase's target with the heading offset
    (quay on port or starboard, spec section 7) closest to each start's heading."""
    states = np.atleast_2d(np.asarray(states, dtype=float))
    offsets = np.asarray(phase.start.target_heading_offsets)
    headings = wrap_angle(phase.target_pose[2] + offsets)
    choice = np.abs(wrap_angle(states[:, 2:3] - headings[None])).argmin(axis=1)
    targets = np.tile(phase.target_pose, (len(states), 1))
    targets[:, 2] = headings[choice]
    return targets


def recorded_starts(rows: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    """The start states ``(E, 6)`` [x, y, psi, u, v, r] and targets ``(E, 3)`` of episode records (rows of a
    metrics.csv, or :attr:`Evaluation.records`), to run those episodes again."""
    starts = [[float(row[f"start_{k}"]) for k in ("x", "y", "psi", "u", "v", "r")] for row in rows]
    targets = [[float(row[f"target_{k}"]) for k in ("x", "y", "psi")] for row in rows]
    return np.array(starts).reshape(-1, 6), np.array(targets).reshape(-1, 3)


def read_starts_file(
    path: str | Path, failed_only: bool = False, role: str = "starts file"
) -> tuple[np.ndarray, np.ndarray]:
    """The start states ``(E, 6)`` and targets ``(E, 3)`` of a CSV of episode rows: an evaluation's
    ``metrics.csv``, a ``--failed-starts`` file or any CSV with the ``start_*`` and ``target_*`` columns.
    ``failed_only``: only rows whose ``success`` column is not True (all rows where there is none).
    Raises ``FileNotFoundError`` or ``ValueError`` naming ``role`` and the file."""
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"{role}: no file {file}")
    with file.open(newline="") as handle:
        rows = [row for row in csv.DictReader(handle) if not (failed_only and row.get("success") == "True")]
    if not rows:
        raise ValueError(f"{role} {file}: no {'failed episodes' if failed_only else 'rows'} to run")
    try:
        return recorded_starts(rows)
    except KeyError as error:
        raise ValueError(f"{role} {file}: lacks the column {error} of an evaluation's metrics.csv") from error
    except ValueError as error:
        raise ValueError(f"{role} {file}: {error}") from error


def with_fenders(phase: Phase, fender_speed: float | None) -> Phase:
    """``phase`` with its quay's fender speed [m/s] replaced (``None``: as it is)."""
    if fender_speed is None:
        return phase
    if not (math.isfinite(fender_speed) and fender_speed >= 0.0):
        raise ValueError(f"fender_speed must be zero or positive [m/s], got {fender_speed}")
    return replace(phase, fender_speed=float(fender_speed))


def evaluate(
    controller: Any,
    phase: str | Path | Phase = "LP4",
    *,
    episodes: int = 100,
    seed: int = 0,
    current: tuple[float, float] | None = None,
    starts: np.ndarray | None = None,
    targets: np.ndarray | None = None,
    max_steps: int | None = None,
    sse: bool | str = False,
    shield: bool | dict[str, Any] = False,
    fender_speed: float | None = None,
    criteria: SuccessCriteria | None = None,
    keep: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
    harbour: str | Path | Harbour | None = None,
    vessel: str | Path | VesselParams | None = None,
) -> Evaluation:
    """Run ``episodes`` seeded episodes of ``controller`` (batched) and measure them.

    Starts are drawn from the phase's distribution with ``numpy.random.default_rng(seed)``
    (the same seed and chunk size give the same starts), or given as ``starts`` ``(E, 6)``
    [x, y, psi, u, v, r] (then ``targets`` default to :func:`closest_targets`). ``current`` is
    (speed [m/s], direction [rad]); ``max_steps`` defaults to the phase's episode length; ``sse``
    applies steady-state compensation to the observations (``True`` or ``"thesis"``: table 3.6;
    ``"gated"``: see :data:`asvdock.envs.wrappers.SSE_MODES`); ``shield`` (True, or keyword arguments
    of :class:`asvdock.safety.shield.ContactShield` such as ``{"candidates": 0}``) filters the actions with
    the contact shield and records its overrides per episode (``shield_steps``); ``fender_speed``
    [m/s] replaces the phase's (:attr:`Phase.fender_speed`; 0: every contact ends the episode);
    ``keep`` trajectories are returned.
    """
    phase_obj = with_fenders(phase if isinstance(phase, Phase) else load_phase(phase, harbour=harbour), fender_speed)
    ctrl = resolve_controller(controller, phase_obj)
    phase_obj = observing(phase_obj, ctrl.observation_names)  # a near-field agent on the phase it varies
    check_compatible(ctrl, phase_obj)
    steps = int(max_steps or phase_obj.episode_steps)
    if steps < 1:
        raise ValueError(f"max_steps must be at least 1, got {max_steps}")
    if starts is not None:
        starts = np.atleast_2d(np.asarray(starts, dtype=float))
        if starts.shape[1] != 6:
            raise ValueError(f"starts must have shape (E, 6), got {starts.shape}")
        episodes = len(starts)
        targets = closest_targets(phase_obj, starts) if targets is None else np.atleast_2d(targets)
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    rng = np.random.default_rng(seed)
    records: list[dict[str, Any]] = []
    kept: list[Trajectory] = []
    for first in range(0, episodes, chunk_size):
        rows = slice(first, min(first + chunk_size, episodes))
        n = rows.stop - rows.start
        sim = build_simulator(phase_obj, n, harbour, current, vessel)
        mode = sse if isinstance(sse, str) else "thesis"
        integrator = compensator(mode, n, sim.vessel.time_step, phase_obj.near_field_column) if sse else None
        safety = ContactShield(sim, **({} if shield is True else shield)) if shield else None
        trajectories = rollout(
            ctrl,
            sim,
            rng,
            steps,
            states=None if starts is None else starts[rows],
            targets=None if targets is None else targets[rows],
            compensator=integrator,
            shield=safety,
        )
        for index, trajectory in enumerate(trajectories, start=first):
            records.append({"episode": index, **episode_metrics(trajectory, criteria)})
            if safety is not None:
                records[-1]["shield_steps"] = int(safety.overrides[index - first])
            if len(kept) < keep:
                kept.append(trajectory)
    settings = {
        "episodes": episodes,
        "seed": seed,
        "max_steps": steps,
        "current": list(current) if current is not None else None,
        "sse": sse,
        "shield": shield,
        "fender_speed": phase_obj.fender_speed,
        "criteria": vars(criteria or SuccessCriteria()),
        "chunk_size": chunk_size,
    }
    return Evaluation(phase_obj.name, ctrl.name, records, summarise(records), kept, settings)


# ----------------------------------------------------------------------------- thesis test starts
@dataclass(frozen=True)
class ThesisStart:
    """One distinct test start of the thesis's tables (``thesis_tables.csv``)."""

    state: tuple[float, ...]
    """[x, y, psi, u, v, r] [m, m, rad, m/s, m/s, rad/s]."""
    current: tuple[float, float]
    """(speed [m/s], direction [rad])."""
    duration_s: float
    tables: tuple[str, ...]
    """The tables or figures that report this start."""


def thesis_starts(phase: str, path: str | Path | None = None) -> list[ThesisStart]:
    """The thesis's distinct test starts of ``phase`` (identical start, current and length merged)."""
    path = Path(path) if path is not None else data_path("thesis_tables.csv")
    with path.open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    found: dict[tuple, list[str]] = {}
    for row in rows:
        if row["phase"] != phase:
            continue
        state = tuple(float(row[k]) for k in ("x", "y", "psi", "u", "v", "r"))
        current = THESIS_CURRENT if float(row["current"] or 0) > 0 else (0.0, 0.0)
        key = (state, current, float(row["duration_s"]))
        found.setdefault(key, [])
        if row["table"] not in found[key]:
            found[key].append(row["table"])
    if not found:
        phases = sorted({row["phase"] for row in rows})
        raise ConfigError(f"{path}: no thesis test starts for phase '{phase}'; phases with starts: {phases}")
    return [
        ThesisStart(state, current, duration, tuple(tables)) for (state, current, duration), tables in found.items()
    ]


def evaluate_thesis_starts(
    controller: Any,
    phase: str | Path | Phase,
    *,
    current: tuple[float, float] | None = None,
    max_steps: int | None = None,
    sse: bool | str = False,
    shield: bool | dict[str, Any] = False,
    fender_speed: float | None = None,
    criteria: SuccessCriteria | None = None,
    keep: int = 0,
    harbour: str | Path | Harbour | None = None,
) -> Evaluation:
    """Evaluate on the thesis's test starts of the phase, each with its current and length from the CSV.

    ``current`` (if given) replaces every row's current; ``max_steps`` replaces the CSV's durations;
    ``fender_speed`` as in :func:`evaluate`.
    """
    phase_obj = with_fenders(phase if isinstance(phase, Phase) else load_phase(phase, harbour=harbour), fender_speed)
    ctrl = resolve_controller(controller, phase_obj)
    starts = thesis_starts(phase_obj.name)
    groups: dict[tuple, list[int]] = {}
    for index, start in enumerate(starts):
        steps = int(max_steps or round(start.duration_s))
        groups.setdefault((current or start.current, steps), []).append(index)
    records: list[dict[str, Any]] = [{} for _ in starts]
    trajectories: list[Trajectory | None] = [None for _ in starts]
    for (group_current, steps), indices in groups.items():
        result = evaluate(
            ctrl,
            phase_obj,
            starts=np.array([starts[i].state for i in indices]),
            current=group_current,
            max_steps=steps,
            sse=sse,
            shield=shield,
            criteria=criteria,
            keep=len(indices),
            harbour=harbour,
        )
        for i, record, trajectory in zip(indices, result.records, result.trajectories, strict=True):
            records[i] = {"episode": i, "thesis_tables": " ".join(starts[i].tables), **record}
            records[i]["episode"] = i
            trajectories[i] = trajectory
    settings = {
        "thesis_states": True,
        "current": list(current) if current is not None else "per row",
        "max_steps": max_steps or "per row",
        "sse": sse,
        "shield": shield,
        "fender_speed": phase_obj.fender_speed,
        "criteria": vars(criteria or SuccessCriteria()),
    }
    kept = [t for t in trajectories[:keep] if t is not None]
    return Evaluation(phase_obj.name, ctrl.name, records, summarise(records), kept, settings)
