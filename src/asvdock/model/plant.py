"""The plant: the per-vessel dynamics the simulator steps, drawn at each episode's reset from the vessel's
``[uncertainty]`` (docs/model.md "Model error"), while the action map, the classical controller and the
contact shield keep the nominal model (the controller's belief).

Per vessel i the drawn relative factors [-] (:class:`PlantFactors`) give

* ``M_i = S M S`` and ``D_i = S' D S'`` with ``S = diag(sqrt(k_mass))``, ``S' = diag(sqrt(k_damping))``
  (a whole-matrix factor k is ``k_mass = (k, k, k)``: ``M_i = k M``);
* force limits ``k_force,j [low_j, high_j]`` [kN] of thruster j (azimuth 1, azimuth 2, tunnel);
* a first-order thrust response of time constant T_i [s]: over one step h the delivered force follows the
  (saturated) command f_c exactly as ``f' = (f_c - f) / T`` does for a constant f_c:
  ``f_{k+1} = (1 - a) f_k + a f_c``, ``a = 1 - exp(-h / T)`` (T = 0: a = 1, instantaneous).

The Euler step of vessel i then uses its own ``(I - h M_i^-1 D_i)^T`` and ``(h M_i^-1)^T``
(:class:`Plant`, ``(N, 3, 3)``). Without ``[uncertainty]`` the plant is the nominal model: the same
matrices, no saturation beyond the action map's, no lag, and no random number is drawn.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
from numba import njit

from asvdock.model.vessel import VesselParams
from asvdock.model.vessel_file import Distribution, Uncertainty
from asvdock.util.schema import validated


class PlantFactors(NamedTuple):
    """The relative errors drawn for N vessels (1 and 0 s: nominal)."""

    mass: np.ndarray
    """(N, 3): mass factors (k_u, k_v, k_r) [-]."""
    damping: np.ndarray
    """(N, 3): damping factors (k_u, k_v, k_r) [-]."""
    force_limits: np.ndarray
    """(N, 3): force-limit factors of azimuth 1, azimuth 2 and the tunnel thruster [-]."""
    thrust_time_constant: np.ndarray
    """(N,): time constant T of the thrust response [s]."""


class Plant(NamedTuple):
    """The arrays of N vessels' dynamics that the compiled step reads."""

    velocity_matrix: np.ndarray
    """(N, 3, 3): ``(I - h M_i^-1 D_i)^T``."""
    force_matrix: np.ndarray
    """(N, 3, 3): ``(h M_i^-1)^T``."""
    force_low: np.ndarray
    """(N, 3): lowest delivered force of f1, f2, f3 [kN] (-inf: the action map's limit only)."""
    force_high: np.ndarray
    """(N, 3): highest delivered force of f1, f2, f3 [kN] (+inf: the action map's limit only)."""
    thrust_response: np.ndarray
    """(N,): ``a = 1 - exp(-h / T)`` [-] of the thrust response (1: instantaneous)."""


def nominal_factors(n: int) -> PlantFactors:
    """The factors of n nominal vessels: all 1, T = 0 s."""
    return PlantFactors(np.ones((n, 3)), np.ones((n, 3)), np.ones((n, 3)), np.zeros(n))


def nominal_plant(vessel: VesselParams, n: int) -> Plant:
    """The nominal plant of n vessels: the vessel's own matrices, unbounded delivered force, no lag."""
    return Plant(
        np.tile(vessel.velocity_matrix, (n, 1, 1)),
        np.tile(vessel.force_matrix, (n, 1, 1)),
        np.full((n, 3), -np.inf),
        np.full((n, 3), np.inf),
        np.ones(n),
    )


