"""Trained agents as safe files: safetensors weights plus JSON metadata, loaded without pickle.

An agent file is one ``.safetensors`` file. Its tensors are the actor network
(``actor.<i>.weight`` / ``actor.<i>.bias`` for each linear layer), the
observation normalisation statistics (``obs_mean``, ``obs_var``) and, for PPO,
``log_std``. Its header metadata key ``asvdock`` holds JSON: format version,
phase, observation and action names, network layout, normalisation settings,
physical action limits, algorithm, hyperparameters, versions and a SHA-256 of
the tensors. :func:`load_agent` validates all of it and rebuilds the actor with
plain torch modules; nothing in the file is ever executed.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path, PurePosixPath
from typing import Annotated, Any, Literal

import numpy as np
import torch
from pydantic import (
    AfterValidator,
    ConfigDict,
    Field,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
)
from safetensors import SafetensorError, safe_open
from safetensors.torch import save_file
from torch import nn

from asvdock.agents.registry import RegistryError, manifest, shipped_path
from asvdock.model.vessel import ACTION_NAMES
from asvdock.sim.observations import FEATURES, Derivation, derivation
from asvdock.sim.phase import KNOWN_PHASES, load_phase
from asvdock.util.config import ConfigError, closest_name
from asvdock.util.schema import StrictModel, validated

FORMAT = "asvdock-agent"
RUN_AGENT = "agent.safetensors"
"""The final agent's file name in a run directory."""
FORMAT_VERSION = 1
ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh}
OUTPUTS = ("linear", "tanh")
"""``linear``: PPO's Gaussian mean, clipped to [-1, 1] when acting; ``tanh``: DDPG/TD3/SAC actors."""


class AgentFileError(ValueError):
    """An agent file is missing, truncated, corrupted, tampered with or does not fit the environment."""


@dataclass(frozen=True)
class ActorLayout:
    """An MLP actor: layer sizes ``[obs_dim, hidden..., act_dim]``, hidden activation, output kind."""

    sizes: tuple[int, ...]
    activation: str
    output: str

    def build(self) -> nn.Sequential:
        """The torch module (weights uninitialised until loaded)."""
        layers: list[nn.Module] = []
        for index, (n_in, n_out) in enumerate(pairwise(self.sizes)):
            layers.append(nn.Linear(n_in, n_out))
            if index < len(self.sizes) - 2:
                layers.append(ACTIVATIONS[self.activation]())
        if self.output == "tanh":
            layers.append(nn.Tanh())
        return nn.Sequential(*layers)

    def tensor_names(self) -> list[str]:
        """Names of the actor's tensors in a file, in layer order (``actor.<module index>.weight``)."""
        names, module_index = [], 0
        for layer in range(len(self.sizes) - 1):
            names += [f"actor.{module_index}.weight", f"actor.{module_index}.bias"]
            module_index += 2 if layer < len(self.sizes) - 2 else 1
        return names


