"""Noisy sensing and a nonlinear passive observer (docs/model.md section "Sensing and the observer").
Every sensor error is off by default; with all off the simulator neither measures nor observes.

Units: m, s, rad inside; the settings that are angles are in degrees and say so (``_deg``). The sensors
of one vessel at step k (``N(0, 1)`` draws ``w``, independent per vessel, axis and step):

* GNSS position ``p_m = p + b + sigma_p w`` [m, NED], its bias ``b`` a first-order Gauss-Markov process per
  axis (Fossen 2021 sec. 10.1's form, :func:`~asvdock.model.disturbances.gauss_markov_coefficients`):
  ``b_{k+1} = a b_k + sigma_b sqrt(1 - a^2) w_k``, ``a = exp(-h / T_b)``, stationary standard deviation
  ``sigma_b`` and correlation time ``T_b``;
* GNSS dropouts, a two-state Markov chain per vessel: a fix is lost with probability ``p_drop`` per step and
  a dropout ends with probability ``min(h / T_drop, 1)`` per step (mean duration ``T_drop``); during one the
  receiver holds its last fix;
* heading ``psi_m = psi + beta + sigma_psi w`` [rad], ``beta`` a compass offset drawn once per episode from
  ``N(0, sigma_beta^2)``;
* no velocity measurement: the observer estimates the velocity.

The observer is Fossen's nonlinear passive observer without the wave filter (Fossen, *Handbook of Marine
Craft Hydrodynamics and Motion Control*, 2nd ed., Wiley 2021, ch. 13, after Fossen and Strand 1999), on the
3-DOF model ``M nu' + D nu = tau + R^T(psi) b`` of docs/model.md with the applied thrust ``tau`` known and
the environment (wind, waves, current) left to the bias ``b``; with ``y = [p_m, psi_m]`` and
``y~ = y - eta^`` (heading wrapped)::

    eta^' = R(psi_m) nu^ + K1 y~
    b^'   = -T^-1 b^ + K2 y~
    nu^'  = M^-1 (tau - D nu^) + R^T(psi_m) (b^ + K3 y~)

Here the bias and the injection ``K3 y~`` are written per unit mass (Fossen's force bias is ``M`` times
this), so that each axis' error dynamics are ``e_p' = e_v - k1 e_p``, ``e_v' = -(d/m) e_v + e_b - k3 e_p``,
``e_b' = -e_b / T - k2 e_p`` and the gains place their three poles at ``-omega`` (:func:`observer_gains`).
Integrated with the simulator's explicit Euler step h; where the GNSS fix is lost, the position rows of
``y~`` are 0 and the observer predicts from the model.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from numba import njit
from pydantic import Field, StrictFloat

from asvdock.model.disturbances import gauss_markov_coefficients
from asvdock.model.geometry import wrap_scalar
from asvdock.model.vessel import VesselParams, thrust_of
from asvdock.util.schema import NonNegative, PositiveNumber, Share, StrictModel, validated

MAX_HEADING_SIGMA_DEG = 45.0
"""[deg] The largest heading noise or offset accepted: beyond it a compass is broken, not noisy."""
HeadingDegrees = Annotated[StrictFloat, Field(ge=0.0, le=MAX_HEADING_SIGMA_DEG)]

OBSERVER_BANDWIDTH = (0.1, 0.1, 0.2)
"""omega [rad/s] of the observer's triple pole in north, east and yaw: settling in about 5 / omega, 50 s in
position; a lower bandwidth filters more GNSS noise out of the velocity estimate and follows changing loads
more slowly (the measured errors: docs/model.md)."""
OBSERVER_BIAS_TIME = 1000.0
"""T [s] of the observer's bias model ``b^' = -b^ / T + K2 y~`` (slowly varying environment loads)."""


class Sensing(StrictModel):
    """The sensor errors of a simulator (the ``[sensing]`` table of a phase file, the ``sensing`` keyword of
    ``gym.make`` and ``evaluate``); every default is off (or unused while off). Unknown keys, NaN, negative
    sigmas and a probability beyond 1 are refused."""

    gnss_sigma_m: NonNegative = 0.0
    """Standard deviation of the GNSS position's white noise, per axis (north, east) [m]."""
    gnss_bias_sigma_m: NonNegative = 0.0
    """Stationary standard deviation of the GNSS bias, per axis [m] (Gauss-Markov; 0: no bias)."""
    gnss_bias_time_constant_s: PositiveNumber = 300.0
    """Correlation time T_b of the GNSS bias [s]."""
    gnss_dropout_probability: Share = 0.0
    """Probability per step [-] that the GNSS fix is lost (0: never)."""
    gnss_dropout_duration_s: PositiveNumber = 10.0
    """Mean duration of a GNSS dropout [s]."""
    heading_sigma_deg: HeadingDegrees = 0.0
    """Standard deviation of the heading's white noise [deg]."""
    heading_bias_sigma_deg: HeadingDegrees = 0.0
    """Standard deviation [deg] of the compass offset drawn once per episode (0: none)."""

    @property
    def active(self) -> bool:
        """True if any sensor error is on (then the simulator observes; else it reads the true state)."""
        return any(value > 0 for name, value in self if name not in TIME_KEYS)


