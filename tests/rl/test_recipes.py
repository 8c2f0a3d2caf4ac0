"""Recipes: reading them, the shipped ones against the agents they reproduce, recipe stages and relative
paths, and reproducing an agent through a train and an evolve stage, resumably."""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import asdict, fields
from pathlib import Path

import pytest
from typer.testing import CliRunner

from asvdock.agents.files import evolution_stages, load_agent
from asvdock.agents.registry import manifest
from asvdock.model.harbour_family import read_harbour_set
from asvdock.rl.config import TrainConfig, resolved_settings
from asvdock.rl.evolution import EvolutionConfig
from asvdock.rl.recipes import PREVIOUS, PREVIOUS_AGENT, check_recipe, find_recipe, load_recipe, reproduce
from asvdock.util.config import ConfigError, data_path

REPOSITORY = Path(__file__).resolve().parents[2]
RECIPES = REPOSITORY / "recipes"
SHIPPED = sorted(manifest().agents)
TINY_TRAIN = """
algo = "ppo"
n_envs = 4
checkpoint_every = 256
max_episode_steps = 100
net_arch = { pi = [16, 16], vf = [16, 16] }
hyperparameters = { n_steps = 64, batch_size = 128, n_epochs = 2 }
"""
TINY_RECIPE = f"""
agent = "LP1-eta-thesis-v1"
[[stage]]
kind = "train"
[stage.config]
phase = "LP1-eta"
steps = 512
{TINY_TRAIN}
[[stage]]
kind = "evolve"
[stage.config]
agent = "previous"
generations = 1
population = 4
episodes = 2
layers = [2]
"""


def _recipe_file(folder: Path, agent: str, stages: str) -> Path:
    path = folder / f"{agent}.toml"
    path.write_text(f'agent = "{agent}"\n{stages}')
    return path


def _recipe_stage(agent: str, extra: str = "") -> str:
    return f'[[stage]]\nkind = "recipe"\n[stage.config]\nagent = "{agent}"\n{extra}\n'


# --------------------------------------------------------------------------- the shipped recipes


def test_every_shipped_agent_has_one_recipe_and_every_recipe_names_one():
    paths = sorted(RECIPES.glob("*.toml"))
    assert [path.stem for path in paths] == SHIPPED
    for path in paths:
        recipe = load_recipe(path)
        assert recipe.agent == path.stem
        assert manifest().agents[recipe.agent].recipe == f"recipes/{path.name}"
        assert check_recipe(recipe)  # every stage validates, recipe stages expanded, no cycle
    assert find_recipe("LP1-eta-thesis", RECIPES).name == "LP1-eta-thesis-v1.toml"


def test_the_shipped_recipes_read_their_files_from_recipes_and_keep_to_the_shipped_phases():
    leaving = {path.stem for path in data_path("phases").glob("*.toml")} - {
        *("LP1-a", "LP1-eta", "LP2-a", "LP2-eta", "LP3", "LP4", "LP4-penalty", "LP4-extended", "LP5"),
        *("LP1-a-precise", "LP1-eta-precise", "LP2-a-precise", "LP2-eta-precise", "LP3-precise"),
        *("LP3-near-field", "LP4-precise", "LP4-near-field", "LP4-brake", "LP4-extended-precise"),
        *("LP4-penalty-precise", "LP5-precise", "LP5-near-field", "LP5-brake"),
    }
    for path in sorted(RECIPES.glob("*.toml")):
        for stage in check_recipe(load_recipe(path)):
            phase = stage.config.get("phase")
            assert phase not in leaving, f"{path.name}: {phase} leaves the package; copy it to recipes/phases/"
            start = stage.config.get("phase_overrides", {}).get("start", {})
            files = [stage.config.get("replay_file"), start.get("replay_file")]
            files += [phase] if phase and phase.endswith(".toml") else []
            for file in filter(None, files):
                assert Path(file).is_relative_to(RECIPES) and Path(file).is_file(), f"{path.name}: {file}"


def _without_paths(config: dict) -> dict:
    table = {key: value for key, value in config.items() if key not in ("init_from", "checkpoint_every")}
    start = dict(table.get("phase_overrides", {}).get("start", {}))
    if "replay_file" in start:
        start["replay_file"] = Path(start["replay_file"]).name
        table["phase_overrides"] = {**table["phase_overrides"], "start": start}
    return table


