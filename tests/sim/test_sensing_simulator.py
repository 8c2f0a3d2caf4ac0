"""The simulator with sensing: off is the plain simulator bit for bit; on, the agent and the classical controller
see the observer's estimate while the truth, the rewards, info and the metrics are untouched; seeded noise
reproduces; phase files, gym keywords and the command line configure it with one-line errors."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from typer.testing import CliRunner

import asvdock.envs  # noqa: F401 - registers the environments
from asvdock.agents.controllers import constant_controller
from asvdock.cli import app
from asvdock.evaluation.rollout import evaluate
from asvdock.model.sensing import Sensing
from asvdock.sim.observations import fill_observations
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError

N, STEPS = 8, 150
NOISY = {"gnss_sigma_m": 0.5, "gnss_bias_sigma_m": 0.3, "heading_sigma_deg": 0.5, "gnss_dropout_probability": 0.02}


def trajectory(phase, seed=7, steps=STEPS, **keywords):
    """The true state, rewards, observations and info of every step under a fixed action sequence."""
    sim = DockingSimulator(phase, N, **keywords)
    rows = {"obs": [sim.reset(np.random.default_rng(seed))], "eta": [], "nu_r": [], "reward": [], "info_eta": []}
    actions = np.random.default_rng(11).uniform(-1, 1, size=(steps, N, len(phase.actions)))
    for action in actions:
        obs, reward, _, _, info = sim.step(action)
        rows["obs"].append(obs)
        rows["eta"].append(sim.eta.copy())
        rows["nu_r"].append(sim.nu_r.copy())
        rows["reward"].append(reward)
        rows["info_eta"].append(info["eta"])
    return {key: np.array(value) for key, value in rows.items()}


@pytest.fixture(scope="module")
def lp4():
    return load_phase("LP4")


@pytest.fixture(scope="module")
def plain(lp4):
    return trajectory(lp4)


@pytest.fixture(scope="module")
def noisy(lp4):
    return trajectory(lp4, sensing=NOISY)


@pytest.mark.parametrize("sensing", [None, Sensing(), {}, {"gnss_bias_time_constant_s": 50.0}])
def test_sensing_off_is_bit_identical_to_the_plain_simulator(lp4, plain, sensing):
    off = trajectory(lp4, sensing=sensing)
    for key, value in plain.items():
        assert np.array_equal(off[key], value), key
    assert DockingSimulator(lp4, 1, sensing=sensing).navigation is None


def test_sensing_changes_what_is_seen_not_the_truth_nor_the_rewards(plain, noisy):
    for key in ("eta", "nu_r", "reward", "info_eta"):  # the actions are fixed: the truth is the plain one
        assert np.array_equal(noisy[key], plain[key]), key
    assert not np.array_equal(noisy["obs"], plain["obs"])
    velocity = slice(3, 6)  # u, v, r: the estimated velocity near the true one
    assert np.abs(noisy["obs"][..., velocity] - plain["obs"][..., velocity]).max() < 0.2


def test_the_agent_sees_the_estimate_and_info_keeps_the_truth(lp4):
    sim = DockingSimulator(lp4, N, sensing=NOISY)
    sim.reset(np.random.default_rng(3))
    for _ in range(40):
        obs, _, _, _, info = sim.step(np.zeros((N, len(lp4.actions))))
    estimate = sim.estimate
    np.testing.assert_array_equal(obs, fill_observations(estimate, lp4.observation_names))
    seen = sim.scene.measure(sim.navigation.eta_hat, sim.navigation.nu_hat, sim.target, sim.harbour_index)
    np.testing.assert_array_equal(obs[:, 0], seen.x_tilde)
    np.testing.assert_array_equal(info["eta"], sim.eta)
    np.testing.assert_array_equal(info["estimate_eta"], sim.navigation.eta_hat)
    error = np.hypot(*(sim.navigation.eta_hat[:, :2] - sim.eta[:, :2]).T)
    np.testing.assert_allclose(info["estimate_error_m"], error)
    assert 0.0 < info["estimate_error_m"].max() < 3.0
    eta, nu = sim.seen_state()
    np.testing.assert_array_equal(eta, sim.navigation.eta_hat)
    np.testing.assert_array_equal(nu, sim.navigation.nu_hat)


@pytest.mark.parametrize(("name", "zone"), [("LP4", False), ("LP5", True)])
def test_the_estimate_is_measured_without_the_speed_zone_unless_it_is_observed(name, zone):
    """LP4 observes neither h nor zone_gap: its estimate is measured without the speed zone, to the
    observations a full measurement gives; LP5 observes h: measured with it."""
    phase = load_phase(name)
    sim = DockingSimulator(phase, N, sensing=NOISY)
    rng = np.random.default_rng(6)
    sim.reset(rng)
    for action in np.random.default_rng(7).uniform(-1, 1, size=(20, N, len(phase.actions))):
        obs, _, terminated, _, _ = sim.step(action)
        if terminated.any():
            sim.reset(rng, np.flatnonzero(terminated))
            obs = sim.observations()
    assert np.isnan(sim.estimate.measurements.h).all() != zone
    nav = sim.navigation
    sim.estimate.measurements = sim.scene.measure(nav.eta_hat, nav.nu_hat, sim.target, sim.harbour_index)
    np.testing.assert_array_equal(obs, sim.observations())


def test_a_partial_reset_measures_the_new_estimates_as_a_full_measurement_does():
    """Two vessels restarted on the quay's fenders: only their estimates are measured, to the numbers of a
    measurement of all (the fender rule applied to them), the others' measurements kept."""
    phase = load_phase("LP1-a", overrides={"fender_speed": 0.3})
    sim = DockingSimulator(phase, N, sensing={"gnss_sigma_m": 0.05, "heading_sigma_deg": 0.1})
    rng = np.random.default_rng(4)
    sim.reset(rng)
    for action in np.random.default_rng(5).uniform(-1, 1, size=(5, N, len(phase.actions))):
        sim.step(action)
    x, y, psi = sim.harbours[0].berths[0].pose
    starboard = psi + np.pi / 2  # 1.25 m to starboard of the berth: the safety hull on the fenders
    state = [x - 1.25 * np.cos(starboard), y - 1.25 * np.sin(starboard), psi, 0.0, 0.0, 0.0]
    restarted = np.array([1, 4])
    sim.reset(rng, restarted, states=np.array([state, state]))
    partial = sim.estimate.measurements
    sim.estimate.remeasure()
    full = sim.estimate.measurements
    assert partial is not full and partial.fender[restarted].all() and not partial.l[restarted].any()
    np.testing.assert_array_equal(partial.table, full.table)
    np.testing.assert_array_equal(partial.f_a, full.f_a)
    np.testing.assert_array_equal(partial.fender, full.fender)


