"""Model error (issue 30 item 3, docs/model.md "Model error"): the ``[uncertainty]`` table, the plant drawn per
episode and vessel, its dynamics against hand-computed values, and the nominal model kept by the rest."""

from __future__ import annotations

import io
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import asvdock  # noqa: F401 - registers the ids
from asvdock.control.controller import ClassicalController
from asvdock.envs.common import build_simulator
from asvdock.envs.sb3 import SB3VecEnv
from asvdock.envs.vector import DockingVectorEnv
from asvdock.evaluation.rollout import evaluate
from asvdock.model.plant import Plant, PlantFactors, shorthand, uncertainty_from
from asvdock.model.vessel import euler_step_of, load_vessel, thrust_of
from asvdock.safety import ContactShield
from asvdock.util.config import ConfigError, data_path
from conftest import cached_phase

M_SURGE = 6.767e3
"""[t] M_11 of the bundled vessel: surge is decoupled from sway and yaw in M and D."""


def _vessel_file(tmp_path, table: str):
    path = tmp_path / "vessel.toml"
    path.write_text(data_path("vessel.toml").read_text() + "\n[uncertainty]\n" + table + "\n")
    return path


def _at_rest(model_error, n=1):
    """A simulator of n vessels at rest at LP4's target (no current), with ``model_error``."""
    sim = build_simulator("LP4", n, None, None, None, model_error=model_error)
    sim.reset(np.random.default_rng(0), states=np.tile([*sim.phase.target_pose, 0.0, 0.0, 0.0], (n, 1)))
    return sim


FULL_AHEAD = np.array([[1.0, 1.0, 0.0, 0.0, 0.0]])
"""LP4's normalised action of f1 = f2 = 100 kN at alpha = 0, f3 = 0: tau = [200 kN, 0, 0]."""


# --------------------------------------------------------------------------- the table
def test_the_vessel_file_reads_its_uncertainty_table(tmp_path):
    table = (
        "mass_diagonal = [{ uniform = [0.9, 1.1] }, { normal_sigma = 0.05 }, { uniform = [1.0, 1.0] }]\n"
        "damping = { uniform = [0.8, 1.2] }\nforce_limits_each = [{ uniform = [0.7, 1.0] }, "
        "{ uniform = [0.7, 1.0] }, { uniform = [1.0, 1.0] }]\nthrust_time_constant = [0.5, 2.0]"
    )
    u = load_vessel(_vessel_file(tmp_path, table)).uncertainty
    assert u.mass is None and u.mass_diagonal[1].normal_sigma == 0.05 and u.damping.uniform == (0.8, 1.2)
    assert u.force_limits_each[0].uniform == (0.7, 1.0) and u.thrust_time_constant == (0.5, 2.0)
    assert load_vessel().uncertainty is None


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("mas = { uniform = [0.9, 1.1] }", r"vessel.toml: uncertainty.mas: unknown field; did you mean 'mass'\?"),
        ("mass = { uniform = [0.0, 1.1] }", r"vessel.toml: uncertainty.mass.uniform: a factor must be positive"),
        ("mass = { uniform = [1.2, 1.1] }", r"uncertainty.mass.uniform: lower bound 1.2 exceeds upper bound 1.1"),
        ("damping = { normal_sigma = nan }", r"uncertainty.damping.normal_sigma: must be a finite number"),
        ("damping = { normal_sigma = 0.5 }", r"uncertainty.damping.normal_sigma: must be at most 0.333"),
        ("damping = { normal_sigma = -0.1 }", r"uncertainty.damping.normal_sigma: must be more than 0"),
        ("mass = {}", r"uncertainty.mass: give one of uniform = \[low, high\] or normal_sigma"),
        ("mass = { uniform = [1, 1], normal_sigma = 0.1 }", r"give one of uniform"),
        ("mass = { uniform = [1.0, 1.0] }\nmass_diagonal = []", r"uncertainty.mass_diagonal: too few items"),
        (
            "force_limits = { uniform = [1.0, 1.0] }\nforce_limits_each = "
            "[{ uniform = [1.0, 1.0] }, { uniform = [1.0, 1.0] }, { uniform = [1.0, 1.0] }]",
            r"uncertainty: give force_limits or force_limits_each, not both",
        ),
        ("thrust_time_constant = [-0.5, 1.0]", r"uncertainty.thrust_time_constant: a time constant is at least 0 s"),
    ],
)
def test_a_bad_uncertainty_table_names_the_file_and_field(tmp_path, table, message):
    with pytest.raises(ConfigError, match=message):
        load_vessel(_vessel_file(tmp_path, table))


