"""Training runs: run directories, exported agents, checkpoints and resume after SIGKILL."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from asvdock.agents.files import load_agent
from asvdock.rl.checkpoints import latest_checkpoint, restore_normalisation
from asvdock.rl.config import load_train_config, resolved_settings
from asvdock.rl.runner import build_env, build_model, resume, train
from asvdock.util.config import ConfigError
from training_helpers import tiny_config


def _model_from_checkpoint(config, run_dir):
    """The SB3 model and normalisation of a run's last checkpoint, rebuilt without unpickling."""
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=0)
    checkpoint = latest_checkpoint(run_dir)
    model.set_parameters(str(checkpoint / "model.zip"), exact_match=True, device="cpu")
    restore_normalisation(venv, json.loads((checkpoint / "normalisation.json").read_text()))
    return model, venv


@pytest.mark.parametrize("algo", ["ppo", "ddpg", "td3", "sac"])
def test_short_training_writes_a_complete_run_directory(tmp_path, algo):
    config = tiny_config(algo)
    agent_path = train(config, tmp_path / "run", progress=False)
    run = tmp_path / "run"
    record = json.loads((run / "config.json").read_text())
    assert record["config"]["seed"] == 0 and record["config"]["algo"] == algo
    assert record["versions"]["git_commit"] and record["versions"]["stable_baselines3"]
    assert record["settings"]["n_envs"] == 4
    monitor = next((run / "monitor").glob("*.monitor.csv")).read_text().splitlines()
    assert len(monitor) >= 3  # metadata line, header, at least one episode
    assert any((run / "tb").rglob("events.out.tfevents.*"))
    assert latest_checkpoint(run) is not None
    assert (run / "training_curve.png").stat().st_size > 1000
    state = json.loads((latest_checkpoint(run) / "state.json").read_text())
    assert state["num_timesteps"] >= config.steps

    agent = load_agent(agent_path)
    assert agent.algorithm == algo and agent.phase == "LP1-eta"
    model, venv = _model_from_checkpoint(config, run)
    obs = np.random.default_rng(0).normal(0, 20, size=(16, 9))
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(agent.act(obs), expected, atol=1e-5)


def test_training_refuses_to_overwrite_a_run(tmp_path):
    train(tiny_config(steps=256), tmp_path / "run", progress=False)
    with pytest.raises(FileExistsError, match="--resume"):
        train(tiny_config(steps=256), tmp_path / "run", progress=False)


def test_sigkilled_run_resumes_to_the_requested_step_count(tmp_path):
    run = tmp_path / "run"
    config_file = tmp_path / "train.toml"
    config_file.write_text(
        'phase = "LP1-eta"\nalgo = "ppo"\nsteps = 20480\nseed = 3\nn_envs = 4\ncheckpoint_every = 512\n'
        "max_episode_steps = 200\n[net_arch]\npi = [16, 16]\nvf = [16, 16]\n"
        "[hyperparameters]\nn_steps = 64\nbatch_size = 128\nn_epochs = 2\n"
    )
    command = [
        sys.executable,
        "-m",
        "asvdock.cli",
        "train",
        "--config",
        str(config_file),
        "--out",
        str(run),
        "--no-progress",
    ]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while latest_checkpoint(run) is None and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    killed_at = json.loads((latest_checkpoint(run) / "state.json").read_text())["num_timesteps"]
    assert 0 < killed_at < 20480, "the run should have been killed part-way"
    (run / "checkpoints" / ".tmp-step-half-written").mkdir()  # what a kill during a checkpoint leaves

    agent = resume(run, progress=False)
    state = json.loads((latest_checkpoint(run) / "state.json").read_text())
    assert state["num_timesteps"] == 20480
    assert state["segment"] == 1
    assert not list((run / "checkpoints").glob(".tmp-*"))
    assert len(list((run / "monitor").glob("segment-*.monitor.csv"))) == 2
    assert load_agent(agent).metadata["trained_steps"] == 20480


