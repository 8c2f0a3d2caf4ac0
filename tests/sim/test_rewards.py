"""Reward values of each phase, computed by hand from the formulas of docs/model.md section 6."""

from __future__ import annotations

import inspect
import math
import pickle
from dataclasses import fields, replace

import numpy as np
import pytest

from asvdock.sim.phase import BUNDLED_PHASES, KNOWN_PHASES, load_phase
from asvdock.sim.rewards import (
    PARAMETERS,
    REWARD_INPUTS,
    REWARD_TERMS,
    PhaseReward,
    RewardConfig,
    reward_components,
)
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError
from conftest import SHIELD_TERM, cached_phase, variant_phase

# (l, d_obs, d_d, psi~, d_d_dot, u, h, f_a) of a few states: far, close, facing away, fast, in contact.
STATES = {
    "far": (0.0, 30.0, 120.0, 0.3, -0.4, 1.0, 1.0, 0.0),
    "close": (0.0, 0.8, 4.0, 0.05, -0.2, 0.3, 1.0, 0.7),
    "at berth": (0.0, 0.9, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0),
    "facing away, leaving": (0.0, 5.0, 8.0, 2.0, 0.5, 2.9, 1.0, 0.4),
    "fast approach": (0.0, 12.0, 30.0, -0.2, -1.7, 3.0, 1.0, 0.0),
    "contact": (1.0, 0.0, 6.0, 0.1, -0.3, 0.5, 0.0, 0.5),
}


def hand_reward(phase_name: str, land, d_obs, d_d, psi, d_d_dot, u, h, f_a) -> float:
    """Sum of the phase's terms, written out from the spec with table 3.3's weights."""
    contact = land == 1.0
    r_obs = -600.0 if contact else -2.5 * math.exp(-(d_obs**2) / (2 * 1.0**2))
    facing = abs(psi) < math.pi / 2
    r_dd = 2.5 * math.exp(-(d_d**2) / (2 * 10.0**2)) if (not contact and facing) else 0.0
    r_psi = 2.5 * math.exp(-(psi**2) / (2 * 0.17**2)) if (not contact and r_dd > 2.5 / 2) else 0.0
    r_fa = 5.0 * math.exp(-((1 - f_a) ** 2) / (2 * 0.4**2)) if (not contact and facing) else 0.0
    if d_d_dot < -1.0:
        r_ddot = 1.0
    elif d_d_dot > 0 and abs(psi) > math.pi / 2:
        r_ddot = 0.0
    else:
        r_ddot = -1.0 * d_d_dot
    r_u = -5.0 if (h == 1.0 and u > 2.5) else 0.0
    terms = {
        "LP1-a": r_fa + r_obs,
        "LP2-a": r_fa + r_obs + r_ddot,
        "LP1-eta": r_dd + r_psi + r_obs,
        "LP2-eta": r_dd + r_psi + r_obs + r_ddot,
        "LP3": r_dd + r_obs + r_ddot,
        "LP4": r_dd + r_psi + r_obs + r_ddot,
        "LP4-penalty": r_dd + r_psi + r_obs + r_ddot,  # + r_rate, zero for an unchanged action
        "LP4-extended": r_dd + r_psi + r_obs + r_ddot,
        "LP5": r_dd + r_psi + r_obs + r_ddot + r_u,
    }
    return terms[phase_name]


@pytest.mark.parametrize("phase_name", BUNDLED_PHASES)
@pytest.mark.parametrize("state", list(STATES))
def test_reward_matches_the_spec_by_hand(phase_name, state):
    phase = cached_phase(phase_name)
    land, d_obs, d_d, psi, d_d_dot, u, h, f_a = STATES[state]
    q = {
        key: np.array([value])
        for key, value in zip(
            ("l", "d_obs", "d_d", "psi_tilde", "d_d_dot", "u", "h", "f_a"), STATES[state], strict=True
        )
    }
    q["zone_gap"] = np.array([0.0 if h == 1.0 else 50.0])
    q["action_change"] = np.zeros((1, 5))
    q["action_range"] = np.array([170.0, 170.0, 100.0, np.pi, np.pi])
    parts = reward_components(phase.reward, q, 2.5)
    total = sum(float(value[0]) for value in parts.values())
    assert total == pytest.approx(hand_reward(phase_name, land, d_obs, d_d, psi, d_d_dot, u, h, f_a), abs=1e-12)


