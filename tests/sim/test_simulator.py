"""The batched simulator core: fast measurements vs plain geometry, thesis starts, invariance, actions."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from asvdock.model.geometry import (
    body_to_world,
    closest_obstacle,
    convex_intersection_area,
    polygon_area,
    ray_to_boundary,
    signed_distances,
    wrap_angle,
)
from asvdock.model.harbour import load_harbour
from asvdock.model.scene import near_fields
from asvdock.model.vessel import euler_step, load_vessel, thrust
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator, berth_rectangles, phase_scene
from conftest import WALL_INPUTS, cached_phase, thesis_rows, thesis_state, variant_phase
from model.test_harbour import transformed_layout


def plain_measurements(vessel, phase, eta, target):
    """Spec section 4 evaluated with the general geometry functions, one formula per quantity."""
    area, zone = phase.harbour.docking_area, phase.harbour.speed_zone
    hull = body_to_world(vessel.safety_hull, eta)
    distances = signed_distances(hull, area.A, area.b)
    p = eta[:, :2]
    to_target = target[:, :2] - p
    c, s = np.cos(eta[:, 2]), np.sin(eta[:, 2])
    x_tilde = c * to_target[:, 0] + s * to_target[:, 1]
    y_tilde = -s * to_target[:, 0] + c * to_target[:, 1]
    obstacle = closest_obstacle(hull, area.A, area.b)
    vector = obstacle - p
    reach = np.linalg.norm(vector, axis=1)
    body = np.stack([c * vector[:, 0] + s * vector[:, 1], -s * vector[:, 0] + c * vector[:, 1]], axis=1)
    extent = ray_to_boundary(vessel.safety_hull_A, vessel.safety_hull_b, body / reach[:, None])
    overlap = convex_intersection_area(hull, berth_rectangles(phase, target)) / polygon_area(vessel.safety_hull)
    return {
        "x_tilde": x_tilde,
        "y_tilde": y_tilde,
        "psi_tilde": wrap_angle(eta[:, 2] - target[:, 2]),
        "d_d": np.hypot(x_tilde, y_tilde),
        "l": np.any(distances < 0, axis=(1, 2)).astype(float),
        "h": zone.contains(hull).astype(float),
        "d_obs": np.maximum(reach - extent, 0.0),
        "psi_tilde_obs": wrap_angle(eta[:, 2] - np.arctan2(vector[:, 1], vector[:, 0])),
        "f_a": overlap,
    }


def random_poses(rng, n, harbour, spread=450.0):
    centre = harbour.berth.pose
    eta = np.empty((n, 3))
    eta[:, 0] = centre[0] + rng.uniform(-spread, spread, n)
    eta[:, 1] = centre[1] + rng.uniform(-spread, spread, n)
    eta[:, 2] = rng.uniform(-np.pi, np.pi, n)
    return eta


def near_berth(rng, n, harbour):
    eta = np.tile(harbour.berth.pose, (n, 1))
    eta[:, :2] += rng.normal(0, 15, (n, 2))
    eta[:, 2] += rng.normal(0, 0.3, n)
    return eta


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scene_measure_equals_plain_geometry(vessel, seed):
    phase = cached_phase("LP2-a")
    rng = np.random.default_rng(seed)
    eta = np.vstack([random_poses(rng, 300, phase.harbour), near_berth(rng, 300, phase.harbour)])
    target = np.tile(phase.target_pose, (len(eta), 1))
    target[::2, 2] += np.pi
    nu = rng.normal(size=(len(eta), 3))
    m = phase_scene(vessel, phase).measure(eta, nu, target)
    expected = plain_measurements(vessel, phase, eta, target)
    for name, values in expected.items():
        np.testing.assert_allclose(getattr(m, name), values, rtol=1e-9, atol=1e-9, err_msg=name)
    assert m.nu is nu
    assert 0 < m.l.mean() < 1 and 0 < m.h.mean() < 1 and np.any(m.f_a > 0.5)


def test_overlap_at_the_berth_is_one_and_symmetric(vessel, harbour):
    phase = cached_phase("LP2-a")
    scene = phase_scene(vessel, phase)
    pose = harbour.berth.pose
    eta = pose + np.array([[0, 0, 0], [0, 0, np.pi], [100.0, 0, 0], [0, 0, np.pi / 2]])
    target = np.tile(pose, (4, 1))
    f_a = scene.overlap(eta, np.cos(eta[:, 2]), np.sin(eta[:, 2]), target)
    assert f_a[0] == pytest.approx(1.0, abs=1e-9)
    assert f_a[1] == pytest.approx(1.0, abs=1e-9)  # the box is the hull's symmetric bounding box
    assert f_a[2] == 0.0
    expected = plain_measurements(vessel, phase, eta, target)["f_a"]
    np.testing.assert_allclose(f_a, expected, atol=1e-9)


def test_every_thesis_start_is_valid_in_the_default_layout(vessel):
    rows = thesis_rows()
    assert len(rows) >= 70
    phase = cached_phase("LP4")
    states = np.array([thesis_state(row) for row in rows])
    target = np.tile(phase.target_pose, (len(states), 1))
    m = phase_scene(vessel, phase).measure(states[:, :3], states[:, 3:], target)
    assert np.all(m.l == 0), [rows[i]["table"] for i in np.flatnonzero(m.l)]


def test_lp5_starts_fall_inside_and_outside_the_harbour_as_spec_3(vessel):
    rows = [row for row in thesis_rows() if row["phase"] == "LP5"]
    phase = cached_phase("LP5")
    states = np.array([thesis_state(row) for row in rows])
    m = phase_scene(vessel, phase).measure(states[:, :3], states[:, 3:], np.tile(phase.target_pose, (len(rows), 1)))
    outside = np.isin(np.round(states[:, 3], 3), [3.0, 1.178, 3.21])
    assert outside.sum() == 3 and len(rows) == 6
    assert np.all(m.h[outside] == 0.0) and np.all(m.l == 0.0)
    assert np.all(states[outside, 0] < 500) and np.all(states[~outside, 0] > 500)
    zone = phase.harbour.speed_zone
    origin_inside = zone.contains(states[:, None, :2])
    np.testing.assert_array_equal(origin_inside, ~outside)
    # h needs the whole safety hull inside: the failed start (524, 639, -2.598) points its bow out of S_h.
    np.testing.assert_array_equal(m.h, [0.0, 1.0, 1.0, 0.0, 0.0, 0.0])


def test_translating_and_rotating_the_scene_leaves_sv1_unchanged(tmp_path, harbour):
    angle, shift = 1.1, np.array([-2500.0, 800.0])
    path = tmp_path / "moved.toml"
    path.write_text(transformed_layout(angle, tuple(shift), harbour))
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    phase = cached_phase("LP4")
    moved_phase = load_phase("LP4", harbour=path)
    n = 48
    original = DockingSimulator(phase, n)
    moved = DockingSimulator(moved_phase, n)
    obs = original.reset(np.random.default_rng(7))
    states = np.hstack([original.eta, original.nu_r])
    moved_states = states.copy()
    moved_states[:, :2] = states[:, :2] @ rotation.T + shift
    moved_states[:, 2] += angle
    moved_targets = original.target.copy()
    moved_targets[:, :2] = moved_targets[:, :2] @ rotation.T + shift
    moved_targets[:, 2] += angle
    moved_obs = moved.reset(np.random.default_rng(0), states=moved_states, targets=moved_targets)
    np.testing.assert_allclose(moved_obs, obs, atol=1e-7)
    rng = np.random.default_rng(8)
    for _ in range(40):
        action = rng.uniform(-1, 1, (n, 5))
        obs, reward, *_ = original.step(action)
        moved_obs, moved_reward, *_ = moved.step(action)
        np.testing.assert_allclose(moved_obs, obs, atol=1e-6)
        np.testing.assert_allclose(moved_reward, reward, atol=1e-6)


def test_nan_action_names_the_entry_and_large_actions_saturate():
    sim = DockingSimulator(cached_phase("LP3"), 3)
    sim.reset(np.random.default_rng(0))
    action = np.zeros((3, 4))
    action[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"vessel 2, entry 1 \(f2\)"):
        sim.step(action)
    action[2, 1] = -np.inf
    with pytest.raises(ValueError, match="-inf at vessel 2, entry 1"):
        sim.step(action)
    with pytest.raises(ValueError, match="shape"):
        sim.step(np.zeros((3, 5)))
    physical = sim.physical_action(np.array([[5.0, -5.0, 2.0, -1e300], [1.0, -1.0, 1.0, -1.0], [0, 0, 0, 0]]))
    np.testing.assert_allclose(physical[0], physical[1])
    np.testing.assert_allclose(physical[1], [100.0, -70.0, 0.0, np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(physical[2], [15.0, 15.0, 0.0, 0.0, 0.0])
    huge = np.full((3, 4), 1e308)
    np.testing.assert_allclose(sim.physical_action(huge)[0], [100.0, 100.0, 0.0, np.pi / 2, np.pi / 2])


def test_partial_reset_matches_a_fresh_simulator():
    phase = cached_phase("LP2-a")
    sim = DockingSimulator(phase, 6)
    sim.reset(np.random.default_rng(0))
    for _ in range(5):
        sim.step(np.random.default_rng(1).uniform(-1, 1, (6, 5)))
    state = np.array([[650.0, 560.0, 0.2, 0.3, 0.0, 0.0], [720.0, 600.0, -0.1, -0.2, 0.0, 0.0]])
    target = np.tile(phase.target_pose, (2, 1))
    obs = sim.reset(np.random.default_rng(2), indices=np.array([1, 4]), states=state, targets=target)
    fresh = DockingSimulator(phase, 2).reset(np.random.default_rng(3), states=state, targets=target)
    np.testing.assert_allclose(obs, fresh)
    np.testing.assert_allclose(sim.observations()[[1, 4]], fresh)
    assert np.all(sim.elapsed[[1, 4]] == 0) and np.all(sim.elapsed[[0, 2, 3, 5]] == 5)


def test_near_field_inputs_follow_the_target_offset_close_by_and_saturate_far_away():
    phase = cached_phase("LP3-near-field")
    assert phase.observation_names == (*cached_phase("LP3").observation_names, "x_near", "y_near")
    target = np.tile(phase.target_pose, (3, 1))
    states = np.zeros((3, 6))
    states[:, :3] = [[700.0, 639.5, 0.0], [700.0, 635.0, np.pi / 2], [300.0, 640.0, 0.0]]
    obs = DockingSimulator(phase, 3).reset(np.random.default_rng(0), states=states, targets=target)
    np.testing.assert_allclose(obs[0, -2:], [0.0, 0.5 / 1.1])  # 0.5 m: almost x~, y~ themselves
    np.testing.assert_allclose(obs[1, -2:], [5.0 / 2.0, 0.0], atol=1e-12)  # 5 m ahead: halved
    np.testing.assert_allclose(obs[2, -2:], [400.0 / 81.0, 0.0])  # 400 m: ~5 m along the bearing
    np.testing.assert_allclose(
        obs[:, :9],
        DockingSimulator(cached_phase("LP3"), 3).reset(np.random.default_rng(0), states=states, targets=target),
    )


@pytest.mark.parametrize(("base", "state_vector"), [("LP5-near-field", "SV3"), ("LP4-extended-precise", "SV4")])
def test_near_field_inputs_follow_the_other_state_vectors_too(base, state_vector):
    phase = variant_phase(base, observations=[state_vector, "x_near", "y_near"])
    base = DockingSimulator(without(phase, "x_near", "y_near"), 64)
    sim = DockingSimulator(phase, 64)
    obs = sim.reset(np.random.default_rng(5))
    plain = base.reset(np.random.default_rng(5))
    np.testing.assert_allclose(obs[:, :-2], plain)
    np.testing.assert_allclose(obs[:, -2:], near_fields(obs[:, 0], obs[:, 1]).T)


@pytest.mark.parametrize("name", ["LP4-brake", "LP5-precise"])
def test_speed_log_inputs_are_the_velocity_through_the_water_and_show_the_current(name):
    phase = with_inputs(cached_phase(name), "u_r", "v_r")
    states = np.array([[600.0, 650.0, 0.3, 1.0, 0.2, 0.0], [600.0, 640.0, -2.0, -0.5, 0.0, 0.01]])
    sim = DockingSimulator(phase, 2, current=(0.25, np.pi / 4))
    obs = sim.reset(np.random.default_rng(0), states=states)
    plain = DockingSimulator(without(phase, "u_r", "v_r"), 2, current=(0.25, np.pi / 4))
    np.testing.assert_allclose(obs[:, :-2], plain.reset(np.random.default_rng(0), states=states))
    np.testing.assert_allclose(obs[:, -2:], states[:, 3:5])
    psi = states[:, 2]
    current_in_body = 0.25 * np.column_stack([np.cos(np.pi / 4 - psi), np.sin(np.pi / 4 - psi)])
    u_v = [phase.observation_names.index(name) for name in ("u", "v")]
    np.testing.assert_allclose(obs[:, u_v] - obs[:, -2:], current_in_body, atol=1e-12)


def test_wall_inputs_are_each_hull_vertex_clearance_and_its_closing_speed():
    phase = variant_phase("LP4-brake", observations=["SV1", "x_near", "y_near", *WALL_INPUTS])
    states = np.array(
        [
            [600.0, 650.0, 0.3, 1.0, 0.2, 0.01],
            [975.0, 660.0, 2.9, 0.4, -0.1, -0.02],
            [700.0, 540.0, 3.0, -0.3, 0.0, 0.0],
        ]
    )
    sim = DockingSimulator(phase, 3, current=(0.25, np.pi / 4))
    obs = sim.reset(np.random.default_rng(0), states=states)
    plain = DockingSimulator(without(phase, *WALLS), 3, current=(0.25, np.pi / 4))
    np.testing.assert_allclose(obs[:, :-10], plain.reset(np.random.default_rng(0), states=states))
    area = phase.harbour.docking_area
    corners = body_to_world(sim.vessel.safety_hull, states[:, :3])  # (N, K, 2)
    gaps = signed_distances(corners, area.A, area.b).min(axis=-1)
    np.testing.assert_allclose(obs[:, -10:-5], np.maximum(1.0 - gaps / 20.0, 0.0), atol=1e-9)
    assert np.any(gaps < 20.0) and np.any(gaps > 20.0)
    # the closing speed is the rate at which each gap shrinks as the vessel moves on for 1 ms
    nu = sim.measurements.nu
    moved = states[:, :3] + 1e-3 * np.column_stack([velocity_in_world(states[:, 2], nu), nu[:, 2]])
    later = signed_distances(body_to_world(sim.vessel.safety_hull, moved), area.A, area.b).min(axis=-1)
    near = gaps < 20.0
    np.testing.assert_allclose(obs[:, -5:][near], ((gaps - later) / 1e-3)[near], atol=1e-4)
    np.testing.assert_array_equal(obs[:, -5:][~near], 0.0)
    logged = DockingSimulator(insert_before(phase, "near_0", "u_r", "v_r"), 3, current=(0.25, np.pi / 4))
    both = logged.reset(np.random.default_rng(0), states=states)
    np.testing.assert_allclose(both[:, -12:-10], states[:, 3:5])  # the speed log before the wall inputs
    np.testing.assert_allclose(both[:, -10:], obs[:, -10:])


def test_wall_inputs_need_a_five_vertex_safety_hull():
    four_corners = replace(load_vessel(), hull=load_vessel().hull[:4])
    with pytest.raises(ValueError, match="safety hull has 4"):
        DockingSimulator(variant_phase("LP4", observations=["SV1", *WALL_INPUTS]), 1, vessel=four_corners)
    DockingSimulator(cached_phase("LP4"), 1, vessel=four_corners)  # without the wall inputs any hull will do


WALLS = (*(f"near_{k}" for k in range(5)), *(f"closing_{k}" for k in range(5)))


def without(phase, *names):
    """``phase`` without the inputs ``names``."""
    return replace(phase, observations=tuple(n for n in phase.observations if n not in names))


def with_inputs(phase, *names):
    """``phase`` with the inputs ``names`` appended (where it lacks them)."""
    return replace(phase, observations=(*without(phase, *names).observations, *names))


def insert_before(phase, feature, *names):
    """``phase`` with the inputs ``names`` inserted before ``feature``."""
    at = phase.observations.index(feature)
    return replace(phase, observations=(*phase.observations[:at], *names, *phase.observations[at:]))


def velocity_in_world(psi: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """(N, 2): the body velocity over ground ``nu`` [m/s] in NED."""
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack([c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1]])


def test_velocity_observation_is_over_ground_with_current():
    phase = cached_phase("LP4")
    sim = DockingSimulator(phase, 1, current=(0.25, np.pi / 4))
    obs = sim.reset(np.random.default_rng(0), states=np.array([[600.0, 650.0, 0.0, 0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(obs[0, 3:5], [0.25 / np.sqrt(2), 0.25 / np.sqrt(2)])
    other = DockingSimulator(replace(phase, harbour=load_harbour()), 1)
    assert other.reset(np.random.default_rng(0), states=np.array([[600.0, 650, 0, 0, 0, 0]]))[0, 3] == 0.0


def test_zone_gap_is_zero_exactly_inside_the_harbour():
    phase = cached_phase("LP5")
    sim = DockingSimulator(phase, 512)
    sim.reset(np.random.default_rng(3))
    m = sim.measurements
    inside = m.h > 0.5
    assert inside.any() and (~inside).any()
    np.testing.assert_array_equal(m.zone_gap[inside], 0.0)
    assert np.all(m.zone_gap[~inside] > 0.0)


@pytest.mark.parametrize(
    ("along", "across", "loss"),
    [(1.0, 0.0, 0.0003), (-1.0, 0.0, 0.0136), (0.0, 1.0, 0.0569), (0.0, -1.0, 0.0569)],
)
def test_overlap_loss_of_a_one_metre_shift(along, across, loss):
    """The figures LP1-a-precise.toml quotes: f_a barely changes when the hull moves 1 m along the rectangle."""
    phase = cached_phase("LP1-a")
    target = np.array([phase.target_pose])
    c, s = np.cos(target[0, 2]), np.sin(target[0, 2])
    eta = target + np.array([[c * along - s * across, s * along + c * across, 0.0]])
    f_a = phase_scene(load_vessel(), phase).measure(eta, np.zeros((1, 3)), target).f_a[0]
    assert 1.0 - f_a == pytest.approx(loss, abs=5e-5)


@pytest.mark.parametrize("phase_name", ["LP3", "LP4-extended"])
def test_step_advances_as_the_public_thrust_and_euler_functions(phase_name):
    """The step's fused kernel (action map, thrust, Euler) equals physical_action -> thrust -> euler_step."""
    sim = DockingSimulator(cached_phase(phase_name), 16, current=(0.2, 0.7))
    sim.reset(np.random.default_rng(3))
    rng = np.random.default_rng(4)
    for _ in range(3):
        action = rng.uniform(-1.3, 1.3, (16, len(sim.action_indices)))
        physical = sim.physical_action(action)
        expected = euler_step(sim.vessel, sim.eta, sim.nu_r, thrust(sim.vessel, physical), (0.2, 0.7))
        previous = sim.last_action.copy()
        _, _, _, _, info = sim.step(action)
        np.testing.assert_array_equal(info["action"], physical)
        np.testing.assert_allclose(sim.eta, expected[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(sim.nu_r, expected[1], rtol=0, atol=1e-12)
        normalised = (physical - sim.vessel.action_mean) / sim.vessel.action_scale
        np.testing.assert_allclose(sim.last_action, normalised)
    np.testing.assert_allclose(sim.action_change, normalised - previous)


def test_zone_input_is_the_distance_into_the_speed_zone_saturated():
    phase = variant_phase("LP5-brake", observations=["SV3", "x_near", "y_near", "zone_gap"])
    states = np.array(
        [[700.0, 600.0, 0.0, 1.0, 0.0, 0.0], [400.0, 800.0, -0.5, 3.0, 0.0, 0.0], [500.0, 3000.0, -0.5, 3.0, 0.0, 0.0]]
    )
    sim = DockingSimulator(phase, 3)
    obs = sim.reset(np.random.default_rng(0), states=states)
    plain = DockingSimulator(without(phase, "zone_gap"), 3).reset(np.random.default_rng(0), states=states)
    column = phase.column("zone_gap")
    assert phase.observation_names[column] == "zone_gap" and column == plain.shape[1]
    np.testing.assert_allclose(obs[:, :column], plain)
    _, zone = sim.scene._least_distances(states[:, :3])
    np.testing.assert_allclose(obs[:, column], np.minimum(np.maximum(-zone, 0.0), 200.0))
    h = obs[:, phase.observation_names.index("h")]
    assert h[0] == 1.0 and obs[0, column] == 0.0
    assert h[1] == 0.0 and 0.0 < obs[1, column] < 200.0
    assert obs[2, column] == 200.0


def test_hull_closing_is_the_rate_at_which_the_closest_vertex_nears_its_edge_yaw_included():
    scene = DockingSimulator(cached_phase("LP4"), 1).scene
    rng = np.random.default_rng(3)
    eta = np.array([[600.0, 552.0, -0.116]] * 6)
    nu = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-0.3, 0.3, 6), rng.uniform(-0.01, 0.01, 6)])
    nu[0] = [0.0, 0.0, 0.01]  # pure yaw: a corner swings towards or away from the quay
    closing = scene.measure(eta, nu, np.array([[700.0, 529.5, -0.116]] * 6)).hull_closing
    dt = 1e-4
    cos, sin = np.cos(eta[:, 2]), np.sin(eta[:, 2])
    moved = eta + dt * np.column_stack([cos * nu[:, 0] - sin * nu[:, 1], sin * nu[:, 0] + cos * nu[:, 1], nu[:, 2]])
    before, after = scene.clearance(eta), scene.clearance(moved)
    assert np.all(before > 0)
    np.testing.assert_allclose(closing, (before - after) / dt, atol=1e-5)
    assert abs(closing[0]) > 0.1  # 0.01 rad/s on a lever of tens of metres


