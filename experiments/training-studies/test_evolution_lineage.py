"""Checks of evolution_lineage.py (run from the repository root: pytest experiments/training-studies)."""

from __future__ import annotations

import torch

from asvdock.agents.files import load_agent
from asvdock.rl.evolution import (
    EvolutionConfig,
    evolve,
)


def test_the_lineage_script_rebuilds_the_chain_that_evolve_records(tmp_path):
    import subprocess
    import sys

    first = evolve(
        EvolutionConfig(agent="LP1-eta", generations=2, population=4, layers=(2,), episodes=2), tmp_path / "a"
    )
    second = evolve(
        EvolutionConfig(agent=str(first), generations=1, population=4, layers=(2,), episodes=2), tmp_path / "b"
    )
    out = tmp_path / "lineage.safetensors"
    script = [
        "experiments/training-studies/evolution_lineage.py",
        str(second),
        str(tmp_path / "a"),
        str(tmp_path / "b"),
    ]
    subprocess.run([sys.executable, *script, "--out", str(out)], check=True, capture_output=True)
    rebuilt, recorded = load_agent(out), load_agent(second)
    assert rebuilt.metadata["evolution"] == recorded.metadata["evolution"]
    assert rebuilt.metadata["evolution"]["previous"]["generation"] == 2
    assert torch.equal(rebuilt.actor[4].weight, recorded.actor[4].weight)
