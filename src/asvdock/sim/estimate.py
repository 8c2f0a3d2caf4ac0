"""What the agent and the classical controller see with sensing on: the observer's estimate, measured.

:class:`Estimate` stands beside a :class:`~asvdock.sim.simulator.DockingSimulator` where the simulator has
sensing (:class:`asvdock.model.sensing.Sensing`). It measures the scene at the estimated pose ``eta^`` and
velocity ``nu^`` of :class:`~asvdock.model.sensing.Navigation`, and offers the attributes the observation
features read (:func:`asvdock.sim.observations.fill_observations`), so that every observation comes from the
estimate; the simulator's own measurements stay those of the true state, for rewards, contact, termination,
``info`` and the metrics. Through-water velocities (``u_r``, ``v_r``) are the estimate less the current,
which the navigation system is taken to know (a tidal prediction). The actuator inputs (``last_*``,
``delta_*``) are the commands, known without error.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from asvdock.model.scene import Measurements
from asvdock.model.vessel import current_in_body

ZONE_FEATURES = frozenset({"h", "zone_gap"})
"""The observation features that read the speed zone (:data:`asvdock.sim.observations.FEATURES`)."""


class Estimate:
    """The measurements of the estimated state of a simulator's vessels, and the features' other inputs.

    Changing state of its own: ``f_a_dot`` and ``previous_f_a`` (the estimate's rate of ``f_a``) and the
    cached vertex gaps; :attr:`measurements` is recomputed from the navigation state (:meth:`remeasure`).
    """

    def __init__(self, sim: Any) -> None:
        self._sim = sim
        self.measurements: Measurements | None = None
        self.f_a_dot = np.zeros(sim.num_vessels)
        """Rate of change of the estimated f_a [1/s]."""
        self.previous_f_a = np.zeros(sim.num_vessels)
        self._vertex_gaps: tuple[np.ndarray, np.ndarray] | None = None
        self._zone = not ZONE_FEATURES.isdisjoint(sim.observation_names)
        """True if an observation reads the speed zone; else the estimate is measured without it."""

    @property
    def num_vessels(self) -> int:
        return self._sim.num_vessels

    @property
    def eta(self) -> np.ndarray:
        """Estimated poses (N, 3) [m, m, rad]."""
        return self._sim.navigation.eta_hat

    @property
    def nu(self) -> np.ndarray:
        """Estimated body velocities over ground (N, 3) [m/s, m/s, rad/s]."""
        return self._sim.navigation.nu_hat

    @property
    def nu_r(self) -> np.ndarray:
        """Estimated velocities through the water ``nu^ - nu_c^b(psi^)`` (N, 3), the current known."""
        sim = self._sim
        return self.nu - current_in_body(self.eta[:, 2], sim.current_speed, sim.current_direction)

    @property
    def last_action(self) -> np.ndarray:
        return self._sim.last_action

    @property
    def action_change(self) -> np.ndarray:
        return self._sim.action_change

    def remeasure(self, indices: np.ndarray | None = None) -> None:
        """Measure the scene at the present estimate of every vessel, or only of ``indices`` (new episodes; the
        other vessels' measurements kept, each vessel's being its own), the fender rule of the phase applied
        to it too."""
        sim = self._sim
        self._vertex_gaps = None
        if indices is None or self.measurements is None or len(indices) == self.num_vessels:
            self.measurements = sim.scene.measure(self.eta, self.nu, sim.target, sim.harbour_index, self._zone)
            sim.soften_quay_contacts(self.measurements, self.eta)
            return
        eta = self.eta[indices]
        fresh = sim.scene.measure(eta, self.nu[indices], sim.target[indices], sim.harbour_index[indices], self._zone)
        sim.soften_quay_contacts(fresh, eta)
        m = self.measurements  # its nu is the navigation's nu^ itself, already the new one
        m.table[:, indices] = fresh.table
        if fresh.f_a is not None:
            m.f_a[indices] = fresh.f_a
        if fresh.fender is not None:
            m.fender[indices] = fresh.fender

    def start(self, indices: np.ndarray) -> None:
        """New episodes ``indices``: measured (those vessels only), with no rate of ``f_a`` yet."""
        self.remeasure(indices)
        self.f_a_dot[indices] = 0.0
        if self.measurements.f_a is not None:
            self.previous_f_a[indices] = self.measurements.f_a[indices]

    def advance(self, time_step: float) -> None:
        """After a step of ``time_step`` [s]: measured, and the rate of ``f_a`` updated."""
        self.remeasure()
        f_a = self.measurements.f_a
        if f_a is not None:
            self.f_a_dot = (f_a - self.previous_f_a) / time_step
            self.previous_f_a = f_a

    def vertex_gaps(self) -> tuple[np.ndarray, np.ndarray]:
        """The vertex gaps of the estimated pose (:meth:`DockingSimulator.vertex_gaps`), once per step."""
        if self._vertex_gaps is None:
            sim = self._sim
            self._vertex_gaps = sim.scene.vertex_gaps(self.eta, self.measurements.nu, sim.harbour_index)
        return self._vertex_gaps

    def unmodelled_loads(self) -> np.ndarray:
        """The observer's estimate of :meth:`DockingSimulator.unmodelled_loads` (N, 3) [kN, kN, kNm]: its bias
        ``b^`` (per unit mass, NED) in the body frame of the estimated heading, times M:
        ``M [R^T(psi^) (b^_N, b^_E), b^_r]``."""
        bias, psi = self._sim.navigation.bias_hat, self.eta[:, 2]
        c, s = np.cos(psi), np.sin(psi)
        body = np.column_stack((c * bias[:, 0] + s * bias[:, 1], c * bias[:, 1] - s * bias[:, 0], bias[:, 2]))
        return body @ self._sim.vessel.mass.T
