"""The progress of a run: success, contact and precision against interactions of the agents it kept at its
checkpoints (``keep_agents``), each evaluated on the same seeded starts (figures: :mod:`asvdock.viz.curves`)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

SNAPSHOT_NAME = re.compile(r"step-(\d+)\.safetensors")
"""File names of the agents a run keeps at its checkpoints (``DIR/agents/step-N.safetensors``)."""


def kept_agents(run_dir: str | Path) -> list[tuple[int, Path]]:
    """``(interactions, agent file)`` of every agent a run kept (``keep_agents``), oldest first."""
    folder = Path(run_dir) / "agents"
    paths = folder.glob("step-*.safetensors")
    found = [(match, path) for path in paths if (match := SNAPSHOT_NAME.fullmatch(path.name))]
    if not found:
        raise FileNotFoundError(f"{folder}: no agents kept along the run (train it with keep_agents = true)")
    return sorted((int(match.group(1)), path) for match, path in found)


def evaluate_progress(
    run_dir: str | Path,
    phase: str | None = None,
    episodes: int = 300,
    seed: int = 1,
    current: tuple[float, float] | None = None,
    starts_file: str | Path | None = None,
) -> Iterator[dict[str, float]]:
    """Evaluate every agent the run kept on the same ``episodes`` seeded starts of ``phase`` (default: the
    agents' evaluation phase), or on every start of ``starts_file``
    (:func:`asvdock.evaluation.starts.read_starts_file`),
    under ``current`` (speed [m/s], direction [rad]); one row per agent, as each is done: interactions,
    success, contact and speed-violation rates, median final position error [m]."""
    from asvdock.agents.files import load_agent
    from asvdock.evaluation.rollout import evaluate
    from asvdock.evaluation.starts import read_starts_file

    starts, targets = read_starts_file(starts_file, role="--starts-file") if starts_file else (None, None)
    for interactions, path in kept_agents(run_dir):
        agent = load_agent(path)
        where = phase or agent.evaluation_phase
        result = evaluate(agent, where, episodes=episodes, seed=seed, current=current, starts=starts, targets=targets)
        summary = result.summary
        yield {
            "interactions": interactions,
            "success_rate": summary["success_rate"],
            "contact_rate": summary["contact_rate"],
            "violation_rate": summary["violation_rate"],
            "median_final_position_error_m": summary["final_position_error_m"]["median"],
        }
