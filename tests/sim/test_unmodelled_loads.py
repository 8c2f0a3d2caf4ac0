"""The unmodelled loads and their inputs ``load_x``, ``load_y``, ``load_n``: ``tau_env + D nu_c^b`` of the
truth, and the passive observer's bias estimate times M with sensing on."""

from __future__ import annotations

import numpy as np
import pytest

from asvdock.envs.common import build_simulator
from asvdock.model.vessel import current_in_body
from asvdock.sim.observations import LOAD_FORCE_SCALE, LOAD_MOMENT_SCALE, fill_observations

WINDY = {"wind_speed": 10.0, "wind_direction": -1.7, "wave_height": 1.0, "wave_direction": 1.0}
CURRENT = (0.2, -1.5)
LOADS = ("load_x", "load_y", "load_n")


def test_calm_water_has_no_unmodelled_loads():
    sim = build_simulator("LP4", 4, None, None, None)
    sim.reset(np.random.default_rng(0))
    assert np.array_equal(sim.unmodelled_loads(), np.zeros((4, 3)))
    assert np.array_equal(fill_observations(sim, LOADS), np.zeros((4, 3), dtype=np.float32))


def test_the_truth_is_the_environment_loads_plus_the_current_damping():
    sim = build_simulator("LP4", 4, None, CURRENT, None, WINDY)
    sim.reset(np.random.default_rng(0))
    sim.step(np.zeros((4, len(sim.phase.actions))))
    current = current_in_body(sim.eta[:, 2], *CURRENT)
    expected = sim.environment_loads + current @ sim.vessel.damping.T
    np.testing.assert_allclose(sim.unmodelled_loads(), expected, rtol=1e-12)
    sway = 255.0 * 0.2  # [kN]: D_vv times the current, beam-on for a vessel heading 90 deg off it
    assert np.abs(expected[:, 1]).max() > 0.3 * sway
    scaled = fill_observations(sim, LOADS)
    np.testing.assert_allclose(scaled[:, :2], expected[:, :2] / LOAD_FORCE_SCALE, rtol=1e-6)
    np.testing.assert_allclose(scaled[:, 2], expected[:, 2] / LOAD_MOMENT_SCALE, rtol=1e-6)


def test_the_observer_estimates_them_within_a_few_percent():
    """Adrift with no thrust under wind, waves and current, GNSS with 1 cm noise: after 200 s the observer's
    bias times M is within 5 % of the largest force (surge and sway) and moment (and the inputs read the
    estimate)."""
    sim = build_simulator("LP4", 16, None, CURRENT, None, WINDY, {"gnss_sigma_m": 0.01})
    sim.reset(np.random.default_rng(0))
    for _ in range(200):
        sim.step(np.zeros((16, len(sim.phase.actions))))
    truth, estimate = sim.unmodelled_loads(), sim.estimate.unmodelled_loads()
    scale = np.abs(truth).max(axis=0)
    scale[:2] = scale[:2].max()
    assert np.all(np.abs(estimate - truth).max(axis=0) <= 0.05 * scale)
    observed = sim.observations()
    names = sim.phase.observation_names
    assert "load_x" not in names  # LP4 does not observe them; a phase lists them to see them
    assert observed.shape[1] == len(names)
    np.testing.assert_allclose(
        fill_observations(sim.estimate, LOADS)[:, 1], estimate[:, 1] / LOAD_FORCE_SCALE, rtol=1e-5
    )


@pytest.mark.parametrize("name", LOADS)
def test_the_inputs_are_registered_features(name):
    from asvdock.sim.observations import FEATURES

    assert FEATURES[name].unit == "-" and not FEATURES[name].thesis
