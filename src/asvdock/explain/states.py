"""Background and test states for SHAP, and the docking episode that is explained.

Thesis 3.5.1 / table 3.7 (spec section 7): 2000 states drawn from the phase's
start set (LP2, LP4, LP5: position, heading and surge as the training starts;
starts in contact are redrawn) with sway ``v`` in (-0.05, 0.05) m/s and yaw
rate ``r`` in (-0.005, 0.005) rad/s added; 80 % are the background, 20 % the
test states (400). Chapter 5 of the thesis suggests background states from
the agent's own docking episodes instead: ``source="rollout"``. A large
background can be summarised with k-means (shap.kmeans on standardised states,
centres weighted by their cluster sizes) or a random subsample.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from asvdock.explain.shapley import Background
from asvdock.model.vessel import VesselParams
from asvdock.safety import shielded_simulator
from asvdock.sim.phase import Phase

SWAY_RANGE = (-0.05, 0.05)
"""[m/s] sway added to the start states (thesis table 3.7)."""
YAW_RATE_RANGE = (-0.005, 0.005)
"""[rad/s] yaw rate added to the start states (thesis table 3.7)."""
SOURCES = ("valid", "rollout")
SUMMARIES = ("kmeans", "sample", "none")

Controller = Callable[[np.ndarray], np.ndarray]
"""Observations ``(N, d)`` -> actions ``(N, k)`` in [-1, 1] (an agent's ``act``)."""


@dataclass
class StateSet:
    """Observations ``(n, d)`` with the states they come from: ``states`` [x, y, psi, u, v, r], ``targets``."""

    observations: np.ndarray
    states: np.ndarray
    targets: np.ndarray


def observe(phase: Phase, states: np.ndarray, targets: np.ndarray, vessel: VesselParams | None = None) -> np.ndarray:
    """Raw observations ``(n, d)`` of vessels in ``states`` ``(n, 6)`` heading for ``targets`` ``(n, 3)``."""
    states = np.asarray(states, dtype=float)
    simulator = shielded_simulator(phase, len(states), vessel)
    return simulator.reset(np.random.default_rng(0), states=states, targets=np.asarray(targets, dtype=float))


def valid_states(
    phase: Phase,
    n: int,
    rng: np.random.Generator,
    sway: tuple[float, float] = SWAY_RANGE,
    yaw_rate: tuple[float, float] = YAW_RATE_RANGE,
    vessel: VesselParams | None = None,
) -> StateSet:
    """``n`` states from the phase's start distribution plus uniform sway and yaw rate (table 3.7)."""
    if n < 1:
        raise ValueError(f"need at least one state, got n={n}")
    simulator = shielded_simulator(phase, n, vessel)
    eta, nu_r, targets, _, _ = simulator.sample_starts(rng, n)
    nu_r[:, 1] = rng.uniform(*sway, size=n)
    nu_r[:, 2] = rng.uniform(*yaw_rate, size=n)
    states = np.hstack([eta, nu_r])
    return StateSet(observe(phase, states, targets, vessel), states, targets)


def rollout_states(
    controller: Controller,
    phase: Phase,
    n: int,
    rng: np.random.Generator,
    episodes: int = 20,
    steps: int | None = None,
    vessel: VesselParams | None = None,
) -> StateSet:
    """``n`` states drawn uniformly from ``episodes`` docking episodes of the controller (thesis ch. 5).

    Episodes start from the phase's start distribution and run for ``steps``
    (default: the phase's episode length) or until contact.
    """
    steps = _episode_steps(phase, steps)
    simulator = shielded_simulator(phase, episodes, vessel)
    obs = simulator.reset(rng)
    alive = np.ones(episodes, dtype=bool)
    seen_obs, seen_states, seen_targets = [], [], []
    for _ in range(steps):
        seen_obs.append(obs[alive])
        seen_states.append(np.hstack([simulator.eta, simulator.nu_r])[alive])
        seen_targets.append(simulator.target[alive])
        obs, _, terminated, _, _ = simulator.step(np.asarray(controller(obs), dtype=float))
        alive &= ~terminated
        if not alive.any():
            break
    observations, states, targets = (np.concatenate(s) for s in (seen_obs, seen_states, seen_targets))
    pick = rng.choice(len(observations), size=n, replace=len(observations) < n)
    return StateSet(observations[pick], states[pick], targets[pick])


def summarise(observations: np.ndarray, size: int | None, how: str = "kmeans", seed: int = 0) -> Background:
    """A background of ``size`` rows: k-means centres with their cluster counts, a random sample, or all rows.

    k-means runs on standardised states (x~ is in hundreds of metres, r in
    thousandths of rad/s) and each centre coordinate is rounded to the nearest
    observed value, so binary states stay 0 or 1 (as ``shap.kmeans``).
    """
    if how not in SUMMARIES:
        raise ValueError(f"summary must be one of {SUMMARIES}, got '{how}'")
    observations = np.asarray(observations, dtype=float)
    if how == "none" or size is None or size >= len(observations):
        return Background.uniform(observations)
    if size < 1:
        raise ValueError(f"background size must be at least 1, got {size}")
    if how == "sample":
        rows = np.random.default_rng(seed).choice(len(observations), size=size, replace=False)
        return Background.uniform(observations[rows])
    import shap

    mean, std = observations.mean(axis=0), observations.std(axis=0)
    std = np.where(std > 0, std, 1.0)
    dense = shap.kmeans((observations - mean) / std, size)
    counts = np.round(dense.weights * len(observations)).astype(int)
    centres = dense.data * std + mean
    return Background(centres, counts / counts.sum(), counts)


@dataclass
class ExplanationSets:
    """Background (possibly summarised) and test observations, and the full state sets they came from."""

    background: Background
    test: StateSet
    pool: StateSet


def background_and_test(
    phase: Phase,
    rng: np.random.Generator,
    total: int = 2000,
    background_fraction: float = 0.8,
    test_size: int | None = None,
    background_size: int | None = 100,
    summary: str = "kmeans",
    source: str = "valid",
    controller: Controller | None = None,
    vessel: VesselParams | None = None,
) -> ExplanationSets:
    """The thesis's split (3.5.1): ``total`` states, ``background_fraction`` background, the rest test.

    ``background_size`` rows summarise the background (``summary``);
    ``test_size`` limits the test states (default: all the rest, 400 of 2000).
    """
    if not 0.0 < background_fraction < 1.0:
        raise ValueError(f"background_fraction must be in (0, 1), got {background_fraction}")
    if source not in SOURCES:
        raise ValueError(f"source must be one of {SOURCES}, got '{source}'")
    if source == "rollout":
        if controller is None:
            raise ValueError("source 'rollout' needs the controller whose episodes give the states")
        pool = rollout_states(controller, phase, total, rng, vessel=vessel)
    else:
        pool = valid_states(phase, total, rng, vessel=vessel)
    if test_size is not None and test_size < 1:
        raise ValueError(f"test states: at least 1, got {test_size}")
    split = round(background_fraction * total)
    test_rows = np.arange(split, total)[:test_size]  # None: all
    test = StateSet(pool.observations[test_rows], pool.states[test_rows], pool.targets[test_rows])
    background = summarise(pool.observations[:split], background_size, summary, seed=int(rng.integers(2**31)))
    return ExplanationSets(background, test, pool)


@dataclass
class Episode:
    """One docking episode: observations ``(T, d)``, applied physical actions ``(T, 5)``, poses ``(T, 3)``."""

    observations: np.ndarray
    actions: np.ndarray
    eta: np.ndarray
    target: np.ndarray
    contact: bool


def run_episode(
    controller: Controller,
    phase: Phase,
    start_state: np.ndarray,
    steps: int | None = None,
    target: np.ndarray | None = None,
    vessel: VesselParams | None = None,
    rng: np.random.Generator | None = None,
) -> Episode:
    """Roll the controller out from ``start_state`` [x, y, psi, u, v, r] (until contact or ``steps``).

    Row t of ``observations`` is what the controller saw before taking
    ``actions[t]`` [kN, kN, kN, rad, rad] at pose ``eta[t]``. Without
    ``target`` the phase's target pose is used (heading offset 0).
    """
    start = np.asarray(start_state, dtype=float).reshape(1, 6)
    if not np.all(np.isfinite(start)):
        raise ValueError("start state contains NaN or infinity")
    steps = _episode_steps(phase, steps)
    goal = np.asarray(phase.target_pose if target is None else target, dtype=float).reshape(1, 3)
    simulator = shielded_simulator(phase, 1, vessel)
    obs = simulator.reset(rng or np.random.default_rng(0), states=start, targets=goal)
    seen, actions, poses, contact = [], [], [], False
    for _ in range(steps):
        seen.append(obs[0])
        poses.append(simulator.eta[0].copy())
        obs, _, terminated, _, info = simulator.step(np.asarray(controller(obs), dtype=float).reshape(1, -1))
        actions.append(info["action"][0])
        if terminated[0]:
            contact = True
            break
    return Episode(np.array(seen), np.array(actions), np.array(poses), goal[0], contact)


def _episode_steps(phase: Phase, steps: int | None) -> int:
    """``steps``, or the phase's episode length where it is None; 0 or less is refused, not a default."""
    steps = phase.episode_steps if steps is None else int(steps)
    if steps < 1:
        raise ValueError(f"episode steps: at least 1, got {steps}")
    return steps
