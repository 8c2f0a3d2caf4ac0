"""The simulator with environmental disturbances: off is the plain step bit for bit, the loads enter the
Euler step as tau_env, seeded gusts reproduce, phase files and gym keywords configure them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asvdock.envs.common import build_simulator
from asvdock.model.disturbances import Disturbances, wave_drift_of, wind_load_of
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError

STEPS = 300
N = 8


def trajectory(phase, seed=7, steps=STEPS, **keywords):
    """eta, nu_r, rewards and observations of every step of LP4 under a fixed action sequence."""
    sim = DockingSimulator(phase, N, **keywords)
    sim.reset(np.random.default_rng(seed))
    actions = np.random.default_rng(11).uniform(-1, 1, size=(steps, N, len(phase.actions)))
    rows = {"eta": [], "nu_r": [], "reward": [], "obs": [], "current": []}
    for action in actions:
        obs, reward, _, _, _ = sim.step(action)
        rows["eta"].append(sim.eta.copy())
        rows["nu_r"].append(sim.nu_r.copy())
        rows["reward"].append(reward)
        rows["obs"].append(obs)
        rows["current"].append(sim.current_speed.copy())
    return {key: np.array(value) for key, value in rows.items()}


@pytest.fixture(scope="module")
def lp4():
    return load_phase("LP4")


@pytest.fixture(scope="module")
def plain(lp4):
    return trajectory(lp4)


@pytest.mark.parametrize(
    "keywords",
    [
        {"disturbances": None},
        {"disturbances": Disturbances()},
        {"disturbances": {}},
        {"disturbances": {"wind_direction": 1.0, "wave_period": 12.0, "gust_time_constant": 5.0}},
    ],
)
def test_disturbances_off_are_bit_identical_to_the_plain_simulator(lp4, plain, keywords):
    off = trajectory(lp4, **keywords)
    for key, value in plain.items():
        assert np.array_equal(off[key], value), key


def test_disturbances_on_change_the_trajectory(lp4, plain):
    windy = trajectory(lp4, steps=20, disturbances={"wind_speed": 10.0})
    assert not np.array_equal(windy["eta"], plain["eta"][:20])


def test_loads_enter_the_euler_step_as_tau_env(lp4):
    """From rest at the target, one step with wind and waves differs from the plain one by h M^-1 tau_env."""
    settings = Disturbances(wind_speed=10.0, wind_direction=math.pi / 2, wave_height=0.5, wave_direction=2.0)
    plain_sim, windy = DockingSimulator(lp4, N), DockingSimulator(lp4, N, disturbances=settings)
    states = np.zeros((N, 6))
    states[:, :3] = lp4.target_pose
    states[:, 2] = np.linspace(-3, 3, N)
    action = np.zeros((N, len(lp4.actions)))
    for sim in (plain_sim, windy):
        sim.reset(np.random.default_rng(1), states=states)
        sim.step(action)
    length, beam, frontal, lateral = windy._dimensions
    assert (frontal, lateral) == pytest.approx((168.0, 609.6))
    for i in range(N):
        psi = states[i, 2]
        tau_env = np.add(
            wind_load_of(psi, 0.0, 0.0, 10.0, math.pi / 2, frontal, lateral, length),
            wave_drift_of(psi, 0.5, 2.0, length, beam),
        )
        np.testing.assert_allclose(windy.environment_loads[i], tau_env, rtol=1e-12)
        expected = plain_sim.nu_r[i] + tau_env @ windy.vessel.force_matrix
        np.testing.assert_allclose(windy.nu_r[i], expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(windy.eta, plain_sim.eta)  # the pose moves with the old velocity


def test_seeded_gusty_run_is_reproducible(lp4):
    gusty = {"wind_speed": 8.0, "gust_sigma": 2.0, "gust_time_constant": 20.0, "current_sigma": 0.05}
    first = trajectory(lp4, steps=100, disturbances=gusty)
    again = trajectory(lp4, steps=100, disturbances=gusty)
    other = trajectory(lp4, seed=8, steps=100, disturbances=gusty)
    for key in first:
        assert np.array_equal(first[key], again[key]), key
    assert not np.array_equal(first["eta"], other["eta"])


def test_gusts_and_varying_current_vary_about_their_means(lp4):
    settings = Disturbances(wind_speed=8.0, gust_sigma=1.5, current_sigma=0.1, current_time_constant=50.0)
    sim = DockingSimulator(lp4, 256, disturbances=settings)
    sim.reset(np.random.default_rng(2))
    assert np.all(sim.current_mean == 0.0)  # LP4 has no current: the varying one is about 0, never below
    winds, currents = [], []
    for _ in range(40):
        sim.step(np.zeros((256, len(lp4.actions))))
        winds.append(sim.wind_speed.copy())
        currents.append(sim.current_speed.copy())
    winds, currents = np.array(winds), np.array(currents)
    assert winds.mean() == pytest.approx(8.0, abs=0.2)
    assert winds.std() == pytest.approx(1.5, rel=0.15)
    assert np.all(currents >= 0) and currents.max() > 0.05
    assert np.all(np.abs(np.diff(winds, axis=0)) < 1.5)  # correlated, not white


def test_a_bad_action_leaves_the_processes_alone(lp4):
    sim = DockingSimulator(lp4, 2, disturbances={"wind_speed": 5.0, "gust_sigma": 1.0})
    sim.reset(np.random.default_rng(0))
    gust = sim.gust.copy()
    with pytest.raises(ValueError, match="action contains nan"):
        sim.step(np.full((2, len(lp4.actions)), np.nan))
    assert np.array_equal(sim.gust, gust)


def test_phase_file_disturbances(tmp_path):
    path = tmp_path / "windy.toml"
    path.write_text(
        'extends = "LP4"\nname = "LP4-windy"\n[disturbances]\nwind_speed = 10.0\nwind_direction = 1.5\n'
        "wave_height = 0.5\nwave_period = 6.0\n"
    )
    phase = load_phase(path)
    assert phase.disturbances == Disturbances(wind_speed=10.0, wind_direction=1.5, wave_height=0.5, wave_period=6.0)
    sim = DockingSimulator(phase, 2)
    assert sim.disturbances == phase.disturbances
    assert DockingSimulator(phase, 2, disturbances={"wind_speed": 3.0}).disturbances.wind_speed == 3.0
    assert load_phase("LP4").disturbances is None


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("wind_speed = -2.0", "wind_speed must be >= 0 m/s"),
        ("wave_direction = 90.0", "wave_direction is in radians"),
        ("wave_height = nan", "wave_height must be finite"),
        ("wave_period = 0.0", "wave_period must be > 0 s"),
        ("gust = 1.0", "disturbances: unknown key 'gust'"),
    ],
)
def test_phase_file_refuses_bad_disturbances(tmp_path, table, message):
    path = tmp_path / "bad.toml"
    path.write_text(f'extends = "LP4"\nname = "bad"\n[disturbances]\n{table}\n')
    with pytest.raises(ConfigError, match=message):
        load_phase(path)


def test_build_simulator_keyword():
    sim = build_simulator("LP4", 3, None, None, None, disturbances={"wave_height": 1.0, "wave_direction": 0.5})
    assert sim.disturbances == Disturbances(wave_height=1.0, wave_direction=0.5)
    assert build_simulator("LP4", 3, None, None, None).disturbances is None
    with pytest.raises(ValueError, match="gust_sigma must be >= 0 m/s"):
        build_simulator("LP4", 3, None, None, None, disturbances={"gust_sigma": -1.0})


def test_gym_make_runs_a_phase_file_with_disturbances(tmp_path):
    import gymnasium as gym

    import asvdock  # noqa: F401 - registers the ids

    path = tmp_path / "windy.toml"
    path.write_text('extends = "LP4"\nname = "LP4-windy"\n[disturbances]\nwind_speed = 10.0\ngust_sigma = 1.0\n')
    runs = []
    for _ in range(2):
        env = gym.make("asvdock/LP4-v0", phase=str(path))
        env.reset(seed=3)
        runs.append([env.step(np.zeros(env.action_space.shape, dtype=np.float32))[0] for _ in range(5)])
        assert env.unwrapped.simulator.disturbances.wind_speed == 10.0
        env.close()
    assert np.array_equal(np.array(runs[0]), np.array(runs[1]))


def test_gym_make_takes_the_disturbances_keyword():
    import gymnasium as gym

    env = gym.make("asvdock/LP4-v0", disturbances={"wind_speed": 10.0, "wind_direction": 1.0})
    env.reset(seed=0)
    env.step(env.action_space.sample() * 0)
    assert env.unwrapped.simulator.disturbances is not None
    with pytest.raises(Exception, match="wind_speed"):
        gym.make("asvdock/LP4-v0", disturbances={"wind_speed": -1.0})


def test_a_zero_episode_length_of_the_vector_env_is_refused_not_the_default():
    from asvdock.envs import DockingVectorEnv

    with pytest.raises(ValueError, match="max_episode_steps must be at least 1, got 0"):
        DockingVectorEnv(2, phase="LP4", max_episode_steps=0)


DRAWN = {
    "wind_speed": [0.0, 12.0],
    "wind_direction": [-math.pi, math.pi],
    "gust_sigma": [0.0, 2.0],
    "wave_height": [0.0, 1.2],
    "wave_direction": [-math.pi, math.pi],
}


def test_ranges_are_drawn_per_episode_and_held_through_it(lp4):
    sim = DockingSimulator(lp4, 64, disturbances=DRAWN)
    sim.reset(np.random.default_rng(5))
    drawn = {name: values.copy() for name, values in sim.conditions.items()}
    for name, (low, high) in DRAWN.items():
        assert np.all((drawn[name] >= low) & (drawn[name] <= high)), name
        assert np.ptp(drawn[name]) > 0.5 * (high - low), name  # one draw per vessel, spread over the range
    for _ in range(5):
        sim.step(np.zeros((64, len(lp4.actions))))
    for name in DRAWN:
        assert np.array_equal(sim.conditions[name], drawn[name]), name  # held through the episode
    sim.reset(np.random.default_rng(6), indices=np.arange(4))
    for name in DRAWN:
        assert not np.array_equal(sim.conditions[name][:4], drawn[name][:4]), name  # new episodes, new draws
        assert np.array_equal(sim.conditions[name][4:], drawn[name][4:]), name


def test_each_vessel_meets_its_own_drawn_wind_and_waves(lp4):
    """From rest at the target: every vessel's tau_env is the hand formula of its own episode's draws."""
    settings = dict(DRAWN, gust_sigma=0.0)
    sim = DockingSimulator(lp4, N, disturbances=settings)
    states = np.zeros((N, 6))
    states[:, :3] = lp4.target_pose
    sim.reset(np.random.default_rng(3), states=states)
    sim.step(np.zeros((N, len(lp4.actions))))
    length, beam, frontal, lateral = sim._dimensions
    c = sim.conditions
    for i in range(N):
        psi = states[i, 2]
        tau_env = np.add(
            wind_load_of(psi, 0.0, 0.0, c["wind_speed"][i], c["wind_direction"][i], frontal, lateral, length),
            wave_drift_of(psi, c["wave_height"][i], c["wave_direction"][i], length, beam),
        )
        np.testing.assert_allclose(sim.environment_loads[i], tau_env, rtol=1e-12)
    assert np.ptp(sim.environment_loads[:, 1]) > 10.0  # [kN]: the vessels' loads differ


def test_drawn_run_is_reproducible_and_the_gusts_follow_each_sigma(lp4):
    first = trajectory(lp4, steps=50, disturbances=DRAWN)
    again = trajectory(lp4, steps=50, disturbances=DRAWN)
    for key in first:
        assert np.array_equal(first[key], again[key]), key
    sim = DockingSimulator(lp4, 512, disturbances={"wind_speed": 10.0, "gust_sigma": [0.0, 3.0]})
    sim.reset(np.random.default_rng(4))
    winds = []
    for _ in range(200):
        sim.step(np.zeros((512, len(lp4.actions))))
        winds.append(sim.wind_speed.copy())
    spread = np.array(winds).std(axis=0)
    sigma = sim.conditions["gust_sigma"]
    assert np.corrcoef(sigma, spread)[0, 1] > 0.8  # each vessel's gusts have its own drawn sigma
    assert spread[sigma < 0.3].mean() < 0.4 and spread[sigma > 2.7].mean() > 1.5


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"wind_speed": [12.0, 2.0]}, "wind_speed range [low, high] has low > high"),
        ({"wind_speed": [1.0, 2.0, 3.0]}, "wind_speed must be a number or a range [low, high]"),
        ({"wave_height": [-1.0, 1.0]}, "wave_height must be >= 0 m"),
        ({"wind_direction": [0.0, 360.0]}, "wind_direction is in radians"),
        ({"gust_sigma": ["a", 1.0]}, "gust_sigma must be a number or a range"),
        ({"wave_period": [6.0, 9.0]}, "wave_period must be a number, got"),
    ],
)
def test_bad_ranges_are_refused(settings, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        Disturbances(**settings)
