"""The contact shield: it stops what would touch a wall or speed in the harbour, and leaves the rest alone."""

from __future__ import annotations

import numpy as np
import pytest

from asvdock.controllers import constant_controller
from asvdock.evaluation import evaluate
from asvdock.phases import load_phase
from asvdock.shield import ContactShield
from asvdock.simulator import DockingSimulator
from asvdock.vessel import euler_step, thrust, velocity_over_ground

TOWARDS_WEST_WALL = [[495.5, 579.0, -0.31, 0.16, 0.0, 0.0]]
"""An LP3 start beside the west wall (a contact of the bundled LP3 agent)."""
FROM_SEA = [[317.0, 664.0, 0.334, 3.0, 0.0, 0.0]]
"""The thesis's LP5 sea start (table 4.7)."""


def _run(controller, phase, starts, steps, shield):
    return evaluate(controller, phase, starts=np.array(starts), max_steps=steps, shield=shield).records[0]


def test_full_ahead_into_a_wall_is_stopped_short_of_it():
    hard_turn = constant_controller([1.0, 1.0, -1.0, -1.0])
    plain = _run(hard_turn, "LP3", TOWARDS_WEST_WALL, 300, shield=False)
    shielded = _run(hard_turn, "LP3", TOWARDS_WEST_WALL, 300, shield=True)
    assert plain["contact"]
    assert not shielded["contact"] and shielded["shield_steps"] > 0
    assert shielded["min_clearance_m"] > 0


def test_a_ship_from_sea_at_full_ahead_enters_the_harbour_within_the_speed_limit():
    full_ahead = constant_controller([1.0, 1.0, 0.0, 0.0, 0.0])
    plain = _run(full_ahead, "LP5", FROM_SEA, 200, shield=False)
    shielded = _run(full_ahead, "LP5", FROM_SEA, 200, shield=True)
    assert plain["speed_violation_s"] > 0
    assert shielded["speed_violation_s"] == 0 and not shielded["contact"]


def test_actions_that_can_still_stop_pass_unchanged():
    sim = DockingSimulator(load_phase("LP4"), 3)
    states = np.array(
        [[700.0, 640.0, 0.0, 0.0, 0.0, 0.0], [800.0, 600.0, 1.0, 0.3, 0.0, 0.0], [900.0, 600, 3, 0, 0, 0]]
    )
    sim.reset(np.random.default_rng(0), states=states)
    shield = ContactShield(sim)
    action = np.random.default_rng(1).uniform(-0.3, 0.3, (3, 5))
    np.testing.assert_array_equal(shield(action), action)
    assert not shield.overrides.any()


def test_the_stopping_manoeuvre_brakes_a_moving_ship():
    sim = DockingSimulator(load_phase("LP4"), 1)
    sim.reset(np.random.default_rng(0), states=np.array([[800.0, 700.0, 1.0, 1.0, 0.2, 0.01]]))
    shield = ContactShield(sim)
    for _ in range(150):
        sim.step(shield.stopping_action(sim.eta, sim.nu_r))
    assert np.all(np.abs(sim.nu_r) < [0.05, 0.05, 0.002])


@pytest.mark.parametrize("shield", [True, {"candidates": 0}])
def test_evaluation_reports_how_often_the_shield_stepped_in(shield):
    result = evaluate(constant_controller([1.0, 1.0, -1.0, -1.0]), "LP3", episodes=6, max_steps=120, shield=shield)
    assert all("shield_steps" in r for r in result.records)
    assert result.summary["shielded_rate"] == np.mean([r["shield_steps"] > 0 for r in result.records])
    assert result.summary["contact_rate"] == 0.0
    assert result.settings["shield"] == shield


def test_horizon_must_be_positive():
    with pytest.raises(ValueError, match="horizon_s"):
        ContactShield(DockingSimulator(load_phase("LP4"), 1), horizon_s=0.0)


