"""Heading reference model and the nonlinear MIMO PID of dynamic positioning (Fossen 2011, ch. 12).

The PID acts in the body frame on the error rotated by ``R(psi)^T`` (Fossen eq. 12.143):

    tau = D nu_d + Kp R^T(psi) (eta_d - eta) + Ki R^T(psi) int (eta_d - eta) dt + Kd (nu_d - nu)

with heading errors wrapped to (-pi, pi], ``nu_d = [R^T(psi) v_d, r_d]`` the desired body
velocity (sway clipped), ``D nu_d`` a damping feedforward, and conditional integration with a
clamp (anti-windup). The integral (in NED) is what rejects an unknown constant current.
"""

from __future__ import annotations

import numpy as np

from asvdock.control.gains import ControllerGains, pid_matrices
from asvdock.model.geometry import ned_to_body, wrap_angle
from asvdock.model.vessel import VesselParams


class HeadingReference:
    """Second-order heading reference: rate- and acceleration-limited approach to a goal heading."""

    def __init__(self, gains: ControllerGains, time_step: float) -> None:
        self.gains, self.h = gains, time_step
        self.psi = np.zeros(0)
        self.r = np.zeros(0)

    def resize(self, n: int) -> None:
        self.psi, self.r = np.zeros(n), np.zeros(n)

    def start(self, indices: np.ndarray, psi: np.ndarray, r: np.ndarray) -> None:
        """Start at the vessels' own heading [rad] and yaw rate [rad/s]."""
        self.psi[indices], self.r[indices] = psi, r

    def step(self, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance towards ``goal (N,)`` [rad]; returns the reference heading and rate."""
        g = self.gains
        command = np.clip(g.heading_gain * wrap_angle(goal - self.psi), -g.max_yaw_rate, g.max_yaw_rate)
        # Brake early enough to stop at the goal with the acceleration limit.
        stopping = np.sqrt(2.0 * g.max_yaw_acceleration * np.abs(wrap_angle(goal - self.psi)))
        command = np.clip(command, -stopping, stopping)
        step = g.max_yaw_acceleration * self.h
        self.r = self.r + np.clip(command - self.r, -step, step)
        self.psi = wrap_angle(self.psi + self.r * self.h)
        return self.psi, self.r


class DynamicPositioning:
    """Batched DP PID: desired pose and velocity in, generalised force ``tau (N, 3)`` [kN, kN, kNm] out."""

    def __init__(self, vessel: VesselParams, gains: ControllerGains) -> None:
        self.vessel, self.gains = vessel, gains
        self.kp, self.ki, self.kd = pid_matrices(gains, vessel.mass, vessel.damping)
        position_limit, yaw_limit = gains.integral_limit
        self.integral_bound = np.array(
            [position_limit / min(self.ki[0], self.ki[1]), position_limit / min(self.ki[0], self.ki[1]), 0.0]
        )
        self.integral_bound[2] = yaw_limit / self.ki[2]
        self.integral = np.zeros((0, 3))

    def resize(self, n: int) -> None:
        self.integral = np.zeros((n, 3))

    def reset(self, indices: np.ndarray) -> None:
        self.integral[indices] = 0.0

    def step(
        self,
        eta: np.ndarray,
        nu: np.ndarray,
        position_d: np.ndarray,
        velocity_d: np.ndarray,
        psi_d: np.ndarray,
        r_d: np.ndarray,
    ) -> np.ndarray:
        """``tau (N, 3)`` for poses ``eta``, body velocities over ground ``nu``, desired NED position
        ``(N, 2)`` [m], NED velocity ``(N, 2)`` [m/s], heading [rad] and yaw rate [rad/s]."""
        g, h = self.gains, self.vessel.time_step
        c, s = np.cos(eta[:, 2]), np.sin(eta[:, 2])
        error = np.empty_like(eta)
        error[:, :2] = position_d - eta[:, :2]
        error[:, 2] = wrap_angle(psi_d - eta[:, 2])
        window = (np.hypot(error[:, 0], error[:, 1]) < g.integral_window[0]) & (
            np.abs(error[:, 2]) < g.integral_window[1]
        )
        self.integral = np.where(window[:, None], self.integral + h * error, self.integral)
        self.integral = np.clip(self.integral, -self.integral_bound, self.integral_bound)
        nu_d = np.empty_like(eta)
        nu_d[:, 0] = c * velocity_d[:, 0] + s * velocity_d[:, 1]
        nu_d[:, 1] = np.clip(-s * velocity_d[:, 0] + c * velocity_d[:, 1], -g.max_sway_speed, g.max_sway_speed)
        nu_d[:, 2] = r_d
        body_error = ned_to_body(error, c, s)
        body_integral = ned_to_body(self.integral, c, s)
        feedforward = nu_d @ self.vessel.damping.T
        return feedforward + self.kp * body_error + self.ki * body_integral + self.kd * (nu_d - nu)
