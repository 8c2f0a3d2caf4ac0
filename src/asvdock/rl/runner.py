"""Training docking agents with Stable-Baselines3: run directories, checkpoints, resume, export.

A run directory holds everything about one training run::

    DIR/config.json            resolved config, preset settings, versions, git commit, seed
    DIR/monitor/*.monitor.csv  one row per episode (SB3 VecMonitor), one file per run segment
    DIR/tb/                    TensorBoard logs
    DIR/checkpoints/step-N/    model.zip (weights + optimiser), normalisation.json, state.json,
                               replay_buffer.npz for off-policy algorithms, resume_state.npz/.json
                               for PPO (env, wrapper and RNG state), and manifest.json (every
                               file's size and SHA-256); written atomically
    DIR/checkpoints/latest     name of the newest complete checkpoint
    DIR/checkpoints/broken/    checkpoints a resume found incomplete, set aside (not deleted)
    DIR/agents/step-N.safetensors  with keep_agents: the actor at every checkpoint, kept
    DIR/agent.safetensors      the final agent (see asvdock.agents.files)
    DIR/training_curve.png/svg return vs interactions (thesis figure 4.1)
    DIR/train.lock             while a process trains into DIR: its pid (asvdock.rl.checkpoints.RunLock)

A config is validated before the directory is created, so a config error writes nothing. A
resume starts from the newest *complete* checkpoint (by its manifest), says which and why it
skipped any newer ones, and never deletes or rewrites what is older than it; with checkpoints but
none complete it refuses and changes nothing. Checkpoints are the user's own files for resuming:
they are read with ``set_parameters`` (torch weights-only loading) and JSON/NPZ without pickle.

A resumed PPO run is the uninterrupted run, bit for bit (same machine, ``torch_threads`` as
configured): its checkpoints hold the env's full state, VecMonitor's and VecNormalize's running
state, the model's last observations and the global generators (``resume_state.npz``/``.json``),
restored before ``learn`` continues without resetting the env. Off-policy runs, and PPO checkpoints
written before that state existed, start fresh episodes with a new seed (``seed + 1000 * segment``).
"""

from __future__ import annotations

import json
import os
import re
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
from asvdock.rl.checkpoints import (
    LOCK_FILE,
    RunError,
    RunLock,
    checkpoint_name,
    checkpoint_problem,
    export_agent,
    has_resume_state,
    latest_checkpoint,
    load_replay_buffer,
    restore_checkpoint,
    restore_resume_state,
    scan_checkpoints,
)
from asvdock.rl.config import TrainConfig, config_harbours, config_phase, resolved_settings
from asvdock.rl.policies import FrozenStatistics, policy_class
from asvdock.sim.phase import phase_table
from asvdock.util.config import ConfigError
from asvdock.util.files import write_text_atomically
from asvdock.util.provenance import environment_versions

ALGORITHM_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "ddpg": DDPG, "td3": TD3, "sac": SAC}
ACTIVATION_CLASSES = {"relu": nn.ReLU, "tanh": nn.Tanh}


