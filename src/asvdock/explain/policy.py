"""The function that is explained: raw observations ``(M, d)`` -> policy outputs ``(M, k)``.

By default a docking agent is explained through the action the ship receives,
in physical units (thesis 3.5, "the SHAP values are calculated based on raw and
unscaled data of the thrusters"): the network's output is saturated to
[-1, 1] and mapped affinely to ``action_mean + action_scale * a`` [kN, rad]
(spec section 5, :meth:`asvdock.sim.simulator.DockingSimulator.physical_action`),
for the columns the phase controls. ``output="raw"`` explains the network's
mean output before saturation instead (``agent.raw_action``).

A :class:`PolicyFunction` is always callable on numpy arrays. When the policy
is a torch module (every agent file is), it also carries ``module``, which the
exact explainer evaluates in large float32 batches and shap's DeepExplainer
can differentiate. Saturation and the observation clip are written as
``Linear -> ReLU -> Linear`` so that DeepExplainer's rules cover every layer.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.sim.phase import Phase

OUTPUT_KINDS = ("physical", "raw")
UNITS = {"f1": "kN", "f2": "kN", "f3": "kN", "a1": "rad", "a2": "rad"}


@dataclass
class PolicyFunction:
    """A policy to explain, with the names of its inputs and outputs.

    ``function`` maps float64 observations ``(M, d)`` to outputs ``(M, k)``.
    Optionally the same map is ``module(preprocess(obs))``: ``preprocess`` is
    an elementwise map of each state on its own (the agent's normalisation and
    clip, thesis 3.4) and ``module`` a torch module on its float tensors.
    """

    function: Callable[[np.ndarray], np.ndarray]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    module: nn.Module | None = None
    state_map: Callable[[np.ndarray], np.ndarray] | None = None

    def preprocess(self, obs: np.ndarray) -> np.ndarray:
        """What ``module`` is applied to: ``state_map(obs)`` (identity without one)."""
        obs = np.asarray(obs, dtype=float)
        return obs if self.state_map is None else self.state_map(obs)

    @property
    def input_dim(self) -> int:
        return len(self.input_names)

    @property
    def output_dim(self) -> int:
        return len(self.output_names)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        if obs.ndim != 2 or obs.shape[1] != self.input_dim:
            raise ValueError(f"policy expects observations of shape (M, {self.input_dim}), got {obs.shape}")
        out = np.asarray(self.function(obs), dtype=float)
        if out.ndim == 1:
            out = out[:, None]
        if out.shape != (len(obs), self.output_dim):
            raise ValueError(f"policy returned shape {out.shape}, expected ({len(obs)}, {self.output_dim})")
        return out


def from_callable(
    function: Callable[[np.ndarray], np.ndarray],
    input_names: Sequence[str],
    output_names: Sequence[str],
    output_units: Sequence[str] | None = None,
) -> PolicyFunction:
    """Wrap any numpy function ``(M, d) -> (M, k)`` (explained with the exact or kernel method)."""
    units = tuple(output_units) if output_units is not None else tuple("" for _ in output_names)
    return PolicyFunction(function, tuple(input_names), tuple(output_names), units)


def from_module(
    module: nn.Module,
    input_names: Sequence[str],
    output_names: Sequence[str],
    output_units: Sequence[str] | None = None,
    state_map: Callable[[np.ndarray], np.ndarray] | None = None,
) -> PolicyFunction:
    """Wrap a torch module ``(M, d) -> (M, k)`` (after an optional per-state ``state_map``).

    All three methods can explain it; the module runs in its own dtype.
    """
    module = module.eval()
    dtype = next(module.parameters()).dtype

    def function(obs: np.ndarray) -> np.ndarray:
        if state_map is not None:
            obs = state_map(obs)
        with torch.inference_mode():
            return module(torch.as_tensor(obs, dtype=dtype)).double().numpy()

    units = tuple(output_units) if output_units is not None else tuple("" for _ in output_names)
    return PolicyFunction(function, tuple(input_names), tuple(output_names), units, module, state_map)


def clip_layers(
    width: int, low: float | np.ndarray, high: float | np.ndarray, scale=1.0, offset=0.0
) -> list[nn.Module]:
    """``offset + scale * clip(z, low, high)`` per column as ``Linear -> ReLU -> Linear`` (exact for any z).

    ``clip(z, lo, hi) = relu(z - lo) - relu(z - hi) + lo``.
    """
    low, high, scale, offset = (
        np.broadcast_to(np.asarray(v, float), (width,)).copy() for v in (low, high, scale, offset)
    )
    split = nn.Linear(width, 2 * width)
    join = nn.Linear(2 * width, width)
    eye = torch.eye(width)
    with torch.no_grad():
        split.weight.copy_(torch.cat([eye, eye]))
        split.bias.copy_(torch.as_tensor(np.concatenate([-low, -high])))
        join.weight.copy_(torch.cat([eye * torch.as_tensor(scale), -eye * torch.as_tensor(scale)], dim=1))
        join.bias.copy_(torch.as_tensor(offset + scale * low))
    return [split, nn.ReLU(), join]


class Saturation(nn.Module):
    """``offset + scale * clip(z, -1, 1)`` per column: the simulator's action map (spec 5) as a module."""

    def __init__(self, scale: np.ndarray, offset: np.ndarray) -> None:
        super().__init__()
        self.register_buffer("scale", torch.as_tensor(np.asarray(scale, float).copy()))
        self.register_buffer("offset", torch.as_tensor(np.asarray(offset, float).copy()))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return torch.clamp(z, -1.0, 1.0) * self.scale.to(z.dtype) + self.offset.to(z.dtype)

    def as_layers(self) -> list[nn.Module]:
        """The same map as ``Linear -> ReLU -> Linear`` (:func:`clip_layers`), which DeepExplainer supports."""
        return clip_layers(len(self.scale), -1.0, 1.0, self.scale.numpy(), self.offset.numpy())