def _interactions(config: TrainConfig) -> int:
    settings = resolved_settings(config)
    rollout = settings["n_envs"] * settings["kwargs"]["n_steps"]
    return math.ceil(config.steps / rollout) * rollout


@pytest.mark.parametrize("agent", SHIPPED)
def test_the_last_training_stage_is_the_run_the_agent_records(agent):
    metadata = load_agent(data_path("agents", f"{agent}.safetensors")).metadata
    train = [stage for stage in check_recipe(load_recipe(RECIPES / f"{agent}.toml")) if stage.kind == "train"][-1]
    names = {f.name for f in fields(TrainConfig)}
    recorded = asdict(TrainConfig(**{key: value for key, value in metadata["config"].items() if key in names}))
    config = TrainConfig(**train.config)
    assert _without_paths(asdict(config)) == _without_paths(recorded)
    # the start: none, a run directory ("previous") or an agent file ("previous-agent"), as recorded; a
    # start recorded as a shipped agent (the thesis curriculum's runs) is that agent's recipe, run before
    start = metadata["config"]["init_from"]
    expected = None if start is None else PREVIOUS_AGENT if start.endswith(".safetensors") else PREVIOUS
    assert train.config.get("init_from") == expected
    if start in manifest().agents:
        own = load_recipe(RECIPES / f"{agent}.toml").stages
        before = own[max(n for n, stage in enumerate(own) if stage.kind == "train") - 1]
        assert (before.kind, before.config) == ("recipe", {"agent": start})
    assert _interactions(config) == metadata["trained_steps"]


@pytest.mark.parametrize("agent", SHIPPED)
def test_the_evolve_stages_are_the_recorded_cma_es_stages(agent):
    """Oldest first; each stage runs until the generation whose mean the recorded stage handed on (the
    mean at a generation does not depend on how many follow), on the phase it scored on."""
    metadata = load_agent(data_path("agents", f"{agent}.safetensors")).metadata
    recorded = list(reversed(evolution_stages(metadata)))
    stages = [stage for stage in check_recipe(load_recipe(RECIPES / f"{agent}.toml")) if stage.kind == "evolve"]
    assert len(stages) == len(recorded)
    defaults = asdict(EvolutionConfig(agent="x"))
    for stage, record in zip(stages, recorded, strict=True):
        config = {**defaults, **stage.config}
        settings = {**defaults, **record["settings"]}
        assert config["agent"] == PREVIOUS
        assert config["phase"] == (settings["phase"] or manifest().agents[agent].judged_on)
        assert config["generations"] == record["generation"] <= settings["generations"]
        if settings.get("harbours"):  # recorded as the folder given then; the recipe keeps its own copy
            assert len(read_harbour_set(config["harbours"])) > 1
            del config["harbours"], settings["harbours"]
        for key in ("agent", "phase", "generations", "replay_file"):
            del config[key], settings[key]
        assert {k: tuple(v) if isinstance(v, list) else v for k, v in config.items()} == {
            k: tuple(v) if isinstance(v, list) else v for k, v in settings.items()
        }


# --------------------------------------------------------------------------- reading recipes


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('agent = "X"\n[[stage]]\nkind = "trian"\n', "kind: 'trian' is not one of train, evolve, recipe"),
        (
            'agent = "X"\n[[stage]]\nkind = "train"\n[stage.config]\nstep = 5\n',
            "unknown key 'step'; did you mean 'steps'",
        ),
        ('agnet = "X"\n', "unknown key 'agnet'; did you mean 'agent'"),
        ('agent = "X"\n', "at least one"),
        ('agent = "X"\n[[stage]]\nkind = "evolve"\n[stage.config]\nagent = "previous"\n', "no previous stage"),
        ('agent = "X"\n[[stage]]\nkind = "train"\n[stage.config]\ninit_from = "previous-agent"\n', "no previous"),
        ('agent = "X"\n' + _recipe_stage("LP4-thesis"), "versioned name 'LP4-thesis-v1'"),
        ('agent = "X"\n' + _recipe_stage("LP4-thesis-v1", "stages = 0"), "stages: a positive number"),
        ('agent = "X"\n' + _recipe_stage("LP4-thesis-v1", "stage = 1"), "unknown key 'stage'; did you mean"),
    ],
)
def test_a_bad_recipe_is_refused_naming_the_key(tmp_path, text, message):
    path = tmp_path / "recipe.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_recipe(path)