class Agent:
    """A trained policy that acts on raw environment observations.

    ``act(obs)`` takes observations ``(N, obs_dim)`` exactly as the environment
    returns them, applies the agent's own normalisation and returns actions
    ``(N, act_dim)`` in the environment's action space [-1, 1]. An agent trained with inputs that its
    evaluation phase does not observe but that derive from it (the near-field inputs ``x_near, y_near``
    from ``x_tilde, y_tilde``) also takes that phase's observations, as ``gym.make`` of its id gives
    them, and computes the rest itself.
    """

    def __init__(self, metadata: dict[str, Any], tensors: dict[str, torch.Tensor]) -> None:
        self.metadata = metadata
        self.phase: str = metadata["phase"]
        self.algorithm: str = metadata["algorithm"]
        self.observation_names: tuple[str, ...] = tuple(metadata["observation_names"])
        self.action_names: tuple[str, ...] = tuple(metadata["action_names"])
        norm = metadata["normalisation"]
        self.clip_obs, self.epsilon = float(norm["clip_obs"]), float(norm["epsilon"])
        self.layout = ActorLayout(
            tuple(metadata["actor"]["sizes"]), metadata["actor"]["activation"], metadata["actor"]["output"]
        )
        self.actor = self.layout.build()
        module_tensors = {name.removeprefix("actor."): tensors[name] for name in self.layout.tensor_names()}
        self.actor.load_state_dict(module_tensors, strict=True)
        self.actor.eval()
        self.obs_mean = tensors["obs_mean"].double().numpy()
        self.obs_var = tensors["obs_var"].double().numpy()
        self.log_std = tensors["log_std"].float() if "log_std" in tensors else None
        self.squashed = bool(metadata.get("config", {}).get("squashed_gaussian", False))
        """True if PPO sampled tanh of a Gaussian on the network's output before its tanh (``squashed_gaussian``)."""
        self._rng = np.random.default_rng()
        self._from_phase: Derivation | bool | None = False  # False: not looked up yet; None: not derivable

    @property
    def evaluation_phase(self) -> str:
        """The phase to evaluate on by default: ``evaluate_on`` of the metadata (an agent trained on a
        variant such as LP5-precise is judged on the thesis phase it varies), else its own phase."""
        return str(self.metadata.get("evaluate_on", self.phase))

    @property
    def observation_dim(self) -> int:
        return len(self.observation_names)

    @property
    def action_dim(self) -> int:
        return len(self.action_names)

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        """Observations as the network sees them: ``clip((obs - mean) / sqrt(var + eps), -clip, clip)``."""
        obs = self._checked(obs)
        return np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)

    def raw_action(self, obs: np.ndarray) -> np.ndarray:
        """The network's output ``(N, act_dim)`` before clipping to the action space."""
        with torch.no_grad():
            return self.actor(torch.as_tensor(self.normalise(obs), dtype=torch.float32)).double().numpy()

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Actions ``(N, act_dim)`` in [-1, 1] for raw observations ``(N, obs_dim)``.

        ``deterministic=False`` samples PPO's Gaussian, clipped to the range, or for an agent trained with
        ``squashed_gaussian`` tanh of a Gaussian sample of the network's output before its tanh (other
        algorithms act deterministically).
        """
        if deterministic or self.log_std is None:
            return np.clip(self.raw_action(obs), -1.0, 1.0)
        network = self.actor[:-1] if self.squashed else self.actor
        with torch.no_grad():
            mean = network(torch.as_tensor(self.normalise(obs), dtype=torch.float32)).double().numpy()
        sample = mean + np.exp(self.log_std.double().numpy()) * self._rng.standard_normal(mean.shape)
        return np.tanh(sample) if self.squashed else np.clip(sample, -1.0, 1.0)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.act(obs)

    def check_phase(self, observation_names: tuple[str, ...], action_count: int) -> None:
        """Raise :class:`AgentFileError` unless the agent fits an environment with these spaces."""
        if tuple(observation_names) != self.observation_names or action_count != self.action_dim:
            raise AgentFileError(
                f"agent for phase {self.phase} observes {list(self.observation_names)} and sets "
                f"{self.action_dim} actions; the environment has {list(observation_names)} and {action_count}"
            )

    @property
    def phase_derivation(self) -> Derivation | None:
        """How this agent's inputs are computed from its evaluation phase's observations (None where some
        input cannot be derived from them)."""
        if self._from_phase is False:
            standard = load_phase(self.evaluation_phase).observation_names
            try:
                self._from_phase = derivation(standard, self.observation_names)
            except ValueError:
                self._from_phase = None
        return self._from_phase

    def _checked(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        if obs.ndim == 1:
            obs = obs[None]
        if obs.ndim == 2 and obs.shape[1] == self.observation_dim:
            return obs
        derived = self.phase_derivation
        if obs.ndim == 2 and derived is not None and obs.shape[1] == len(derived.source):
            return derived(obs)
        accepted = f"(N, {self.observation_dim}) ({', '.join(self.observation_names)})"
        if derived is not None and len(derived.source) != self.observation_dim:
            accepted += f" or {self.evaluation_phase}'s (N, {len(derived.source)})"
        raise ValueError(f"agent for {self.phase} expects observations of shape {accepted}, got {obs.shape}")

    def save(self, path: str | Path) -> Path:
        """Write this agent to ``path`` (atomically)."""
        tensors = {f"actor.{name}": t.detach().clone().contiguous() for name, t in self.actor.state_dict().items()}
        tensors["obs_mean"] = torch.as_tensor(self.obs_mean)
        tensors["obs_var"] = torch.as_tensor(self.obs_var)
        if self.log_std is not None:
            tensors["log_std"] = self.log_std.clone()
        return write_agent_file(path, tensors, {k: v for k, v in self.metadata.items() if k != "tensor_sha256"})


def tensor_digest(tensors: dict[str, torch.Tensor]) -> str:
    """SHA-256 over tensor names, dtypes, shapes and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(tensors):
        tensor = tensors[name].detach().cpu().contiguous()
        digest.update(f"{name}|{tensor.dtype}|{tuple(tensor.shape)}|".encode())
        digest.update(tensor.numpy().tobytes())
    return digest.hexdigest()


