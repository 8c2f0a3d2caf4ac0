"""The progressive methodology of thesis figure 3.10 (the weight transfer itself: :mod:`asvdock.rl.transfer`).

Default chain (``asvdock curriculum``): LP1-eta -> LP2-eta -> LP3 -> LP4 -> LP5. The
thesis combines LP2 and LP3 into LP4 without saying how; here LP4 starts from LP3,
which itself started from LP2-eta, so LP4 inherits both.

Transfer (PPO): each network's first layer maps observation columns and the
action head maps action rows, so both are matched **by name**:

- an observation the source also had keeps its input weights and its normalisation
  statistics; a new one (``h`` for LP5) starts with zero input weights, mean 0 and
  variance 1, so at the moment of transfer it does not change any output;
- an action the source also had keeps its output row, bias and log-std; a new one
  (``f3`` for LP3 -> LP4) starts with a zero row and bias (its mean is mid-range,
  0 kN) and log-std 0; an action the target lacks (``f3`` for LP2 -> LP3) is dropped;
- hidden layers and the value head are copied; a target with wider hidden layers
  (same depth) keeps its fresh initialisation for the new units' incoming weights
  and gets zero weights out of them, so they do not change any output either.

The transferred network's outputs on the shared inputs therefore equal the
source's exactly (tested).

``init_from`` may also name an agent file or a bundled agent (:func:`transfer_from_agent`): an agent
file holds the actor and the observation statistics but no critic, so the actor is transferred as
above and the value network keeps its fresh initialisation (train it first with ``critic_warmup``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from asvdock.rl.config import TrainConfig
from asvdock.rl.runner import train
from asvdock.util.config import ConfigError, read_toml

DEFAULT_CHAIN: tuple[tuple[str, str | None], ...] = (
    ("LP1-eta", None),
    ("LP2-eta", "LP1-eta"),
    ("LP3", "LP2-eta"),
    ("LP4", "LP3"),
    ("LP5", "LP4"),
)
"""(phase, phase whose final weights start it)."""


def run_curriculum(
    out: str | Path,
    base: TrainConfig,
    steps: dict[str, int],
    chain: tuple[tuple[str, str | None], ...] = DEFAULT_CHAIN,
    progress: bool = True,
) -> dict[str, Path]:
    """Train every phase of ``chain`` into ``out/<phase>``, each from its source's final weights.

    A phase whose agent file exists is skipped, and one with a run directory but no
    agent is resumed, so an interrupted curriculum continues where it stopped.
    """
    from asvdock.rl.runner import resume

    out = Path(out)
    agents = {}
    for phase, source in chain:
        run_dir = out / phase
        if (run_dir / "agent.safetensors").exists():
            agents[phase] = run_dir / "agent.safetensors"
            continue
        if (run_dir / "config.json").exists():
            agents[phase] = resume(run_dir, progress=progress)
            continue
        config = replace(
            base, phase=phase, steps=steps.get(phase, base.steps), init_from=str(out / source) if source else None
        )
        agents[phase] = train(config, run_dir, progress=progress)
    return agents


def load_curriculum_config(
    path: str | Path,
) -> tuple[dict[str, int], tuple[tuple[str, str | None], ...], dict[str, Any]]:
    """``[steps]`` per phase, an optional ``chain = [["LP1-eta", ""], ["LP2-eta", "LP1-eta"], ...]`` and
    an optional ``[hyperparameters]`` table (SB3 keywords over the preset's, for every phase)."""
    table = read_toml(path)
    unknown = set(table) - {"steps", "chain", "hyperparameters"}
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {sorted(unknown)}; known: chain, hyperparameters, steps")
    steps = {str(k): int(v) for k, v in table.get("steps", {}).items()}
    chain = tuple((str(p), str(s) or None) for p, s in table.get("chain", DEFAULT_CHAIN))
    return steps, chain, dict(table.get("hyperparameters", {}))