# ----------------------------------------------------------------------------- fenders on the quay
def poses_across_the_quay(scene, depths):
    """The berth pose moved towards the quay until its safety hull is ``depths`` [m] beyond it."""
    berth = scene.harbour.berth.pose
    normal = scene.harbour.docking_area.A[scene.quay_lines[0]]
    clearance = scene.clearance(berth[None])[0]
    eta = np.tile(berth, (len(depths), 1))
    eta[:, :2] += np.outer(clearance + np.asarray(depths), normal)
    return eta


def towards_the_quay(scene, eta, speed):
    """Body velocities over ground ``(N, 3)`` moving each vessel at ``speed`` [m/s] straight at the quay."""
    normal = scene.harbour.docking_area.A[scene.quay_lines[0]]
    cos, sin = np.cos(eta[:, 2]), np.sin(eta[:, 2])
    surge, sway = cos * normal[0] + sin * normal[1], cos * normal[1] - sin * normal[0]
    return np.column_stack([speed * surge, speed * sway, np.zeros(len(eta))])


def test_the_quay_is_the_docking_area_edge_beside_the_berth():
    scene = DockingSimulator(cached_phase("LP2-eta"), 1).scene
    area = scene.harbour.docking_area
    np.testing.assert_array_equal(scene.quay_lines, [0])  # -x - 8.57 y <= -5163.85 (spec section 3)
    np.testing.assert_allclose(area.A[0], -np.array([1.0, 8.57]) / np.hypot(1.0, 8.57))


