"""Environmental disturbance models (docs/model.md, "Environmental disturbances"): hand-computed loads,
the Gauss-Markov process and the refusal of bad settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asvdock.model.disturbances import (
    Disturbances,
    disturbances_from,
    environment_loads,
    gauss_markov_coefficients,
    gauss_markov_step,
    hull_dimensions,
    unit_vectors,
    wave_drift_of,
    wind_load_of,
    windage_areas,
)
from asvdock.model.vessel import load_vessel

L, B = 76.2, 14.0
A_F, A_L = 168.0, 609.6


def test_bundled_vessel_dimensions_and_windage_areas():
    length, beam = hull_dimensions(load_vessel().hull)
    assert (length, beam) == pytest.approx((L, B))
    assert windage_areas(length, beam) == pytest.approx((A_F, A_L))


def test_beam_wind_of_10_m_s_by_hand():
    # Wind blowing towards East (from port) on a vessel at rest heading North: gamma_rw = +90 deg.
    x, y, n = wind_load_of(0.0, 0.0, 0.0, 10.0, math.pi / 2, A_F, A_L, L)
    assert y == pytest.approx(0.5 * 1.225 * 100 * A_L * 0.85 / 1000)  # 31.737 kN
    assert y == pytest.approx(31.7373, abs=1e-4)
    assert x == pytest.approx(0.0, abs=1e-12)
    assert n == pytest.approx(0.0, abs=1e-9)
    # From starboard: pushed to port.
    assert wind_load_of(0.0, 0.0, 0.0, 10.0, -math.pi / 2, A_F, A_L, L)[1] == pytest.approx(-y)


def test_head_wind_and_relative_wind_by_hand():
    x, y, n = wind_load_of(0.0, 0.0, 0.0, 10.0, math.pi, A_F, A_L, L)  # blowing towards South
    assert x == pytest.approx(-0.5 * 1.225 * 100 * 0.7 * A_F / 1000)  # -7.203 kN
    assert (y, n) == pytest.approx((0.0, 0.0), abs=1e-9)
    # 5 m/s ahead in still air is a 5 m/s head wind; moving with a 5 m/s tail wind is no wind.
    moving = wind_load_of(0.0, 5.0, 0.0, 0.0, 0.0, A_F, A_L, L)
    assert moving[0] == pytest.approx(-0.5 * 1.225 * 25 * 0.7 * A_F / 1000)
    assert wind_load_of(0.0, 5.0, 0.0, 5.0, 0.0, A_F, A_L, L) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    # The same wind on a vessel heading East blows towards its starboard side (South): Y > 0.
    rotated = wind_load_of(math.pi / 2, 0.0, 0.0, 10.0, math.pi, A_F, A_L, L)
    assert rotated[1] == pytest.approx(0.5 * 1.225 * 100 * 0.85 * A_L / 1000)


def test_bow_quarter_wind_yaw_moment_by_hand():
    # Wind from the North-West (towards South-East) on a vessel heading North: from 45 deg on the port
    # bow, u_rw = -v_rw > 0, gamma_rw = +45 deg.
    direction = 3 * math.pi / 4
    x, y, n = wind_load_of(0.0, 0.0, 0.0, 10.0, direction, A_F, A_L, L)
    q = 0.5 * 1.225 * 100 / 1000
    assert n == pytest.approx(q * 0.10 * A_L * L)
    assert x == pytest.approx(-q * 0.7 * A_F * math.cos(math.pi / 4))
    assert y == pytest.approx(q * 0.85 * A_L * math.sin(math.pi / 4))


def test_wave_drift_by_hand():
    f0 = 1025 * 9.81 * 1.0**2 / 16 / 1000  # [kN/m] for Hs = 1 m
    x, y, n = wave_drift_of(0.0, 1.0, math.pi / 2, L, B)  # beam sea travelling East
    assert y == pytest.approx(f0 * L)  # 47.89 kN
    assert y == pytest.approx(47.888, abs=1e-3)
    assert x == pytest.approx(0.0, abs=1e-12) and n == 0.0
    head = wave_drift_of(0.0, 2.0, math.pi, L, B)  # head sea, Hs = 2 m: 4 x
    assert head[0] == pytest.approx(-4 * f0 * B)
    oblique = wave_drift_of(0.3, 1.0, 0.3 + math.pi / 4, L, B)
    assert oblique[:2] == pytest.approx((0.5 * f0 * B, 0.5 * f0 * L))


def test_environment_loads_batched_sum_wind_over_ground_and_waves():
    eta = np.array([[0.0, 0.0, 0.0], [10.0, 5.0, 1.0]])
    nu_r = np.array([[1.0, 0.2, 0.0], [0.0, 0.0, 0.01]])
    speed, direction = np.array([0.3, 0.0]), np.array([0.5, 0.0])
    wind = np.array([8.0, 12.0])
    wind_direction, wave_height, wave_direction = np.array([2.0, -0.4]), np.array([0.5, 0.0]), np.array([-1.0, 3.0])
    wind_unit, wave_unit = np.zeros((2, 2)), np.zeros((2, 2))
    unit_vectors(wind_direction, wind_unit)
    unit_vectors(wave_direction, wave_unit)
    np.testing.assert_allclose(wind_unit[0], (math.cos(2.0), math.sin(2.0)), rtol=1e-15)
    loads = np.zeros((2, 3))
    dimensions = (L, B, A_F, A_L)
    environment_loads(eta, nu_r, speed, direction, True, wind, wind_unit, wave_height, wave_unit, dimensions, loads)
    for i in range(2):  # each vessel its own wind and sea state; no waves for vessel 1
        psi = eta[i, 2]
        c, s = math.cos(psi), math.sin(psi)
        north, east = speed[i] * math.cos(direction[i]), speed[i] * math.sin(direction[i])
        u, v = nu_r[i, 0] + c * north + s * east, nu_r[i, 1] - s * north + c * east
        expected = np.add(
            wind_load_of(psi, u, v, wind[i], wind_direction[i], A_F, A_L, L),
            wave_drift_of(psi, wave_height[i], wave_direction[i], L, B),
        )
        np.testing.assert_allclose(loads[i], expected, rtol=1e-12)


def test_gauss_markov_is_stationary_with_sigma_and_time_constant():
    a, b = gauss_markov_coefficients(1.0, 20.0, 2.0)
    assert a == pytest.approx(math.exp(-1 / 20)) and b == pytest.approx(2.0 * math.sqrt(1 - a * a))
    rng = np.random.default_rng(3)
    state = 2.0 * rng.standard_normal(20000)
    for _ in range(50):
        previous = state.copy()
        gauss_markov_step(state, a, b, rng.standard_normal(len(state)))
    assert state.std() == pytest.approx(2.0, rel=0.03)
    assert np.corrcoef(previous, state)[0, 1] == pytest.approx(a, abs=0.01)


def test_defaults_are_off():
    assert not Disturbances().active
    assert Disturbances(wind_speed=1.0).has_loads
    assert Disturbances(current_sigma=0.1).active and not Disturbances(current_sigma=0.1).has_loads
    assert disturbances_from(None) is None
    assert disturbances_from({"wave_height": 0.5}) == Disturbances(wave_height=0.5)


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"wind_speed": -1.0}, "wind_speed must be >= 0 m/s"),
        ({"gust_sigma": -0.1}, "gust_sigma must be >= 0 m/s"),
        ({"wave_height": -0.5}, "wave_height must be >= 0 m"),
        ({"current_sigma": -0.1}, "current_sigma must be >= 0 m/s"),
        ({"wave_period": 0.0}, "wave_period must be > 0 s"),
        ({"wave_period": -8.0}, "wave_period must be > 0 s"),
        ({"gust_time_constant": 0.0}, "gust_time_constant must be > 0 s"),
        ({"current_time_constant": -1.0}, "current_time_constant must be > 0 s"),
        ({"wind_speed": float("nan")}, "wind_speed must be finite"),
        ({"wave_height": float("inf")}, "wave_height must be finite"),
        ({"wind_direction": 45.0}, "wind_direction is in radians"),
        ({"wave_direction": -270.0}, "wave_direction is in radians"),
        ({"wind_speed": "10"}, "wind_speed must be a number"),
        ({"wind_speeds": 10.0}, "unknown key 'wind_speeds'; did you mean 'wind_speed'"),
    ],
)
def test_bad_settings_are_refused_naming_the_unit(settings, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        disturbances_from(settings)
