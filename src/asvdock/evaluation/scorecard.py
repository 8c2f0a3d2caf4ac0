"""Standard scorecards: frozen, versioned suites of start states, and one JSON scorecard of a controller on them.

A *suite* is a set of start states drawn once and shipped as data (``asvdock/data/suites/NAME-vVERSION/``):
per phase a CSV of ``episodes`` starts with their target poses (the columns ``start_x .. start_r``,
``target_x, target_y, target_psi`` of an evaluation's ``metrics.csv``, so that ``asvdock evaluate
--starts-file`` reads them too), and ``suite.toml`` saying what was drawn, how and under which conditions
the starts are run. Suite ``thesis`` version 1 holds 500 starts of each of the nine thesis phases, drawn
from the phase's start distribution with ``numpy.random.default_rng(seed)``, run in calm water and under
the thesis current (0.25 m/s towards 45 deg), plus the thesis's own test starts (``thesis_tables.csv``,
each with its own current and length). A suite never changes: a new draw is a new version.

``python -m asvdock.evaluation.scorecard generate --suite thesis`` draws a suite's files again from its
definition (:data:`SUITES`); ``... check --suite thesis`` redraws them into a temporary folder and compares
them byte for byte with the bundled ones.

:func:`run_scorecard` evaluates a controller on its phase of a suite (the agent's evaluation phase, or
``phase``) under every condition and returns the scorecard, a JSON-ready dict: the agent (name, file and
its SHA-256), the suite, asvdock's version and git commit, and per condition the episodes, success rate
with its 95 % Wilson interval, contact and speed-violation rates, median and p95 final position [m] and
heading [rad] errors and the median time to berth [s]. :func:`write_scorecard` writes it
(``scorecard.json``, the headline row ``scorecard.md`` and one CSV of episodes per condition);
``asvdock benchmark AGENT`` does both.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import numpy as np

from asvdock.agents.controllers import BatchedController, ControllerError, resolve_controller
from asvdock.agents.files import resolve_agent_path
from asvdock.envs.common import build_simulator
from asvdock.evaluation.metrics import SuccessCriteria, summarise
from asvdock.evaluation.rollout import Evaluation, evaluate, evaluate_thesis_starts, json_ready, records_csv
from asvdock.evaluation.starts import THESIS_CURRENT, read_starts_file, thesis_starts
from asvdock.sim.phase import BUNDLED_PHASES, Phase, load_phase
from asvdock.util.config import ConfigError, data_path, read_toml
from asvdock.util.files import file_sha256, write_text_atomically
from asvdock.util.provenance import asvdock_version, git_commit

FORMAT = "asvdock-scorecard"
FORMAT_VERSION = 1
SUITE_FILE = "suite.toml"
DEFAULT_SUITE = "thesis"
THESIS_STARTS = "thesis-starts"
"""Name of the condition that runs the thesis's own test starts."""
START_COLUMNS = ("start_x", "start_y", "start_psi", "start_u", "start_v", "start_r")
TARGET_COLUMNS = ("target_x", "target_y", "target_psi")
FOLDER_NAME = re.compile(r"(?P<name>.+)-v(?P<version>\d+)")


# ----------------------------------------------------------------------------- suite definitions
@dataclass(frozen=True)
class Condition:
    """Water the suite's starts are run in: a constant current (speed [m/s], direction [rad] towards)."""

    name: str
    current: tuple[float, float]
    description: str


@dataclass(frozen=True)
class SuiteDefinition:
    """How a suite's files are drawn (:func:`generate_suite`); the files, once drawn, are frozen."""

    name: str
    version: int
    description: str
    phases: tuple[str, ...]
    episodes: int
    """Starts per phase."""
    seed: int
    """Every phase draws with ``numpy.random.default_rng(seed)``: phases with the same start distribution
    (LP4, LP4-penalty, LP4-extended) get the same starts, so their agents meet the same ships."""
    conditions: tuple[Condition, ...]
    criteria: SuccessCriteria = field(default_factory=SuccessCriteria)
    thesis_starts: bool = True
    """Also run the thesis's test starts (``thesis_tables.csv``) of the phase."""

    @property
    def label(self) -> str:
        return f"{self.name}-v{self.version}"

    @property
    def command(self) -> str:
        return f"python -m asvdock.evaluation.scorecard generate --suite {self.label}"


