"""The progressive methodology of thesis figure 3.10 and the weight transfer between phases.

Default chain (``asvdock curriculum``): LP1-eta -> LP2-eta -> LP3 -> LP4 -> LP5. The
thesis combines LP2 and LP3 into LP4 without saying how; here LP4 starts from LP3,
which itself started from LP2-eta, so LP4 inherits both.

Transfer (PPO): each network's first layer maps observation columns and the
action head maps action rows, so both are matched **by name**:

- an observation the source also had keeps its input weights and its normalisation
  statistics; a new one (``h`` for LP5) starts with zero input weights, mean 0 and
  variance 1, so at the moment of transfer it does not change any output;
- an action the source also had keeps its output row, bias and log-std; a new one
  (``f3`` for LP3 -> LP4) starts with a zero row and bias (its mean is mid-range,
  0 kN) and log-std 0; an action the target lacks (``f3`` for LP2 -> LP3) is dropped;
- hidden layers and the value head are copied; a target with wider hidden layers
  (same depth) keeps its fresh initialisation for the new units' incoming weights
  and gets zero weights out of them, so they do not change any output either.

The transferred network's outputs on the shared inputs therefore equal the
source's exactly (tested).

``init_from`` may also name an agent file or a bundled agent (:func:`transfer_from_agent`): an agent
file holds the actor and the observation statistics but no critic, so the actor is transferred as
above and the value network keeps its fresh initialisation (train it first with ``critic_warmup``).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecNormalize
from torch import nn

from asvdock.agents import ACTIVATIONS, Agent, AgentFileError, load_agent
from asvdock.config import ConfigError, read_toml
from asvdock.phases import Phase
from asvdock.simulator import DockingSimulator
from asvdock.training import TrainConfig, latest_checkpoint, restore_normalisation, train

DEFAULT_CHAIN: tuple[tuple[str, str | None], ...] = (
    ("LP1-eta", None),
    ("LP2-eta", "LP1-eta"),
    ("LP3", "LP2-eta"),
    ("LP4", "LP3"),
    ("LP5", "LP4"),
)
"""(phase, phase whose final weights start it)."""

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
        samples = DockingSimulator(phase, START_SAMPLES).reset(np.random.default_rng(0))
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


def run_curriculum(
    out: str | Path,
    base: TrainConfig,
    steps: dict[str, int],
    chain: tuple[tuple[str, str | None], ...] = DEFAULT_CHAIN,
    progress: bool = True,
) -> dict[str, Path]:
    """Train every phase of ``chain`` into ``out/<phase>``, each from its source's final weights.

    A phase whose agent file exists is skipped, and one with a run directory but no
    agent is resumed, so an interrupted curriculum continues where it stopped.
    """
    from asvdock.training import resume

    out = Path(out)
    agents = {}
    for phase, source in chain:
        run_dir = out / phase
        if (run_dir / "agent.safetensors").exists():
            agents[phase] = run_dir / "agent.safetensors"
            continue
        if (run_dir / "config.json").exists():
            agents[phase] = resume(run_dir, progress=progress)
            continue
        config = replace(
            base, phase=phase, steps=steps.get(phase, base.steps), init_from=str(out / source) if source else None
        )
        agents[phase] = train(config, run_dir, progress=progress)
    return agents


def load_curriculum_config(
    path: str | Path,
) -> tuple[dict[str, int], tuple[tuple[str, str | None], ...], dict[str, Any]]:
    """``[steps]`` per phase, an optional ``chain = [["LP1-eta", ""], ["LP2-eta", "LP1-eta"], ...]`` and
    an optional ``[hyperparameters]`` table (SB3 keywords over the preset's, for every phase)."""
    table = read_toml(path)
    unknown = set(table) - {"steps", "chain", "hyperparameters"}
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {sorted(unknown)}; known: chain, hyperparameters, steps")
    steps = {str(k): int(v) for k, v in table.get("steps", {}).items()}
    chain = tuple((str(p), str(s) or None) for p, s in table.get("chain", DEFAULT_CHAIN))
    return steps, chain, dict(table.get("hyperparameters", {}))
