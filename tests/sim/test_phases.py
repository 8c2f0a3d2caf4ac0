"""Learning phases as declarative configs (docs/model.md sections 4-7)."""

from __future__ import annotations

import numpy as np
import pytest

from asvdock.safety import shielded_simulator
from asvdock.sim.observations import FEATURES, STATE_VECTORS
from asvdock.sim.phase import BUNDLED_PHASES, load_phase, observing
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError, data_path
from conftest import WALL_INPUTS, cached_phase, variant_phase

EXPECTED = {
    "LP1-a": ("SV2", {"fa", "obs"}),
    "LP1-eta": ("SV1", {"dd", "psi", "obs"}),
    "LP2-a": ("SV2", {"fa", "obs", "ddot"}),
    "LP2-eta": ("SV1", {"dd", "psi", "obs", "ddot"}),
    "LP3": ("SV1", {"dd", "obs", "ddot"}),
    "LP4": ("SV1", {"dd", "psi", "obs", "ddot"}),
    "LP4-penalty": ("SV1", {"dd", "psi", "obs", "ddot", "rate"}),
    "LP4-extended": ("SV4", {"dd", "psi", "obs", "ddot", "rate"}),
    "LP5": ("SV3", {"dd", "psi", "obs", "ddot", "u"}),
}


@pytest.mark.parametrize("name", BUNDLED_PHASES)
def test_every_bundled_phase_loads_as_table_3_2_and_3_3(name):
    phase = cached_phase(name)
    vector, terms = EXPECTED[name]
    assert phase.name == name and phase.state_vector == vector and set(phase.reward.terms) == terms
    assert phase.actions == (("f1", "f2", "a1", "a2") if name == "LP3" else ("f1", "f2", "f3", "a1", "a2"))
    assert phase.episode_steps == 1200
    assert phase.observation_names == STATE_VECTORS[vector]
    w = phase.reward
    assert (w.C_obsT, w.C_obs, w.s_obs) == (-600.0, -2.5, 1.0)
    if "dd" in terms:
        assert (w.C_dd, w.s_dd) == (2.5, 10.0)
    if "psi" in terms:
        assert (w.C_psi, w.s_psi) == (2.5, 0.17)
    if "fa" in terms:
        assert (w.C_fa, w.s_fa) == (5.0, 0.4)
    if "u" in terms:
        assert w.C_u == -5.0
    if "rate" in terms:
        assert w.C_f == w.C_a == -0.15
    berth = np.array([700, 529.5, -np.pi / 27])
    if name.startswith(("LP1", "LP3")):
        np.testing.assert_allclose(phase.target_pose[:2], [700, 640])
    else:
        np.testing.assert_allclose(phase.target_pose, berth)
    assert phase.position_only == (name == "LP3")


