"""Recipes: the chain of stages that reproduces a shipped agent from scratch (``asvdock reproduce``).

A recipe is a TOML file named after the agent it reproduces (``recipes/LP1-eta-thesis-v1.toml`` in the
repository)::

    agent = "LP1-eta-thesis-v1"
    description = "..."

    [[stage]]
    kind = "train"            # a training run: [stage.config] holds TrainConfig fields
    [stage.config]
    phase = "LP1-eta"
    steps = 1000000

    [[stage]]
    kind = "evolve"           # CMA-ES fine-tuning: [stage.config] holds EvolutionConfig fields
    [stage.config]
    agent = "previous"        # the agent the stage before wrote (also for a train stage's init_from)

:func:`reproduce` runs the stages into ``OUT/1-train``, ``OUT/2-evolve`` ... . A stopped reproduction is
continued by the same call: a finished stage (its agent file written) is kept, an unfinished training run
resumes from its last complete checkpoint (``asvdock train --resume``), an unfinished evolution restarts
(it loses at most that stage). The final agent is ``OUT/agent.safetensors``; ``OUT/reproduce.json``
records each stage's interactions and wall-clock.
"""

from __future__ import annotations

import json
import shutil
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, fields
from difflib import get_close_matches
from pathlib import Path
from typing import Any

from asvdock.agents.files import RUN_AGENT, evolution_stages, load_agent
from asvdock.agents.registry import RegistryError, manifest
from asvdock.rl.config import TrainConfig
from asvdock.rl.evolution import EvolutionConfig, evolve
from asvdock.rl.runner import resume, train
from asvdock.util.config import ConfigError
from asvdock.util.provenance import PACKAGE_DIR, write_text_atomically

KINDS = {"train": TrainConfig, "evolve": EvolutionConfig}
PREVIOUS = "previous"
"""A stage's ``init_from`` (train) or ``agent`` (evolve) that names the agent of the stage before it."""
RECIPES_FOLDER = "recipes"
STATE_FILE = "reproduce.json"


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
    """Read and check a recipe: known keys (with the closest name on a typo), stage kinds, config fields."""
    path = Path(path)
    try:
        table = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ConfigError(f"{path}: not a readable recipe: {error}") from error
    _refuse_unknown(table, {"agent", "description", "stage"}, f"{path}")
    if not isinstance(table.get("agent"), str) or not table.get("stage"):
        raise ConfigError(f"{path}: a recipe needs 'agent' (a versioned name) and at least one [[stage]]")
    stages = []
    for number, row in enumerate(table["stage"], start=1):
        where = f"{path}: stage {number}"
        _refuse_unknown(row, {"kind", "config"}, where)
        kind = row.get("kind")
        if kind not in KINDS:
            raise ConfigError(f"{where}.kind: '{kind}' is not one of {', '.join(KINDS)}")
        config = dict(row.get("config", {}))
        _refuse_unknown(config, {f.name for f in fields(KINDS[kind])}, f"{where}.config")
        if number == 1 and PREVIOUS in (config.get("init_from"), config.get("agent")):
            raise ConfigError(f"{where}: the first stage has no previous stage to start from")
        stages.append(Stage(kind, config))
    return Recipe(table["agent"], str(table.get("description", "")), tuple(stages), path)


def _refuse_unknown(table: dict[str, Any], known: set[str], where: str) -> None:
    for key in table:
        if key not in known:
            close = get_close_matches(key, sorted(known), n=1)
            raise ConfigError(f"{where}: unknown key '{key}'" + (f"; did you mean '{close[0]}'?" if close else ""))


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


def _stage_config(stage: Stage, previous: Path | None) -> TrainConfig | EvolutionConfig:
    config = dict(stage.config)
    key = "init_from" if stage.kind == "train" else "agent"
    if config.get(key) == PREVIOUS:
        config[key] = str(previous)
    if stage.kind == "evolve":
        for name in ("layers", "current"):
            if isinstance(config.get(name), list):
                config[name] = tuple(config[name])
        return EvolutionConfig(**config)
    return TrainConfig(**config)


def _agent_cost(agent_file: Path) -> tuple[int, float]:
    """Interactions and wall-clock [s] that one stage's agent records (its own, not its parent's)."""
    metadata = load_agent(agent_file).metadata
    stages = evolution_stages(metadata)
    if stages:
        return int(stages[0]["interactions"]), float(stages[0].get("wall_seconds") or 0.0)
    return int(metadata["trained_steps"]), float(metadata.get("wall_seconds") or 0.0)


def reproduce(recipe: Recipe, out: str | Path, say: Callable[[str], None] = print, progress: bool = True) -> Path:
    """Run (or continue) the recipe's stages into ``out``; returns the final agent file (see module doc)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for stage in recipe.stages:  # every stage is checked before the first runs
        _stage_config(stage, Path(PREVIOUS)).validate()
    previous: Path | None = None
    record = {"recipe": str(recipe.source), "agent": recipe.agent, "stages": []}
    began = time.perf_counter()
    for number, stage in enumerate(recipe.stages, start=1):
        folder = out / f"{number}-{stage.kind}"
        agent_file = folder / RUN_AGENT
        if agent_file.exists():
            say(f"stage {number}/{len(recipe.stages)} ({stage.kind}): done before, {agent_file}")
        else:
            say(f"stage {number}/{len(recipe.stages)} ({stage.kind}): into {folder}")
            config = _stage_config(stage, previous)
            if stage.kind == "train":
                continuing = (folder / "config.json").exists()
                agent_file = resume(folder, progress=progress) if continuing else train(config, folder, progress)
            else:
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
        previous = agent_file
    final = out / RUN_AGENT
    shutil.copyfile(previous, final)
    record["interactions"] = sum(s["interactions"] for s in record["stages"])
    record["wall_seconds"] = sum(s["wall_seconds"] for s in record["stages"])
    record["this_call_seconds"] = time.perf_counter() - began
    write_text_atomically(out / STATE_FILE, json.dumps(record, indent=2) + "\n")
    return final


def _evolved(config: EvolutionConfig, folder: Path) -> Path:
    """Run an evolution stage; its last mean becomes the stage's agent file."""
    last, agent_file = evolve(config, folder), folder / RUN_AGENT
    if last.resolve() != agent_file.resolve():
        shutil.copyfile(last, agent_file)
    return agent_file
