"""Evolution of a trained agent: fine-tune its actor by direct policy search (CMA-ES) on deterministic episodes.

PPO improves the *sampled* policy's discounted return (gamma = 0.99: about 100 s ahead); the issue's
targets judge the *deterministic* policy, the clipped mean, over whole 1200 s episodes. The bundled
agents' action noise is small (LP3: standard deviations 0.03-0.07) and their means lie beyond the
action clip at most thrust steps, where a sample changes nothing that is applied: PPO's gradient
barely moves their rare contacts and speed violations (experiments/training-studies/configs/README.md). CMA-ES
(``cma``, Hansen's pycma; separable for thousands of weights) instead perturbs the actor's weights,
runs every candidate on the same batched deterministic episodes and moves towards those that score
better. Nothing of it is written by hand here but the score and the bookkeeping of a run.

A run directory holds ``evolution.json`` (the resolved settings, versions and commit, the generation
reached), ``evolution.csv`` (one row per generation: the mean's score and rates on that generation's
starts, the population's best score, the step size, the interactions simulated so far) and the mean of
every generation as an agent file named by those interactions, ``agents/step-N.safetensors``, as a
training run with ``keep_agents`` keeps them (``agent.safetensors`` is the last). ``asvdock progress``
evaluates them on validation starts, where one is picked.

With a harbour set (``harbours``: the folder of ``asvdock harbour generate``), each generation's episodes are
spread over its harbours, a harbour drawn per episode and the same for every candidate; evolution.json
records the set's folder and files.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from asvdock.agents.files import Agent, load_agent
from asvdock.envs.common import build_simulator
from asvdock.evaluation.metrics import summarise
from asvdock.evaluation.rollout import evaluate
from asvdock.evaluation.starts import read_starts_file
from asvdock.model.harbour import load_harbour
from asvdock.model.harbour_family import read_harbour_set
from asvdock.sim.phase import Phase, load_phase
from asvdock.util.files import write_text_atomically
from asvdock.util.provenance import environment_versions, git_commit

EVOLUTION_COLUMNS = (
    "generation",
    "interactions",
    "score",
    "success_rate",
    "contact_rate",
    "violation_rate",
    "mean_return",
    "best_candidate_score",
    "sigma",
    "elapsed_s",
)


@dataclass(frozen=True)
class EvolutionConfig:
    """Settings of a CMA-ES search on an agent's actor weights."""

    agent: str
    """Bundled agent name or agent file to start from (its actor is the search's first mean)."""
    phase: str | None = None
    """Phase to score on (default: the agent's evaluation phase)."""
    generations: int = 40
    population: int = 16
    """Candidates per generation (pycma's ``popsize``; at least 4)."""
    sigma: float = 0.01
    """Initial step size, in units of the actor's weights."""
    layers: tuple[int, ...] = (0, 1, 2)
    """Which of the actor's linear layers to search (0 = the input layer); the others stay fixed."""
    episodes: int = 512
    """Fresh random starts of the phase per generation (seed ``seed * 100003 + generation``), the same for
    every candidate of that generation."""
    replay_file: str | None = None
    """An evaluation's metrics.csv (or failed-starts file): its failed episodes' starts and targets are
    replayed besides the random ones."""
    replay_episodes: int = 128
    """Replayed rows per generation, drawn afresh from the file's failed rows each generation."""
    return_weight: float = 1e-4
    """Weight of the mean episode return in the score. Not only a tie-breaker: with returns in the thousands,
    16 points of mean return weigh as much as one of 640 episodes' success."""
    error_weight: float = 0.0
    """Weight per metre of the mean final position error, each capped at 1 m, subtracted from the score
    (the rates and the thesis's return hardly see where inside the 1 m tolerance a ship rests)."""
    current: tuple[float, float] | None = None
    """Ocean current of every episode: speed [m/s], direction [rad, towards] (default: the phase's own)."""
    current_share: float = 1.0
    """With ``current``: the share of each generation's episodes run under it, spread evenly over its
    fresh and replayed starts; the others run without current (so that a search under a current does
    not unlearn calm water)."""
    harbours: str | None = None
    """A harbour set, the folder of ``asvdock harbour generate`` with its ``index.csv``: each episode in one of
    its harbours, drawn uniformly per episode with the generation's seed (the same for every candidate), at
    the berth the phase's target names (``phase_overrides = {target = {berth = "any"}}`` draws one per
    episode). None: the phase's harbour."""
    phase_overrides: dict[str, Any] | None = None
    """Changes to the phase's tables, as :attr:`asvdock.rl.config.TrainConfig.phase_overrides`
    (``{"target": {"berth": "any"}}``)."""
    seed: int = 0

    def validate(self) -> None:
        """Raise ValueError for settings the search cannot run with."""
        if self.current is not None and not (len(self.current) == 2 and np.all(np.isfinite(self.current))):
            raise ValueError(f"current: (speed [m/s], direction [rad]), got {self.current}")
        if self.current is not None and self.current[0] < 0:
            raise ValueError(f"current: the speed must be zero or positive [m/s], got {self.current[0]}")
        if not 0.0 <= self.current_share <= 1.0:
            raise ValueError(f"current_share: a share in [0, 1] of the episodes, got {self.current_share}")
        if self.current_share < 1.0 and self.current is None:
            raise ValueError("current_share: the share of the episodes under --current, which is not given")
        if self.generations < 1 or self.population < 4:
            raise ValueError(f"need generations >= 1 and population >= 4, got {self.generations}, {self.population}")
        if not self.sigma > 0:
            raise ValueError(f"sigma must be positive, got {self.sigma}")
        if self.episodes < 1 and not self.replay_file:
            raise ValueError("episodes must be at least 1 (or give a replay_file)")
        if not self.layers or len(set(self.layers)) != len(self.layers):
            raise ValueError(f"layers: distinct indices of the actor's linear layers, got {self.layers}")
        if self.harbours is not None and self.replay_file:
            raise ValueError("replay_file: its starts name no harbour; not with harbours")
        if self.harbours is not None and self.episodes < 1:
            raise ValueError("harbours: episodes must be at least 1 (the starts drawn over the set)")