def test_user_phase_extends_a_bundled_one(tmp_path):
    path = tmp_path / "soft.toml"
    path.write_text('extends = "LP4"\nname = "LP4-soft"\nepisode_steps = 300\n[reward]\nC_psi = 1.0\ns_dd = 30.0\n')
    phase = load_phase(path)
    assert phase.name == "LP4-soft" and phase.episode_steps == 300
    assert phase.reward.C_psi == 1.0 and phase.reward.s_dd == 30.0
    assert phase.reward.terms == cached_phase("LP4").reward.terms and phase.state_vector == "SV1"
    sim = DockingSimulator(phase, 4)
    sim.reset(np.random.default_rng(0))
    _, reward, *_ = sim.step(np.zeros((4, 5)))
    assert reward.shape == (4,) and np.all(np.isfinite(reward))
    # and a chain: a file extending the user's file, with another harbour given at load time
    child = tmp_path / "child.toml"
    child.write_text('extends = "soft.toml"\nname = "child"\n')
    assert load_phase(child).reward.C_psi == 1.0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('extends = "LP4"\nobservations = ["SV9"]', "observations: unknown feature 'SV9'"),
        ('extends = "LP4"\nactions = ["f2", "f1"]', "actions: expected a subset"),
        ('extends = "LP4"\nactions = ["f9"]', "actions"),
        ('extends = "LP4"\n[reward]\nterms = ["dd", "magic"]', r"reward.terms: unknown term"),
        ('extends = "LP4"\n[reward]\nC_magic = 1.0', "C_magic: unknown field"),
        ('extends = "LP4"\n[reward]\ns_dd = 0.0', "s_dd: must be more than 0"),
        ('extends = "LP4"\n[reward]\nC_dd = nan', "C_dd: must be a finite number"),
        ('extends = "LP4"\n[start]\nx = [10.0, -10.0]', r"start.x: lower bound"),
        ('extends = "LP4"\n[start]\nsea_surge = [2.0, 3.0]', "sea_surge and sea_heading"),
        ('extends = "LP4"\n[start]\nnear_fraction = 1.5', r"near_fraction: must be at most 1.0, got 1.5"),
        ('extends = "LP4"\n[start]\nnear_offset = [5.0, -5.0]', r"near_offset: lower bound"),
        ('extends = "LP4"\n[start]\nharbour_keep = 0.5', "harbour_keep: a share of a phase with sea starts"),
        ('extends = "LP5"\n[start]\nharbour_keep = 0.0', "harbour_keep: must be more than 0"),
        ('extends = "LP3"\n[start]\nopen_keep = 0.0', "open_keep: must be more than 0"),
        ('extends = "LP4"\n[start]\nadmissible_margin = 0.2', "admissible_margin: a margin of admissible_braking"),
        ('extends = "LP5"\n[start]\nadmissible_margin = -0.1', "admissible_margin"),
        ('extends = "LP3"\n[start]\nopen_clearance = -1.0', "open_clearance: must be at least 0.0, got -1.0"),
        ('extends = "LP3"\n[start]\nreplay_fraction = 0.3', "replay_fraction: needs replay_file"),
        ('extends = "LP3"\n[start]\nreplay_jitter = [1.0, 0.1]', "replay_jitter: needs replay_file"),
        ('extends = "LP3"\n[start]\nreplay_current = true', "replay_current: needs replay_file"),
        ('extends = "LP3"\n[start]\nreplay_target = true', "replay_target: needs replay_file"),
        ('extends = "LP3"\n[start]\nreplay_file = "absent.csv"', r"start.replay_file: no file .*absent.csv"),
        ('extends = "LP4"\n[target]\nberth = 3', "target.berth: harbour trondheim has no berth 3"),
        ('extends = "LP4"\nepisode_steps = 0', "episode_steps"),
        ('extends = "LP4"\nharbour = "atlantis"', "atlantis"),
        ('extends = "nothing"', "nothing: no such file"),
        ('extends = "cycle.toml"', "cycle"),
        ('name = "bare"', "missing field"),
    ],
)
def test_bad_phase_files_raise_config_error(tmp_path, text, message):
    path = tmp_path / "cycle.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_phase(path)


def test_unknown_phase_name():
    with pytest.raises(ConfigError, match="unknown phase"):
        load_phase("LP9")


@pytest.mark.parametrize("name", ["LP1-eta", "LP2-a", "LP3", "LP4", "LP5"])
def test_start_states_follow_table_3_5(name):
    phase = cached_phase(name)
    sim = DockingSimulator(phase, 400)
    eta, nu_r, target, *_ = sim.sample_starts(np.random.default_rng(1), 400)
    start = phase.start
    assert np.all(sim.scene.contact(eta) == 0)
    assert np.all(nu_r[:, 1:] == 0)
    np.testing.assert_allclose(target[:, :2], np.tile(phase.target_pose[:2], (400, 1)))
    offset = eta[:, :2] - target[:, :2]
    assert np.all((offset[:, 0] >= start.x[0]) & (offset[:, 0] <= start.x[1]))
    assert np.all((offset[:, 1] >= start.y[0]) & (offset[:, 1] <= start.y[1]))
    # the surge points the vessel towards its target
    ahead = np.cos(eta[:, 2]) * -offset[:, 0] + np.sin(eta[:, 2]) * -offset[:, 1]
    harbour_start = np.abs(nu_r[:, 0]) <= start.surge[1]  # LP5's sea starts always move ahead
    assert np.all(nu_r[harbour_start, 0] * ahead[harbour_start] >= 0)
    headings = set(np.round(target[:, 2], 9))
    psi_b = -np.pi / 27
    if name in ("LP2-a", "LP4", "LP5"):
        assert headings == {round(psi_b, 9), round(np.pi + psi_b, 9)}
    if name != "LP5":
        assert np.all(np.abs(nu_r[:, 0]) <= start.surge[1])
        relative = (eta[:, 2] - target[:, 2] + np.pi) % (2 * np.pi) - np.pi
        assert np.all(np.abs(relative) <= np.pi / 4 + 1e-12)