def test_the_model_error_option_takes_a_fraction_or_a_table():
    u = shorthand(0.2)
    assert u.mass.uniform == u.damping.uniform == u.force_limits.uniform == (0.8, 1.2)
    assert u.thrust_time_constant is None and shorthand(0.0) is None
    assert uncertainty_from({"mass": {"uniform": [0.9, 1.0]}}).mass.uniform == (0.9, 1.0)
    with pytest.raises(ConfigError, match=r"model_error: mass.uniform: lower bound"):
        uncertainty_from({"mass": {"uniform": [1.1, 1.0]}})
    for bad in (-0.1, 0.95, True, "0.1"):
        with pytest.raises(ValueError, match="model_error"):
            uncertainty_from(bad)


# --------------------------------------------------------------------------- drawing
def test_factors_are_drawn_in_their_ranges_per_vessel_and_per_episode():
    table = {
        "mass": {"uniform": [0.8, 1.2]},
        "damping_diagonal": [{"uniform": [0.5, 0.6]}, {"normal_sigma": 0.1}, {"uniform": [2.0, 2.0]}],
        "force_limits": {"uniform": [0.7, 0.9]},
        "thrust_time_constant": [1.0, 3.0],
    }
    sim = build_simulator("LP4", 200, None, None, None, model_error=table)
    rng = np.random.default_rng(1)
    sim.reset(rng)
    first = PlantFactors(*(np.copy(array) for array in sim.plant_factors))
    mass, damping, force, constant = first
    assert np.all((mass >= 0.8) & (mass <= 1.2)) and np.all(mass == mass[:, :1])  # one factor, whole matrix
    assert len(np.unique(mass[:, 0])) == 200  # per vessel
    assert np.all((damping[:, 0] >= 0.5) & (damping[:, 0] <= 0.6)) and np.all(damping[:, 2] == 2.0)
    assert np.all(np.abs(damping[:, 1] - 1.0) <= 0.3 + 1e-12) and 0.05 < np.std(damping[:, 1]) < 0.15
    assert np.all((force >= 0.7) & (force <= 0.9)) and np.all(force == force[:, :1])
    assert np.all((constant >= 1.0) & (constant <= 3.0))
    # the plant is built from them: M_i = k_i M, limits k_i [low, high], a = 1 - exp(-h / T)
    v = sim.vessel
    np.testing.assert_allclose(sim.plant.force_matrix[7], np.linalg.inv(mass[7, 0] * v.mass).T, rtol=1e-12)
    np.testing.assert_allclose(sim.plant.force_high[7], force[7] * [100.0, 100.0, 50.0], rtol=1e-15)
    np.testing.assert_allclose(sim.plant.force_low[7], force[7] * [-70.0, -70.0, -50.0], rtol=1e-15)
    np.testing.assert_allclose(sim.plant.thrust_response, 1.0 - np.exp(-1.0 / constant), rtol=1e-12)
    sim.reset(rng, indices=np.array([3, 5]))  # new episodes of two vessels: only theirs are drawn again
    changed = np.flatnonzero(sim.plant_factors.mass[:, 0] != first.mass[:, 0])
    assert list(changed) == [3, 5]


def test_without_uncertainty_nothing_is_drawn_and_the_plant_is_nominal():
    sim = build_simulator("LP4", 3, None, None, None)
    rng = np.random.default_rng(2)
    sim.reset(rng)
    state = rng.bit_generator.state
    same = np.random.default_rng(2)
    build_simulator("LP4", 3, None, None, None, model_error=0.0).reset(same)
    assert same.bit_generator.state == state  # model_error 0: no draw either
    v = sim.vessel
    assert np.all(sim.plant.velocity_matrix == v.velocity_matrix) and np.all(sim.plant.force_matrix == v.force_matrix)
    assert np.all(np.isinf(sim.plant.force_high)) and np.all(sim.plant.thrust_response == 1.0)


