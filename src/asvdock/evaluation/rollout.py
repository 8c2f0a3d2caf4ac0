"""Evaluating a controller over many episodes: batched rollouts, their records and files.

A rollout steps one :class:`~asvdock.sim.simulator.DockingSimulator` holding N vessels, without
autoreset: every vessel runs one episode from its own start, and its recording stops when it
touches land (``l = 1`` ends the episode, spec section 7). Each episode becomes a
:class:`~asvdock.evaluation.metrics.Trajectory`, measured by :mod:`asvdock.evaluation.metrics`; the
starts come from the phase's distribution or from :mod:`asvdock.evaluation.starts`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from asvdock.agents.controllers import BatchedController, check_compatible, resolve_controller
from asvdock.envs.common import build_simulator
from asvdock.envs.wrappers import SteadyStateCompensator, compensator
from asvdock.evaluation.metrics import SuccessCriteria, Trajectory, episode_metrics, summarise
from asvdock.evaluation.starts import closest_targets, thesis_starts
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams
from asvdock.model.vessel_file import Uncertainty
from asvdock.safety.shield import ContactShield
from asvdock.sim.phase import Phase, load_phase, observing
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.files import atomic_output, write_text_atomically

RESULT_FILES = ("metrics.json", "metrics.csv")
"""What :meth:`Evaluation.write` writes into its folder."""
DEFAULT_CHUNK = 500
"""Vessels simulated together; bounds the memory of the recordings (about 60 MB for 1200 steps)."""


def rollout(
    controller: BatchedController,
    simulator: DockingSimulator,
    rng: np.random.Generator,
    steps: int,
    states: np.ndarray | None = None,
    targets: np.ndarray | None = None,
    compensator: SteadyStateCompensator | None = None,
    shield: ContactShield | None = None,
    places: np.ndarray | None = None,
) -> list[Trajectory]:
    """One episode per vessel of ``simulator``, at most ``steps`` steps, without autoreset.

    ``states`` ``(N, 6)`` and ``targets`` ``(N, 3)`` fix the starts (else drawn with ``rng``);
    ``compensator`` shifts the observations the controller sees (steady-state compensation,
    spec section 8); ``shield`` (built on ``simulator``) filters its actions (asvdock.safety.shield);
    ``places`` ``(N, 2)``: each vessel's harbour and berth index in the simulator's harbours (else drawn).
    A vessel's recording stops at its first contact. The controller sees the observations and
    :meth:`~asvdock.sim.simulator.DockingSimulator.seen_state` (the estimate where the simulator has sensing);
    the recordings, and so the metrics, hold the true state.
    """
    sim, n = simulator, simulator.num_vessels
    if places is None:
        obs = sim.reset(rng, states=states, targets=targets)
    else:
        obs = sim.reset(rng, states=states, targets=targets, harbours=places[:, 0], berths=places[:, 1])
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
        eta, nu = sim.seen_state()  # the estimate where the simulator has sensing
        action = controller.act(seen.astype(np.float32), eta, nu, sim.target.copy(), num_actions)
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
        return json_ready(
            {
                "phase": self.phase,
                "controller": self.controller,
                "settings": self.settings,
                "summary": self.summary,
                "episodes": self.records,
            }
        )

    def write(self, directory: str | Path) -> tuple[Path, Path]:
        """Write ``metrics.json`` and ``metrics.csv`` into ``directory``, each atomically. An earlier
        ``metrics.json`` goes first and the new one is written last, so that wherever a ``metrics.json`` is,
        the ``metrics.csv`` beside it is of the same run, even after a crash in between; their paths."""
        directory = Path(directory)
        json_path, csv_path = directory / RESULT_FILES[0], directory / RESULT_FILES[1]
        json_path.unlink(missing_ok=True)
        write_csv(csv_path, self.records)
        write_text_atomically(json_path, json.dumps(self.to_json(), indent=2, allow_nan=False))
        return json_path, csv_path

    def write_failed_starts(self, path: str | Path) -> Path:
        """Write the metrics.csv rows of the failed episodes to ``path`` (start states that a training
        phase can practise again: ``replay_file`` of :class:`asvdock.sim.phase.StartConfig`)."""
        path = Path(path)
        write_csv(path, [record for record in self.records if not record["success"]])
        return path


def records_csv(records: list[dict[str, Any]], lineterminator: str = "\r\n") -> str:
    """CSV text of episode records: one row per record, its keys the columns, NaN as an empty field."""
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=list(records[0]) if records else [], lineterminator=lineterminator)
    writer.writeheader()
    for record in records:
        writer.writerow({k: "" if isinstance(v, float) and math.isnan(v) else v for k, v in record.items()})
    return stream.getvalue()


def write_csv(path: Path, records: list[dict[str, Any]]) -> None:
    """:func:`records_csv` written atomically: metrics.csv and replay files."""
    with atomic_output(path) as temporary, temporary.open("w", newline="") as handle:
        handle.write(records_csv(records))


def json_ready(value: Any) -> Any:
    """``value`` with numpy scalars as Python ones, NaN as None (JSON null) and keys as strings."""
    if isinstance(value, dict):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(item) for item in value]
    if isinstance(value, float | np.floating):
        return None if math.isnan(value) else float(value)
    if isinstance(value, np.integer | np.bool_):
        return value.item()
    return value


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
    harbour: str | Path | Harbour | list[str | Path | Harbour] | None = None,
    vessel: str | Path | VesselParams | None = None,
    disturbances: dict[str, float] | None = None,
    sensing: dict[str, float] | None = None,
    model_error: float | dict | Uncertainty | None = None,
    places: np.ndarray | None = None,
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
    ``keep`` trajectories are returned; ``disturbances`` (wind, waves, a varying current:
    :class:`asvdock.model.disturbances.Disturbances` fields, m/s, s, m, rad) replace the phase's, and so do
    ``sensing`` (GNSS and heading errors, :class:`asvdock.model.sensing.Sensing` fields: m, s, deg as the keys
    say): the controller then sees the observer's estimate, while the metrics use the true state.
    ``vessel`` (a vessel file or parameters; default the bundled one) is the nominal model, and its
    ``[uncertainty]`` the plant's per-episode error unless ``model_error`` replaces it (a fraction f: mass,
    damping and force limits each by U[1 - f, 1 + f]; or a mapping of ``[uncertainty]`` keys; docs/model.md
    "Model error"); both are recorded in the settings (:func:`vessel_settings`).
    ``harbour`` may be a list of harbours, each episode in one of them (the phase in the first): drawn
    uniformly per episode, or given with ``starts`` as ``places`` ``(E, 2)``, each start's harbour and berth
    index (then ``targets`` must be given too).
    """
    several = isinstance(harbour, list | tuple)
    first = (harbour[0] if harbour else None) if several else harbour
    phase_obj = with_fenders(phase if isinstance(phase, Phase) else load_phase(phase, harbour=first), fender_speed)
    ctrl = resolve_controller(controller, phase_obj)
    phase_obj = observing(phase_obj, ctrl.observation_names)  # a near-field agent on the phase it varies
    check_compatible(ctrl, phase_obj)
    steps = phase_obj.episode_steps if max_steps is None else int(max_steps)  # 0 is refused below, not a default
    if steps < 1:
        raise ValueError(f"max_steps must be at least 1, got {max_steps}")
    if starts is not None:
        starts = np.atleast_2d(np.asarray(starts, dtype=float))
        if starts.shape[1] != 6:
            raise ValueError(f"starts must have shape (E, 6), got {starts.shape}")
        episodes = len(starts)
        if places is not None and targets is None:
            raise ValueError("places: give the starts' targets too (closest_targets knows one harbour)")
        targets = closest_targets(phase_obj, starts) if targets is None else np.atleast_2d(targets)
    if places is not None:
        places = np.asarray(places, dtype=np.int64)
        if starts is None or not several or places.shape != (len(starts), 2):
            raise ValueError(
                f"places: (E, 2) harbour and berth indices of E starts in a list of harbours, got {places.shape}"
            )
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    rng = np.random.default_rng(seed)
    records: list[dict[str, Any]] = []
    kept: list[Trajectory] = []
    for first in range(0, episodes, chunk_size):
        rows = slice(first, min(first + chunk_size, episodes))
        n = rows.stop - rows.start
        sim = build_simulator(phase_obj, n, harbour, current, vessel, disturbances, sensing, model_error)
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
            places=None if places is None else places[rows],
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
        **({"disturbances": dict(disturbances)} if disturbances else {}),
        **({"sensing": dict(sensing)} if sensing else {}),
        **vessel_settings(vessel, sim.vessel),
    }
    return Evaluation(phase_obj.name, ctrl.name, records, summarise(records), kept, settings)


