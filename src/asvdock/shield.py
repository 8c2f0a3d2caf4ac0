"""A contact shield: a safety filter that keeps a way to stop without contact (not in the thesis).

Before each step the shield predicts, for every vessel, the proposed action for one step followed
by a stopping manoeuvre held for the horizon. If that prediction touches the docking area's edge,
or runs faster than the harbour's speed limit inside the speed zone (surge u over ground, as the
evaluation counts a violation), the vessel applies instead the nearest of a few random
perturbations of the action that passes the same check, or the stopping manoeuvre if none does.
As long as the stopping manoeuvre from the start is safe, this keeps it safe at every step (the
check is repeated from each new state), so a policy's contacts become stops or detours, and the
policy takes over again as soon as its action passes the check. Where
even stopping at once is not safe (a current pushing a ship beam-on against a wall harder than its
thrusters can hold), the shield brakes all the same and cannot prevent the contact.

The stopping manoeuvre is velocity damping, the derivative part of the classical controller's DP
(``tau = -K_d nu`` with ``nu`` over ground, ``asvdock.control.pid_matrices``), allocated to the
phase's thrusters by the weighted pseudo-inverse of ``asvdock.control.ThrustAllocator`` with each
thruster saturated on its own (no redistribution: one matrix product). The 120 predicted steps of
every vessel run in one compiled pass (:func:`_stops_safely_vessels`, numba); :meth:`ContactShield.stopping_action`
is the same manoeuvre in numpy, for the step that applies it. The prediction is the simulator's own model
and current: exact in simulation; on a vessel, model error and a current known only from the speed
log and GNSS would need margins. A shielded agent is reported beside the plain one, never instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from asvdock.control import ControllerGains, ThrustAllocator, normalised_action, pid_matrices
from asvdock.simulator import DockingSimulator, least_distances_of
from asvdock.vessel import current_in_body_of, euler_step_of, thrust, thrust_of, velocity_over_ground

STOPPING_GAINS = ControllerGains(omega=(0.2, 0.2, 0.3))
"""Gains whose derivative part brakes the vessel (about three times the DP's natural frequencies)."""
ALL = slice(None)
"""Every vessel."""
DEFAULT_CANDIDATES = 8
DEFAULT_PERTURBATION = 0.8
"""Perturbations tried for a failing action, and their standard deviation (normalised actions): on 300
validation starts the bundled LP5 behind the shield docks 98.0 % with these, 95.3 % with none
(docs/evaluation.md)."""
DEFAULT_HORIZON_S = 120.0
"""[s] Prediction horizon: full astern stops a ship from sea (2-3.5 m/s) in 75-85 s (benchmarks/sea_starts.py)."""


class ContactShield:
    """Filters the policy actions ``(N, k)`` of one :class:`~asvdock.simulator.DockingSimulator` (see module doc).

    An action that fails the check is replaced by the nearest (L1) of ``candidates`` Gaussian
    perturbations of it (standard deviation ``perturbation`` per normalised action, clipped; drawn
    from a generator seeded with ``seed``) that passes, and by the stopping manoeuvre only if none
    does: a ship the manoeuvre would hold beside a wall, its policy pushing on towards it, can still
    move on. ``overrides`` counts, per vessel, the steps on which its action was replaced.
    """

    def __init__(
        self,
        simulator: DockingSimulator,
        horizon_s: float = DEFAULT_HORIZON_S,
        candidates: int = DEFAULT_CANDIDATES,
        perturbation: float = DEFAULT_PERTURBATION,
        seed: int = 0,
    ) -> None:
        if horizon_s <= 0:
            raise ValueError(f"horizon_s must be positive, got {horizon_s}")
        if candidates < 0 or perturbation <= 0:
            raise ValueError(f"candidates must be >= 0 and perturbation > 0, got {candidates} and {perturbation}")
        self.simulator = simulator
        vessel = simulator.vessel
        self.damping_gain = pid_matrices(STOPPING_GAINS, vessel.mass, vessel.damping)[2]
        self.allocator = ThrustAllocator(vessel, use_tunnel="f3" in simulator.phase.actions)
        weights = np.tile(self.allocator.inverse_weights, (3, 1))
        self.unit_thrust = self.allocator.solve(np.eye(3), weights)
        """(3, 5): extended thrust of unit surge force, sway force and yaw moment (linear in tau)."""
        self.horizon_steps = max(1, round(horizon_s / vessel.time_step))
        self.candidates, self.perturbation = candidates, perturbation
        used = np.zeros(5, dtype=bool)
        used[simulator.action_indices] = True
        allocator, scene = self.allocator, simulator.scene
        self._kernel_constants = (
            (self.damping_gain, self.unit_thrust, allocator.azimuth_high, allocator.azimuth_low),
            (np.array(allocator.tunnel_range), vessel.action_low, vessel.action_high, used),
            (vessel.thrust_matrix, vessel.velocity_matrix, vessel.force_matrix, vessel.time_step),
            (scene.distance_map, scene.area_rows, simulator.phase.harbour.speed_limit, self.horizon_steps),
        )
        """Gains, limits, vessel and scene arrays of :func:`_stops_safely_vessels`."""
        self.rng = np.random.default_rng(seed)
        self.overrides = np.zeros(simulator.num_vessels, dtype=int)

    def reset(self) -> None:
        self.overrides[:] = 0

    def stopping_action(self, eta: np.ndarray, nu_r: np.ndarray, rows: np.ndarray | slice = ALL) -> np.ndarray:
        """Policy-style actions ``(M, k)`` in [-1, 1] of the stopping manoeuvre for vessels ``rows`` at these states."""
        sim = self.simulator
        nu = velocity_over_ground(nu_r, eta[:, 2], (sim.current_speed[rows], sim.current_direction[rows]))
        extended, _ = self.allocator.saturate((-self.damping_gain * nu) @ self.unit_thrust)
        physical = self.allocator.physical(extended)
        return normalised_action(sim.vessel, physical, sim.action_indices)

    def stops_safely(self, action: np.ndarray, rows: np.ndarray | slice = ALL) -> np.ndarray:
        """``(M,)``: True where ``action`` ``(M, k)`` of vessels ``rows`` (default: all) for one step, then
        the stopping manoeuvre, predicts neither contact nor speeding in the speed zone."""
        sim = self.simulator
        first = thrust(sim.vessel, sim.physical_action(action))
        safe = np.empty(len(first), dtype=bool)
        state = (sim.eta[rows], sim.nu_r[rows], first, sim.current_speed[rows], sim.current_direction[rows])
        _stops_safely_vessels(state, *self._kernel_constants, safe)
        return safe

    def __call__(self, action: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """The actions to apply (:meth:`filtered`)."""
        return self.filtered(action, active)[0]

    def filtered(self, action: np.ndarray, active: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The actions to apply, ``action`` where it :meth:`stops_safely`, else the nearest safe
        perturbation of it, else the stopping manoeuvre; and which ``(N,)`` failed the check.

        ``active`` ``(N,)`` marks the vessels whose overrides count (default: all).
        """
        action = np.asarray(action, dtype=float)
        failed = ~self.stops_safely(action)
        unsafe = np.flatnonzero(failed)
        if len(unsafe) == 0:
            return action, failed
        self.overrides[unsafe if active is None else unsafe[active[unsafe]]] += 1
        sim = self.simulator
        applied = action.copy()
        applied[unsafe] = self.stopping_action(sim.eta[unsafe], sim.nu_r[unsafe], unsafe)
        self._nearest_safe_perturbations(action, applied, unsafe)
        return applied, failed

    def _nearest_safe_perturbations(self, action: np.ndarray, applied: np.ndarray, unsafe: np.ndarray) -> None:
        """Write into ``applied`` the safe perturbation of ``action`` nearest to it, for the ``unsafe`` rows."""
        nearest = np.full(len(unsafe), np.inf)
        for _ in range(self.candidates):
            noise = self.rng.normal(0.0, self.perturbation, (len(unsafe), action.shape[1]))
            candidate = np.clip(action[unsafe] + noise, -1.0, 1.0)
            distance = np.abs(candidate - action[unsafe]).sum(axis=1)
            better = (distance < nearest) & self.stops_safely(candidate, unsafe)
            applied[unsafe[better]] = candidate[better]
            nearest[better] = distance[better]


@njit(cache=True)
def _azimuth_of(fx, fy, high, low):
    """Force [kN] and angle [rad] of one azimuth's saturated thrust vector (as ThrustAllocator.saturate, .physical)."""
    magnitude = np.hypot(fx, fy)
    limit = high if fx >= 0.0 else -low
    if magnitude > limit:
        fx, fy = fx * limit / magnitude, fy * limit / magnitude
    sign = -1.0 if fx < 0.0 else 1.0
    return sign * np.hypot(fx, fy), np.arctan2(sign * fy, sign * fx)


@njit(cache=True)
def _stopping_thrust(pose, velocity, speed, direction, gains, limits, vessel):
    """``tau`` of the stopping manoeuvre for one vessel: as :meth:`ContactShield.stopping_action`, then thrust."""
    damping, unit, azimuth_high, azimuth_low = gains
    tunnel_range, low, high, used = limits
    u, v, r = velocity
    if speed != 0.0:
        current_u, current_v = current_in_body_of(pose[2], speed, direction)
        u += current_u
        v += current_v
    tx, ty, tn = -damping[0] * u, -damping[1] * v, -damping[2] * r
    e = (
        tx * unit[0, 0] + ty * unit[1, 0] + tn * unit[2, 0],
        tx * unit[0, 1] + ty * unit[1, 1] + tn * unit[2, 1],
        tx * unit[0, 2] + ty * unit[1, 2] + tn * unit[2, 2],
        tx * unit[0, 3] + ty * unit[1, 3] + tn * unit[2, 3],
        tx * unit[0, 4] + ty * unit[1, 4] + tn * unit[2, 4],
    )
    f1, a1 = _azimuth_of(e[0], e[1], azimuth_high[0], azimuth_low[0])
    f2, a2 = _azimuth_of(e[2], e[3], azimuth_high[1], azimuth_low[1])
    f3 = min(max(e[4], tunnel_range[0]), tunnel_range[1])
    f1 = min(max(f1, low[0]), high[0]) if used[0] else 0.0
    f2 = min(max(f2, low[1]), high[1]) if used[1] else 0.0
    f3 = min(max(f3, low[2]), high[2]) if used[2] else 0.0
    a1 = min(max(a1, low[3]), high[3]) if used[3] else 0.0
    a2 = min(max(a2, low[4]), high[4]) if used[4] else 0.0
    return thrust_of(f1, f2, f3, a1, a2, vessel[0])


@njit(cache=True)
def _allowed_of(pose, velocity, speed, direction, scene) -> bool:
    """No contact and, inside the speed zone, surge over ground within the limit (one vessel)."""
    distance_map, area_rows, speed_limit, _ = scene
    area, zone = least_distances_of(distance_map, area_rows, pose[0], pose[1], pose[2])
    surge = velocity[0] + (current_in_body_of(pose[2], speed, direction)[0] if speed != 0.0 else 0.0)
    return area >= 0.0 and not (zone >= 0.0 and surge > speed_limit)


@njit(cache=True)
def _stops_safely_vessels(state, gains, limits, vessel, scene, safe) -> None:
    """Fill ``safe`` (N,) with :meth:`ContactShield.stops_safely` of each vessel (one compiled pass)."""
    eta, nu_r, first_thrust, speed, direction = state
    _, velocity_matrix, force_matrix, h = vessel
    steps = scene[3]
    for i in range(eta.shape[0]):
        pose, velocity = (eta[i, 0], eta[i, 1], eta[i, 2]), (nu_r[i, 0], nu_r[i, 1], nu_r[i, 2])
        tau = (first_thrust[i, 0], first_thrust[i, 1], first_thrust[i, 2])
        pose, velocity = euler_step_of(pose, velocity, tau, speed[i], direction[i], velocity_matrix, force_matrix, h)
        ok = _allowed_of(pose, velocity, speed[i], direction[i], scene)
        step = 0
        while ok and step < steps:
            tau = _stopping_thrust(pose, velocity, speed[i], direction[i], gains, limits, vessel)
            pose, velocity = euler_step_of(
                pose, velocity, tau, speed[i], direction[i], velocity_matrix, force_matrix, h
            )
            ok = _allowed_of(pose, velocity, speed[i], direction[i], scene)
            step += 1
        safe[i] = ok
