"""Behaviour cloning of the classical controller and shield distillation (asvdock.rl.imitation), and their use in
training runs."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from asvdock.agents.files import load_agent
from asvdock.control import ClassicalController
from asvdock.rl.config import ImitationSettings, config_phase, resolved_settings
from asvdock.rl.imitation import (
    FrozenActor,
    _Actor,
    _fit,
    collect,
    controller_labels,
    distil_shield,
    shield_labels,
    tanh_targets,
)
from asvdock.rl.runner import build_env, build_model, train
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError
from conftest import cached_phase
from training_helpers import tiny_config

SMALL = {"rounds": 1, "vessels": 8, "episode_steps": 60, "epochs": 30, "batch_size": 256}


def test_collect_pairs_states_with_the_controller_action():
    phase = cached_phase("LP4")
    obs, labels = collect(phase, 4, 30, np.random.default_rng(0), controller_labels(phase))
    assert obs.shape[1] == len(phase.observation_names) and labels.shape[1] == 5
    assert len(obs) == len(labels) <= 4 * 30
    assert np.all(np.abs(labels) <= 1.0)
    # The first pair of each vessel is its start state and the controller's first action there.
    sim = DockingSimulator(phase, 4)
    first = sim.reset(np.random.default_rng(0))
    expected = ClassicalController(phase, sim.vessel).act_state(sim.eta, sim.measurements.nu, sim.target)
    np.testing.assert_allclose(obs[:4], first.astype(np.float32))
    np.testing.assert_allclose(labels[:4], expected.astype(np.float32))


def test_cloned_actor_reproduces_the_controller_far_better_than_a_fresh_one(tmp_path):
    config = tiny_config(phase="LP4", steps=256, imitate="classical", imitation=SMALL, critic_warmup=10_000)
    settings = resolved_settings(config)
    phase = config_phase(config)
    held_out = collect(phase, 8, 60, np.random.default_rng(123), controller_labels(phase))

    def error(model, venv) -> float:
        return float(np.mean((_Actor(model, venv)(held_out[0]) - held_out[1]) ** 2))

    fresh_venv = build_env(config, settings, None)
    fresh_venv.obs_rms.mean, fresh_venv.obs_rms.var = held_out[0].mean(0), held_out[0].var(0)
    fresh = error(build_model(config, settings, fresh_venv, None, seed=0), fresh_venv)
    agent = load_agent(train(config, tmp_path / "run", progress=False))
    # The actor was frozen for the whole (256-step) PPO run: the agent is the clone itself.
    cloned = float(np.mean((agent.act(held_out[0]) - held_out[1]) ** 2))
    assert cloned < 0.5 * fresh, (cloned, fresh)
    assert agent.metadata["config"]["imitate"] == "classical"
    assert np.allclose(agent.log_std.numpy(), ImitationSettings().log_std)


def test_frozen_actor_holds_the_actor_and_trains_the_critic(tmp_path):
    config = tiny_config(phase="LP4", steps=512)
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=0)
    actor_before = [p.detach().clone() for p in model.policy.action_net.parameters()]
    critic_before = [p.detach().clone() for p in model.policy.value_net.parameters()]
    model.learn(total_timesteps=256, callback=FrozenActor(10_000))
    assert all(torch.equal(a, b) for a, b in zip(actor_before, model.policy.action_net.parameters(), strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(critic_before, model.policy.value_net.parameters(), strict=True))


def _full_ahead_model(config, output: float = 1.0):
    """A PPO model whose actor asks for full ahead on every actuator wherever it is (its output layer
    zeroed, its bias ``output``: +1 for SB3's linear mean, tanh(output) with ``bounded_mean``)."""
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=0)
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.fill_(output)
    return model, venv


