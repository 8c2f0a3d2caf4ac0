"""Steady-state error compensation (docs/model.md section 8, thesis 3.3.6, table 3.6), for evaluation.

An integrator on the position error shifts the target the agent sees, so that a
constant disturbance (a current) that leaves a steady offset is compensated:
``e_ss <- clip(e_ss + k_i h e, -lim, lim)``, then ``x~ += e_ss_x`` and ``y~ += e_ss_y``.

Two settings are named in :data:`SSE_MODES`: ``thesis`` (table 3.6: tiny gains, the
integrator always runs) and ``gated`` (an asvdock variant: the integrator runs only
while the vessel is within ``active_radius`` of the target, so it does not wind up
during a long approach, and it can then afford gains 50 times larger; see experiments/history/results-2026-12-20.md).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from asvdock.model.scene import near_fields

THESIS_GAINS = (1e-4, 1e-5)
"""k_i for (x~, y~) [1/s] (table 3.6)."""
THESIS_LIMITS = (10.0, 50.0)
"""Saturation of e_ss for (x~, y~) [m] (table 3.6)."""

SSE_MODES: dict[str, dict] = {
    "thesis": {"gains": THESIS_GAINS, "limits": THESIS_LIMITS, "active_radius": None},
    "gated": {"gains": (5e-3, 5e-3), "limits": (5.0, 5.0), "active_radius": 5.0},
}
"""Named settings of :class:`SteadyStateCompensator` (gains [1/s], limits [m], active radius [m])."""


class SteadyStateCompensator:
    """Batched integrator over N observation rows; columns 0 and 1 are x~ and y~ [m].

    With ``near_field_column`` (``Phase.near_field_column``) that column and the next are x_near,
    y_near, recomputed from the compensated x~, y~.
    """

    def __init__(
        self,
        num_envs: int,
        gains: tuple[float, float] = THESIS_GAINS,
        limits: tuple[float, float] = THESIS_LIMITS,
        time_step: float = 1.0,
        active_radius: float | None = None,
        near_field_column: int | None = None,
    ) -> None:
        self.near_field_column = near_field_column
        self.active_radius = active_radius
        """Integrate only while sqrt(x~^2 + y~^2) is below this [m]; None: always (the thesis)."""
        self.gains = np.asarray(gains, dtype=float)
        self.limits = np.asarray(limits, dtype=float)
        self.time_step = time_step
        self.error = np.zeros((num_envs, 2))

    def reset(self, indices: np.ndarray | None = None) -> None:
        """Zero the integrator of the given rows (default: all)."""
        if indices is None:
            self.error[:] = 0.0
        else:
            self.error[indices] = 0.0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Integrate the raw errors of ``obs`` ``(N, d)`` and return the compensated copy."""
        integrated = np.clip(self.error + self.gains * self.time_step * obs[:, :2], -self.limits, self.limits)
        if self.active_radius is None:
            self.error = integrated
        else:
            near = np.hypot(obs[:, 0], obs[:, 1]) < self.active_radius
            self.error = np.where(near[:, None], integrated, self.error)
        compensated = np.array(obs, copy=True)
        compensated[:, :2] += self.error
        column = self.near_field_column
        if column is not None:
            compensated[:, column : column + 2] = near_fields(compensated[:, 0], compensated[:, 1]).T
        return compensated


def compensator(
    mode: str, num_envs: int, time_step: float = 1.0, near_field_column: int | None = None
) -> SteadyStateCompensator:
    """A compensator with one of the :data:`SSE_MODES` settings."""
    if mode not in SSE_MODES:
        raise ValueError(f"unknown steady-state compensation '{mode}': use one of {', '.join(SSE_MODES)}")
    return SteadyStateCompensator(num_envs, time_step=time_step, near_field_column=near_field_column, **SSE_MODES[mode])


class SteadyStateCompensation(gym.ObservationWrapper):
    """:class:`SteadyStateCompensator` around a single :class:`~asvdock.envs.DockingEnv`."""

    def __init__(self, env: gym.Env, gains=THESIS_GAINS, limits=THESIS_LIMITS) -> None:
        super().__init__(env)
        simulator = env.unwrapped.simulator
        self.compensator = SteadyStateCompensator(
            1, gains, limits, simulator.vessel.time_step, near_field_column=simulator.phase.near_field_column
        )

    def reset(self, **kwargs):
        self.compensator.reset()
        obs, info = self.env.reset(**kwargs)
        return self.observation(obs), info

    def observation(self, observation):
        return self.compensator(observation[None])[0].astype(observation.dtype)
