"""Training docking agents with Stable-Baselines3: run directories, checkpoints, resume, export.

A run directory holds everything about one training run::

    DIR/config.json            resolved config, preset settings, versions, git commit, seed
    DIR/monitor/*.monitor.csv  one row per episode (SB3 VecMonitor), one file per run segment
    DIR/tb/                    TensorBoard logs
    DIR/checkpoints/step-N/    model.zip (weights + optimiser), normalisation.json, state.json,
                               replay_buffer.npz for off-policy algorithms; written atomically
    DIR/checkpoints/latest     name of the newest complete checkpoint
    DIR/agents/step-N.safetensors  with keep_agents: the actor at every checkpoint, kept
    DIR/agent.safetensors      the final agent (see asvdock.agents)
    DIR/training_curve.png/svg return vs interactions (thesis figure 4.1)

Checkpoints are the user's own files for resuming: they are read with
``set_parameters`` (torch weights-only loading) and JSON/NPZ without pickle.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import DDPG, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
from torch import nn

from asvdock.agents import write_agent_file
from asvdock.config import ConfigError, read_toml
from asvdock.envs import DockingVectorEnv, SB3VecEnv
from asvdock.phases import Phase, load_phase, phase_table
from asvdock.presets import ALGORITHMS, preset
from asvdock.provenance import environment_versions, write_text_atomically

ALGORITHM_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "ddpg": DDPG, "td3": TD3, "sac": SAC}
ACTIVATION_CLASSES = {"relu": nn.ReLU, "tanh": nn.Tanh}
CHECKPOINTS_KEPT = 2


@dataclass
class TrainConfig:
    """Everything that defines a training run; readable from a TOML file (see :func:`load_train_config`)."""

    phase: str = "LP2-eta"
    """Bundled phase name or phase file."""
    algo: str = "ppo"
    """One of ppo, ddpg, td3, sac."""
    steps: int = 1_000_000
    """Total environment interactions (vessel-steps)."""
    seed: int = 0
    preset: str = "fast"
    """Hyperparameter preset: thesis or fast (asvdock.presets)."""
    n_envs: int | None = None
    """Parallel vessels; None = the preset's."""
    checkpoint_every: int = 100_000
    """Interactions between checkpoints (PPO checkpoints at the end of the rollout reaching it)."""
    keep_agents: bool = False
    """At each checkpoint also write the actor as an agent file ``DIR/agents/step-N.safetensors`` and keep
    it (of the checkpoints only the last two are kept), to evaluate the run along the way
    (``asvdock progress DIR``, asvdock.training_curves)."""
    max_episode_steps: int | None = None
    """Episode length; None = the phase's (1200)."""
    current: list[float] | None = None
    """Constant current [speed m/s, direction rad] for every episode; None = the phase's."""
    harbour: str | None = None
    """Harbour name or file; None = the phase's."""
    phase_overrides: dict[str, Any] = field(default_factory=dict)
    """Table merged over the phase's (e.g. {"reward": {"C_psi": 1.0}})."""
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    """SB3 constructor keywords overriding the preset's."""
    net_arch: dict[str, list[int]] | None = None
    activation: str | None = None
    normalize_reward: bool | None = None
    init_from: str | None = None
    """Run directory whose final weights and normalisation start this run (curriculum transfer), or a
    PPO agent file or bundled agent name whose actor starts it (the critic starts fresh)."""
    imitate: str | None = None
    """``"classical"``: start PPO from a clone of the classical controller; ``"shield"``: from the
    ``init_from`` agent distilled with its actions behind the contact shield (asvdock.imitation)."""
    imitation: dict[str, Any] = field(default_factory=dict)
    """Settings of the cloning (:class:`asvdock.imitation.ImitationSettings`)."""
    critic_warmup: int = 0
    """PPO only: interactions at the start of training with the actor (mean and log-std) frozen, so
    that a critic that starts untrained (after cloning or a transfer to a new reward) learns first."""
    bounded_mean: bool = False
    """PPO only: the Gaussian's mean is tanh of the network's output (:class:`BoundedMeanPolicy`), so
    it stays inside the action range, where exploration noise changes the applied action."""
    saturation_penalty: float = 0.0
    """PPO (not with ``squashed_gaussian``): weight w of a loss ``w * mean(sum(relu(|z| - b)^2))`` on the
    network's output z, the Gaussian's mean (b = 1, the action clip) or, with ``bounded_mean``, the
    output before the mean's tanh (b = 2). Beyond the clip noise never changes the applied action,
    and where |z| is large tanh'(z) (0.004 at |z| = 3.4) scales the policy gradient on the mean down:
    either way the mean cannot leave the end of the range where it sits (:class:`SaturationPenalty`);
    0: none."""
    tanh_gradient_floor: float = 0.0
    """PPO with ``bounded_mean`` only: in training, the mean's tanh passes back at least this share of
    the gradient, ``max(tanh'(z), floor)`` (:class:`FlooredTanh`); the actions are unchanged. Where the
    output z sits deep in the tanh's saturation, tanh'(z) (0.004 at |z| = 3.4) would scale the policy
    gradient on the mean down by as much; 0: none."""
    squashed_gaussian: bool = False
    """PPO only: actions are tanh of a Gaussian sample, with the tanh's Jacobian in the log-likelihood
    (:class:`SquashedGaussianPolicy`, SAC's distribution), instead of a Gaussian clipped to the range."""
    new_input_statistics: str = "starts"
    """With init_from an agent file or name: where the observation statistics of the inputs the agent
    lacks come from. ``"starts"``: the observations at ``START_SAMPLES`` starts of the phase; ``"raw"``:
    none, mean 0 and variance 1 (the raw values), for inputs of order one by design that starts hardly
    vary, such as the wall inputs, 0 in open water (asvdock.curriculum.transfer_from_agent)."""
    freeze_obs_statistics: bool = False
    """With init_from only: keep the observation normalisation statistics the run starts with (the
    source's, by name) instead of updating them with its own data, so that the transferred actor keeps
    seeing its inputs as its source did."""
    exploration_std: float | None = None
    """PPO with init_from only: set the transferred policy's action standard deviation (in units of the
    [-1, 1] action range) to this value, for every action, before training; None keeps the source's."""
    torch_threads: int = 1
    """torch intra-op threads. The networks are small: on a shared machine more threads slow training
    down (2.6x with two runs on two cores; a lone run on an idle machine gains 1.4x from two; docs/performance.md)."""

    def validate(self) -> None:
        if self.algo not in ALGORITHMS:
            raise ConfigError(f"algo: '{self.algo}' is not one of {', '.join(ALGORITHMS)}")
        if self.steps < 1:
            raise ConfigError(f"steps: must be positive, got {self.steps}")
        if self.checkpoint_every < 1:
            raise ConfigError(f"checkpoint_every: must be positive, got {self.checkpoint_every}")
        if self.n_envs is not None and self.n_envs < 1:
            raise ConfigError(f"n_envs: must be positive, got {self.n_envs}")
        if self.activation is not None and self.activation not in ACTIVATION_CLASSES:
            raise ConfigError(f"activation: '{self.activation}' is not one of {', '.join(ACTIVATION_CLASSES)}")
        preset(self.preset, self.algo)
        if self.critic_warmup < 0 or (self.critic_warmup and self.algo != "ppo"):
            raise ConfigError(f"critic_warmup: a non-negative number of PPO interactions, got {self.critic_warmup}")
        if self.new_input_statistics not in ("starts", "raw"):
            raise ConfigError(f"new_input_statistics: 'starts' or 'raw', got '{self.new_input_statistics}'")
        if self.new_input_statistics != "starts" and not self.init_from:
            raise ConfigError("new_input_statistics: sets the statistics of inputs an init_from agent lacks")
        if self.freeze_obs_statistics and not self.init_from:
            raise ConfigError("freeze_obs_statistics: keeps the statistics of an init_from source; this run has none")
        if self.bounded_mean and self.algo != "ppo":
            raise ConfigError("bounded_mean: a PPO option (the other algorithms' actors end in tanh already)")
        if self.saturation_penalty < 0 or (self.saturation_penalty and (self.algo != "ppo" or self.squashed_gaussian)):
            raise ConfigError(
                f"saturation_penalty: a non-negative PPO weight (not squashed_gaussian), got {self.saturation_penalty}"
            )
        if not 0 <= self.tanh_gradient_floor <= 1 or (self.tanh_gradient_floor and not self.bounded_mean):
            raise ConfigError(
                f"tanh_gradient_floor: a share in [0, 1], with bounded_mean, got {self.tanh_gradient_floor}"
            )
        if self.squashed_gaussian and (self.algo != "ppo" or self.bounded_mean):
            raise ConfigError("squashed_gaussian: a PPO option, and one of it and bounded_mean at most")
        if self.exploration_std is not None and (
            self.algo != "ppo" or not self.init_from or not 0 < self.exploration_std <= 2
        ):
            raise ConfigError(
                f"exploration_std: a value in (0, 2] for a PPO run with init_from, got {self.exploration_std}"
            )
        if self.imitate is not None:
            if self.imitate not in ("classical", "shield"):
                raise ConfigError(f"imitate: '{self.imitate}' is not 'classical' or 'shield'")
            if self.imitate == "classical" and (self.algo != "ppo" or self.init_from):
                raise ConfigError("imitate: clones the controller into a fresh PPO run (algo = 'ppo', no init_from)")
            if self.imitate == "shield" and (self.algo != "ppo" or not self.init_from):
                raise ConfigError("imitate = 'shield': distils the init_from agent (algo = 'ppo' and init_from)")
            from asvdock.imitation import ImitationSettings

            imitation = ImitationSettings.from_table(self.imitation)
            if imitation.before_tanh and not (self.imitate == "shield" and self.bounded_mean):
                raise ConfigError("imitation.before_tanh: distils the shield into a bounded_mean agent")
            linear_mean = not (self.bounded_mean or self.squashed_gaussian)
            if imitation.hold_kept and not (self.imitate == "shield" and linear_mean):
                raise ConfigError("imitation.hold_kept: distils the shield into an agent with a linear mean")
        elif self.imitation:
            raise ConfigError("imitation: settings given but imitate is not set")