def vessel_settings(given: str | Path | VesselParams | None, simulated: VesselParams) -> dict[str, Any]:
    """An evaluation's record of its vessel: ``vessel`` (the file given, with its SHA-256, or the parameters'
    name; nothing for the bundled default) and ``model_error`` (the ``[uncertainty]`` table the plant drew
    from, nothing without one)."""
    settings: dict[str, Any] = {}
    if isinstance(given, str | Path):
        digest = hashlib.sha256(Path(given).read_bytes()).hexdigest()
        settings["vessel"] = {"file": str(given), "name": simulated.name, "sha256": digest}
    elif given is not None:
        settings["vessel"] = {"name": simulated.name}
    if simulated.uncertainty is not None:
        settings["model_error"] = simulated.uncertainty.model_dump(exclude_none=True)
    return settings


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
    disturbances: dict[str, float] | None = None,
    sensing: dict[str, float] | None = None,
    vessel: str | Path | VesselParams | None = None,
    model_error: float | dict | Uncertainty | None = None,
) -> Evaluation:
    """Evaluate on the thesis's test starts of the phase, each with its current and length from the CSV.

    ``current`` (if given) replaces every row's current; ``max_steps`` replaces the CSV's durations;
    ``fender_speed``, ``disturbances``, ``sensing``, ``vessel`` and ``model_error`` as in :func:`evaluate`.
    """
    phase_obj = with_fenders(phase if isinstance(phase, Phase) else load_phase(phase, harbour=harbour), fender_speed)
    ctrl = resolve_controller(controller, phase_obj)
    starts = thesis_starts(phase_obj.name)
    groups: dict[tuple, list[int]] = {}
    for index, start in enumerate(starts):
        steps = round(start.duration_s) if max_steps is None else int(max_steps)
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
            disturbances=disturbances,
            sensing=sensing,
            vessel=vessel,
            model_error=model_error,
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
        **({"disturbances": dict(disturbances)} if disturbances else {}),
        **({"sensing": dict(sensing)} if sensing else {}),
        **{key: result.settings[key] for key in ("vessel", "model_error") if key in result.settings},
    }
    kept = [t for t in trajectories[:keep] if t is not None]
    return Evaluation(phase_obj.name, ctrl.name, records, summarise(records), kept, settings)