def test_shield_labels_are_the_policy_action_where_it_is_safe_and_the_shields_elsewhere():
    config = tiny_config(phase="LP4")
    model, venv = _full_ahead_model(config)
    phase, teacher = config_phase(config), _Actor(model, venv)
    obs, labels = collect(phase, 8, 150, np.random.default_rng(0), shield_labels(teacher))
    changed = np.any(labels != teacher(obs), axis=1)
    assert 0 < changed.mean() < 1  # full ahead is safe in open water, not towards a wall
    np.testing.assert_array_equal(labels[~changed], 1.0)
    assert len(obs) == 8 * 150  # driven by the shielded policy, no vessel touched


def test_distilling_the_shield_moves_the_actor_towards_the_shielded_actions():
    config = tiny_config(phase="LP4")
    model, venv = _full_ahead_model(config)
    phase = config_phase(config)
    teacher = _Actor(model, venv).frozen_copy()
    obs, labels = collect(phase, 8, 150, np.random.default_rng(0), shield_labels(teacher))  # distil_shield's round 0
    changed = np.any(labels != teacher(obs), axis=1)
    settings = ImitationSettings(rounds=1, vessels=8, episode_steps=150, epochs=30, override_weight=10.0)
    errors = distil_shield(model, venv, phase, settings, seed=0, log=lambda _: None)
    assert len(errors) == 2
    student = _Actor(model, venv)
    before = np.mean((teacher(obs[changed]) - labels[changed]) ** 2)
    after = np.mean((student(obs[changed]) - labels[changed]) ** 2)
    assert after < 0.5 * before, (after, before)
    np.testing.assert_array_equal(teacher(obs), 1.0)  # the teacher is a frozen copy


def test_tanh_targets_hold_kept_outputs_and_invert_the_shields_clipped_actions():
    outputs = np.array([[5.0, -0.3], [4.0, 0.2]])
    labels = np.array([[1.0, -0.3], [-1.0, 0.5]])
    changed = np.array([[False, False], [True, True]])
    targets = tanh_targets(outputs, labels, changed)
    np.testing.assert_allclose(targets[0], outputs[0])  # saturated or not, a kept output stays as it is
    np.testing.assert_allclose(np.tanh(targets[1]), [-0.995, 0.5], rtol=1e-6)  # full astern: the clipped bound


def test_distilling_before_the_tanh_moves_a_saturated_actor_towards_the_shield_and_holds_it_elsewhere():
    config = tiny_config(phase="LP4", bounded_mean=True)
    model, venv = _full_ahead_model(config, output=4.0)  # tanh(4) = 0.9993, tanh'(4) = 0.0013
    teacher = _Actor(model, venv).frozen_copy()
    obs, labels = collect(config_phase(config), 8, 150, np.random.default_rng(0), shield_labels(teacher))
    changed = np.any(np.abs(labels - teacher(obs)) > 1e-5, axis=1)
    settings = ImitationSettings(
        rounds=0, vessels=8, episode_steps=150, epochs=30, batch_size=256, learning_rate=1e-2, before_tanh=True
    )
    distil_shield(model, venv, config_phase(config), settings, seed=0, log=lambda _: None)
    student = _Actor(model, venv)
    before = np.mean((teacher(obs[changed]) - labels[changed]) ** 2)
    after = np.mean((student(obs[changed]) - labels[changed]) ** 2)
    assert after < 0.5 * before, (after, before)
    assert np.median(student(obs[~changed])) > 0.95  # where the shield kept full ahead, it stays


@pytest.mark.parametrize("before_tanh", [True, False])
def test_the_fit_before_the_tanh_reaches_targets_of_the_output_that_the_mean_cannot(before_tanh):
    config = tiny_config(phase="LP4", bounded_mean=True)
    model, venv = _full_ahead_model(config, output=4.0)
    actor = _Actor(model, venv)
    obs, _ = collect(config_phase(config), 4, 50, np.random.default_rng(0), shield_labels(actor.frozen_copy()))
    targets = np.full((len(obs), 5), 2.0, dtype=np.float32)  # tanh(2) = 0.96; as a mean, out of reach
    settings = ImitationSettings(epochs=30, batch_size=64, learning_rate=1e-2)
    _fit(actor, obs, targets, settings, seed=0, before_tanh=before_tanh)
    outputs = actor.raw_output(obs)
    if before_tanh:
        np.testing.assert_allclose(np.median(outputs, axis=0), 2.0, atol=0.1)
    else:
        assert np.all(np.median(outputs, axis=0) > 4.0)  # the mean chases 2 by saturating further


