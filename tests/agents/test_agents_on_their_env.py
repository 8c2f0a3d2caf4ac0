"""Every shipped agent acts on the environment of its phase's Gymnasium id as it is: the inputs it was
trained with beyond the phase's (the near-field inputs) it computes itself."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asvdock  # noqa: F401 - registers the ids
from asvdock.agents.files import AgentFileError, bundled_agents, load_agent
from asvdock.envs import DockingEnv
from asvdock.envs.registration import ENV_IDS
from asvdock.sim.phase import load_phase, observing

ENV_ID_OF = {phase: env_id for env_id, phase in ENV_IDS.items()}


@pytest.mark.parametrize("name", sorted(bundled_agents()))
def test_every_shipped_agent_acts_on_its_phase_env_id(name):
    agent = load_agent(name)
    env = gym.make(ENV_ID_OF[agent.evaluation_phase])
    obs, _ = env.reset(seed=3)
    for _ in range(3):
        action = agent.act(obs)
        assert action.shape == (1, env.action_space.shape[0]) and np.all(np.abs(action) <= 1.0)
        obs, _, terminated, _, _ = env.step(action[0])
        assert not terminated


@pytest.mark.parametrize("name", ["LP3", "LP4", "LP5"])
def test_derived_inputs_give_the_actions_of_the_variant_env(name):
    """A near-field agent on its phase's own observations acts as on the variant env that observes them."""
    agent = load_agent(name)
    assert {"x_near", "y_near"} <= set(agent.observation_names)
    phase = load_phase(agent.evaluation_phase)
    plain, variant = DockingEnv(phase), DockingEnv(observing(phase, agent.observation_names))
    for seed in range(4):
        obs, _ = plain.reset(seed=seed)
        full, _ = variant.reset(seed=seed)
        assert obs.shape[0] < full.shape[0] == agent.observation_dim
        np.testing.assert_allclose(agent.act(obs), agent.act(full), atol=1e-6)


def test_an_observation_of_neither_width_names_both():
    agent = load_agent("LP4")
    with pytest.raises(ValueError, match=r"shape \(N, 11\) .* or LP4's \(N, 9\), got \(1, 5\)"):
        agent.act(np.zeros((1, 5)))


def test_a_run_directory_loads_its_final_agent_or_says_what_it_lacks(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    with pytest.raises(AgentFileError, match=r"without agent.safetensors .* --resume"):
        load_agent(run)
    load_agent("LP4").save(run / "agents" / "step-000000001000.safetensors")
    assert load_agent(run).phase == load_agent("LP4").phase
    load_agent("LP1-eta").save(run / "agent.safetensors")
    assert load_agent(run).phase == load_agent("LP1-eta").phase