def test_a_few_values_written_out():
    # LP4, 4 m from the berth, 0.05 rad off, 0.8 m from the quay, approaching at 0.2 m/s:
    # r_dd = 2.5 e^{-16/200} = 2.30779, r_psi = 2.5 e^{-0.0025/0.0578} = 2.39417,
    # r_obs = -2.5 e^{-0.32} = -1.81537, r_ddot = 0.2.
    q = {"l": [0.0], "d_obs": [0.8], "d_d": [4.0], "psi_tilde": [0.05], "d_d_dot": [-0.2], "u": [0.3]}
    q["zone_gap"] = [0.0]  # inside the harbour
    parts = reward_components(cached_phase("LP4").reward, {k: np.array(v) for k, v in q.items()}, 2.5)
    assert parts["r_dd"][0] == pytest.approx(2.30779, abs=1e-5)
    assert parts["r_psi"][0] == pytest.approx(2.39417, abs=1e-5)
    assert parts["r_obs"][0] == pytest.approx(-1.81537, abs=1e-5)
    assert parts["r_ddot"][0] == pytest.approx(0.2)
    # LP5 speeding in the harbour pays C_u = -5 on top.
    q5 = {**q, "u": [2.6]}
    assert reward_components(cached_phase("LP5").reward, {k: np.array(v) for k, v in q5.items()}, 2.5)["r_u"][0] == -5


def test_rate_penalty_thesis_4_7():
    phase = cached_phase("LP4-penalty")
    change = np.array([[17.0, -34.0, 10.0, np.pi / 10, 0.0]])
    q = {
        "l": np.zeros(1),
        "d_obs": np.ones(1),
        "d_d": np.ones(1),
        "psi_tilde": np.zeros(1),
        "d_d_dot": np.zeros(1),
        "u": np.zeros(1),
        "zone_gap": np.zeros(1),
        "action_change": change,
        "action_range": np.array([170.0, 170.0, 100.0, np.pi, np.pi]),
    }
    r_rate = reward_components(phase.reward, q, 2.5)["r_rate"][0]
    assert r_rate == pytest.approx(-0.15 * (0.1 + 0.2 + 0.1) - 0.15 * 0.1)


@pytest.mark.parametrize("phase_name", ["LP2-a", "LP4", "LP5", "LP4-penalty"])
def test_simulator_reward_equals_the_hand_formula_from_its_info(phase_name):
    phase = cached_phase(phase_name)
    sim = DockingSimulator(phase, 64)
    sim.reset(np.random.default_rng(4))
    rng = np.random.default_rng(5)
    for _ in range(3):
        _, reward, _, _, info = sim.step(
            np.zeros((64, 5)) if phase_name == "LP4-penalty" else rng.uniform(-1, 1, (64, 5))
        )
    if phase_name == "LP4-penalty":
        assert np.all(info["r_rate"] == 0.0)
    for i in range(64):
        f_a = info["f_a"][i] if "f_a" in info else 0.0
        expected = hand_reward(
            phase_name,
            info["l"][i],
            info["d_obs"][i],
            info["d_d"][i],
            info["psi_tilde"][i],
            info["d_d_dot"][i],
            info["nu"][i, 0],
            info["h"][i],
            f_a,
        )
        assert reward[i] == pytest.approx(expected, abs=1e-9)