def test_the_shield_term_marks_the_steps_whose_action_leaves_no_safe_stop():
    phase = load_phase("LP3-shield")
    sim = DockingSimulator(phase, 2)
    states = np.array([TOWARDS_WEST_WALL[0], [700.0, 640.0, 0.0, 0.0, 0.0, 0.0]])
    sim.reset(np.random.default_rng(0), states=states)
    hard_turn = np.array([[1.0, 1.0, -1.0, -1.0], [0.0, 0.0, 0.0, 0.0]])
    penalised = np.zeros(2)
    for _ in range(60):
        expected = ~ContactShield(sim).stops_safely(hard_turn)
        _, _, terminated, _, info = sim.step(hard_turn)
        np.testing.assert_array_equal(info["r_shield"], np.where(expected, phase.reward.C_shield, 0.0))
        penalised += info["r_shield"] < 0
        if terminated.any():
            break
    assert penalised[0] > 0 and penalised[1] == 0


def _reference_stops_safely(shield, action):
    """The prediction of ContactShield.stops_safely written with the numpy pieces."""
    sim = shield.simulator
    current = (sim.current_speed, sim.current_direction)

    def allowed(eta, nu_r):
        contact, in_zone = sim.scene.contact_and_zone_at(eta)
        surge = velocity_over_ground(nu_r, eta[:, 2], current)[:, 0]
        return ~contact & ~(in_zone & (surge > sim.phase.harbour.speed_limit))

    eta, nu_r = euler_step(sim.vessel, sim.eta, sim.nu_r, thrust(sim.vessel, sim.physical_action(action)), current)
    safe = allowed(eta, nu_r)
    for _ in range(shield.horizon_steps):
        stopping = sim.physical_action(shield.stopping_action(eta, nu_r))
        eta, nu_r = euler_step(sim.vessel, eta, nu_r, thrust(sim.vessel, stopping), current)
        safe &= allowed(eta, nu_r)
    return safe


@pytest.mark.parametrize(("name", "current"), [("LP3", None), ("LP4", (0.25, np.pi / 4)), ("LP5", None)])
def test_the_compiled_prediction_is_the_numpy_one(name, current):
    sim = DockingSimulator(load_phase(name), 400, current=current)
    rng = np.random.default_rng(3)
    sim.reset(rng)
    sim.nu_r[:] += rng.normal(0.0, [0.8, 0.3, 0.01], (400, 3))
    shield = ContactShield(sim)
    action = rng.uniform(-1.0, 1.0, (400, len(sim.action_indices)))
    safe = shield.stops_safely(action)
    assert 0.02 < safe.mean() < 0.98  # both outcomes occur
    np.testing.assert_array_equal(safe, _reference_stops_safely(shield, action))


def test_a_shielded_phase_applies_the_shield_inside_the_step():
    phase = load_phase("LP3-shielded")
    sim = DockingSimulator(phase, 1)
    sim.reset(np.random.default_rng(0), states=np.array(TOWARDS_WEST_WALL))
    hard_turn = np.array([[1.0, 1.0, -1.0, -1.0]])
    proposed = sim.physical_action(hard_turn)
    replaced = 0
    for _ in range(300):
        _, _, terminated, _, info = sim.step(hard_turn)
        assert not terminated[0]
        if info["r_shield"][0] < 0:  # the check failed: something else was applied
            replaced += 1
            assert not np.allclose(info["action"], proposed)
        else:
            np.testing.assert_allclose(info["action"], proposed)
    assert replaced > 0


def test_a_failing_action_is_replaced_by_a_safe_perturbation_of_it_or_else_by_stopping():
    sim = DockingSimulator(load_phase("LP3"), 1)
    sim.reset(np.random.default_rng(0), states=np.array(TOWARDS_WEST_WALL))
    hard_turn = np.array([[1.0, 1.0, -1.0, -1.0]])
    plain, searching = ContactShield(sim, candidates=0), ContactShield(sim, candidates=8)
    perturbed = 0
    for _ in range(200):
        if not plain.stops_safely(hard_turn)[0]:
            stopping = plain.stopping_action(sim.eta, sim.nu_r)
            np.testing.assert_allclose(plain(hard_turn), stopping)
            applied = searching(hard_turn)
            if not np.allclose(applied, stopping):
                perturbed += 1
                assert searching.stops_safely(applied)[0]
                assert np.all(np.abs(applied) <= 1.0)
        else:
            applied = hard_turn
        _, _, terminated, _, _ = sim.step(applied)
        assert not terminated[0]
    assert perturbed > 0


def test_candidates_and_perturbation_are_checked():
    with pytest.raises(ValueError, match="candidates"):
        ContactShield(DockingSimulator(load_phase("LP4"), 1), candidates=-1)