@dataclass
class GenerationResult:
    """The scores of one generation (the mean's on that generation's starts)."""

    generation: int
    interactions: int
    """Vessel-steps simulated by the search so far, every candidate's episodes included."""
    score: float
    summary: dict[str, Any]
    mean_return: float
    best_candidate_score: float
    sigma: float
    elapsed_s: float

    def row(self) -> dict[str, float]:
        s = self.summary
        return {
            "generation": self.generation,
            "interactions": self.interactions,
            "score": self.score,
            "success_rate": s["success_rate"],
            "contact_rate": s["contact_rate"],
            "violation_rate": s["violation_rate"],
            "mean_return": self.mean_return,
            "best_candidate_score": self.best_candidate_score,
            "sigma": self.sigma,
            "elapsed_s": self.elapsed_s,
        }


def searched_parameters(actor: nn.Sequential, layers: tuple[int, ...]) -> list[nn.Parameter]:
    """The weights and biases of the chosen linear layers of ``actor`` (0 = the first linear layer)."""
    linear = [module for module in actor if isinstance(module, nn.Linear)]
    if any(not 0 <= index < len(linear) for index in layers):
        raise ValueError(f"layers {list(layers)}: the actor has linear layers 0-{len(linear) - 1}")
    return [p for index in sorted(layers) for p in (linear[index].weight, linear[index].bias)]


def get_vector(parameters: list[nn.Parameter]) -> np.ndarray:
    return torch.nn.utils.parameters_to_vector(parameters).detach().double().numpy()


def set_vector(parameters: list[nn.Parameter], vector: np.ndarray) -> None:
    with torch.no_grad():
        torch.nn.utils.vector_to_parameters(torch.as_tensor(vector, dtype=torch.float32), parameters)