def test_relative_paths_are_read_from_the_recipe_folder_not_the_working_directory(tmp_path, monkeypatch):
    folder = tmp_path / "recipes"
    (folder / "phases").mkdir(parents=True)
    (folder / "starts").mkdir()
    (folder / "phases" / "mine.toml").write_text('extends = "LP1-eta"\nname = "mine"\n')
    shutil.copyfile(RECIPES / "starts" / "lp2-eta-failed-starts.csv", folder / "starts" / "failed.csv")
    path = _recipe_file(
        folder,
        "LP1-eta-thesis-v1",
        '[[stage]]\nkind = "train"\n[stage.config]\nphase = "phases/mine.toml"\ninit_from = "agents/a.safetensors"\n'
        'phase_overrides = { start = { replay_file = "starts/failed.csv", replay_fraction = 0.5 } }\n'
        '[[stage]]\nkind = "train"\n[stage.config]\nphase = "LP1-eta"\ninit_from = "LP1-eta-v1"\n'
        '[[stage]]\nkind = "evolve"\n[stage.config]\nagent = "previous"\nreplay_file = "starts/failed.csv"\n'
        'phase = "LP2-eta"\n',
    )
    monkeypatch.chdir(tmp_path / "recipes" / "phases")  # none of the paths is below here
    first, second, third = load_recipe(path).stages
    assert first.config["phase"] == str(folder.resolve() / "phases" / "mine.toml")
    assert first.config["init_from"] == str(folder.resolve() / "agents" / "a.safetensors")
    assert first.config["phase_overrides"]["start"]["replay_file"] == str(folder.resolve() / "starts" / "failed.csv")
    assert (second.config["phase"], second.config["init_from"]) == ("LP1-eta", "LP1-eta-v1")  # names stay names
    assert (third.config["agent"], third.config["phase"]) == ("previous", "LP2-eta")
    assert third.config["replay_file"] == str(folder.resolve() / "starts" / "failed.csv")
    assert len(check_recipe(load_recipe(path))) == 3  # the phase file and both start files are read

    (folder / "starts" / "failed.csv").unlink()
    with pytest.raises(ConfigError, match="no file"):
        check_recipe(load_recipe(path))


def test_a_recipe_stage_runs_another_agents_recipe_and_a_cycle_is_refused(tmp_path):
    lp2 = _recipe_file(tmp_path, "LP2-eta-thesis-v1", '[[stage]]\nkind = "train"\n[stage.config]\nphase = "LP2-eta"\n')
    lp4 = _recipe_file(
        tmp_path,
        "LP4-thesis-v1",
        _recipe_stage("LP2-eta-thesis-v1")
        + '[[stage]]\nkind = "train"\n[stage.config]\nphase = "LP4"\ninit_from = "previous"\n',
    )
    _recipe_file(tmp_path, "LP5-thesis-v1", _recipe_stage("LP4-thesis-v1", "stages = 1"))
    assert [s.config["phase"] for s in check_recipe(load_recipe(lp4))] == ["LP2-eta", "LP4"]
    assert [s.config["phase"] for s in check_recipe(load_recipe(tmp_path / "LP5-thesis-v1.toml"))] == ["LP2-eta"]

    _recipe_file(tmp_path, "LP5-thesis-v1", _recipe_stage("LP4-thesis-v1", "stages = 3"))
    with pytest.raises(ConfigError, match=r"stages = 3, but .*LP4-thesis-v1\.toml has 2"):
        check_recipe(load_recipe(tmp_path / "LP5-thesis-v1.toml"))
    lp2.write_text(lp2.read_text() + _recipe_stage("LP4-thesis-v1"))
    with pytest.raises(ConfigError, match="cycle: LP4-thesis-v1 -> LP2-eta-thesis-v1 -> LP4-thesis-v1"):
        check_recipe(load_recipe(lp4))
    _recipe_file(tmp_path, "LP3-thesis-v1", _recipe_stage("LP3-thesis-v1"))
    with pytest.raises(ConfigError, match="cycle: LP3-thesis-v1 -> LP3-thesis-v1"):
        reproduce(load_recipe(tmp_path / "LP3-thesis-v1.toml"), tmp_path / "out", say=lambda _: None)
    assert not (tmp_path / "out").exists()  # refused before anything runs


