"""The batched docking simulator: N vessels in one harbour, one learning phase.

This is the single physics core behind every environment (the single
``DockingEnv`` is this core with N = 1). All arrays have the vessel as their
first axis; nothing loops over vessels in Python.

Units: metres, seconds, radians, kN. Start velocities are relative to the water
(equal to over ground without current); observations use velocity over ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asvdock.geometry import (
    body_to_world,
    convex_intersection_area,
    polygon_area,
    wrap_angle,
)
from asvdock.phases import Phase
from asvdock.rewards import reward_components
from asvdock.vessel import VesselParams, euler_step, load_vessel, thrust, velocity_over_ground

BRAKING_STOP_SPEED = 0.05  # [m/s] surge at which a braking sea start counts as stopped (spec 7)
BRAKING_HORIZON = 600  # [steps] longest braking simulated for the admissibility test
MAX_REDRAWS = 1000


@dataclass
class Measurements:
    """Everything observed of N vessels at one instant (spec section 4); all ``(N,)`` unless noted."""

    x_tilde: np.ndarray
    y_tilde: np.ndarray
    psi_tilde: np.ndarray
    d_d: np.ndarray
    nu: np.ndarray
    """(N, 3): body velocity over ground [m/s, m/s, rad/s]."""
    l: np.ndarray  # noqa: E741 - the thesis's name
    h: np.ndarray
    d_obs: np.ndarray
    psi_tilde_obs: np.ndarray
    f_a: np.ndarray | None


class Scene:
    """Precomputed geometry of one vessel in one harbour, for fast batched measurements.

    Every signed distance from a safety-hull vertex ``k`` to an edge line ``j`` of
    the docking area or speed zone is linear in ``q = [1, x, y, cos psi, sin psi]``:
    ``b_j - a_j . (p + R(psi) h_k) = q . T[:, j, k]``. One matrix product
    ``(N, 5) @ (5, m K)`` therefore gives all of them (spec section 4).
    """

    def __init__(self, vessel: VesselParams, phase: Phase) -> None:
        self.vessel, self.phase = vessel, phase
        harbour = phase.harbour
        area, zone = harbour.docking_area, harbour.speed_zone
        self.area_lines = len(area.b)
        lines_A = np.vstack([area.A, zone.A])
        lines_b = np.concatenate([area.b, zone.b])
        hx, hy = vessel.safety_hull[:, 0], vessel.safety_hull[:, 1]
        a0, a1 = lines_A[:, :1], lines_A[:, 1:]
        self.distance_map = np.stack(
            [
                np.repeat(lines_b[:, None], len(hx), axis=1),
                np.repeat(-a0, len(hx), axis=1),
                np.repeat(-a1, len(hx), axis=1),
                -(a0 * hx + a1 * hy),
                -(a1 * hx - a0 * hy),
            ]
        ).reshape(5, -1)
        """T (5, m K): line-major, then vertex."""
        self.lines_A = lines_A
        self.hull_scaled_normals = vessel.safety_hull_A / vessel.safety_hull_b[:, None]
        self.hull_area = float(polygon_area(vessel.safety_hull))

    def hull_distances(self, eta: np.ndarray) -> np.ndarray:
        """Signed distances ``(N, m, K)`` [m] of each hull vertex to every area line, then every zone line."""
        q = np.empty((len(eta), 5))
        q[:, 0] = 1.0
        q[:, 1:3] = eta[:, :2]
        q[:, 3] = np.cos(eta[:, 2])
        q[:, 4] = np.sin(eta[:, 2])
        return (q @ self.distance_map).reshape(len(eta), len(self.lines_A), -1)

    def contact_and_zone(self, distances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``l`` (any vertex outside S_s) and ``h`` (every vertex inside S_h) from :meth:`hull_distances`."""
        area = distances[:, : self.area_lines].reshape(len(distances), -1)
        zone = distances[:, self.area_lines :].reshape(len(distances), -1)
        return area.min(axis=1) < 0.0, zone.min(axis=1) >= 0.0

    def measure(self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray) -> Measurements:
        """Observed quantities of vessels at ``eta`` with velocity ``nu`` heading for ``target`` ``(N, 3)``."""
        n = len(eta)
        x, y, psi = eta[:, 0], eta[:, 1], eta[:, 2]
        cos, sin = np.cos(psi), np.sin(psi)
        dx, dy = target[:, 0] - x, target[:, 1] - y
        x_tilde, y_tilde = cos * dx + sin * dy, cos * dy - sin * dx
        distances = self.hull_distances(eta)
        contact, in_zone = self.contact_and_zone(distances)
        # Closest obstacle, thesis eqs. 3.14-3.15: the vertex/area-line pair of least distance
        # (a vertex outside counts as 0), projected on that line.
        area = np.maximum(distances[:, : self.area_lines], 0.0).reshape(n, -1)
        pair = area.argmin(axis=1)
        line, vertex = np.divmod(pair, self.vessel.safety_hull.shape[0])
        gap = distances[np.arange(n), line, vertex]
        hx, hy = self.vessel.safety_hull[vertex, 0], self.vessel.safety_hull[vertex, 1]
        normal = self.lines_A[line]
        to_x = cos * hx - sin * hy + gap * normal[:, 0]
        to_y = sin * hx + cos * hy + gap * normal[:, 1]
        # d_obs (eq. 3.17): distance to the obstacle minus the hull's extent along that ray,
        # |v| - |v| / max_j (v_b . a_j / b_j) for the body-frame vector v_b to the obstacle.
        reach = np.hypot(to_x, to_y)
        body = np.empty((n, 2))
        body[:, 0] = cos * to_x + sin * to_y
        body[:, 1] = cos * to_y - sin * to_x
        extent = np.max(body @ self.hull_scaled_normals.T, axis=1)
        d_obs = np.maximum(reach - reach / np.maximum(extent, 1e-12), 0.0)
        f_a = None
        if self.phase.needs_overlap:
            hull = body_to_world(self.vessel.safety_hull, eta)
            f_a = convex_intersection_area(hull, berth_rectangles(self.phase, target)) / self.hull_area
        return Measurements(
            x_tilde=x_tilde,
            y_tilde=y_tilde,
            psi_tilde=wrap_angle(psi - target[:, 2]),
            d_d=np.hypot(x_tilde, y_tilde),
            nu=nu,
            l=contact.astype(float),
            h=in_zone.astype(float),
            d_obs=d_obs,
            psi_tilde_obs=wrap_angle(psi - np.arctan2(to_y, to_x)),
            f_a=f_a,
        )