PROVENANCE_KEYS = ("config", "evolution")
"""Metadata sections that record how an agent was made; the paths in them are kept without their folders."""


def portable_reference(value: str) -> str:
    """A path recorded in agent metadata without the folders of the machine it was made on: a run folder or
    file by its name (``/work/runs/lp4-precise`` -> ``lp4-precise``), a run's agent file by its run
    (``.../lp3/agent.safetensors`` -> ``lp3``), a kept step by run and step (``lp3:step-000602347833``).
    A name without a folder (a shipped agent, a phase) is kept as it is."""
    if "/" not in value and "\\" not in value:
        return value
    path = PurePosixPath(value.replace("\\", "/"))
    if path.name == RUN_AGENT:
        return path.parent.name
    if path.parent.name == "agents":
        return f"{path.parent.parent.name}:{path.stem}"
    return path.name


def portable_metadata(metadata: dict[str, Any]) -> dict[str, Any]:
    """``metadata`` with every path in its provenance sections made portable (:func:`portable_reference`)."""

    def portable(value: Any) -> Any:
        if isinstance(value, str):
            return portable_reference(value)
        if isinstance(value, dict):
            return {key: portable(item) for key, item in value.items()}
        if isinstance(value, list | tuple):
            return [portable(item) for item in value]
        return value

    return {key: portable(value) if key in PROVENANCE_KEYS else value for key, value in metadata.items()}


