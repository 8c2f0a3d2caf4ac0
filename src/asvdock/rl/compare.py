"""PPO, DDPG, TD3 and SAC with the same interaction budget (thesis section 4.4): trained, then evaluated.

``asvdock compare algorithms`` runs :func:`compare_algorithms`: for every phase and algorithm, train with the
``fast`` preset for ``steps`` interactions into ``OUT/<phase>-<algo>`` (a run that has its agent is skipped,
one with a config but no agent yet is resumed from its last checkpoint), then evaluate the agent on
``episodes`` seeded starts of the phase with asvdock's default success definition
(:func:`asvdock.evaluation.compare.algorithm_row`). ``OUT/comparison.json`` is rewritten, atomically, after
every row, and the table is the one of docs/algorithms.md (:func:`asvdock.evaluation.compare.algorithms_table`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from difflib import get_close_matches
from pathlib import Path
from typing import Any

from asvdock.evaluation.compare import ALGORITHM_PHASES, algorithm_row, write_algorithm_rows
from asvdock.rl.config import TrainConfig
from asvdock.rl.presets import ALGORITHMS
from asvdock.rl.runner import resume, train
from asvdock.sim.phase import bundled_phase_name, load_phase
from asvdock.util.config import ConfigError

COMPARISON_FILE = "comparison.json"


def run_name(phase: str, algo: str) -> str:
    """The run directory's name of a phase and algorithm: ``<phase>-<algo>`` (a phase file by its stem)."""
    return f"{Path(phase).stem if phase.endswith('.toml') else phase}-{algo}"


def trained_agent(
    out: str | Path, phase: str, algo: str, steps: int, seed: int, progress: bool = False
) -> tuple[Path, str]:
    """The agent of the run ``out/<phase>-<algo>``, training or resuming it first if needed, and what was done:
    ``"existing"`` (the run has its agent: nothing trained), ``"resumed"`` or ``"trained"``."""
    run_dir = Path(out) / run_name(phase, algo)
    if (run_dir / "agent.safetensors").exists():
        return run_dir / "agent.safetensors", "existing"
    if (run_dir / "config.json").exists():
        return resume(run_dir, progress=progress), "resumed"
    config = TrainConfig(phase=phase, algo=algo, steps=steps, seed=seed, checkpoint_every=max(steps // 5, 1))
    return train(config, run_dir, progress=progress), "trained"


def checked_phases(phases: Sequence[str]) -> list[str]:
    """The phases by their bundled names (any spelling :func:`asvdock.sim.phase.bundled_phase_name` accepts)
    or as files; :class:`ConfigError` with the closest name for an unknown one, before anything is trained."""
    names = []
    for phase in phases:
        load_phase(phase)
        names.append(bundled_phase_name(phase) or phase)
    if not names:
        raise ConfigError("--phases: give at least one phase")
    return list(dict.fromkeys(names))


def checked_algorithms(algos: Sequence[str]) -> list[str]:
    """The algorithms, lower case; :class:`ConfigError` with the closest one for an unknown name."""
    names = []
    for algo in algos:
        name = algo.strip().lower()
        if name not in ALGORITHMS:
            close = get_close_matches(name, ALGORITHMS, n=1, cutoff=0.5)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise ConfigError(f"unknown algorithm '{algo}': {hint}use {', '.join(ALGORITHMS)}")
        names.append(name)
    if not names:
        raise ConfigError("--algos: give at least one algorithm")
    return list(dict.fromkeys(names))


def compare_algorithms(
    out: str | Path,
    phases: Sequence[str] = ALGORITHM_PHASES,
    algos: Sequence[str] = ALGORITHMS,
    *,
    steps: int = 500_000,
    episodes: int = 200,
    seed: int = 0,
    progress: bool = False,
    report: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Train (or resume, or skip) and evaluate every algorithm on every phase; the rows of
    ``OUT/comparison.json``, which is rewritten after each. ``progress`` shows training's progress bar;
    ``report`` receives a line before and after each run."""
    say = report or (lambda line: None)
    phase_names, algo_names = checked_phases(phases), checked_algorithms(algos)
    if steps < 1:
        raise ConfigError(f"--steps must be positive, got {steps}")
    if episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {episodes}")
    out = Path(out)
    rows: list[dict[str, Any]] = []
    count = len(phase_names) * len(algo_names)
    for phase in phase_names:
        for algo in algo_names:
            index = len(rows) + 1
            say(f"[{index}/{count}] {phase} {algo}: {out / run_name(phase, algo)}")
            path, done = trained_agent(out, phase, algo, steps, seed, progress=progress)
            row = algorithm_row(path, phase, algo, episodes, seed)
            rows.append(row)
            write_algorithm_rows(out / COMPARISON_FILE, rows)
            summary = row["summary"]
            what = {"existing": "run exists, not trained", "resumed": "resumed", "trained": "trained"}[done]
            say(
                f"[{index}/{count}] {phase} {algo}: {what} ({row['interactions']:,} interactions, "
                f"{row['wall_seconds'] / 60:.1f} min); {episodes} episodes: success {summary['success_rate']:.1%}, "
                f"contact {summary['contact_rate']:.1%}"
            )
    return rows