SUITES: dict[str, SuiteDefinition] = {
    "thesis-v1": SuiteDefinition(
        name="thesis",
        version=1,
        description=(
            "The nine thesis phases: 500 starts each from the phase's start distribution, in calm water and "
            "under the thesis current, and the thesis's own test starts"
        ),
        phases=BUNDLED_PHASES,
        episodes=500,
        seed=20261221,
        conditions=(
            Condition("calm", (0.0, 0.0), "no current"),
            Condition("current", THESIS_CURRENT, "the thesis current: 0.25 m/s towards 45 deg"),
        ),
    ),
}
"""Definitions of the suites by ``NAME-vVERSION``."""


def draw_starts(phase: str | Phase, episodes: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``episodes`` starts ``(E, 6)`` [x, y, psi, u, v, r] and their targets ``(E, 3)`` drawn from the phase's
    start distribution with ``numpy.random.default_rng(seed)`` (as one batch of ``episodes`` vessels)."""
    phase_obj = phase if isinstance(phase, Phase) else load_phase(phase)
    simulator = build_simulator(phase_obj, episodes, None, None, None)
    eta, nu_r, target, _, _ = simulator.sample_starts(np.random.default_rng(seed), episodes)
    return np.hstack([eta, nu_r]), target


def starts_csv(starts: np.ndarray, targets: np.ndarray) -> str:
    """A suite's CSV of starts: ``episode``, the ``start_*`` and ``target_*`` columns, every float written
    exactly (the shortest text that reads back as the same float)."""
    lines = [",".join(("episode", *START_COLUMNS, *TARGET_COLUMNS))]
    for index, (start, target) in enumerate(zip(starts, targets, strict=True)):
        lines.append(",".join([str(index), *(repr(float(value)) for value in (*start, *target))]))
    return "\n".join(lines) + "\n"


def suite_toml(definition: SuiteDefinition, steps: dict[str, int]) -> str:
    """The text of a suite's ``suite.toml`` (written by hand: no TOML writer is a dependency)."""
    thesis_file = data_path("thesis_tables.csv")
    lines = [
        '# A frozen benchmark suite of asvdock (docs/evaluation.md, "Scorecard"); do not edit.',
        f"# Drawn by `{definition.command}`;",
        f"# `python -m asvdock.evaluation.scorecard check --suite {definition.label}` redraws and compares.",
        f"name = {_toml(definition.name)}",
        f"version = {definition.version}",
        f"description = {_toml(definition.description)}",
        f"phases = {_toml(list(definition.phases))}",
        f"episodes = {definition.episodes}",
        f"seed = {definition.seed}",
        "draw = "
        + _toml(
            "per phase: DockingSimulator(phase, episodes).sample_starts(numpy.random.default_rng(seed), episodes); "
            "PHASE.csv holds the starts [x, y, psi, u, v, r] (velocity relative to the water) and their targets"
        ),
        f"generated_by = {_toml(definition.command)}",
        "",
        "[episode_steps]",
        "# Steps of 1 s of every episode from the suite's starts (the phase's length when drawn).",
        *(f"{_toml(phase)} = {steps[phase]}" for phase in definition.phases),
        "",
        "[criteria]",
        *(f"{key} = {float(value)!r}" for key, value in vars(definition.criteria).items()),
        "",
    ]
    for condition in definition.conditions:
        lines += [
            "[[condition]]",
            f"name = {_toml(condition.name)}",
            f"current_speed_m_s = {float(condition.current[0])!r}",
            f"current_direction_rad = {float(condition.current[1])!r}",
            f"description = {_toml(condition.description)}",
            "",
        ]
    if definition.thesis_starts:
        lines += [
            "[thesis_starts]",
            "# The thesis's own test starts of the phase, each with its current and length: asvdock's",
            "# evaluate_thesis_starts, reading the bundled file below.",
            f"name = {_toml(THESIS_STARTS)}",
            f"file = {_toml(thesis_file.name)}",
            f"sha256 = {_toml(file_sha256(thesis_file))}",
            "",
        ]
    return "\n".join(lines)


def _toml(value: str | list[str]) -> str:
    """A TOML string or array of strings (JSON's syntax for these is TOML's)."""
    return json.dumps(value)


def generate_suite(name: str = DEFAULT_SUITE, out: str | Path | None = None) -> list[Path]:
    """Draw the files of suite ``name`` (``thesis`` or ``thesis-v1``) into ``out`` (default: the package's
    ``data/suites/NAME-vVERSION``); returns their paths."""
    definition = suite_definition(name)
    folder = Path(out) if out is not None else suites_folder() / definition.label
    folder.mkdir(parents=True, exist_ok=True)
    paths, steps = [], {}
    for phase_name in definition.phases:
        phase = load_phase(phase_name)
        steps[phase_name] = int(phase.episode_steps)
        starts, targets = draw_starts(phase, definition.episodes, definition.seed)
        path = folder / f"{phase_name}.csv"
        write_text_atomically(path, starts_csv(starts, targets))
        paths.append(path)
    path = folder / SUITE_FILE
    write_text_atomically(path, suite_toml(definition, steps))
    return [*paths, path]


def check_suite(name: str = DEFAULT_SUITE) -> list[str]:
    """Redraw suite ``name`` into a temporary folder and compare it with the bundled files byte for byte;
    returns the names of the files that differ, are missing or are extra (empty: identical)."""
    suite = load_suite(name)
    with tempfile.TemporaryDirectory() as temporary:
        fresh = Path(temporary)
        generate_suite(suite.label, fresh)
        drawn, bundled = _files(fresh), _files(suite.folder)
        return sorted(n for n in drawn | bundled if drawn.get(n) != bundled.get(n))


def _files(folder: Path) -> dict[str, bytes]:
    """The contents of a folder's files by name (hidden files left out)."""
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")}


def suite_definition(name: str) -> SuiteDefinition:
    """The definition of a suite by ``NAME`` (its newest version) or ``NAME-vVERSION``."""
    if name in SUITES:
        return SUITES[name]
    versions = [d for d in SUITES.values() if d.name == name]
    if versions:
        return max(versions, key=lambda d: d.version)
    raise ConfigError(_unknown(name, sorted({d.name for d in SUITES.values()} | set(SUITES)), "suite definition"))


# ----------------------------------------------------------------------------- loading suites
@dataclass(frozen=True)
class Suite:
    """A bundled, frozen suite, read from its folder's ``suite.toml``."""

    name: str
    version: int
    description: str
    phases: tuple[str, ...]
    episodes: int
    seed: int
    conditions: tuple[Condition, ...]
    criteria: SuccessCriteria
    episode_steps: dict[str, int]
    thesis_starts: dict[str, str] | None
    """``name``, ``file`` and ``sha256`` of the thesis's test starts; None: the suite runs none."""
    generated_by: str
    folder: Path

    @property
    def label(self) -> str:
        return f"{self.name}-v{self.version}"

    def starts_file(self, phase: str) -> Path:
        return self.folder / f"{phase}.csv"

    def starts(self, phase: str) -> tuple[np.ndarray, np.ndarray]:
        """The phase's starts ``(E, 6)`` and targets ``(E, 3)``."""
        if phase not in self.phases:
            raise ConfigError(_not_in_suite(phase, self))
        return read_starts_file(self.starts_file(phase), role=f"suite {self.label}, phase {phase}")


def suites_folder() -> Path:
    """The bundled suites' folder, ``asvdock/data/suites``."""
    return data_path("suites")


def bundled_suites() -> dict[str, Path]:
    """The bundled suites' folders by ``NAME-vVERSION``."""
    folder = suites_folder()
    if not folder.is_dir():
        return {}
    return {p.name: p for p in sorted(folder.iterdir()) if (p / SUITE_FILE).is_file() and FOLDER_NAME.fullmatch(p.name)}


def load_suite(name: str = DEFAULT_SUITE) -> Suite:
    """A bundled suite by ``NAME`` (its newest version), ``NAME-vVERSION``, or a folder holding ``suite.toml``;
    :class:`ConfigError` naming the closest suite for an unknown name."""
    bundled = bundled_suites()
    if name in bundled:
        return _read_suite(bundled[name])
    labels = {label: FOLDER_NAME.fullmatch(label) for label in bundled}
    versions = {int(m["version"]): bundled[label] for label, m in labels.items() if m["name"] == name}
    if versions:
        return _read_suite(versions[max(versions)])
    if Path(name).is_dir() and (Path(name) / SUITE_FILE).is_file():
        return _read_suite(Path(name))
    known = sorted({m["name"] for m in labels.values()} | set(bundled))
    raise ConfigError(_unknown(name, known, "suite"))


def _unknown(name: str, known: list[str], what: str) -> str:
    close = get_close_matches(name, known, n=1, cutoff=0.5)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return f"unknown {what} '{name}'{hint} (suites: {', '.join(known) or 'none'})"


def _read_suite(folder: Path) -> Suite:
    data = read_toml(folder / SUITE_FILE)
    where = folder / SUITE_FILE
    try:
        phases = tuple(str(p) for p in data["phases"])
        criteria = SuccessCriteria(**{key: float(value) for key, value in data.get("criteria", {}).items()})
        conditions = tuple(
            Condition(
                str(c["name"]),
                (float(c["current_speed_m_s"]), float(c["current_direction_rad"])),
                str(c.get("description", "")),
            )
            for c in data.get("condition", [])
        )
        steps = {str(k): int(v) for k, v in data["episode_steps"].items()}
        thesis = data.get("thesis_starts")
        suite = Suite(
            name=str(data["name"]),
            version=int(data["version"]),
            description=str(data.get("description", "")),
            phases=phases,
            episodes=int(data["episodes"]),
            seed=int(data["seed"]),
            conditions=conditions,
            criteria=criteria,
            episode_steps=steps,
            thesis_starts={str(k): str(v) for k, v in thesis.items()} if thesis else None,
            generated_by=str(data.get("generated_by", "")),
            folder=folder,
        )
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigError(f"{where}: not a suite description ({type(error).__name__}: {error})") from error
    missing = [p for p in phases if p not in steps or not suite.starts_file(p).is_file()]
    if missing:
        raise ConfigError(f"{where}: no starts file or episode_steps for phase(s) {missing}")
    return suite


def _not_in_suite(phase: str, suite: Suite, who: str = "") -> str:
    """Why ``phase`` cannot be run on ``suite`` (``who``: the agent that is judged on it), with the closest phase."""
    varied = [p for p in suite.phases if phase.startswith(f"{p}-")]  # LP4-brake varies LP4
    close = sorted(varied, key=len)[-1:] or get_close_matches(phase, suite.phases, n=1, cutoff=0.6)
    hint = f"did you mean --phase {close[0]}?" if close else "give --phase with one of them"
    subject = f"agent '{who}' is judged on phase '{phase}', which" if who else f"phase '{phase}'"
    return f"{subject} is not in suite {suite.label} (phases: {', '.join(suite.phases)}); {hint}"


# ----------------------------------------------------------------------------- scorecards
@dataclass
class Scorecard:
    """A scorecard: ``card``, the JSON-ready dict of ``scorecard.json``, and the per-episode records of each
    condition (``episodes-CONDITION.csv``)."""

    card: dict[str, Any]
    records: dict[str, list[dict[str, Any]]]


def run_scorecard(
    controller: str,
    suite: str | Suite = DEFAULT_SUITE,
    *,
    phase: str | None = None,
    episodes: int | None = None,
    report: Callable[[str], None] | None = None,
) -> Scorecard:
    """The scorecard of ``controller`` (a bundled agent's name, an agent file, ``classical`` or
    ``package.module:callable``) on its phase of ``suite``: the agent's evaluation phase unless ``phase``
    (needed for ``classical``); ``episodes`` runs only the first N starts of each condition (tests and quick
    looks: not a scorecard to compare). ``report`` receives a line before the run and one per condition as
    it is done.

    Raises :class:`ConfigError` (unknown suite, a phase the suite does not hold) or
    :class:`~asvdock.agents.controllers.ControllerError` (a controller that cannot be loaded or used)."""
    say = report or (lambda line: None)
    suite_obj = suite if isinstance(suite, Suite) else load_suite(suite)
    if episodes is not None and episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    phase_name = _phase_of(controller, phase, suite_obj)
    phase_obj = load_phase(phase_name)
    ctrl = resolve_controller(controller, phase_obj)
    starts, targets = suite_obj.starts(phase_name)
    thesis = thesis_starts(phase_name) if suite_obj.thesis_starts else []
    if episodes is not None:
        starts, targets, thesis = starts[:episodes], targets[:episodes], thesis[:episodes]
    count = len(suite_obj.conditions) + bool(thesis)
    say(
        f"benchmark {ctrl.name} on suite {suite_obj.label}, phase {phase_name}: {len(starts)} starts x "
        f"{len(suite_obj.conditions)} conditions" + (f" + {len(thesis)} thesis starts" if thesis else "")
    )
    steps = suite_obj.episode_steps[phase_name]
    conditions: dict[str, Any] = {}
    records: dict[str, list[dict[str, Any]]] = {}
    began = time.perf_counter()
    for index, condition in enumerate(suite_obj.conditions, start=1):
        clock = time.perf_counter()
        result = evaluate(
            ctrl,
            phase_obj,
            starts=starts,
            targets=targets,
            current=condition.current,
            max_steps=steps,
            criteria=suite_obj.criteria,
        )
        entry = condition_summary(result, time.perf_counter() - clock)
        entry["current"] = {"speed_m_s": condition.current[0], "direction_rad": condition.current[1]}
        entry["max_steps"] = steps
        conditions[condition.name], records[condition.name] = entry, result.records
        say(_progress_line(index, count, condition.name, entry, time.perf_counter() - began))
    if thesis:
        clock = time.perf_counter()
        if episodes is None:
            result = evaluate_thesis_starts(ctrl, phase_obj, criteria=suite_obj.criteria)
        else:
            result = _first_thesis_starts(ctrl, phase_obj, thesis, suite_obj.criteria)
        entry = condition_summary(result, time.perf_counter() - clock)
        entry["current"] = entry["max_steps"] = "per start (thesis_tables.csv)"
        entry["starts_file"] = suite_obj.thesis_starts["file"]
        entry["starts_sha256"] = file_sha256(data_path(suite_obj.thesis_starts["file"]))
        conditions[THESIS_STARTS], records[THESIS_STARTS] = entry, result.records
        say(_progress_line(count, count, THESIS_STARTS, entry, time.perf_counter() - began))
    card = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "agent": agent_record(controller, ctrl),
        "phase": phase_name,
        "position_only": phase_obj.position_only,
        "suite": {
            "name": suite_obj.name,
            "version": suite_obj.version,
            "label": suite_obj.label,
            "episodes": suite_obj.episodes,
            "seed": suite_obj.seed,
            "first_episodes_only": episodes,
        },
        "criteria": vars(suite_obj.criteria),
        "asvdock": {"version": asvdock_version(), "git_commit": git_commit()},
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "elapsed_s": time.perf_counter() - began,
        "conditions": conditions,
    }
    return Scorecard(json_ready(card), records)


