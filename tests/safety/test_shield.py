"""The contact shield: it stops what would touch a wall or speed in the harbour, and leaves the rest alone."""

from __future__ import annotations

import numpy as np
import pytest

from asvdock.agents.controllers import constant_controller
from asvdock.evaluation.rollout import evaluate
from asvdock.model.geometry import wrap_angle
from asvdock.model.vessel import euler_step, thrust, velocity_over_ground
from asvdock.safety import shielded_simulator
from asvdock.safety.shield import ContactShield
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator
from conftest import SHIELD_TERM, variant_phase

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
    phase = variant_phase("LP3-near-field", **SHIELD_TERM)
    bare = DockingSimulator(phase, 2)  # the simulator never builds a shield itself
    bare.reset(np.random.default_rng(0))
    with pytest.raises(ValueError, match="needs a contact shield"):
        bare.step(np.zeros((2, 4)))
    sim = shielded_simulator(phase, 2)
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


def _reference_stops_safely(shield, action, lead_steps=1):
    """The prediction of ContactShield.stops_safely written with the numpy pieces."""
    sim = shield.simulator
    current = (sim.current_speed, sim.current_direction)

    def allowed(eta, nu_r):
        contact, in_zone = sim.scene.contact_and_zone_at(eta)
        surge = velocity_over_ground(nu_r, eta[:, 2], current)[:, 0]
        return ~contact & ~(in_zone & (surge > sim.phase.harbour.speed_limit))

    eta, nu_r, safe = sim.eta, sim.nu_r, np.ones(len(action), dtype=bool)
    for _ in range(lead_steps):
        eta, nu_r = euler_step(sim.vessel, eta, nu_r, thrust(sim.vessel, sim.physical_action(action)), current)
        safe &= allowed(eta, nu_r)
    hold = eta.copy()
    for _ in range(shield.horizon_steps):
        backup = sim.physical_action(shield.backup_action(eta, nu_r, hold))
        eta, nu_r = euler_step(sim.vessel, eta, nu_r, thrust(sim.vessel, backup), current)
        safe &= allowed(eta, nu_r)
    return safe


@pytest.mark.parametrize(
    ("name", "current", "station_keeping", "lead_steps"),
    [
        ("LP3", None, True, 1),
        ("LP4", (0.25, np.pi / 4), True, 1),
        ("LP4", (0.25, np.pi / 4), False, 1),
        ("LP5", None, True, 1),
        ("LP3", None, True, 10),
        ("LP4", (0.25, np.pi / 4), True, 10),
    ],
)
def test_the_compiled_prediction_is_the_numpy_one(name, current, station_keeping, lead_steps):
    sim = DockingSimulator(load_phase(name), 400, current=current)
    rng = np.random.default_rng(3)
    sim.reset(rng)
    sim.nu_r[:] += rng.normal(0.0, [0.8, 0.3, 0.01], (400, 3))
    shield = ContactShield(sim, station_keeping=station_keeping)
    action = rng.uniform(-1.0, 1.0, (400, len(sim.action_indices)))
    safe = shield.stops_safely(action, lead_steps=lead_steps)
    assert 0.02 < safe.mean() < 0.98  # both outcomes occur
    np.testing.assert_array_equal(safe, _reference_stops_safely(shield, action, lead_steps))


def test_a_shielded_phase_applies_the_shield_inside_the_step():
    phase = variant_phase("LP3-near-field", shielded=True, **SHIELD_TERM)
    sim = shielded_simulator(phase, 1)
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
    plain = ContactShield(sim, candidates=0, retreat_after_s=None)
    searching = ContactShield(sim, candidates=8, retreat_after_s=None)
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


@pytest.mark.parametrize(("name", "holds"), [("LP4", True), ("LP3", False)])
def test_station_keeping_holds_a_ship_at_any_heading_against_the_current_with_the_tunnel_thruster(name, holds):
    headings = np.linspace(-np.pi, np.pi, 8, endpoint=False)
    sim = DockingSimulator(load_phase(name), len(headings), current=(0.25, np.pi / 4))
    starts = np.zeros((len(headings), 6))
    starts[:, :3] = np.column_stack([np.full(len(headings), 800.0), np.full(len(headings), 650.0), headings])
    sim.reset(np.random.default_rng(0), states=starts)
    shield, hold = ContactShield(sim), sim.eta.copy()
    for _ in range(300):
        sim.step(shield.holding_action(sim.eta, sim.nu_r, hold))
    drift = np.hypot(*(sim.eta[:, :2] - hold[:, :2]).T)
    if holds:
        assert drift.max() < 0.15
        np.testing.assert_allclose(wrap_angle(sim.eta[:, 2] - hold[:, 2]), 0.0, atol=0.01)
    else:  # azimuths alone (LP3): held at some headings, carried off at others
        assert drift.min() < 0.15 and drift.max() > 10.0