TIME_KEYS = ("gnss_bias_time_constant_s", "gnss_dropout_duration_s")
"""The settings that are times, not errors (they switch nothing on)."""
SENSING_KEYS = tuple(Sensing.model_fields)
"""The keys of a phase file's ``[sensing]`` table and of the ``sensing`` keyword."""


def sensing_from(value: Sensing | dict[str, Any] | None, where: str = "sensing") -> Sensing | None:
    """``value`` as :class:`Sensing`: itself, a mapping of :data:`SENSING_KEYS` or None (off); a bad value is
    a one-line :class:`~asvdock.util.config.ConfigError` (a ``ValueError``) naming ``where`` and the key."""
    if value is None or isinstance(value, Sensing):
        return value
    return validated(Sensing, value, where)


def observer_gains(decay: float, omega: float, bias_time: float) -> tuple[float, float, float]:
    """``(k1, k2, k3)`` [1/s, 1/s^3, 1/s^2] of one axis placing the poles of its error dynamics (module
    docstring) at ``-omega`` [rad/s] three times: with ``a = d / m`` the axis' ``decay`` [1/s] and
    ``c = 1 / T`` (``bias_time`` T [s]) the characteristic polynomial ``(s + k1)(s + a)(s + c) + k3 (s + c) + k2``
    equals ``(s + omega)^3`` for ``k1 = 3 omega - a - c``, ``k3 = 3 omega^2 - a c - k1 (a + c)`` and
    ``k2 = omega^3 - k1 a c - k3 c``."""
    a, c = decay, 1.0 / bias_time
    k1 = 3.0 * omega - a - c
    k3 = 3.0 * omega**2 - a * c - k1 * (a + c)
    return k1, omega**3 - k1 * a * c - k3 * c, k3


def vessel_gains(vessel: VesselParams) -> np.ndarray:
    """(3, 3): rows k1, k2, k3 and columns north, east, yaw of :func:`observer_gains` for ``vessel`` at
    :data:`OBSERVER_BANDWIDTH`; north and east use the mean of the surge and sway ``d / m`` (the injection
    acts in NED, whatever the heading)."""
    decay = np.diag(vessel.damping) / np.diag(vessel.mass)
    horizontal = 0.5 * (decay[0] + decay[1])
    gains = np.empty((3, 3))
    for axis, a in enumerate((horizontal, horizontal, decay[2])):
        gains[:, axis] = observer_gains(a, OBSERVER_BANDWIDTH[axis], OBSERVER_BIAS_TIME)
    return gains


