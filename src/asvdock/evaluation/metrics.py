"""Per-episode metrics of a recorded episode and their summary over many episodes.

:class:`Trajectory` is one recorded episode; :func:`episode_metrics` turns it into numbers and is a pure
function, so hand-built trajectories can be checked. :func:`summarise` aggregates episodes (success rate
with a 95 % Wilson interval, medians and 95th percentiles).

Metrics per episode (issue 4; thesis tables 4.1-4.8 for min/mean |d_d|, |psi~| and the
actuator rates of table 4.8):

===========================  =========================================================================
``success``                  no contact, no speed-limit violation, final position error <= 1.0 m and
                             final heading error <= 0.05 rad (position only for position-only phases)
``contact``                  ``l = 1`` at some step (the safety hull left the docking area)
``fender_touch_s``           seconds the safety hull rested on the quay's fenders, a contact that is not
                             one (phases with ``fender_speed``; 0 without)
``contact_speed_m_s``        speed over ground sqrt(u^2 + v^2) at the first contact (NaN without one)
``speed_violation_s``        seconds with surge u > the harbour's limit while h = 1
``final_position_error_m``   mean d_d over the last 100 s
``final_heading_error_rad``  mean |psi~| over the last 100 s
``time_to_berth_s``          first time with d_d <= 1 m and |psi~| <= 0.05 rad (NaN if never)
``min_d_d_m`` ...            min and mean of d_d [m] and |psi~| [rad] over the episode
``mean_f_rate``              mean over steps and controlled thrusters of |Δf_i| / range(f_i) (table 4.8)
``mean_alpha_rate``          the same for the azimuth angles, |Δα_j| / range(α_j)
``thrust_energy_kNs``        sum over steps of (|f1| + |f2| + |f3|) h  [kN s]
``return``                   sum of rewards
``min_clearance_m``          minimum d_obs, the distance from the safety hull to land
===========================  =========================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import binomtest

from asvdock.model.geometry import wrap_angle
from asvdock.model.vessel import ACTION_NAMES

THESIS_ACTION_RANGE = np.array([170.0, 170.0, 100.0, math.pi, math.pi])
"""Ranges of [f1, f2, f3] [kN] and [a1, a2] [rad] of the thesis vessel (spec section 2)."""


@dataclass(frozen=True)
class SuccessCriteria:
    """When an episode counts as a success (issue 4); every threshold is an option."""

    position_tolerance: float = 1.0
    """Largest final position error [m]."""
    heading_tolerance: float = 0.05
    """Largest final heading error [rad] (ignored for position-only phases)."""
    max_violation_s: float = 0.0
    """Largest time above the speed limit inside the harbour [s]."""
    final_window_s: float = 100.0
    """The final errors are means over this last part of the episode [s]."""


@dataclass
class Trajectory:
    """One recorded episode of T steps of h seconds.

    State-like arrays have T + 1 rows (row 0 is the start, row k the state after step k);
    action-like arrays have T rows (row k - 1 is the action of step k).
    """

    eta: np.ndarray
    """(T+1, 3): pose [m, m, rad] in NED."""
    nu: np.ndarray
    """(T+1, 3): body velocity over ground [m/s, m/s, rad/s]."""
    target: np.ndarray
    """(3,): target pose [m, m, rad]."""
    action: np.ndarray
    """(T, 5): applied physical action [f1, f2, f3 kN, a1, a2 rad]."""
    reward: np.ndarray
    """(T,): reward of each step."""
    l: np.ndarray  # noqa: E741 - the thesis's name
    """(T+1,): 1 where the safety hull is outside the docking area (contact)."""
    h: np.ndarray
    """(T+1,): 1 where the safety hull is inside the harbour (speed limit applies)."""
    d_obs: np.ndarray
    """(T+1,): distance from the safety hull to the closest obstacle [m] (eq. 3.17)."""
    fender: np.ndarray | None = None
    """(T+1,): 1 where the safety hull rests on the quay's fenders (``Phase.fender_speed``); None: no fenders."""
    components: dict[str, np.ndarray] = field(default_factory=dict)
    """Reward components (``r_obs`` ...) ``(T,)`` by name."""
    start: np.ndarray | None = None
    """(6,): start state [x, y, psi, u, v, r] with the velocity relative to the water."""
    time_step: float = 1.0
    """h [s]."""
    speed_limit: float = 2.5
    """Surge limit inside the harbour [m/s]."""
    controlled: tuple[str, ...] = ACTION_NAMES
    """Names of the actions the controller sets (the others stay 0)."""
    action_range: np.ndarray = field(default_factory=lambda: THESIS_ACTION_RANGE.copy())
    """(5,): range (high - low) of each physical action [kN, rad]."""
    position_only: bool = False
    """True if only the position is the objective (LP3)."""
    current: tuple[float, float] = (0.0, 0.0)
    """Ocean current (speed [m/s], direction [rad])."""
    phase: str = ""

    @property
    def steps(self) -> int:
        """T, the number of steps."""
        return len(self.action)

    @property
    def times(self) -> np.ndarray:
        """(T+1,): time of each state row [s]."""
        return np.arange(self.steps + 1) * self.time_step

    @property
    def d_d(self) -> np.ndarray:
        """(T+1,): distance to the target position [m]."""
        return np.hypot(self.target[0] - self.eta[:, 0], self.target[1] - self.eta[:, 1])

    @property
    def psi_tilde(self) -> np.ndarray:
        """(T+1,): heading error psi - psi_d wrapped to (-pi, pi] [rad]."""
        return wrap_angle(self.eta[:, 2] - self.target[2])

    @property
    def body_error(self) -> np.ndarray:
        """(T+1, 2): target position in the body frame, (x~, y~) [m] (spec section 4)."""
        dx, dy = self.target[0] - self.eta[:, 0], self.target[1] - self.eta[:, 1]
        cos, sin = np.cos(self.eta[:, 2]), np.sin(self.eta[:, 2])
        return np.stack([cos * dx + sin * dy, cos * dy - sin * dx], axis=1)