def test_speed_margin_extends_the_speed_term_outside_the_harbour():
    """Thesis 5.3's proposal: with speed_margin = 100 m, speeding 60 m outside S_h is penalised too."""
    thesis = cached_phase("LP5").reward
    early = replace(thesis, speed_margin=100.0)
    gap, surge = np.array([0.0, 60.0, 150.0, 60.0]), np.array([3.0, 3.0, 3.0, 2.0])
    q = {name: np.zeros(4) for name in ("l", "d_obs", "d_d", "psi_tilde", "d_d_dot")}
    q.update(zone_gap=gap, u=surge)
    np.testing.assert_array_equal(reward_components(thesis, q, 2.5)["r_u"], [-5.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(reward_components(early, q, 2.5)["r_u"], [-5.0, -5.0, 0.0, 0.0])


def test_speed_limit_margin_penalises_surge_just_under_the_limit_inside_the_harbour_only():
    """With a 0.2 m/s margin, 2.4 m/s inside S_h costs C_u (the thesis: only above 2.5 m/s)."""
    thesis = cached_phase("LP5").reward
    margin = replace(thesis, speed_limit_margin=0.2)
    gap, surge = np.array([0.0, 0.0, 0.0, 60.0]), np.array([2.4, 2.25, 2.6, 2.4])
    q = {name: np.zeros(4) for name in ("l", "d_obs", "d_d", "psi_tilde", "d_d_dot")}
    q.update(zone_gap=gap, u=surge)
    np.testing.assert_array_equal(reward_components(thesis, q, 2.5)["r_u"], [0.0, 0.0, -5.0, 0.0])
    np.testing.assert_array_equal(reward_components(margin, q, 2.5)["r_u"], [-5.0, 0.0, -5.0, 0.0])


def test_zone_deceleration_penalises_approaching_the_zone_too_fast_to_slow_to_the_limit():
    """a = 0.04 m/s^2: 3.09 m/s is too fast 34 m outside (3.09^2 > 2.5^2 + 2 0.04 34), not 50 m outside."""
    w = replace(cached_phase("LP5").reward, zone_deceleration=0.04)
    gap, surge = np.array([34.0, 50.0, 34.0, 0.0, 500.0]), np.array([3.09, 3.09, 2.4, 2.6, 3.5])
    q = {name: np.zeros(5) for name in ("l", "d_obs", "d_d", "psi_tilde", "d_d_dot")}
    q.update(zone_gap=gap, u=surge)
    np.testing.assert_array_equal(reward_components(w, q, 2.5)["r_u"], [-5.0, 0.0, 0.0, -5.0, 0.0])


def test_braking_term_penalises_closing_faster_than_the_vessel_can_stop():
    """closing^2 > 2 a d_obs with a = 0.04 m/s^2: 2 m/s straight at a wall 40 m off is too fast, 60 m is not."""
    w = replace(cached_phase("LP5").reward, terms=("brake",))
    d_obs = np.array([40.0, 60.0, 40.0, 40.0, 40.0, 0.5])
    surge = np.array([2.0, 2.0, -2.0, 0.0, 2.0, 0.0])
    sway = np.array([0.0, 0.0, 0.0, 2.0, 2.0, 0.3])
    # obstacle dead ahead, ahead, ahead (moving astern), to starboard (psi~_obs = -pi/2), abeam to port, to starboard
    bearing = np.array([0.0, 0.0, 0.0, -np.pi / 2, np.pi / 2, -np.pi / 2])
    q = {name: np.zeros(6) for name in ("l", "d_d", "psi_tilde", "d_d_dot")}
    q.update(d_obs=d_obs, u=surge, v=sway, psi_tilde_obs=bearing)
    np.testing.assert_array_equal(reward_components(w, q, 2.5)["r_brake"], [-1.0, 0.0, 0.0, -1.0, 0.0, -1.0])


def test_hull_braking_term_reads_the_closest_vertex_closing_speed():
    """The r_brake test with the hull vertex's closing speed: a stern swinging at 0.4 m/s 1.5 m off a wall."""
    w = replace(cached_phase("LP4-brake").reward, terms=("brake_hull",))
    d_obs = np.array([1.5, 1.5, 1.5, 0.05])
    closing = np.array([0.4, -0.4, 0.3, 0.1])
    q = {name: np.zeros(4) for name in ("l", "d_d", "psi_tilde", "d_d_dot", "u")}
    q.update(d_obs=d_obs, hull_closing=closing)
    np.testing.assert_array_equal(reward_components(w, q, 2.5)["r_brake_hull"], [-1.0, 0.0, 0.0, -1.0])


def test_shield_term_pays_its_weight_where_the_action_failed_the_check():
    w = replace(variant_phase("LP3-near-field", **SHIELD_TERM).reward, terms=("shield",))
    q = {name: np.zeros(3) for name in ("l", "d_obs", "d_d", "psi_tilde", "d_d_dot", "u")}
    q["unsafe"] = np.array([True, False, True])
    np.testing.assert_array_equal(reward_components(w, q, 2.5)["r_shield"], [-2.0, 0.0, -2.0])


@pytest.mark.parametrize("margin", ["speed_margin", "speed_limit_margin", "zone_deceleration"])
def test_negative_speed_margins_are_rejected(margin):
    with pytest.raises(ConfigError, match=margin):
        load_phase("LP5", overrides={"reward": {margin: -1.0}})


def test_the_registry_names_the_terms_in_the_order_they_are_summed():
    assert tuple(REWARD_TERMS) == ("obs", "dd", "psi", "fa", "ddot", "u", "rate", "brake", "shield", "brake_hull")
    assert [term.info_name for term in REWARD_TERMS.values()] == [f"r_{name}" for name in REWARD_TERMS]
    assert {name for name, term in REWARD_TERMS.items() if not term.thesis} == {"brake", "shield", "brake_hull"}


@pytest.mark.parametrize("name", list(REWARD_TERMS))
def test_every_term_documents_its_equation_parameters_and_inputs(name):
    term = REWARD_TERMS[name]
    assert term.name == name and len(term.doc) > 40
    assert "eq. 3." in term.doc or "thesis 4.7" in term.doc or "not in the thesis" in term.doc
    assert term.inputs and (term.parameters or term.reads)
    for p in term.parameters:
        assert p.term == name and PARAMETERS[p.name] is p
        assert p.doc and p.unit and np.isfinite(p.default) and p.bound in ("", "positive", "non-negative")
    earlier = {other.info_name for other in list(REWARD_TERMS.values())[: list(REWARD_TERMS).index(name)]}
    for quantity in term.inputs:
        assert quantity in REWARD_INPUTS or quantity in earlier, quantity
    for read in term.reads:
        assert PARAMETERS[read].term != name
    # the formula takes its inputs, its own parameters, then those it reads, by these names
    assert tuple(inspect.signature(term.formula.py_func).parameters) == term.arguments
    assert term.formula.__doc__


def test_every_input_has_a_unit_and_a_doc():
    for entry in REWARD_INPUTS.values():
        assert entry.unit and entry.doc, entry.name


def test_shared_weights_belong_to_one_term_and_are_read_by_the_other():
    assert PARAMETERS["C_dd"].term == "dd" and "C_dd" in REWARD_TERMS["psi"].reads
    assert PARAMETERS["C_brake"].term == PARAMETERS["brake_deceleration"].term == "brake"
    assert REWARD_TERMS["brake_hull"].reads == ("C_brake", "brake_deceleration")
    assert REWARD_TERMS["brake_hull"].parameters == ()


def test_reward_config_has_one_field_per_parameter_with_its_default():
    columns = fields(RewardConfig)
    assert [c.name for c in columns] == ["terms", *PARAMETERS]
    w = RewardConfig(terms=("dd",))
    for name, p in PARAMETERS.items():
        assert getattr(w, name) == p.default
    assert pickle.loads(pickle.dumps(w)) == w  # a phase travels to subprocess envs
    # table 3.3
    assert (w.C_obsT, w.C_obs, w.s_obs, w.C_dd, w.s_dd, w.C_psi, w.s_psi) == (-600, -2.5, 1, 2.5, 10, 2.5, 0.17)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"terms": ["dd", "pis"]}, r"LP4.toml: reward.terms: unknown term 'pis'; did you mean 'psi'\?"),
        ({"terms": ["magic"]}, r"reward.terms: unknown term 'magic'; known: obs, dd, psi"),
        ({"terms": ["dd"], "C_pis": 1.0}, r"LP4.toml: reward.C_pis: unknown field; did you mean 'C_psi'\?"),
        ({"terms": ["dd"], "brake_decel": 0.1}, r"did you mean 'brake_deceleration'"),
        ({"terms": ["dd"], "s_psi": 0.0}, r"reward.s_psi: must be more than 0.0, got 0.0"),
        ({"terms": ["u"], "speed_margin": -1.0}, r"reward.speed_margin: must be at least 0.0, got -1.0"),
        ({"terms": ["dd"], "C_dd": "2.5"}, r"reward.C_dd: must be a number, got '2.5'"),
    ],
)
def test_unknown_terms_and_weights_are_refused_with_the_closest_name(table, message):
    with pytest.raises(ConfigError, match=message):
        load_phase("LP4", overrides={"reward": table})