def _phase_of(controller: str, phase: str | None, suite: Suite) -> str:
    """The suite phase to run: ``phase``, else the controller's evaluation phase."""
    if phase is not None:
        if phase not in suite.phases:
            raise ConfigError(_not_in_suite(phase, suite))
        return phase
    if str(controller).strip() == "classical":
        raise ControllerError(f"the classical controller needs --phase (one of {', '.join(suite.phases)})")
    own = resolve_controller(controller).phase
    if own is None:
        raise ControllerError(
            f"controller '{controller}' does not say its phase: give --phase (one of {', '.join(suite.phases)})"
        )
    if own not in suite.phases:
        raise ConfigError(_not_in_suite(own, suite, who=str(controller)))
    return own


def agent_record(controller: str, ctrl: BatchedController) -> dict[str, Any]:
    """Name, kind, file and SHA-256 of the controller (file and hash None for classical and callables)."""
    record: dict[str, Any] = {"name": str(controller), "kind": ctrl.kind, "file": None, "sha256": None}
    text = str(controller).strip()
    if ctrl.kind == "agent" and text != "classical" and not (":" in text and not Path(text).exists()):
        path = resolve_agent_path(text)
        record |= {"file": path.name if path.parent == data_path("agents") else str(path), "sha256": file_sha256(path)}
        target = ctrl.target
        record |= {"trained_on": getattr(target, "phase", None), "algorithm": getattr(target, "algorithm", None)}
    return record


