"""DP capability (asvdock.control.capability): the thrust that holds the vessel still and how far the thrusters
reach, against numbers worked out by hand from data/vessel.toml and the load formulas of docs/model.md."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import brentq

from asvdock.control.allocation import ThrustAllocator
from asvdock.control.capability import (
    Capability,
    LoadCondition,
    capability_analysis,
    capacity,
    max_scale,
    pure_capacities,
    station_keeping_demand,
    thrust_region,
    utilisation,
)
from asvdock.model.vessel import load_vessel
from asvdock.util.config import data_path, read_toml

VESSEL = load_vessel()
REGION = thrust_region(VESSEL)
FILE = read_toml(data_path("vessel.toml"))
COMBINED = LoadCondition(wind_speed=10.0, wave_height=1.0, current_speed=0.25)
"""The combined condition of docs/robustness.md (wind, waves and current)."""

# The loads of the combined condition on the vessel at rest, by hand from docs/model.md's formulas and
# data/vessel.toml: L = 76.2 m, B = 14 m, A_L = 8 m x L, A_F = 12 m x B, rho_air = 1.225 kg/m^3,
# c_x = 0.7, c_y = 0.85, rho g Hs^2 / 16 with rho = 1025 kg/m^3, g = 9.81 m/s^2; current 0.25 m/s.
WIND_BEAM = 0.5 * 1.225 * 0.85 * (8.0 * 76.2) * 10.0**2 / 1000  # 31.74 kN
WIND_HEAD = 0.5 * 1.225 * 0.7 * (12.0 * 14.0) * 10.0**2 / 1000  # 7.20 kN
WAVE_BEAM = 1025 * 9.81 * 1.0**2 / 16 * 76.2 / 1000  # 47.89 kN
WAVE_HEAD = 1025 * 9.81 * 1.0**2 / 16 * 14.0 / 1000  # 8.80 kN
CURRENT_SWAY = FILE["damping"][1][1] * 0.25  # D_vv Vc = 63.75 kN
CURRENT_YAW = -FILE["damping"][2][1] * 0.25  # -D_rv Vc = 168.15 kNm
CURRENT_SURGE = FILE["damping"][0][0] * 0.25  # D_uu Vc = 19.27 kN


def _delivers(demand: np.ndarray) -> None:
    """The capacity's forces deliver factor x demand and keep every thruster within its exact limits (the
    classical allocator's check of the half-disks, an independent one)."""
    result = capacity(REGION, demand)
    fx1, fx2, fy1, fy2, f3 = result.forces
    assert np.allclose(result.forces @ VESSEL.thrust_matrix, result.factor * demand, atol=1e-6)
    assert ThrustAllocator(VESSEL).feasible(np.array([[fx1, fy1, fx2, fy2, f3]]), tolerance=1e-6)[0]


def test_pure_surge_is_both_azimuths_ahead_or_astern():
    (f_low, f_high) = FILE["azimuth_force_kn"]
    capacities = pure_capacities(REGION)
    assert capacities["surge_ahead_kN"] == pytest.approx(2 * f_high, rel=1e-9)  # 2 x 100 kN
    assert capacities["surge_astern_kN"] == pytest.approx(-2 * f_low, rel=1e-9)  # 2 x 70 kN
    _delivers(np.array([1.0, 0.0, 0.0]))
    _delivers(np.array([-1.0, 0.0, 0.0]))


def test_pure_sway_uses_the_azimuths_opposed_surge_to_balance_the_yaw():
    """With the tunnel thruster at full force T at x_t and the azimuths (x_a, +-y_a) pushing the same way, the yaw
    balances with opposed surge forces -a (starboard azimuth, astern) and +a (port azimuth, ahead): their couple
    2 y_a a lets the azimuths' sway F = (x_t T + 2 y_a a) / -x_a exceed the tunnel's. The largest a has F equal
    to what the two half-disks leave for sway, sqrt(|f_low|^2 - a^2) + sqrt(f_high^2 - a^2). (Without the couple,
    a = 0, the sway would be 2 T = 100 kN.)"""
    (f_low, f_high) = FILE["azimuth_force_kn"]
    (x_a, y_a), _ = FILE["azimuth_positions"]
    x_t, tunnel = FILE["tunnel_position"][0], FILE["tunnel_force_kn"][1]

    def azimuth_sway(a: float) -> float:
        return (x_t * tunnel + 2 * y_a * a) / -x_a

    a = brentq(lambda a: azimuth_sway(a) - math.sqrt(f_low**2 - a**2) - math.sqrt(f_high**2 - a**2), 0.0, -f_low)
    exact = tunnel + azimuth_sway(a)  # 127.9 kN
    assert exact > 2 * tunnel + 25.0
    for name, direction in (("sway_starboard_kN", 1.0), ("sway_port_kN", -1.0)):
        computed = pure_capacities(REGION)[name]
        assert exact / (1 + REGION.error_bound) <= computed <= exact + 1e-9
        _delivers(np.array([0.0, direction, 0.0]))


def test_a_finer_polygon_moves_the_capacity_by_less_than_the_error_bound():
    demand = station_keeping_demand(VESSEL, COMBINED, math.radians(60.0))
    fine = capacity(thrust_region(VESSEL, 0.1), demand).factor
    coarse = capacity(REGION, demand).factor
    assert coarse <= fine + 1e-9
    assert fine <= coarse * (1 + REGION.error_bound)


