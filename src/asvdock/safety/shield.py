"""A contact shield: a safety filter that keeps a way to stop without contact (not in the thesis).

Before each step the shield predicts, for every vessel, the proposed action for one step followed
by a backup manoeuvre held for the horizon (stopping; under a current, station keeping: below). If
that prediction touches land (the docking area's edge, or in a general harbour any land or obstacle
edge: the scene's own contact test, ``asvdock.model.scene.contact_and_zone_of``, in each vessel's
harbour), or runs faster than the harbour's speed limit
inside the speed zone (surge u over ground, as the evaluation counts a violation), the vessel
applies instead the nearest of a few random perturbations of the action that passes the same
check, or the backup manoeuvre if none does. As long as the backup from the start is safe, this
keeps it safe at every step (the check is repeated from each new state), so a policy's contacts
become stops or detours, and the policy takes over again as soon as its action passes the check.
Where even the backup at once is not safe (a ship started too close to a wall for its speed), the
shield searches an escape (``escape``): a constant action held for seconds before the backup (a grid
over the actions, each held 5, 10, 20 or 40 s: ``ESCAPE_LEVELS``, ``ESCAPE_LEADS_S``) that passes the
same check, the one nearest the policy's action; it holds it, checking the rest of it at every step,
until the policy's action or a perturbation of it passes again. Where no escape passes either, it
applies the backup and cannot prevent the contact.

A policy that keeps asking for what fails the check (to turn into the wall it is held beside) holds
its ship there for good. After ``retreat_after_s`` of consecutive overrides the shield moves the ship
``retreat_m`` away from the nearest wall (station keeping at a pose that far up the gradient of the
hull's clearance, at its heading, itself checked each step) and hands back to the policy when the
ship rests there (or after the horizon, if it cannot get there); from there the policy can turn clear
of the wall.

Under a current, velocity damping holds no position: a ship at rest drifts with the current (0.25 m/s:
30 m in the horizon), so stopping passes a check that the drift only fails later, too late for any
action to keep clear. There the manoeuvre keeps station instead (``station_keeping``): the same damping
plus the DP's proportional part at the same frequencies, ``tau = -K_d nu - K_p R^T (eta - eta_hold)``,
holding the position and heading after the step; with the tunnel thruster it holds a ship at any
heading within 0.15 m against 0.25 m/s (docs/evaluation.md).

The stopping manoeuvre is velocity damping, the derivative part of the classical controller's DP
(``tau = -K_d nu`` with ``nu`` over ground, ``asvdock.control.pid_matrices``), allocated to the
phase's thrusters by the weighted pseudo-inverse of ``asvdock.control.ThrustAllocator`` with each
thruster saturated on its own (no redistribution: one matrix product). The 120 predicted steps of
every vessel run in one compiled pass (:func:`_stops_safely_vessels`, numba); :meth:`ContactShield.stopping_action`
is the same manoeuvre in numpy, for the step that applies it. The prediction is the nominal model and the
simulator's current, from the state the ship knows: the observer's estimate where the simulator has sensing
(``asvdock.model.sensing``), else the truth. It is exact only for an exact model and state; ``margin_m``
makes the check keep the safety hull scaled out by at least that many metres off land (the measured effect
of a wrong model and noisy sensing: docs/robustness.md). A shielded agent is reported beside the plain one,
never instead.
"""

from __future__ import annotations

import itertools

import numpy as np
from numba import njit

from asvdock.control import ControllerGains, ThrustAllocator, normalised_action, pid_matrices
from asvdock.model.boundary import hull_tuple
from asvdock.model.geometry import ned_to_body, wrap_angle, wrap_scalar
from asvdock.model.scene import contact_and_zone_of, harbour_geometry
from asvdock.model.vessel import current_in_body_of, euler_step_of, thrust, thrust_of, velocity_over_ground
from asvdock.sim.simulator import DockingSimulator