def load_train_config(path: str | Path, **overrides: Any) -> TrainConfig:
    """Read a training config TOML (top-level keys are :class:`TrainConfig` fields); ``overrides`` win."""
    table = read_toml(path)
    known = {f.name for f in fields(TrainConfig)}
    unknown = set(table) - known
    if unknown:
        raise ConfigError(f"{path}: unknown field(s) {sorted(unknown)}; known: {sorted(known)}")
    table.update({k: v for k, v in overrides.items() if v is not None})
    return TrainConfig(**table)


def resolved_settings(config: TrainConfig) -> dict[str, Any]:
    """The preset's settings for the algorithm with the config's overrides applied."""
    settings = preset(config.preset, config.algo)
    settings["kwargs"].update(config.hyperparameters)
    for name in ("n_envs", "net_arch", "activation", "normalize_reward"):
        if getattr(config, name) is not None:
            settings[name] = getattr(config, name)
    return settings


def config_phase(config: TrainConfig) -> Phase:
    """The phase of a config, with its harbour and overrides."""
    return load_phase(config.phase, harbour=config.harbour, overrides=config.phase_overrides or None)


# --------------------------------------------------------------------------- environments and models
def build_env(config: TrainConfig, settings: dict[str, Any], monitor_file: Path | None) -> VecNormalize:
    """The batched env as an SB3 VecEnv, monitored and observation-normalised."""
    phase = config_phase(config)
    current = tuple(config.current) if config.current is not None else None
    vector = DockingVectorEnv(
        settings["n_envs"], phase=phase, current=current, max_episode_steps=config.max_episode_steps
    )
    venv = VecMonitor(SB3VecEnv(vector), filename=str(monitor_file) if monitor_file else None)
    gamma = settings["kwargs"].get("gamma", 0.99)
    normalised = VecNormalize(venv, norm_obs=True, norm_reward=bool(settings["normalize_reward"]), gamma=gamma)
    if config.freeze_obs_statistics:
        normalised.obs_rms = FrozenStatistics(shape=normalised.obs_rms.mean.shape)
    return normalised


