"""Training docking agents with Stable-Baselines3: run directories, checkpoints, resume, export.

A run directory holds everything about one training run::

    DIR/config.json            resolved config, preset settings, versions, git commit, seed
    DIR/monitor/*.monitor.csv  one row per episode (SB3 VecMonitor), one file per run segment
    DIR/tb/                    TensorBoard logs
    DIR/checkpoints/step-N/    model.zip (weights + optimiser), normalisation.json, state.json,
                               replay_buffer.npz for off-policy algorithms; written atomically
    DIR/checkpoints/latest     name of the newest complete checkpoint
    DIR/agents/step-N.safetensors  with keep_agents: the actor at every checkpoint, kept
    DIR/agent.safetensors      the final agent (see asvdock.agents.files)
    DIR/training_curve.png/svg return vs interactions (thesis figure 4.1)

Checkpoints are the user's own files for resuming: they are read with
``set_parameters`` (torch weights-only loading) and JSON/NPZ without pickle.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import DDPG, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
from torch import nn

from asvdock.envs import DockingVectorEnv, SB3VecEnv
from asvdock.rl.callbacks import RunCallback
from asvdock.rl.checkpoints import export_agent, latest_checkpoint, load_replay_buffer, restore_checkpoint
from asvdock.rl.config import TrainConfig, config_phase, resolved_settings
from asvdock.rl.policies import FrozenStatistics, policy_class
from asvdock.sim.phase import phase_table
from asvdock.util.config import ConfigError
from asvdock.util.provenance import environment_versions, write_text_atomically

ALGORITHM_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "ddpg": DDPG, "td3": TD3, "sac": SAC}
ACTIVATION_CLASSES = {"relu": nn.ReLU, "tanh": nn.Tanh}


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
        policy_class(config),
        venv,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        verbose=0,
        tensorboard_log=str(run_dir / "tb") if run_dir else None,
        **kwargs,
    )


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
        from asvdock.rl.transfer import transfer_initial_weights

        transfer_initial_weights(model, venv, config.init_from, config_phase(config), config.new_input_statistics)
        if config.exploration_std is not None:
            with torch.no_grad():
                model.policy.log_std.fill_(float(np.log(config.exploration_std)))
    run_callback = RunCallback(venv, run_dir, config, state, progress)
    callback: BaseCallback = run_callback
    if config.imitate and checkpoint is None:
        from asvdock.rl.config import ImitationSettings
        from asvdock.rl.imitation import clone_controller, distil_shield

        imitation = ImitationSettings.from_table(config.imitation)
        clone = clone_controller if config.imitate == "classical" else distil_shield
        state["imitation_errors"] = clone(model, venv, config_phase(config), imitation, config.seed, _stderr)
    if config.critic_warmup:
        from asvdock.rl.imitation import FrozenActor

        callback = CallbackList([run_callback, FrozenActor(config.critic_warmup)])
    remaining = config.steps - model.num_timesteps
    if remaining > 0:
        model.learn(
            total_timesteps=remaining, callback=callback, reset_num_timesteps=checkpoint is None, tb_log_name="train"
        )
        run_callback.checkpoint()
    agent = export_agent(model, venv, config, run_dir / "agent.safetensors", state)
    venv.close()
    from asvdock.viz.curves import write_training_curve

    write_training_curve(run_dir)
    return agent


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