@pytest.mark.parametrize("hold_kept", [True, False])
def test_holding_kept_pairs_leaves_a_linear_mean_beyond_the_clip_where_the_shield_kept_it(hold_kept):
    config = tiny_config(phase="LP4")
    model, venv = _full_ahead_model(config, output=3.0)  # applied: clipped to full ahead
    teacher = _Actor(model, venv).frozen_copy()
    obs, labels = collect(config_phase(config), 8, 150, np.random.default_rng(0), shield_labels(teacher))
    kept = ~np.any(np.abs(labels - teacher(obs)) > 1e-5, axis=1)
    settings = ImitationSettings(
        rounds=0, vessels=8, episode_steps=150, epochs=30, batch_size=256, learning_rate=1e-2, hold_kept=hold_kept
    )
    distil_shield(model, venv, config_phase(config), settings, seed=0, log=lambda _: None)
    outputs = _Actor(model, venv).raw_output(obs[kept])
    if hold_kept:
        assert np.median(outputs) > 2.5  # still beyond the clip: the applied full ahead is unchanged
    else:
        assert np.median(outputs) < 1.5  # pulled towards the label 1


def test_holding_kept_pairs_needs_a_linear_mean():
    config = tiny_config(phase="LP4", bounded_mean=True)
    model, venv = _full_ahead_model(config)
    with pytest.raises(ConfigError, match="hold_kept"):
        distil_shield(model, venv, config_phase(config), ImitationSettings(hold_kept=True), seed=0)


def test_distilling_before_the_tanh_needs_a_bounded_mean():
    config = tiny_config(phase="LP4")
    model, venv = _full_ahead_model(config)
    with pytest.raises(ConfigError, match="bounded_mean"):
        distil_shield(model, venv, config_phase(config), ImitationSettings(before_tanh=True), seed=0)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"imitate": "expert"}, "imitate"),
        ({"imitate": "shield"}, "distils the init_from agent"),
        ({"imitate": "shield", "init_from": "runs/x", "algo": "sac"}, "distils the init_from agent"),
        ({"imitate": "shield", "init_from": "runs/x", "imitation": {"override_weight": 0.0}}, "override_weight"),
        ({"imitate": "shield", "init_from": "runs/x", "imitation": {"before_tanh": True}}, "before_tanh"),
        ({"imitate": "classical", "bounded_mean": True, "imitation": {"before_tanh": True}}, "before_tanh"),
        ({"imitate": "shield", "init_from": "x", "bounded_mean": True, "imitation": {"hold_kept": True}}, "hold_kept"),
        ({"imitate": "classical", "imitation": {"hold_kept": True}}, "hold_kept"),
        ({"imitate": "shield", "init_from": "x", "squashed_gaussian": True, "imitation": {"hold_kept": True}}, "kept"),
        ({"imitate": "classical", "init_from": "runs/x"}, "fresh PPO run"),
        ({"imitate": "classical", "algo": "sac"}, "fresh PPO run"),
        ({"imitation": {"rounds": 2}}, "imitate is not set"),
        ({"imitate": "classical", "imitation": {"round": 2}}, "imitation.round: unknown field; did you mean 'rounds'"),
        ({"imitate": "classical", "imitation": {"vessels": 0}}, "imitation.vessels"),
        ({"critic_warmup": -1}, "critic_warmup"),
        ({"critic_warmup": 100, "algo": "sac"}, "critic_warmup"),
    ],
)
def test_bad_imitation_settings_are_rejected(overrides, message):
    config = tiny_config(**overrides)
    with pytest.raises(ConfigError, match=message):
        config.validate()