def _first_thesis_starts(ctrl: BatchedController, phase: Phase, starts: list, criteria: SuccessCriteria) -> Evaluation:
    """Some of the thesis starts only (``--episodes``), each with its current and length, batched by the two
    as :func:`~asvdock.evaluation.rollout.evaluate_thesis_starts` runs them all."""
    groups: dict[tuple, list[int]] = {}
    for index, start in enumerate(starts):
        groups.setdefault((start.current, round(start.duration_s)), []).append(index)
    records: list[dict[str, Any]] = [{} for _ in starts]
    for (current, steps), indices in groups.items():
        states = np.array([starts[i].state for i in indices])
        result = evaluate(ctrl, phase, starts=states, current=current, max_steps=steps, criteria=criteria)
        for i, record in zip(indices, result.records, strict=True):
            records[i] = {"episode": i, "thesis_tables": " ".join(starts[i].tables), **record}
            records[i]["episode"] = i
    return Evaluation(phase.name, ctrl.name, records, summarise(records), [], {"thesis_states": True})


def condition_summary(result: Evaluation, elapsed_s: float) -> dict[str, Any]:
    """The scorecard entry of one condition from an evaluation's summary."""
    s = result.summary
    return {
        "episodes": s["episodes"],
        "successes": s["successes"],
        "success_rate": s["success_rate"],
        "success_ci95": list(s["success_ci95"]),
        "contact_rate": s["contact_rate"],
        "speed_violation_rate": s["violation_rate"],
        "final_position_error_m": _median_p95(s["final_position_error_m"]),
        "final_heading_error_rad": _median_p95(s["final_heading_error_rad"]),
        "time_to_berth_s": {
            "median": s["time_to_berth_s"]["median"],
            "berthed": s["time_to_berth_s"]["defined"],
        },
        "elapsed_s": elapsed_s,
    }