class FrozenStatistics(RunningMeanStd):
    """Running mean and variance that ignore new data (``freeze_obs_statistics``): set once, by the
    transfer or a checkpoint, then fixed."""

    def update(self, arr: np.ndarray) -> None:
        """Keep the statistics as they are."""


TANH_SATURATION_BOUND = 2.0
"""|z| beyond which ``saturation_penalty`` acts before a tanh: tanh(2) = 0.964 of the range, tanh'(2) = 0.07."""
CLIP_SATURATION_BOUND = 1.0
"""|mean| beyond which ``saturation_penalty`` acts on a linear mean: the action clip."""


class PenalisedMeanPolicy(ActorCriticPolicy):
    """SB3's PPO policy whose network output (the mean, or what makes it) may carry ``saturation_penalty``
    beyond ``saturation_bound``; the parameters are ``MlpPolicy``'s."""

    saturation_bound = CLIP_SATURATION_BOUND

    def __init__(self, *args, saturation_penalty: float = 0.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.saturation_penalty = saturation_penalty

    def _penalised_output(self, latent_pi: torch.Tensor) -> torch.Tensor:
        output = self.action_net(latent_pi)
        if self.saturation_penalty and torch.is_grad_enabled():
            output = SaturationPenalty.apply(output, self.saturation_penalty, self.saturation_bound)
        return output


class ClippedMeanPolicy(PenalisedMeanPolicy):
    """``MlpPolicy`` (a Gaussian with a linear mean, the action clipped to [-1, 1]) with
    ``saturation_penalty`` on the mean beyond the clip, where noise never changes the applied action."""

    def _get_action_dist_from_latent(self, latent_pi: torch.Tensor):
        return self.action_dist.proba_distribution(self._penalised_output(latent_pi), self.log_std)


class BoundedMeanPolicy(PenalisedMeanPolicy):
    """SB3's PPO policy with the mean of its Gaussian squashed into (-1, 1) by tanh (``bounded_mean``).

    The environment clips actions to [-1, 1]; where SB3's unbounded mean lies beyond that, noise of
    the trained agents' size (a standard deviation near 0.1) never changes the applied action and
    the policy gradient there is zero. Its parameters are those of ``MlpPolicy``, so weights transfer
    between the two; an exported agent ends in tanh. For Box actions (a diagonal Gaussian), as every
    phase has. ``saturation_penalty`` acts on the output before the tanh; ``tanh_gradient_floor`` floors
    the tanh's gradient in training (:class:`FlooredTanh`).
    """

    saturation_bound = TANH_SATURATION_BOUND

    def __init__(self, *args, tanh_gradient_floor: float = 0.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.tanh_gradient_floor = tanh_gradient_floor

    def _get_action_dist_from_latent(self, latent_pi: torch.Tensor):
        output = self._penalised_output(latent_pi)
        if self.tanh_gradient_floor and torch.is_grad_enabled():
            mean = FlooredTanh.apply(output, self.tanh_gradient_floor)
        else:
            mean = torch.tanh(output)
        return self.action_dist.proba_distribution(mean, self.log_std)


class FlooredTanh(torch.autograd.Function):
    """tanh forward; backward ``grad * max(tanh'(z), floor)`` (``tanh_gradient_floor``): a mean held at an
    end of the range by a saturated tanh moves with the policy gradient as fast as from the middle. The
    floor acts in both directions: lifting only the steps back towards the range turns the policy
    gradient's noise at a saturated mean, zero on average, into a steady pull inwards
    (configs/experiments/README.md, lp5-tanh-floor-inward)."""

    @staticmethod
    def forward(ctx, output: torch.Tensor, floor: float) -> torch.Tensor:
        squashed = torch.tanh(output)
        ctx.save_for_backward(squashed)
        ctx.floor = floor
        return squashed

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        (squashed,) = ctx.saved_tensors
        return grad * (1.0 - squashed * squashed).clamp(min=ctx.floor), None


class SaturationPenalty(torch.autograd.Function):
    """Identity forward; backward adds the gradient of ``w * mean over the batch of sum(relu(|z| - b)^2)``,
    the loss of ``saturation_penalty``, to the incoming one. SB3's PPO builds its loss inside
    ``train()``; entering here, where the policy makes the mean, keeps that loop as it is (a loss on the
    output before the tanh as rlkit's DDPG ``policy_pre_activation_weight``)."""

    @staticmethod
    def forward(ctx, output: torch.Tensor, weight: float, bound: float) -> torch.Tensor:
        ctx.save_for_backward(output)
        ctx.weight, ctx.bound = weight, bound
        return output.clone()

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        (output,) = ctx.saved_tensors
        excess = torch.relu(output.abs() - ctx.bound) * output.sign()
        return grad + ctx.weight * 2.0 * excess / output.shape[0], None, None


class SquashedGaussianPolicy(ActorCriticPolicy):
    """SB3's PPO policy with squashed-Gaussian actions ``a = tanh(u)``, ``u ~ N(mean, std)`` (``squashed_gaussian``).

    The log-likelihood is the Gaussian's of ``u = atanh(a)`` less ``sum log(1 - a^2)`` (SB3's
    ``SquashedDiagGaussianDistribution``, as SAC), so, unlike a clipped Gaussian, every sampled
    action is applied as drawn and the likelihood is that of the applied action. The deterministic
    action is ``tanh(mean)``: the same parameters as ``MlpPolicy`` and the same exported actor as
    :class:`BoundedMeanPolicy`, so an agent trained with ``bounded_mean`` continues in it where it
    was. SB3 allows ``squash_output`` only with gSDE, hence the distribution is swapped after
    construction.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.action_dist = SquashedDiagGaussianDistribution(get_action_dim(self.action_space))
        self._squash_output = True


def _policy_class(config: TrainConfig) -> type[ActorCriticPolicy] | str:
    if config.squashed_gaussian:
        return SquashedGaussianPolicy
    if config.bounded_mean:
        return BoundedMeanPolicy
    return ClippedMeanPolicy if config.saturation_penalty else "MlpPolicy"


def build_model(
    config: TrainConfig, settings: dict[str, Any], venv: VecNormalize, run_dir: Path | None, seed: int
) -> BaseAlgorithm:
    """A fresh SB3 model for the config, on the CPU."""
    policy_kwargs = {"net_arch": settings["net_arch"], "activation_fn": ACTIVATION_CLASSES[settings["activation"]]}
    if config.saturation_penalty:
        policy_kwargs["saturation_penalty"] = config.saturation_penalty
    if config.tanh_gradient_floor:
        policy_kwargs["tanh_gradient_floor"] = config.tanh_gradient_floor
    kwargs = dict(settings["kwargs"])
    if "action_noise" in settings:
        dim = venv.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(dim), settings["action_noise"] * np.ones(dim))
    algorithm = ALGORITHM_CLASSES[config.algo]
    return algorithm(
        _policy_class(config),
        venv,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        verbose=0,
        tensorboard_log=str(run_dir / "tb") if run_dir else None,
        **kwargs,
    )


# --------------------------------------------------------------------------- checkpoints
def save_checkpoint(model: BaseAlgorithm, venv: VecNormalize, run_dir: Path, state: dict[str, Any]) -> Path:
    """Write a complete checkpoint atomically (a temporary directory renamed into place), then prune."""
    folder = run_dir / "checkpoints"
    folder.mkdir(parents=True, exist_ok=True)
    name = f"step-{model.num_timesteps:012d}"
    temporary = folder / f".tmp-{name}-{os.getpid()}"
    shutil.rmtree(temporary, ignore_errors=True)
    temporary.mkdir()
    model.save(temporary / "model.zip")
    (temporary / "normalisation.json").write_text(json.dumps(normalisation_state(venv)))
    if isinstance(model, OffPolicyAlgorithm):
        save_replay_buffer(model, temporary / "replay_buffer.npz")
    (temporary / "state.json").write_text(json.dumps({**state, "num_timesteps": model.num_timesteps}))
    _fsync_tree(temporary)
    final = folder / name
    shutil.rmtree(final, ignore_errors=True)
    os.replace(temporary, final)
    write_text_atomically(folder / "latest", name)
    for old in sorted(p for p in folder.glob("step-*") if p.is_dir())[:-CHECKPOINTS_KEPT]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The newest complete checkpoint of a run, or None."""
    pointer = run_dir / "checkpoints" / "latest"
    if not pointer.exists():
        return None
    folder = run_dir / "checkpoints" / pointer.read_text().strip()
    return folder if (folder / "state.json").exists() else None


def normalisation_state(venv: VecNormalize) -> dict[str, Any]:
    """VecNormalize's running statistics and settings as JSON-ready data."""
    return {
        "obs_mean": venv.obs_rms.mean.tolist(),
        "obs_var": venv.obs_rms.var.tolist(),
        "obs_count": float(venv.obs_rms.count),
        "ret_mean": float(venv.ret_rms.mean),
        "ret_var": float(venv.ret_rms.var),
        "ret_count": float(venv.ret_rms.count),
        "clip_obs": float(venv.clip_obs),
        "epsilon": float(venv.epsilon),
    }


def restore_checkpoint(model: BaseAlgorithm, venv: VecNormalize, checkpoint: Path, state: dict[str, Any]) -> None:
    """Load a checkpoint's weights and normalisation into ``model`` and ``venv``, and its step count
    (``state``, its ``state.json``); an off-policy replay buffer is left to the caller."""
    model.set_parameters(str(checkpoint / "model.zip"), exact_match=True, device="cpu")
    restore_normalisation(venv, json.loads((checkpoint / "normalisation.json").read_text()))
    model.num_timesteps = int(state["num_timesteps"])


def restore_normalisation(venv: VecNormalize, state: dict[str, Any]) -> None:
    """Load statistics written by :func:`normalisation_state`."""
    venv.obs_rms.mean = np.asarray(state["obs_mean"], dtype=np.float64)
    venv.obs_rms.var = np.asarray(state["obs_var"], dtype=np.float64)
    venv.obs_rms.count = state["obs_count"]
    venv.ret_rms.mean, venv.ret_rms.var, venv.ret_rms.count = state["ret_mean"], state["ret_var"], state["ret_count"]


_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_replay_buffer(model: OffPolicyAlgorithm, path: Path) -> None:
    """The replay buffer's arrays and position as NPZ (no pickle)."""
    buffer = model.replay_buffer
    arrays = {name: getattr(buffer, name) for name in _BUFFER_ARRAYS if getattr(buffer, name, None) is not None}
    np.savez(path, pos=np.array(buffer.pos), full=np.array(buffer.full), **arrays)


def load_replay_buffer(model: OffPolicyAlgorithm, path: Path) -> None:
    """Restore a buffer written by :func:`save_replay_buffer` into the model's (same-sized) buffer."""
    buffer = model.replay_buffer
    with np.load(path, allow_pickle=False) as data:
        for name in _BUFFER_ARRAYS:
            if name in data:
                getattr(buffer, name)[...] = data[name]
        buffer.pos, buffer.full = int(data["pos"]), bool(data["full"])


def _fsync_tree(folder: Path) -> None:
    for item in folder.iterdir():
        with item.open("rb") as stream:
            os.fsync(stream.fileno())


# --------------------------------------------------------------------------- callbacks
class RunCallback(BaseCallback):
    """Checkpoints every ``checkpoint_every`` interactions and shows a progress bar with recent return."""

    def __init__(
        self, venv: VecNormalize, run_dir: Path, config: TrainConfig, state: dict[str, Any], progress: bool
    ) -> None:
        super().__init__()
        self.venv, self.run_dir, self.config, self.state = venv, run_dir, config, state
        self.next_checkpoint = 0
        self.progress = progress
        self.bar = None
        self.segment_start = time.monotonic()

    def _on_training_start(self) -> None:
        self.next_checkpoint = self.model.num_timesteps + self.config.checkpoint_every
        if self.progress:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=self.config.steps,
                initial=self.model.num_timesteps,
                unit="step",
                unit_scale=True,
                desc=f"{self.config.phase} {self.config.algo}",
                file=sys.stderr,
            )

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
            if self.n_calls % 50 == 0 and self.model.ep_info_buffer:
                self.bar.set_postfix(mean_return=f"{np.mean([e['r'] for e in self.model.ep_info_buffer]):.0f}")
        if not isinstance(self.model, PPO) and self.model.num_timesteps >= self.next_checkpoint:
            self.checkpoint()
        return True

    def _on_rollout_end(self) -> None:
        if isinstance(self.model, PPO) and self.model.num_timesteps >= self.next_checkpoint:
            self.checkpoint()

    def checkpoint(self) -> None:
        self.state["wall_seconds"] = self.state.get("wall_seconds_before", 0.0) + time.monotonic() - self.segment_start
        save_checkpoint(self.model, self.venv, self.run_dir, self.state)
        if self.config.keep_agents:
            snapshot = self.run_dir / "agents" / f"step-{self.model.num_timesteps:012d}.safetensors"
            export_agent(self.model, self.venv, self.config, snapshot, self.state)
        self.next_checkpoint = self.model.num_timesteps + self.config.checkpoint_every

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


# --------------------------------------------------------------------------- runs


def train(config: TrainConfig, out: str | Path, progress: bool = True) -> Path:
    """Train a new run into ``out`` (which must not hold a run yet); returns the agent file."""
    config.validate()
    run_dir = Path(out)
    if (run_dir / "config.json").exists():
        raise FileExistsError(f"{run_dir} already holds a run: use `asvdock train --resume {run_dir}`")
    run_dir.mkdir(parents=True, exist_ok=True)
    settings = resolved_settings(config)
    phase = config_phase(config)
    record = {
        "config": asdict(config),
        "settings": settings,
        "phase": phase_table(config.phase) if not config.phase_overrides else {"overrides": config.phase_overrides},
        "observation_names": list(phase.observation_names),
        "action_names": list(phase.actions),
        "versions": environment_versions(),
        "command": sys.argv,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    write_text_atomically(run_dir / "config.json", json.dumps(record, indent=2, default=str))
    return _run_segment(config, settings, run_dir, checkpoint=None, progress=progress)


def resume(run_dir: str | Path, progress: bool = True, steps: int | None = None) -> Path:
    """Continue an interrupted run from its last checkpoint; returns the agent file.

    ``steps`` raises the run's total (recorded in ``config.json`` with the earlier totals),
    to train a finished run further.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "config.json").exists():
        raise FileNotFoundError(f"{run_dir} is not a run directory (no config.json)")
    record = json.loads((run_dir / "config.json").read_text())
    config = TrainConfig(**record["config"])
    if steps is not None and steps != config.steps:
        if steps < config.steps:
            raise ConfigError(f"steps: {steps} is below the run's total of {config.steps}")
        record.setdefault("extended_from_steps", []).append(config.steps)
        config.steps = record["config"]["steps"] = steps
        write_text_atomically(run_dir / "config.json", json.dumps(record, indent=2, default=str))
    return _run_segment(config, record["settings"], run_dir, checkpoint=latest_checkpoint(run_dir), progress=progress)


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def _run_segment(
    config: TrainConfig, settings: dict[str, Any], run_dir: Path, checkpoint: Path | None, progress: bool
) -> Path:
    """Train from scratch (or a curriculum source) or from ``checkpoint`` up to ``config.steps``."""
    torch.set_num_threads(config.torch_threads)
    for stale in (run_dir / "checkpoints").glob(".tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)
    state = json.loads((checkpoint / "state.json").read_text()) if checkpoint else {"segment": -1}
    state["segment"] += 1
    state["wall_seconds_before"] = state.get("wall_seconds", 0.0)
    monitor = run_dir / "monitor" / f"segment-{state['segment']}"
    monitor.parent.mkdir(parents=True, exist_ok=True)
    venv = build_env(config, settings, monitor)
    model = build_model(config, settings, venv, run_dir, seed=config.seed + 1000 * state["segment"])
    if checkpoint is not None:
        restore_checkpoint(model, venv, checkpoint, state)
        if isinstance(model, OffPolicyAlgorithm) and (checkpoint / "replay_buffer.npz").exists():
            load_replay_buffer(model, checkpoint / "replay_buffer.npz")
    elif config.init_from:
        from asvdock.curriculum import transfer_initial_weights

        transfer_initial_weights(model, venv, config.init_from, config_phase(config), config.new_input_statistics)
        if config.exploration_std is not None:
            with torch.no_grad():
                model.policy.log_std.fill_(float(np.log(config.exploration_std)))
    run_callback = RunCallback(venv, run_dir, config, state, progress)
    callback: BaseCallback = run_callback
    if config.imitate and checkpoint is None:
        from asvdock.imitation import ImitationSettings, clone_controller, distil_shield

        imitation = ImitationSettings.from_table(config.imitation)
        clone = clone_controller if config.imitate == "classical" else distil_shield
        state["imitation_errors"] = clone(model, venv, config_phase(config), imitation, config.seed, _stderr)
    if config.critic_warmup:
        from asvdock.imitation import FrozenActor

        callback = CallbackList([run_callback, FrozenActor(config.critic_warmup)])
    remaining = config.steps - model.num_timesteps
    if remaining > 0:
        model.learn(
            total_timesteps=remaining, callback=callback, reset_num_timesteps=checkpoint is None, tb_log_name="train"
        )
        run_callback.checkpoint()
    agent = export_agent(model, venv, config, run_dir / "agent.safetensors", state)
    venv.close()
    from asvdock.training_curves import write_training_curve

    write_training_curve(run_dir)
    return agent


# --------------------------------------------------------------------------- export
def actor_layers(model: BaseAlgorithm) -> tuple[list[nn.Linear], str]:
    """The actor's linear layers in order, and its output kind (linear or tanh)."""
    policy = model.policy
    if isinstance(model, PPO):
        hidden = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)]
        bounded = policy.squash_output or isinstance(policy, BoundedMeanPolicy)
        return [*hidden, policy.action_net], "tanh" if bounded else "linear"
    if isinstance(model, SAC):
        hidden = [m for m in policy.actor.latent_pi if isinstance(m, nn.Linear)]
        return [*hidden, policy.actor.mu], "tanh"
    return [m for m in policy.actor.mu if isinstance(m, nn.Linear)], "tanh"


