"""Environmental disturbances: wind with gusts, mean wave drift and a slowly varying current (docs/model.md
section "Environmental disturbances"). Every one is off by default.

Units: m/s, s, rad, kN, kNm. Directions are the way the air, the waves or the water move *towards*,
measured from North (positive towards East), the convention of the current (``current_in_body_of``).
The loads are generalised forces ``tau_env = [X, Y, N]`` in the body frame, added to the thrust
``tau`` in the Euler step.

Sources:

* Wind: Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., Wiley 2021,
  sec. 10.1 (the simple wind coefficients of a ship that the MSS toolbox also offers):
  ``X = q C_X A_F``, ``Y = q C_Y A_L``, ``N = q C_N A_L L`` with ``q = 0.5 rho_air V_rw^2``,
  ``C_X = -c_x cos(gamma_rw)``, ``C_Y = c_y sin(gamma_rw)``, ``C_N = c_n sin(2 gamma_rw)`` and
  ``gamma_rw = -atan2(v_rw, u_rw)``; Fossen's ranges are c_x 0.50-0.90, c_y 0.70-0.95, c_n 0.05-0.20.
* Gusts and the varying current: a first-order Gauss-Markov process (Fossen 2021 sec. 10.1 and 10.3),
  ``x' = -x / T + w``, integrated exactly over a step h: ``x_{k+1} = a x_k + sigma sqrt(1 - a^2) w_k`` with
  ``a = exp(-h / T)``, ``w_k ~ N(0, 1)``: stationary standard deviation ``sigma``, correlation time T.
* Waves: the mean second-order drift force on a wall-sided body in short waves (Faltinsen, *Sea Loads
  on Ships and Offshore Structures*, Cambridge 1990, sec. 5.2: ``F = 0.5 rho g zeta_a^2 L sin^2(theta)``
  per wall of length L met at incidence theta), in irregular seas with ``zeta_a^2 -> 2 m0 = Hs^2 / 8``
  (JONSWAP or any spectrum of significant height Hs), applied to the bow face (beam B) and the side
  (length L) of the hull's bounding box. It is the short-wave (full reflection) limit, an upper bound,
  and does not depend on Tp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from asvdock.util.config import refuse_unknown_keys

RHO_AIR = 1.225
"""Air density [kg/m^3] (Fossen 2021 sec. 10.1, 15 degC at sea level)."""
RHO_WATER = 1025.0
"""Sea water density [kg/m^3]."""
GRAVITY = 9.81
"""[m/s^2]"""
WIND_CX, WIND_CY, WIND_CN = 0.7, 0.85, 0.10
"""Wind coefficients c_x, c_y, c_n (mid-range of Fossen 2021 sec. 10.1's ranges for ships)."""
FRONTAL_HEIGHT = 12.0
"""[m] Mean height above the waterline of the frontal windage area ``A_F = B * FRONTAL_HEIGHT``
(asvdock's assumption for a supply vessel: a high superstructure forward)."""
LATERAL_HEIGHT = 8.0
"""[m] Mean height above the waterline of the lateral windage area ``A_L = L * LATERAL_HEIGHT``
(asvdock's assumption: the superstructure forward, a low working deck aft)."""

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Disturbances:
    """The disturbance settings of a simulator; every field's default is off (or unused while off).

    Speeds in m/s, times in s, heights in m, directions in rad (the way it moves towards, from North).
    The fields of :data:`DRAWN_KEYS` are a number or a range ``(low, high)`` drawn uniformly per episode
    (domain randomisation: each vessel's wind, gusts and sea state of its episode).
    """

    wind_speed: Drawn = 0.0
    """Mean wind speed V_w [m/s]."""
    wind_direction: Drawn = 0.0
    """Direction beta_w the wind blows towards [rad]."""
    gust_sigma: Drawn = 0.0
    """Standard deviation of the gusts on the wind speed [m/s]; 0: steady wind."""
    gust_time_constant: float = 30.0
    """Correlation time T of the gusts [s]."""
    wave_height: Drawn = 0.0
    """Significant wave height Hs [m] of the sea state; 0: no waves."""
    wave_period: float = 8.0
    """Peak period Tp [s] of the sea state (checked; the mean drift model does not use it)."""
    wave_direction: Drawn = 0.0
    """Direction beta_wave the waves travel towards [rad]."""
    current_sigma: float = 0.0
    """Standard deviation of the slowly varying current speed about its mean [m/s]; 0: constant."""
    current_time_constant: float = 600.0
    """Correlation time T of the current speed [s]."""

    def __post_init__(self) -> None:
        for item in fields(self):
            name, value = item.name, getattr(self, item.name)
            if name in DRAWN_KEYS and isinstance(value, list | tuple):
                object.__setattr__(self, name, _checked_range(name, value))
            else:
                object.__setattr__(self, name, _checked_number(name, value))

    @property
    def drawn(self) -> tuple[str, ...]:
        """The fields given as ranges, drawn per episode."""
        return tuple(name for name in DRAWN_KEYS if isinstance(getattr(self, name), tuple))

    @property
    def active(self) -> bool:
        """True if any disturbance is on (in some episode, where drawn)."""
        return self.has_wind or self.has_waves or self.current_sigma > 0

    @property
    def has_wind(self) -> bool:
        return highest(self.wind_speed) > 0 or self.has_gusts

    @property
    def has_gusts(self) -> bool:
        return highest(self.gust_sigma) > 0

    @property
    def has_waves(self) -> bool:
        return highest(self.wave_height) > 0

    @property
    def has_loads(self) -> bool:
        """True if wind or waves give generalised forces (the varying current gives none)."""
        return self.has_wind or self.has_waves


Drawn = float | tuple[float, float]
"""A setting that is a number, or a range ``(low, high)`` drawn uniformly per episode."""
DRAWN_KEYS = ("wind_speed", "wind_direction", "gust_sigma", "wave_height", "wave_direction")
"""The :class:`Disturbances` fields that may be ranges drawn per episode."""
UNITS = {"wind_speed": "m/s", "gust_sigma": "m/s", "wave_height": "m", "current_sigma": "m/s"}
"""Fields that must be >= 0, with their units."""
POSITIVE_UNITS = {"gust_time_constant": "s", "wave_period": "s", "current_time_constant": "s"}
"""Fields that must be > 0, with their units."""


def highest(value: Drawn) -> float:
    """The largest value a setting takes: itself, or a range's high end."""
    return value[1] if isinstance(value, tuple) else value


def lowest(value: Drawn) -> float:
    """The smallest value a setting takes: itself, or a range's low end."""
    return value[0] if isinstance(value, tuple) else value


def _checked_number(name: str, value: object) -> float:
    """``value`` of field ``name`` as a float, refused (ValueError naming the field and unit) where it is not a
    finite number, negative where :data:`UNITS` says >= 0, not positive for :data:`POSITIVE_UNITS`, or a
    direction beyond 2 pi (degrees given for radians)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        expected = "a number or a range [low, high]" if name in DRAWN_KEYS else "a number"
        raise ValueError(f"disturbances: {name} must be {expected}, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"disturbances: {name} must be finite, got {value}")
    if name in UNITS and value < 0:
        raise ValueError(f"disturbances: {name} must be >= 0 {UNITS[name]}, got {value}")
    if name in POSITIVE_UNITS and value <= 0:
        raise ValueError(f"disturbances: {name} must be > 0 {POSITIVE_UNITS[name]}, got {value}")
    if name.endswith("_direction") and abs(value) > TWO_PI:
        raise ValueError(
            f"disturbances: {name} is in radians (the way it moves towards, from North), "
            f"|value| <= 2 pi; got {value} (degrees? use {math.radians(value):.6g} rad)"
        )
    return value


def _checked_range(name: str, value: list | tuple) -> tuple[float, float]:
    """A range ``[low, high]`` of field ``name``: two numbers each checked as :func:`_checked_number`,
    ``low <= high``."""
    if len(value) != 2:
        raise ValueError(f"disturbances: {name} must be a number or a range [low, high], got {list(value)!r}")
    low, high = (_checked_number(name, end) for end in value)
    if low > high:
        raise ValueError(f"disturbances: {name} range [low, high] has low > high: [{low}, {high}]")
    return low, high


DISTURBANCE_KEYS = tuple(item.name for item in fields(Disturbances))
"""The keys of a phase file's ``[disturbances]`` table and of the ``disturbances`` keyword."""


def disturbances_from(value: Disturbances | dict | None) -> Disturbances | None:
    """``value`` as :class:`Disturbances`: itself, a mapping of :data:`DISTURBANCE_KEYS` or None (off)."""
    if value is None or isinstance(value, Disturbances):
        return value
    if not isinstance(value, dict):
        raise ValueError(f"disturbances: expected a mapping of {list(DISTURBANCE_KEYS)}, got {value!r}")
    refuse_unknown_keys(value, DISTURBANCE_KEYS, "disturbances")  # a ConfigError, which is a ValueError
    return Disturbances(**value)


def hull_dimensions(hull: np.ndarray) -> tuple[float, float]:
    """Length L and beam B [m] of a body-frame hull polygon ``(K, 2)``: its bounding box."""
    hull = np.asarray(hull, dtype=float)
    return float(np.ptp(hull[:, 0])), float(np.ptp(hull[:, 1]))


def windage_areas(length: float, beam: float) -> tuple[float, float]:
    """Frontal and lateral projected windage areas ``A_F = B * 12 m``, ``A_L = L * 8 m`` [m^2]
    (:data:`FRONTAL_HEIGHT`, :data:`LATERAL_HEIGHT`); the bundled vessel (76.2 m x 14 m): 168, 609.6."""
    return beam * FRONTAL_HEIGHT, length * LATERAL_HEIGHT


@njit(cache=True)
def wind_load_of(
    psi: float, u: float, v: float, speed: float, direction: float, frontal: float, lateral: float, length: float
) -> tuple[float, float, float]:
    """Wind load ``[X, Y, N]`` [kN, kN, kNm] on one vessel (Fossen 2021 sec. 10.1).

    ``u, v`` [m/s]: the vessel's body velocity over ground; ``speed`` V_w [m/s] and ``direction`` beta_w
    [rad, towards]; ``frontal``, ``lateral`` A_F, A_L [m^2]; ``length`` L [m]. With the wind in the body
    frame ``(u_w, v_w) = R(psi)^T V_w (cos beta_w, sin beta_w)``, the relative wind ``u_rw = u - u_w``,
    ``v_rw = v - v_w``, ``V_rw^2 = u_rw^2 + v_rw^2``, ``gamma_rw = -atan2(v_rw, u_rw)`` (0: head wind)
    and ``q = 0.5 rho_air V_rw^2`` [Pa]:
    ``X = -q c_x cos(gamma_rw) A_F``, ``Y = q c_y sin(gamma_rw) A_L``, ``N = q c_n sin(2 gamma_rw) A_L L``,
    divided by 1000 for kN (evaluated without trigonometry by :func:`relative_wind_load_of`).
    """
    north, east = speed * np.cos(direction), speed * np.sin(direction)
    c, s = np.cos(psi), np.sin(psi)
    return relative_wind_load_of(u - (c * north + s * east), v - (-s * north + c * east), frontal, lateral, length)


@njit(cache=True)
def relative_wind_load_of(
    u_rw: float, v_rw: float, frontal: float, lateral: float, length: float
) -> tuple[float, float, float]:
    """:func:`wind_load_of` of the relative wind ``(u_rw, v_rw)`` [m/s] in the body frame: with
    ``cos(gamma_rw) = u_rw / V_rw`` and ``sin(gamma_rw) = -v_rw / V_rw``,
    ``X = -0.5 rho_air c_x A_F u_rw V_rw``, ``Y = -0.5 rho_air c_y A_L v_rw V_rw``,
    ``N = -rho_air c_n A_L L u_rw v_rw`` [N, N, Nm], here in kN and kNm."""
    half_rho = 0.5e-3 * RHO_AIR  # [kN s^2/m^4]
    speed = np.sqrt(u_rw * u_rw + v_rw * v_rw)
    return (
        -half_rho * WIND_CX * frontal * u_rw * speed,
        -half_rho * WIND_CY * lateral * v_rw * speed,
        -2.0 * half_rho * WIND_CN * lateral * length * u_rw * v_rw,
    )


@njit(cache=True)
def wave_drift_of(
    psi: float, height: float, direction: float, length: float, beam: float
) -> tuple[float, float, float]:
    """Mean wave drift load ``[X, Y, N]`` [kN, kN, kNm] on one vessel (Faltinsen 1990 sec. 5.2).

    ``height`` Hs [m], ``direction`` beta_wave [rad, towards], ``length`` L and ``beam`` B [m]. With the
    encounter angle ``chi = beta_wave - psi`` (0: waves from astern) and ``F0 = rho g Hs^2 / 16`` [N/m]:
    ``X = F0 B cos(chi) |cos(chi)|``, ``Y = F0 L sin(chi) |sin(chi)|``, ``N = 0`` (the box's faces are
    centred on the body origin), divided by 1000 for kN. The load pushes the vessel the way the waves go.
    """
    return _wave_drift_body(np.cos(direction - psi), np.sin(direction - psi), height, length, beam)


@njit(cache=True)
def _wave_drift_body(c, s, height, length, beam):
    """:func:`wave_drift_of` of ``cos(chi)``, ``sin(chi)``."""
    f0 = 1e-3 * RHO_WATER * GRAVITY * height * height / 16.0  # [kN/m]
    return f0 * beam * c * abs(c), f0 * length * s * abs(s), 0.0


@njit(cache=True)
def environment_loads(
    eta,
    nu_r,
    current_speed,
    current_direction,
    has_wind,
    wind_speed,
    wind_unit,
    wave_height,
    wave_unit,
    dimensions,
    loads,
) -> None:
    """``loads[i] = tau_env`` (N, 3) of every vessel: :func:`wind_load_of` (relative to the velocity over
    ground ``nu_r + nu_c^b``, where ``has_wind``) plus :func:`wave_drift_of` (where its Hs > 0).

    ``wind_speed`` (N,) [m/s] (gusts included) and ``wind_unit`` (N, 2) = (cos beta_w, sin beta_w) of each
    vessel's wind direction; ``wave_height`` (N,) Hs [m] and ``wave_unit`` (N, 2) of each vessel's wave
    direction (:func:`unit_vectors`); ``dimensions`` = (L, B, A_F, A_L) [m, m, m^2, m^2].
    """
    length, beam, frontal, lateral = dimensions
    for i in range(eta.shape[0]):
        c, s = np.cos(eta[i, 2]), np.sin(eta[i, 2])
        X, Y, N = 0.0, 0.0, 0.0
        if has_wind:
            north, east = wind_speed[i] * wind_unit[i, 0], wind_speed[i] * wind_unit[i, 1]  # air over ground
            if current_speed[i] != 0.0:  # the vessel's velocity over ground is nu_r + nu_c^b
                north -= current_speed[i] * np.cos(current_direction[i])
                east -= current_speed[i] * np.sin(current_direction[i])
            u_rw = nu_r[i, 0] - (c * north + s * east)
            v_rw = nu_r[i, 1] - (-s * north + c * east)
            X, Y, N = relative_wind_load_of(u_rw, v_rw, frontal, lateral, length)
        if wave_height[i] > 0.0:  # cos and sin of chi = beta_wave - psi
            wave_north, wave_east = wave_unit[i, 0], wave_unit[i, 1]
            wx, wy, wn = _wave_drift_body(
                wave_north * c + wave_east * s, wave_east * c - wave_north * s, wave_height[i], length, beam
            )
            X, Y, N = X + wx, Y + wy, N + wn
        loads[i, 0], loads[i, 1], loads[i, 2] = X, Y, N


@njit(cache=True)
def unit_vectors(direction, out) -> None:
    """``out[i] = (cos direction[i], sin direction[i])`` (N, 2) of directions [rad]: the North and East
    components of a unit vector towards each."""
    for i in range(direction.shape[0]):
        out[i, 0], out[i, 1] = np.cos(direction[i]), np.sin(direction[i])


@njit(cache=True)
def gauss_markov_clipped(state, a, b, noise, mean, value) -> None:
    """``state = a state + b noise`` (:func:`gauss_markov_step`) and ``value = max(mean + state, 0)`` in
    place, ``b`` and ``mean`` ``(N,)`` arrays (each vessel's process; a speed about its mean, never
    negative)."""
    for i in range(state.shape[0]):
        state[i] = a * state[i] + b[i] * noise[i]
        value[i] = max(mean[i] + state[i], 0.0)


def gauss_markov_coefficients(time_step: float, time_constant: float, sigma: float) -> tuple[float, float]:
    """``(a, b)`` of the exact step ``x_{k+1} = a x_k + b w_k`` of a first-order Gauss-Markov process with
    stationary standard deviation ``sigma`` and correlation time ``time_constant`` [s]:
    ``a = exp(-h / T)``, ``b = sigma sqrt(1 - a^2)``."""
    a = math.exp(-time_step / time_constant)
    return a, sigma * math.sqrt(1.0 - a * a)


def gauss_markov_step(state: np.ndarray, a: float, b: float, noise: np.ndarray) -> None:
    """``state = a state + b noise`` in place (``noise`` standard normal, the shape of ``state``)."""
    state *= a
    state += b * noise
