"""The vessel model of docs/model.md section 2: allocation, limits, Euler step, current."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asvdock.model.vessel import current_in_body, euler_step, load_vessel, thrust, velocity_over_ground
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError, data_path
from conftest import cached_phase


def spec_tau(f1, f2, f3, a1, a2):
    """tau(alpha, f) exactly as printed in spec section 2."""
    T = np.array(
        [
            [np.cos(a1), np.cos(a2), 0.0],
            [np.sin(a1), np.sin(a2), 1.0],
            [-35 * np.sin(a1) - 7 * np.cos(a1), -35 * np.sin(a2) + 7 * np.cos(a2), 35.0],
        ]
    )
    return T @ np.array([f1, f2, f3])


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-70, 100),
    st.floats(-70, 100),
    st.floats(-50, 50),
    st.floats(-np.pi / 2, np.pi / 2),
    st.floats(-np.pi / 2, np.pi / 2),
)
def test_thrust_allocation_matches_spec(vessel_params, f1, f2, f3, a1, a2):
    tau = thrust(vessel_params, np.array([[f1, f2, f3, a1, a2]]))[0]
    np.testing.assert_allclose(tau, spec_tau(f1, f2, f3, a1, a2), rtol=1e-12, atol=1e-9)


@pytest.fixture(scope="module")
def vessel_params():
    return load_vessel()


def test_thesis_vessel_parameters(vessel_params):
    v = vessel_params
    assert v.mass[0, 0] == 6.767e3 and v.mass[1, 2] == -3.403e4 and v.mass[2, 2] == 4.445e6
    assert v.damping[0, 0] == 7.707e1 and v.damping[2, 1] == -6.726e2 and v.damping[2, 2] == 3.850e5
    np.testing.assert_allclose(v.action_low, [-70, -70, -50, -np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(v.action_high, [100, 100, 50, np.pi / 2, np.pi / 2])
    expected = [(41.91, 0), (20.966, 7.7), (-41.91, 7.7), (-41.91, -7.7), (20.966, -7.7)]
    for point in expected:
        assert np.min(np.linalg.norm(v.safety_hull - point, axis=1)) < 1e-9
    assert v.time_step == 1.0


def run(vessel, steps, action, state=(0, 0, 0, 0, 0, 0), current=(0.0, 0.0)):
    eta = np.array([state[:3]], dtype=float)
    nu_r = np.array([state[3:]], dtype=float)
    tau = thrust(vessel, np.array([action], dtype=float))
    history = []
    for _ in range(steps):
        eta, nu_r = euler_step(vessel, eta, nu_r, tau, current)
        history.append((eta.copy(), nu_r.copy()))
    return history


def test_full_ahead_surge_settles_at_2_595(vessel_params):
    # Policy action f1 = f2 = 1 (100 kN), alpha = 0, through the same mapping the envs use.
    sim = DockingSimulator(cached_phase("LP4"), 1, vessel_params)
    physical = sim.physical_action(np.array([[1.0, 1.0, 0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(physical, [[100, 100, 0, 0, 0]])
    history = run(vessel_params, 3000, physical[0])
    u, v, r = history[-1][1][0]
    assert u == pytest.approx(200 / 77.07, rel=1e-6)
    assert u == pytest.approx(2.595, abs=5e-4)
    assert abs(v) < 1e-9 and abs(r) < 1e-12


def test_kinetic_energy_never_grows_without_thrust(vessel_params):
    rng = np.random.default_rng(3)
    M = vessel_params.mass
    for _ in range(20):
        state = np.concatenate([rng.uniform(-500, 500, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(-3, 3, 2), [0]])
        state[5] = rng.uniform(-0.05, 0.05)
        history = run(vessel_params, 300, [0, 0, 0, 0, 0], state)
        energies = [0.5 * nu[0] @ M @ nu[0] for _, nu in history]
        energies.insert(0, 0.5 * state[3:] @ M @ state[3:])
        assert np.all(np.diff(energies) <= 1e-12 * energies[0])


def test_positive_tunnel_force_turns_bow_to_starboard(vessel_params):
    history = run(vessel_params, 20, [0, 0, 50, 0, 0])
    r = np.array([nu[0, 2] for _, nu in history])
    psi = np.array([eta[0, 2] for eta, _ in history])
    assert np.all(r > 0) and psi[-1] > 0


@pytest.mark.parametrize("direction", [0.0, np.pi / 4, 2.0, -2.5])
def test_current_makes_the_vessel_drift_with_the_water(vessel_params, direction):
    speed = 0.25
    start = (700, 600, 0.3, 0, 0, 0)
    history = run(vessel_params, 100, [0, 0, 0, 0, 0], start, (speed, direction))
    (eta_99, _), (eta_100, nu_r) = history[-2], history[-1]
    ground = (eta_100[0, :2] - eta_99[0, :2]) / vessel_params.time_step
    np.testing.assert_allclose(ground, [speed * np.cos(direction), speed * np.sin(direction)], atol=1e-12)
    assert np.all(nu_r == 0)  # no thrust: the water carries the ship, no relative motion
    assert eta_100[0, 2] == pytest.approx(0.3)


def test_current_in_body_frame(vessel_params):
    psi = np.array([0.0, np.pi / 2, np.pi])
    body = current_in_body(psi, 1.0, 0.0)  # water moving north
    np.testing.assert_allclose(body, [[1, 0, 0], [0, -1, 0], [-1, 0, 0]], atol=1e-15)
    nu_r = np.ones((3, 3))
    np.testing.assert_allclose(velocity_over_ground(nu_r, psi, (1.0, 0.0)), nu_r + body)
    assert velocity_over_ground(nu_r, psi, (0.0, 1.0)) is nu_r


VESSEL_TEXT = """
mass = [[6.767e3, 0.0, 0.0], [0.0, 1.135e4, -3.403e4], [0.0, -3.403e4, 4.445e6]]
damping = [[7.707e1, 0.0, 0.0], [0.0, 2.55e2, -2.034e3], [0.0, -6.726e2, 3.850e5]]
azimuth_positions = [[-35.0, 7.0], [-35.0, -7.0]]
azimuth_force_kn = [-70.0, 100.0]
azimuth_angle_deg = [-90.0, 90.0]
tunnel_position = [35.0, 0.0]
tunnel_force_kn = [-50.0, 50.0]
hull = [[38.1, 0.0], [19.06, 7.0], [-38.1, 7.0], [-38.1, -7.0], [19.06, -7.0]]
"""


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("damping = ", "dumping = ", "damping"),
        ("[-70.0, 100.0]", "[100.0, -70.0]", "azimuth_force_kn"),
        ("[[38.1, 0.0], [19.06, 7.0]", "[[38.1, 0.0], [0.0, 0.0], [19.06, 7.0]", "hull"),
        ("[0.0, 1.135e4, -3.403e4]", "[0.0, nan, -3.403e4]", "mass"),
        ("tunnel_position = [35.0, 0.0]", "tunnel_position = [35.0]", "tunnel_position"),
    ],
)
def test_bad_vessel_file_names_the_field(tmp_path, old, new, field):
    good = tmp_path / "good.toml"
    good.write_text(VESSEL_TEXT)
    assert load_vessel(good).mass[0, 0] == 6.767e3
    bad = tmp_path / "bad.toml"
    bad.write_text(VESSEL_TEXT.replace(old, new))
    with pytest.raises(ConfigError, match=field):
        load_vessel(bad)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("safety_factor = 1.1", "safety_factr = 1.1", "safety_factr: unknown field; did you mean 'safety_factor'"),
        ("time_step = 1.0", 'time_step = "1"', "time_step: must be a number, got '1'"),
        ("time_step = 1.0", "time_step = 0.0", r"time_step: must be at least 0.001, got 0.0"),
        ("name = ", "name = 3 #", "name: must be a string, got 3"),
        ("hull = [[38.1, 0.0]", "hull = [[1.0, 90.0], [38.1, 0.0]", "hull: the polygon must be convex"),
    ],
)
def test_the_vessel_schema_refuses_unknown_keys_wrong_types_and_bounds(tmp_path, old, new, message):
    text = data_path("vessel.toml").read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=f"bad.toml: {message}"):
        load_vessel(bad)


def test_a_hull_that_leaves_out_the_body_origin_is_refused(tmp_path):
    text = data_path("vessel.toml").read_text()
    hull = "hull = [[38.1, 0.0], [19.06, 7.0], [-38.1, 7.0], [-38.1, -7.0], [19.06, -7.0]]"
    shifted = "hull = [[138.1, 0.0], [119.06, 7.0], [61.9, 7.0], [61.9, -7.0], [119.06, -7.0]]"
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(hull, shifted))
    with pytest.raises(ConfigError, match="the body origin must lie inside the hull"):
        load_vessel(bad)
