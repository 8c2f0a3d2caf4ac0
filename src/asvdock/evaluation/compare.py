"""Comparison studies: controllers side by side on the same seeded starts, and the tables and pages they make.

Two studies, each behind ``asvdock compare``:

* **Agents against the classical controller** (``asvdock compare classical AGENT...``,
  :func:`compare_with_classical`): every agent (a shipped agent's versioned name or alias, an agent file or
  a run directory, :func:`asvdock.agents.files.load_agent`) and the classical controller
  (:class:`asvdock.control.ClassicalController`) run through :func:`asvdock.evaluation.rollout.evaluate`
  with the same phase, seed, episodes, current and episode length, so that every controller meets the same
  starts and each one's metrics are exactly those of ``asvdock evaluate CONTROLLER`` with the same
  settings. :meth:`Comparison.markdown_table` gives one row per controller and episode length: success
  (asvdock's default definition: no contact, no speed violation, mean position error <= 1 m and mean
  heading error <= 0.05 rad over the last 100 s), contacts, speed violations, median final errors, time to
  berth (median / max over the successful episodes) and the controller's compute time per batched step.
  These are the columns of the earlier ``experiments/training-studies/classical_controller.py``, and they
  are the same numbers on the same starts for every episode without a contact (that script kept simulating
  a vessel after its contact; an evaluation stops its recording there, so the final errors of an episode
  with contact differ).
* **PPO, DDPG, TD3 and SAC at the same interaction budget** (``asvdock compare algorithms``, thesis section
  4.4): training is :mod:`asvdock.rl.compare`'s; here are its evaluation (:func:`algorithm_row`: each agent
  on ``episodes`` starts drawn with seed ``1000 + seed``), ``comparison.json`` (:func:`write_algorithm_rows`,
  atomically) and the table and page of docs/algorithms.md (:func:`algorithms_table`, :func:`algorithms_page`).
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from asvdock.agents.controllers import BatchedController, ControllerError, resolve_controller
from asvdock.agents.files import load_agent
from asvdock.evaluation.metrics import SuccessCriteria
from asvdock.evaluation.rollout import Evaluation, evaluate, json_ready, records_csv
from asvdock.sim.phase import Phase, load_phase
from asvdock.util.files import write_text_atomically
from asvdock.util.provenance import asvdock_version, git_commit

CLASSICAL = "classical"
COMPARISON_FILES = ("comparison.json", "comparison.md")
"""What :meth:`Comparison.write` writes into its folder (beside ``episodes-LABEL.csv``)."""
"""The classical controller's CONTROLLER string (:func:`asvdock.agents.controllers.resolve_controller`)."""
FAILURES_LISTED = 20
"""Failed episodes listed per row under the table (all of them are in ``comparison.json``)."""


# ----------------------------------------------------------------------------- agents against the classical controller
@dataclass
class TimedController(BatchedController):
    """A :class:`BatchedController` that measures its own compute time and, for the classical controller,
    keeps every vessel's last guidance stage (:data:`asvdock.control.guidance.STAGE_NAMES`)."""

    seconds: float = 0.0
    """Wall-clock spent in :meth:`act` [s]."""
    calls: int = 0
    """Batched steps computed (one call per step for every vessel of a chunk)."""
    stages: list[int] = field(default_factory=list)
    """The stage of each finished episode, in episode order (state-based controllers with a ``stage``)."""
    _acting: bool = field(default=False, repr=False)
    """True once :meth:`act` ran after the last reset."""

    @classmethod
    def around(cls, controller: BatchedController) -> TimedController:
        """The timed twin of ``controller`` (same name, kind, target, phase and observations)."""
        return cls(controller.name, controller.kind, controller.target, controller.phase, controller.observation_names)

    def reset(self, num_vessels: int) -> None:
        self._keep_stages()  # the episodes of the chunk before this one ended
        super().reset(num_vessels)
        self._acting = False

    def act(self, obs: np.ndarray, eta: np.ndarray, nu: np.ndarray, target: np.ndarray, num_actions: int) -> np.ndarray:
        clock = time.perf_counter()
        try:
            return super().act(obs, eta, nu, target, num_actions)
        finally:
            self.seconds += time.perf_counter() - clock
            self.calls += 1
            self._acting = True

    def finish(self) -> None:
        """Keep the stages of the last chunk (call once the evaluation has ended)."""
        self._keep_stages()

    def _keep_stages(self) -> None:
        """The stages of the episodes this controller has run since its last reset (none if it has not acted:
        a controller shared with an earlier evaluation still holds that one's)."""
        stage = getattr(self.target, "stage", None)
        if self._acting and self.kind == "state" and stage is not None:
            self.stages.extend(int(s) for s in np.asarray(stage))
        self._acting = False

    @property
    def compute_per_step_s(self) -> float:
        """Mean wall-clock of one batched step [s] (NaN before any)."""
        return self.seconds / self.calls if self.calls else math.nan


