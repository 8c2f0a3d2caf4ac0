"""``DockingVectorEnv``: N vessels stepped as one batch, a natively vectorised ``gymnasium.vector.VectorEnv``.

Vessel ``i`` behaves exactly as a :class:`~asvdock.envs.DockingEnv` given the same
start state and actions. Episodes reset in the same step they end
(``AutoresetMode.SAME_STEP``): the returned observation is the new episode's
first, and ``infos["final_obs"]`` / ``infos["final_info"]`` (masked by
``infos["_final_obs"]``) hold the last of the old one. ``infos`` is a dict of
``(N, ...)`` arrays with the keys of ``DockingEnv``'s info.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from asvdock.envs.common import action_space, build_simulator, observation_space, reset_options
from asvdock.model.disturbances import Disturbances
from asvdock.model.harbour import Harbour
from asvdock.model.sensing import Sensing
from asvdock.model.vessel import VesselParams
from asvdock.model.vessel_file import Uncertainty
from asvdock.sim.phase import Phase


class DockingVectorEnv(VectorEnv):
    """N independent docking episodes of one phase, stepped together."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        phase: str | Path | Phase = "LP4",
        harbour: str | Path | Harbour | list | None = None,
        current: tuple[float, float] | None = None,
        vessel: str | Path | VesselParams | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        disturbances: Disturbances | dict | None = None,
        sensing: Sensing | dict | None = None,
        model_error: float | dict | Uncertainty | None = None,
    ) -> None:
        self.simulator = build_simulator(phase, num_envs, harbour, current, vessel, disturbances, sensing, model_error)
        self.phase = self.simulator.phase
        self.num_envs = num_envs
        self.max_episode_steps = self.phase.episode_steps if max_episode_steps is None else int(max_episode_steps)
        if self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be at least 1, got {max_episode_steps}")
        self.single_observation_space = observation_space(self.phase.observation_names)
        self.single_action_space = action_space(self.phase)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = render_mode
        self._renderer = None
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        obs = self.simulator.reset(self._rng, **reset_options(options, self.num_envs))
        sim = self.simulator
        m = sim.measurements
        info = {
            "eta": sim.eta.copy(),
            "nu": m.nu.copy(),
            "d_d": m.d_d.copy(),
            "psi_tilde": m.psi_tilde.copy(),
            "l": m.l.copy(),
            "h": m.h.copy(),
            "target": sim.target.copy(),
        }
        return obs.astype(np.float32), info

    def step(self, actions):
        obs, reward, terminated, elapsed, info = self.simulator.step(np.asarray(actions, dtype=float))
        truncated = (elapsed >= self.max_episode_steps) & ~terminated
        done = terminated | truncated
        if np.any(done):
            ended = np.flatnonzero(done)
            info["final_obs"] = obs.astype(np.float32)
            info["_final_obs"] = done
            info["final_info"] = {
                key: np.array(value, copy=True) for key, value in info.items() if key[0] != "_" and key != "final_obs"
            }
            info["_final_info"] = done
            obs = obs.copy()
            obs[ended] = self.simulator.reset(self._rng, indices=ended)
        return obs.astype(np.float32), reward, terminated, truncated, info

    def render(self):
        """The first vessel's scene in its episode's harbour as an RGB array (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from asvdock.envs.render import FirstVesselRenderer

            self._renderer = FirstVesselRenderer()
        return self._renderer.draw(self.simulator, None)

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