@dataclass(frozen=True)
class Score:
    """How one agent did on one generation's starts."""

    value: float
    """Success rate less the contact and violation rates, plus ``return_weight`` times the mean return,
    less ``error_weight`` times the mean capped final position error (higher is better)."""
    summary: dict[str, Any]
    mean_return: float
    interactions: int
    """Vessel-steps simulated."""


def score(records: list[dict[str, Any]], return_weight: float, error_weight: float = 0.0) -> Score:
    """The :class:`Score` of episode records."""
    summary = summarise(records)
    mean_return = float(np.mean([r["return"] for r in records]))
    mean_error = float(np.mean([min(r["final_position_error_m"], 1.0) for r in records]))
    value = summary["success_rate"] - summary["contact_rate"] - summary["violation_rate"]
    value += return_weight * mean_return - error_weight * mean_error
    return Score(float(value), summary, mean_return, int(sum(r["steps"] for r in records)))


class Scorer:
    """Runs an agent on one generation's starts, fresh random ones and a draw of replayed failed ones, all
    in one batch."""

    def __init__(self, config: EvolutionConfig, phase: str) -> None:
        self.config = config
        self.phase: str | Phase = phase
        self.replay = (
            read_starts_file(config.replay_file, failed_only=True, role="replay_file") if config.replay_file else None
        )
        self.harbours = None
        """The harbours of the set, in its index's order (None without one)."""
        if config.harbours is not None or config.phase_overrides:
            self.phase = load_phase(phase, overrides=config.phase_overrides or None)
        if config.harbours is not None:
            folder = Path(config.harbours)
            self.harbours = [load_harbour(folder / row["file"]) for row in read_harbour_set(folder)]
        phase_obj = self.phase if isinstance(self.phase, Phase) else load_phase(phase)
        self.sampler = build_simulator(phase_obj, max(config.episodes, 1), self.harbours, config.current, None)

    def generation_starts(self, generation: int) -> tuple[np.ndarray, ...]:
        """The start states ``(E, 6)`` and targets ``(E, 3)`` of ``generation``: ``episodes`` drawn from the
        phase with seed ``seed * 100003 + generation``, then the replayed rows drawn with the same seed. With a
        harbour set, also each start's harbour and berth index ``(E, 2)`` (drawn first, with the same seed)."""
        rng = np.random.default_rng(self.config.seed * 100_003 + generation)
        starts, targets = np.empty((0, 6)), np.empty((0, 3))
        if self.harbours is not None:
            harbour_index, berth_index = self.sampler.places(rng, self.config.episodes)
            drawn = self.sampler.sample_starts(rng, self.config.episodes, harbours=harbour_index, berths=berth_index)
            return np.hstack(drawn[:2]), drawn[2], np.stack([harbour_index, berth_index], axis=1)
        if self.config.episodes > 0:
            eta, nu_r, targets = self.sampler.sample_starts(rng, self.config.episodes)[:3]
            starts = np.hstack([eta, nu_r])
        if self.replay is not None:
            replay_starts, replay_targets = self.replay
            rows = rng.choice(
                len(replay_starts), size=min(self.config.replay_episodes, len(replay_starts)), replace=False
            )
            starts, targets = np.vstack([starts, replay_starts[rows]]), np.vstack([targets, replay_targets[rows]])
        return starts, targets

    def __call__(
        self, agent: Agent, starts: np.ndarray, targets: np.ndarray, places: np.ndarray | None = None
    ) -> Score:
        """The :class:`Score` of ``agent`` on the starts, targets and (with a harbour set) places of
        :meth:`generation_starts`."""
        under_current = current_episodes(len(starts), self.config.current_share if self.config.current else 0.0)
        records = []
        for chosen, current in ((~under_current, None), (under_current, self.config.current)):
            if chosen.any():
                options: dict[str, Any] = {"starts": starts[chosen], "targets": targets[chosen]}
                options["chunk_size"] = int(chosen.sum())
                if self.harbours is not None:
                    options |= {"harbour": self.harbours, "places": places[chosen]}
                records += evaluate(agent, self.phase, current=current, **options).records
        return score(records, self.config.return_weight, self.config.error_weight)


