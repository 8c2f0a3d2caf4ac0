"""Reward components of the learning phases (docking-model.md section 6, thesis eqs. 3.22-3.27).

Each component is a function of batched quantities ``(N,)``; :func:`reward_components`
evaluates those a phase uses and returns them by name (``r_obs``, ``r_dd`` ...).
"""

from __future__ import annotations

import numpy as np

from asvdock.phases import RewardConfig


def gaussian(value: np.ndarray, scale: float, width: float) -> np.ndarray:
    """``scale * exp(-value^2 / (2 width^2))``."""
    return scale * np.exp(-np.square(value) / (2.0 * width * width))


def r_obs(w: RewardConfig, contact: np.ndarray, d_obs: np.ndarray) -> np.ndarray:
    """Obstacle term (eq. 3.22): C_obsT on contact, else a Gaussian in d_obs [m]."""
    return np.where(contact, w.C_obsT, gaussian(d_obs, w.C_obs, w.s_obs))


def r_dd(w: RewardConfig, contact: np.ndarray, d_d: np.ndarray, psi_tilde: np.ndarray) -> np.ndarray:
    """Distance term (eq. 3.23b): Gaussian in d_d [m] while facing the target heading (|psi~| < pi/2)."""
    return np.where(~contact & (np.abs(psi_tilde) < np.pi / 2), gaussian(d_d, w.C_dd, w.s_dd), 0.0)


def r_psi(w: RewardConfig, contact: np.ndarray, psi_tilde: np.ndarray, distance_term: np.ndarray) -> np.ndarray:
    """Heading term (eq. 3.23c): Gaussian in psi~ [rad], paid only close to the target (r_dd > C_dd/2)."""
    return np.where(~contact & (distance_term > w.C_dd / 2), gaussian(psi_tilde, w.C_psi, w.s_psi), 0.0)


def r_fa(w: RewardConfig, contact: np.ndarray, f_a: np.ndarray, psi_tilde: np.ndarray) -> np.ndarray:
    """Overlap term (eq. 3.24): Gaussian in 1 - f_a while facing the target heading."""
    return np.where(~contact & (np.abs(psi_tilde) < np.pi / 2), gaussian(1.0 - f_a, w.C_fa, w.s_fa), 0.0)


def r_ddot(w: RewardConfig, d_d_dot: np.ndarray, psi_tilde: np.ndarray) -> np.ndarray:
    """Approach term (eq. 3.25): ``-C_ddot d_d_dot`` [d_d_dot in m/s], saturated at C_ddot for fast approach.

    Zero when moving away while facing away from the target heading.
    """
    linear = np.where((d_d_dot > 0) & (np.abs(psi_tilde) > np.pi / 2), 0.0, -w.C_ddot * d_d_dot)
    return np.where(d_d_dot < -w.ddot_saturation, w.C_ddot * w.ddot_saturation, linear)


def r_u(w: RewardConfig, zone_gap: np.ndarray, surge: np.ndarray, speed_limit: float) -> np.ndarray:
    """Speed-limit term (eq. 3.26): C_u each step the surge [m/s] exceeds the limit inside S_h.

    ``zone_gap`` [m] is how far the hull is outside S_h (0 inside); with ``w.speed_margin > 0``
    the term also applies within that distance of the harbour (thesis 5.3).
    """
    return np.where((zone_gap <= w.speed_margin) & (surge > speed_limit), w.C_u, 0.0)


def r_rate(w: RewardConfig, action_change: np.ndarray, action_range: np.ndarray) -> np.ndarray:
    """Rate penalty (thesis 4.7): sum of C |x_dot| / range over [f1, f2, f3, a1, a2] changes ``(N, 5)``."""
    relative = np.abs(action_change) / action_range
    return w.C_f * relative[:, :3].sum(axis=1) + w.C_a * relative[:, 3:].sum(axis=1)


def reward_components(w: RewardConfig, q: dict[str, np.ndarray], speed_limit: float) -> dict[str, np.ndarray]:
    """The phase's reward components by name (``r_<term>``), from observed quantities ``q``.

    ``q`` holds ``l``, ``d_obs``, ``d_d``, ``psi_tilde``, ``d_d_dot``, ``u``, ``zone_gap`` (how far
    the hull is outside the harbour [m], 0 inside) and, if the phase needs them, ``f_a``,
    ``action_change`` and ``action_range``.
    """
    contact = q["l"] > 0.5
    parts: dict[str, np.ndarray] = {}
    if "obs" in w.terms:
        parts["r_obs"] = r_obs(w, contact, q["d_obs"])
    distance = r_dd(w, contact, q["d_d"], q["psi_tilde"])
    if "dd" in w.terms:
        parts["r_dd"] = distance
    if "psi" in w.terms:
        parts["r_psi"] = r_psi(w, contact, q["psi_tilde"], distance)
    if "fa" in w.terms:
        parts["r_fa"] = r_fa(w, contact, q["f_a"], q["psi_tilde"])
    if "ddot" in w.terms:
        parts["r_ddot"] = r_ddot(w, q["d_d_dot"], q["psi_tilde"])
    if "u" in w.terms:
        parts["r_u"] = r_u(w, q["zone_gap"], q["u"], speed_limit)
    if "rate" in w.terms:
        parts["r_rate"] = r_rate(w, q["action_change"], q["action_range"])
    return parts