def test_near_starts_fall_close_to_the_target_and_leave_the_other_draws_unchanged(tmp_path):
    path = tmp_path / "LP3-near.toml"
    path.write_text('extends = "LP3"\n[start]\nnear_fraction = 0.5\nnear_offset = [-8.0, 8.0]')
    phase, plain = load_phase(path), cached_phase("LP3")
    eta, _, target, *_ = DockingSimulator(phase, 400).sample_starts(np.random.default_rng(4), 400)
    offset = np.abs(eta[:, :2] - target[:, :2])
    near = np.all(offset <= 8.0, axis=1)
    assert 0.5 < near.mean() < 1.0  # half of the draws, more of the valid starts (far draws are redrawn)
    assert np.all(offset.max(axis=1)[~near] > 8.0)
    plain_eta, *_ = DockingSimulator(plain, 400).sample_starts(np.random.default_rng(4), 400)
    assert np.mean(np.all(np.abs(plain_eta[:, :2] - target[:, :2]) <= 8.0, axis=1)) < 0.01


def test_harbour_keep_trades_harbour_starts_for_sea_starts_of_the_same_kind(tmp_path):
    path = tmp_path / "LP5-more-sea.toml"
    path.write_text('extends = "LP5"\n[start]\nharbour_keep = 0.3')
    shares, sea_surges = [], []
    for phase in (cached_phase("LP5"), load_phase(path)):
        sim = DockingSimulator(phase, 1000)
        eta, nu_r, *_ = sim.sample_starts(np.random.default_rng(5), 1000)
        at_sea = ~sim.scene.contact_and_zone_at(eta)[1]
        shares.append(at_sea.mean())
        sea_surges.append(nu_r[at_sea, 0])
    assert shares[1] > 1.5 * shares[0]
    assert abs(np.median(sea_surges[1]) - np.median(sea_surges[0])) < 0.15  # same draws, only more of them


def test_open_keep_trades_open_water_starts_for_starts_beside_the_walls(tmp_path):
    path = tmp_path / "LP3-walls.toml"
    path.write_text('extends = "LP3"\n[start]\nopen_keep = 0.3\nopen_clearance = 25.0')
    clearances = []
    for phase in (cached_phase("LP3"), load_phase(path)):
        sim = DockingSimulator(phase, 1000)
        eta, *_ = sim.sample_starts(np.random.default_rng(6), 1000)
        clearances.append(sim.scene.clearance(eta))
    near = [c <= 25.0 for c in clearances]
    assert near[1].mean() > 1.8 * near[0].mean()
    assert np.all(clearances[1] >= 0)
    assert abs(np.median(clearances[1][near[1]]) - np.median(clearances[0][near[0]])) < 3.0  # the same kind


@pytest.mark.parametrize("name", ["LP2-a", "LP3"])
def test_recoverable_starts_are_the_phases_less_those_the_shield_cannot_keep_clear(name):
    from asvdock.safety.shield import ContactShield

    draws = []
    for phase in (cached_phase(name), variant_phase(name, start={"recoverable": True})):
        sim = shielded_simulator(phase, 2000)
        eta, nu_r, _, speed, direction = sim.sample_starts(np.random.default_rng(7), 2000)
        draws.append((eta, ContactShield(sim).recoverable(eta, nu_r, speed, direction)))
    assert 0 < np.sum(~draws[0][1]) < 20  # the thesis's distribution has a few (0.2-0.25 %)
    assert np.all(draws[1][1])
    assert abs(np.median(draws[1][0][:, 0]) - np.median(draws[0][0][:, 0])) < 5.0  # otherwise the same draws