def current_episodes(episodes: int, share: float) -> np.ndarray:
    """``(episodes,)``: True for the episodes run under the current, ``share`` of them spread evenly."""
    index = np.arange(episodes)
    return np.floor((index + 1) * share) > np.floor(index * share)


def evolve(
    config: EvolutionConfig, out: str | Path, progress: Callable[[GenerationResult], None] | None = None
) -> Path:
    """Run the CMA-ES search of ``config`` into the directory ``out``; returns the last mean's agent file.

    Each generation writes its mean as ``agents/step-N.safetensors`` (N its interactions so far) and a row
    of ``evolution.csv`` before the next starts, so a stopped search loses at most one generation (continue
    it from its last agent file).
    ``progress`` is called with each generation's result.
    """
    import cma

    config.validate()
    out = Path(out)
    if (out / "evolution.json").exists():
        raise FileExistsError(f"{out} already holds an evolution run; choose another --out")
    agent = load_agent(config.agent)
    phase = config.phase or agent.evaluation_phase
    parameters = searched_parameters(agent.actor, config.layers)
    start = get_vector(parameters)
    scorer = Scorer(config, phase)
    (out / "agents").mkdir(parents=True, exist_ok=True)
    record = {"config": asdict(config), "phase": phase, "dimension": len(start), "generation": 0}
    if config.harbours is not None:
        rows = read_harbour_set(config.harbours)
        families = {name: sum(r["family"] == name for r in rows) for name in sorted({r["family"] for r in rows})}
        folder = str(Path(config.harbours).resolve())
        record["harbours"] = {"folder": folder, "files": [r["file"] for r in rows], "families": families}
    record |= {"versions": environment_versions(), "commit": git_commit()}
    write_text_atomically(out / "evolution.json", json.dumps(record, indent=2))
    options = {
        "popsize": config.population,
        "seed": config.seed + 1,  # pycma reads seed 0 as "random"
        "CMA_diagonal": len(start) > 1000,
        "verbose": -9,
    }
    strategy = cma.CMAEvolutionStrategy(start, config.sigma, options)
    previous = agent.metadata.get("evolution")  # the start agent's own evolution, if it had one
    began, interactions = time.monotonic(), 0
    with (out / "evolution.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=EVOLUTION_COLUMNS)
        writer.writeheader()
        for generation in range(1, config.generations + 1):
            starts = scorer.generation_starts(generation)
            candidates = strategy.ask()
            scores = []
            for vector in candidates:
                set_vector(parameters, vector)
                scores.append(scorer(agent, *starts))
            strategy.tell(candidates, [-s.value for s in scores])  # pycma minimises
            set_vector(parameters, strategy.mean)
            mean = scorer(agent, *starts)
            interactions += mean.interactions + sum(s.interactions for s in scores)
            result = GenerationResult(
                generation,
                interactions,
                mean.value,
                mean.summary,
                mean.mean_return,
                max(s.value for s in scores),
                float(strategy.sigma),
                time.monotonic() - began,
            )
            agent.metadata["evolution"] = {
                "generation": generation,
                "interactions": interactions,
                "wall_seconds": result.elapsed_s,
                "settings": asdict(config),
                "previous": previous,
            }
            agent.save(out / "agents" / f"step-{interactions:012d}.safetensors")
            agent.save(out / "agent.safetensors")
            writer.writerow(result.row())
            handle.flush()
            record["generation"] = generation
            write_text_atomically(out / "evolution.json", json.dumps(record, indent=2))
            if progress is not None:
                progress(result)
    return out / "agent.safetensors"