def physical_head(phase: Phase, vessel: VesselParams | None = None) -> list[nn.Module]:
    """Saturation to [-1, 1] and the affine map to kN / rad for the phase's controlled actions (spec 5)."""
    vessel = vessel or load_vessel()
    columns = phase.action_indices
    return [Saturation(vessel.action_scale[columns], vessel.action_mean[columns])]


def deep_compatible(module: nn.Module) -> nn.Module:
    """A copy of ``module`` with every :class:`Saturation` written as layers DeepExplainer knows."""
    if isinstance(module, Saturation):
        return nn.Sequential(*module.as_layers()).to(module.scale.dtype)
    if isinstance(module, nn.Sequential):
        layers: list[nn.Module] = []
        for layer in module:
            converted = deep_compatible(layer)
            layers += list(converted) if isinstance(layer, Saturation) else [converted]
        dtype = next(module.parameters()).dtype
        return nn.Sequential(*layers).to(dtype).eval()
    return module


def saturate_physical(raw: np.ndarray, phase: Phase, vessel: VesselParams | None = None) -> np.ndarray:
    """Numpy version of :func:`physical_head`: ``mean + scale * clip(raw, -1, 1)`` ``(M, k)`` [kN, rad]."""
    vessel = vessel or load_vessel()
    columns = phase.action_indices
    return vessel.action_mean[columns] + vessel.action_scale[columns] * np.clip(raw, -1.0, 1.0)


def output_names(phase: Phase, output: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names and units of the explained outputs for a phase (``raw`` outputs are unitless)."""
    if output not in OUTPUT_KINDS:
        raise ValueError(f"output must be one of {OUTPUT_KINDS}, got '{output}'")
    names = tuple(phase.actions)
    units = tuple(UNITS[n] for n in names) if output == "physical" else tuple("" for _ in names)
    return names, units


def policy_from_actor(
    actor: nn.Module,
    phase: Phase,
    obs_mean: np.ndarray | None = None,
    obs_std: np.ndarray | None = None,
    clip_obs: float | None = None,
    output: str = "physical",
    vessel: VesselParams | None = None,
) -> PolicyFunction:
    """A policy on raw observations from an actor network on normalised ones.

    The actor sees ``clip((obs - obs_mean) / obs_std, -clip_obs, clip_obs)``
    (thesis 3.4 running normalisation; the policy's per-state ``state_map``);
    the result is the raw mean output or its physical action (``output``).
    """
    d = len(phase.observation_names)
    state_map = None
    if obs_mean is not None:
        mean = np.asarray(obs_mean, float)
        std = np.ones(d) if obs_std is None else np.asarray(obs_std, float)
        limit = np.inf if clip_obs is None else float(clip_obs)

        def state_map(obs: np.ndarray) -> np.ndarray:
            return np.clip((np.asarray(obs, float) - mean) / std, -limit, limit)

    layers = list(actor) if isinstance(actor, nn.Sequential) else [actor]
    names, units = output_names(phase, output)
    if output == "physical":
        layers += physical_head(phase, vessel)
    module = copy.deepcopy(nn.Sequential(*layers)).float().eval()
    for parameter in module.parameters():
        parameter.requires_grad_(False)
    return from_module(module, phase.observation_names, names, units, state_map)


def policy_from_agent(agent, phase: Phase, output: str = "physical", vessel: VesselParams | None = None):
    """The :class:`PolicyFunction` of an agent from :func:`asvdock.agents.files.load_agent`.

    Agents with a torch ``actor`` and normalisation statistics (``obs_mean``,
    ``obs_var``, ``epsilon``, ``clip_obs``) become a torch module; any other
    object with ``raw_action(obs)`` (or ``act``) is wrapped as a numpy function.
    """
    if tuple(getattr(agent, "observation_names", phase.observation_names)) != tuple(phase.observation_names):
        raise ValueError(
            f"agent observes {list(agent.observation_names)}, phase {phase.name} has {list(phase.observation_names)}"
        )
    actor = getattr(agent, "actor", None)
    if isinstance(actor, nn.Module) and hasattr(agent, "obs_mean"):
        std = np.sqrt(np.asarray(agent.obs_var, float) + float(getattr(agent, "epsilon", 1e-8)))
        return policy_from_actor(actor, phase, agent.obs_mean, std, getattr(agent, "clip_obs", None), output, vessel)
    raw = getattr(agent, "raw_action", None) or getattr(agent, "act", None) or agent
    names, units = output_names(phase, output)
    if output == "raw":
        return from_callable(raw, phase.observation_names, names, units)
    return from_callable(lambda obs: saturate_physical(raw(obs), phase, vessel), phase.observation_names, names, units)