REPLAY_HEADER = "start_x,start_y,start_psi,start_u,start_v,start_r,success\n"


def test_replayed_starts_are_the_failed_rows_jittered_and_leave_the_other_draws_unchanged(tmp_path):
    (tmp_path / "failed.csv").write_text(
        REPLAY_HEADER + "620.0,700.0,0.5,0.3,0.0,0.0,False\n300.0,900.0,0.0,0.1,0.0,0.0,True\n"
    )
    path = tmp_path / "LP3-replay.toml"
    path.write_text(f'extends = "LP3"\n[start]\nreplay_file = "{tmp_path / "failed.csv"}"\nreplay_fraction = 0.4')
    phase = load_phase(path)
    assert phase.start.replay_states == ((620.0, 700.0, 0.5, 0.3, 0.0, 0.0),)  # the successful row is left out
    eta, nu_r, *_ = DockingSimulator(phase, 1000).sample_starts(np.random.default_rng(8), 1000)
    replayed = np.all(np.abs(eta[:, :2] - [620.0, 700.0]) <= 5.0, axis=1) & (np.abs(eta[:, 2] - 0.5) <= 0.1)
    assert 0.4 < replayed.mean() < 0.9  # 40 % of the draws, more of the starts (far draws are redrawn)
    np.testing.assert_array_equal(nu_r[replayed], np.tile([0.3, 0.0, 0.0], (int(replayed.sum()), 1)))
    assert np.ptp(eta[replayed, 0]) > 8.0 and np.ptp(eta[replayed, 2]) > 0.16  # jittered, not one state
    plain_eta, *_ = DockingSimulator(cached_phase("LP3"), 1000).sample_starts(np.random.default_rng(8), 1000)
    assert np.mean(np.all(np.abs(plain_eta[:, :2] - [620.0, 700.0]) <= 5.0, axis=1)) < 0.01


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("start_x,start_y\n1.0,2.0\n", "no column start_psi, start_u, start_v, start_r"),
        (REPLAY_HEADER + "1.0,2.0,0.0,0.0,0.0,0.0,True\n", "no start states"),
        (REPLAY_HEADER + "1.0,oops,0.0,0.0,0.0,0.0,False\n", "could not convert"),
        (REPLAY_HEADER + "1.0,inf,0.0,0.0,0.0,0.0,False\n", "must be finite"),
    ],
)
def test_bad_replay_files_raise_config_error(tmp_path, rows, message):
    (tmp_path / "starts.csv").write_text(rows)
    path = tmp_path / "LP3-replay.toml"
    path.write_text(f'extends = "LP3"\n[start]\nreplay_file = "{tmp_path / "starts.csv"}"\nreplay_fraction = 0.4')
    with pytest.raises(ConfigError, match=message):
        load_phase(path)


CURRENT_HEADER = "start_x,start_y,start_psi,start_u,start_v,start_r,current_speed_m_s,current_direction_rad,success\n"


def _replay_phase(tmp_path, rows: str, start: str, extends: str = "LP4-brake"):
    """A phase extending ``extends`` that replays ``rows`` (a CSV) with ``start``'s further settings."""
    (tmp_path / "failed.csv").write_text(rows)
    path = tmp_path / "replay.toml"
    path.write_text(
        f'extends = "{extends}"\n[start]\nreplay_file = "{tmp_path / "failed.csv"}"\nreplay_fraction = 0.4\n{start}'
    )
    return load_phase(path)


def _current_replay_phase(tmp_path, rows: str, keep: str = "true"):
    return _replay_phase(tmp_path, rows, f"replay_current = {keep}")