def test_a_slow_touch_of_the_quay_rests_on_the_fenders_and_anything_else_is_a_crash():
    scene = DockingSimulator(cached_phase("LP2-eta"), 1).scene
    margin = 0.1 * 7.0  # the safety hull's beam exceeds the hull's by 10 %: 0.7 m each side
    eta = poses_across_the_quay(scene, [0.3, 0.3, margin + 0.1, -0.3])
    nu = towards_the_quay(scene, eta, 0.05)
    nu[1] = towards_the_quay(scene, eta[1:2], 0.2)[0]
    assert list(scene.contact(eta)) == [True, True, True, False]
    touch = scene.fender_touch(eta, nu, 0.1)
    # slow and shallow: fenders; too fast; the hull itself beyond the quay; no contact at all
    assert list(touch) == [True, False, False, False]
    away = scene.fender_touch(eta[:1], -nu[:1], 0.1)
    assert away[0]  # moving off the quay is no crash either


def test_a_yawing_corner_counts_its_own_closing_speed():
    scene = DockingSimulator(cached_phase("LP2-eta"), 1).scene
    eta = poses_across_the_quay(scene, [0.3, 0.3])
    nu = np.zeros((2, 3))
    nu[:, 2] = [0.0, 0.01]  # 0.01 rad/s swings the stern or bow corners at ~0.4 m/s
    touch = scene.fender_touch(eta, nu, 0.1)
    assert touch[0] and not touch[1]