BESIDE_EAST_WALL = [[800.0, 700.0, 0.0, 0.0, 0.0, 0.0]]
"""At rest, the east wall some 15 m to starboard."""


@pytest.mark.parametrize(("station_keeping", "touches"), [(False, True), (True, False)])
def test_under_a_current_towards_a_wall_only_station_keeping_keeps_clear(station_keeping, touches):
    adrift = constant_controller([0.0, 0.0, 0.0, 0.0, 0.0])
    shield = {"station_keeping": station_keeping, "retreat_after_s": None, "escape": False}
    starts, current = np.array(BESIDE_EAST_WALL), (0.25, np.pi / 2)
    plain = evaluate(adrift, "LP4", starts=starts, max_steps=400, current=current).records[0]
    shielded = evaluate(adrift, "LP4", starts=starts, max_steps=400, current=current, shield=shield).records[0]
    assert plain["contact"]
    assert shielded["contact"] == touches and shielded["shield_steps"] > 0


BOW_ON_TO_WEST_WALL = [[650.0, 590.0, -np.pi / 2, 0.0, 0.0, 0.0]]
"""At rest, heading west, 21 m of clearance to the west wall."""


@pytest.mark.parametrize(("retreat_after_s", "moved_off"), [(None, False), (30.0, True)])
def test_a_ship_held_against_a_wall_is_moved_off_it_before_its_policy_resumes(retreat_after_s, moved_off):
    sim = DockingSimulator(load_phase("LP3"), 1)
    sim.reset(np.random.default_rng(0), states=np.array(BOW_ON_TO_WEST_WALL))
    shield = ContactShield(sim, candidates=0, retreat_after_s=retreat_after_s, retreat_m=20.0)
    full_ahead = np.array([[1.0, 1.0, 0.0, 0.0]])
    clearance = []
    for _ in range(200):
        _, _, terminated, _, _ = sim.step(shield(full_ahead))
        assert not terminated[0]
        clearance.append(sim.scene.clearance(sim.eta)[0])
    assert min(clearance) < 0.5  # held against the wall
    assert (max(clearance[40:]) > 15.0) == moved_off


def test_a_retreat_that_cannot_get_clear_hands_back_after_the_horizon():
    sim = DockingSimulator(load_phase("LP3"), 1)
    sim.reset(np.random.default_rng(0), states=np.array(BOW_ON_TO_WEST_WALL))
    shield = ContactShield(sim, horizon_s=20.0, candidates=0, retreat_after_s=5.0)
    shield.stops_safely = lambda action, rows=None, lead_steps=1: np.zeros(len(action), dtype=bool)  # none passes
    retreating = []
    for _ in range(60):
        shield.filtered(np.zeros((1, 4)))
        retreating.append(shield.retreating[0])
    # held 5 steps, then retreating for the 20-step horizon, held again 5, ...
    assert retreating == ([False] * 5 + [True] * 20) * 2 + [False] * 5 + [True] * 5


def test_retreat_settings_are_checked():
    with pytest.raises(ValueError, match="retreat"):
        ContactShield(DockingSimulator(load_phase("LP4"), 1), retreat_after_s=0.0)


UNRECOVERABLE_LP2_START = [643.79, 545.12, -0.535, 0.46, 0.0, 0.0]
"""The start of the bundled LP2-a's test episode 468 (`--seed 0`): 0.46 m/s, 8 cm off a wall it heads
for; the agent touches it after 4 s, with or without the shield."""


def test_a_start_is_recoverable_where_stopping_at_once_keeps_the_ship_clear():
    sim = DockingSimulator(load_phase("LP2-a"), 3)
    states = np.array([UNRECOVERABLE_LP2_START, BESIDE_EAST_WALL[0], [800.0, 600.0, 1.0, 0.3, 0.0, 0.0]])
    sim.reset(np.random.default_rng(0), states=states)
    shield = ContactShield(sim)
    still = np.zeros(3)
    recoverable = shield.recoverable(sim.eta, sim.nu_r, still, still)
    np.testing.assert_array_equal(recoverable, [False, True, True])