def test_replayed_starts_keep_their_recorded_current_where_the_phase_asks(tmp_path):
    phase = _current_replay_phase(tmp_path, CURRENT_HEADER + "620.0,700.0,0.5,0.3,0.0,0.0,0.25,0.785,False\n")
    assert phase.start.replay_currents == ((0.25, 0.785),)
    assert phase.start.current_speed[1] > 0  # LP4-brake draws a random current for the other starts
    eta, _, _, speed, direction = DockingSimulator(phase, 1000).sample_starts(np.random.default_rng(8), 1000)
    replayed = np.all(np.abs(eta[:, :2] - [620.0, 700.0]) <= 5.0, axis=1) & (np.abs(eta[:, 2] - 0.5) <= 0.1)
    assert replayed.mean() > 0.3
    np.testing.assert_array_equal(speed[replayed], 0.25)
    np.testing.assert_array_equal(direction[replayed], 0.785)
    assert np.ptp(speed[~replayed]) > 0.1  # drawn as usual
    fixed = DockingSimulator(phase, 1000, current=(0.1, 0.0)).sample_starts(np.random.default_rng(8), 1000)
    np.testing.assert_array_equal(fixed[3], 0.1)  # a current fixed by the caller wins
    plain = _current_replay_phase(tmp_path, CURRENT_HEADER + "620.0,700.0,0.5,0.3,0.0,0.0,0.25,0.785,False\n", "false")
    assert plain.start.replay_currents == ()


@pytest.mark.parametrize(
    ("rows", "keep", "message"),
    [
        (REPLAY_HEADER + "1.0,2.0,0.0,0.0,0.0,0.0,False\n", "true", "no column current_speed_m_s"),
        (CURRENT_HEADER + "1.0,2.0,0.0,0.0,0.0,0.0,-0.1,0.0,False\n", "true", "current speeds must be non-negative"),
        (CURRENT_HEADER + "1.0,2.0,0.0,0.0,0.0,0.0,0.1,nan,False\n", "true", "currents must be finite"),
        (CURRENT_HEADER + "1.0,2.0,0.0,0.0,0.0,0.0,0.1,0.0,False\n", '"yes"', "replay_current: must be true or false"),
    ],
)
def test_bad_replayed_currents_raise_config_error(tmp_path, rows, keep, message):
    with pytest.raises(ConfigError, match=message):
        _current_replay_phase(tmp_path, rows, keep)


TARGET_HEADER = "start_x,start_y,start_psi,start_u,start_v,start_r,target_x,target_y,target_psi,success\n"


def _target_replay_phase(tmp_path, rows: str, keep: str = "true"):
    return _replay_phase(tmp_path, rows, f"replay_jitter = [0.0, 0.0]\nreplay_target = {keep}", extends="LP4")


@pytest.mark.parametrize("keep", [True, False])
def test_replayed_starts_keep_their_recorded_target_where_the_phase_asks(tmp_path, keep):
    lp4 = cached_phase("LP4")
    x, y, psi = lp4.target_pose
    berth = np.array([x, y, np.angle(np.exp(1j * (psi + np.pi)))])  # the other of LP4's two berth headings
    row = f"620.0,700.0,0.5,0.3,0.0,0.0,{berth[0]},{berth[1]},{berth[2]},False\n"
    phase = _target_replay_phase(tmp_path, TARGET_HEADER + row, "true" if keep else "false")
    assert len(phase.start.replay_targets) == (1 if keep else 0)
    eta, _, target, _, _ = DockingSimulator(phase, 1000).sample_starts(np.random.default_rng(8), 1000)
    replayed = np.all(eta == [620.0, 700.0, 0.5], axis=1)
    assert replayed.mean() > 0.3
    recorded = np.all(np.isclose(target, berth), axis=1)
    if keep:
        assert recorded[replayed].all()
    else:
        assert 0.2 < recorded[replayed].mean() < 0.8  # one of the two berth headings, drawn as usual
    given = np.tile(lp4.target_pose, (50, 1))
    explicit = DockingSimulator(phase, 50).sample_starts(np.random.default_rng(8), 50, given)
    np.testing.assert_array_equal(explicit[2], given)  # targets given by the caller win


def test_replay_target_needs_target_columns(tmp_path):
    with pytest.raises(ConfigError, match="no column target_x"):
        _target_replay_phase(tmp_path, REPLAY_HEADER + "620.0,700.0,0.5,0.3,0.0,0.0,False\n")


