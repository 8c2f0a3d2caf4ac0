"""Thrust allocation for two azimuths and one tunnel thruster (Fossen 2011, section 12.3).

Extended thrust formulation: each azimuth ``i`` at body position ``(l_xi, l_yi)`` is two
orthogonal forces ``(f_xi, f_yi)``; the tunnel thruster at ``(l_x3, 0)`` is one force along
``y_b``. With ``u = [f_x1, f_y1, f_x2, f_y2, f_3]`` [kN] the generalised force is linear,
``tau = B u`` [kN, kN, kNm], and is solved by the weighted pseudo-inverse
``u = W^-1 B^T (B W^-1 B^T)^-1 tau`` (Fossen eq. 12.254). Outside the limits the violating
thrusters are saturated and the unmet force is redistributed over the others (redistributed
pseudo-inverse); optionally the yaw moment gets priority instead (``yaw_priority``). Each
azimuth vector is then turned into ``(f, alpha)`` with ``alpha`` in [-90, 90] deg (a force
pointing aft becomes a negative force with the flipped angle).

Everything is batched over N vessels; nothing loops over vessels in Python.
"""

from __future__ import annotations

import numpy as np

from asvdock.model.vessel import VesselParams


class ThrustAllocator:
    """Map generalised forces ``tau (N, 3)`` to physical actions ``[f1, f2, f3, a1, a2] (N, 5)``.

    Parameters
    ----------
    vessel:
        Thruster positions and limits (``action_low``/``action_high``).
    use_tunnel:
        False for phases without the tunnel thruster (LP3): its column is left out and f3 = 0.
    weights:
        Cost of ``[f_x1, f_y1, f_x2, f_y2, f_3]``; by default ``1 / f_max^2`` so that every
        thruster is used in proportion to its capacity.
    redistributions:
        How often the unmet force of saturated thrusters is handed to the free ones.
    yaw_priority:
        Outside the limits, keep the yaw moment and scale surge and sway down (safer heading,
        but slower transits: measured 84.8 % instead of 97 % LP4 success in 1200 s). Default
        False: saturate the violating thrusters and redistribute the unmet force over the others.
    """

    def __init__(
        self,
        vessel: VesselParams,
        use_tunnel: bool = True,
        weights: np.ndarray | None = None,
        redistributions: int = 3,
        yaw_priority: bool = False,
    ) -> None:
        self.vessel = vessel
        (x1, y1), (x2, y2) = vessel.azimuth_positions
        xt = vessel.tunnel_position[0]
        self.B = np.array(
            [
                [1.0, 0.0, 1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 1.0, 1.0],
                [-y1, x1, -y2, x2, xt],
            ]
        )
        """(3, 5): extended thrust configuration matrix, tau = B u."""
        low, high = vessel.action_low, vessel.action_high
        self.azimuth_high = high[:2]
        """(2,): largest forward force of each azimuth [kN]."""
        self.azimuth_low = low[:2]
        """(2,): most negative (astern) force of each azimuth [kN]."""
        self.tunnel_range = (low[2], high[2]) if use_tunnel else (0.0, 0.0)
        if weights is None:
            f_max = np.array([high[0], high[0], high[1], high[1], max(abs(low[2]), high[2])])
            weights = 1.0 / f_max**2
        self.inverse_weights = 1.0 / np.asarray(weights, dtype=float)
        if not use_tunnel:
            self.inverse_weights = self.inverse_weights.copy()
            self.inverse_weights[4] = 0.0
        self.redistributions = redistributions
        self.yaw_priority = yaw_priority

    # ------------------------------------------------------------------ pieces
    def solve(self, tau: np.ndarray, inverse_weights: np.ndarray) -> np.ndarray:
        """Weighted least-norm ``u (N, 5)`` with ``B u = tau`` over the columns of nonzero inverse weight."""
        B = self.B
        BW = B[None] * inverse_weights[:, None, :]  # (N, 3, 5) = B W^-1
        gram = BW @ B.T  # (N, 3, 3)
        return np.einsum("nij,nj->ni", BW.transpose(0, 2, 1), np.einsum("nij,nj->ni", np.linalg.pinv(gram), tau))

    def saturate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scale each azimuth vector into its feasible half-discs and clip the tunnel force.

        Returns the feasible ``u (N, 5)`` and which of the three thrusters were saturated ``(N, 3)``.
        """
        u = u.copy()
        saturated = np.zeros((len(u), 3), dtype=bool)
        for i in range(2):
            fx, fy = u[:, 2 * i], u[:, 2 * i + 1]
            magnitude = np.hypot(fx, fy)
            limit = np.where(fx >= 0.0, self.azimuth_high[i], -self.azimuth_low[i])
            over = magnitude > limit
            scale = np.where(over, limit / np.maximum(magnitude, 1e-12), 1.0)
            u[:, 2 * i] *= scale
            u[:, 2 * i + 1] *= scale
            saturated[:, i] = over
        low, high = self.tunnel_range
        saturated[:, 2] = (u[:, 4] > high) | (u[:, 4] < low)
        u[:, 4] = np.clip(u[:, 4], low, high)
        return u, saturated

    def feasible(self, u: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
        """True where every thruster of ``u (N, 5)`` is within its limits ``(N,)``."""
        ok = np.ones(len(u), dtype=bool)
        for i in range(2):
            fx, fy = u[:, 2 * i], u[:, 2 * i + 1]
            limit = np.where(fx >= 0.0, self.azimuth_high[i], -self.azimuth_low[i])
            ok &= np.hypot(fx, fy) <= limit + tolerance
        low, high = self.tunnel_range
        return ok & (u[:, 4] >= low - tolerance) & (u[:, 4] <= high + tolerance)

    def _largest_feasible(self, base: np.ndarray, direction: np.ndarray, iterations: int = 30) -> np.ndarray:
        """Largest ``k`` in [0, 1] (bisection) with ``base + k direction`` feasible, for feasible ``base``."""
        low, high = np.zeros(len(base)), np.ones(len(base))
        whole = self.feasible(base + direction)
        low[whole] = 1.0
        for _ in range(iterations):
            middle = 0.5 * (low + high)
            ok = self.feasible(base + middle[:, None] * direction)
            low = np.where(ok | whole, np.where(whole, 1.0, middle), low)
            high = np.where(ok | whole, high, middle)
        return low

    def extended(self, tau: np.ndarray) -> np.ndarray:
        """Feasible extended thrust ``u (N, 5)`` for ``tau (N, 3)``; exact where the limits allow.

        Outside the limits, by default, violating thrusters are saturated and the unmet force is
        redistributed over the others. With ``yaw_priority`` the yaw moment is kept: surge and sway
        are scaled down together until the thrusters fit (bisection), then what is left of them is
        redistributed over unsaturated thrusters wherever that keeps the yaw moment. If the yaw
        moment alone does not fit, it is scaled down and surge and sway are 0.
        """
        tau = np.asarray(tau, dtype=float)
        inverse_weights = np.tile(self.inverse_weights, (len(tau), 1))
        u = self.solve(tau, inverse_weights)
        bad = ~self.feasible(u)
        if not np.any(bad):
            return u
        if not self.yaw_priority:
            return self._redistribute_saturated(tau, u, inverse_weights)
        t = tau[bad]
        yaw_only = np.zeros_like(t)
        yaw_only[:, 2] = t[:, 2]
        u_yaw = self.solve(yaw_only, inverse_weights[bad])
        u_force = self.solve(t - yaw_only, inverse_weights[bad])
        yaw_fits = self.feasible(u_yaw)
        zero = np.zeros_like(u_yaw)
        k_force = self._largest_feasible(
            np.where(yaw_fits[:, None], u_yaw, zero), np.where(yaw_fits[:, None], u_force, 0)
        )
        k_yaw = np.where(yaw_fits, 1.0, self._largest_feasible(zero, u_yaw))
        fixed = k_yaw[:, None] * u_yaw + k_force[:, None] * u_force
        u[bad] = self._redistribute(t, fixed, inverse_weights[bad])
        return u

    def _redistribute_saturated(self, tau: np.ndarray, u: np.ndarray, inverse_weights: np.ndarray) -> np.ndarray:
        """Redistributed pseudo-inverse: freeze saturated thrusters, solve the unmet force with the rest.

        A round is kept for a vessel only if it brings the achieved force nearer the request in
        :meth:`force_error` (yaw moment divided by the azimuths' lever arm).
        """
        u, saturated = self.saturate(u)
        for _ in range(self.redistributions):
            if not np.any(saturated):
                break
            free = inverse_weights.copy()
            free[:, 0:2] *= ~saturated[:, :1]
            free[:, 2:4] *= ~saturated[:, 1:2]
            free[:, 4] *= ~saturated[:, 2]
            candidate, newly = self.saturate(u + self.solve(tau - u @ self.B.T, free))
            better = self.force_error(tau, candidate) < self.force_error(tau, u)
            u = np.where(better[:, None], candidate, u)
            saturated |= newly & better[:, None]
        return u

    def force_error(self, tau: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``|tau - B u|`` ``(N,)`` with the yaw moment in kN at the azimuths' lever arm (|l_x|) [kN]."""
        error = tau - u @ self.B.T
        arm = np.max(np.abs(self.vessel.azimuth_positions[:, 0]))
        return np.hypot(np.hypot(error[:, 0], error[:, 1]), error[:, 2] / arm)

    def _redistribute(self, tau: np.ndarray, u: np.ndarray, inverse_weights: np.ndarray) -> np.ndarray:
        """Hand the unmet force to the unsaturated thrusters, keeping only steps that do not worsen yaw."""
        for _ in range(self.redistributions):
            _, saturated = self.saturate(u * (1 + 1e-9))
            free = inverse_weights.copy()
            free[:, 0:2] *= ~saturated[:, :1]
            free[:, 2:4] *= ~saturated[:, 1:2]
            free[:, 4] *= ~saturated[:, 2]
            residual = tau - u @ self.B.T
            candidate, _ = self.saturate(u + self.solve(residual, free))
            error = tau - candidate @ self.B.T
            better = (np.abs(error[:, 2]) <= np.abs(residual[:, 2]) + 1e-6) & (
                np.hypot(error[:, 0], error[:, 1]) < np.hypot(residual[:, 0], residual[:, 1]) - 1e-9
            )
            if not np.any(better):
                break
            u = np.where(better[:, None], candidate, u)
        return u

    def physical(self, u: np.ndarray) -> np.ndarray:
        """Turn extended thrust ``u (N, 5)`` into ``[f1, f2, f3, a1, a2] (N, 5)`` [kN, rad], alpha in [-pi/2, pi/2]."""
        action = np.zeros((len(u), 5))
        for i in range(2):
            fx, fy = u[:, 2 * i], u[:, 2 * i + 1]
            sign = np.where(fx < 0.0, -1.0, 1.0)
            action[:, i] = sign * np.hypot(fx, fy)
            action[:, 3 + i] = np.arctan2(sign * fy, sign * fx)
        action[:, 2] = u[:, 4]
        low, high = self.vessel.action_low, self.vessel.action_high
        return np.clip(action, low, high)

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        """Physical actions ``(N, 5)`` [kN, kN, kN, rad, rad] that produce (as nearly as the limits allow) ``tau``."""
        return self.physical(self.extended(tau))


def normalised_action(vessel: VesselParams, physical: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Policy-style actions in [-1, 1] ``(N, len(columns))`` of physical actions ``(N, 5)`` (spec section 5)."""
    normal = (physical - vessel.action_mean) / vessel.action_scale
    return np.clip(normal[:, columns], -1.0, 1.0)