@pytest.mark.parametrize(("current_speed", "recoverable"), [(0.0, True), (0.25, True), (0.75, False)])
def test_a_start_beside_a_wall_is_unrecoverable_where_the_current_pushes_it_on_faster_than_thrust_holds(
    current_speed, recoverable
):
    sim = DockingSimulator(load_phase("LP4"), 1)
    sim.reset(np.random.default_rng(0), states=np.array(BESIDE_EAST_WALL))
    shield = ContactShield(sim)
    towards_the_wall = np.array([np.pi / 2])
    assert shield.recoverable(sim.eta, sim.nu_r, np.array([current_speed]), towards_the_wall)[0] == recoverable


@pytest.mark.parametrize(("escape", "touches"), [(False, True), (True, False)])
def test_from_a_start_no_stop_can_save_the_escape_keeps_the_ship_clear(escape, touches):
    adrift = constant_controller([0.0, 0.0, 0.0, 0.0, 0.0])
    starts = np.array([UNRECOVERABLE_LP2_START])
    shielded = evaluate(adrift, "LP2-a", starts=starts, max_steps=120, shield={"escape": escape}).records[0]
    assert shielded["contact"] == touches and shielded["shield_steps"] > 0


def test_an_escape_is_held_while_it_passes_and_each_of_its_steps_is_checked():
    sim = DockingSimulator(load_phase("LP2-a"), 1)
    sim.reset(np.random.default_rng(0), states=np.array([UNRECOVERABLE_LP2_START]))
    shield = ContactShield(sim, retreat_after_s=None)
    adrift = np.zeros((1, 5))
    applied = []
    while not shield.recoverable(sim.eta, sim.nu_r, sim.current_speed, sim.current_direction)[0]:
        action = shield(adrift)
        left = shield._plan_steps[0]
        assert shield.stops_safely(action, lead_steps=left + 1)[0]  # the rest of the plan passes
        applied.append(action[0])
        _, _, terminated, _, _ = sim.step(action)
        assert not terminated[0]
    held = next(i for i, a in enumerate(applied) if not np.array_equal(a, applied[0]))
    assert 5 <= held < len(applied) < 40  # one escape held for a few seconds, then safe actions again
    # the example of docs/evaluation.md: f1 full astern and full tunnel thrust, azimuth 2 idle, for 8 s
    np.testing.assert_array_equal(applied[0], [-1.0, 0.0, 1.0, 0.5, -0.5])
    assert held == 8


def test_a_margin_makes_the_check_keep_that_much_farther_from_land():
    hard_turn = constant_controller([1.0, 1.0, -1.0, -1.0])
    plain = _run(hard_turn, "LP3", TOWARDS_WEST_WALL, 300, shield=True)
    wide = _run(hard_turn, "LP3", TOWARDS_WEST_WALL, 300, shield={"margin_m": 5.0})
    assert not plain["contact"] and not wide["contact"]
    assert wide["min_clearance_m"] > plain["min_clearance_m"] + 3.0  # the hull at least 5 m off, less a step's drift


def test_the_inflated_hull_moves_every_side_out_by_at_least_the_margin():
    sim = DockingSimulator(load_phase("LP4"), 1)
    shield = ContactShield(sim, margin_m=2.0)
    _, (_, _, _, offsets, _) = shield._kernel_constants[3][:2]
    assert np.all(offsets >= sim.vessel.safety_hull_b + 2.0 - 1e-9)
    with pytest.raises(ValueError, match=r"margin_m must be in \[0, 50\] m"):
        ContactShield(sim, margin_m=-1.0)


def test_with_sensing_the_shield_checks_the_estimated_state():
    sim = DockingSimulator(load_phase("LP4"), 1, sensing={"gnss_sigma_m": 1.0})
    sim.reset(np.random.default_rng(0), states=np.array([[800.0, 700.0, 1.0, 1.0, 0.0, 0.0]]))
    shield = ContactShield(sim)
    np.testing.assert_array_equal(shield._eta, sim.estimate.eta)
    assert not np.array_equal(shield._eta, sim.eta)  # the estimate starts on a noisy fix