def draw(distribution: Distribution, rng: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray:
    """Factors [-] of ``distribution``: ``U[low, high]``, or ``1 + sigma clip(z, -3, 3)``, z ~ N(0, 1)."""
    if distribution.uniform is not None:
        return rng.uniform(*distribution.uniform, size=size)
    return 1.0 + distribution.normal_sigma * np.clip(rng.standard_normal(size), -3.0, 3.0)


def _three(whole: Distribution | None, parts: tuple | None, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) factors: one per vessel repeated (``whole``), three drawn independently (``parts``) or ones."""
    if whole is not None:
        return np.repeat(draw(whole, rng, n)[:, None], 3, axis=1)
    if parts is not None:
        return np.column_stack([draw(part, rng, n) for part in parts])
    return np.ones((n, 3))


def draw_factors(uncertainty: Uncertainty, rng: np.random.Generator, n: int) -> PlantFactors:
    """The factors of n new episodes, drawn with ``rng`` in the order mass, damping, force limits, time
    constant; a part the table does not give draws nothing and is nominal."""
    u = uncertainty
    mass = _three(u.mass, u.mass_diagonal, rng, n)
    damping = _three(u.damping, u.damping_diagonal, rng, n)
    force = _three(u.force_limits, u.force_limits_each, rng, n)
    constant = np.zeros(n) if u.thrust_time_constant is None else rng.uniform(*u.thrust_time_constant, size=n)
    return PlantFactors(mass, damping, force, constant)


def scaled(matrix: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """``S matrix S`` ``(n, 3, 3)`` with ``S = diag(sqrt(factors[i]))`` for each row of ``factors`` (n, 3)."""
    root = np.sqrt(factors)
    return root[:, :, None] * matrix[None] * root[:, None, :]


def plant_of(vessel: VesselParams, factors: PlantFactors) -> Plant:
    """The plant of vessels with these factors (batched, no loop over vessels)."""
    mass, damping = scaled(vessel.mass, factors.mass), scaled(vessel.damping, factors.damping)
    h_minv = vessel.time_step * np.linalg.inv(mass)
    velocity = np.eye(3) - h_minv @ damping
    u = vessel.uncertainty
    limited = u is not None and (u.force_limits is not None or u.force_limits_each is not None)
    low = vessel.action_mean[:3] - vessel.action_scale[:3]  # the action map's extremes (simulator._map_action_of)
    high = vessel.action_mean[:3] + vessel.action_scale[:3]
    n = len(factors.thrust_time_constant)
    with np.errstate(divide="ignore"):  # T = 0: -h / T = -inf, a = 1
        response = -np.expm1(-vessel.time_step / factors.thrust_time_constant)
    return Plant(
        velocity.transpose(0, 2, 1),
        h_minv.transpose(0, 2, 1),
        factors.force_limits * low if limited else np.full((n, 3), -np.inf),
        factors.force_limits * high if limited else np.full((n, 3), np.inf),
        response,
    )


@njit(cache=True)
def delivered_forces_of(physical, i, plant, thrust_force) -> tuple[float, float, float]:
    """The forces (f1, f2, f3) [kN] vessel i's thrusters deliver this step, updating ``thrust_force[i]``:
    the commanded ``physical[i, :3]`` saturated to ``[force_low, force_high]``, then
    ``f = (1 - a) f + a f_c`` (:class:`Plant`; ``a = 1``: the saturated command itself)."""
    a = plant.thrust_response[i]
    for j in range(3):
        commanded = min(max(physical[i, j], plant.force_low[i, j]), plant.force_high[i, j])
        thrust_force[i, j] = (1.0 - a) * thrust_force[i, j] + a * commanded
    return thrust_force[i, 0], thrust_force[i, 1], thrust_force[i, 2]


MAX_MODEL_ERROR = 0.9
"""Largest ``model_error`` fraction f: every factor of U[1 - f, 1 + f] stays at least 0.1."""


def shorthand(fraction: float) -> Uncertainty | None:
    """``model_error = f``: mass, damping and all force limits each scaled by its own k ~ U[1 - f, 1 + f]
    (whole matrices, the three thrusters together), no thrust lag; f = 0: None (the nominal plant)."""
    if isinstance(fraction, bool) or not 0.0 <= fraction <= MAX_MODEL_ERROR:
        raise ValueError(f"model_error: a fraction in [0, {MAX_MODEL_ERROR}], got {fraction!r}")
    if fraction == 0:
        return None
    factor = Distribution(uniform=(1.0 - fraction, 1.0 + fraction))
    return Uncertainty(mass=factor, damping=factor, force_limits=factor)


def uncertainty_from(value: float | dict | Uncertainty | None) -> Uncertainty | None:
    """The ``model_error`` option as an :class:`Uncertainty`: a fraction (:func:`shorthand`), a mapping of the
    ``[uncertainty]`` table's keys (checked; ``ConfigError`` naming ``model_error`` and the field), itself,
    or None."""
    if value is None or isinstance(value, Uncertainty):
        return value
    if isinstance(value, dict):
        return validated(Uncertainty, value, "model_error")
    if isinstance(value, int | float):
        return shorthand(float(value))
    raise ValueError(f"model_error: a fraction, a mapping of [uncertainty] keys or None, got {value!r}")


def with_model_error(vessel: VesselParams, value: float | dict | Uncertainty | None) -> VesselParams:
    """``vessel`` whose plant draws ``value`` (:func:`uncertainty_from`) instead of its file's
    ``[uncertainty]``; ``value`` None: ``vessel`` as it is."""
    if value is None:
        return vessel
    return dataclasses.replace(vessel, uncertainty=uncertainty_from(value))