def _median_p95(entry: dict[str, Any]) -> dict[str, Any]:
    return {"median": entry["median"], "p95": entry["p95"]}


def _progress_line(index: int, count: int, name: str, entry: dict[str, Any], total_s: float) -> str:
    return (
        f"[{index}/{count}] {name}: {entry['episodes']} episodes in {entry['elapsed_s']:.0f} s "
        f"({total_s:.0f} s in all): success {entry['success_rate']:.1%}, contact {entry['contact_rate']:.1%}, "
        f"speed violation {entry['speed_violation_rate']:.1%}"
    )


# ----------------------------------------------------------------------------- the headline row
HEADLINE_COLUMNS = (
    "agent",
    "phase",
    "suite",
    "calm: success [95 % CI]",
    "current: success [95 % CI]",
    "thesis starts",
    "contact calm / current",
    "speed violation calm / current",
    "position error calm: median / p95 [m]",
    "heading error calm: median / p95 [rad]",
    "time to berth calm: median [s]",
)


def markdown_header() -> str:
    """The header and separator lines of the headline table."""
    return "| " + " | ".join(HEADLINE_COLUMNS) + " |\n|" + "---|" * len(HEADLINE_COLUMNS)


def markdown_row(card: dict[str, Any]) -> str:
    """One markdown table row of a scorecard's headline numbers (columns :data:`HEADLINE_COLUMNS`)."""
    agent, suite, conditions = card["agent"], card["suite"], card["conditions"]
    calm, current = conditions.get("calm"), conditions.get("current")
    thesis = conditions.get(THESIS_STARTS)
    who = agent["name"]
    if agent["sha256"]:
        file = Path(agent["file"]).stem
        who += f" ({file + ', ' if file != agent['name'] else ''}sha256 {agent['sha256'][:8]})"
    label = suite["label"] + (f" (first {suite['first_episodes_only']})" if suite["first_episodes_only"] else "")
    cells = [
        who,
        card["phase"],
        label,
        _success(calm),
        _success(current),
        f"{thesis['successes']}/{thesis['episodes']}" if thesis else "-",
        f"{_percent(calm, 'contact_rate')} / {_percent(current, 'contact_rate')}",
        f"{_percent(calm, 'speed_violation_rate')} / {_percent(current, 'speed_violation_rate')}",
        _pair(calm, "final_position_error_m", "{:.3f}"),
        _pair(calm, "final_heading_error_rad", "{:.4f}"),
        _number(calm["time_to_berth_s"]["median"] if calm else None, "{:.0f}"),
    ]
    return "| " + " | ".join(cells) + " |"


