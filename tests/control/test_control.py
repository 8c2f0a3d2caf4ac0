"""Tests of the classical docking controller (issue 7): allocation, DP station keeping, full docking."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from asvdock.control import ClassicalController, ControllerGains, ThrustAllocator, pid_matrices
from asvdock.control.guidance import FINAL
from asvdock.model.vessel import load_vessel, thrust
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import data_path


@pytest.fixture(scope="module")
def vessel():
    return load_vessel()


def feasible_extended(rng: np.random.Generator, n: int, fraction: float) -> np.ndarray:
    """Random extended thrust [f_x1, f_y1, f_x2, f_y2, f_3] inside ``fraction`` of every limit."""
    radius = fraction * 70.0 * np.sqrt(rng.uniform(size=(n, 2)))
    angle = rng.uniform(-np.pi, np.pi, size=(n, 2))
    u = np.empty((n, 5))
    u[:, [0, 2]] = radius * np.cos(angle)
    u[:, [1, 3]] = radius * np.sin(angle)
    u[:, 4] = rng.uniform(-fraction * 50.0, fraction * 50.0, size=n)
    return u


def test_allocation_reproduces_feasible_tau(vessel):
    allocator = ThrustAllocator(vessel)
    tau = feasible_extended(np.random.default_rng(1), 2000, 0.5) @ allocator.B.T
    action = allocator(tau)
    assert np.all(action >= vessel.action_low - 1e-12)
    assert np.all(action <= vessel.action_high + 1e-12)
    np.testing.assert_allclose(thrust(vessel, action), tau, atol=1e-6)


def test_allocation_handles_pure_directions(vessel):
    allocator = ThrustAllocator(vessel)
    tau = np.array([[150.0, 0.0, 0.0], [-100.0, 0.0, 0.0], [0.0, 60.0, 0.0], [0.0, 0.0, 3000.0], [0.0, 0.0, 0.0]])
    action = allocator(tau)
    np.testing.assert_allclose(thrust(vessel, action), tau, atol=1e-6)
    np.testing.assert_allclose(action[0, 3:], 0.0, atol=1e-9)  # straight ahead: azimuths at 0 deg
    assert np.all(action[1, :2] < 0) and np.allclose(action[1, 3:], 0.0, atol=1e-9)  # astern: negative force


@pytest.mark.parametrize("yaw_priority", [False, True])
def test_allocation_saturates_sensibly(vessel, yaw_priority):
    allocator = ThrustAllocator(vessel, yaw_priority=yaw_priority)
    tau = np.array(
        [[1000.0, 0.0, 0.0], [-1000.0, 0.0, 0.0], [0.0, 500.0, 0.0], [300.0, 200.0, -20000.0], [-400.0, -150.0, 9000.0]]
    )
    action = allocator(tau)
    assert np.all(action >= vessel.action_low - 1e-12) and np.all(action <= vessel.action_high + 1e-12)
    achieved = thrust(vessel, action)
    np.testing.assert_allclose(achieved[0], [200.0, 0.0, 0.0], atol=1e-6)  # full ahead
    np.testing.assert_allclose(achieved[1], [-140.0, 0.0, 0.0], atol=1e-6)  # full astern
    assert 100.0 - 1e-6 <= achieved[2, 1] <= 500.0  # at least tunnel 50 + azimuths 50 kN of sway
    # Outside the limits the achieved force is nearer the request than zero, and points its way.
    scale = np.array([1.0, 1.0, 35.0])  # yaw moment as a force at the azimuths' lever arm
    assert np.all(np.linalg.norm((achieved - tau) / scale, axis=1) < np.linalg.norm(tau / scale, axis=1))
    assert np.all(np.sum(achieved * tau / np.array([1, 1, 35.0]) ** 2, axis=1) > 0)
    if yaw_priority:  # pure sway beyond the limits: no yaw moment (differential surge balances extra sway)
        assert abs(achieved[2, 2]) < 1e-6 and abs(achieved[2, 0]) < 1e-6


def test_allocation_without_tunnel(vessel):
    allocator = ThrustAllocator(vessel, use_tunnel=False)
    tau = np.array([[50.0, 20.0, -500.0]])
    action = allocator(tau)
    assert action[0, 2] == 0.0
    np.testing.assert_allclose(thrust(vessel, action), tau, atol=1e-6)


def test_gains_from_mass_and_damping(vessel):
    gains = ControllerGains()
    kp, ki, kd = pid_matrices(gains, vessel.mass, vessel.damping)
    np.testing.assert_allclose(kp, np.diag(vessel.mass) * np.asarray(gains.omega) ** 2)
    assert np.all(kd >= 0) and np.all(ki > 0)
    with pytest.raises(TypeError, match="unknown controller gain"):
        ClassicalController("LP4", not_a_gain=1.0)


def test_interface_shapes_and_lp3_actions(vessel):
    lp3 = ClassicalController("LP3", vessel)
    eta = np.array([[600.0, 640.0, 0.0], [700.0, 700.0, 0.5]])
    action = lp3.act_state(eta, np.zeros((2, 3)), np.array([[700.0, 640.0, 0.0]] * 2))
    assert action.shape == (2, 4) and np.all(np.abs(action) <= 1.0)
    lp4 = ClassicalController("LP4", vessel)
    assert lp4.needs_state and lp4.act_state(eta, np.zeros((2, 3)), np.tile(lp4.phase.target_pose, (2, 1))).shape == (
        2,
        5,
    )
    with pytest.raises(ValueError, match="shape"):
        lp4.act_state(eta[:, :2], np.zeros((2, 3)), np.zeros((2, 3)))
    lp4.reset(indices=[1])
    assert lp4.guidance.started.tolist() == [True, False]


def test_dp_holds_berth_under_current(vessel):
    """Station keeping at the berth (both target headings) under the thesis's 0.25 m/s, 45 deg current."""
    phase = load_phase("LP4")
    current = (0.25, np.pi / 4)
    sim = DockingSimulator(phase, 2, vessel, current=current)
    berth = phase.harbour.berth.pose
    targets = np.array([berth, berth + np.array([0.0, 0.0, np.pi])])
    states = np.zeros((2, 6))
    states[:, :3] = targets
    sim.reset(np.random.default_rng(0), states=states, targets=targets)
    controller = ClassicalController(phase, vessel)
    controller.reset()
    errors, contact = [], np.zeros(2, dtype=bool)
    for _ in range(600):
        _, _, terminated, _, info = sim.step(controller.act_state(sim.eta, sim.measurements.nu, sim.target))
        contact |= terminated
        errors.append(info["d_d"])
    assert not contact.any()
    assert np.all(controller.stage == FINAL)
    assert np.all(errors[-1] < 0.2), errors[-1]
    assert np.all(np.abs(info["psi_tilde"]) < 0.01)