def test_config_file_overrides_hyperparameters_and_phase_settings(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('phase = "LP4"\n[hyperparameters]\nlearning_rate = 1e-3\n[phase_overrides.reward]\nC_psi = 1.0\n')
    config = load_train_config(path, seed=5)
    assert config.seed == 5 and config.phase == "LP4"
    assert resolved_settings(config)["kwargs"]["learning_rate"] == 1e-3
    from asvdock.rl.config import config_phase

    assert config_phase(config).reward.C_psi == 1.0


def test_bad_config_is_rejected_with_the_field_named(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('phase = "LP4"\nlearning_rat = 1e-3\n')
    with pytest.raises(ConfigError, match="learning_rat"):
        load_train_config(path)
    with pytest.raises(ConfigError, match="algo"):
        tiny_config(algo="ppo", steps=10).__class__(algo="a2c").validate()


def test_a_checkpoint_exports_as_the_agent_of_that_point(tmp_path):
    from asvdock.agents.files import load_agent
    from asvdock.rl.checkpoints import latest_checkpoint
    from asvdock.rl.runner import export_checkpoint

    run = tmp_path / "run"
    final = load_agent(train(tiny_config(steps=1024), run, progress=False))
    exported = load_agent(export_checkpoint(latest_checkpoint(run), tmp_path / "at.safetensors"))
    assert exported.metadata["trained_steps"] == final.metadata["trained_steps"]
    obs = np.random.default_rng(0).normal(0, 10, size=(8, final.observation_dim))
    np.testing.assert_array_equal(exported.raw_action(obs), final.raw_action(obs))
    with pytest.raises(FileNotFoundError, match="not a checkpoint"):
        export_checkpoint(tmp_path, tmp_path / "none.safetensors")


def test_saturation_penalty_adds_the_gradient_of_its_loss():
    import torch

    from asvdock.rl.policies import SaturationPenalty

    output = torch.tensor([[3.0, -0.5], [-4.0, 2.5]], requires_grad=True)
    upstream = torch.tensor([[0.1, 0.2], [0.3, 0.4]])
    (SaturationPenalty.apply(output, 0.5, 2.0) * upstream).sum().backward()
    reference = output.detach().clone().requires_grad_(True)
    loss = (reference * upstream).sum() + 0.5 * (torch.relu(reference.abs() - 2.0) ** 2).sum(1).mean()
    loss.backward()
    torch.testing.assert_close(output.grad, reference.grad)
    assert output.grad[0, 1] == upstream[0, 1]  # inside the bound: untouched


@pytest.mark.parametrize(("bounded_mean", "start", "bound"), [(True, 4.0, 2.0), (False, 3.0, 1.0)])
def test_saturation_penalty_pulls_a_saturated_mean_back_into_range(bounded_mean, start, bound):
    import torch

    config = tiny_config(bounded_mean=bounded_mean, saturation_penalty=10.0, steps=512)
    config.hyperparameters["learning_rate"] = 0.05  # 8 updates of Adam, each moving a bias by about this
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=0)
    assert model.policy.saturation_bound == bound
    with torch.no_grad():
        model.policy.action_net.bias += start  # every mean (or what its tanh takes) beyond the bound
    before = model.policy.action_net.bias.detach().clone()
    model.learn(512)
    assert torch.all(model.policy.action_net.bias < before - 0.2)


def test_a_linear_mean_with_the_penalty_exports_as_a_linear_agent(tmp_path):
    train(tiny_config(saturation_penalty=1.0), tmp_path / "run", progress=False)
    assert load_agent(tmp_path / "run" / "agent.safetensors").layout.output == "linear"


def test_saturation_penalty_is_a_non_negative_ppo_weight():
    with pytest.raises(ConfigError, match="saturation_penalty"):
        tiny_config(algo="sac", saturation_penalty=1.0).validate()
    with pytest.raises(ConfigError, match="saturation_penalty"):
        tiny_config(saturation_penalty=-1.0).validate()


def test_floored_tanh_keeps_the_tanh_and_floors_its_gradient():
    import torch

    from asvdock.rl.policies import FlooredTanh

    output = torch.tensor([3.0, -3.0, 0.5], requires_grad=True)
    upstream = torch.tensor([1.0, -1.0, 2.0])
    mean = FlooredTanh.apply(output, 0.1)
    torch.testing.assert_close(mean, torch.tanh(output))
    (mean * upstream).sum().backward()
    mid_slope = float(1.0 - np.tanh(0.5) ** 2)  # above the floor: tanh's own
    torch.testing.assert_close(output.grad, torch.tensor([0.1, -0.1, 2.0 * mid_slope]))


def test_tanh_gradient_floor_reaches_the_policy_and_needs_the_bounded_mean():
    config = tiny_config(bounded_mean=True, tanh_gradient_floor=0.1)
    settings = resolved_settings(config)
    model = build_model(config, settings, build_env(config, settings, None), None, seed=0)
    assert model.policy.tanh_gradient_floor == 0.1
    with pytest.raises(ConfigError, match="tanh_gradient_floor"):
        tiny_config(tanh_gradient_floor=0.1).validate()
    with pytest.raises(ConfigError, match="tanh_gradient_floor"):
        tiny_config(bounded_mean=True, tanh_gradient_floor=1.5).validate()


def test_kept_agents_are_the_actor_at_each_checkpoint(tmp_path):
    from asvdock.evaluation.progress import kept_agents

    run = tmp_path / "run"
    final = load_agent(train(tiny_config(steps=1536, keep_agents=True), run, progress=False))
    kept = kept_agents(run)
    steps = [interactions for interactions, _ in kept]
    assert steps == sorted(steps) and len(steps) >= 3 and steps[-1] == final.metadata["trained_steps"]
    assert len(list((run / "checkpoints").glob("step-*"))) == 2  # the checkpoints themselves are pruned
    obs = np.random.default_rng(0).normal(0, 10, size=(8, final.observation_dim))
    np.testing.assert_array_equal(load_agent(kept[-1][1]).raw_action(obs), final.raw_action(obs))
    assert not np.array_equal(load_agent(kept[0][1]).raw_action(obs), final.raw_action(obs))
    assert load_agent(kept[0][1]).metadata["trained_steps"] == steps[0]


def test_progress_evaluates_every_kept_agent_on_the_same_starts(tmp_path):
    from typer.testing import CliRunner

    from asvdock.cli import app
    from asvdock.evaluation.progress import kept_agents
    from asvdock.evaluation.rollout import evaluate

    run = tmp_path / "run"
    train(tiny_config(steps=1024, keep_agents=True), run, progress=False)
    result = CliRunner().invoke(app, ["progress", str(run), "--episodes", "3", "--out", str(tmp_path / "p")])
    assert result.exit_code == 0, result.output
    with (tmp_path / "p" / "progress.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    kept = kept_agents(run)
    assert [int(row["interactions"]) for row in rows] == [interactions for interactions, _ in kept]
    first = evaluate(load_agent(kept[0][1]), "LP1-eta", episodes=3, seed=1).summary
    assert float(rows[0]["median_final_position_error_m"]) == pytest.approx(first["final_position_error_m"]["median"])
    assert (tmp_path / "p" / "progress.png").stat().st_size > 1000
    _, metrics = evaluate(load_agent(kept[0][1]), "LP1-eta", episodes=2, seed=9).write(tmp_path / "e")
    result = CliRunner().invoke(
        app, ["progress", str(run), "--starts-file", str(metrics), "--out", str(tmp_path / "q")]
    )
    assert result.exit_code == 0, result.output
    with (tmp_path / "q" / "progress.csv").open() as handle:
        again = list(csv.DictReader(handle))
    first = evaluate(load_agent(kept[0][1]), "LP1-eta", episodes=2, seed=9).summary
    assert float(again[0]["median_final_position_error_m"]) == pytest.approx(first["final_position_error_m"]["median"])


def test_progress_of_a_run_without_kept_agents_says_how_to_keep_them(tmp_path):
    from typer.testing import CliRunner

    from asvdock.cli import app

    train(tiny_config(steps=256), tmp_path / "run", progress=False)
    result = CliRunner().invoke(app, ["progress", str(tmp_path / "run")])
    assert result.exit_code == 2 and "keep_agents = true" in result.output


def test_the_train_command_keeps_agents_when_asked(tmp_path):
    from typer.testing import CliRunner

    from asvdock.cli import app

    config_file = tmp_path / "train.toml"
    config_file.write_text(
        'phase = "LP1-eta"\nsteps = 512\nn_envs = 4\ncheckpoint_every = 256\nmax_episode_steps = 200\n'
        "[net_arch]\npi = [16, 16]\nvf = [16, 16]\n[hyperparameters]\nn_steps = 64\nbatch_size = 128\nn_epochs = 2\n"
    )
    args = ["train", "--config", str(config_file), "--no-progress"]
    assert CliRunner().invoke(app, [*args, "--out", str(tmp_path / "kept"), "--keep-agents"]).exit_code == 0
    assert CliRunner().invoke(app, [*args, "--out", str(tmp_path / "plain")]).exit_code == 0
    assert len(list((tmp_path / "kept" / "agents").glob("step-*.safetensors"))) == 2
    assert not (tmp_path / "plain" / "agents").exists()
    assert json.loads((tmp_path / "kept" / "config.json").read_text())["config"]["keep_agents"] is True
