"""A contact shield: a safety filter that keeps a way to stop without contact (not in the thesis).

Before each step the shield predicts, for every vessel, the proposed action for one step followed
by a stopping manoeuvre held for the horizon. If that prediction touches the docking area's edge,
or runs faster than the harbour's speed limit inside the speed zone (surge u over ground, as the
evaluation counts a violation), the vessel applies the stopping manoeuvre now instead. As long as
the stopping manoeuvre from the start is safe, this keeps it safe at every step (the check is
repeated from each new state), so a policy's contacts become stops: the vessel is held where it
would have run on, and the policy takes over again as soon as its action passes the check. Where
even stopping at once is not safe (a current pushing a ship beam-on against a wall harder than its
thrusters can hold), the shield brakes all the same and cannot prevent the contact.

The stopping manoeuvre is velocity damping, the derivative part of the classical controller's DP
(``tau = -K_d nu`` with ``nu`` over ground, ``asvdock.control.pid_matrices``), allocated to the
phase's thrusters by the weighted pseudo-inverse of ``asvdock.control.ThrustAllocator`` with each
thruster saturated on its own (no redistribution: one matrix product, so that the 120 predicted
steps of every vessel stay cheap). The prediction is the simulator's own model
and current: exact in simulation; on a vessel, model error and a current known only from the speed
log and GNSS would need margins. A shielded agent is reported beside the plain one, never instead.
"""

from __future__ import annotations

import numpy as np

from asvdock.control import ControllerGains, ThrustAllocator, normalised_action, pid_matrices
from asvdock.simulator import DockingSimulator
from asvdock.vessel import euler_step, thrust, velocity_over_ground

STOPPING_GAINS = ControllerGains(omega=(0.2, 0.2, 0.3))
"""Gains whose derivative part brakes the vessel (about three times the DP's natural frequencies)."""
DEFAULT_HORIZON_S = 120.0
"""[s] Prediction horizon: full astern stops a ship from sea (2-3.5 m/s) in 75-85 s (benchmarks/sea_starts.py)."""


class ContactShield:
    """Filters the policy actions ``(N, k)`` of one :class:`~asvdock.simulator.DockingSimulator` (see module doc).

    ``overrides`` counts, per vessel, the steps on which the stopping manoeuvre replaced the action.
    """

    def __init__(self, simulator: DockingSimulator, horizon_s: float = DEFAULT_HORIZON_S) -> None:
        if horizon_s <= 0:
            raise ValueError(f"horizon_s must be positive, got {horizon_s}")
        self.simulator = simulator
        vessel = simulator.vessel
        self.damping_gain = pid_matrices(STOPPING_GAINS, vessel.mass, vessel.damping)[2]
        self.allocator = ThrustAllocator(vessel, use_tunnel="f3" in simulator.phase.actions)
        weights = np.tile(self.allocator.inverse_weights, (3, 1))
        self.unit_thrust = self.allocator.solve(np.eye(3), weights)
        """(3, 5): extended thrust of unit surge force, sway force and yaw moment (linear in tau)."""
        self.horizon_steps = max(1, round(horizon_s / vessel.time_step))
        self.overrides = np.zeros(simulator.num_vessels, dtype=int)

    def reset(self) -> None:
        self.overrides[:] = 0

    def stopping_action(self, eta: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
        """Policy-style actions ``(N, k)`` in [-1, 1] of the stopping manoeuvre at these states."""
        sim = self.simulator
        nu = velocity_over_ground(nu_r, eta[:, 2], (sim.current_speed, sim.current_direction))
        extended, _ = self.allocator.saturate((-self.damping_gain * nu) @ self.unit_thrust)
        physical = self.allocator.physical(extended)
        return normalised_action(sim.vessel, physical, sim.action_indices)

    def stops_safely(self, action: np.ndarray) -> np.ndarray:
        """``(N,)``: True where ``action`` for one step, then the stopping manoeuvre, predicts neither
        contact nor speeding in the speed zone."""
        sim = self.simulator
        current = (sim.current_speed, sim.current_direction)
        eta, nu_r = euler_step(sim.vessel, sim.eta, sim.nu_r, thrust(sim.vessel, sim.physical_action(action)), current)
        safe = self._allowed(eta, nu_r)
        for _ in range(self.horizon_steps):
            if not safe.any():
                break
            stopping = sim.physical_action(self.stopping_action(eta, nu_r))
            eta, nu_r = euler_step(sim.vessel, eta, nu_r, thrust(sim.vessel, stopping), current)
            safe &= self._allowed(eta, nu_r)
        return safe

    def _allowed(self, eta: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
        sim = self.simulator
        contact, in_zone = sim.scene.contact_and_zone_at(eta)
        surge = velocity_over_ground(nu_r, eta[:, 2], (sim.current_speed, sim.current_direction))[:, 0]
        return ~contact & ~(in_zone & (surge > sim.phase.harbour.speed_limit))

    def __call__(self, action: np.ndarray) -> np.ndarray:
        """The actions to apply: ``action`` where it :meth:`stops_safely`, else the stopping manoeuvre."""
        action = np.asarray(action, dtype=float)
        unsafe = ~self.stops_safely(action)
        if not unsafe.any():
            return action
        self.overrides += unsafe
        stopping = self.stopping_action(self.simulator.eta, self.simulator.nu_r)
        return np.where(unsafe[:, None], stopping, action)