def test_no_load_no_demand_no_utilisation():
    calm = LoadCondition()
    assert not np.any(station_keeping_demand(VESSEL, calm, 1.0))
    assert utilisation(REGION, np.zeros(3)) == 0.0
    assert max_scale(VESSEL, REGION, calm, 1.0) == math.inf


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_beam_on_combined_condition_is_wind_waves_and_current_and_cannot_be_held(sign):
    """Loads towards starboard (+90 deg) or towards port (-90 deg, onto the quay in Trondheim)."""
    demand = station_keeping_demand(VESSEL, COMBINED, sign * math.pi / 2)
    by_hand = np.array([0.0, -sign * (WIND_BEAM + WAVE_BEAM + CURRENT_SWAY), sign * CURRENT_YAW])
    assert demand == pytest.approx(by_hand, abs=1e-9)
    result = capacity(REGION, demand)
    assert result.factor < 1.0  # the thrusters reach only this share of it
    _delivers(demand)
    scale = max_scale(VESSEL, REGION, COMBINED, sign * math.pi / 2)
    assert 0.5 < scale < 1.0
    for factor, held in ((0.99, True), (1.01, False)):
        weather = COMBINED.scaled(factor * scale)
        assert (utilisation(REGION, station_keeping_demand(VESSEL, weather, sign * math.pi / 2)) <= 1.0) == held


def test_head_on_combined_condition_is_held_by_the_azimuths_ahead():
    """Loads towards the stern (180 deg): 7.2 + 8.8 + 19.3 kN, a fifth of the azimuths' 200 kN ahead."""
    demand = station_keeping_demand(VESSEL, COMBINED, math.pi)
    surge = WIND_HEAD + WAVE_HEAD + CURRENT_SURGE
    assert demand == pytest.approx([surge, 0.0, 0.0], abs=1e-9)
    assert utilisation(REGION, demand) == pytest.approx(surge / (2 * FILE["azimuth_force_kn"][1]), rel=1e-9)
    assert max_scale(VESSEL, REGION, COMBINED, math.pi) > 2.0


def test_the_scale_scales_every_load_as_its_own_law():
    """Wind and waves grow as s^2, the current's damping as s."""
    direction = math.radians(90.0)
    base = station_keeping_demand(VESSEL, COMBINED, direction)
    doubled = station_keeping_demand(VESSEL, COMBINED.scaled(2.0), direction)
    assert doubled[1] == pytest.approx(-(4 * (WIND_BEAM + WAVE_BEAM) + 2 * CURRENT_SWAY))
    assert doubled[2] == pytest.approx(2 * base[2])


def test_the_analysis_rows_are_symmetric_and_the_gust_allowance_adds_wind(tmp_path):
    result = capability_analysis(COMBINED, gust_sigma=1.5, gust_factor=2.0, step_deg=90.0)
    assert [row["direction_deg"] for row in result.rows] == [0.0, 90.0, 180.0, 270.0]
    starboard, port = result.rows[1], result.rows[3]
    assert starboard["utilisation"] == pytest.approx(port["utilisation"])
    assert starboard["max_scale"] == pytest.approx(port["max_scale"], abs=1e-3)
    gust_wind = 0.5 * 1.225 * 0.85 * (8.0 * 76.2) * 13.0**2 / 1000  # the design wind 10 + 2 x 1.5 m/s
    assert starboard["demand_Y_kN_gust"] == pytest.approx(-(gust_wind + WAVE_BEAM + CURRENT_SWAY))
    assert starboard["utilisation_gust"] > starboard["utilisation"] > 1.0
    assert starboard["max_scale_gust"] < starboard["max_scale"] < 1.0
    assert result.rows[2]["utilisation"] < 1.0 and result.rows[0]["utilisation"] < 1.0
    assert result.settings["vessel"]["sha256"]
    assert result.settings["condition"]["design_wind_speed_m_s"] == 13.0


def _table(held_directions: set[float]) -> Capability:
    rows = [{"direction_deg": float(d), "utilisation": 0.5 if d in held_directions else 1.5} for d in range(0, 360, 45)]
    return Capability(rows, {}, {})


def test_holdable_directions_join_neighbours_and_cross_zero():
    assert _table({0, 45, 315, 135, 180}).holdable_directions() == [(-45.0, 45.0), (135.0, 180.0)]
    assert _table(set()).holdable_directions() == []
    assert _table(set(range(0, 360, 45))).holdable_directions() == [(0.0, 315.0)]


@pytest.mark.parametrize(
    ("field", "value", "unit"),
    [("wind_speed", -1.0, "m/s"), ("wave_height", math.nan, "m"), ("current_speed", math.inf, "m/s")],
)
def test_a_bad_condition_names_the_field_and_the_unit(field, value, unit):
    with pytest.raises(ValueError, match=rf"{field} must be a finite number >= 0 {unit}"):
        LoadCondition(**{field: value})


def test_limits_it_cannot_represent_are_refused():
    wide = replace(
        VESSEL, action_low=np.array([-70, -70, -50, -2.0, -2.0]), action_high=np.array([100, 100, 50, 2.0, 2.0])
    )
    with pytest.raises(ValueError, match="at most 180 deg"):
        thrust_region(wide)
    pushing = replace(VESSEL, action_low=np.array([10.0, -70, -50, -1.5, -1.5]))
    with pytest.raises(ValueError, match="f1 range"):
        thrust_region(pushing)
    with pytest.raises(ValueError, match="calm"):
        capability_analysis(LoadCondition())