def thesis_lp5_starts() -> np.ndarray:
    with open(data_path("thesis_tables.csv"), newline="") as handle:
        rows = [row for row in csv.DictReader(line for line in handle if not line.startswith("#"))]
    starts = [[float(row[key]) for key in ("x", "y", "psi", "u", "v", "r")] for row in rows if row["phase"] == "LP5"]
    return np.array(starts)


def test_docks_from_thesis_lp5_starts(vessel):
    phase = load_phase("LP5")
    starts = thesis_lp5_starts()
    assert len(starts) == 6
    n = len(starts)
    sim = DockingSimulator(phase, n, vessel)
    targets = np.tile(phase.target_pose, (n, 1))
    sim.reset(np.random.default_rng(0), states=starts, targets=targets)
    controller = ClassicalController(phase, vessel)
    controller.reset()
    limit = phase.harbour.speed_limit
    contact, speeding = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    for _ in range(2000):
        *_, info = sim.step(controller.act_state(sim.eta, sim.measurements.nu, sim.target))
        contact |= info["l"] > 0.5
        speeding |= (info["h"] > 0.5) & (info["nu"][:, 0] > limit)
    assert not contact.any()
    assert not speeding.any()
    assert np.all(info["d_d"] < 0.5), info["d_d"]
    assert np.all(np.abs(info["psi_tilde"]) < 0.02), info["psi_tilde"]