# --------------------------------------------------------------------------- dynamics, hand-computed
def test_a_vessel_k_times_as_heavy_accelerates_one_kth_as_fast():
    # From rest, one Euler step of h = 1 s: u_1 = h X / M_11 (D nu = 0), X = 2 x 100 kN.
    nominal, heavy = _at_rest(None), _at_rest({"mass": {"uniform": [2.5, 2.5]}})
    for sim in (nominal, heavy):
        sim.step(FULL_AHEAD)
    assert nominal.nu_r[0, 0] == pytest.approx(200.0 / M_SURGE, rel=1e-12)  # 0.029555 m/s
    assert heavy.nu_r[0, 0] == pytest.approx(200.0 / (2.5 * M_SURGE), rel=1e-12)
    np.testing.assert_allclose(heavy.nu_r[0, 1:], 0.0, atol=1e-15)


def test_damping_and_force_limit_factors_act_as_stated():
    # Second step from rest: u_2 = u_1 + h (X - k_D D_11 u_1) / M_11; a force-limit factor 0.6 caps f1, f2 at 60 kN.
    damped = _at_rest({"damping": {"uniform": [3.0, 3.0]}})
    limited = _at_rest({"force_limits": {"uniform": [0.6, 0.6]}})
    for _ in range(2):
        damped.step(FULL_AHEAD)
    limited.step(FULL_AHEAD)
    u1 = 200.0 / M_SURGE
    assert damped.nu_r[0, 0] == pytest.approx(u1 + (200.0 - 3.0 * 77.07 * u1) / M_SURGE, rel=1e-12)
    assert limited.nu_r[0, 0] == pytest.approx(120.0 / M_SURGE, rel=1e-12)
    np.testing.assert_array_equal(limited.thrust_force[0], [60.0, 60.0, 0.0])


def test_the_thrust_lag_follows_its_first_order_step_response():
    # T = 2 s, h = 1 s: a = 1 - exp(-1/2); after step k the delivered force is 100 (1 - exp(-k / 2)) kN.
    sim = _at_rest({"thrust_time_constant": [2.0, 2.0]})
    delivered = []
    for _ in range(4):
        sim.step(FULL_AHEAD)
        delivered.append(sim.thrust_force[0, 0])
    expected = [100.0 * (1.0 - math.exp(-k / 2.0)) for k in range(1, 5)]  # 39.35, 63.21, 77.69, 86.47 kN
    np.testing.assert_allclose(delivered, expected, rtol=1e-12)
    sim.reset(np.random.default_rng(0), states=np.array([[*sim.phase.target_pose, 0, 0, 0]]))
    assert np.all(sim.thrust_force == 0.0)  # a new episode starts with idle thrusters


def test_without_uncertainty_the_step_is_the_nominal_model_to_the_bit():
    # The plant path of the simulator equals the nominal functions the step used before model error existed.
    sim = build_simulator("LP4", 6, None, None, None)
    rng = np.random.default_rng(4)
    sim.reset(rng)
    eta, nu_r, v = sim.eta.copy(), sim.nu_r.copy(), sim.vessel
    for _ in range(30):
        action = rng.uniform(-1.3, 1.3, (6, 5))
        physical = sim.physical_action(action)
        sim.step(action)
        for i in range(6):
            tau = thrust_of(*physical[i], v.thrust_matrix)
            pose, velocity = euler_step_of(
                tuple(eta[i]), tuple(nu_r[i]), tau, 0.0, 0.0, v.velocity_matrix, v.force_matrix, v.time_step
            )
            eta[i], nu_r[i] = pose, velocity
        assert np.array_equal(sim.eta, eta) and np.array_equal(sim.nu_r, nu_r)


# --------------------------------------------------------------------------- evaluations
def test_a_vessel_file_without_uncertainty_evaluates_as_the_bundled_vessel(tmp_path):
    path = tmp_path / "same.toml"
    path.write_text(data_path("vessel.toml").read_text())
    options = {"episodes": 4, "seed": 3, "max_steps": 60}
    bundled = evaluate("classical", "LP4", **options)
    copy = evaluate("classical", "LP4", vessel=path, **options)
    zero = evaluate("classical", "LP4", model_error=0.0, **options)
    assert copy.records == bundled.records == zero.records
    assert copy.settings["vessel"]["file"] == str(path) and len(copy.settings["vessel"]["sha256"]) == 64
    assert "vessel" not in bundled.settings and "model_error" not in bundled.settings


