"""The thesis's readings of SHAP values (3.5.1, 4.2.4, 4.5.3, 4.6.3, appendix D).

* general contribution: mean |phi| of every state to every action over the test states (figs 4.19, 4.33, 4.41);
* relative contribution ``rc = |phi_j| / sum_i |phi_i|`` per action and instant (eq. 3.39, figs 4.35, 4.42);
* fidelity: RMSE per action between the explanation model ``phi_0 + sum_j phi_j`` and the policy (appendix D);
* side comparison: how two agents spread the contribution of each state over the port and starboard
  actuators (4.2.4: the agent trained with the quay on one side only leant on one azimuth for d_obs).
"""

from __future__ import annotations

import numpy as np

from asvdock.explain.shapley import Explanation
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.sim.phase import Phase
from asvdock.sim.simulator import phase_scene

SIDE_PAIRS = (("f1", "f2"), ("a1", "a2"))
"""The two azimuths' forces and angles; in the thesis vessel azimuth 1 sits at y_b = +7 m, azimuth 2 at -7 m."""


def general_contribution(explanation: Explanation) -> np.ndarray:
    """Mean absolute SHAP value ``(d, k)`` of each state to each output, in the output's units."""
    return np.abs(explanation.values).mean(axis=0)


def relative_contribution(values: np.ndarray) -> np.ndarray:
    """Eq. 3.39: ``|phi_j| / sum_i |phi_i|`` over the states (axis 1 of ``(n, d, k)``); 0 where all phi are 0."""
    magnitude = np.abs(values)
    total = magnitude.sum(axis=1, keepdims=True)
    return np.divide(magnitude, total, out=np.zeros_like(magnitude), where=total > 0)


def share_per_output(table: np.ndarray) -> np.ndarray:
    """A ``(d, k)`` contribution table normalised per output (column sums 1): comparable across units."""
    total = table.sum(axis=0, keepdims=True)
    return np.divide(table, total, out=np.zeros_like(table), where=total > 0)


def fidelity(explanation: Explanation, policy_outputs: np.ndarray | None = None) -> dict[str, dict[str, float]]:
    """RMSE and largest error per output of ``phi_0 + sum phi`` against the policy (appendix D).

    ``policy_outputs`` default to the explanation's own ``outputs``.
    """
    target = explanation.outputs if policy_outputs is None else np.asarray(policy_outputs, float)
    error = explanation.reconstruction - target
    result = {}
    for a, name in enumerate(explanation.output_names):
        result[name] = {
            "rmse": float(np.sqrt(np.mean(error[:, a] ** 2))),
            "max_abs_error": float(np.max(np.abs(error[:, a]))),
            "unit": explanation.output_units[a],
        }
    return result


def quay_side(phase: Phase, targets: np.ndarray, vessel: VesselParams | None = None) -> np.ndarray:
    """``"port"`` or ``"starboard"``: on which side of a vessel lying at each target pose the closest obstacle is.

    The bearing ``psi~_obs = psi - atan2(...)`` is positive for an obstacle to port (heading north, the
    obstacle west: bearing -pi/2).
    """
    targets = np.asarray(targets, dtype=float).reshape(-1, 3)
    measured = phase_scene(vessel or load_vessel(), phase).measure(targets, np.zeros_like(targets), targets)
    return np.where(measured.psi_tilde_obs > 0, "port", "starboard")


def side_asymmetry(table: np.ndarray, output_names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Per state ``(d,)``: share(azimuth 1) - share(azimuth 2) for the forces and the angles (:data:`SIDE_PAIRS`).

    Shares are per-output normalised general contributions (:func:`share_per_output`). A policy that
    treats both sides alike has small differences; 4.2.4's one-sided agent put d_obs on one azimuth.
    """
    share = share_per_output(table)
    result = {}
    for one, two in SIDE_PAIRS:
        if one in output_names and two in output_names:
            result[f"{one}-{two}"] = share[:, output_names.index(one)] - share[:, output_names.index(two)]
    return result
