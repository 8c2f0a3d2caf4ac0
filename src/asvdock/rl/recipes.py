"""Recipes: the chain of stages that reproduces a shipped agent from scratch (``asvdock reproduce``).

A recipe is a TOML file named after the agent it reproduces (``recipes/LP4-thesis-v1.toml`` in the
repository)::

    agent = "LP4-thesis-v1"
    description = "..."

    [[stage]]
    kind = "recipe"           # another shipped agent's recipe, run as one stage
    [stage.config]
    agent = "LP2-eta-thesis-v1"
    # stages = 2              # only its first two stages (a start the two lineages share)

    [[stage]]
    kind = "train"            # a training run: [stage.config] holds TrainConfig fields
    [stage.config]
    phase = "LP4"
    steps = 3000000
    init_from = "previous"

    [[stage]]
    kind = "evolve"           # CMA-ES fine-tuning: [stage.config] holds EvolutionConfig fields
    [stage.config]
    agent = "previous"

``previous`` (a train stage's ``init_from``, an evolve stage's ``agent``) names what the stage before
made: for a train stage after a training run (or after a recipe stage whose last stage trained) that
run's directory, so that actor, critic and normalisation carry over as ``init_from = "runs/NAME"``
does; its agent file otherwise. ``previous-agent`` names the stage before's agent file in any case
(``init_from = "agent.safetensors"``: actor and observation statistics, a fresh critic). A recipe stage
names a shipped agent by its versioned name; its recipe is looked for in the same folder, and a chain of
recipe stages that comes back to a recipe it is already in is refused. Relative paths in a stage's
config (a phase or harbour file, a harbour set's folder (``harbours``), ``phase_overrides.start.replay_file``, an
evolve stage's ``replay_file``, an ``init_from`` or ``agent`` file) are read from the recipe file's folder.

:func:`reproduce` runs the stages into ``OUT/1-recipe``, ``OUT/2-train``, ``OUT/3-evolve`` ... (a recipe
stage's own stages inside its folder). A stopped reproduction is continued by the same call: a
finished stage is kept, an unfinished training run resumes from its last complete checkpoint
(``asvdock train --resume``), an unfinished evolution restarts (it loses at most that stage: an
evolution writes each generation's mean but not the CMA-ES state, its step size and covariance, that
would continue the same search). The final agent is ``OUT/agent.safetensors``; ``OUT/reproduce.json``
records each stage's interactions and wall-clock.
"""

from __future__ import annotations

import json
import shutil
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from asvdock.agents.files import RUN_AGENT, evolution_stages, load_agent
from asvdock.agents.registry import RegistryError, manifest
from asvdock.evaluation.starts import read_starts_file
from asvdock.rl.config import TrainConfig, config_phase
from asvdock.rl.evolution import EvolutionConfig, evolve
from asvdock.rl.runner import resume, train
from asvdock.sim.phase import load_phase
from asvdock.util.config import ConfigError, refuse_unknown_keys
from asvdock.util.files import write_text_atomically
from asvdock.util.provenance import PACKAGE_DIR


@dataclass(frozen=True)
class RecipeStageConfig:
    """``[stage.config]`` of a ``recipe`` stage."""

    agent: str
    """Versioned name of the shipped agent whose recipe runs as this stage."""
    stages: int | None = None
    """Run only that recipe's first N stages (a start of its lineage this one shares); None: all of them."""


KINDS = {"train": TrainConfig, "evolve": EvolutionConfig, "recipe": RecipeStageConfig}
PREVIOUS = "previous"
"""A stage's ``init_from`` (train) or ``agent`` (evolve): what the stage before made (see module doc)."""
PREVIOUS_AGENT = "previous-agent"
"""A stage's ``init_from`` (train) or ``agent`` (evolve): the stage before's agent file."""
RECIPES_FOLDER = "recipes"
STATE_FILE = "reproduce.json"
PATH_SUFFIXES = (".toml", ".csv", ".safetensors")


@dataclass(frozen=True)
class Stage:
    kind: str
    config: dict[str, Any]


@dataclass(frozen=True)
class Recipe:
    agent: str
    """The versioned name of the agent the recipe reproduces."""
    description: str
    stages: tuple[Stage, ...]
    source: Path


def load_recipe(path: str | Path) -> Recipe:
    """Read and check a recipe: known keys (with the closest name on a typo), stage kinds, config fields;
    relative paths in the stages' configs are taken from the recipe's folder."""
    path = Path(path)
    try:
        table = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ConfigError(f"{path}: not a readable recipe: {error}") from error
    refuse_unknown_keys(table, {"agent", "description", "stage"}, f"{path}")
    if not isinstance(table.get("agent"), str) or not table.get("stage"):
        raise ConfigError(f"{path}: a recipe needs 'agent' (a versioned name) and at least one [[stage]]")
    stages = []
    for number, row in enumerate(table["stage"], start=1):
        where = f"{path}: stage {number}"
        refuse_unknown_keys(row, {"kind", "config"}, where)
        kind = row.get("kind")
        if kind not in KINDS:
            raise ConfigError(f"{where}.kind: '{kind}' is not one of {', '.join(KINDS)}")
        config = dict(row.get("config", {}))
        refuse_unknown_keys(config, {f.name for f in fields(KINDS[kind])}, f"{where}.config")
        if kind == "recipe":
            _check_recipe_stage(config, where)
        elif number == 1 and any(config.get(key) in (PREVIOUS, PREVIOUS_AGENT) for key in ("init_from", "agent")):
            raise ConfigError(f"{where}: the first stage has no previous stage to start from")
        stages.append(Stage(kind, _with_paths_from(path.resolve().parent, kind, config)))
    return Recipe(table["agent"], str(table.get("description", "")), tuple(stages), path)