def export_checkpoint(checkpoint: str | Path, out: str | Path, config_file: str | Path | None = None) -> Path:
    """Write a checkpoint (``DIR/checkpoints/step-N``) as an agent file, to evaluate a run part-way.

    ``config_file`` is the run's ``config.json`` (default: the one of the run the checkpoint is in).
    """
    checkpoint = Path(checkpoint)
    config_file = Path(config_file) if config_file else checkpoint.parent.parent / "config.json"
    if not (checkpoint / "model.zip").exists() or not config_file.exists():
        raise FileNotFoundError(f"{checkpoint}: not a checkpoint with model.zip, or no run config {config_file}")
    config = TrainConfig(**json.loads(config_file.read_text())["config"])
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=config.seed)
    state = json.loads((checkpoint / "state.json").read_text())
    restore_checkpoint(model, venv, checkpoint, state)
    path = export_agent(model, venv, config, Path(out), state)
    venv.close()
    return path


def export_agent(
    model: BaseAlgorithm, venv: VecNormalize, config: TrainConfig, path: Path, state: dict[str, Any] | None = None
) -> Path:
    """Write the model's actor and normalisation statistics as an agent file (asvdock.agents)."""
    phase = config_phase(config)
    layers, output = actor_layers(model)
    tensors: dict[str, torch.Tensor] = {}
    for index, layer in enumerate(layers):
        tensors[f"actor.{2 * index}.weight"] = layer.weight.detach().clone().contiguous()
        tensors[f"actor.{2 * index}.bias"] = layer.bias.detach().clone().contiguous()
    tensors["obs_mean"] = torch.as_tensor(venv.obs_rms.mean, dtype=torch.float64)
    tensors["obs_var"] = torch.as_tensor(venv.obs_rms.var, dtype=torch.float64)
    if isinstance(model, PPO):
        tensors["log_std"] = model.policy.log_std.detach().clone().contiguous()
    settings = resolved_settings(config)
    metadata = {
        "phase": phase.name,
        "algorithm": config.algo,
        "observation_names": list(phase.observation_names),
        "action_names": list(phase.actions),
        "actor": {
            "sizes": [layers[0].in_features] + [layer.out_features for layer in layers],
            "activation": settings["activation"],
            "output": output,
        },
        "normalisation": {"clip_obs": float(venv.clip_obs), "epsilon": float(venv.epsilon)},
        "config": asdict(config),
        "hyperparameters": settings,
        "trained_steps": int(model.num_timesteps),
        "wall_seconds": (state or {}).get("wall_seconds"),
        "versions": environment_versions(),
    }
    return write_agent_file(path, tensors, json.loads(json.dumps(metadata, default=str)))