def markdown_table(card: dict[str, Any]) -> str:
    """The headline table of one scorecard: header, separator and its row."""
    return markdown_header() + "\n" + markdown_row(card)


def _success(entry: dict[str, Any] | None) -> str:
    if not entry:
        return "-"
    low, high = entry["success_ci95"]
    return f"{entry['success_rate']:.1%} [{low:.1%}, {high:.1%}]".replace("%", " %")


def _percent(entry: dict[str, Any] | None, key: str) -> str:
    return "-" if not entry or entry[key] is None else f"{entry[key]:.1%}".replace("%", " %")


def _pair(entry: dict[str, Any] | None, key: str, form: str) -> str:
    if not entry:
        return "-"
    return f"{_number(entry[key]['median'], form)} / {_number(entry[key]['p95'], form)}"


def _number(value: float | None, form: str) -> str:
    return "-" if value is None else form.format(value)


# ----------------------------------------------------------------------------- writing
SCORECARD_FILES = ("scorecard.json", "scorecard.md")
"""What :func:`write_scorecard` writes into its folder (beside ``episodes-CONDITION.csv``)."""


def write_scorecard(scorecard: Scorecard, directory: str | Path) -> list[Path]:
    """Write ``scorecard.json``, ``scorecard.md`` (the headline table) and ``episodes-CONDITION.csv`` (one
    row per episode, as an evaluation's ``metrics.csv``) into ``directory``, each atomically; their paths."""
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / name for name in SCORECARD_FILES]
    write_text_atomically(paths[0], json.dumps(scorecard.card, indent=2, allow_nan=False) + "\n")
    write_text_atomically(paths[1], markdown_table(scorecard.card) + "\n")
    for name, records in scorecard.records.items():
        path = folder / f"episodes-{name}.csv"
        write_text_atomically(path, records_csv(records, lineterminator="\n"))
        paths.append(path)
    return paths


