"""The 3-DOF vessel: parameters, thrust allocation and the Euler step (docs/model.md section 2).

Units: tonnes, kN, kNm, metres, seconds, radians. State of N vessels:
pose ``eta = [x, y, psi]`` ``(N, 3)`` in NED and velocity relative to the water
``nu_r = [u_r, v_r, r]`` ``(N, 3)`` in the body frame. Physical actions are
``[f1, f2, f3, alpha1, alpha2]`` ``(N, 5)`` in kN and rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from asvdock.model.geometry import counter_clockwise, halfspaces_from_vertices, wrap_scalar
from asvdock.model.vessel_file import Uncertainty, VesselFile
from asvdock.util.config import data_path, read_toml
from asvdock.util.schema import validated

ACTION_NAMES = ("f1", "f2", "f3", "a1", "a2")
"""Physical action order: azimuth forces, tunnel force [kN], azimuth angles [rad]."""


@dataclass(frozen=True)
class VesselParams:
    """Parameters of a vessel with two azimuth thrusters and one tunnel thruster."""

    name: str
    mass: np.ndarray
    """M (3x3): rigid-body plus added mass [t, t m, t m^2] (thesis appendix A.1)."""
    damping: np.ndarray
    """D (3x3): linear damping [kN s/m, kN s, kNm s]."""
    azimuth_positions: np.ndarray
    """(2, 2): body-frame positions (x_b, y_b) of the azimuths [m]."""
    tunnel_position: np.ndarray
    """(2,): body-frame position of the tunnel thruster [m]; it pushes along y_b."""
    action_low: np.ndarray
    """(5,): lower limits of [f1, f2, f3, a1, a2] [kN, rad]."""
    action_high: np.ndarray
    """(5,): upper limits of [f1, f2, f3, a1, a2] [kN, rad]."""
    hull: np.ndarray
    """(K, 2): hull polygon in the body frame [m], counter-clockwise in (x_b, y_b)."""
    safety_factor: float
    """Scale of the safety hull S_b about the origin (1.1 in the thesis)."""
    time_step: float
    """Euler step h [s]."""
    uncertainty: Uncertainty | None = None
    """The plant's per-episode model error (the file's ``[uncertainty]``, :mod:`asvdock.model.plant`); None:
    the simulator steps this nominal model. Everything else here is the nominal model, the controller's
    belief."""
    mass_inverse: np.ndarray = field(init=False, repr=False)
    safety_hull: np.ndarray = field(init=False, repr=False)
    """(K, 2): the safety hull S_b, used by every observation and reward."""
    safety_hull_A: np.ndarray = field(init=False, repr=False)
    safety_hull_b: np.ndarray = field(init=False, repr=False)
    thrust_matrix: np.ndarray = field(init=False, repr=False)
    """G (5, 3): ``tau = [f1 cos a1, f2 cos a2, f1 sin a1, f2 sin a2, f3] @ G`` (spec section 2)."""
    velocity_matrix: np.ndarray = field(init=False, repr=False)
    """(3, 3): ``(I - h M^-1 D)^T``, so that one Euler step is ``nu_r @ this + tau @ force_matrix``."""
    force_matrix: np.ndarray = field(init=False, repr=False)
    """(3, 3): ``(h M^-1)^T``."""
    action_mean: np.ndarray = field(init=False, repr=False)
    """(5,): centre of each physical action range (the affine map of spec 5)."""
    action_scale: np.ndarray = field(init=False, repr=False)
    """(5,): half-width of each physical action range."""

    def __post_init__(self) -> None:
        hull = counter_clockwise(self.hull)
        object.__setattr__(self, "hull", hull)
        object.__setattr__(self, "mass_inverse", np.linalg.inv(self.mass))
        object.__setattr__(self, "safety_hull", self.safety_factor * hull)
        A, b = halfspaces_from_vertices(self.safety_hull)
        object.__setattr__(self, "safety_hull_A", A)
        object.__setattr__(self, "safety_hull_b", b)
        (x1, y1), (x2, y2) = self.azimuth_positions
        tunnel_x = self.tunnel_position[0]
        G = np.array([[1, 0, -y1], [1, 0, -y2], [0, 1, x1], [0, 1, x2], [0, 1, tunnel_x]], dtype=float)
        object.__setattr__(self, "thrust_matrix", G)
        h_minv = self.time_step * np.linalg.inv(self.mass)
        object.__setattr__(self, "velocity_matrix", (np.eye(3) - h_minv @ self.damping).T)
        object.__setattr__(self, "force_matrix", h_minv.T)
        object.__setattr__(self, "action_mean", 0.5 * (self.action_high + self.action_low))
        object.__setattr__(self, "action_scale", 0.5 * (self.action_high - self.action_low))


def load_vessel(path: str | Path | None = None) -> VesselParams:
    """Read vessel parameters from a TOML file (default: the thesis vessel), checked by
    :class:`~asvdock.model.vessel_file.VesselFile`; a bad file raises a ``ConfigError`` naming it and
    the field."""
    path = Path(path) if path is not None else data_path("vessel.toml")
    file = validated(VesselFile, read_toml(path), str(path))
    (f_low, f_high), (t_low, t_high) = file.azimuth_force_kn, file.tunnel_force_kn
    a_low, a_high = np.deg2rad(file.azimuth_angle_deg)
    return VesselParams(
        name=file.name if file.name is not None else path.stem,
        mass=np.array(file.mass),
        damping=np.array(file.damping),
        azimuth_positions=np.array(file.azimuth_positions),
        tunnel_position=np.array(file.tunnel_position),
        action_low=np.array([f_low, f_low, t_low, a_low, a_low]),
        action_high=np.array([f_high, f_high, t_high, a_high, a_high]),
        hull=np.array(file.hull),
        safety_factor=file.safety_factor,
        time_step=file.time_step,
        uncertainty=file.uncertainty,
    )


def thrust(params: VesselParams, action: np.ndarray) -> np.ndarray:
    """Generalised force ``tau = T(alpha) f`` [kN, kN, kNm] of physical actions ``(N, 5)``: ``(N, 3)``.

    Each azimuth at (l_x, l_y) gives ``[f cos a, f sin a, l_x f sin a - l_y f cos a]``;
    the tunnel thruster at (l_x, 0) gives ``[0, f3, l_x f3]`` (spec section 2).
    """
    tau = np.empty((len(action), 3))
    _thrust_vessels(action, params.thrust_matrix, tau)
    return tau


@njit(cache=True)
def _thrust_vessels(action, thrust_matrix, tau):
    """:func:`thrust_of` for every vessel."""
    for i in range(action.shape[0]):
        tau[i, 0], tau[i, 1], tau[i, 2] = thrust_of(
            action[i, 0], action[i, 1], action[i, 2], action[i, 3], action[i, 4], thrust_matrix
        )


@njit(cache=True)
def thrust_of(f1, f2, f3, a1, a2, thrust_matrix) -> tuple[float, float, float]:
    """``tau = [f1 cos a1, f2 cos a2, f1 sin a1, f2 sin a2, f3] @ thrust_matrix`` of one vessel
    (compiled; the batched form is :func:`thrust`)."""
    p0, p1, p2, p3 = f1 * np.cos(a1), f2 * np.cos(a2), f1 * np.sin(a1), f2 * np.sin(a2)
    G = thrust_matrix
    return (
        p0 * G[0, 0] + p1 * G[1, 0] + p2 * G[2, 0] + p3 * G[3, 0] + f3 * G[4, 0],
        p0 * G[0, 1] + p1 * G[1, 1] + p2 * G[2, 1] + p3 * G[3, 1] + f3 * G[4, 1],
        p0 * G[0, 2] + p1 * G[1, 2] + p2 * G[2, 2] + p3 * G[3, 2] + f3 * G[4, 2],
    )


def current_in_body(psi: np.ndarray, speed: np.ndarray | float, direction: np.ndarray | float) -> np.ndarray:
    """Current velocity ``nu_c^b = R(psi)^T [Vc cos beta, Vc sin beta, 0]`` ``(N, 3)`` [m/s].

    ``speed`` Vc [m/s] and ``direction`` beta [rad, the way the water moves, from North]
    are scalars or ``(N,)`` arrays.
    """
    psi = np.asarray(psi, dtype=float)
    body = np.zeros((len(psi), 3))
    _current_in_body_vessels(psi, _per_vessel(speed, len(psi)), _per_vessel(direction, len(psi)), body)
    return body


@njit(cache=True)
def _current_in_body_vessels(psi, speed, direction, body):
    """:func:`current_in_body_of` for every vessel, into ``body[:, :2]``."""
    for i in range(psi.shape[0]):
        body[i, 0], body[i, 1] = current_in_body_of(psi[i], speed[i], direction[i])


@njit(cache=True)
def current_in_body_of(psi: float, speed: float, direction: float) -> tuple[float, float]:
    """Surge and sway [m/s] of the current in the body frame of one vessel (compiled; :func:`current_in_body`)."""
    north, east = speed * np.cos(direction), speed * np.sin(direction)
    c, s = np.cos(psi), np.sin(psi)
    return c * north + s * east, -s * north + c * east


def velocity_over_ground(nu_r: np.ndarray, psi: np.ndarray, current: tuple) -> np.ndarray:
    """Body velocity over ground ``nu = nu_r + nu_c^b`` ``(N, 3)``; ``current`` = (speed m/s, direction rad)."""
    speed = current[0]
    if not (np.any(speed) if isinstance(speed, np.ndarray) else speed):
        return nu_r
    return nu_r + current_in_body(psi, *current)


def euler_step(
    params: VesselParams,
    eta: np.ndarray,
    nu_r: np.ndarray,
    tau: np.ndarray,
    current: tuple = (0.0, 0.0),
) -> tuple[np.ndarray, np.ndarray]:
    """One explicit Euler step of h seconds (spec section 2); returns new ``(eta, nu_r)`` in their layouts.

    ``eta' = eta + h R(psi) nu`` with ``nu = nu_r + nu_c^b`` and
    ``nu_r' = nu_r + h M^-1 (tau - D nu_r)`` (evaluated as ``nu_r (I - h M^-1 D)^T + tau (h M^-1)^T``).
    ``current`` = (speed [m/s], direction [rad]), scalars or ``(N,)`` arrays.
    """
    speed, direction = _per_vessel(current[0], len(eta)), _per_vessel(current[1], len(eta))
    eta_next, nu_r_next = np.empty_like(eta), np.empty_like(nu_r)
    _euler_vessels(
        eta,
        nu_r,
        tau,
        speed,
        direction,
        params.velocity_matrix,
        params.force_matrix,
        params.time_step,
        eta_next,
        nu_r_next,
    )
    return eta_next, nu_r_next


def _per_vessel(value: np.ndarray | float, n: int) -> np.ndarray:
    """A scalar or ``(n,)`` value as an ``(n,)`` float array."""
    if isinstance(value, np.ndarray) and value.shape == (n,):
        return value
    return np.full(n, float(value))


@njit(cache=True)
def _euler_vessels(eta, nu_r, tau, speed, direction, velocity_matrix, force_matrix, h, eta_next, nu_r_next):
    """:func:`euler_step_of` for every vessel, written into ``eta_next`` and ``nu_r_next``."""
    for i in range(eta.shape[0]):
        pose, velocity = (eta[i, 0], eta[i, 1], eta[i, 2]), (nu_r[i, 0], nu_r[i, 1], nu_r[i, 2])
        force = (tau[i, 0], tau[i, 1], tau[i, 2])
        pose, velocity = euler_step_of(pose, velocity, force, speed[i], direction[i], velocity_matrix, force_matrix, h)
        eta_next[i, 0], eta_next[i, 1], eta_next[i, 2] = pose
        nu_r_next[i, 0], nu_r_next[i, 1], nu_r_next[i, 2] = velocity


@njit(cache=True)
def euler_step_of(eta, nu_r, tau, speed, direction, velocity_matrix, force_matrix, h):
    """The Euler step of :func:`euler_step` for one vessel: ``(eta, nu_r)`` as 3-tuples (compiled)."""
    x, y, psi = eta
    u_r, v_r, r = nu_r
    c, s = np.cos(psi), np.sin(psi)
    u, v = u_r, v_r
    if speed != 0.0:  # nu = nu_r + nu_c^b
        current_u, current_v = current_in_body_of(psi, speed, direction)
        u += current_u
        v += current_v
    pose = (x + h * (c * u - s * v), y + h * (s * u + c * v), wrap_scalar(psi + h * r))
    A, B = velocity_matrix, force_matrix
    X, Y, N = tau
    velocity = (
        u_r * A[0, 0] + v_r * A[1, 0] + r * A[2, 0] + X * B[0, 0] + Y * B[1, 0] + N * B[2, 0],
        u_r * A[0, 1] + v_r * A[1, 1] + r * A[2, 1] + X * B[0, 1] + Y * B[1, 1] + N * B[2, 1],
        u_r * A[0, 2] + v_r * A[1, 2] + r * A[2, 2] + X * B[0, 2] + Y * B[1, 2] + N * B[2, 2],
    )
    return pose, velocity