def test_seeded_evaluations_with_model_error_are_reproducible():
    options = {"episodes": 4, "max_steps": 80, "model_error": 0.3}
    first, again = evaluate("classical", "LP4", seed=1, **options), evaluate("classical", "LP4", seed=1, **options)
    other = evaluate("classical", "LP4", seed=2, **options)
    assert first.records == again.records and first.records != other.records
    nominal = evaluate("classical", "LP4", seed=1, episodes=4, max_steps=80)
    start = [f"start_{k}" for k in ("x", "y", "psi", "u", "v", "r")]
    assert [[r[c] for c in start] for r in first.records] == [[r[c] for c in start] for r in nominal.records]
    assert first.records != nominal.records  # the same starts, another plant
    assert first.settings["model_error"]["mass"] == {"uniform": (0.7, 1.3)}


def test_the_shield_the_controller_and_the_action_map_keep_the_nominal_model():
    nominal = build_simulator(cached_phase("LP4"), 8, None, None, None)
    drawn = build_simulator(cached_phase("LP4"), 8, None, None, None, model_error=0.4)
    rng = np.random.default_rng(0)
    nominal.reset(np.random.default_rng(6))
    drawn.reset(rng, states=np.hstack([nominal.eta, nominal.nu_r]), targets=nominal.target)
    assert not np.allclose(drawn.plant.force_matrix, nominal.vessel.force_matrix)  # the plant differs
    assert np.array_equal(drawn.vessel.mass, nominal.vessel.mass)  # the belief does not
    action = rng.uniform(-1, 1, (8, 5))
    assert np.array_equal(drawn.physical_action(action), nominal.physical_action(action))
    shield, reference = ContactShield(drawn), ContactShield(nominal)
    assert np.array_equal(shield.stiffness, reference.stiffness)
    for a, b in zip(shield._kernel_constants[2], reference._kernel_constants[2], strict=True):
        assert np.array_equal(a, b)  # thrust, velocity and force matrices, h: the nominal vessel's
    assert np.array_equal(shield.stops_safely(action), reference.stops_safely(action))
    assert np.array_equal(ClassicalController(cached_phase("LP4")).vessel.mass, drawn.vessel.mass)


def test_an_env_with_model_error_restores_its_plant_exactly():
    def make() -> SB3VecEnv:
        return SB3VecEnv(DockingVectorEnv(4, phase="LP3", max_episode_steps=15, model_error=0.3))

    original = make()
    original.seed(5)
    original.reset()
    rng = np.random.default_rng(0)
    for _ in range(20):  # past a round of autoresets: new plants drawn
        original.step(rng.uniform(-1, 1, (4, 4)))
    arrays, meta = original.get_state()
    assert (
        "simulator.plant.0" in arrays and "simulator.plant_factors.0" in arrays and "simulator.thrust_force" in arrays
    )
    stream = io.BytesIO()
    np.savez(stream, **arrays)
    stream.seek(0)
    with np.load(stream, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    restored = make()
    restored.seed(99)
    restored.set_state(arrays, json.loads(json.dumps(meta)))
    assert isinstance(restored.env.simulator.plant, Plant)
    for _ in range(40):
        actions = rng.uniform(-1, 1, (4, 4))
        (obs_a, reward_a, done_a, _), (obs_b, reward_b, done_b, _) = (env.step(actions) for env in (original, restored))
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(reward_a, reward_b)
        np.testing.assert_array_equal(done_a, done_b)
    np.testing.assert_array_equal(original.env.simulator.plant.force_matrix, restored.env.simulator.plant.force_matrix)


def test_gym_make_takes_a_vessel_file_and_a_model_error(tmp_path):
    path = _vessel_file(tmp_path, "thrust_time_constant = [2.0, 2.0]")
    env = gym.make("asvdock/LP3-v0", vessel=str(path))
    env.reset(seed=0)
    env.step(np.ones(4, dtype=np.float32))
    assert env.unwrapped.simulator.thrust_force[0, 0] == pytest.approx(100.0 * (1.0 - math.exp(-0.5)), rel=1e-12)
    shorthand_env = gym.make("asvdock/LP3-v0", vessel=str(path), model_error=0.2)
    assert shorthand_env.unwrapped.simulator.vessel.uncertainty == shorthand(0.2)  # replaces the file's table