def write_agent_file(path: str | Path, tensors: dict[str, torch.Tensor], metadata: dict[str, Any]) -> Path:
    """Write tensors and metadata (plus format fields and digest) to a safetensors file, atomically; paths
    in the metadata keep no folders of this machine (:func:`portable_metadata`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    metadata = {
        **portable_metadata(metadata),
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "tensor_sha256": tensor_digest(tensors),
    }
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    try:
        save_file(tensors, temporary, metadata={"asvdock": json.dumps(metadata)})
        os.chmod(temporary, 0o644)  # mkstemp makes it private; an agent file is meant to be shared
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)
    return path


def bundled_agents() -> dict[str, Path]:
    """Shipped agents by versioned name (``LP5-v4`` ...; :mod:`asvdock.agents.registry`)."""
    return {name: agent.path for name, agent in manifest().agents.items()}


def resolve_agent_path(path_or_name: str | Path) -> Path:
    """The file of an agent given as a shipped agent's versioned name or alias, an agent file or a run
    directory; a clear error if it is none of them (with the closest shipped name, or where a retired
    agent's file lies)."""
    path = Path(path_or_name)
    bare_name = isinstance(path_or_name, str) and len(path.parts) == 1 and not path_or_name.endswith(".safetensors")
    if bare_name and path_or_name in {*manifest().agents, *manifest().aliases}:
        return _shipped(path_or_name)
    if path.exists():
        return _run_agent(path) if path.is_dir() else path
    if not bare_name:
        raise AgentFileError(f"no agent file '{path_or_name}'")
    return _shipped(path_or_name)


def _shipped(name: str) -> Path:
    try:
        return shipped_path(name)
    except RegistryError as error:
        raise AgentFileError(str(error)) from error


def _run_agent(run_dir: Path) -> Path:
    """The agent file of a run directory: its final ``agent.safetensors``, else its newest kept agent."""
    final = run_dir / RUN_AGENT
    if final.is_file():
        return final
    kept = sorted((run_dir / "agents").glob("step-*.safetensors"))
    if kept:
        return kept[-1]
    raise AgentFileError(
        f"{run_dir}: a directory without {RUN_AGENT} or agents/step-*.safetensors (a run that has not finished? "
        f"resume it with `asvdock train --resume {run_dir}`)"
    )


def load_agent(path_or_name: str | Path, phase: str | None = None) -> Agent:
    """Load an agent by bundled name, file or run directory (its final agent, else the newest it kept),
    validating everything; ``phase`` checks its phase."""
    path = resolve_agent_path(path_or_name)
    metadata, tensors = _read(path)
    _validate(metadata, tensors, path)
    if phase is not None and metadata["phase"] != phase:
        raise AgentFileError(f"{path}: agent was trained for phase {metadata['phase']}, not {phase}")
    return Agent(metadata, tensors)


def _read(path: Path) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    try:
        with safe_open(str(path), framework="pt") as handle:
            header = handle.metadata() or {}
            tensors = {name: handle.get_tensor(name) for name in handle.keys()}  # noqa: SIM118 - not a dict
    except (SafetensorError, OSError, ValueError, RuntimeError) as error:
        raise AgentFileError(f"{path}: not a readable agent file (truncated or corrupted?): {error}") from error
    if "asvdock" not in header:
        raise AgentFileError(f"{path}: a safetensors file without asvdock metadata; not an agent file")
    try:
        metadata = json.loads(header["asvdock"])
    except json.JSONDecodeError as error:
        raise AgentFileError(f"{path}: agent metadata is not valid JSON: {error}") from error
    if not isinstance(metadata, dict):
        raise AgentFileError(f"{path}: agent metadata must be a JSON object")
    return metadata, tensors


def _known_observation(name: str) -> str:
    if name not in FEATURES:
        close = closest_name(name, list(FEATURES))
        raise ValueError(f"unknown input '{name}'" + (f"; did you mean '{close}'?" if close else ""))
    return name


def _phase_name(name: str) -> str:
    if "/" in name or "\\" in name or name.endswith(".toml"):
        raise ValueError(f"'{name}' is a path; an agent file names its phases, it never points to files")
    return name


def _bundled_phase(name: str) -> str:
    if name not in KNOWN_PHASES:
        close = closest_name(name, list(KNOWN_PHASES))
        raise ValueError(f"'{name}' is not a bundled phase" + (f"; did you mean '{close}'?" if close else ""))
    return name


def _in_thruster_order(names: list[str]) -> list[str]:
    if not names or any(n not in ACTION_NAMES for n in names) or names != sorted(names, key=ACTION_NAMES.index):
        raise ValueError(f"expected a subset of {list(ACTION_NAMES)} in that order, got {names}")
    return names


def _distinct(names: list[str]) -> list[str]:
    if len(set(names)) != len(names):
        raise ValueError(f"names repeat: {names}")
    return names


class ActorSpec(StrictModel):
    sizes: Annotated[list[PositiveInt], Field(min_length=2)]
    """Layer widths, input first [-]."""
    activation: Literal["relu", "tanh"]
    output: Literal["linear", "tanh"]


class NormalisationSpec(StrictModel):
    clip_obs: PositiveFloat
    """Normalised inputs are clipped to [-clip_obs, clip_obs] [-]."""
    epsilon: PositiveFloat
    """Added to the running variance before the square root [-]."""


class AgentMetadata(StrictModel):
    """The ``asvdock`` header of an agent file: what it reads and writes, its network, how it was made."""

    model_config = ConfigDict(strict=True)  # "1" is not 1, 1.0 is not True

    format: Literal["asvdock-agent"]
    format_version: Literal[1]
    phase: Annotated[str, AfterValidator(_phase_name)]
    """The phase it was trained on (a name)."""
    evaluate_on: Annotated[str, AfterValidator(_bundled_phase)] | None = None
    """The bundled phase it is judged on, where that is not its own."""
    algorithm: Literal["ppo", "ddpg", "td3", "sac"]
    observation_names: Annotated[list[Annotated[str, AfterValidator(_known_observation)]], AfterValidator(_distinct)]
    action_names: Annotated[list[str], AfterValidator(_in_thruster_order)]
    actor: ActorSpec
    normalisation: NormalisationSpec
    tensor_sha256: Annotated[str, Field(pattern="^[0-9a-f]{64}$")]
    trained_steps: NonNegativeInt | None = None
    wall_seconds: NonNegativeFloat | None = None
    config: dict[str, Any] | None = None
    """Provenance: the training config of its last run (paths by name only)."""
    hyperparameters: dict[str, Any] | None = None
    evolution: dict[str, Any] | None = None
    versions: dict[str, Any] | None = None


def _validate(metadata: dict[str, Any], tensors: dict[str, torch.Tensor], path: Path) -> None:
    """Check the metadata against :class:`AgentMetadata`, the network layout against the tensors, and the
    digest."""
    version = (metadata.get("format"), metadata.get("format_version"))
    if None not in version and version != (FORMAT, FORMAT_VERSION):  # a missing one is the schema's to name
        raise AgentFileError(
            f"{path}: format {version[0]} v{version[1]}; this asvdock reads {FORMAT} v{FORMAT_VERSION}"
        )
    try:
        validated(AgentMetadata, metadata, f"{path}: metadata")
    except ConfigError as error:
        raise AgentFileError(str(error)) from None
    if tensor_digest(tensors) != metadata["tensor_sha256"]:
        raise AgentFileError(f"{path}: tensor checksum mismatch: the weights were modified after export")
    actor = metadata["actor"]
    sizes = actor["sizes"]
    obs_dim, act_dim = len(metadata["observation_names"]), len(metadata["action_names"])
    if sizes[0] != obs_dim or sizes[-1] != act_dim:
        raise AgentFileError(
            f"{path}: network maps {sizes[0]} -> {sizes[-1]} but the metadata names {obs_dim} observations "
            f"and {act_dim} actions"
        )
    layout = ActorLayout(tuple(sizes), actor["activation"], actor["output"])
    expected = {}
    names = layout.tensor_names()
    for layer, (n_in, n_out) in enumerate(pairwise(sizes)):
        expected[names[2 * layer]] = (n_out, n_in)
        expected[names[2 * layer + 1]] = (n_out,)
    expected["obs_mean"] = expected["obs_var"] = (obs_dim,)
    if "log_std" in tensors:
        expected["log_std"] = (act_dim,)
    for name, shape in expected.items():
        if name not in tensors:
            raise AgentFileError(f"{path}: tensor '{name}' is missing")
        if tuple(tensors[name].shape) != shape:
            raise AgentFileError(f"{path}: tensor '{name}' has shape {tuple(tensors[name].shape)}, expected {shape}")
    extra = set(tensors) - set(expected)
    if extra:
        raise AgentFileError(f"{path}: unexpected tensors {sorted(extra)}")
    if not all(torch.isfinite(t).all() for t in tensors.values()):
        raise AgentFileError(f"{path}: weights contain NaN or infinity")
    if torch.any(tensors["obs_var"] < 0):
        raise AgentFileError(f"{path}: obs_var has negative entries")


def evolution_stages(metadata: dict[str, Any]) -> list[dict[str, Any]]:
    """The CMA-ES stages an agent file records (``metadata["evolution"]`` and its ``previous`` chain), the
    last stage first; empty for an agent that was not evolved."""
    stages, record = [], metadata.get("evolution")
    while record:
        stages.append(record)
        record = record.get("previous")
    return stages