def test_contacts_off_the_quay_stay_crashes():
    scene = DockingSimulator(cached_phase("LP4"), 1).scene
    north = scene.harbour.docking_area.b[1]  # x <= 1242
    eta = np.array([[north - 41.0, 500.0, 0.0]])  # the safety hull's bow tip (41.91 m) 0.91 m beyond
    assert scene.contact(eta)[0]
    assert not scene.fender_touch(eta, np.zeros((1, 3)), 0.1)[0]


def test_with_fenders_a_slow_quay_touch_goes_on_and_a_fast_one_ends_the_episode():
    phase = cached_phase("LP2-eta")
    plain = DockingSimulator(phase, 2)
    fendered = DockingSimulator(replace(phase, fender_speed=0.1), 2)
    eta = poses_across_the_quay(fendered.scene, [0.1, 0.1])
    nu = np.vstack([towards_the_quay(fendered.scene, eta[:1], 0.02), towards_the_quay(fendered.scene, eta[1:], 0.3)])
    states = np.hstack([eta, nu])
    plain.reset(np.random.default_rng(0), states=states, targets=np.tile(phase.target_pose, (2, 1)))
    fendered.reset(np.random.default_rng(0), states=states, targets=np.tile(phase.target_pose, (2, 1)))
    assert list(plain.measurements.l) == [1.0, 1.0] and plain.measurements.fender is None
    assert list(fendered.measurements.l) == [0.0, 1.0]
    assert list(fendered.measurements.fender) == [True, False]
    _, _, terminated, _, info = fendered.step(np.zeros((2, len(phase.actions))))
    assert list(terminated) == [False, True]
    assert info["fender"][0] and info["r_obs"][0] == pytest.approx(phase.reward.C_obs)  # d_obs = 0, no C_obsT