def _check_recipe_stage(config: dict[str, Any], where: str) -> None:
    name, count = config.get("agent"), config.get("stages")
    if not isinstance(name, str):
        raise ConfigError(f"{where}.config.agent: the versioned name of a shipped agent, got {name!r}")
    if name not in manifest().agents:
        target = manifest().aliases.get(name)
        hint = f"; write its versioned name '{target}'" if target else ""
        raise ConfigError(f"{where}.config.agent: '{name}' is not a shipped agent's versioned name{hint}")
    if count is not None and (not isinstance(count, int) or isinstance(count, bool) or count < 1):
        raise ConfigError(f"{where}.config.stages: a positive number of that recipe's stages, got {count!r}")


def _with_paths_from(folder: Path, kind: str, config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with its relative file paths made absolute from ``folder`` (the recipe's)."""
    config = dict(config)
    names = {
        "train": ("phase", "harbour", "harbours", "init_from"),
        "evolve": ("agent", "phase", "replay_file", "harbours"),
    }.get(kind, ())
    for name in names:
        value = config.get(name)
        always = name in ("replay_file", "harbours")  # always a file or folder, never a bundled name
        if isinstance(value, str) and (always or "/" in value or value.endswith(PATH_SUFFIXES)):
            config[name] = str((folder / value).resolve())  # an absolute path stays as it is
    overrides = config.get("phase_overrides")
    start = overrides.get("start") if isinstance(overrides, dict) else None
    if isinstance(start, dict) and isinstance(start.get("replay_file"), str):
        start = {**start, "replay_file": str((folder / start["replay_file"]).resolve())}
        config["phase_overrides"] = {**config["phase_overrides"], "start": start}
    return config


def find_recipe(name: str, folder: str | Path | None = None) -> Path:
    """The recipe of a shipped agent (versioned name or alias): ``FOLDER/<versioned name>.toml``, looked for
    in ``folder``, else ``./recipes`` and the ``recipes`` folder of the asvdock checkout."""
    try:
        versioned = manifest().resolve(name).name
    except RegistryError as error:
        raise ConfigError(str(error)) from error
    places = [Path(folder)] if folder else [Path(RECIPES_FOLDER), PACKAGE_DIR.parents[1] / RECIPES_FOLDER]
    for place in places:
        if (place / f"{versioned}.toml").is_file():
            return place / f"{versioned}.toml"
    raise ConfigError(f"no recipe for {versioned} in {', '.join(map(str, places))} (recipes/ of the repository)")


def _sub_recipe(recipe: Recipe, stage: Stage) -> Recipe:
    """The recipe a ``recipe`` stage runs (cut to its first ``stages``), from the folder of ``recipe``."""
    sub = load_recipe(find_recipe(stage.config["agent"], recipe.source.parent))
    count = stage.config.get("stages")
    if count is not None and count > len(sub.stages):
        raise ConfigError(f"{recipe.source}: stages = {count}, but {sub.source} has {len(sub.stages)}")
    return replace(sub, stages=sub.stages[:count])


def chain(recipe: Recipe, _within: tuple[str, ...] = ()) -> tuple[Stage, ...]:
    """The train and evolve stages that ``recipe`` runs, in order, its recipe stages expanded; a
    :class:`ConfigError` for a recipe stage that leads back to a recipe it is part of."""
    if recipe.agent in _within:
        raise ConfigError(f"recipe stages form a cycle: {' -> '.join((*_within, recipe.agent))}")
    stages: list[Stage] = []
    for stage in recipe.stages:
        if stage.kind == "recipe":
            stages += chain(_sub_recipe(recipe, stage), (*_within, recipe.agent))
        else:
            stages.append(stage)
    return tuple(stages)


def check_recipe(recipe: Recipe) -> tuple[Stage, ...]:
    """:func:`chain`, with every stage's config validated and its phase and start files read (so that a
    typo fails before the first stage trains); a :class:`ConfigError` names the first problem."""
    stages = chain(recipe)
    for stage in stages:
        config = _stage_config(stage, Path(PREVIOUS), None)
        try:
            config.validate()
            if isinstance(config, TrainConfig):
                config_phase(config)
            else:
                if config.phase:
                    load_phase(config.phase)
                if config.replay_file:
                    read_starts_file(config.replay_file, failed_only=True, role="replay_file")
        except (ValueError, FileNotFoundError) as error:  # ConfigError is a ValueError
            raise ConfigError(f"{recipe.source}: a {stage.kind} stage: {error}") from error
    return stages


def _stage_config(stage: Stage, previous: Path | None, previous_run: Path | None) -> TrainConfig | EvolutionConfig:
    """The stage's config, ``previous`` / ``previous-agent`` replaced by the stage before's agent file or
    (``previous`` of a train stage, where the stage before trained) its run directory ``previous_run``."""
    config = dict(stage.config)
    key = "init_from" if stage.kind == "train" else "agent"
    if config.get(key) == PREVIOUS:
        config[key] = str(previous_run if stage.kind == "train" and previous_run else previous)
    elif config.get(key) == PREVIOUS_AGENT:
        config[key] = str(previous)
    if stage.kind == "evolve":
        for name in ("layers", "current"):
            if isinstance(config.get(name), list):
                config[name] = tuple(config[name])
        return EvolutionConfig(**config)
    return TrainConfig(**config)


def _finished(config: TrainConfig | EvolutionConfig, folder: Path) -> bool:
    """Whether the stage in ``folder`` is done. An evolution writes its agent file every generation, so
    it is done only when it has reached its last generation."""
    if not (folder / RUN_AGENT).exists():
        return False
    if isinstance(config, TrainConfig):
        return True
    if not (folder / "evolution.json").exists():
        return False
    record = json.loads((folder / "evolution.json").read_text())
    return record["generation"] >= config.generations


def _agent_cost(agent_file: Path) -> tuple[int, float]:
    """Interactions and wall-clock [s] that one stage's agent records (its own, not its parent's)."""
    metadata = load_agent(agent_file).metadata
    stages = evolution_stages(metadata)
    if stages:
        return int(stages[0]["interactions"]), float(stages[0].get("wall_seconds") or 0.0)
    return int(metadata["trained_steps"]), float(metadata.get("wall_seconds") or 0.0)


def reproduce(recipe: Recipe, out: str | Path, say: Callable[[str], None] = print, progress: bool = True) -> Path:
    """Run (or continue) the recipe's stages into ``out``; returns the final agent file (see module doc)."""
    check_recipe(recipe)  # every stage, those of recipe stages included, is checked before the first runs
    return _run(recipe, Path(out), say, progress)[0]


def _run(
    recipe: Recipe, out: Path, say: Callable[[str], None], progress: bool
) -> tuple[Path, Path | None, dict[str, Any]]:
    """Run ``recipe`` into ``out``: its final agent file, the run directory of its last stage (None where
    that stage did not train) and what ``reproduce.json`` records."""
    out.mkdir(parents=True, exist_ok=True)
    previous: Path | None = None
    previous_run: Path | None = None
    record: dict[str, Any] = {"recipe": str(recipe.source), "agent": recipe.agent, "stages": []}
    began = time.perf_counter()
    for number, stage in enumerate(recipe.stages, start=1):
        folder = out / f"{number}-{stage.kind}"
        label = f"{recipe.agent} stage {number}/{len(recipe.stages)} ({stage.kind})"
        if stage.kind == "recipe":
            say(f"{label}: the recipe of {stage.config['agent']} into {folder}")
            agent_file, run, inner = _run(_sub_recipe(recipe, stage), folder, say, progress)
            interactions, wall = inner["interactions"], inner["wall_seconds"]
        else:
            config = _stage_config(stage, previous, previous_run)
            agent_file, run = folder / RUN_AGENT, (folder if stage.kind == "train" else None)
            if _finished(config, folder):
                say(f"{label}: done before, {agent_file}")
            elif isinstance(config, TrainConfig):
                say(f"{label}: into {folder}")
                continuing = (folder / "config.json").exists()
                agent_file = resume(folder, progress=progress) if continuing else train(config, folder, progress)
            else:
                say(f"{label}: into {folder}")
                if folder.exists():
                    shutil.rmtree(folder)  # an unfinished search restarts
                agent_file = _evolved(config, folder)
            interactions, wall = _agent_cost(agent_file)
        record["stages"].append(
            {"kind": stage.kind, "agent": str(agent_file), "interactions": interactions, "wall_seconds": wall}
        )
        total = sum(s["interactions"] for s in record["stages"])
        minutes = sum(s["wall_seconds"] for s in record["stages"]) / 60
        say(f"  {interactions:,} interactions, {wall / 60:.1f} min; so far {total:,} interactions, {minutes:.1f} min")
        previous, previous_run = agent_file, run
    final = out / RUN_AGENT
    shutil.copyfile(previous, final)
    record["interactions"] = sum(s["interactions"] for s in record["stages"])
    record["wall_seconds"] = sum(s["wall_seconds"] for s in record["stages"])
    record["this_call_seconds"] = time.perf_counter() - began
    write_text_atomically(out / STATE_FILE, json.dumps(record, indent=2) + "\n")
    return final, previous_run, record


def _evolved(config: EvolutionConfig, folder: Path) -> Path:
    """Run an evolution stage; its last mean becomes the stage's agent file."""
    last, agent_file = evolve(config, folder), folder / RUN_AGENT
    if last.resolve() != agent_file.resolve():
        shutil.copyfile(last, agent_file)
    return agent_file