# --------------------------------------------------------------------------- reproducing


def test_reproduce_runs_the_stages_and_a_second_call_keeps_what_is_done(tmp_path):
    path = tmp_path / "recipe.toml"
    path.write_text(TINY_RECIPE)
    lines: list[str] = []
    final = reproduce(load_recipe(path), tmp_path / "out", say=lines.append, progress=False)
    record = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    assert [stage["kind"] for stage in record["stages"]] == ["train", "evolve"]
    assert record["stages"][0]["interactions"] >= 512 and record["interactions"] > record["stages"][0]["interactions"]
    started = json.loads((tmp_path / "out" / "2-evolve" / "evolution.json").read_text())["config"]["agent"]
    assert started == str(tmp_path / "out" / "1-train" / "agent.safetensors")
    assert load_agent(final).metadata["evolution"]["settings"]["agent"] == "1-train"  # recorded without folders
    first_train = (tmp_path / "out" / "1-train" / "agent.safetensors").read_bytes()
    again: list[str] = []
    reproduce(load_recipe(path), tmp_path / "out", say=again.append, progress=False)
    assert sum("done before" in line for line in again) == 2
    assert (tmp_path / "out" / "1-train" / "agent.safetensors").read_bytes() == first_train

    # an evolution stopped part-way has written its agent file already: it is not done, and restarts
    state = tmp_path / "out" / "2-evolve" / "evolution.json"
    state.write_text(json.dumps({**json.loads(state.read_text()), "generation": 0}))
    third: list[str] = []
    reproduce(load_recipe(path), tmp_path / "out", say=third.append, progress=False)
    assert sum("done before" in line for line in third) == 1
    assert json.loads(state.read_text())["generation"] == 1


def test_a_recipe_stage_hands_on_its_last_run_and_previous_agent_its_agent_file(tmp_path):
    train = f'[[stage]]\nkind = "train"\n[stage.config]\nphase = "LP1-eta"\nsteps = 256\n{TINY_TRAIN}'
    _recipe_file(tmp_path, "LP1-eta-thesis-v1", train)
    path = _recipe_file(
        tmp_path,
        "LP1-eta-v1",
        _recipe_stage("LP1-eta-thesis-v1")
        + train.replace("steps = 256", 'steps = 256\ninit_from = "previous"')
        + train.replace("steps = 256", 'steps = 256\ninit_from = "previous-agent"'),
    )
    out = tmp_path / "out"
    lines: list[str] = []
    final = reproduce(load_recipe(path), out, say=lines.append, progress=False)
    assert final == out / "agent.safetensors" and (out / "1-recipe" / "agent.safetensors").exists()
    started = [json.loads((out / f"{n}-train" / "config.json").read_text())["config"]["init_from"] for n in (2, 3)]
    assert started == [str(out / "1-recipe" / "1-train"), str(out / "2-train" / "agent.safetensors")]
    record = json.loads((out / "reproduce.json").read_text())
    assert [stage["kind"] for stage in record["stages"]] == ["recipe", "train", "train"]
    inner = json.loads((out / "1-recipe" / "reproduce.json").read_text())
    assert record["stages"][0]["interactions"] == inner["interactions"]
    again: list[str] = []
    reproduce(load_recipe(path), out, say=again.append, progress=False)
    assert sum("done before" in line for line in again) == 3  # the recipe stage's own stage included


def test_the_reproduce_command_refuses_an_unknown_agent_with_a_suggestion():
    from asvdock.cli import app

    result = CliRunner().invoke(app, ["reproduce", "LP1-eta-thesis-v9"])
    assert result.exit_code == 2 and "did you mean 'LP1-eta-thesis-v1'" in result.output