# --------------------------------------------------------------------------- environments and models
def build_env(config: TrainConfig, settings: dict[str, Any], monitor_file: Path | None) -> VecNormalize:
    """The batched env as an SB3 VecEnv, monitored and observation-normalised."""
    phase = config_phase(config)
    current = tuple(config.current) if config.current is not None else None
    vector = DockingVectorEnv(
        settings["n_envs"],
        phase=phase,
        harbour=config_harbours(config),
        current=current,
        vessel=config.vessel,
        max_episode_steps=config.max_episode_steps,
        model_error=config.model_error,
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
    """Train a new run into ``out`` (which must not hold a run yet); returns the agent file.

    The config is checked whole (:meth:`TrainConfig.validate`, the preset, the phase, ``init_from``)
    before ``out`` is created, so a config error leaves nothing behind."""
    config.validate()
    settings = resolved_settings(config)
    phase = config_phase(config)
    _check_init_from(config)
    run_dir = Path(out)
    if (run_dir / "config.json").exists():
        with RunLock(run_dir):  # refused with the holder's pid while another process trains into it
            raise FileExistsError(_holds_a_run(run_dir))
    if run_dir.exists() and not run_dir.is_dir():
        raise FileExistsError(f"{run_dir} is a file, not a run directory")
    _check_construction(config, settings)
    run_dir.mkdir(parents=True, exist_ok=True)
    with RunLock(run_dir) as lock:
        if (run_dir / "config.json").exists():  # written by another process before we took the lock
            raise FileExistsError(_holds_a_run(run_dir))
        lock.claim()
        _say_stale(lock)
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


def _holds_a_run(run_dir: Path) -> str:
    return (
        f"{run_dir} already holds a run: continue it with `asvdock train --resume {run_dir}`, or choose another --out"
    )


def resume(
    run_dir: str | Path, progress: bool = True, steps: int | None = None, expect: dict[str, Any] | None = None
) -> Path:
    """Continue an interrupted run from its newest complete checkpoint; returns the agent file.

    ``steps`` raises the run's total (recorded in ``config.json`` with the earlier totals), to train
    a finished run further. ``expect`` holds config fields the caller asked for (the CLI's options
    given with ``--resume``): a value other than the run's is refused, since a resumed run keeps its
    config.

    Checkpoints newer than the one resumed from that are incomplete are named with the file that
    makes them so, and moved to ``checkpoints/broken/``; nothing older than it is deleted or
    rewritten: earlier monitor files stay, a new segment writes its own, and an earlier final agent
    is kept as ``agent.step-N.safetensors`` when the new one replaces it (older checkpoints are
    pruned as usual only once two newer complete ones exist). A run with checkpoints of which none
    is complete is refused (:class:`RunError`) and left as it was; a run that stopped before its
    first checkpoint starts again from step 0, in a new segment beside the old one's files. A
    finished run (its agent holds the configured steps) is left as it is.
    """
    run_dir = Path(run_dir)
    record, config = _read_run(run_dir)
    _check_expected(config, expect or {}, run_dir)
    if steps is not None and steps < config.steps:
        raise ConfigError(f"steps: {steps} is below the run's total of {config.steps}")
    extend = steps is not None and steps != config.steps
    with RunLock(run_dir) as lock:
        scan = scan_checkpoints(run_dir)
        checkpoint = scan.chosen
        if checkpoint is None and _has_checkpoint_history(run_dir, scan):
            reasons = "; ".join(scan.describe()) or "no step-N folder"
            raise RunError(
                f"{run_dir}: no complete checkpoint to resume from ({reasons}); nothing was changed. "
                f"Restore a checkpoint, or train afresh into another --out"
            )
        state = json.loads((checkpoint / "state.json").read_text()) if checkpoint else {}
        done = int(state.get("num_timesteps", 0))
        agent = run_dir / "agent.safetensors"
        agent_steps = _agent_steps(agent)
        if not extend and agent_steps is not None and agent_steps >= config.steps:
            if lock.stale_pid is not None:  # killed after its agent was written: only the lock file is left over
                lock.claim()
                _say_stale(lock)
            for line in scan.describe():
                _stderr(f"note: {line}")
            _stderr(
                f"{run_dir} is finished: agent.safetensors holds {agent_steps:,} of {config.steps:,} steps; "
                "nothing to train (pass --steps to train further)"
            )
            return agent
        lock.claim()
        _say_stale(lock)
        for line in scan.describe():
            _stderr(line)
        if checkpoint is None:
            _stderr(f"{run_dir} has no checkpoint yet (it stopped before its first one): training from step 0")
        else:
            _stderr(f"resuming {run_dir} from checkpoints/{checkpoint.name} ({done:,} steps)")
        _set_aside(run_dir, scan)
        if extend:
            record.setdefault("extended_from_steps", []).append(config.steps)
            config.steps = record["config"]["steps"] = steps
            write_text_atomically(run_dir / "config.json", json.dumps(record, indent=2, default=str))
        return _run_segment(config, record["settings"], run_dir, checkpoint=checkpoint, progress=progress)


def _read_run(run_dir: Path) -> tuple[dict[str, Any], TrainConfig]:
    """A run directory's ``config.json`` and its config, or a clear error naming the file."""
    path = run_dir / "config.json"
    if not path.exists():
        raise FileNotFoundError(f"{run_dir} is not a run directory (no config.json)")
    try:
        record = json.loads(path.read_text())
        config = TrainConfig(**record["config"])
        if not isinstance(record["settings"]["kwargs"], dict):
            raise TypeError("settings.kwargs is not a table")
    except (ValueError, KeyError, TypeError) as error:
        raise RunError(f"{path}: not a readable run record ({type(error).__name__}: {error})") from error
    try:
        config.validate()
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from error
    return record, config


def _check_expected(config: TrainConfig, expect: dict[str, Any], run_dir: Path) -> None:
    """Refuse values the caller asked for that differ from the run's own (a resume keeps its config)."""
    for name, wanted in expect.items():
        if wanted is None or not hasattr(config, name):
            continue
        recorded = getattr(config, name)
        if wanted == recorded or (name == "phase" and _same_phase(str(wanted), str(recorded))):
            continue
        hint = f"use --steps {wanted} to raise its total" if name == "steps" else "leave it out"
        raise ConfigError(
            f"{name}: {wanted!r} differs from the run's {recorded!r} ({run_dir / 'config.json'}); "
            f"--resume continues a run as it was configured: {hint}, or train a new run into another --out"
        )


def _same_phase(wanted: str, recorded: str) -> bool:
    from asvdock.sim.phase import load_phase

    try:
        return load_phase(wanted).name == load_phase(recorded).name
    except ConfigError:
        return False


def _has_checkpoint_history(run_dir: Path, scan: Any) -> bool:
    """Whether the run ever wrote a checkpoint (some trace of one is left), so that training it from
    step 0 would throw work away."""
    return bool(
        scan.pointer is not None
        or scan.skipped
        or (run_dir / "agent.safetensors").exists()
        or any((run_dir / "agents").glob("step-*.safetensors"))
        or any((run_dir / "checkpoints" / "broken").glob("*"))
    )


def _agent_steps(path: Path) -> int | None:
    """The steps an agent file was trained for, or None if there is none (or it is unreadable)."""
    if not path.exists():
        return None
    try:
        from safetensors import safe_open

        with safe_open(str(path), framework="pt") as stream:
            return int(json.loads(stream.metadata()["asvdock"])["trained_steps"])
    except Exception:  # an unreadable agent is as good as none: the run re-exports it
        return None


def _set_aside(run_dir: Path, scan: Any) -> None:
    """Move the incomplete checkpoints newer than the one resumed to ``checkpoints/broken/`` (the new
    segment will write checkpoints under the same names), and point ``latest`` at the resumed one."""
    folder = run_dir / "checkpoints"
    for broken, _ in scan.skipped:
        target = folder / "broken" / broken.name
        number = 1
        while target.exists():
            target, number = folder / "broken" / f"{broken.name}.{number}", number + 1
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(broken, target)
        _stderr(f"  moved checkpoints/{broken.name} to {target.relative_to(run_dir)}")
    if scan.chosen is not None and scan.pointer != scan.chosen.name:
        write_text_atomically(folder / "latest", scan.chosen.name)


def _clear_temporary_files(run_dir: Path) -> None:
    """Remove what a killed writer leaves: temporary checkpoint folders and temporary files of atomic
    writes (the lock is held, so none of them belongs to a live writer)."""
    folder = run_dir / "checkpoints"
    for stale in folder.glob(".tmp-*"):
        _stderr(f"removed checkpoints/{stale.name} (a checkpoint being written when the run stopped)")
        shutil.rmtree(stale, ignore_errors=True)
    for stale in folder.glob(".deleting-*"):
        shutil.rmtree(stale, ignore_errors=True)
    for replaced in folder.glob(".replaced-step-*"):
        name = replaced.name.removeprefix(".replaced-").rsplit("-", 1)[0]
        if (folder / name).exists():
            shutil.rmtree(replaced, ignore_errors=True)
        else:  # killed between setting a checkpoint aside and renaming its replacement into place
            os.replace(replaced, folder / name)
    for directory in (run_dir, folder, run_dir / "agents"):
        for stale in directory.glob(".*.tmp"):
            if stale.is_file() and stale.name != LOCK_FILE:
                stale.unlink(missing_ok=True)


_SEGMENT = re.compile(r"segment-(\d+)\.monitor\.csv")


def _next_segment(run_dir: Path, state: dict[str, Any]) -> int:
    """The new segment's number: after the checkpoint's, and after every monitor file already there,
    so that no earlier segment's file is overwritten."""
    files = (run_dir / "monitor").glob("segment-*.monitor.csv")
    numbers = [int(match.group(1)) for path in files if (match := _SEGMENT.fullmatch(path.name))]
    return max([state.get("segment", -1) + 1, *(number + 1 for number in numbers)])


def _check_init_from(config: TrainConfig) -> None:
    """Refuse an ``init_from`` that is neither a run with a complete checkpoint nor an agent file or
    name, before the run directory is created."""
    if not config.init_from:
        return
    source = Path(config.init_from)
    if source.is_dir():
        if latest_checkpoint(source) is None:
            raise ConfigError(f"init_from: {source} has no complete checkpoint to transfer from")
        return
    from asvdock.agents.files import AgentFileError, resolve_agent_path

    try:
        resolve_agent_path(config.init_from)
    except AgentFileError as error:
        raise ConfigError(
            f"init_from: '{config.init_from}' is not a run directory, and not an agent: {error}"
        ) from error


def _check_construction(config: TrainConfig, settings: dict[str, Any]) -> None:
    """Build the environment and model once, without a run directory, so that a setting SB3 refuses
    (``n_steps = 1``, a batch size it cannot use) is a config error before anything is written."""
    try:
        venv = build_env(config, settings, None)
        try:
            build_model(config, settings, venv, None, seed=config.seed)
        finally:
            venv.close()
    except ConfigError:
        raise
    except (AssertionError, ValueError, TypeError, KeyError) as error:
        algorithm = ALGORITHM_CLASSES[config.algo].__name__
        raise ConfigError(
            f"hyperparameters: Stable-Baselines3's {algorithm} refuses the settings: {error or type(error).__name__}"
        ) from error


def _say_stale(lock: RunLock) -> None:
    if lock.stale_pid is not None:
        _stderr(f"took over the lock {lock.path} left by process {lock.stale_pid}, which has ended")


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def _run_segment(
    config: TrainConfig, settings: dict[str, Any], run_dir: Path, checkpoint: Path | None, progress: bool
) -> Path:
    """Train from scratch (or a curriculum source) or from ``checkpoint`` up to ``config.steps``
    (the caller holds the run's lock)."""
    torch.set_num_threads(config.torch_threads)
    _clear_temporary_files(run_dir)
    state = json.loads((checkpoint / "state.json").read_text()) if checkpoint else {"segment": -1}
    state["segment"] = _next_segment(run_dir, state)
    state["wall_seconds_before"] = state.get("wall_seconds", 0.0)
    remaining = config.steps - int(state.get("num_timesteps", 0))
    monitor = run_dir / "monitor" / f"segment-{state['segment']}"
    monitor.parent.mkdir(parents=True, exist_ok=True)
    venv = build_env(config, settings, monitor if remaining > 0 else None)
    # A PPO checkpoint with its exact state continues the run's own draws (restored below); an older
    # one, or an off-policy one, draws new episodes with the segment's seed.
    exact = checkpoint is not None and config.algo == "ppo" and has_resume_state(checkpoint)
    seed = config.seed if exact else config.seed + 1000 * state["segment"]
    model = build_model(config, settings, venv, run_dir, seed=seed)
    if checkpoint is not None:
        restore_checkpoint(model, venv, checkpoint, state)
        if isinstance(model, OffPolicyAlgorithm) and (checkpoint / "replay_buffer.npz").exists():
            load_replay_buffer(model, checkpoint / "replay_buffer.npz")
        snapshot = run_dir / "agents" / f"{checkpoint.name}.safetensors"
        if config.keep_agents and not snapshot.exists():  # killed between the checkpoint and its agent
            export_agent(model, venv, config, snapshot, state)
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
    if remaining > 0:
        if exact:  # last before learn: it sets the global generators
            restore_resume_state(model, venv, checkpoint)
        model.learn(
            total_timesteps=remaining, callback=callback, reset_num_timesteps=checkpoint is None, tb_log_name="train"
        )
        run_callback.checkpoint()
    agent = run_dir / "agent.safetensors"
    earlier = _agent_steps(agent)
    if earlier is not None and earlier != model.num_timesteps:  # the final agent of an earlier total: kept
        kept = run_dir / f"agent.{checkpoint_name(earlier)}.safetensors"
        os.replace(agent, kept)
        _stderr(f"the earlier agent.safetensors ({earlier:,} steps) is kept as {kept.name}")
    agent = export_agent(model, venv, config, agent, state)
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
    problem = checkpoint_problem(checkpoint)
    if problem is not None:
        raise RunError(f"{checkpoint}: an incomplete checkpoint: {problem}")
    config = TrainConfig(**json.loads(config_file.read_text())["config"])
    settings = resolved_settings(config)
    venv = build_env(config, settings, None)
    model = build_model(config, settings, venv, None, seed=config.seed)
    state = json.loads((checkpoint / "state.json").read_text())
    restore_checkpoint(model, venv, checkpoint, state)
    path = export_agent(model, venv, config, Path(out), state)
    venv.close()
    return path