STOPPING_GAINS = ControllerGains(omega=(0.2, 0.2, 0.3))
"""Gains whose derivative part brakes the vessel and whose proportional part keeps station (about
three times the DP's natural frequencies)."""
ALL = slice(None)
MAX_MARGIN_M = 50.0
"""[m] The largest margin the shield's check may add around the safety hull."""
"""Every vessel."""
DEFAULT_CANDIDATES = 8
DEFAULT_PERTURBATION = 0.8
"""Perturbations tried for a failing action, and their standard deviation (normalised actions): on 300
validation starts the bundled LP5 behind the shield docks 98.0 % with these, 95.3 % with none
(docs/evaluation.md)."""
DEFAULT_RETREAT_AFTER_S = 15.0
DEFAULT_RETREAT_M = 30.0
"""[s], [m] A vessel the shield has overridden this long without a break is moved this far from the
nearest wall before its policy takes over again (module doc)."""
ESCAPE_LEVELS = 5
ESCAPE_LEADS_S = (5.0, 10.0, 20.0, 40.0)
"""Escape search (``escape``): every constant action of a grid of this many levels per normalised
action (3125 with five actions, 625 with four), each held for each of these times [s] before the
backup manoeuvre: from a ship a few centimetres off a wall, turning clear takes seconds of full thrust
(``tests/test_shield.py``: the escape from LP2-a's test episode 468 is held 8 s)."""
DEFAULT_HORIZON_S = 120.0
"""[s] Prediction horizon: full astern stops a ship from sea (2-3.5 m/s) in 75-85 s
(experiments/agent-analysis/sea_starts.py)."""


