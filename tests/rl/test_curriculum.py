"""Weight transfer between phases: the transferred network reproduces the source on shared inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from asvdock.rl.config import config_phase, resolved_settings
from asvdock.rl.curriculum import load_curriculum_config, run_curriculum
from asvdock.rl.runner import build_env, build_model, train
from asvdock.rl.transfer import transfer_from_run
from asvdock.sim.phase import load_phase
from asvdock.util.config import ConfigError
from conftest import WALL_INPUTS, variant_phase
from training_helpers import tiny_config


@pytest.fixture(scope="module")
def lp4_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("lp4") / "LP4"
    train(tiny_config(phase="LP4", steps=512), run, progress=False)
    return run


def _policy_outputs(model, venv, obs):
    tensor = torch.as_tensor(venv.normalize_obs(obs), dtype=torch.float32)
    with torch.no_grad():
        mean = model.policy.get_distribution(tensor).distribution.mean.numpy()
        value = model.policy.predict_values(tensor).numpy()
    return mean, value


def _source_model(run):
    from asvdock.rl.checkpoints import latest_checkpoint, restore_normalisation
    from asvdock.rl.config import TrainConfig

    config = TrainConfig(**json.loads((run / "config.json").read_text())["config"])
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=0)
    model.set_parameters(str(latest_checkpoint(run) / "model.zip"), exact_match=True, device="cpu")
    restore_normalisation(venv, json.loads((latest_checkpoint(run) / "normalisation.json").read_text()))
    return model, venv


def _target_model(run, phase):
    return _target_model_with(run, phase=phase)


def _target_model_with(run, phase="LP4", **overrides):
    config = tiny_config(phase=phase, init_from=str(run), **overrides)
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=1)
    transfer_from_run(model, venv, run, config_phase(config))
    return model, venv


def _lp4_observations(count=32):
    rng = np.random.default_rng(0)
    obs = rng.normal(0, 30, size=(count, 9))
    obs[:, 6] = 0.0
    return obs


def test_lp5_gets_h_at_zero_weight_and_reproduces_lp4(lp4_run):
    source, source_env = _source_model(lp4_run)
    target, target_env = _target_model(lp4_run, "LP5")
    obs = _lp4_observations()
    with_h = np.hstack([obs, np.random.default_rng(1).integers(0, 2, size=(len(obs), 1))])
    mean, value = _policy_outputs(source, source_env, obs)
    new_mean, new_value = _policy_outputs(target, target_env, with_h)
    np.testing.assert_allclose(new_mean, mean, atol=1e-6)
    np.testing.assert_allclose(new_value, value, atol=1e-5)
    assert target_env.obs_rms.mean[-1] == 0.0 and target_env.obs_rms.var[-1] == 1.0


def test_lp3_drops_the_tunnel_thruster(lp4_run):
    source, source_env = _source_model(lp4_run)
    target, target_env = _target_model(lp4_run, "LP3")
    obs = _lp4_observations()
    mean, _ = _policy_outputs(source, source_env, obs)
    new_mean, _ = _policy_outputs(target, target_env, obs)
    kept = [load_phase("LP4").actions.index(a) for a in load_phase("LP3").actions]
    np.testing.assert_allclose(new_mean, mean[:, kept], atol=1e-6)


def test_curriculum_chains_phases_and_skips_finished_ones(tmp_path):
    chain = (("LP1-eta", None), ("LP2-eta", "LP1-eta"))
    agents = run_curriculum(tmp_path, tiny_config(steps=256), {}, chain, progress=False)
    assert set(agents) == {"LP1-eta", "LP2-eta"}
    record = json.loads((tmp_path / "LP2-eta" / "config.json").read_text())
    assert record["config"]["init_from"] == str(tmp_path / "LP1-eta")
    before = agents["LP2-eta"].stat().st_mtime_ns
    again = run_curriculum(tmp_path, tiny_config(steps=256), {}, chain, progress=False)
    assert again["LP2-eta"].stat().st_mtime_ns == before


def test_curriculum_config_reads_steps_chain_and_hyperparameters(tmp_path):
    path = tmp_path / "chain.toml"
    path.write_text(
        'chain = [["LP1-eta", ""], ["LP2-eta", "LP1-eta"]]\n[steps]\nLP1-eta = 1000\n'
        "[hyperparameters]\nent_coef = 0.01\n"
    )
    steps, chain, hyperparameters = load_curriculum_config(path)
    assert steps == {"LP1-eta": 1000}
    assert chain == (("LP1-eta", None), ("LP2-eta", "LP1-eta"))
    assert hyperparameters == {"ent_coef": 0.01}


def test_curriculum_config_rejects_unknown_keys(tmp_path):
    path = tmp_path / "chain.toml"
    path.write_text("[step]\nLP1-eta = 1000\n")
    with pytest.raises(ConfigError, match="unknown key"):
        load_curriculum_config(path)


def test_exploration_std_resets_the_noise_of_a_transferred_policy(lp4_run, tmp_path):
    from asvdock.agents.files import load_agent

    config = tiny_config(phase="LP4", steps=512, init_from=str(lp4_run), exploration_std=0.5)
    agent = load_agent(train(config, tmp_path, progress=False))
    np.testing.assert_allclose(np.exp(agent.log_std.numpy()), 0.5, rtol=0.05)  # one small update after the reset


@pytest.mark.parametrize(
    "overrides",
    [
        {"exploration_std": 0.5},
        {"exploration_std": 0.0, "init_from": "runs/x"},
        {"exploration_std": 3.0, "init_from": "runs/x"},
    ],
)
def test_exploration_std_needs_a_transfer_and_a_sensible_value(overrides):
    with pytest.raises(ConfigError, match="exploration_std"):
        tiny_config(**overrides).validate()


def test_bounded_mean_transfers_the_weights_and_squashes_the_mean(lp4_run):
    from asvdock.rl.policies import actor_layers

    source, source_env = _source_model(lp4_run)
    config = tiny_config(phase="LP4", init_from=str(lp4_run), bounded_mean=True)
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    target = build_model(config, settings, venv, None, seed=1)
    transfer_from_run(target, venv, lp4_run, config_phase(config))
    with torch.no_grad():  # move both means beyond the clip, where the squashing matters
        for model in (source, target):
            model.policy.action_net.bias += 2.0
    obs = _lp4_observations()
    mean, _ = _policy_outputs(source, source_env, obs)
    bounded, _ = _policy_outputs(target, venv, obs)
    assert mean.min() > 1.5
    np.testing.assert_allclose(bounded, np.tanh(mean), atol=1e-6)
    assert actor_layers(target)[1] == "tanh"


def test_bounded_mean_is_a_ppo_option():
    with pytest.raises(ConfigError, match="bounded_mean"):
        tiny_config(algo="sac", bounded_mean=True).validate()


def test_squashed_gaussian_acts_as_the_bounded_mean_policy_deterministically(lp4_run):
    from asvdock.rl.policies import actor_layers

    bounded, venv = _target_model_with(lp4_run, bounded_mean=True)
    squashed, _ = _target_model_with(lp4_run, squashed_gaussian=True)
    with torch.no_grad():  # beyond the clip, where tanh and clipping differ
        for model in (bounded, squashed):
            model.policy.action_net.bias += 2.0
    obs = torch.as_tensor(venv.normalize_obs(_lp4_observations()), dtype=torch.float32)
    with torch.no_grad():
        expected = bounded.policy.get_distribution(obs).distribution.mean.numpy()
        actions = squashed.policy.get_distribution(obs).get_actions(deterministic=True).numpy()
    np.testing.assert_allclose(actions, expected, atol=1e-6)
    assert actor_layers(squashed)[1] == "tanh"


def test_squashed_gaussian_likelihood_is_the_gaussian_of_atanh_less_the_jacobian(lp4_run):
    model, venv = _target_model_with(lp4_run, squashed_gaussian=True)
    obs = torch.as_tensor(venv.normalize_obs(_lp4_observations()), dtype=torch.float32)
    with torch.no_grad():
        model.policy.log_std.fill_(0.5)  # wide noise: many samples near the bounds
        actions, _, log_prob = model.policy(obs)
        _, evaluated, _ = model.policy.evaluate_actions(obs, actions)
        gaussian = model.policy.get_distribution(obs).distribution
        u = torch.atanh(actions.double().clamp(-1 + 1e-7, 1 - 1e-7))
        expected = gaussian.log_prob(u.float()).sum(1) - torch.log(1 - actions**2 + 1e-6).sum(1)
    assert actions.abs().max() <= 1.0 and (actions.abs() > 0.95).any()
    np.testing.assert_allclose(log_prob.numpy(), evaluated.numpy(), rtol=1e-5)
    np.testing.assert_allclose(evaluated.numpy(), expected.numpy(), rtol=1e-3, atol=1e-3)


def test_squashed_gaussian_trains_and_exports_an_agent_that_samples_inside_the_range(lp4_run, tmp_path):
    from asvdock.agents.files import load_agent

    config = tiny_config(phase="LP4", steps=512, init_from=str(lp4_run), squashed_gaussian=True, exploration_std=1.0)
    agent = load_agent(train(config, tmp_path, progress=False))
    obs = _lp4_observations(2000)
    deterministic = agent.act(obs)
    sampled = agent.act(obs, deterministic=False)
    assert agent.layout.output == "tanh"
    assert np.abs(sampled).max() <= 1.0
    assert np.mean(np.abs(sampled) == 1.0) < 0.01  # a clipped Gaussian of std 1 puts ~30 % on the bounds
    assert not np.allclose(sampled, deterministic)


@pytest.mark.parametrize("overrides", [{"algo": "sac"}, {"bounded_mean": True}])
def test_squashed_gaussian_is_a_ppo_option_exclusive_of_bounded_mean(overrides):
    with pytest.raises(ConfigError, match="squashed_gaussian"):
        tiny_config(squashed_gaussian=True, **overrides).validate()


def test_a_wider_network_starts_as_the_source(lp4_run):
    source, source_env = _source_model(lp4_run)
    target, target_env = _target_model_with(lp4_run, net_arch={"pi": [32, 24], "vf": [32, 24]})
    obs = _lp4_observations()
    mean, value = _policy_outputs(source, source_env, obs)
    new_mean, new_value = _policy_outputs(target, target_env, obs)
    np.testing.assert_allclose(new_mean, mean, atol=1e-5)
    np.testing.assert_allclose(new_value, value, atol=1e-5)
    new_units = target.policy.mlp_extractor.policy_net[0].weight[16:]
    assert new_units.abs().sum() > 0  # the new units are initialised, only their outgoing weights are zero


def test_a_narrower_network_cannot_take_the_weights(lp4_run):
    with pytest.raises(ConfigError, match="may grow, not shrink"):
        _target_model_with(lp4_run, net_arch={"pi": [8, 16], "vf": [16, 16]})


def _target_model_from_agent(source, phase="LP4", **overrides):
    from asvdock.rl.transfer import transfer_initial_weights

    config = tiny_config(phase=phase, init_from=str(source), **overrides)
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=1)
    transfer_initial_weights(model, venv, str(source), config_phase(config), config.new_input_statistics)
    return model, venv


def test_an_agent_file_starts_the_actor_and_keeps_a_fresh_critic(lp4_run):
    from asvdock.agents.files import load_agent

    agent = load_agent(lp4_run / "agent.safetensors")
    target, target_env = _target_model_from_agent(lp4_run / "agent.safetensors", "LP5")
    fresh, _ = _target_model_with(lp4_run, phase="LP5")
    obs = _lp4_observations()
    with_h = np.hstack([obs, np.ones((len(obs), 1))])
    mean, value = _policy_outputs(target, target_env, with_h)
    np.testing.assert_allclose(mean, agent.raw_action(obs), atol=1e-5)
    np.testing.assert_allclose(target.policy.log_std.detach().numpy(), agent.log_std.numpy())
    _, transferred_value = _policy_outputs(fresh, target_env, with_h)
    assert np.abs(value - transferred_value).max() > 1e-3  # the critic is not the source run's
    assert target_env.obs_rms.count == agent.metadata["trained_steps"]
    np.testing.assert_allclose(target_env.obs_rms.mean[:-1], agent.obs_mean)
    assert 0.0 < target_env.obs_rms.mean[-1] < 1.0  # h, new to the agent: its share of starts in the harbour


@pytest.mark.parametrize(
    ("name", "phase", "table", "overrides"),
    [
        ("LP4", "LP4-brake", {}, {}),
        ("LP5", "LP5-brake", {"observations": ["SV3", "x_near", "y_near", "zone_gap"]}, {"bounded_mean": True}),
    ],
)
def test_a_bundled_agent_name_starts_a_run_as_the_agent(name, phase, table, overrides):
    from asvdock.agents.files import load_agent

    agent = load_agent(name)
    arch = {"pi": [64, 64], "vf": [64, 64]}
    target, target_env = _target_model_from_agent(name, phase, net_arch=arch, phase_overrides=table, **overrides)
    obs = np.random.default_rng(2).normal(0, 20, size=(16, agent.observation_dim))
    names = variant_phase(phase, **table).observation_names
    extended = np.zeros((len(obs), len(names)))
    extended[:, [names.index(n) for n in agent.observation_names]] = obs
    extended[:, len(agent.observation_names) :] = 150.0  # zone_gap, new: zero input weights
    mean, _ = _policy_outputs(target, target_env, extended)
    np.testing.assert_allclose(mean, agent.raw_action(obs), atol=1e-5)


@pytest.mark.parametrize(
    ("source", "overrides", "message"),
    [
        ("no-such-agent", {}, "not a run directory, and not an agent"),
        ("LP4", {"net_arch": {"pi": [64, 64, 64], "vf": [64]}}, "hidden layers"),
        ("LP4", {"net_arch": {"pi": [64, 64], "vf": [64]}, "activation": "relu"}, "activation"),
    ],
)
def test_init_from_an_unsuitable_agent_is_refused(source, overrides, message):
    with pytest.raises(ConfigError, match=message):
        _target_model_from_agent(source, "LP4-brake", **overrides)


def test_training_from_a_bundled_agent_records_it_and_exports_a_fitting_agent(tmp_path):
    from asvdock.agents.files import load_agent

    config = tiny_config(
        phase="LP4-brake", init_from="LP4", critic_warmup=256, steps=512, net_arch={"pi": [64, 64], "vf": [64, 64]}
    )
    agent_path = train(config, tmp_path / "run", progress=False)
    record = json.loads((tmp_path / "run" / "config.json").read_text())
    assert record["config"]["init_from"] == "LP4"
    agent = load_agent(agent_path)
    assert agent.observation_names == load_agent("LP4").observation_names


@pytest.mark.parametrize("frozen", [True, False])
def test_freeze_obs_statistics_keeps_the_source_agent_normalisation(tmp_path, frozen):
    from asvdock.agents.files import load_agent

    config = tiny_config(
        phase="LP4-brake",
        init_from="LP4",
        critic_warmup=256,
        steps=1024,
        net_arch={"pi": [64, 64], "vf": [64, 64]},
        freeze_obs_statistics=frozen,
    )
    agent = load_agent(train(config, tmp_path / "run", progress=False))
    source = load_agent("LP4")
    same = np.array_equal(agent.obs_mean, source.obs_mean) and np.array_equal(agent.obs_var, source.obs_var)
    assert same == frozen


@pytest.mark.parametrize("statistics", ["starts", "raw"])
def test_the_wall_inputs_new_to_an_agent_take_the_statistics_asked_for(statistics):
    from asvdock.agents.files import load_agent

    agent = load_agent("LP4")
    arch = {"pi": [64, 64], "vf": [64, 64]}
    _, venv = _target_model_from_agent(
        "LP4",
        "LP4-brake",
        net_arch=arch,
        new_input_statistics=statistics,
        phase_overrides={"observations": ["SV1", "x_near", "y_near", *WALL_INPUTS]},
    )
    np.testing.assert_allclose(venv.obs_rms.mean[: agent.observation_dim], agent.obs_mean)
    new_mean, new_var = venv.obs_rms.mean[agent.observation_dim :], venv.obs_rms.var[agent.observation_dim :]
    if statistics == "raw":
        np.testing.assert_array_equal(new_mean, 0.0)
        np.testing.assert_array_equal(new_var, 1.0)
    else:  # at the starts, mostly in open water, the wall inputs hardly vary
        assert np.all(new_var < 0.1)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"new_input_statistics": "visited", "init_from": "LP4"}, "expected one of starts, raw, got 'visited'"),
        ({"new_input_statistics": "raw"}, "init_from"),
    ],
)
def test_new_input_statistics_is_checked(overrides, message):
    with pytest.raises(ConfigError, match=message):
        tiny_config(**overrides).validate()


def test_new_input_statistics_applies_to_an_agent_file_only(lp4_run):
    with pytest.raises(ConfigError, match="not from a run"):
        _target_model_from_agent(lp4_run, "LP4", new_input_statistics="raw")


def test_freeze_obs_statistics_needs_a_source():
    with pytest.raises(ConfigError, match="freeze_obs_statistics"):
        tiny_config(freeze_obs_statistics=True).validate()
