"""Transfer between phases (thesis 3.4): a new phase's network starts from an earlier run's or agent's
weights and normalisation, matching inputs and actions by name and widening where the new phase has more.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecNormalize
from torch import nn

from asvdock.agents.files import ACTIVATIONS, Agent, AgentFileError, load_agent
from asvdock.rl.checkpoints import latest_checkpoint, restore_normalisation
from asvdock.safety import shielded_simulator
from asvdock.sim.phase import Phase
from asvdock.util.config import ConfigError

INPUT_LAYERS = ("mlp_extractor.policy_net.0.weight", "mlp_extractor.value_net.0.weight")


ACTION_ROWS = ("action_net.weight", "action_net.bias", "log_std")


CRITIC_PREFIXES = ("mlp_extractor.value_net.", "value_net.")


START_SAMPLES = 1024
"""Starts drawn to set the statistics of inputs an agent file lacks (:func:`transfer_from_agent`)."""


def transfer_state_dict(
    source: dict[str, torch.Tensor],
    target: dict[str, torch.Tensor],
    source_observations: list[str],
    target_observations: list[str],
    source_actions: list[str],
    target_actions: list[str],
) -> dict[str, torch.Tensor]:
    """A PPO policy state dict for the target spaces built from the source's (see module docstring)."""
    result = {}
    for name, template in target.items():
        if name not in source:
            raise ConfigError(f"cannot transfer: the source policy has no parameter '{name}'")
        weights = source[name]
        if name in INPUT_LAYERS:
            weights = _match_columns(weights, template, source_observations, target_observations)
        elif name in ACTION_ROWS:
            weights = _match_rows(weights, template, source_actions, target_actions)
        if weights.shape != template.shape:
            weights = _widened(name, weights, template)
        result[name] = weights.clone()
    return result


def _widened(name: str, weights: torch.Tensor, template: torch.Tensor) -> torch.Tensor:
    """Source weights in the leading block of a wider layer: new units keep the template's incoming
    weights (rows) and send zero weights (columns) to the units the source had."""
    if weights.dim() != template.dim() or any(s > t for s, t in zip(weights.shape, template.shape, strict=True)):
        raise ConfigError(
            f"cannot transfer '{name}': source shape {tuple(weights.shape)}, target {tuple(template.shape)} "
            "(hidden layers may grow, not shrink, and the depth must be the same)"
        )
    result = template.clone()
    rows = weights.shape[0]
    if weights.dim() == 2:
        result[:rows, weights.shape[1] :] = 0.0
        result[:rows, : weights.shape[1]] = weights
    else:
        result[:rows] = weights
    return result


def _match_columns(weights, template, source_names, target_names) -> torch.Tensor:
    columns = torch.zeros(weights.shape[0], len(target_names), dtype=weights.dtype)
    for index, name in enumerate(target_names):
        if name in source_names:
            columns[:, index] = weights[:, source_names.index(name)]
    return columns


def _match_rows(weights, template, source_names, target_names) -> torch.Tensor:
    rows = torch.zeros((len(target_names), *weights.shape[1:]), dtype=weights.dtype)
    for index, name in enumerate(target_names):
        if name in source_names:
            rows[index] = weights[source_names.index(name)]
    return rows


def transfer_normalisation(
    state: dict,
    source_names: list[str],
    target_names: list[str],
    venv: VecNormalize,
    samples: np.ndarray | None = None,
) -> None:
    """Copy running observation statistics by name; new observations get mean 0, variance 1, or with
    ``samples`` (raw observations, ``(M, len(target_names))``) their mean and variance there."""
    mean, var = np.zeros(len(target_names)), np.ones(len(target_names))
    if samples is not None:
        mean, var = samples.mean(axis=0), np.maximum(samples.var(axis=0), 1e-6)
    for index, name in enumerate(target_names):
        if name in source_names:
            mean[index] = state["obs_mean"][source_names.index(name)]
            var[index] = state["obs_var"][source_names.index(name)]
    restore_normalisation(venv, {**state, "obs_mean": mean, "obs_var": var})


def transfer_initial_weights(
    model: BaseAlgorithm, venv: VecNormalize, source: str, phase: Phase, new_input_statistics: str = "starts"
) -> None:
    """``init_from``: start ``model`` from a run directory's final checkpoint (:func:`transfer_from_run`),
    else from an agent file or a bundled agent's name (:func:`transfer_from_agent`, whose
    ``new_input_statistics`` it passes on)."""
    if Path(source).is_dir():
        if new_input_statistics != "starts":
            raise ConfigError("new_input_statistics: applies to a transfer from an agent file, not from a run")
        transfer_from_run(model, venv, Path(source), phase)
        return
    try:
        agent = load_agent(source)
    except AgentFileError as error:
        raise ConfigError(f"init_from: '{source}' is not a run directory, and not an agent: {error}") from error
    transfer_from_agent(model, venv, agent, phase, new_input_statistics)


