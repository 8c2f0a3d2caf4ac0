"""Reward components of the learning phases (docs/model.md section 6, thesis eqs. 3.22-3.27).

Each component is written as the thesis's scalar formula for one vessel (``r_obs`` ...);
:class:`PhaseReward` evaluates those a phase uses for N vessels in one compiled pass (numba) and
returns the total and the components by name (``r_obs``, ``r_dd`` ...).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from asvdock.sim.phase import REWARD_TERMS, RewardConfig

_OPTIONAL_INPUTS = {
    "zone_gap": "u",
    "f_a": "fa",
    "action_change": "rate",
    "action_range": "rate",
    "v": "brake",
    "psi_tilde_obs": "brake",
    "unsafe": "shield",
    "hull_closing": "brake_hull",
}
"""Inputs read only by one term: input name -> term."""
_PLACEHOLDERS = {
    "zone_gap": np.zeros(0),
    "f_a": np.zeros(0),
    "action_change": np.zeros((0, 5)),
    "action_range": np.zeros(0),
    "v": np.zeros(0),
    "psi_tilde_obs": np.zeros(0),
    "unsafe": np.zeros(0, dtype=bool),
    "hull_closing": np.zeros(0),
}
"""Empty arrays passed for the inputs no term of the phase reads."""


@njit(cache=True)
def gaussian(value: float, scale: float, width: float) -> float:
    """``scale * exp(-value^2 / (2 width^2))``."""
    return scale * np.exp(-(value * value) / (2.0 * width * width))


@njit(cache=True)
def r_obs(contact: bool, d_obs: float, C_obsT: float, C_obs: float, s_obs: float) -> float:
    """Obstacle term (eq. 3.22): C_obsT on contact, else a Gaussian in d_obs [m]."""
    return C_obsT if contact else gaussian(d_obs, C_obs, s_obs)


@njit(cache=True)
def r_dd(contact: bool, d_d: float, psi_tilde: float, C_dd: float, s_dd: float) -> float:
    """Distance term (eq. 3.23b): Gaussian in d_d [m] while facing the target heading (|psi~| < pi/2)."""
    return gaussian(d_d, C_dd, s_dd) if not contact and abs(psi_tilde) < np.pi / 2 else 0.0


@njit(cache=True)
def r_psi(contact: bool, psi_tilde: float, distance_term: float, C_psi: float, s_psi: float, C_dd: float) -> float:
    """Heading term (eq. 3.23c): Gaussian in psi~ [rad], paid only close to the target (r_dd > C_dd/2)."""
    return gaussian(psi_tilde, C_psi, s_psi) if not contact and distance_term > C_dd / 2 else 0.0


@njit(cache=True)
def r_fa(contact: bool, f_a: float, psi_tilde: float, C_fa: float, s_fa: float) -> float:
    """Overlap term (eq. 3.24): Gaussian in 1 - f_a while facing the target heading."""
    return gaussian(1.0 - f_a, C_fa, s_fa) if not contact and abs(psi_tilde) < np.pi / 2 else 0.0


@njit(cache=True)
def r_ddot(d_d_dot: float, psi_tilde: float, C_ddot: float, saturation: float) -> float:
    """Approach term (eq. 3.25): ``-C_ddot d_d_dot`` [d_d_dot in m/s], saturated at C_ddot for fast approach.

    Zero when moving away while facing away from the target heading.
    """
    if d_d_dot < -saturation:
        return C_ddot * saturation
    if d_d_dot > 0 and abs(psi_tilde) > np.pi / 2:
        return 0.0
    return -C_ddot * d_d_dot


@njit(cache=True)
def r_u(
    zone_gap: float, surge: float, speed_limit: float, C_u: float, speed_margin: float, zone_deceleration: float
) -> float:
    """Speed-limit term (eq. 3.26): C_u each step the surge [m/s] exceeds the limit inside S_h.

    ``zone_gap`` [m] is how far the hull is outside S_h (0 inside); with ``speed_margin > 0``
    the term also applies within that distance of the harbour (thesis 5.3); with
    ``zone_deceleration`` a > 0 [m/s^2] (not in the thesis) also outside it wherever slowing down at a
    could no longer bring the surge to the limit by the zone's edge, ``u^2 > limit^2 + 2 a zone_gap``.
    """
    if surge <= speed_limit:
        return 0.0
    if zone_gap <= speed_margin:
        return C_u
    too_fast = surge * surge > speed_limit * speed_limit + 2.0 * zone_deceleration * zone_gap
    return C_u if zone_deceleration > 0.0 and too_fast else 0.0


@njit(cache=True)
def r_rate(change: np.ndarray, action_range: np.ndarray, C_f: float, C_a: float) -> float:
    """Rate penalty (thesis 4.7): sum of C |x_dot| / range over the [f1, f2, f3, a1, a2] changes ``(5,)``."""
    forces = abs(change[0]) / action_range[0] + abs(change[1]) / action_range[1] + abs(change[2]) / action_range[2]
    angles = abs(change[3]) / action_range[3] + abs(change[4]) / action_range[4]
    return C_f * forces + C_a * angles


@njit(cache=True)
def r_brake(d_obs: float, psi_tilde_obs: float, u: float, v: float, C_brake: float, deceleration: float) -> float:
    """Braking term (not in the thesis): C_brake each step the vessel closes on the closest obstacle
    faster than it could stop before it at ``deceleration`` [m/s^2], closing^2 > 2 a d_obs.

    The closing speed [m/s] is the body velocity (u, v) along the direction of the obstacle,
    which lies at -psi~_obs from the bow.
    """
    closing = u * np.cos(psi_tilde_obs) - v * np.sin(psi_tilde_obs)
    return C_brake if closing > 0 and closing * closing > 2.0 * deceleration * d_obs else 0.0


@njit(cache=True)
def r_brake_hull(d_obs: float, hull_closing: float, C_brake: float, deceleration: float) -> float:
    """Hull braking term (not in the thesis): r_brake with the closing speed [m/s] of the safety hull's
    vertex closest to the obstacle, yaw included, so that a stern swinging towards a wall counts."""
    return C_brake if hull_closing > 0 and hull_closing * hull_closing > 2.0 * deceleration * d_obs else 0.0


@njit(cache=True)
def r_shield(unsafe: bool, C_shield: float) -> float:
    """Shield term (not in the thesis): C_shield each step whose action fails the contact shield's check."""
    return C_shield if unsafe else 0.0