@njit(cache=True)
def sense(eta, normal, uniform, constants, gnss_bias, heading_bias, dropout, measured) -> None:
    """The sensors of every vessel at its true pose ``eta`` (N, 3), in place (module docstring).

    ``normal`` (4, N) and ``uniform`` (N,) are this step's standard normal and uniform draws; ``constants`` =
    (sigma_p [m], a_b, b_b [m] of the bias step, p_drop, p_end, sigma_psi [rad]). ``gnss_bias`` (N, 2) [m]
    steps first, ``dropout`` (N,) bool changes state, then ``measured`` (N, 3) = [north, east, psi_m] takes the
    new fix where there is one (the held one in a dropout) and always the new heading.
    """
    sigma_p, a_b, b_b, p_drop, p_end, sigma_psi = constants
    for i in range(eta.shape[0]):
        gnss_bias[i, 0] = a_b * gnss_bias[i, 0] + b_b * normal[2, i]
        gnss_bias[i, 1] = a_b * gnss_bias[i, 1] + b_b * normal[3, i]
        dropout[i] = uniform[i] >= p_end if dropout[i] else uniform[i] < p_drop
        if not dropout[i]:
            measured[i, 0] = eta[i, 0] + gnss_bias[i, 0] + sigma_p * normal[0, i]
            measured[i, 1] = eta[i, 1] + gnss_bias[i, 1] + sigma_p * normal[1, i]
        measured[i, 2] = wrap_scalar(eta[i, 2] + heading_bias[i] + sigma_psi * normal[4, i])


@njit(cache=True)
def observe(measured, dropout, physical, vessel, gains, eta_hat, nu_hat, bias_hat) -> None:
    """One explicit Euler step of h seconds of the passive observer (module docstring) for every vessel, in
    place: ``eta_hat``, ``nu_hat`` (N, 3) [m, rad, m/s, rad/s] and ``bias_hat`` (N, 3) [m/s^2, rad/s^2, NED].

    ``measured`` (N, 3) and ``dropout`` (N,) are the sensors' last output (:func:`sense`); ``physical``
    (N, 5) the applied actions, whose thrust ``tau`` the observer knows; ``vessel`` = (thrust_matrix,
    velocity_matrix, force_matrix, h, 1 / T_bias) with ``nu (I - h M^-1 D)^T + tau (h M^-1)^T`` the model's
    velocity step; ``gains`` (3, 3) from :func:`vessel_gains`.
    """
    thrust_matrix, A, B, h, inverse_time = vessel
    k1, k2, k3 = gains[0], gains[1], gains[2]
    for i in range(eta_hat.shape[0]):
        gnss = 0.0 if dropout[i] else 1.0
        e0 = gnss * (measured[i, 0] - eta_hat[i, 0])
        e1 = gnss * (measured[i, 1] - eta_hat[i, 1])
        e2 = wrap_scalar(measured[i, 2] - eta_hat[i, 2])
        c, s = np.cos(measured[i, 2]), np.sin(measured[i, 2])
        u, v, r = nu_hat[i, 0], nu_hat[i, 1], nu_hat[i, 2]
        X, Y, N = thrust_of(
            physical[i, 0], physical[i, 1], physical[i, 2], physical[i, 3], physical[i, 4], thrust_matrix
        )
        # acceleration in NED of the bias and the injection, then in the body frame (R^T)
        an = bias_hat[i, 0] + k3[0] * e0
        ae = bias_hat[i, 1] + k3[1] * e1
        ar = bias_hat[i, 2] + k3[2] * e2
        eta_hat[i, 0] += h * (c * u - s * v + k1[0] * e0)
        eta_hat[i, 1] += h * (s * u + c * v + k1[1] * e1)
        eta_hat[i, 2] = wrap_scalar(eta_hat[i, 2] + h * (r + k1[2] * e2))
        bias_hat[i, 0] += h * (-inverse_time * bias_hat[i, 0] + k2[0] * e0)
        bias_hat[i, 1] += h * (-inverse_time * bias_hat[i, 1] + k2[1] * e1)
        bias_hat[i, 2] += h * (-inverse_time * bias_hat[i, 2] + k2[2] * e2)
        nu_hat[i, 0] = u * A[0, 0] + v * A[1, 0] + r * A[2, 0] + X * B[0, 0] + Y * B[1, 0] + N * B[2, 0]
        nu_hat[i, 1] = u * A[0, 1] + v * A[1, 1] + r * A[2, 1] + X * B[0, 1] + Y * B[1, 1] + N * B[2, 1]
        nu_hat[i, 2] = u * A[0, 2] + v * A[1, 2] + r * A[2, 2] + X * B[0, 2] + Y * B[1, 2] + N * B[2, 2]
        nu_hat[i, 0] += h * (c * an + s * ae)
        nu_hat[i, 1] += h * (-s * an + c * ae)
        nu_hat[i, 2] += h * ar


