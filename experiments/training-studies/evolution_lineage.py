"""Write an evolved agent's lineage into its metadata from the run directories of its CMA-ES stages.

    python experiments/training-studies/evolution_lineage.py AGENT_FILE STAGE_DIR [STAGE_DIR ...] --out FILE

``asvdock evolve`` records in each agent file the stage that made it, its wall-clock and the start agent's
own evolution (``metadata["evolution"]``, with ``previous``). Agents made before it recorded the wall-clock
and the chain (commit 8edd0dc) hold only their last stage; this rebuilds the chain from the stages' own
files, oldest first: for each STAGE_DIR its ``evolution.json`` (settings) and the row of its
``evolution.csv`` for the agent it handed on (the next stage's start agent, and AGENT_FILE for the last),
found by the interactions in the file name ``agents/step-N.safetensors``. The weights are not touched.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from asvdock.agents.files import evolution_stages, load_agent
from asvdock.evaluation.progress import SNAPSHOT_NAME


def stage_record(stage: Path, agent_file: Path, previous: dict | None) -> dict:
    """The ``metadata["evolution"]`` of the agent ``agent_file`` that the stage in ``stage`` wrote."""
    match = SNAPSHOT_NAME.fullmatch(agent_file.name)
    if agent_file.name == "agent.safetensors":
        with (stage / "evolution.csv").open() as handle:
            row = list(csv.DictReader(handle))[-1]
    elif match:
        with (stage / "evolution.csv").open() as handle:
            row = next(r for r in csv.DictReader(handle) if int(r["interactions"]) == int(match.group(1)))
    else:
        raise ValueError(f"{agent_file}: neither agent.safetensors nor agents/step-N.safetensors of {stage}")
    settings = json.loads((stage / "evolution.json").read_text())["config"]
    return {
        "generation": int(row["generation"]),
        "interactions": int(row["interactions"]),
        "wall_seconds": float(row["elapsed_s"]),
        "settings": settings,
        "previous": previous,
    }


def start_agent(stage: Path) -> Path:
    """The agent file the stage in ``stage`` started from (its ``evolution.json``)."""
    return Path(json.loads((stage / "evolution.json").read_text())["config"]["agent"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agent", type=Path, help="the last stage's agent file")
    parser.add_argument("stages", type=Path, nargs="+", help="the stages' run directories, oldest first")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    handed_on = [start_agent(stage) for stage in args.stages[1:]] + [args.agent]
    previous = None
    for stage, agent_file in zip(args.stages, handed_on, strict=True):
        if agent_file.resolve().parent not in (stage.resolve(), (stage / "agents").resolve()):
            raise ValueError(f"{agent_file} is not an agent of the stage {stage}")
        previous = stage_record(stage, agent_file, previous)
    agent = load_agent(args.agent)
    agent.metadata["evolution"] = previous
    agent.save(args.out)
    total = sum(stage["interactions"] for stage in evolution_stages(agent.metadata))
    print(f"wrote {args.out}: {len(args.stages)} stages, {total:,} interactions")


if __name__ == "__main__":
    main()