@njit(cache=True)
def _components(
    on,
    k,
    land,
    d_obs,
    d_d,
    psi_tilde,
    d_d_dot,
    u,
    zone_gap,
    f_a,
    change,
    action_range,
    v,
    psi_tilde_obs,
    unsafe,
    hull_closing,
    out,
):
    """Fill ``out`` (1 + 10, N): the total, then each term of REWARD_TERMS in that order (0 where off), per vessel."""
    for i in range(land.shape[0]):
        contact = land[i] > 0.5
        distance = r_dd(contact, d_d[i], psi_tilde[i], k[3], k[4])
        terms = (
            r_obs(contact, d_obs[i], k[0], k[1], k[2]) if on[0] else 0.0,
            distance if on[1] else 0.0,
            r_psi(contact, psi_tilde[i], distance, k[5], k[6], k[3]) if on[2] else 0.0,
            r_fa(contact, f_a[i], psi_tilde[i], k[7], k[8]) if on[3] else 0.0,
            r_ddot(d_d_dot[i], psi_tilde[i], k[9], k[10]) if on[4] else 0.0,
            r_u(zone_gap[i], u[i], k[11], k[12], k[13], k[19]) if on[5] else 0.0,
            r_rate(change[i], action_range, k[14], k[15]) if on[6] else 0.0,
            r_brake(d_obs[i], psi_tilde_obs[i], u[i], v[i], k[16], k[17]) if on[7] else 0.0,
            r_shield(unsafe[i], k[18]) if on[8] else 0.0,
            r_brake_hull(d_obs[i], hull_closing[i], k[16], k[17]) if on[9] else 0.0,
        )
        total = 0.0
        for term in range(10):
            out[1 + term, i] = terms[term]
            total += terms[term]
        out[0, i] = total


