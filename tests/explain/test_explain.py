"""Tests of asvdock.explain: Shapley axioms, agreement with shap, states, analyses and outputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from torch import nn

from asvdock.explain import analysis, shapley, states
from asvdock.explain.policy import (
    from_callable,
    from_module,
    policy_from_actor,
    policy_from_agent,
    saturate_physical,
)
from asvdock.explain.report import Subject, compare, run
from asvdock.explain.shapley import Background, deep_shap, exact_shap, kernel_shap, shapley_weights
from asvdock.model.vessel import load_vessel
from asvdock.sim.phase import load_phase


def small_network(d: int, k: int, seed: int = 0, dtype=torch.float64) -> nn.Sequential:
    torch.manual_seed(seed)
    return nn.Sequential(nn.Linear(d, 16), nn.Tanh(), nn.Linear(16, 16), nn.ReLU(), nn.Linear(16, k)).to(dtype)


def names(d: int) -> list[str]:
    return [f"s{j}" for j in range(d)]


@pytest.fixture
def data():
    rng = np.random.default_rng(3)
    return rng.normal(size=(6, 6)), rng.normal(size=(12, 6))


# ------------------------------------------------------------------ Shapley axioms
def test_efficiency_sum_plus_expected_value_is_policy_output(data):
    x, bg = data
    policy = from_module(small_network(6, 3), names(6), ["a", "b", "c"])
    explanation = exact_shap(policy, x, bg)
    np.testing.assert_allclose(explanation.reconstruction, policy(x), atol=1e-6, rtol=0)
    np.testing.assert_allclose(explanation.base_values, policy(bg).mean(axis=0)[None].repeat(len(x), 0), atol=1e-12)


def test_exact_agrees_with_shap_kernel_explainer(data):
    x, bg = data
    policy = from_module(small_network(6, 3, seed=1), names(6), ["a", "b", "c"])
    exact = exact_shap(policy, x, bg)
    kernel = kernel_shap(policy, x, bg, nsamples=2**6)  # >= 2^d - 2: shap enumerates every coalition
    np.testing.assert_allclose(exact.values, kernel.values, atol=1e-5, rtol=0)
    np.testing.assert_allclose(exact.base_values, kernel.base_values, atol=1e-9)


def test_exact_agrees_with_kernel_on_weighted_background(data):
    x, bg = data
    weights = np.arange(1.0, 13.0)
    background = Background(bg, weights / weights.sum(), weights.astype(int))
    policy = from_module(small_network(6, 2, seed=2), names(6), ["a", "b"])
    np.testing.assert_allclose(
        exact_shap(policy, x, background).values, kernel_shap(policy, x, background, nsamples=64).values, atol=1e-5
    )


def test_linear_policy_gets_weight_times_deviation_from_background_mean(data):
    x, bg = data
    w = np.array([[1.5, -2.0], [0.0, 0.5], [3.0, 1.0], [-1.0, 0.0], [0.25, 4.0], [2.0, -3.0]])
    policy = from_callable(lambda obs: obs @ w + 7.0, names(6), ["a", "b"])
    explanation = exact_shap(policy, x, bg)
    expected = w[None, :, :] * (x - bg.mean(axis=0))[:, :, None]
    np.testing.assert_allclose(explanation.values, expected, atol=1e-12)


def test_ignored_input_gets_exactly_zero(data):
    x, bg = data
    net = small_network(6, 2, seed=4)
    with torch.no_grad():
        net[0].weight[:, 2] = 0.0
    explanation = exact_shap(from_module(net, names(6), ["a", "b"]), x, bg)
    assert np.all(explanation.values[:, 2, :] == 0.0)
    assert np.all(np.abs(explanation.values[:, [0, 1, 3], :]) > 0)


def test_symmetric_inputs_get_equal_values():
    rng = np.random.default_rng(5)
    bg = rng.normal(size=(10, 5))
    bg[:, 1] = bg[:, 0]  # a background symmetric in states 0 and 1 ...
    bg = np.vstack([bg, bg[:, [1, 0, 2, 3, 4]] + 0.3])
    x = rng.normal(size=(4, 5))
    x[:, 1] = x[:, 0]

    def f(obs):  # ... and a policy symmetric in them
        return np.stack([np.tanh(obs[:, 0] * obs[:, 1] + obs[:, 2]), np.sin(obs[:, 0] + obs[:, 1]) * obs[:, 3]], 1)

    explanation = exact_shap(from_callable(f, names(5), ["a", "b"]), x, bg)
    np.testing.assert_allclose(explanation.values[:, 0], explanation.values[:, 1], atol=1e-12)
    assert np.all(explanation.values[:, 4] == 0.0)


def test_torch_and_numpy_paths_agree_and_chunking_does_not_matter(data):
    x, bg = data
    policy = from_module(small_network(6, 3, seed=6), names(6), ["a", "b", "c"])
    reference = exact_shap(policy, x, bg, use_module=False)
    for rows in (7, 100, 1 << 16):
        np.testing.assert_allclose(exact_shap(policy, x, bg, max_rows=rows).values, reference.values, atol=1e-12)


def test_null_player_is_skipped_and_gets_zero():
    rng = np.random.default_rng(7)
    bg, x = rng.normal(size=(8, 5)), rng.normal(size=(3, 5))
    bg[:, 3] = 0.0
    x[:2, 3] = 0.0  # rows 0, 1: state 3 equals the constant background; row 2 does not
    policy = from_module(small_network(5, 2, seed=7), names(5), ["a", "b"])
    explanation = exact_shap(policy, x, bg)
    assert np.all(explanation.values[:2, 3] == 0.0) and np.all(explanation.values[2, 3] != 0.0)
    assert explanation.info["policy_evaluations"] == (2 * 16 + 32) * 8
    np.testing.assert_allclose(explanation.values, exact_shap(policy, x, bg, use_module=False).values, atol=1e-12)


def test_shapley_weights_sum_to_one_over_all_coalitions():
    from math import comb

    for d in (1, 5, 11):
        weights = shapley_weights(d)
        assert sum(comb(d - 1, s) * w for s, w in enumerate(weights)) == pytest.approx(1.0, abs=1e-14)


def test_exact_refuses_too_many_states_and_bad_input():
    policy = from_callable(lambda obs: obs[:, :1], names(15), ["a"])
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="kernel"):
        exact_shap(policy, rng.normal(size=(1, 15)), rng.normal(size=(3, 15)))
    with pytest.raises(ValueError, match="shape"):
        exact_shap(policy, rng.normal(size=(1, 4)), rng.normal(size=(3, 15)))
    with pytest.raises(ValueError, match="NaN"):
        exact_shap(policy, np.full((1, 15), np.nan), rng.normal(size=(3, 15)))


def test_deep_shap_is_additive_and_close_to_exact_for_a_near_linear_network(data):
    x, bg = data
    net = small_network(6, 2, seed=8)
    with torch.no_grad():
        for layer in (net[0], net[2], net[4]):
            layer.weight.mul_(0.1)
    policy = from_module(net, names(6), ["a", "b"])
    deep, exact = deep_shap(policy, x, bg), exact_shap(policy, x, bg)
    np.testing.assert_allclose(deep.reconstruction, policy(x), atol=1e-8)
    np.testing.assert_allclose(deep.values, exact.values, atol=1e-4)
    with pytest.raises(ValueError, match="torch"):
        deep_shap(from_callable(lambda o: o[:, :1], names(6), ["a"]), x, bg)


# ------------------------------------------------------------------ policies
def test_physical_head_equals_simulator_action_map():
    phase = load_phase("LP4")
    vessel = load_vessel()
    d, k = len(phase.observation_names), len(phase.actions)
    torch.manual_seed(0)
    actor = nn.Sequential(nn.Linear(d, 8), nn.Tanh(), nn.Linear(8, k))
    with torch.no_grad():
        actor[2].weight.mul_(5.0)  # outputs well beyond [-1, 1]: saturation matters
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(50, d)) * 50
    mean, std = rng.normal(size=d), rng.uniform(0.5, 2, size=d)
    policy = policy_from_actor(actor, phase, mean, std, clip_obs=10.0)
    raw = policy_from_actor(actor, phase, mean, std, clip_obs=10.0, output="raw")
    assert np.abs(raw(obs)).max() > 1.5
    np.testing.assert_allclose(policy(obs), saturate_physical(raw(obs), phase, vessel), atol=2e-4)
    assert policy.output_units == ("kN", "kN", "kN", "rad", "rad")
    # the exact explainer works on the normalised module inputs: the result must still be additive
    explanation = exact_shap(policy, obs[:3], obs[10:30])
    np.testing.assert_allclose(explanation.reconstruction, policy(obs[:3]), atol=1e-3)
    # DeepExplainer sees the saturation as Linear -> ReLU -> Linear; DeepLIFT still sums to f(x) - E[f]
    deep = deep_shap(policy, obs[:3], obs[10:30])
    np.testing.assert_allclose(deep.reconstruction, policy(obs[:3]), atol=1e-3)
    np.testing.assert_allclose(deep.base_values[0], policy(obs[10:30]).mean(axis=0), atol=1e-3)


class StandInAgent:
    """The agent interface of asvdock.agents.files (actor + normalisation statistics)."""

    def __init__(self, phase):
        torch.manual_seed(1)
        d, k = len(phase.observation_names), len(phase.actions)
        self.phase, self.observation_names = phase.name, phase.observation_names
        self.actor = nn.Sequential(nn.Linear(d, 16), nn.Tanh(), nn.Linear(16, k))
        self.obs_mean, self.obs_var = np.zeros(d), np.full(d, 100.0)
        self.epsilon, self.clip_obs = 1e-8, 10.0

    def raw_action(self, obs):
        norm = np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -10, 10)
        with torch.no_grad():
            return self.actor(torch.as_tensor(norm, dtype=torch.float32)).double().numpy()

    def act(self, obs, deterministic=True):
        return np.clip(self.raw_action(obs), -1, 1)


def test_policy_from_agent_matches_its_raw_action():
    phase = load_phase("LP4")
    agent = StandInAgent(phase)
    obs = states.valid_states(phase, 20, np.random.default_rng(0)).observations
    raw = policy_from_agent(agent, phase, output="raw")
    assert raw.module is not None
    np.testing.assert_allclose(raw(obs), agent.raw_action(obs), atol=1e-5)
    np.testing.assert_allclose(
        policy_from_agent(agent, phase)(obs), saturate_physical(agent.raw_action(obs), phase), atol=1e-3
    )
    with pytest.raises(ValueError, match="observes"):
        policy_from_agent(agent, load_phase("LP5"))


def test_agent_subject_explains_a_variant_agent_on_its_evaluation_phase():
    from asvdock.explain import agent_subject

    agent = StandInAgent(load_phase("LP4"))
    agent.phase = "LP4-precise"
    assert agent_subject(agent).phase.name == "LP4-precise"
    agent.evaluation_phase = "LP4"
    assert agent_subject(agent).phase.name == "LP4"
    assert agent_subject(agent, "LP4-precise").phase.name == "LP4-precise"


# ------------------------------------------------------------------ states
def test_valid_states_follow_table_3_7():
    phase = load_phase("LP4")
    sample = states.valid_states(phase, 300, np.random.default_rng(1))
    assert sample.observations.shape == (300, 9)
    v, r = sample.states[:, 4], sample.states[:, 5]
    assert np.all(np.abs(v) <= 0.05) and np.all(np.abs(r) <= 0.005) and v.std() > 0.02
    offset = sample.states[:, :2] - sample.targets[:, :2]
    assert np.all(np.abs(offset) <= 400.0)
    assert np.all(np.abs(sample.states[:, 3]) <= 0.5)
    assert np.all(sample.observations[:, 6] == 0.0)  # starts in contact are redrawn
    np.testing.assert_allclose(sample.observations[:, 4], v)  # no current: velocity over ground = relative
    headings = np.unique(np.round(sample.targets[:, 2], 6))
    assert len(headings) == 2  # the berth approached with the quay on either side
    sides = analysis.quay_side(phase, sample.targets)
    assert set(sides) == {"port", "starboard"}


def test_summarise_kmeans_keeps_binary_states_and_counts():
    rng = np.random.default_rng(2)
    obs = np.column_stack([rng.normal(0, 300, 500), rng.integers(0, 2, 500), rng.normal(0, 0.003, 500)])
    background = states.summarise(obs, 20, "kmeans")
    assert len(background) == 20 and background.counts.sum() == 500
    assert set(np.unique(background.data[:, 1])) <= {0.0, 1.0}
    assert len(background.unweighted()) == 500
    assert len(states.summarise(obs, 20, "sample")) == 20 and states.summarise(obs, 20, "sample").is_uniform
    with pytest.raises(ValueError, match="summary"):
        states.summarise(obs, 20, "median")


def test_background_and_test_split_and_rollout_source():
    phase = load_phase("LP4")
    sets = states.background_and_test(phase, np.random.default_rng(3), total=200, background_size=20)
    assert len(sets.test.observations) == 40 and len(sets.background) == 20
    agent = StandInAgent(phase)
    rolled = states.background_and_test(
        phase, np.random.default_rng(3), total=60, background_size=None, source="rollout", controller=agent.act
    )
    assert len(rolled.background) == 48 and len(rolled.test.observations) == 12
    with pytest.raises(ValueError, match="controller"):
        states.background_and_test(phase, np.random.default_rng(3), total=60, source="rollout")


def test_run_episode_records_what_the_controller_saw():
    phase = load_phase("LP4")
    start = [500.0, 600.0, 0.3, 0.5, 0.0, 0.0]
    episode = states.run_episode(lambda obs: np.zeros((len(obs), 5)), phase, start, steps=30)
    assert episode.observations.shape == (30, 9) and episode.actions.shape == (30, 5)
    np.testing.assert_allclose(episode.eta[0], start[:3])
    np.testing.assert_allclose(
        episode.observations[0], states.observe(phase, np.array([start]), phase.target_pose[None])[0]
    )
    np.testing.assert_allclose(episode.actions[0], load_vessel().action_mean)


# ------------------------------------------------------------------ analyses and outputs
def test_relative_contribution_eq_3_39():
    values = np.array([[[1.0, 0.0], [-3.0, 0.0]]])
    rc = analysis.relative_contribution(values)
    np.testing.assert_allclose(rc[0, :, 0], [0.25, 0.75])
    np.testing.assert_allclose(rc[0, :, 1], [0.0, 0.0])


def test_side_asymmetry_of_mirrored_tables():
    table = np.array([[1.0, 1.0, 0.5, 0.2, 0.2], [3.0, 1.0, 0.5, 0.6, 0.2]])
    result = analysis.side_asymmetry(table, ("f1", "f2", "f3", "a1", "a2"))
    np.testing.assert_allclose(result["f1-f2"], [0.25 - 0.5, 0.75 - 0.5])
    np.testing.assert_allclose(result["a1-a2"], [0.25 - 0.5, 0.75 - 0.5])


def test_run_writes_every_output_and_exact_reproduces_the_policy(tmp_path):
    phase = load_phase("LP4")
    agent = StandInAgent(phase)
    subject = Subject(policy_from_agent(agent, phase), agent.act, phase, "stand-in")
    summary = run(
        subject,
        tmp_path,
        "exact",
        episode_start=[500, 600, 0.3, 0.5, 0, 0],
        episode_steps=20,
        total=100,
        background_size=10,
        animate_every=10,
    )
    for name in (
        "episode_contributions.gif",
        "general_contribution.csv",
        "general_contribution.png",
        "general_contribution.svg",
        "test_shap.csv",
        "fidelity_test.png",
        "episode_shap.csv",
        "episode_relative.svg",
        "fidelity_episode.png",
        "summary.json",
    ):
        assert (tmp_path / name).stat().st_size > 500, name
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["test"]["states"] == 20 and written["episode"]["steps"] == 20
    for block in (summary["test"], summary["episode"]):
        assert block["max_efficiency_error"] < 1e-3  # kN / rad, float32 network
        assert all(entry["rmse"] < 1e-3 for entry in block["fidelity"].values())
    assert summary["general_contribution"]["l"] == {name: 0.0 for name in phase.actions}


def test_compare_two_agents(tmp_path):
    phase = load_phase("LP4")
    first, second = StandInAgent(phase), StandInAgent(phase)
    torch.manual_seed(9)
    second.actor = nn.Sequential(nn.Linear(9, 16), nn.Tanh(), nn.Linear(16, 5))
    subjects = [
        Subject(policy_from_agent(a, phase), a.act, phase, label)
        for a, label in ((first, "one side"), (second, "both sides"))
    ]
    result = compare(*subjects, tmp_path, total=100, background_size=10)
    assert set(result["agents"]) == {"one side", "both sides"}
    entry = result["agents"]["one side"]
    assert {"all", "quay on port", "quay on starboard", "asymmetry"} <= set(entry)
    assert (tmp_path / "comparison.png").exists() and (tmp_path / "comparison.csv").exists()


def test_shapley_module_methods_dispatch(data):
    x, bg = data
    policy = from_module(small_network(6, 1), names(6), ["a"])
    assert shapley.explain(policy, x, bg, "exact").method == "exact"
    with pytest.raises(ValueError, match="method"):
        shapley.explain(policy, x, bg, "tree")


def test_every_input_of_an_episode_plot_has_its_own_colour():
    """With eleven inputs (a near-field agent) the default cycle would draw y_near in x_tilde's blue."""
    from asvdock.explain.figures import plot_episode
    from asvdock.explain.shapley import Explanation
    from asvdock.sim.observations import STATE_VECTORS

    names = (*STATE_VECTORS["SV1"], "x_near", "y_near")
    values = np.random.default_rng(0).normal(size=(6, len(names), 2))
    explanation = Explanation(
        values=values,
        base_values=np.zeros(2),
        outputs=values.sum(axis=1),
        data=np.zeros((6, len(names))),
        input_names=names,
        output_names=("f1", "a1"),
        output_units=("kN", "rad"),
        method="exact",
        seconds=0.0,
    )
    figure = plot_episode(explanation)
    colours = [tuple(line.get_color()) for line in figure.axes[0].lines]
    assert len(colours) == len(names) == len(set(colours))
