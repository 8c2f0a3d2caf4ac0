"""``DockingEnv``: one vessel docking in a harbour, a ``gymnasium.Env`` over the batched core with N = 1.

## Observation
The raw quantities of the phase's state vector (docs/model.md section 4), float32:

| index | SV1 name | unit | meaning |
|---|---|---|---|
| 0, 1 | x~, y~ | m | target position in the body frame |
| 2 | psi~ | rad | heading error psi - psi_d, wrapped |
| 3-5 | u, v, r | m/s, m/s, rad/s | body velocity over ground |
| 6 | l | - | 1 if the safety hull touches land |
| 7 | d_obs | m | distance from the hull to the closest obstacle |
| 8 | psi~_obs | rad | bearing of the closest obstacle relative to the heading |

SV2 (LP1-a, LP2-a) appends f_a and f_a_dot [1/s]; SV3 (LP5) appends h; SV4
(LP4-extended) appends the last applied action and its change, each normalised
to [-1, 1] in the order f1, f2, f3, a1, a2. Normalisation belongs to the agent.

## Action
``[f1, f2, f3, a1, a2]`` (LP3: ``[f1, f2, a1, a2]``) in [-1, 1], mapped affinely to
f1, f2 in [-70, 100] kN, f3 in [-50, 50] kN, a1, a2 in [-90, 90] deg; values outside
[-1, 1] are saturated, NaN or infinity raises ``ValueError``.

## Reward and episode end
The phase's reward terms (spec section 6). The episode terminates on contact
(l = 1; with ``Phase.fender_speed`` a slow touch of the quay is not one) and is truncated
after the phase's episode length (1200 steps of 1 s),
set by ``gymnasium.make(..., max_episode_steps=N)``.

## Info
Every reward component (``r_obs``, ``r_dd`` ...), ``d_d``, ``d_d_dot``, ``psi_tilde``,
``l``, ``h``, ``d_obs`` (and ``f_a`` where computed), the true pose ``eta`` [m, m, rad],
body velocity over ground ``nu`` and the applied physical action ``action`` [kN, kN, kN, rad, rad]
(as commanded; with model error the plant may deliver less force, later: docs/model.md "Model error").

## Model error
``vessel=`` (a vessel file, whose ``[uncertainty]`` table the plant draws from per episode) and
``model_error=`` (a fraction f: mass, damping and force limits each by U[1 - f, 1 + f]; or a mapping of
``[uncertainty]`` keys) make the simulated vessel differ from the nominal model the action map uses.

## Sensing
``gymnasium.make(..., sensing={"gnss_sigma_m": 0.5, "heading_sigma_deg": 0.5})`` (keys of
:class:`asvdock.model.sensing.Sensing`, or a phase's ``[sensing]`` table) puts noisy GNSS and heading
sensors and a passive observer in the loop: the observation is then computed from the estimated pose and
velocity, while the reward, the episode's end and ``info``'s ``eta`` and ``nu`` stay the truth's; ``info``
adds ``estimate_eta``, ``estimate_nu``, ``estimate_error_m`` [m], ``estimate_heading_error`` [rad] and
``gnss_dropout``. The reward uses the true state (it is a training signal; the agent never sees it).

## Version history
- v0: the thesis model as restored in docs/model.md.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from asvdock.envs.common import action_space, build_simulator, observation_space, reset_options
from asvdock.model.disturbances import Disturbances
from asvdock.model.harbour import Harbour
from asvdock.model.sensing import Sensing
from asvdock.model.vessel import VesselParams
from asvdock.model.vessel_file import Uncertainty
from asvdock.sim.phase import Phase


class DockingEnv(gym.Env):
    """A single vessel in one learning phase (see the module docstring for spaces and rewards)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        phase: str | Path | Phase = "LP4",
        harbour: str | Path | Harbour | None = None,
        current: tuple[float, float] | None = None,
        vessel: str | Path | VesselParams | None = None,
        render_mode: str | None = None,
        disturbances: Disturbances | dict | None = None,
        sensing: Sensing | dict | None = None,
        model_error: float | dict | Uncertainty | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None")
        self.simulator = build_simulator(phase, 1, harbour, current, vessel, disturbances, sensing, model_error)
        self.phase = self.simulator.phase
        self.observation_space = observation_space(self.phase.observation_names)
        self.action_space = action_space(self.phase)
        self._action_shape = self.action_space.shape
        self.render_mode = render_mode
        self._renderer = None
        self._last_action: np.ndarray | None = None
        """The physical action of the last step, drawn by ``render``."""
        self._started = False
        """False until the first ``reset``: a step before it would move a vessel that was never placed."""

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs = self.simulator.reset(self.np_random, **reset_options(options, 1))
        self._last_action, self._started = None, True
        return obs[0].astype(np.float32), self._state_info()

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step(): the vessel has no start yet")
        action = np.asarray(action, dtype=float)
        if action.shape != self._action_shape:
            raise ValueError(f"action must have shape {self._action_shape}, got {action.shape}")
        obs, reward, terminated, _, info = self.simulator.step(action[None])
        info = {key: value[0] for key, value in info.items()}
        self._last_action = info["action"]
        return obs[0].astype(np.float32), float(reward[0]), bool(terminated[0]), False, info

    def _state_info(self) -> dict:
        sim = self.simulator
        m = sim.measurements
        return {
            "eta": sim.eta[0].copy(),
            "nu": m.nu[0].copy(),
            "d_d": m.d_d[0],
            "psi_tilde": m.psi_tilde[0],
            "l": m.l[0],
            "h": m.h[0],
            "target": sim.target[0].copy(),
        }

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from asvdock.envs.render import FirstVesselRenderer

            self._renderer = FirstVesselRenderer()
        return self._renderer.draw(self.simulator, self._last_action)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