class PhaseReward:
    """The reward of one phase: ``PhaseReward(w, speed_limit)(q)`` gives the total and the components.

    ``q`` holds float arrays ``l``, ``d_obs``, ``d_d``, ``psi_tilde``, ``d_d_dot``, ``u`` ``(N,)`` and,
    if the phase needs them, ``zone_gap`` (how far the hull is outside the harbour [m], 0 inside),
    ``f_a``, ``action_change`` (of the physical actions, ``(N, 5)``), ``action_range`` ``(5,)``, the
    sway ``v`` [m/s], ``psi_tilde_obs`` [rad], ``unsafe`` (bool: the step's action failed the contact
    shield's check) and ``hull_closing`` [m/s] (``Measurements.hull_closing``).
    One compiled pass over the vessels evaluates every term; ``speed_limit`` is in m/s (r_u acts above it
    less the phase's ``speed_limit_margin``).
    """

    def __init__(self, w: RewardConfig, speed_limit: float) -> None:
        self.on = np.array([term in w.terms for term in REWARD_TERMS])
        self.rows = tuple((f"r_{term}", 1 + i) for i, term in enumerate(REWARD_TERMS) if term in w.terms)
        """(name, row of the kernel's output) of each component of the phase."""
        self.weights = np.array(
            [
                *(w.C_obsT, w.C_obs, w.s_obs, w.C_dd, w.s_dd, w.C_psi, w.s_psi, w.C_fa, w.s_fa, w.C_ddot),
                *(w.ddot_saturation, float(speed_limit) - w.speed_limit_margin, w.C_u, w.speed_margin, w.C_f, w.C_a),
                *(w.C_brake, w.brake_deceleration, w.C_shield, w.zone_deceleration),
            ]
        )
        """The weights in the order :func:`_components` reads them."""
        self.placeholders = tuple(
            None if term in w.terms else _PLACEHOLDERS[name] for name, term in _OPTIONAL_INPUTS.items()
        )
        """Per optional input (order of ``_OPTIONAL_INPUTS``): None if a term reads it, else the array passed
        instead."""

    def __call__(self, q: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The total reward ``(N,)`` and the components by name (``r_obs`` ...) for quantities ``q``."""
        optional = (q.get(name) for name in _OPTIONAL_INPUTS)
        return self.evaluate(q["l"], q["d_obs"], q["d_d"], q["psi_tilde"], q["d_d_dot"], q["u"], *optional)

    def evaluate(
        self,
        land: np.ndarray,
        d_obs: np.ndarray,
        d_d: np.ndarray,
        psi_tilde: np.ndarray,
        d_d_dot: np.ndarray,
        u: np.ndarray,
        zone_gap: np.ndarray | None = None,
        f_a: np.ndarray | None = None,
        action_change: np.ndarray | None = None,
        action_range: np.ndarray | None = None,
        v: np.ndarray | None = None,
        psi_tilde_obs: np.ndarray | None = None,
        unsafe: np.ndarray | None = None,
        hull_closing: np.ndarray | None = None,
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """:meth:`__call__` with the quantities as arguments (``land`` is l); inputs no term reads may be None."""
        values = np.empty((1 + len(REWARD_TERMS), len(land)))
        optional = (zone_gap, f_a, action_change, action_range, v, psi_tilde_obs, unsafe, hull_closing)
        placeholders = self.placeholders
        _components(
            self.on,
            self.weights,
            land,
            d_obs,
            d_d,
            psi_tilde,
            d_d_dot,
            u,
            *[
                value if placeholder is None else placeholder
                for value, placeholder in zip(optional, placeholders, strict=True)
            ],
            values,
        )
        return values[0], {name: values[row] for name, row in self.rows}


def reward_components(w: RewardConfig, q: dict[str, np.ndarray], speed_limit: float) -> dict[str, np.ndarray]:
    """The phase's reward components by name (``r_<term>``); see :class:`PhaseReward`."""
    return PhaseReward(w, speed_limit)(q)[1]