def test_a_weight_of_a_term_the_phase_does_not_list_is_accepted_as_before():
    phase = load_phase("LP4", overrides={"reward": {"C_u": -3.0, "C_shield": -2.0}})
    assert "u" not in phase.reward.terms and phase.reward.C_u == -3.0 and phase.reward.C_shield == -2.0


def test_a_phase_file_error_names_the_file_and_the_closest_term(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text('extends = "LP4"\n[reward]\nterms = ["dd", "psi", "ob"]\n')
    with pytest.raises(ConfigError, match=r"typo.toml: reward.terms: unknown term 'ob'; did you mean 'obs'\?"):
        load_phase(path)


@pytest.mark.parametrize("name", KNOWN_PHASES)
def test_evaluate_needs_only_the_inputs_of_the_phase_terms(name):
    """Every bundled phase's reward evaluates from exactly the inputs its terms name (the rest may be absent)."""
    phase = cached_phase(name)
    reward = PhaseReward(phase.reward, phase.harbour.speed_limit)
    read = {q for term in reward.terms for q in REWARD_TERMS[term].inputs}
    if "r_dd" in read:  # r_psi reads r_dd, whose inputs it then needs
        read |= set(REWARD_TERMS["dd"].inputs)
    assert set(reward.inputs) == {q for q in read if q in REWARD_INPUTS and REWARD_INPUTS[q].shape}
    n = 3
    q = {name: np.zeros((n, 5)) if name == "action_change" else np.full(n, 0.5) for name in reward.inputs}
    q.update({"action_range": np.ones(5)} if "action_range" in q else {})
    q.update({"unsafe": np.ones(n, dtype=bool)} if "unsafe" in q else {})
    total, parts = reward.evaluate(q)
    assert total.shape == (n,) and list(parts) == [f"r_{term}" for term in reward.terms]
    np.testing.assert_array_equal(total, sum(parts.values()))


def test_a_missing_input_is_named_with_the_term_that_reads_it():
    reward = PhaseReward(cached_phase("LP5").reward, 2.5)
    q = {name: np.zeros(2) for name in ("l", "d_obs", "d_d", "psi_tilde", "d_d_dot", "u")}
    with pytest.raises(KeyError, match="reward input 'zone_gap' is missing: term u reads it"):
        reward.evaluate(q)


def test_heading_term_alone_reads_the_distance_term_it_does_not_sum():
    w = replace(cached_phase("LP4").reward, terms=("psi",))
    q = {"l": np.zeros(2), "d_d": np.array([4.0, 20.0]), "psi_tilde": np.array([0.05, 0.05])}
    parts = reward_components(w, q, 2.5)
    assert list(parts) == ["r_psi"]
    # r_dd = 2.30779 > C_dd / 2 at 4 m, 0.338 at 20 m
    np.testing.assert_allclose(parts["r_psi"], [2.5 * math.exp(-0.0025 / (2 * 0.17**2)), 0.0])