# ----------------------------------------------------------------------------- python -m
def main(argv: list[str] | None = None) -> int:
    """``python -m asvdock.evaluation.scorecard generate|check [--suite NAME] [--out DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m asvdock.evaluation.scorecard", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    generate = commands.add_parser("generate", help="draw a suite's files (default: into the package's data)")
    generate.add_argument("--suite", default=DEFAULT_SUITE, help="NAME or NAME-vVERSION (default: thesis)")
    generate.add_argument("--out", default=None, help="folder to write (default: asvdock/data/suites/NAME-vVERSION)")
    check = commands.add_parser("check", help="redraw a bundled suite and compare it byte for byte")
    check.add_argument("--suite", default=DEFAULT_SUITE, help="NAME or NAME-vVERSION (default: thesis)")
    arguments = parser.parse_args(argv)
    try:
        if arguments.command == "generate":
            for path in generate_suite(arguments.suite, arguments.out):
                print(f"wrote {path}")
            return 0
        differing = check_suite(arguments.suite)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if differing:
        print(f"suite {arguments.suite}: regenerated files differ: {', '.join(differing)}", file=sys.stderr)
        return 1
    print(f"suite {arguments.suite}: regenerated files are identical")
    return 0


if __name__ == "__main__":
    sys.exit(main())
