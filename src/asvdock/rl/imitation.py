"""Behaviour cloning as a warm start for PPO (not in the thesis): of the classical controller, or
of an agent behind the contact shield.

A PPO actor is fitted by least squares to a teacher's normalised actions on the states it visits
(DAgger, Ross et al. 2011: the first round follows the teacher; every further round follows the
cloned policy, still labelled by the teacher running alongside, so that the data covers the states
the policy itself reaches). Two teachers:

- ``imitate = "classical"`` (:func:`clone_controller`): :class:`asvdock.control.ClassicalController`,
  cloned into a fresh run; the observation normalisation of the run is set from the collected
  observations and the policy's exploration noise to ``log_std``.
- ``imitate = "shield"`` (:func:`distil_shield`): the run's ``init_from`` agent with its actions
  filtered by :class:`asvdock.safety.shield.ContactShield`, distilled into that same agent, so that the
  policy learns the shield's brakes and detours and needs no model of the vessel to run. The
  transferred normalisation and noise are kept; ``override_weight`` weights the pairs whose label the
  shield changed, a small share of all.

PPO then trains on the phase's reward as usual; :class:`FrozenActor` (the run's ``critic_warmup``)
holds the actor still for the first interactions so that the untrained critic does not steer the
first policy updates.

The rollouts use the batched simulator without autoreset: one episode per vessel and round, a
vessel's data ending at its first contact. Stable-Baselines3 has no imitation learning; the
``imitation`` package would bring its own training loop and dependencies for what is a
regression of one network on a few hundred thousand pairs.
"""

from __future__ import annotations

from collections.abc import Callable
from copy import copy, deepcopy

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from asvdock.control import ClassicalController
from asvdock.rl.config import ImitationSettings
from asvdock.rl.policies import BoundedMeanPolicy, actor_layers
from asvdock.safety import ContactShield, shielded_simulator
from asvdock.sim.phase import Phase
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError

LABEL_BOUND = 0.995
"""``before_tanh``: a label the shield changed is fitted as atanh of itself clipped to this (|z| <= 2.99);
its full astern of -1 has no finite output before the tanh."""

CHANGE_TOLERANCE = 1e-5
"""A label differs from the proposed action by more than this where the shield changed it; the proposal
recomputed on the stored float32 observations in one large batch matched the rollout's exactly on
LP3 (76,800 pairs), so the tolerance only guards against rounding."""

Labeller = Callable[[DockingSimulator], Callable[[np.ndarray], np.ndarray]]
"""Builds, for one simulator, the teacher: raw observations ``(N, d)`` -> normalised actions ``(N, k)``."""


def controller_labels(phase: Phase) -> Labeller:
    """The classical controller as teacher (it reads the simulator's state, not the observations)."""

    def teacher_of(sim: DockingSimulator) -> Callable[[np.ndarray], np.ndarray]:
        controller = ClassicalController(phase, sim.vessel)
        return lambda obs: controller.act_state(*sim.seen_state(), sim.target)  # the estimate with sensing

    return teacher_of


def shield_labels(policy: Callable[[np.ndarray], np.ndarray]) -> Labeller:
    """``policy`` behind a :class:`~asvdock.safety.shield.ContactShield` on the simulator as teacher."""

    def teacher_of(sim: DockingSimulator) -> Callable[[np.ndarray], np.ndarray]:
        shield = ContactShield(sim)
        return lambda obs: shield(policy(obs))

    return teacher_of


def collect(
    phase: Phase,
    vessels: int,
    steps: int,
    rng: np.random.Generator,
    teacher: Labeller,
    policy: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Raw observations ``(M, d)`` and the teacher's normalised actions ``(M, k)`` along rollouts.

    One episode per vessel from the phase's start distribution, driven by ``policy`` (raw
    observations -> actions in [-1, 1]) or, if None, by the teacher itself; a vessel's data ends at
    its first contact.
    """
    sim = shielded_simulator(phase, vessels)
    label_of = teacher(sim)
    obs = sim.reset(rng)
    alive = np.ones(vessels, dtype=bool)
    seen, labels = [], []
    for _ in range(steps):
        stored = obs.astype(np.float32)  # teacher and policy see the observations exactly as they are kept
        label = label_of(stored)
        seen.append(stored[alive])
        labels.append(label[alive].astype(np.float32))
        obs, _, terminated, _, _ = sim.step(label if policy is None else policy(stored))
        alive &= ~terminated
        if not alive.any():
            break
    return np.concatenate(seen), np.concatenate(labels)


def actor_parameters(model: PPO) -> list[torch.nn.Parameter]:
    """Weights and biases of the PPO actor's mean network (the layers an agent file exports)."""
    return [parameter for layer in actor_layers(model)[0] for parameter in layer.parameters()]


