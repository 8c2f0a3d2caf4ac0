"""Parameters of the classical docking controller, with their documented defaults."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class ControllerGains:
    """Guidance, reference-model and DP-PID parameters (units in each docstring).

    The defaults are tuned for the thesis vessel (76.2 m, 6000 t) in the Trondheim layout;
    the PID gains are derived from the vessel's M and D (see :func:`pid_matrices`).
    """

    # --- approach guidance (waypoints: [clear point], approach point, berth)
    approach_along: float = 120.0
    """Approach point distance behind the berth along the target heading [m]."""
    approach_off: float = 60.0
    """Approach point distance off the quay (towards open water) [m]."""
    choose_side: bool = True
    """Pick per vessel whether the final leg runs ahead or astern (whichever needs less turning and
    distance); False: always ahead, the approach point behind the berth."""
    berth_standoff: float = 0.0
    """Final setpoint offset from the berth pose away from the quay [m] (0: the berth itself)."""
    near_distance: float = 10.0
    """A start this close to the berth [m] (and within ``near_heading``) goes straight to station keeping."""
    near_heading: float = 0.1
    """Heading error [rad] below which a start near the berth goes straight to station keeping."""
    clear_radius: float = 47.0
    """Centre distance to every docking-area edge that lets the hull turn freely [m] (> 42.6 m hull radius)."""
    path_margin: float = 10.0
    """Distance [m] beyond the safety hull's reach (42.6 m) that the planned path keeps from land and obstacles
    (:mod:`asvdock.control.planning`): the 5 m arrival tolerance and the tracking error on a leg."""
    clear_speed: float = 0.25
    """Speed while backing off an edge before turning [m/s]."""
    clear_angle: float = 0.35
    """Back off an edge first only if the ship must turn more than this towards the approach [rad]."""
    transit_speed: float = 2.0
    """Cruise speed between waypoints [m/s]; capped at ``speed_limit - speed_margin``."""
    speed_margin: float = 0.3
    """Margin below the harbour's surge speed limit [m/s]."""
    transit_deceleration: float = 0.012
    """Deceleration of the speed schedule before the approach point [m/s^2]."""
    final_speed: float = 0.6
    """Speed on the final leg from the approach point to the berth [m/s]."""
    final_deceleration: float = 0.003
    """Deceleration of the speed schedule before the berth [m/s^2]."""
    align_angle: float = 0.785
    """Along-path progress stops while the heading is this far off the path [rad]."""
    progress_gain: float = 0.05
    """Gain pulling the virtual target towards the ship's along-path position [1/s]."""
    max_lead: float = 10.0
    """Largest distance the ship may be ahead of the virtual target [m]."""
    arrive_tolerance: float = 5.0
    """Distance to a waypoint that counts as arrived [m]."""
    arrive_speed: float = 0.15
    """Speed over ground below which a waypoint counts as arrived [m/s]."""
    turn_tolerance: float = 0.03
    """Heading error that ends the turn at the approach point [rad]."""
    # --- heading reference model (second order, rate and acceleration limited)
    heading_gain: float = 0.05
    """Heading reference: commanded rate per rad of error [1/s]."""
    max_yaw_rate: float = 0.015
    """Heading reference rate limit [rad/s]."""
    max_yaw_acceleration: float = 0.001
    """Heading reference acceleration limit [rad/s^2]."""
    max_sway_speed: float = 0.3
    """Desired sway velocity is clipped to this [m/s] (sway thrust is small)."""
    # --- DP PID (body frame), designed per DOF from M and D
    omega: tuple[float, float, float] = (0.06, 0.07, 0.1)
    """Closed-loop natural frequencies (surge, sway, yaw) [rad/s]."""
    zeta: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Closed-loop relative damping (surge, sway, yaw)."""
    integral_ratio: float = 0.2
    """Ki = Kp * omega * integral_ratio."""
    integral_window: tuple[float, float] = (5.0, 0.1)
    """Integrate only while the position [m] and heading [rad] errors are below these."""
    integral_limit: tuple[float, float] = (80.0, 4000.0)
    """Largest integral force [kN] and yaw moment [kNm]."""

    @classmethod
    def from_kwargs(cls, **overrides) -> ControllerGains:
        """Defaults with ``overrides``; unknown names raise ``TypeError`` listing the known ones."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(f"unknown controller gain(s) {unknown}; known: {sorted(known)}")
        return cls(**overrides)


def pid_matrices(gains: ControllerGains, mass: np.ndarray, damping: np.ndarray) -> tuple[np.ndarray, ...]:
    """Diagonal ``Kp, Ki, Kd (3,)`` from M and D per DOF (Fossen 2011, section 12.2.5).

    ``Kp = m w^2``, ``Kd = 2 zeta w m - d`` (not below 0), ``Ki = Kp w * integral_ratio``
    with ``m, d`` the diagonals of M [t, t m^2] and D [kN s/m, kNm s].
    """
    m, d = np.diag(mass), np.diag(damping)
    omega, zeta = np.asarray(gains.omega), np.asarray(gains.zeta)
    kp = m * omega**2
    kd = np.maximum(2.0 * zeta * omega * m - d, 0.0)
    ki = kp * omega * gains.integral_ratio
    return kp, ki, kd