def test_lp5_sea_starts_arrive_fast_and_can_brake(vessel):
    phase = cached_phase("LP5")
    sim = DockingSimulator(phase, 300)
    eta, nu_r, target, speed, direction = sim.sample_starts(np.random.default_rng(2), 300)
    _, in_zone = sim.scene.contact_and_zone_at(eta)
    at_sea = ~in_zone
    assert at_sea.sum() > 30 and in_zone.sum() > 30
    # Sea starts are classified with the first drawn heading; the sea heading can bring a hull that
    # stuck out of S_h fully inside, so "fast" is checked on the surge, not on the final h.
    fast = np.abs(nu_r[:, 0]) > 0.5
    assert np.all(fast[at_sea])
    assert np.all((nu_r[fast, 0] > 2.0) & (nu_r[fast, 0] < 3.5))
    assert np.all(np.abs(eta[fast, 2] + np.pi / 27) <= np.pi / 4 + 1e-12)
    assert np.mean(fast[in_zone]) < 0.1
    assert np.all(sim.brakes_safely(eta, nu_r, speed, direction))
    # braking really is needed: some raw draws fail the test (spec 7: about one in six)
    raw_eta, raw_nu, *_ = sim._draw(np.random.default_rng(3), target, (speed, direction))
    _, raw_zone = sim.scene.contact_and_zone_at(raw_eta)
    fine = sim.brakes_safely(raw_eta, raw_nu, speed, direction) | sim.scene.contact(raw_eta)
    assert not np.all(fine[~raw_zone])


def test_a_braking_margin_redraws_the_sea_starts_that_full_astern_keeps_only_just_under_the_limit():
    plain, margin = (
        DockingSimulator(cached_phase("LP5"), 2000),
        DockingSimulator(variant_phase("LP5", start={"admissible_margin": 0.2}), 2000),
    )
    assert margin.phase.start.admissible_margin == 0.2
    eta, nu_r, _, speed, direction = plain.sample_starts(np.random.default_rng(9), 2000)
    kept = margin.brakes_safely(eta, nu_r, speed, direction)
    assert 0 < np.sum(~kept) < 60  # the spec's rule admits a few that the margin does not
    eta, nu_r, _, speed, direction = margin.sample_starts(np.random.default_rng(9), 2000)
    assert np.all(margin.brakes_safely(eta, nu_r, speed, direction))


NEAR_FIELD = ("x_near", "y_near")


def test_observing_appends_the_inputs_an_agent_reads_to_the_phase_it_varies():
    lp3 = cached_phase("LP3")
    near = observing(lp3, (*lp3.observation_names, *NEAR_FIELD))
    assert near.observation_names == (*STATE_VECTORS["SV1"], *NEAR_FIELD) and near.near_field_column == 9
    assert near.start == lp3.start and near.reward == lp3.reward
    assert observing(lp3, lp3.observation_names) is lp3
    assert observing(lp3, None) is lp3
    lp5 = cached_phase("LP5")
    assert observing(lp5, lp3.observation_names) is lp5  # not LP5's inputs plus more


def test_variant_phases_list_their_inputs_by_name_in_any_order():
    log = variant_phase("LP4-brake", observations=["SV1", "x_near", "y_near", "u_r", "v_r"])
    assert log.observation_names[-4:] == (*NEAR_FIELD, "u_r", "v_r")
    zone = variant_phase("LP5-brake", observations=["SV3", "x_near", "y_near", "zone_gap"])
    assert zone.observation_names[-3:] == (*NEAR_FIELD, "zone_gap") and zone.needs_zone_gap
    assert zone.column("zone_gap") == len(zone.observation_names) - 1
    walls = variant_phase("LP3-near-field", observations=["SV1", "x_near", "y_near", *WALL_INPUTS])
    assert walls.observation_names == (*cached_phase("LP3-near-field").observation_names, *WALL_INPUTS)
    seen = observing(cached_phase("LP3"), walls.observation_names)
    assert seen.observation_names == walls.observation_names and seen.start == cached_phase("LP3").start
    reordered = observing(cached_phase("LP4"), (*STATE_VECTORS["SV1"], "zone_gap", "u_r", *NEAR_FIELD))
    assert reordered.needs_zone_gap and reordered.near_field_column == 11