@njit(cache=True)
def start(indices, eta, nu, normal, sigmas, sensors, observer) -> None:
    """New episodes ``indices`` (n,) at true poses ``eta`` and velocities over ground ``nu`` (n, 3), in place
    (:meth:`Navigation.reset`): ``normal`` (6 n,) standard normal draws, in turn the GNSS biases (n, 2), the
    compass offsets (n,), the first fixes' GNSS noise (n, 2) and heading noise (n,); ``sigmas`` = (sigma_p
    [m], sigma_b [m], sigma_psi [rad], sigma_beta [rad]); ``sensors`` = (gnss_bias, heading_bias, dropout,
    measured) and ``observer`` = (eta_hat, nu_hat, bias_hat) as :class:`Navigation` holds them. Vessel
    ``indices[j]`` gets ``b = sigma_b w``, ``beta = sigma_beta w``, no dropout, the fix
    ``[p + (b + sigma_p w), wrap(psi + beta + sigma_psi w)]`` as its measurement and estimated pose, ``nu`` as
    its estimated velocity and no estimated bias."""
    sigma_p, sigma_b, sigma_psi, sigma_beta = sigmas
    gnss_bias, heading_bias, dropout, measured = sensors
    eta_hat, nu_hat, bias_hat = observer
    n = indices.shape[0]
    for j in range(n):
        i = indices[j]
        gnss_bias[i, 0] = sigma_b * normal[2 * j]
        gnss_bias[i, 1] = sigma_b * normal[2 * j + 1]
        heading_bias[i] = sigma_beta * normal[2 * n + j]
        dropout[i] = False
        measured[i, 0] = eta[j, 0] + (gnss_bias[i, 0] + sigma_p * normal[3 * n + 2 * j])
        measured[i, 1] = eta[j, 1] + (gnss_bias[i, 1] + sigma_p * normal[3 * n + 2 * j + 1])
        measured[i, 2] = wrap_scalar(eta[j, 2] + heading_bias[i] + sigma_psi * normal[5 * n + j])
        for axis in range(3):
            eta_hat[i, axis] = measured[i, axis]
            nu_hat[i, axis] = nu[j, axis]
            bias_hat[i, axis] = 0.0


@njit(cache=True)
def estimate_errors(eta, eta_hat, error) -> None:
    """The estimate's error of every vessel, in place: ``error`` (2, N) = ``|p^ - p|`` [m], the distance of the
    estimated position from the true one, and ``psi^ - psi`` [rad] wrapped, for true poses ``eta`` and
    estimated ones ``eta_hat`` (N, 3)."""
    for i in range(eta.shape[0]):
        error[0, i] = np.hypot(eta_hat[i, 0] - eta[i, 0], eta_hat[i, 1] - eta[i, 1])
        error[1, i] = wrap_scalar(eta_hat[i, 2] - eta[i, 2])


