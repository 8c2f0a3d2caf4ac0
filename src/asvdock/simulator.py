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
    zone_gap: np.ndarray | None = None
    """How far [m] the safety hull is outside the harbour S_h (0 when h = 1): the largest
    distance of a hull vertex beyond a harbour line (at most that vertex's distance to S_h).
    Computed only for phases with the r_u term."""
    cos_psi: np.ndarray | None = None
    """cos of the heading (kept for the next Euler step)."""
    sin_psi: np.ndarray | None = None
    """sin of the heading."""

    def reward_inputs(self, d_d_dot: np.ndarray) -> dict[str, np.ndarray | None]:
        """The quantities :func:`asvdock.rewards.reward_components` reads, with the approach speed [m/s]."""
        return {
            "l": self.l,
            "h": self.h,
            "d_obs": self.d_obs,
            "d_d": self.d_d,
            "psi_tilde": self.psi_tilde,
            "d_d_dot": d_d_dot,
            "u": self.nu[:, 0],
            "zone_gap": self.zone_gap,
            "f_a": self.f_a,
        }


OVERLAP_TOLERANCE = 1e-10  # [m] as geometry._EDGE_TOLERANCE: how collinear edges are counted once


class Scene:
    """Precomputed geometry of one vessel in one harbour, for fast batched measurements.

    Every signed distance from a safety-hull vertex ``k`` to an edge line ``j`` of
    the docking area or speed zone is linear in ``q = [1, x, y, cos psi, sin psi]``:
    ``b_j - a_j . (p + R(psi) h_k) = T[:, j, k] . q``. One matrix product
    ``(m K, 5) @ (5, N)`` therefore gives all of them (spec section 4); the
    vessel is the last axis so that the reductions over lines and vertices are
    elementwise passes over contiguous rows.

    The overlap ``f_a`` is computed in the frame of the berth rectangle, where
    it is the box ``|x| <= L/2, |y| <= W/2``: by Green's theorem its area is half
    the sum of ``x dy - y dx`` over the hull's edges clipped to the box (each
    edge ``Q + t D`` contributes ``(t_1 - t_0) (Q x D)``) and over the box's edges
    clipped to the hull (each contributes ``(t_1 - t_0) W L / 2``), exactly as
    :func:`geometry.convex_intersection_area` does for general polygons.
    """

    def __init__(self, vessel: VesselParams, phase: Phase) -> None:
        self.vessel, self.phase = vessel, phase
        harbour = phase.harbour
        area, zone = harbour.docking_area, harbour.speed_zone
        hull = vessel.safety_hull
        self.vertices = len(hull)
        self.area_lines = len(area.b)
        self.area_rows = self.area_lines * self.vertices
        lines_A = np.vstack([area.A, zone.A])
        lines_b = np.concatenate([area.b, zone.b])
        hx, hy = hull[:, 0], hull[:, 1]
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
        self.distance_rows = np.ascontiguousarray(self.distance_map.T)
        self.lines_A = lines_A
        self.hull_x, self.hull_y = hx.copy(), hy.copy()
        self.hull_scaled_normals = vessel.safety_hull_A / vessel.safety_hull_b[:, None]
        self.hull_area = float(polygon_area(hull))
        # Overlap: hull edges (start h_k, direction e_k) and lines (n_j . p <= b_j) in the body frame.
        edges = np.roll(hull, -1, axis=0) - hull
        self.edge_x, self.edge_y = edges[:, 0].copy(), edges[:, 1].copy()
        normals, offsets = vessel.safety_hull_A, vessel.safety_hull_b
        self.normal_x, self.normal_y = normals[:, 0].copy(), normals[:, 1].copy()
        self.normal_b = offsets[:, None].copy()
        self.half_length = harbour.berth_length / 2
        self.half_width = harbour.berth_width / 2
        box_edges = np.array([2 * self.half_length, 2 * self.half_width, 2 * self.half_length, 2 * self.half_width])
        self.box_parallel = (1e-12 * box_edges)[:, None, None]

    def _distance_rows(self, eta: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
        """Signed distances ``(m K, N)``: row ``j K + k`` is hull vertex k to line j."""
        q = np.empty((5, len(eta)))
        q[0] = 1.0
        q[1:3] = eta[:, :2].T
        q[3] = cos
        q[4] = sin
        return self.distance_rows @ q

    def contact(self, eta: np.ndarray) -> np.ndarray:
        """``l`` of vessels at ``eta``: True where a safety-hull vertex lies outside S_s."""
        rows = self._distance_rows(eta, np.cos(eta[:, 2]), np.sin(eta[:, 2]))
        return np.minimum.reduce(rows[: self.area_rows], axis=0) < 0.0

    def contact_and_zone_at(self, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``l`` and ``h`` of vessels at ``eta``."""
        rows = self._distance_rows(eta, np.cos(eta[:, 2]), np.sin(eta[:, 2]))
        area = np.minimum.reduce(rows[: self.area_rows], axis=0)
        zone = np.minimum.reduce(rows[self.area_rows :], axis=0)
        return area < 0.0, zone >= 0.0

    def measure(self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray) -> Measurements:
        """Observed quantities of vessels at ``eta`` with velocity ``nu`` heading for ``target`` ``(N, 3)``."""
        n = len(eta)
        x, y, psi = eta[:, 0], eta[:, 1], eta[:, 2]
        cos, sin = np.cos(psi), np.sin(psi)
        dx, dy = target[:, 0] - x, target[:, 1] - y
        x_tilde = cos * dx
        x_tilde += sin * dy
        y_tilde = cos * dy
        y_tilde -= sin * dx
        rows = self._distance_rows(eta, cos, sin)
        area = rows[: self.area_rows]
        contact = np.minimum.reduce(area, axis=0) < 0.0
        zone = np.minimum.reduce(rows[self.area_rows :], axis=0)
        in_zone = zone >= 0.0
        # Closest obstacle, thesis eqs. 3.14-3.15: the first vertex/area-line pair (line-major) of
        # least distance, a vertex outside counting as 0; the obstacle is its projection on that line.
        by_line = area.reshape(self.area_lines, self.vertices, n)
        nearest = np.minimum.reduce(by_line, axis=1)
        np.maximum(nearest, 0.0, out=nearest)
        line = nearest.argmin(axis=0)
        vessels = np.arange(n)
        candidates = by_line[line, :, vessels]  # (N, K): that line's distance to every vertex
        vertex = np.maximum(candidates, 0.0).argmin(axis=1)
        gap = candidates[vessels, vertex]
        # Body-frame vector to the obstacle: v_b = h_k + gap R(psi)^T a_j.
        normal = self.lines_A[line]
        nx, ny = normal[:, 0], normal[:, 1]
        body = np.empty((2, n))
        body[0] = self.hull_x[vertex] + gap * (cos * nx + sin * ny)
        body[1] = self.hull_y[vertex] + gap * (cos * ny - sin * nx)
        # d_obs (eq. 3.17): |v| minus the hull's extent along v, |v| / max_j (v_b . a_j / b_j).
        reach = np.hypot(body[0], body[1])
        extent = np.maximum.reduce(self.hull_scaled_normals @ body, axis=0)
        np.maximum(extent, 1e-12, out=extent)
        d_obs = reach - reach / extent
        np.maximum(d_obs, 0.0, out=d_obs)
        # psi~_obs = psi - atan2 of the obstacle direction in NED = -(its bearing in the body frame).
        psi_tilde_obs = wrap_angle(-np.arctan2(body[1], body[0]))
        f_a = self.overlap(eta, cos, sin, target) if self.phase.needs_overlap else None
        return Measurements(
            x_tilde=x_tilde,
            y_tilde=y_tilde,
            psi_tilde=wrap_angle(psi - target[:, 2]),
            d_d=np.hypot(x_tilde, y_tilde),
            nu=nu,
            l=contact.astype(float),
            h=in_zone.astype(float),
            d_obs=d_obs,
            psi_tilde_obs=psi_tilde_obs,
            f_a=f_a,
            zone_gap=np.maximum(-zone, 0.0) if self.phase.needs_zone_gap else None,
            cos_psi=cos,
            sin_psi=sin,
        )

    def overlap(self, eta: np.ndarray, cos: np.ndarray, sin: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``f_a`` = area(S_b ∩ S_be) / area(S_b) ``(N,)`` for hulls at ``eta`` and berth rectangles on ``target``.

        ``cos``, ``sin`` are those of ``eta``'s heading. Equal to
        :func:`geometry.convex_intersection_area` divided by the hull area.
        """
        eps = OVERLAP_TOLERANCE
        a, c = self.half_length, self.half_width
        target_cos, target_sin = np.cos(target[:, 2]), np.sin(target[:, 2])
        dx, dy = eta[:, 0] - target[:, 0], eta[:, 1] - target[:, 1]
        # Vessel origin and heading in the box frame.
        ox = target_cos * dx + target_sin * dy
        oy = target_cos * dy - target_sin * dx
        cd = cos * target_cos + sin * target_sin
        sd = sin * target_cos - cos * target_sin
        outer = np.multiply.outer
        # Hull edges Q + t D, t in [0, 1], clipped to the box enlarged by eps (Liang-Barsky).
        qx = outer(self.hull_x, cd) - outer(self.hull_y, sd) + ox
        qy = outer(self.hull_x, sd) + outer(self.hull_y, cd) + oy
        ex = outer(self.edge_x, cd) - outer(self.edge_y, sd)
        ey = outer(self.edge_x, sd) + outer(self.edge_y, cd)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_x = self._slab(qx, ex, a + eps)
            t_y = self._slab(qy, ey, c + eps)
        inside = np.minimum(np.minimum(t_x[1], t_y[1]), 1.0)
        inside -= np.maximum(np.maximum(t_x[0], t_y[0]), 0.0)
        np.maximum(inside, 0.0, out=inside)
        hull_part = np.add.reduce(inside * (qx * ey - qy * ex), axis=0)
        # Box edges clipped to the hull's lines n'.p <= b' (in the box frame).
        nx = outer(self.normal_x, cd) - outer(self.normal_y, sd)
        ny = outer(self.normal_x, sd) + outer(self.normal_y, cd)
        offset = self.normal_b + nx * ox + ny * oy
        an, cn = a * nx, c * ny
        # Edges from corners (a, c), (-a, c), (-a, -c), (a, -c) along (-2a, 0), (0, -2c), (2a, 0), (0, 2c).
        num = np.empty((4, *nx.shape))
        np.subtract(offset, an + cn, out=num[0])
        np.add(offset, an - cn, out=num[1])
        np.add(offset, an + cn, out=num[2])
        np.subtract(offset, an - cn, out=num[3])
        den = np.empty_like(num)
        np.multiply(an, -2.0, out=den[0])
        np.multiply(cn, -2.0, out=den[1])
        np.multiply(an, 2.0, out=den[2])
        np.multiply(cn, 2.0, out=den[3])
        # An edge on a hull line with the same outward normal is left to the hull (counted once):
        # the outward normal of box edge i is along den of edge i - 1.
        num += np.where(den[[3, 0, 1, 2]] > 0.0, -eps, eps)
        parallel = np.abs(den) <= self.box_parallel
        den[parallel] = 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            limit = num / den
        high = np.minimum.reduce(np.where(den > 0.0, limit, np.inf), axis=1)
        low = np.maximum.reduce(np.where(den < 0.0, limit, -np.inf), axis=1)
        np.minimum(high, 1.0, out=high)
        np.maximum(low, 0.0, out=low)
        high -= low
        np.maximum(high, 0.0, out=high)
        high[np.logical_or.reduce(parallel & (num < 0.0), axis=1)] = 0.0
        box_part = (2.0 * a * c) * np.add.reduce(high, axis=0)
        f_a = hull_part + box_part
        f_a *= 0.5 / self.hull_area
        return np.maximum(f_a, 0.0, out=f_a)

    @staticmethod
    def _slab(start: np.ndarray, delta: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
        """Parameter interval ``(t_enter, t_exit)`` of ``start + t delta`` inside ``|.| <= half``."""
        inverse = 1.0 / delta
        first = (-half - start) * inverse
        second = (half - start) * inverse
        return np.minimum(first, second), np.maximum(first, second)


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
        # Column-major (N, 3) state: each of x, y, psi, u, v, r is a contiguous row in memory.
        self.eta = np.zeros((n, 3), order="F")
        self.nu_r = np.zeros((n, 3), order="F")
        self.target = np.asfortranarray(np.tile(phase.target_pose, (n, 1)))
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
        self._action_shape = (n, len(self.action_indices))
        self._all_actions = len(self.action_indices) == 5
        self._needs_action_change = phase.state_vector == "SV4" or "rate" in phase.reward.terms
        self._has_current = False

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
        at_sea = np.zeros(n, dtype=bool)
        if start.sea_surge is not None:
            _, in_zone = self.scene.contact_and_zone_at(eta)
            at_sea = ~in_zone
            eta[at_sea, 2] = rng.uniform(*start.sea_heading, size=int(at_sea.sum()))
            speed[at_sea] = rng.uniform(*start.sea_surge, size=int(at_sea.sum()))
        ahead = np.cos(eta[:, 2]) * (target[:, 0] - eta[:, 0]) + np.sin(eta[:, 2]) * (target[:, 1] - eta[:, 1])
        nu_r = np.zeros((n, 3))
        nu_r[:, 0] = np.where((ahead >= 0) | at_sea, speed, -speed)  # ships from sea move ahead (spec 7)
        return eta, nu_r

    def _valid_starts(self, eta: np.ndarray, nu_r: np.ndarray, speed: np.ndarray, direction: np.ndarray) -> np.ndarray:
        start = self.phase.start
        if start.sea_surge is None:
            valid = ~self.scene.contact(eta)
        else:
            # A sea start whose redrawn heading put its whole hull inside the harbour is not one.
            contact, in_zone = self.scene.contact_and_zone_at(eta)
            valid = ~contact & ~(in_zone & (np.abs(nu_r[:, 0]) > start.surge[1]))
        if start.admissible_braking:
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
            contact, in_zone = self.scene.contact_and_zone_at(eta)
            failed |= ~stopped & (contact | (in_zone & (surge > harbour.speed_limit)))
            if np.all(stopped | failed):
                break
            eta, nu_r = euler_step(self.vessel, eta, nu_r, tau, (speed, direction))
        return stopped & ~failed

    # ------------------------------------------------------------------- steps
    def physical_action(self, action: np.ndarray) -> np.ndarray:
        """Map policy actions ``(N, k)`` in [-1, 1] (saturated) to physical ``[f1, f2, f3, a1, a2]`` ``(N, 5)``."""
        action = np.asarray(action, dtype=float)
        if action.shape != self._action_shape:
            raise ValueError(f"action must have shape {self._action_shape}, got {action.shape}")
        with np.errstate(over="ignore", invalid="ignore"):
            total = np.add.reduce(action, axis=None)
        if not np.isfinite(total):
            bad = ~np.isfinite(action)
            if np.any(bad):
                vessel, column = np.argwhere(bad)[0]
                raise ValueError(
                    f"action contains {action[vessel, column]} at vessel {vessel}, "
                    f"entry {column} ({self.phase.actions[column]})"
                )
        saturated = np.maximum(action, -1.0)
        np.minimum(saturated, 1.0, out=saturated)
        columns = self.action_indices
        mean, scale = self.vessel.action_mean, self.vessel.action_scale
        if self._all_actions:
            saturated *= scale
            saturated += mean
            return saturated
        physical = np.zeros((self.num_vessels, 5))
        physical[:, columns] = mean[columns] + scale[columns] * saturated
        return physical

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every vessel one step of h seconds.

        Returns ``observations (N, d), reward (N,), terminated (N,), elapsed (N,), info`` where
        ``info`` holds every reward component and the quantities named in the env docs.
        """
        physical = self.physical_action(action)
        vessel = self.vessel
        normalised = physical - vessel.action_mean
        normalised /= vessel.action_scale
        if self._needs_action_change:
            self.action_change = normalised - self.last_action
            self.action_change[self.elapsed == 0] = 0.0
        self.last_action = normalised
        tau = thrust(vessel, physical)
        m = self.measurements
        current = (self.current_speed, self.current_direction) if self._has_current else (0.0, 0.0)
        self.eta, self.nu_r = euler_step(vessel, self.eta, self.nu_r, tau, current, (m.cos_psi, m.sin_psi))
        self.elapsed += 1
        self._update_measurements()
        m = self.measurements
        d_d_dot = m.d_d - self.previous_d_d
        d_d_dot /= vessel.time_step
        self.previous_d_d = m.d_d
        if m.f_a is not None:
            self.f_a_dot = (m.f_a - self.previous_f_a) / vessel.time_step
            self.previous_f_a = m.f_a
        quantities = m.reward_inputs(d_d_dot)
        if "rate" in self.phase.reward.terms:
            quantities["action_change"] = self.action_change * vessel.action_scale
            quantities["action_range"] = self.action_range
        parts = reward_components(self.phase.reward, quantities, self.phase.harbour.speed_limit)
        values = iter(parts.values())
        reward = next(values).copy()
        for value in values:
            reward += value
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
            self._has_current = bool(np.any(self.current_speed))
            current = (self.current_speed, self.current_direction) if self._has_current else (0.0, 0.0)
            nu = velocity_over_ground(self.nu_r, self.eta[:, 2], current)
            self.measurements = self.scene.measure(self.eta, nu, self.target)
            return
        self._has_current = bool(np.any(self.current_speed))
        current = (self.current_speed[indices], self.current_direction[indices])
        nu = velocity_over_ground(self.nu_r[indices], self.eta[indices, 2], current)
        fresh = self.scene.measure(self.eta[indices], nu, self.target[indices])
        m = self.measurements
        if m.nu is self.nu_r:  # measured without current: do not write into the state
            m.nu = m.nu.copy()
        for name, values in vars(fresh).items():
            if values is not None:
                getattr(m, name)[indices] = values

    def observations(self) -> np.ndarray:
        """Raw observations ``(N, d)`` in the order of the phase's state vector (spec table 4)."""
        m = self.measurements
        vector = self.phase.state_vector
        obs = np.empty((len(self.observation_names), self.num_vessels))
        obs[0], obs[1], obs[2] = m.x_tilde, m.y_tilde, m.psi_tilde
        obs[3:6] = m.nu.T
        obs[6], obs[7], obs[8] = m.l, m.d_obs, m.psi_tilde_obs
        if vector == "SV2":
            obs[9], obs[10] = m.f_a, self.f_a_dot
        elif vector == "SV3":
            obs[9] = m.h
        elif vector == "SV4":
            obs[9:14] = self.last_action.T
            obs[14:19] = self.action_change.T
        return np.ascontiguousarray(obs.T)