def test_a_seeded_noisy_run_is_reproducible(lp4, noisy):
    again = trajectory(lp4, sensing=NOISY)
    assert all(np.array_equal(again[key], noisy[key]) for key in noisy)
    other = trajectory(lp4, seed=8, sensing=NOISY)
    assert not np.array_equal(other["obs"], noisy["obs"])


def test_metrics_use_the_truth_while_the_classical_controller_sees_the_estimate(lp4):
    settings = {"episodes": 4, "seed": 2, "max_steps": 60}
    blind = constant_controller([0.3, 0.3, 0.0, 0.0, 0.0])
    plain, noisy = (evaluate(blind, lp4, sensing=sensing, **settings) for sensing in (None, NOISY))
    assert json.dumps(plain.records) == json.dumps(noisy.records)  # actions blind to the estimate: same truth
    assert noisy.settings["sensing"] == NOISY
    classical_plain, classical_noisy = (evaluate("classical", lp4, sensing=s, **settings) for s in (None, NOISY))
    assert classical_plain.records != classical_noisy.records
    assert evaluate("classical", lp4, **settings).records == classical_plain.records


def test_phase_files_and_gym_keywords_configure_sensing(tmp_path):
    path = tmp_path / "noisy.toml"
    path.write_text('extends = "LP4"\nname = "LP4-noisy"\n[sensing]\ngnss_sigma_m = 1.0\nheading_sigma_deg = 0.5\n')
    phase = load_phase(path)
    assert phase.sensing == Sensing(gnss_sigma_m=1.0, heading_sigma_deg=0.5)
    assert DockingSimulator(phase, 2).navigation.settings == phase.sensing
    assert DockingSimulator(phase, 2, sensing={"gnss_sigma_m": 2.0}).navigation.settings.gnss_sigma_m == 2.0
    assert load_phase("LP4").sensing is None
    env = gym.make("asvdock/LP4-v0", sensing={"gnss_sigma_m": 0.5})
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert {"estimate_eta", "estimate_nu", "estimate_error_m", "estimate_heading_error", "gnss_dropout"} <= set(info)
    with pytest.raises(ConfigError, match=r"^sensing: heading_sigma_deg: must be at most 45.0, got 60.0$"):
        gym.make("asvdock/LP4-v0", sensing={"heading_sigma_deg": 60.0})
    path.write_text('extends = "LP4"\nname = "bad"\n[sensing]\ngnss_sigma = 1.0\n')
    with pytest.raises(ConfigError, match=r"sensing.gnss_sigma: unknown field; did you mean 'gnss_sigma_m'\?"):
        load_phase(path)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--gnss", "-1"], "error: --gnss: gnss_sigma_m: must be at least 0.0, got -1.0"),
        (["--gnss-dropout", "1.5", "10"], "error: --gnss-dropout: gnss_dropout_probability: must be at most 1.0"),
        (["--heading-noise", "nan"], "error: --heading-noise: heading_sigma_deg: must be a finite number"),
    ],
)
def test_the_command_line_refuses_bad_sensing_in_one_line(tmp_path, options, message):
    command = ["evaluate", "classical", "--phase", "LP4", "--episodes", "1", "--out", str(tmp_path), *options]
    result = CliRunner().invoke(app, command)
    assert result.exit_code == 2
    assert result.output.strip().splitlines()[-1].startswith(message)
