"""Recipes: reading them, and reproducing an agent through a train and an evolve stage, resumably."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from asvdock.agents.files import load_agent
from asvdock.agents.registry import manifest
from asvdock.rl.recipes import find_recipe, load_recipe, reproduce
from asvdock.util.config import ConfigError

REPOSITORY = Path(__file__).resolve().parents[2]
TINY_RECIPE = """
agent = "LP1-eta-thesis-v1"
[[stage]]
kind = "train"
[stage.config]
phase = "LP1-eta"
steps = 512
n_envs = 4
checkpoint_every = 256
max_episode_steps = 100
net_arch = { pi = [16, 16], vf = [16, 16] }
hyperparameters = { n_steps = 64, batch_size = 128, n_epochs = 2 }
[[stage]]
kind = "evolve"
[stage.config]
agent = "previous"
generations = 1
population = 4
episodes = 2
layers = [2]
"""


def test_every_shipped_recipe_loads_and_names_a_shipped_agent():
    for path in sorted((REPOSITORY / "recipes").glob("*.toml")):
        recipe = load_recipe(path)
        assert recipe.agent == path.stem and recipe.agent in manifest().agents
        assert manifest().agents[recipe.agent].recipe == f"recipes/{path.name}"
    assert find_recipe("LP1-eta-thesis", REPOSITORY / "recipes").name == "LP1-eta-thesis-v1.toml"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('agent = "X"\n[[stage]]\nkind = "trian"\n', "kind: 'trian' is not one of train, evolve"),
        (
            'agent = "X"\n[[stage]]\nkind = "train"\n[stage.config]\nstep = 5\n',
            "unknown key 'step'; did you mean 'steps'",
        ),
        ('agnet = "X"\n', "unknown key 'agnet'; did you mean 'agent'"),
        ('agent = "X"\n', "at least one"),
        ('agent = "X"\n[[stage]]\nkind = "evolve"\n[stage.config]\nagent = "previous"\n', "no previous stage"),
    ],
)
def test_a_bad_recipe_is_refused_naming_the_key(tmp_path, text, message):
    path = tmp_path / "recipe.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_recipe(path)


def test_reproduce_runs_the_stages_and_a_second_call_keeps_what_is_done(tmp_path):
    path = tmp_path / "recipe.toml"
    path.write_text(TINY_RECIPE)
    lines: list[str] = []
    final = reproduce(load_recipe(path), tmp_path / "out", say=lines.append, progress=False)
    record = json.loads((tmp_path / "out" / "reproduce.json").read_text())
    assert [stage["kind"] for stage in record["stages"]] == ["train", "evolve"]
    assert record["stages"][0]["interactions"] >= 512 and record["interactions"] > record["stages"][0]["interactions"]
    assert load_agent(final).metadata["evolution"]["settings"]["agent"].endswith("1-train/agent.safetensors")
    first_train = (tmp_path / "out" / "1-train" / "agent.safetensors").read_bytes()
    again: list[str] = []
    reproduce(load_recipe(path), tmp_path / "out", say=again.append, progress=False)
    assert sum("done before" in line for line in again) == 2
    assert (tmp_path / "out" / "1-train" / "agent.safetensors").read_bytes() == first_train


def test_the_reproduce_command_refuses_an_unknown_agent_with_a_suggestion():
    from asvdock.cli import app

    result = CliRunner().invoke(app, ["reproduce", "LP1-eta-thesis-v9"])
    assert result.exit_code == 2 and "did you mean 'LP1-eta-thesis-v1'" in result.output