def episode_metrics(trajectory: Trajectory, criteria: SuccessCriteria | None = None) -> dict[str, Any]:
    """The metrics of one episode (see the module docstring); NaN where a metric does not apply."""
    c = criteria or SuccessCriteria()
    tr, dt = trajectory, trajectory.time_step
    d_d, psi_abs = tr.d_d, np.abs(tr.psi_tilde)
    contact_rows = np.flatnonzero(tr.l[1:] > 0.5) + 1
    contact = len(contact_rows) > 0
    contact_speed = float(np.hypot(*tr.nu[contact_rows[0], :2])) if contact else math.nan
    violating = (tr.h[1:] > 0.5) & (tr.nu[1:, 0] > tr.speed_limit)
    violation_s = float(violating.sum() * dt)
    fender_s = float(tr.fender[1:].sum() * dt) if tr.fender is not None else 0.0
    final = tr.times > tr.times[-1] - c.final_window_s + 1e-9 * dt  # the last window_s / h states
    final_position = float(d_d[final].mean())
    final_heading = float(psi_abs[final].mean())
    berthed = d_d <= c.position_tolerance
    if not tr.position_only:
        berthed &= psi_abs <= c.heading_tolerance
    berth_rows = np.flatnonzero(berthed)
    f_rate, alpha_rate = actuator_rates(tr)
    success = (
        not contact
        and violation_s <= c.max_violation_s
        and final_position <= c.position_tolerance
        and (tr.position_only or final_heading <= c.heading_tolerance)
    )
    start = tr.start if tr.start is not None else np.concatenate([tr.eta[0], tr.nu[0]])
    record: dict[str, Any] = {"phase": tr.phase, "steps": tr.steps, "duration_s": tr.steps * dt}
    record |= {
        f"start_{name}": float(value) for name, value in zip(("x", "y", "psi", "u", "v", "r"), start, strict=True)
    }
    record |= {f"target_{name}": float(value) for name, value in zip(("x", "y", "psi"), tr.target, strict=True)}
    record |= {
        "current_speed_m_s": float(tr.current[0]),
        "current_direction_rad": float(tr.current[1]),
        "success": bool(success),
        "contact": bool(contact),
        "contact_time_s": float(contact_rows[0] * dt) if contact else math.nan,
        "contact_speed_m_s": contact_speed,
        "fender_touch_s": fender_s,
        "speed_violation_s": violation_s,
        "final_position_error_m": final_position,
        "final_heading_error_rad": final_heading,
        "time_to_berth_s": float(berth_rows[0] * dt) if len(berth_rows) else math.nan,
        "min_d_d_m": float(d_d.min()),
        "mean_d_d_m": float(d_d.mean()),
        "min_abs_psi_tilde_rad": float(psi_abs.min()),
        "mean_abs_psi_tilde_rad": float(psi_abs.mean()),
        "mean_f_rate": f_rate,
        "mean_alpha_rate": alpha_rate,
        "thrust_energy_kNs": float(np.abs(tr.action[:, :3]).sum() * dt),
        "return": float(tr.reward.sum()),
        "min_clearance_m": float(tr.d_obs.min()),
        "final_x_m": float(tr.eta[-1, 0]),
        "final_y_m": float(tr.eta[-1, 1]),
        "final_psi_rad": float(tr.eta[-1, 2]),
    }
    return record