def transfer_from_agent(
    model: BaseAlgorithm, venv: VecNormalize, agent: Agent, phase: Phase, new_input_statistics: str = "starts"
) -> None:
    """Start ``model`` (a fresh PPO for ``phase``) from a PPO agent's actor and observation statistics.

    The actor and log-std are matched by name as in :func:`transfer_state_dict`; the critic keeps its
    fresh weights, and the return statistics start afresh. The observation statistics count as many
    samples as the agent was trained on, so that they move as slowly as they would in its own run; an
    input the agent lacks gets the mean and variance of ``START_SAMPLES`` starts of ``phase`` (with
    mean 0 and variance 1, as in a run transfer, a 200 m input such as ``zone_gap`` would sit at the
    clip for as long as those statistics take to move), or with ``new_input_statistics = "raw"``
    mean 0 and variance 1, for inputs scaled to order one by design that a start hardly varies (the
    wall inputs: 0 in open water, where nearly every start and most of every episode lie).
    """
    if agent.algorithm != "ppo" or not isinstance(model, PPO):
        raise ConfigError(f"init_from: transfer from an agent file needs PPO on both sides, got {agent.algorithm}")
    hidden = [m for m in model.policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)]
    if len(agent.layout.sizes) - 2 != len(hidden):
        raise ConfigError(
            f"init_from: the agent has {len(agent.layout.sizes) - 2} hidden layers, this run's actor "
            f"{len(hidden)}; transfer keeps the depth"
        )
    if ACTIVATIONS[agent.layout.activation] is not model.policy.activation_fn:
        raise ConfigError(f"init_from: the agent's activation is {agent.layout.activation}, not this run's")
    if (agent.clip_obs, agent.epsilon) != (venv.clip_obs, venv.epsilon):
        raise ConfigError("init_from: the agent normalised its observations with other clip_obs/epsilon")
    target = model.policy.state_dict()
    source = {**target, **_policy_parameters(agent)}
    state = transfer_state_dict(
        source,
        target,
        list(agent.observation_names),
        list(phase.observation_names),
        list(agent.action_names),
        list(phase.actions),
    )
    state.update({name: weights for name, weights in target.items() if name.startswith(CRITIC_PREFIXES)})
    model.policy.load_state_dict(state, strict=True)
    statistics = {
        "obs_mean": agent.obs_mean,
        "obs_var": agent.obs_var,
        "obs_count": float(agent.metadata.get("trained_steps") or 1),
        "ret_mean": venv.ret_rms.mean,
        "ret_var": venv.ret_rms.var,
        "ret_count": venv.ret_rms.count,
    }
    samples = None
    if new_input_statistics == "starts":
        samples = shielded_simulator(phase, START_SAMPLES).reset(np.random.default_rng(0))
    transfer_normalisation(statistics, list(agent.observation_names), list(phase.observation_names), venv, samples)


def _policy_parameters(agent: Agent) -> dict[str, torch.Tensor]:
    """The agent's actor under the names of SB3's PPO policy (``mlp_extractor.policy_net.*``, ``action_net``)."""
    layers = [module for module in agent.actor if isinstance(module, nn.Linear)]
    parameters = {}
    for index, layer in enumerate(layers):
        name = "action_net" if index == len(layers) - 1 else f"mlp_extractor.policy_net.{2 * index}"
        parameters[f"{name}.weight"], parameters[f"{name}.bias"] = layer.weight.detach(), layer.bias.detach()
    parameters["log_std"] = agent.log_std
    return parameters


def transfer_from_run(model: BaseAlgorithm, venv: VecNormalize, source_run: Path, phase: Phase) -> None:
    """Start ``model`` (a fresh PPO for ``phase``) from the final weights and statistics of another run."""
    checkpoint = latest_checkpoint(source_run)
    if checkpoint is None:
        raise ConfigError(f"init_from: {source_run} has no checkpoint to transfer from")
    record = json.loads((source_run / "config.json").read_text())
    if record["config"]["algo"] != "ppo" or not isinstance(model, PPO):
        raise ConfigError("weight transfer between phases is implemented for PPO only")
    _, params, _ = load_from_zip_file(str(checkpoint / "model.zip"), load_data=False, device="cpu")
    target_observations, target_actions = list(phase.observation_names), list(phase.actions)
    state = transfer_state_dict(
        params["policy"],
        model.policy.state_dict(),
        record["observation_names"],
        target_observations,
        record["action_names"],
        target_actions,
    )
    model.policy.load_state_dict(state, strict=True)
    normalisation = json.loads((checkpoint / "normalisation.json").read_text())
    transfer_normalisation(normalisation, record["observation_names"], target_observations, venv)