def berth_rectangles(phase: Phase, target: np.ndarray) -> np.ndarray:
    """The berth rectangle S_be centred on each target pose: ``(N, 4, 2)`` counter-clockwise."""
    half_length, half_width = phase.harbour.berth_length / 2, phase.harbour.berth_width / 2
    corners = np.array(
        [[half_length, half_width], [-half_length, half_width], [-half_length, -half_width], [half_length, -half_width]]
    )
    return body_to_world(corners, target)


class DockingSimulator:
    """N vessels in one phase: reset, step, observe and reward, all batched.

    Parameters
    ----------
    phase:
        The learning phase (observations, actions, rewards, starts).
    num_vessels:
        N, the batch size.
    vessel:
        Vessel parameters (default: the thesis vessel).
    current:
        Constant ocean current (speed [m/s], direction [rad] the water moves towards).
        ``None`` uses the phase's per-episode current range (none for the thesis phases).
    """

    def __init__(
        self,
        phase: Phase,
        num_vessels: int,
        vessel: VesselParams | None = None,
        current: tuple[float, float] | None = None,
    ) -> None:
        if num_vessels < 1:
            raise ValueError(f"num_vessels must be at least 1, got {num_vessels}")
        self.phase = phase
        self.vessel = vessel or load_vessel()
        self.num_vessels = n = num_vessels
        self.fixed_current = None if current is None else (float(current[0]), float(current[1]))
        self.action_indices = phase.action_indices
        self.action_range = self.vessel.action_high - self.vessel.action_low
        self.observation_names = phase.observation_names
        self.eta = np.zeros((n, 3))
        self.nu_r = np.zeros((n, 3))
        self.target = np.tile(phase.target_pose, (n, 1))
        self.current_speed = np.zeros(n)
        self.current_direction = np.zeros(n)
        self.last_action = np.zeros((n, 5))
        """Last applied action, normalised to [-1, 1] per physical actuator."""
        self.action_change = np.zeros((n, 5))
        self.elapsed = np.zeros(n, dtype=np.int64)
        self.previous_d_d = np.zeros(n)
        self.previous_f_a = np.zeros(n)
        self.f_a_dot = np.zeros(n)
        self.scene = Scene(self.vessel, phase)
        self.measurements: Measurements | None = None

    # ------------------------------------------------------------------ resets
    def reset(
        self,
        rng: np.random.Generator,
        indices: np.ndarray | None = None,
        states: np.ndarray | None = None,
        targets: np.ndarray | None = None,
    ) -> np.ndarray:
        """Start episodes for ``indices`` (default: all); returns their observations.

        ``states`` ``(n, 6)`` = [x, y, psi, u, v, r] fixes the start (velocity
        relative to the water); otherwise it is drawn from the phase's start
        distribution. ``targets`` ``(n, 3)`` overrides the target pose.
        """
        indices = np.arange(self.num_vessels) if indices is None else np.asarray(indices)
        n = len(indices)
        if states is None:
            eta, nu_r, target, speed, direction = self.sample_starts(rng, n, targets)
        else:
            eta, nu_r = states[:, :3].copy(), states[:, 3:].copy()
            eta[:, 2] = wrap_angle(eta[:, 2])
            target = self._targets(rng, n) if targets is None else targets
            speed, direction = self._currents(rng, n)
        self.eta[indices], self.nu_r[indices], self.target[indices] = eta, nu_r, target
        self.current_speed[indices], self.current_direction[indices] = speed, direction
        self.last_action[indices] = 0.0
        self.action_change[indices] = 0.0
        self.elapsed[indices] = 0
        self.f_a_dot[indices] = 0.0
        self._update_measurements(indices if n < self.num_vessels else None)
        m = self.measurements
        self.previous_d_d[indices] = m.d_d[indices]
        if m.f_a is not None:
            self.previous_f_a[indices] = m.f_a[indices]
        return self.observations()[indices]

    def _targets(self, rng: np.random.Generator, n: int) -> np.ndarray:
        target = np.tile(self.phase.target_pose, (n, 1))
        offsets = np.asarray(self.phase.start.target_heading_offsets)
        target[:, 2] = wrap_angle(target[:, 2] + offsets[rng.integers(len(offsets), size=n)])
        return target

    def _currents(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self.fixed_current is not None:
            return np.full(n, self.fixed_current[0]), np.full(n, self.fixed_current[1])
        start = self.phase.start
        return rng.uniform(*start.current_speed, size=n), rng.uniform(*start.current_direction, size=n)

    def sample_starts(
        self, rng: np.random.Generator, n: int, targets: np.ndarray | None = None
    ) -> tuple[np.ndarray, ...]:
        """Draw n valid start states (spec section 7): ``eta, nu_r, target, current_speed, current_direction``.

        Starts in contact (l = 1) are redrawn, and so are sea starts that full
        astern cannot stop safely when the phase asks for admissible braking.
        """
        eta, nu_r = np.zeros((n, 3)), np.zeros((n, 3))
        target = self._targets(rng, n) if targets is None else np.array(targets, dtype=float)
        speed, direction = self._currents(rng, n)
        pending = np.arange(n)
        for _ in range(MAX_REDRAWS):
            eta[pending], nu_r[pending] = self._draw(rng, target[pending])
            valid = self._valid_starts(eta[pending], nu_r[pending], speed[pending], direction[pending])
            pending = pending[~valid]
            if len(pending) == 0:
                return eta, nu_r, target, speed, direction
        raise RuntimeError(f"phase {self.phase.name}: no valid start found in {MAX_REDRAWS} draws; check [start]")

    def _draw(self, rng: np.random.Generator, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        start, n = self.phase.start, len(target)
        eta = np.empty((n, 3))
        eta[:, 0] = target[:, 0] + rng.uniform(*start.x, size=n)
        eta[:, 1] = target[:, 1] + rng.uniform(*start.y, size=n)
        eta[:, 2] = wrap_angle(target[:, 2] + rng.uniform(*start.psi, size=n))
        speed = rng.uniform(*start.surge, size=n)
        if start.sea_surge is not None:
            _, in_zone = self.scene.contact_and_zone(self.scene.hull_distances(eta))
            at_sea = ~in_zone
            eta[at_sea, 2] = rng.uniform(*start.sea_heading, size=int(at_sea.sum()))
            speed[at_sea] = rng.uniform(*start.sea_surge, size=int(at_sea.sum()))
        ahead = np.cos(eta[:, 2]) * (target[:, 0] - eta[:, 0]) + np.sin(eta[:, 2]) * (target[:, 1] - eta[:, 1])
        nu_r = np.zeros((n, 3))
        nu_r[:, 0] = np.where(ahead >= 0, speed, -speed)
        return eta, nu_r

    def _valid_starts(self, eta: np.ndarray, nu_r: np.ndarray, speed: np.ndarray, direction: np.ndarray) -> np.ndarray:
        contact, _ = self.scene.contact_and_zone(self.scene.hull_distances(eta))
        valid = ~contact
        if self.phase.start.admissible_braking:
            valid &= self.brakes_safely(eta, nu_r, speed, direction)
        return valid

    def brakes_safely(self, eta: np.ndarray, nu_r: np.ndarray, speed: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """True where holding full astern (f1 = f2 = min, alpha = 0, f3 = 0) stops the vessel
        (surge < 0.05 m/s) without contact and without exceeding the speed limit inside the harbour."""
        harbour = self.phase.harbour
        action = np.zeros((len(eta), 5))
        action[:, :2] = self.vessel.action_low[:2]
        tau = thrust(self.vessel, action)
        stopped = np.zeros(len(eta), dtype=bool)
        failed = np.zeros(len(eta), dtype=bool)
        for _ in range(BRAKING_HORIZON):
            surge = velocity_over_ground(nu_r, eta[:, 2], (speed, direction))[:, 0]
            stopped |= ~failed & (surge < BRAKING_STOP_SPEED)
            contact, in_zone = self.scene.contact_and_zone(self.scene.hull_distances(eta))
            failed |= ~stopped & (contact | (in_zone & (surge > harbour.speed_limit)))
            if np.all(stopped | failed):
                break
            eta, nu_r = euler_step(self.vessel, eta, nu_r, tau, (speed, direction))
        return stopped & ~failed

    # ------------------------------------------------------------------- steps
    def physical_action(self, action: np.ndarray) -> np.ndarray:
        """Map policy actions ``(N, k)`` in [-1, 1] (saturated) to physical ``[f1, f2, f3, a1, a2]`` ``(N, 5)``."""
        action = np.asarray(action, dtype=float)
        expected = (self.num_vessels, len(self.action_indices))
        if action.shape != expected:
            raise ValueError(f"action must have shape {expected}, got {action.shape}")
        bad = ~np.isfinite(action)
        if np.any(bad):
            vessel, column = np.argwhere(bad)[0]
            raise ValueError(
                f"action contains {action[vessel, column]} at vessel {vessel}, "
                f"entry {column} ({self.phase.actions[column]})"
            )
        physical = np.zeros((self.num_vessels, 5))
        columns = self.action_indices
        physical[:, columns] = self.vessel.action_mean[columns] + self.vessel.action_scale[columns] * np.clip(
            action, -1.0, 1.0
        )
        return physical

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every vessel one step of h seconds.

        Returns ``observations (N, d), reward (N,), terminated (N,), elapsed (N,), info`` where
        ``info`` holds every reward component and the quantities named in the env docs.
        """
        physical = self.physical_action(action)
        normalised = (physical - self.vessel.action_mean) / self.vessel.action_scale
        self.action_change = np.where(self.elapsed[:, None] > 0, normalised - self.last_action, 0.0)
        physical_change = self.action_change * self.vessel.action_scale
        self.last_action = normalised
        tau = thrust(self.vessel, physical)
        self.eta, self.nu_r = euler_step(
            self.vessel, self.eta, self.nu_r, tau, (self.current_speed, self.current_direction)
        )
        self.elapsed += 1
        self._update_measurements()
        m = self.measurements
        d_d_dot = (m.d_d - self.previous_d_d) / self.vessel.time_step
        self.previous_d_d = m.d_d
        if m.f_a is not None:
            self.f_a_dot = (m.f_a - self.previous_f_a) / self.vessel.time_step
            self.previous_f_a = m.f_a
        quantities = {
            "l": m.l,
            "h": m.h,
            "d_obs": m.d_obs,
            "d_d": m.d_d,
            "psi_tilde": m.psi_tilde,
            "d_d_dot": d_d_dot,
            "u": m.nu[:, 0],
            "f_a": m.f_a,
            "action_change": physical_change,
            "action_range": self.action_range,
        }
        parts = reward_components(self.phase.reward, quantities, self.phase.harbour.speed_limit)
        reward = np.sum(list(parts.values()), axis=0)
        info = {
            **parts,
            "d_d": m.d_d,
            "d_d_dot": d_d_dot,
            "psi_tilde": m.psi_tilde,
            "l": m.l,
            "h": m.h,
            "d_obs": m.d_obs,
            "eta": self.eta.copy(),
            "nu": m.nu.copy(),
            "action": physical,
        }
        if m.f_a is not None:
            info["f_a"] = m.f_a
        return self.observations(), reward, m.l > 0.5, self.elapsed.copy(), info

    def _update_measurements(self, indices: np.ndarray | None = None) -> None:
        """Measure every vessel, or only ``indices`` (after a partial reset)."""
        if indices is None or self.measurements is None:
            nu = velocity_over_ground(self.nu_r, self.eta[:, 2], (self.current_speed, self.current_direction))
            self.measurements = self.scene.measure(self.eta, nu, self.target)
            return
        current = (self.current_speed[indices], self.current_direction[indices])
        nu = velocity_over_ground(self.nu_r[indices], self.eta[indices, 2], current)
        fresh = self.scene.measure(self.eta[indices], nu, self.target[indices])
        for name, values in vars(fresh).items():
            if values is not None:
                getattr(self.measurements, name)[indices] = values

    def observations(self) -> np.ndarray:
        """Raw observations ``(N, d)`` in the order of the phase's state vector (spec table 4)."""
        m = self.measurements
        columns = [m.x_tilde, m.y_tilde, m.psi_tilde, m.nu[:, 0], m.nu[:, 1], m.nu[:, 2], m.l, m.d_obs, m.psi_tilde_obs]
        vector = self.phase.state_vector
        if vector == "SV2":
            columns += [m.f_a, self.f_a_dot]
        elif vector == "SV3":
            columns.append(m.h)
        obs = np.stack(columns, axis=1)
        if vector == "SV4":
            obs = np.concatenate([obs, self.last_action, self.action_change], axis=1)
        return obs