class ContactShield:
    """Filters the policy actions ``(N, k)`` of one :class:`~asvdock.sim.simulator.DockingSimulator` (see module doc).

    An action that fails the check is replaced by the nearest (L1) of ``candidates`` Gaussian
    perturbations of it (standard deviation ``perturbation`` per normalised action, clipped; drawn
    from a generator seeded with ``seed``) that passes, and by the backup manoeuvre only if none
    does: a ship the manoeuvre would hold beside a wall, its policy pushing on towards it, can still
    move on; one held ``retreat_after_s`` (None: never) is moved ``retreat_m`` off the wall.
    ``station_keeping`` makes the backup under a current hold station rather than only brake; with
    ``escape``, a vessel whose backup itself fails holds the nearest constant action that gets it clear.
    ``overrides`` counts, per vessel, the steps on which its action was replaced.
    """

    def __init__(
        self,
        simulator: DockingSimulator,
        horizon_s: float = DEFAULT_HORIZON_S,
        candidates: int = DEFAULT_CANDIDATES,
        perturbation: float = DEFAULT_PERTURBATION,
        seed: int = 0,
        station_keeping: bool = True,
        retreat_after_s: float | None = DEFAULT_RETREAT_AFTER_S,
        retreat_m: float = DEFAULT_RETREAT_M,
        escape: bool = True,
        margin_m: float = 0.0,
    ) -> None:
        if horizon_s <= 0:
            raise ValueError(f"horizon_s must be positive, got {horizon_s}")
        if retreat_after_s is not None and (retreat_after_s <= 0 or retreat_m <= 0):
            raise ValueError(f"retreat_after_s and retreat_m must be positive, got {retreat_after_s} and {retreat_m}")
        if candidates < 0 or perturbation <= 0:
            raise ValueError(f"candidates must be >= 0 and perturbation > 0, got {candidates} and {perturbation}")
        if not 0 <= margin_m <= MAX_MARGIN_M:
            raise ValueError(f"margin_m must be in [0, {MAX_MARGIN_M:g}] m, got {margin_m}")
        self.margin_m = margin_m
        self.simulator = simulator
        vessel = simulator.vessel
        self.stiffness, _, self.damping_gain = pid_matrices(STOPPING_GAINS, vessel.mass, vessel.damping)
        self.station_keeping = station_keeping
        self.retreat_after_steps = None
        if retreat_after_s is not None:
            self.retreat_after_steps = max(1, round(retreat_after_s / vessel.time_step))
        self.retreat_m = retreat_m
        self.allocator = ThrustAllocator(vessel, use_tunnel="f3" in simulator.phase.actions)
        weights = np.tile(self.allocator.inverse_weights, (3, 1))
        self.unit_thrust = self.allocator.solve(np.eye(3), weights)
        """(3, 5): extended thrust of unit surge force, sway force and yaw moment (linear in tau)."""
        self.horizon_steps = max(1, round(horizon_s / vessel.time_step))
        self.candidates, self.perturbation = candidates, perturbation
        used = np.zeros(5, dtype=bool)
        used[simulator.action_indices] = True
        allocator = self.allocator
        self._kernel_constants = (
            (self.damping_gain, self.stiffness, self.unit_thrust, allocator.azimuth_high, allocator.azimuth_low),
            (np.array(allocator.tunnel_range), vessel.action_low, vessel.action_high, used),
            (vessel.thrust_matrix, vessel.velocity_matrix, vessel.force_matrix, vessel.time_step),
            (*_checked_scene(simulator, margin_m), simulator.harbours[0].speed_limit, self.horizon_steps),
        )
        """Gains, limits, vessel and scene arrays of :func:`_stops_safely_vessels`."""
        self.rng = np.random.default_rng(seed)
        self.escape = escape
        levels = np.linspace(-1.0, 1.0, ESCAPE_LEVELS)
        grid = np.array(list(itertools.product(levels, repeat=len(simulator.phase.actions))))
        leads = [max(1, round(lead / vessel.time_step)) for lead in ESCAPE_LEADS_S]
        self._escape_actions = np.tile(grid, (len(leads), 1))
        self._escape_leads = np.repeat(np.array(leads, dtype=np.int64), len(grid))
        self._escape_thrust = thrust(vessel, simulator.physical_action(self._escape_actions))
        """The escape candidates, shortest lead first: (G, k) constant actions, their thrust and the steps
        each is held."""
        self._plan = np.zeros((simulator.num_vessels, len(simulator.phase.actions)))
        self._plan_steps = np.zeros(simulator.num_vessels, dtype=np.int64)
        """Per vessel, the escape action it holds and for how many more steps (0: none)."""
        self.overrides = np.zeros(simulator.num_vessels, dtype=int)
        self._hold = np.zeros((simulator.num_vessels, 3))
        """[m, m, rad] Per vessel, the pose that station keeping of the last passed check holds."""
        self._hold_pending = np.ones(simulator.num_vessels, dtype=bool)
        """Where the last applied action passed the check: it holds the pose that step reached."""
        self._held_steps = np.zeros(simulator.num_vessels, dtype=int)
        """Consecutive steps each vessel's proposed action failed the check (0 while it retreats)."""
        self._retreat = np.full((simulator.num_vessels, 3), np.nan)
        """[m, m, rad] The pose a retreating vessel makes for (NaN: not retreating)."""
        self._retreat_steps = np.zeros(simulator.num_vessels, dtype=int)
        """Steps since each vessel's retreat began: it ends at the pose or after the horizon."""

    def reset(self, rows: np.ndarray | slice = ALL) -> None:
        """Start the vessels ``rows`` afresh (their overrides counted from 0)."""
        self.overrides[rows] = 0
        self._hold_pending[rows] = True
        self._held_steps[rows] = 0
        self._retreat[rows] = np.nan
        self._retreat_steps[rows] = 0
        self._plan_steps[rows] = 0

    @property
    def _eta(self) -> np.ndarray:
        """(N, 3) The poses the shield knows [m, m, rad]: the observer's estimate with sensing on, else the truth."""
        sim = self.simulator
        return sim.eta if sim.estimate is None else sim.estimate.eta

    @property
    def _nu_r(self) -> np.ndarray:
        """(N, 3) The velocities through the water the shield knows [m/s, m/s, rad/s] (as :attr:`_eta`)."""
        sim = self.simulator
        return sim.nu_r if sim.estimate is None else sim.estimate.nu_r

    @property
    def retreating(self) -> np.ndarray:
        """``(N,)``: the vessels the shield is moving off a wall now."""
        return ~np.isnan(self._retreat[:, 0])

    def retreat_poses(self, eta: np.ndarray, harbours: np.ndarray | None = None) -> np.ndarray:
        """``(M, 3)``: ``retreat_m`` from ``eta`` (in harbours ``harbours``, indices into the simulator's)
        up the gradient of the hull's clearance (away from the nearest wall), at the same heading."""
        scene = self.simulator.scene
        step = 1.0  # [m] central differences
        gradient = np.empty((len(eta), 2))
        for axis in range(2):
            ahead, behind = eta.copy(), eta.copy()
            ahead[:, axis] += step
            behind[:, axis] -= step
            gradient[:, axis] = scene.clearance(ahead, harbours) - scene.clearance(behind, harbours)
        norm = np.maximum(np.hypot(gradient[:, 0], gradient[:, 1]), 1e-9)
        pose = np.array(eta, dtype=float)
        pose[:, :2] += self.retreat_m * gradient / norm[:, None]
        return pose

    def _retreating(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``action`` with the retreat's station keeping for the vessels retreating (module doc), and which do."""
        sim, eta, nu_r = self.simulator, self._eta, self._nu_r
        stuck = np.flatnonzero(self._held_steps >= self.retreat_after_steps)
        if len(stuck) == 0 and not self.retreating.any():
            return action, np.zeros(len(action), dtype=bool)
        self._retreat[stuck] = self.retreat_poses(eta[stuck], sim.harbour_index[stuck])
        self._held_steps[stuck], self._retreat_steps[stuck] = 0, 0
        retreating = self.retreating
        offset = np.hypot(*(eta[:, :2] - self._retreat[:, :2]).T)
        nu = velocity_over_ground(nu_r, eta[:, 2], (sim.current_speed, sim.current_direction))
        arrived = (offset < 1.0) & (np.hypot(nu[:, 0], nu[:, 1]) < 0.1)
        ended = retreating & (arrived | (self._retreat_steps >= self.horizon_steps))
        self._retreat[ended] = np.nan
        self._retreat_steps[ended] = 0
        retreating &= ~ended
        self._retreat_steps[retreating] += 1
        rows = np.flatnonzero(retreating)
        if len(rows):
            action = action.copy()
            action[rows] = self.holding_action(eta[rows], nu_r[rows], self._retreat[rows], rows)
        return action, retreating

    def stopping_action(self, eta: np.ndarray, nu_r: np.ndarray, rows: np.ndarray | slice = ALL) -> np.ndarray:
        """Policy-style actions ``(M, k)`` in [-1, 1] of the stopping manoeuvre for vessels ``rows`` at these states."""
        return self._manoeuvre_action(eta, nu_r, self._current_of(rows), hold=None)

    def holding_action(
        self, eta: np.ndarray, nu_r: np.ndarray, hold: np.ndarray, rows: np.ndarray | slice = ALL
    ) -> np.ndarray:
        """Policy-style actions ``(M, k)`` of station keeping at the poses ``hold`` ``(M, 3)`` [m, m, rad]."""
        return self._manoeuvre_action(eta, nu_r, self._current_of(rows), hold=hold)

    def _current_of(self, rows: np.ndarray | slice) -> tuple[np.ndarray, np.ndarray]:
        return self.simulator.current_speed[rows], self.simulator.current_direction[rows]

    def recoverable(
        self,
        eta: np.ndarray,
        nu_r: np.ndarray,
        current_speed: np.ndarray,
        current_direction: np.ndarray,
        harbours: np.ndarray | None = None,
    ) -> np.ndarray:
        """``(M,)``: True where the backup manoeuvre, from these states (``nu_r`` relative to these currents
        [m/s], [rad]; in harbours ``harbours``, indices into the simulator's, default the first) and held
        for the horizon, predicts neither contact nor speeding in the speed zone:
        stopping, or under a current with ``station_keeping`` holding the pose. Where it is False, the
        shield cannot keep the ship clear (module doc); the ``recoverable`` start option redraws such starts."""
        current = (current_speed, current_direction)
        action = self._backup(eta, nu_r, current, hold=eta)
        first = thrust(self.simulator.vessel, self.simulator.physical_action(action))
        lead = np.ones(len(eta), dtype=np.int64)
        return self._predicts_safe((eta, nu_r, first, *current, lead), _harbour_rows(harbours, len(eta)))

    def backup_action(
        self, eta: np.ndarray, nu_r: np.ndarray, hold: np.ndarray, rows: np.ndarray | slice = ALL
    ) -> np.ndarray:
        """The manoeuvre the check assumes, from these states: for vessels under a current (with
        ``station_keeping``) station keeping at the poses ``hold`` ``(M, 3)``, else stopping."""
        return self._backup(eta, nu_r, self._current_of(rows), hold)

    def _backup(self, eta, nu_r, current, hold) -> np.ndarray:
        action = self._manoeuvre_action(eta, nu_r, current, hold=None)
        if self.station_keeping:
            drifting = current[0] != 0.0
            action[drifting] = self._manoeuvre_action(eta, nu_r, current, hold=hold)[drifting]
        return action

    def _manoeuvre_action(self, eta, nu_r, current, hold) -> np.ndarray:
        """Stopping (``hold`` None) or station keeping at ``hold``, allocated and normalised (see module doc);
        ``current``: the vessels' (speed, direction)."""
        sim = self.simulator
        psi = eta[:, 2]
        tau = -self.damping_gain * velocity_over_ground(nu_r, psi, current)
        if hold is not None:
            error = eta - hold
            error[:, 2] = wrap_angle(error[:, 2])
            tau -= self.stiffness * ned_to_body(error, np.cos(psi), np.sin(psi))
        extended, _ = self.allocator.saturate(tau @ self.unit_thrust)
        physical = self.allocator.physical(extended)
        return normalised_action(sim.vessel, physical, sim.action_indices)

    def stops_safely(
        self, action: np.ndarray, rows: np.ndarray | slice = ALL, lead_steps: int | np.ndarray = 1
    ) -> np.ndarray:
        """``(M,)``: True where ``action`` ``(M, k)`` of vessels ``rows`` (default: all) held for
        ``lead_steps`` (one, or one per vessel), then the stopping manoeuvre (under a current with
        ``station_keeping``: station keeping at the pose after those steps), predicts neither contact
        nor speeding in the speed zone."""
        sim = self.simulator
        first = thrust(sim.vessel, sim.physical_action(action))
        lead = np.zeros(len(first), dtype=np.int64) + lead_steps
        state = (self._eta[rows], self._nu_r[rows], first, *self._current_of(rows), lead)
        return self._predicts_safe(state, _harbour_rows(sim.harbour_index[rows], len(first)))

    def _predicts_safe(self, state: tuple[np.ndarray, ...], harbours: np.ndarray) -> np.ndarray:
        """:func:`_stops_safely_vessels` on ``(eta, nu_r, first thrust, current speed, current direction,
        steps the first thrust is held)`` of vessels in ``harbours`` (indices into the simulator's)."""
        safe = np.empty(len(state[0]), dtype=bool)
        _stops_safely_vessels((*state, harbours), *self._kernel_constants, self.station_keeping, safe)
        return safe

    def __call__(self, action: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """The actions to apply (:meth:`filtered`)."""
        return self.filtered(action, active)[0]

    def filtered(self, action: np.ndarray, active: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The actions to apply, ``action`` (or a retreat's) where it :meth:`stops_safely`, else the
        nearest safe perturbation of it, else the backup manoeuvre of the last passed check, or where
        that fails the check too an escape (``escape``); and which ``(N,)`` were replaced (their action
        failed the check, or they were retreating).

        ``active`` ``(N,)`` marks the vessels whose overrides count (default: all).
        """
        eta, nu_r = self._eta, self._nu_r
        self._hold[self._hold_pending] = eta[self._hold_pending]
        proposed = np.asarray(action, dtype=float)
        if self.retreat_after_steps:
            action, retreating = self._retreating(proposed)
        else:
            action, retreating = proposed, np.zeros(len(proposed), dtype=bool)
        failed = ~self.stops_safely(action)
        self._hold_pending = ~failed
        self._held_steps = np.where(failed & ~retreating, self._held_steps + 1, 0)
        replaced = np.flatnonzero(failed | retreating)
        self.overrides[replaced if active is None else replaced[active[replaced]]] += 1
        unsafe = np.flatnonzero(failed)
        if len(unsafe) == 0:
            return action, failed | retreating
        applied = action.copy()
        applied[unsafe] = self.backup_action(eta[unsafe], nu_r[unsafe], self._hold[unsafe], unsafe)
        found = self._nearest_safe_perturbations(action, applied, unsafe)
        stranded = unsafe[~found]
        escaping = np.zeros(len(action), dtype=bool)
        if self.escape and len(stranded):
            escaping[self._escape(action, applied, stranded[~self.stops_safely(applied[stranded], stranded)])] = True
        self._plan_steps[~escaping] = 0
        return applied, failed | retreating

    def _escape(self, action: np.ndarray, applied: np.ndarray, stranded: np.ndarray) -> np.ndarray:
        """Write into ``applied`` an escape for the ``stranded`` rows, those whose backup manoeuvre itself
        fails the check (module doc): the rest of the escape a vessel already holds where it still
        passes, else the candidate nearest (L1) to ``action`` that passes with the shortest lead; return
        the rows that got one."""
        sim = self.simulator
        planned = stranded[self._plan_steps[stranded] > 0]
        kept = planned[self.stops_safely(self._plan[planned], planned, self._plan_steps[planned])]
        applied[kept] = self._plan[kept]
        self._plan_steps[kept] -= 1
        found = []
        eta, nu_r = self._eta, self._nu_r  # with sensing, the estimate's through-water velocity is computed once
        for row in np.setdiff1d(stranded, kept):
            count = len(self._escape_actions)
            poses, velocities = (np.repeat(array[row : row + 1], count, axis=0) for array in (eta, nu_r))
            current = (np.full(count, sim.current_speed[row]), np.full(count, sim.current_direction[row]))
            harbours = np.full(count, sim.harbour_index[row], dtype=np.int64)
            state = (poses, velocities, self._escape_thrust, *current, self._escape_leads)
            safe = self._predicts_safe(state, harbours)
            if safe.any():
                distance = np.abs(self._escape_actions - action[row]).sum(axis=1)
                best = int(np.argmin(np.where(safe, distance, np.inf)))
                applied[row] = self._plan[row] = self._escape_actions[best]
                self._plan_steps[row] = self._escape_leads[best] - 1
                found.append(row)
        escaping = np.concatenate([kept, np.array(found, dtype=int)])
        self._hold_pending[escaping] = True
        return escaping

    def _nearest_safe_perturbations(self, action: np.ndarray, applied: np.ndarray, unsafe: np.ndarray) -> np.ndarray:
        """Write into ``applied`` the safe perturbation of ``action`` nearest to it, for the ``unsafe`` rows;
        return ``(len(unsafe),)``: where one was found."""
        nearest = np.full(len(unsafe), np.inf)
        for _ in range(self.candidates):
            noise = self.rng.normal(0.0, self.perturbation, (len(unsafe), action.shape[1]))
            candidate = np.clip(action[unsafe] + noise, -1.0, 1.0)
            distance = np.abs(candidate - action[unsafe]).sum(axis=1)
            better = (distance < nearest) & self.stops_safely(candidate, unsafe)
            applied[unsafe[better]] = candidate[better]
            self._hold_pending[unsafe[better]] = True
            nearest[better] = distance[better]
        return np.isfinite(nearest)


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
def _manoeuvre_thrust(pose, velocity, hold, speed, direction, gains, limits, vessel):
    """``tau`` of one vessel's stopping manoeuvre (``hold[3]`` 0) or station keeping at ``hold[:3]``
    (``hold[3]`` 1): as :meth:`ContactShield._manoeuvre_action`, then thrust."""
    damping, stiffness, unit, azimuth_high, azimuth_low = gains
    tunnel_range, low, high, used = limits
    u, v, r = velocity
    if speed != 0.0:
        current_u, current_v = current_in_body_of(pose[2], speed, direction)
        u += current_u
        v += current_v
    tx, ty, tn = -damping[0] * u, -damping[1] * v, -damping[2] * r
    if hold[3] != 0.0:
        c, s = np.cos(pose[2]), np.sin(pose[2])
        dx, dy = pose[0] - hold[0], pose[1] - hold[1]
        tx -= stiffness[0] * (c * dx + s * dy)
        ty -= stiffness[1] * (-s * dx + c * dy)
        tn -= stiffness[2] * wrap_scalar(pose[2] - hold[2])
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


def _checked_scene(simulator: DockingSimulator, margin_m: float) -> tuple[tuple, tuple]:
    """The harbours' kernel geometry and the hull the shield's check tests against land: the safety hull S_b
    scaled about the body origin by ``1 + margin_m / b_min`` (``b_min`` [m]: the origin's least distance to a
    side of S_b), so that every side moves out by at least ``margin_m`` [m] (the bow and stern more); at 0
    the simulator's own."""
    if margin_m == 0.0:
        return simulator.scene.geometry, simulator.scene.hull_arrays
    hull = simulator.vessel.safety_hull
    inflated = hull * (1.0 + margin_m / float(np.min(simulator.vessel.safety_hull_b)))
    return harbour_geometry(simulator.harbours, inflated), hull_tuple(inflated)


def _harbour_rows(harbours: np.ndarray | None, n: int) -> np.ndarray:
    """Harbour indices ``(n,)`` as the kernel takes them (default: all in the first)."""
    if harbours is None:
        return np.zeros(n, dtype=np.int64)
    return np.ascontiguousarray(harbours, dtype=np.int64)


@njit(cache=True)
def _allowed_of(pose, velocity, speed, direction, scene, harbour, scratch) -> bool:
    """No contact and, inside the speed zone, surge over ground within the limit (one vessel in
    ``harbour`` of the scene's geometry, :func:`asvdock.model.scene.contact_and_zone_of`)."""
    geometry, hull, speed_limit, _ = scene
    contact, in_zone = contact_and_zone_of(geometry, hull, harbour, pose[0], pose[1], pose[2], scratch)
    surge = velocity[0] + (current_in_body_of(pose[2], speed, direction)[0] if speed != 0.0 else 0.0)
    return not contact and not (in_zone and surge > speed_limit)


@njit(cache=True)
def _stops_safely_vessels(state, gains, limits, vessel, scene, station_keeping, safe) -> None:
    """Fill ``safe`` (N,) with the check of each vessel: its first thrust held for ``lead[i]`` steps, then
    stopping, or with ``station_keeping`` under a current holding the pose after those steps (one
    compiled pass)."""
    eta, nu_r, first_thrust, speed, direction, lead, harbours = state
    _, velocity_matrix, force_matrix, h = vessel
    steps = scene[3]
    scratch = np.empty((5, scene[1][0].shape[0]))
    for i in range(eta.shape[0]):
        pose, velocity = (eta[i, 0], eta[i, 1], eta[i, 2]), (nu_r[i, 0], nu_r[i, 1], nu_r[i, 2])
        tau = (first_thrust[i, 0], first_thrust[i, 1], first_thrust[i, 2])
        ok = True
        held = 0
        while ok and held < lead[i]:
            pose, velocity = euler_step_of(
                pose, velocity, tau, speed[i], direction[i], velocity_matrix, force_matrix, h
            )
            ok = _allowed_of(pose, velocity, speed[i], direction[i], scene, harbours[i], scratch)
            held += 1
        holding = station_keeping and speed[i] != 0.0
        hold = (pose[0], pose[1], pose[2], 1.0 if holding else 0.0)
        step = 0
        while ok and step < steps:
            tau = _manoeuvre_thrust(pose, velocity, hold, speed[i], direction[i], gains, limits, vessel)
            pose, velocity = euler_step_of(
                pose, velocity, tau, speed[i], direction[i], velocity_matrix, force_matrix, h
            )
            ok = _allowed_of(pose, velocity, speed[i], direction[i], scene, harbours[i], scratch)
            step += 1
        safe[i] = ok