def test_every_feature_is_documented_with_a_unit():
    for name, feature in FEATURES.items():
        assert feature.name == name and feature.unit and len(feature.doc) > 5
    assert all(feature.thesis for vector in STATE_VECTORS.values() for feature in map(FEATURES.get, vector))


@pytest.mark.parametrize(
    ("observations", "message"),
    [
        ('["SV1", "x_neer"]', "unknown feature 'x_neer'; did you mean 'x_near'"),
        ('["SV5"]', "unknown feature 'SV5'; did you mean 'SV."),
        ('["SV1", "u"]', "feature.s. u listed twice"),
        ("[]", "at least one feature"),
        ("3", "observations: must be a list, got 3"),
    ],
)
def test_a_bad_observation_list_is_refused_naming_the_feature(tmp_path, observations, message):
    path = tmp_path / "bad.toml"
    path.write_text(f'extends = "LP4"\nname = "bad"\nobservations = {observations}\n')
    with pytest.raises(ConfigError, match=message):
        load_phase(path)


@pytest.mark.parametrize(
    ("setting", "field"),
    [
        ('shielded = "no"', "shielded"),
        ('[start]\nadmissible_braking = "false"', "admissible_braking"),
        ('[target]\nposition_only = "true"', "position_only"),
    ],
)
def test_phase_switches_must_be_toml_booleans(tmp_path, setting, field):
    path = tmp_path / "bad.toml"
    path.write_text(f'extends = "LP5-brake"\nname = "bad"\n{setting}\n')
    with pytest.raises(ConfigError, match=f"{field}: must be true or false"):
        load_phase(path)


def test_fender_speed_is_off_in_the_thesis_phases_and_read_from_a_variant(tmp_path):
    assert load_phase("LP2-eta").fender_speed == 0.0
    path = tmp_path / "fenders.toml"
    path.write_text('extends = "LP3"\nname = "LP3-fender"\nfender_speed = 0.1\n')
    assert load_phase(path).fender_speed == 0.1
    path.write_text('extends = "LP3"\nname = "bad"\nfender_speed = -0.1\n')
    with pytest.raises(ConfigError, match="fender_speed"):
        load_phase(path)


@pytest.mark.parametrize(
    ("spelling", "name"),
    [("LP1eta", "LP1-eta"), ("asvdock/LP1eta-v0", "LP1-eta"), ("lp4", "LP4"), ("LP4penalty", "LP4-penalty")],
)
def test_a_phase_is_named_by_its_name_or_its_env_id_spelling(spelling, name):
    assert load_phase(spelling).name == name


def test_a_misspelt_phase_suggests_the_closest_name():
    with pytest.raises(ConfigError, match="unknown phase 'LP4-penalti': did you mean 'LP4-penalty'"):
        load_phase("LP4-penalti")


@pytest.mark.parametrize(
    ("target", "where"),
    [
        ("pose = [650.0, 100.0, 0.0]", r"target\.pose: the target \(650, 100\) is on land"),
        ("berth = 0\noffset = [0.0, -500.0, 0.0]", r"target\.offset: the target .* is on land"),
    ],
)
def test_a_target_on_land_is_refused(tmp_path, target, where):
    path = tmp_path / "p.toml"
    path.write_text(f'extends = "LP4"\nharbour = "basin"\n[target]\n{target}\n')
    with pytest.raises(ConfigError, match=where):
        load_phase(path)


def test_relative_paths_in_a_phase_file_are_read_from_its_folder(tmp_path, monkeypatch):
    folder = tmp_path / "project"
    (folder / "harbours").mkdir(parents=True)
    (folder / "harbours" / "mine.toml").write_text(data_path("harbours", "basin.toml").read_text())
    (folder / "base.toml").write_text('extends = "LP4"\nname = "base"\nharbour = "harbours/mine.toml"\n')
    (folder / "sub").mkdir()
    (folder / "sub" / "p.toml").write_text('extends = "../base.toml"\nname = "p"\n')
    monkeypatch.chdir(tmp_path)  # not the phase files' folder
    phase = load_phase(folder / "sub" / "p.toml")
    assert phase.harbour.name == "basin" and phase.name == "p"