def actuator_rates(trajectory: Trajectory) -> tuple[float, float]:
    """Mean |Δf| / f_range and |Δα| / α_range over steps and controlled actuators (thesis table 4.8).

    Δ is the change between consecutive steps' actions; 0 for an episode of one step.
    """
    if trajectory.steps < 2:
        return 0.0, 0.0
    relative = np.abs(np.diff(trajectory.action, axis=0)) / trajectory.action_range
    forces = [ACTION_NAMES.index(n) for n in trajectory.controlled if n.startswith("f")]
    angles = [ACTION_NAMES.index(n) for n in trajectory.controlled if n.startswith("a")]
    f_rate = float(relative[:, forces].mean()) if forces else 0.0
    alpha_rate = float(relative[:, angles].mean()) if angles else 0.0
    return f_rate, alpha_rate


SUMMARY_METRICS = (
    "final_position_error_m",
    "final_heading_error_rad",
    "time_to_berth_s",
    "speed_violation_s",
    "min_d_d_m",
    "mean_d_d_m",
    "min_abs_psi_tilde_rad",
    "mean_abs_psi_tilde_rad",
    "mean_f_rate",
    "mean_alpha_rate",
    "thrust_energy_kNs",
    "return",
    "min_clearance_m",
    "contact_speed_m_s",
)
"""Metrics summarised by median and 95th percentile (over the episodes where they are defined)."""


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (scipy's ``binomtest``)."""
    if trials == 0:
        return math.nan, math.nan
    interval = binomtest(successes, trials).proportion_ci(confidence_level=confidence, method="wilson")
    return float(interval.low), float(interval.high)


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate with its 95 % Wilson interval, rates of contact and violation, medians and p95s."""
    n = len(records)
    successes = sum(bool(r["success"]) for r in records)
    contacts = sum(bool(r["contact"]) for r in records)
    violations = sum(r["speed_violation_s"] > 0 for r in records)
    fender_touches = sum(r.get("fender_touch_s", 0.0) > 0 for r in records)
    berthed = sum(not math.isnan(r["time_to_berth_s"]) for r in records)
    summary: dict[str, Any] = {
        "episodes": n,
        "successes": successes,
        "success_rate": successes / n if n else math.nan,
        "success_ci95": list(wilson_interval(successes, n)),
        "contact_rate": contacts / n if n else math.nan,
        "violation_rate": violations / n if n else math.nan,
        "fender_touch_rate": fender_touches / n if n else math.nan,
        "berthed_rate": berthed / n if n else math.nan,
    }
    if records and "shield_steps" in records[0]:
        summary["shielded_rate"] = sum(r["shield_steps"] > 0 for r in records) / n
    for name in SUMMARY_METRICS:
        values = np.array([r[name] for r in records], dtype=float)
        values = values[np.isfinite(values)]
        summary[name] = {
            "median": float(np.median(values)) if len(values) else math.nan,
            "p95": float(np.percentile(values, 95)) if len(values) else math.nan,
            "mean": float(values.mean()) if len(values) else math.nan,
            "defined": len(values),
        }
    return summary