class _Actor:
    """The mean of a PPO policy on observations normalised by the run's VecNormalize."""

    def __init__(self, model: PPO, venv: VecNormalize) -> None:
        self.policy, self.venv = model.policy, venv
        self.parameters = actor_parameters(model)

    def frozen_copy(self) -> _Actor:
        """An actor with this one's weights now, which later fits do not change."""
        frozen = copy(self)
        frozen.policy, frozen.parameters = deepcopy(self.policy), []
        return frozen

    def mean(self, normalised: torch.Tensor) -> torch.Tensor:
        return self.policy.get_distribution(normalised).distribution.mean

    def output(self, normalised: torch.Tensor) -> torch.Tensor:
        """The network's output: the mean itself for SB3's linear mean, before the tanh with ``bounded_mean``."""
        features = self.policy.extract_features(normalised, self.policy.pi_features_extractor)
        return self.policy.action_net(self.policy.mlp_extractor.forward_actor(features))

    def _normalised(self, raw: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(self.venv.normalize_obs(raw), dtype=torch.float32)

    def raw_output(self, raw: np.ndarray) -> np.ndarray:
        """:meth:`output` on raw observations."""
        with torch.no_grad():
            return self.output(self._normalised(raw)).numpy()

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return np.clip(self.mean(self._normalised(raw)).numpy(), -1.0, 1.0)


def _fit(
    actor: _Actor,
    obs: np.ndarray,
    labels: np.ndarray,
    settings: ImitationSettings,
    seed: int,
    weights: np.ndarray | None = None,
    before_tanh: bool = False,
) -> float:
    """Least-squares fit of the actor's mean (``before_tanh``: its output before the tanh) to ``labels``
    (each pair weighted by ``weights``, default 1); returns the last epoch's mean squared error."""
    predict = actor.output if before_tanh else actor.mean
    inputs = actor._normalised(obs)
    targets = torch.as_tensor(labels)
    pair_weights = torch.ones(len(inputs)) if weights is None else torch.as_tensor(weights, dtype=torch.float32)
    optimiser = torch.optim.Adam(actor.parameters, lr=settings.learning_rate)
    generator = torch.Generator().manual_seed(seed)
    loss_sum = 0.0
    for _ in range(settings.epochs):
        order = torch.randperm(len(inputs), generator=generator)
        loss_sum = 0.0
        for start in range(0, len(inputs), settings.batch_size):
            batch = order[start : start + settings.batch_size]
            squared = ((predict(inputs[batch]) - targets[batch]) ** 2).mean(dim=1)
            loss = (pair_weights[batch] * squared).sum() / pair_weights[batch].sum()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            loss_sum += loss.item() * len(batch)
    return loss_sum / len(inputs)


def clone_controller(
    model: PPO, venv: VecNormalize, phase: Phase, settings: ImitationSettings, seed: int, log=print
) -> list[float]:
    """Fit ``model``'s actor to the classical controller on ``phase`` (DAgger); returns the error per round.

    Sets ``venv``'s observation statistics from the controller's own round and the policy's
    ``log_std`` to ``settings.log_std``.
    """
    rng = np.random.default_rng(seed)
    steps = settings.episode_steps or phase.episode_steps
    teacher = controller_labels(phase)
    obs, labels = collect(phase, settings.vessels, steps, rng, teacher)
    venv.obs_rms.mean = obs.mean(axis=0).astype(np.float64)
    venv.obs_rms.var = obs.var(axis=0).astype(np.float64)
    venv.obs_rms.count = float(len(obs))
    actor = _Actor(model, venv)
    errors = [_fit(actor, obs, labels, settings, seed)]
    log(f"imitation round 0 (controller): {len(obs):,} pairs, mean squared error {errors[-1]:.4f}")
    for round_ in range(1, settings.rounds + 1):
        more_obs, more_labels = collect(phase, settings.vessels, steps, rng, teacher, policy=actor)
        obs, labels = np.concatenate([obs, more_obs]), np.concatenate([labels, more_labels])
        errors.append(_fit(actor, obs, labels, settings, seed + round_))
        log(f"imitation round {round_} (cloned policy): {len(obs):,} pairs, mean squared error {errors[-1]:.4f}")
    with torch.no_grad():
        model.policy.log_std.fill_(settings.log_std)
    return errors


def distil_shield(
    model: PPO, venv: VecNormalize, phase: Phase, settings: ImitationSettings, seed: int, log=print
) -> list[float]:
    """Fit ``model``'s actor to itself behind the contact shield on ``phase`` (DAgger; module doc); returns
    the error per round. The teacher is the actor as it is when called, frozen."""
    if settings.before_tanh and not isinstance(model.policy, BoundedMeanPolicy):
        raise ConfigError("imitation.before_tanh: needs an agent whose mean ends in tanh (bounded_mean = true)")
    if settings.hold_kept and isinstance(model.policy, BoundedMeanPolicy):
        raise ConfigError("imitation.hold_kept: for a linear mean; with bounded_mean, before_tanh holds kept pairs")
    rng = np.random.default_rng(seed)
    steps = settings.episode_steps or phase.episode_steps
    actor = _Actor(model, venv)
    proposer = actor.frozen_copy()
    teacher = shield_labels(proposer)
    obs, targets, weights, errors = [], [], [], []
    for round_ in range(settings.rounds + 1):
        more_obs, more_labels = collect(phase, settings.vessels, steps, rng, teacher, None if round_ == 0 else actor)
        changed_entries = np.abs(more_labels - proposer(more_obs)) > CHANGE_TOLERANCE
        changed = np.any(changed_entries, axis=1)
        if settings.before_tanh:
            more_labels = tanh_targets(proposer.raw_output(more_obs), more_labels, changed_entries)
        elif settings.hold_kept:
            more_labels = np.where(changed_entries, more_labels, proposer.raw_output(more_obs)).astype(np.float32)
        obs, targets = [*obs, more_obs], [*targets, more_labels]
        weights.append(np.where(changed, settings.override_weight, 1.0))
        pairs = (np.concatenate(obs), np.concatenate(targets))
        errors.append(
            _fit(actor, *pairs, settings, seed + round_, np.concatenate(weights), before_tanh=settings.before_tanh)
        )
        driver = "the shielded agent" if round_ == 0 else "distilled policy"
        log(
            f"distillation round {round_} ({driver}): {len(pairs[0]):,} pairs, {changed.mean():.2%} of this "
            f"round's changed by the shield, mean squared error {errors[-1]:.5f}"
        )
    return errors


def tanh_targets(outputs: np.ndarray, labels: np.ndarray, changed: np.ndarray) -> np.ndarray:
    """Targets before the tanh: the proposer's own ``outputs`` where the shield kept its action (the
    fit holds them as they are, saturated or not), ``atanh`` of the label clipped to ``LABEL_BOUND``
    where it changed it (``changed``: per entry)."""
    clipped = np.clip(labels, -LABEL_BOUND, LABEL_BOUND)
    return np.where(changed, np.arctanh(clipped), outputs).astype(np.float32)


class FrozenActor(BaseCallback):
    """Keep the PPO actor (mean network and log_std) fixed for the first ``interactions`` of training."""

    def __init__(self, interactions: int) -> None:
        super().__init__()
        self.interactions = interactions
        self.frozen = False

    def _set(self, frozen: bool) -> None:
        for parameter in [*actor_parameters(self.model), self.model.policy.log_std]:
            parameter.requires_grad_(not frozen)
        self.frozen = frozen

    def _on_training_start(self) -> None:
        self._set(self.model.num_timesteps < self.interactions)

    def _on_step(self) -> bool:
        if self.frozen and self.num_timesteps >= self.interactions:
            self._set(False)
        return True
