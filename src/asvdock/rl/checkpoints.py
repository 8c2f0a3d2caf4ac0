"""Checkpoints of a run: model weights and optimiser, normalisation statistics, run state and the
replay buffer of off-policy algorithms, written atomically and read without pickle.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from asvdock.agents.files import write_agent_file
from asvdock.rl.config import CHECKPOINTS_KEPT, TrainConfig, config_phase, resolved_settings
from asvdock.rl.policies import actor_layers
from asvdock.util.provenance import environment_versions, write_text_atomically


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


def export_agent(
    model: BaseAlgorithm, venv: VecNormalize, config: TrainConfig, path: Path, state: dict[str, Any] | None = None
) -> Path:
    """Write the model's actor and normalisation statistics as an agent file (asvdock.agents.files)."""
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