@dataclass
class ControllerRun:
    """One controller's evaluation in a comparison, with the columns of its table row."""

    controller: str
    """The CONTROLLER string as given (``classical``, a shipped agent's name, a file or run directory)."""
    steps: int
    """Episode length [steps]."""
    evaluation: Evaluation
    compute_per_step_s: float
    """Mean wall-clock of the controller's batched step (all vessels of a chunk) [s]."""
    batch: int
    """Vessels simulated together (the episodes, at most the evaluation's chunk size)."""
    stages: list[int] | None = None
    """The classical controller's guidance stage of each episode at its end (None for the others)."""

    @property
    def records(self) -> list[dict[str, Any]]:
        return self.evaluation.records

    @property
    def label(self) -> str:
        """A file-name-safe name of the row: the controller and its episode length."""
        return f"{re.sub(r'[^A-Za-z0-9._-]+', '_', self.controller).strip('_') or 'controller'}-{self.steps}"

    def row(self) -> dict[str, Any]:
        """The numbers of the table row: success rate, contacts and speed violations (episodes), median final
        position [m] and heading [rad] errors, time to berth median and max over the successful episodes [s]
        (NaN and 0 without one), compute per step [s]."""
        records = self.records
        success = np.array([bool(r["success"]) for r in records])
        arrival = np.array([r["time_to_berth_s"] for r in records if r["success"]], dtype=float)
        return {
            "controller": self.controller,
            "phase": self.evaluation.phase,
            "steps": self.steps,
            "episodes": len(records),
            "success_rate": float(success.mean()),
            "contacts": int(sum(bool(r["contact"]) for r in records)),
            "speed_violations": int(sum(r["speed_violation_s"] > 0 for r in records)),
            "median_final_position_error_m": float(np.median([r["final_position_error_m"] for r in records])),
            "median_final_heading_error_rad": float(np.median([r["final_heading_error_rad"] for r in records])),
            "time_to_berth_median_s": float(np.median(arrival)) if len(arrival) else math.nan,
            "time_to_berth_max_s": float(arrival.max()) if len(arrival) else 0.0,
            "compute_per_step_s": self.compute_per_step_s,
            "batch": self.batch,
        }

    def failures(self) -> list[dict[str, Any]]:
        """The failed episodes: index, final position [m] and heading [rad] errors (and the stage)."""
        out = []
        for r in self.records:
            if r["success"]:
                continue
            entry = {
                "episode": r["episode"],
                "final_position_error_m": r["final_position_error_m"],
                "final_heading_error_rad": r["final_heading_error_rad"],
                "contact": r["contact"],
            }
            if self.stages is not None and r["episode"] < len(self.stages):
                entry["stage"] = self.stages[r["episode"]]
            out.append(entry)
        return out


TABLE_HEADER = (
    "| controller | phase | steps | success | contacts | speed violations | median final d_d [m] | "
    "median final abs(psi~) [rad] | time to berth median / max [s] | compute per step, batch [ms] |\n"
    "|---|---|---|---|---|---|---|---|---|---|"
)


def table_row(row: dict[str, Any]) -> str:
    """One markdown row of :meth:`ControllerRun.row`'s numbers (the formats of the classical controller's
    table in docs/control.md)."""
    return (
        f"| {row['controller']} | {row['phase']} | {row['steps']} | {100 * row['success_rate']:.1f} % | "
        f"{row['contacts']} | {row['speed_violations']} | {row['median_final_position_error_m']:.3f} | "
        f"{row['median_final_heading_error_rad']:.4f} | "
        f"{row['time_to_berth_median_s']:.0f} / {row['time_to_berth_max_s']:.0f} | "
        f"{1e3 * row['compute_per_step_s']:.2f} |"
    )


def failures_comment(run: ControllerRun, limit: int = FAILURES_LISTED) -> str | None:
    """An HTML comment listing the first ``limit`` failed episodes of a row (None if none failed)."""
    failed = run.failures()
    if not failed:
        return None
    staged = run.stages is not None
    what = "index: stage, d_d, psi~" if staged else "index: d_d, psi~"
    items = [
        f"{f['episode']}: "
        + (f"{f.get('stage', '?')}, " if staged else "")
        + f"{f['final_position_error_m']:.1f}, {f['final_heading_error_rad']:.3f}"
        for f in failed[:limit]
    ]
    more = f" (+{len(failed) - limit} more)" if len(failed) > limit else ""
    return f"<!-- {run.controller} {run.evaluation.phase} {run.steps} failures ({what}): {', '.join(items)}{more} -->"


