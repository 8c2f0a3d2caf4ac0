"""The classical docking controller: guidance, reference model, DP PID and thrust allocation.

Per step, for N vessels at once:
``ApproachGuidance`` (waypoints, speed schedule) -> desired position and velocity,
``HeadingReference`` -> smooth desired heading and yaw rate,
``DynamicPositioning`` (nonlinear MIMO PID in the body frame) -> ``tau``,
``ThrustAllocator`` (extended thrust, weighted pseudo-inverse, saturation) -> physical action,
mapped to the phase's normalised actions in [-1, 1] (spec section 5).

It reads the true pose and velocity (``needs_state = True``) and knows the harbour (docking
area, speed zone and limit, berth), but not the ocean current, which its integral action rejects.
"""

from __future__ import annotations

import numpy as np

from asvdock.control.allocation import ThrustAllocator, normalised_action
from asvdock.control.dp import DynamicPositioning, HeadingReference
from asvdock.control.gains import ControllerGains
from asvdock.control.guidance import ApproachGuidance
from asvdock.control.planning import hull_reach
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.sim.phase import Phase, load_phase


class ClassicalController:
    """Guidance + DP + thrust allocation with the batched interface of a state-based controller.

    Parameters
    ----------
    phase:
        The phase (or its bundled name): its harbour and action set (5 actions, or LP3's 4).
    vessel:
        Vessel parameters (default: the thesis vessel).
    **gains:
        Overrides of :class:`ControllerGains` fields, e.g. ``transit_speed=1.5``.
    """

    needs_state = True

    def __init__(self, phase: Phase | str, vessel: VesselParams | None = None, **gains) -> None:
        self.phase = load_phase(phase) if isinstance(phase, str) else phase
        self.vessel = vessel or load_vessel()
        self.gains = ControllerGains.from_kwargs(**gains)
        self.columns = self.phase.action_indices
        self.allocator = ThrustAllocator(self.vessel, use_tunnel="f3" in self.phase.actions)
        harbour = self.phase.harbour
        self.guidance = ApproachGuidance(
            harbour, self.gains, harbour.speed_limit, self.vessel.time_step, hull_reach(self.vessel)
        )
        self.heading = HeadingReference(self.gains, self.vessel.time_step)
        self.dp = DynamicPositioning(self.vessel, self.gains)
        self.num_vessels = 0
        self.tau = np.zeros((0, 3))
        """Last generalised force demanded by the PID ``(N, 3)`` [kN, kN, kNm]."""

    def _resize(self, n: int) -> None:
        self.num_vessels = n
        self.guidance.resize(n)
        self.heading.resize(n)
        self.dp.resize(n)

    def reset(self, indices: np.ndarray | None = None) -> None:
        """Forget the internal state (guidance stage, references, integrators) of ``indices`` (default: all).

        The state restarts from the vessel's pose at the next :meth:`act_state`.
        """
        if indices is None:
            self._resize(0)
            return
        indices = np.asarray(indices)
        if self.num_vessels:
            self.guidance.started[indices] = False

    @property
    def stage(self) -> np.ndarray:
        """Guidance stage per vessel (see :data:`asvdock.control.guidance.STAGE_NAMES`)."""
        return self.guidance.stage

    def act_state(self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Normalised actions ``(N, k)`` in [-1, 1] for poses ``eta (N, 3)`` [m, m, rad], body velocities
        over ground ``nu (N, 3)`` [m/s, m/s, rad/s] and target poses ``target (N, 3)``."""
        eta, nu, target = (np.asarray(a, dtype=float) for a in (eta, nu, target))
        for name, value in (("eta", eta), ("nu", nu), ("target", target)):
            if value.ndim != 2 or value.shape[1] != 3:
                raise ValueError(f"{name} must have shape (N, 3), got {value.shape}")
        if not (len(eta) == len(nu) == len(target)):
            raise ValueError(f"eta, nu and target need the same N, got {len(eta)}, {len(nu)}, {len(target)}")
        if len(eta) != self.num_vessels:
            self._resize(len(eta))
        fresh = np.flatnonzero(~self.guidance.started)
        if len(fresh):
            self.guidance.start(fresh, eta[fresh], nu[fresh], target[fresh])
            self.heading.start(fresh, eta[fresh, 2], nu[fresh, 2])
            self.dp.reset(fresh)
        position_d, velocity_d, heading_goal = self.guidance.step(eta, nu, target, self.heading.psi)
        psi_d, r_d = self.heading.step(heading_goal)
        self.tau = self.dp.step(eta, nu, position_d, velocity_d, psi_d, r_d)
        return normalised_action(self.vessel, self.allocator(self.tau), self.columns)

    def physical_action(self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Like :meth:`act_state`, but the physical actions ``[f1, f2, f3, a1, a2] (N, 5)`` [kN, rad]."""
        normal = self.act_state(eta, nu, target)
        physical = np.zeros((len(eta), 5))
        columns = self.columns
        physical[:, columns] = self.vessel.action_mean[columns] + self.vessel.action_scale[columns] * normal
        return physical