class Navigation:
    """The sensors and the observer of N vessels: their states, reset per episode and stepped once per step.

    Every attribute that changes is an array or the noise generator (so that an environment's exact state
    holds them: ``asvdock.envs.sb3``); the settings and the vessel's matrices are read-only tuples of numbers.
    """

    def __init__(self, sensing: Sensing, vessel: VesselParams, num_vessels: int) -> None:
        n, h = num_vessels, float(vessel.time_step)
        self.settings = sensing
        a_b, b_b = gauss_markov_coefficients(h, sensing.gnss_bias_time_constant_s, sensing.gnss_bias_sigma_m)
        self._constants = (
            sensing.gnss_sigma_m,
            a_b,
            b_b,
            sensing.gnss_dropout_probability,
            min(h / sensing.gnss_dropout_duration_s, 1.0),
            math.radians(sensing.heading_sigma_deg),
        )
        self._sigmas = (
            sensing.gnss_sigma_m,
            sensing.gnss_bias_sigma_m,
            math.radians(sensing.heading_sigma_deg),
            math.radians(sensing.heading_bias_sigma_deg),
        )
        self._vessel = (vessel.thrust_matrix, vessel.velocity_matrix, vessel.force_matrix, h, 1.0 / OBSERVER_BIAS_TIME)
        self.gains = vessel_gains(vessel)
        """(3, 3) observer gains: rows k1, k2, k3, columns north, east, yaw."""
        self.gnss_bias = np.zeros((n, 2))
        """Each receiver's present bias b [m] (north, east)."""
        self.heading_bias = np.zeros(n)
        """Each compass's offset beta of this episode [rad]."""
        self.dropout = np.zeros(n, dtype=bool)
        """True where the GNSS fix is lost now."""
        self.measured = np.zeros((n, 3))
        """The sensors' last output [north m, east m, psi_m rad]: the held fix in a dropout."""
        self.eta_hat = np.zeros((n, 3), order="F")  # column-major, as the simulator's state
        """Estimated pose [m, m, rad]."""
        self.nu_hat = np.zeros((n, 3), order="F")  # column-major, as the simulator's state
        """Estimated body velocity over ground [m/s, m/s, rad/s]."""
        self.bias_hat = np.zeros((n, 3))
        """Estimated bias: the unmodelled loads per unit mass, in NED [m/s^2, m/s^2, rad/s^2]."""
        self.error = np.zeros((2, n))
        """The estimate's error after the last step (:func:`estimate_errors`), a new array each step: the
        distance [m] of the estimated position from the true one, the estimated heading less the true one [rad]."""
        self.noise: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator, indices: np.ndarray, eta: np.ndarray, nu: np.ndarray) -> None:
        """New episodes ``indices`` at true poses ``eta`` and velocities over ground ``nu`` (n, 3): the GNSS
        bias and the compass offset drawn from their stationary distributions, the fix taken, the estimate
        started on the first measurement with the true velocity (the navigation system ran before the episode)
        and no bias (:func:`start`: one draw of 6 n normals from ``rng``, the numbers of the four draws in
        turn); on a full reset (or the first) the steps' noise generator is seeded from ``rng`` first."""
        n = len(indices)
        if self.noise is None or n == len(self.eta_hat):
            self.noise = np.random.default_rng(rng.integers(2**63))
        sensors = (self.gnss_bias, self.heading_bias, self.dropout, self.measured)
        observer = (self.eta_hat, self.nu_hat, self.bias_hat)
        indices = np.asarray(indices, dtype=np.int64)
        start(indices, eta, nu, rng.standard_normal(6 * n), self._sigmas, sensors, observer)

    def step(self, physical: np.ndarray, eta: np.ndarray) -> None:
        """Advance the observer one step with the last measurement and the applied actions ``physical`` (N, 5),
        then measure the new true poses ``eta`` (N, 3) and take the estimate's :attr:`error` from them."""
        observe(
            self.measured, self.dropout, physical, self._vessel, self.gains, self.eta_hat, self.nu_hat, self.bias_hat
        )
        n = len(eta)
        sense(
            eta,
            self.noise.standard_normal((5, n)),
            self.noise.random(n),
            self._constants,
            self.gnss_bias,
            self.heading_bias,
            self.dropout,
            self.measured,
        )
        self.error = np.empty((2, n))
        estimate_errors(eta, self.eta_hat, self.error)