@dataclass
class Comparison:
    """Controllers evaluated on the same seeded starts: one :class:`ControllerRun` per controller and length."""

    phase: str
    runs: list[ControllerRun]
    settings: dict[str, Any]

    def markdown_table(self, failures: bool = True) -> str:
        """The table, one row per controller and episode length; ``failures``: each row followed by a comment
        listing its failed episodes."""
        lines = [TABLE_HEADER]
        for run in self.runs:
            lines.append(table_row(run.row()))
            comment = failures_comment(run) if failures else None
            if comment:
                lines.append(comment)
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN as null): settings, provenance and per row its numbers, the evaluation's
        summary and the failed episodes."""
        return json_ready(
            {
                "phase": self.phase,
                "settings": self.settings,
                "asvdock": {"version": asvdock_version(), "git_commit": git_commit()},
                "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                "rows": [
                    {
                        **run.row(),
                        "episodes_file": f"episodes-{run.label}.csv",
                        "summary": run.evaluation.summary,
                        "failures": run.failures(),
                    }
                    for run in self.runs
                ],
            }
        )

    def write(self, directory: str | Path) -> list[Path]:
        """Write ``comparison.json``, ``comparison.md`` (the table) and ``episodes-LABEL.csv`` (each row's
        episodes, as an evaluation's ``metrics.csv``) into ``directory``, each atomically; their paths."""
        folder = Path(directory)
        folder.mkdir(parents=True, exist_ok=True)
        paths = [folder / name for name in COMPARISON_FILES]
        write_text_atomically(paths[0], json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n")
        write_text_atomically(paths[1], self.markdown_table() + "\n")
        for run in self.runs:
            path = folder / f"episodes-{run.label}.csv"
            write_text_atomically(path, records_csv(run.records, lineterminator="\n"))
            paths.append(path)
        return paths


def comparison_phase(controllers: Sequence[str], phase: str | Path | Phase | None) -> Phase:
    """The phase to compare in: ``phase``, else the one every agent was made for.

    Raises :class:`~asvdock.util.config.ConfigError` for an unknown phase name (with the closest one) and
    :class:`ControllerError` where no phase is given and the agents do not name one phase."""
    if isinstance(phase, Phase):
        return phase
    if phase is not None:
        return load_phase(phase)
    agents = [c for c in controllers if str(c).strip() != CLASSICAL]
    if not agents:
        raise ControllerError("the classical controller needs a phase: give --phase")
    own = {str(c): resolve_controller(c).phase for c in agents}
    phases = sorted({p for p in own.values() if p is not None})
    if len(phases) != 1 or None in own.values():
        said = ", ".join(f"{name}: {p or 'not said'}" for name, p in own.items())
        raise ControllerError(f"the agents do not name one phase ({said}): give --phase")
    return load_phase(phases[0])


def compare_with_classical(
    controllers: Sequence[str] = (),
    phase: str | Path | Phase | None = None,
    *,
    episodes: int = 500,
    seed: int = 0,
    current: tuple[float, float] | None = None,
    max_steps: Sequence[int | None] = (None,),
    criteria: SuccessCriteria | None = None,
    classical: bool = True,
    report: Callable[[str], None] | None = None,
) -> Comparison:
    """Evaluate the classical controller and every one of ``controllers`` on the same ``episodes`` starts of
    ``phase`` drawn with ``seed``, under ``current`` (speed [m/s], direction [rad]), once per episode length
    of ``max_steps`` (None: the phase's); each with :func:`asvdock.evaluation.rollout.evaluate`, so that a
    row's metrics are those of ``asvdock evaluate`` with the same settings.

    ``controllers`` are CONTROLLER strings: shipped agents' names or aliases, agent files, run directories
    (or ``package.module:callable``); ``classical`` (default True) puts the classical controller first
    (once, also where ``controllers`` names it). ``phase`` defaults to the agents' own. ``report`` receives
    a line as each evaluation starts and ends.

    Raises :class:`ControllerError` (a controller that cannot be loaded or does not fit the phase),
    :class:`~asvdock.util.config.ConfigError` (an unknown phase) or ``ValueError`` (bad settings)."""
    say = report or (lambda line: None)
    names = [str(c).strip() for c in controllers]
    if classical:
        names = [CLASSICAL, *(n for n in names if n != CLASSICAL)]
    names = list(dict.fromkeys(names))  # each controller once, in order
    if not names:
        raise ValueError("nothing to compare: give an agent or keep the classical controller")
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    lengths = list(dict.fromkeys(max_steps)) or [None]
    for steps in lengths:
        if steps is not None and steps < 1:
            raise ValueError(f"--max-steps must be at least 1, got {steps}")
    phase_obj = comparison_phase(names, phase)
    resolved = [resolve_controller(name, phase_obj) for name in names]  # every error before the first rollout
    runs: list[ControllerRun] = []
    count, began = len(resolved) * len(lengths), time.perf_counter()
    for steps in lengths:
        length = phase_obj.episode_steps if steps is None else int(steps)
        for name, ctrl in zip(names, resolved, strict=True):
            index = len(runs) + 1
            say(f"[{index}/{count}] {name} on {phase_obj.name}: {episodes} episodes of {length} steps (seed {seed})")
            timed, clock = TimedController.around(ctrl), time.perf_counter()
            result = evaluate(
                timed, phase_obj, episodes=episodes, seed=seed, current=current, max_steps=length, criteria=criteria
            )
            timed.finish()
            run = ControllerRun(
                name,
                length,
                result,
                timed.compute_per_step_s,
                batch=min(episodes, result.settings["chunk_size"]),
                stages=timed.stages if ctrl.kind == "state" and timed.stages else None,
            )
            runs.append(run)
            row = run.row()
            say(
                f"[{index}/{count}] {name}: {time.perf_counter() - clock:.0f} s "
                f"({time.perf_counter() - began:.0f} s in all): success {row['success_rate']:.1%}, "
                f"{row['contacts']} contacts, {row['speed_violations']} speed violations"
            )
    settings = {
        "controllers": names,
        "phase": phase_obj.name,
        "episodes": episodes,
        "seed": seed,
        "current": list(current) if current is not None else None,
        "max_steps": [run.steps for run in runs[:: len(names)]],
        "criteria": vars(criteria or SuccessCriteria()),
    }
    return Comparison(phase_obj.name, runs, settings)


# ----------------------------------------------------------------------------- PPO, DDPG, TD3 and SAC
ALGORITHM_PHASES = ("LP1-eta", "LP2-eta", "LP3")
"""The phases of the thesis's comparison (section 4.4)."""
EVALUATION_SEED_OFFSET = 1000
"""The algorithm study evaluates on starts drawn with seed ``1000 + seed`` (training used ``seed``)."""


def algorithm_row(agent: str | Path, phase: str, algorithm: str, episodes: int, seed: int) -> dict[str, Any]:
    """Evaluate a trained agent on ``episodes`` starts of ``phase`` drawn with ``1000 + seed``; the row of
    ``comparison.json``: phase, algorithm, interactions and training wall-clock [s] (from the agent's
    metadata) and the evaluation's summary."""
    metadata = load_agent(agent).metadata
    summary = evaluate(agent, phase, episodes=episodes, seed=EVALUATION_SEED_OFFSET + seed).summary
    return {
        "phase": phase,
        "algorithm": algorithm,
        "interactions": metadata["trained_steps"],
        "wall_seconds": metadata["wall_seconds"],
        "summary": summary,
    }


def write_algorithm_rows(path: str | Path, rows: list[dict[str, Any]]) -> Path:
    """Write the rows as ``comparison.json`` (atomically; NaN as JSON's ``NaN``, as the rows were always
    written, so that earlier files and new ones read alike)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(path, json.dumps(rows, indent=2, default=str))
    return path


def read_algorithm_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``comparison.json``; ``FileNotFoundError`` naming it if there is none."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {path}: run the comparison first (without --report-only)")
    return json.loads(path.read_text())


def algorithms_table(rows: list[dict[str, Any]]) -> str:
    """The algorithm comparison as a markdown table."""
    lines = [
        "| phase | algorithm | interactions | training wall [min] | success | contact | "
        "final position error median [m] | final heading error median [rad] | return median |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        s = row["summary"]
        low, high = s["success_ci95"]
        lines.append(
            f"| {row['phase']} | {row['algorithm']} | {row['interactions']:,} | {row['wall_seconds'] / 60:.1f} | "
            f"{100 * s['success_rate']:.1f} % ({100 * low:.1f}-{100 * high:.1f}) | {100 * s['contact_rate']:.1f} % | "
            f"{s['final_position_error_m']['median']:.2f} | {s['final_heading_error_rad']['median']:.3f} | "
            f"{s['return']['median']:.0f} |"
        )
    return "\n".join(lines)


def algorithms_page(rows: list[dict[str, Any]], command: str, episodes: int) -> str:
    """The markdown page of docs/algorithms.md: the command that made it, what was done, and the table."""
    steps = sorted({row["interactions"] for row in rows})
    return (
        "# PPO, DDPG, TD3 and SAC with the same budget (thesis section 4.4)\n\n"
        f"`{command}`: each algorithm trained with its fast preset (docs/training.md) for the "
        f"same number of interactions (PPO rounds up to whole rollouts: {', '.join(f'{s:,}' for s in steps)}), "
        f"then evaluated on {episodes} seeded starts of the phase with asvdock's default success "
        "definition. Training wall-clock is on the shared 2-core development machine.\n\n"
        + algorithms_table(rows)
        + "\n"
    )


# ----------------------------------------------------------------------------- helpers
