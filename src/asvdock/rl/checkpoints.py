"""Checkpoints of a run: model weights and optimiser, normalisation statistics, run state, the
replay buffer of off-policy algorithms and PPO's exact training state (env, wrappers, RNGs), written
atomically and read without pickle; and the lock that keeps a second writer out of a run directory.

A checkpoint ``DIR/checkpoints/step-N/`` is complete or absent: its files are written into
``DIR/checkpoints/.tmp-step-N-PID/``, with ``manifest.json`` (every file's size and SHA-256) last,
synced, and the folder is renamed into place; only then is ``DIR/checkpoints/latest`` replaced
(atomically) by its name. :func:`scan_checkpoints` finds the newest complete one by its manifest,
and says what is wrong with every newer one.
"""

from __future__ import annotations

import fcntl
import json
import os
import random
import re
import shutil
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

from asvdock.agents.files import write_agent_file
from asvdock.rl.config import CHECKPOINTS_KEPT, TrainConfig, config_phase, resolved_settings
from asvdock.rl.policies import actor_layers
from asvdock.util.files import file_sha256, write_text_atomically
from asvdock.util.provenance import environment_versions

MANIFEST = "manifest.json"
"""The file of a checkpoint that lists its other files with their sizes and SHA-256 digests."""
REQUIRED_FILES = ("model.zip", "normalisation.json", "state.json")
"""Files every checkpoint has (off-policy ones also ``replay_buffer.npz``, PPO ones also
``resume_state.npz`` and ``resume_state.json``)."""
RESUME_ARRAYS, RESUME_STATE = "resume_state.npz", "resume_state.json"
"""PPO's exact training state at the checkpoint's rollout boundary (:func:`save_resume_state`): its
arrays (NPZ) and its scalars and generator states (JSON). Checkpoints written before it have neither."""
LOCK_FILE = "train.lock"
"""The lock file of a run directory (see :class:`RunLock`)."""
_STEP_NAME = re.compile(r"step-(\d+)")


class RunError(ValueError):
    """A run directory cannot be trained into as asked; the message says why, and what to do."""


class RunLockedError(RunError):
    """Another process holds the run directory's lock."""


# --------------------------------------------------------------------------- checkpoints
def checkpoint_name(num_timesteps: int) -> str:
    return f"step-{num_timesteps:012d}"


def save_checkpoint(model: BaseAlgorithm, venv: VecNormalize, run_dir: Path, state: dict[str, Any]) -> Path:
    """Write a complete checkpoint atomically (a temporary directory with a manifest, synced and renamed
    into place), then point ``latest`` at it and prune the older ones (:func:`prune_checkpoints`)."""
    folder = run_dir / "checkpoints"
    folder.mkdir(parents=True, exist_ok=True)
    name = checkpoint_name(model.num_timesteps)
    temporary = folder / f".tmp-{name}-{os.getpid()}"
    shutil.rmtree(temporary, ignore_errors=True)
    temporary.mkdir()
    model.save(temporary / "model.zip")
    (temporary / "normalisation.json").write_text(json.dumps(normalisation_state(venv)))
    if isinstance(model, OffPolicyAlgorithm):
        save_replay_buffer(model, temporary / "replay_buffer.npz")
    if isinstance(model, PPO):
        save_resume_state(model, venv, temporary)
    (temporary / "state.json").write_text(json.dumps({**state, "num_timesteps": model.num_timesteps}))
    files = {item.name: _file_entry(item) for item in sorted(temporary.iterdir())}
    manifest = {"format": "asvdock-checkpoint", "version": 1, "num_timesteps": model.num_timesteps, "files": files}
    (temporary / MANIFEST).write_text(json.dumps(manifest, indent=1))
    _fsync_tree(temporary)
    final = folder / name
    replaced = folder / f".replaced-{name}-{os.getpid()}"
    if final.exists():  # never in a run's own course (each checkpoint is at a new step): kept until replaced
        shutil.rmtree(replaced, ignore_errors=True)
        os.replace(final, replaced)
    os.replace(temporary, final)
    _fsync_directory(folder)
    write_text_atomically(folder / "latest", name)
    _fsync_directory(folder)
    shutil.rmtree(replaced, ignore_errors=True)
    prune_checkpoints(run_dir, final)
    return final


def prune_checkpoints(run_dir: Path, newest: Path) -> None:
    """Keep ``newest`` and the newest ``CHECKPOINTS_KEPT - 1`` complete checkpoints before it; delete the
    older ones (a complete checkpoint is deleted only once that many newer complete ones exist)."""
    kept = 1
    for folder in checkpoint_folders(run_dir):
        if _step(folder) >= _step(newest):
            continue
        if kept < CHECKPOINTS_KEPT:
            if checkpoint_problem(folder, verify_digests=False) is None:
                kept += 1
            continue
        doomed = folder.with_name(f".deleting-{folder.name}-{os.getpid()}")
        os.replace(folder, doomed)  # renamed first, so that a kill during the removal leaves no half step-N
        shutil.rmtree(doomed, ignore_errors=True)


def checkpoint_folders(run_dir: Path) -> list[Path]:
    """The ``step-N`` folders of a run, newest (highest N) first."""
    folder = run_dir / "checkpoints"
    if not folder.is_dir():
        return []
    found = [item for item in folder.iterdir() if _STEP_NAME.fullmatch(item.name) and item.is_dir()]
    return sorted(found, key=_step, reverse=True)


def _step(folder: Path) -> int:
    return int(folder.name.split("-", 1)[1])


def checkpoint_problem(folder: Path, verify_digests: bool = True) -> str | None:
    """What makes a checkpoint incomplete, naming the file (``state.json is missing``), or None if it
    is complete: every file of its manifest present with its size (and, with ``verify_digests``, its
    SHA-256). A checkpoint written before manifests existed is checked by its files: present, JSON
    readable, zip archives intact."""
    if not folder.is_dir():
        return "the folder is missing"
    manifest_path = folder / MANIFEST
    if not manifest_path.exists():
        return _legacy_problem(folder)
    try:
        manifest = json.loads(manifest_path.read_text())
        files = manifest["files"]
        entries = {str(name): (int(entry["bytes"]), str(entry["sha256"])) for name, entry in files.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as error:
        return f"{MANIFEST} is unreadable or truncated ({type(error).__name__}: {error})"
    for name in REQUIRED_FILES:
        if name not in entries:
            return f"{MANIFEST} does not list {name}"
    for name, (size, digest) in entries.items():
        path = folder / name
        if not path.is_file():
            return f"{name} is missing"
        actual = path.stat().st_size
        if actual < size:
            return f"{name} is truncated ({actual} of {size} bytes)"
        if actual != size:
            return f"{name} has {actual} bytes, its manifest says {size}"
        if verify_digests and file_sha256(path) != digest:
            return f"{name} does not match its SHA-256 in {MANIFEST} (corrupted)"
    return None


def _legacy_problem(folder: Path) -> str | None:
    for name in REQUIRED_FILES:
        if not (folder / name).is_file():
            return f"{name} is missing (and there is no {MANIFEST})"
    for name in ("state.json", "normalisation.json"):
        try:
            json.loads((folder / name).read_text())
        except (OSError, ValueError) as error:
            return f"{name} is unreadable or truncated ({error})"
    for name, member in (("model.zip", "data"), ("replay_buffer.npz", "pos.npy")):
        if (folder / name).exists() and (problem := _zip_problem(folder / name, member)):
            return f"{name} is truncated or corrupted ({problem})"
    return None


def _zip_problem(path: Path, member: str) -> str | None:
    """What is wrong with a zip archive that should hold ``member``: its end record must end the file
    (a truncated SB3 zip can still open, as the torch archive inside it), its members' CRCs match."""
    size = path.stat().st_size
    with path.open("rb") as stream:
        stream.seek(max(0, size - 22 - 65535))
        tail = stream.read()
    end = tail.rfind(b"PK\x05\x06")
    if end < 0 or end + 22 + int.from_bytes(tail[end + 20 : end + 22], "little") != len(tail):
        return "no zip end record at its end"
    try:
        with zipfile.ZipFile(path) as archive:
            bad, names = archive.testzip(), archive.namelist()
    except (OSError, zipfile.BadZipFile, EOFError) as error:
        return str(error)
    if bad is not None:
        return f"member {bad} fails its CRC"
    return None if member in names else f"no member {member}"


@dataclass
class CheckpointScan:
    """What :func:`scan_checkpoints` found in a run's ``checkpoints`` folder."""

    chosen: Path | None
    """The newest complete checkpoint, or None."""
    skipped: list[tuple[Path, str]] = field(default_factory=list)
    """The newer ``step-N`` folders, each with what makes it incomplete."""
    notes: list[str] = field(default_factory=list)
    """What is wrong with the ``latest`` pointer, if anything."""
    pointer: str | None = None
    """The name ``latest`` holds (None without the file)."""

    def describe(self) -> list[str]:
        """One line per skipped checkpoint and pointer problem."""
        lines = [f"skipped checkpoints/{folder.name}: {problem}" for folder, problem in self.skipped]
        return lines + self.notes


def scan_checkpoints(run_dir: Path) -> CheckpointScan:
    """The newest complete checkpoint of a run by its manifest (not by ``latest``, which a crash
    between the rename and the pointer's update may leave one behind), and why each newer one was
    skipped."""
    scan = CheckpointScan(chosen=None)
    pointer = run_dir / "checkpoints" / "latest"
    if pointer.exists():
        scan.pointer = pointer.read_text(errors="replace").strip()
        if not scan.pointer:
            scan.notes.append("checkpoints/latest is empty")
        elif not (pointer.parent / scan.pointer).is_dir():
            scan.notes.append(f"checkpoints/latest names {scan.pointer}, whose folder is missing")
    for folder in checkpoint_folders(run_dir):
        problem = checkpoint_problem(folder)
        if problem is None:
            scan.chosen = folder
            break
        scan.skipped.append((folder, problem))
    return scan


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The newest complete checkpoint of a run, or None (:func:`scan_checkpoints`)."""
    return scan_checkpoints(Path(run_dir)).chosen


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
    """Load a checkpoint's weights, optimiser states and other torch variables (SAC's entropy
    coefficient, which ``set_parameters`` leaves out) into ``model``, its normalisation into ``venv``,
    and its step count (``state``, its ``state.json``); an off-policy replay buffer is left to the caller."""
    _, parameters, variables = load_from_zip_file(str(checkpoint / "model.zip"), load_data=False, device="cpu")
    model.set_parameters(parameters, exact_match=True, device="cpu")
    for name, value in (variables or {}).items():
        if value is not None:
            target = model
            for part in name.split("."):
                target = getattr(target, part)
            target.data = value.data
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
                target = getattr(buffer, name)
                if target.shape != data[name].shape:
                    raise RunError(
                        f"{path}: {name} has shape {data[name].shape}, the run's replay buffer {target.shape}"
                    )
                target[...] = data[name]
        buffer.pos, buffer.full = int(data["pos"]), bool(data["full"])


# --------------------------------------------------------------------------- PPO's exact state
def _wrapper(venv: VecEnv, kind: type) -> Any:
    """The first wrapper of ``kind`` in the chain ``venv``, ``venv.venv`` ... (None if none)."""
    while venv is not None:
        if isinstance(venv, kind):
            return venv
        venv = getattr(venv, "venv", None)
    return None


def resume_state(model: PPO, venv: VecNormalize) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Everything besides the weights, optimiser and normalisation statistics that PPO's next rollout
    depends on, at a rollout boundary: the env's full state (:meth:`asvdock.envs.sb3.SB3VecEnv.get_state`),
    the monitor's episode accumulators, VecNormalize's discounted returns and last observations and
    rewards, the model's last observations and episode starts, and the global generators of torch,
    numpy and Python with the action space's: ``(arrays, meta)``, arrays by name and JSON-ready data."""
    from asvdock.envs.sb3 import SB3VecEnv

    env_arrays, env_meta = _wrapper(venv, SB3VecEnv).get_state()
    arrays = {f"env.{name}": value for name, value in env_arrays.items()}
    monitor = _wrapper(venv, VecMonitor)
    if monitor is not None:
        arrays["monitor.episode_returns"] = monitor.episode_returns
        arrays["monitor.episode_lengths"] = monitor.episode_lengths
    for name in ("returns", "old_obs", "old_reward"):
        value = getattr(venv, name, None)
        if isinstance(value, np.ndarray):
            arrays[f"normalisation.{name}"] = value
    for name in ("_last_obs", "_last_episode_starts", "_last_original_obs"):
        value = getattr(model, name, None)
        if isinstance(value, np.ndarray):
            arrays[f"model.{name}"] = value
    arrays["rng.torch"] = torch.get_rng_state().numpy()
    numpy_state = np.random.get_state(legacy=False)
    arrays["rng.numpy_key"] = np.asarray(numpy_state["state"]["key"])
    python_state = random.getstate()
    meta = {
        "format": 1,
        "num_timesteps": int(model.num_timesteps),
        "env": env_meta,
        "monitor_episode_count": int(monitor.episode_count) if monitor is not None else None,
        "model": {
            "_n_updates": int(model._n_updates),
            "_episode_num": int(model._episode_num),
            "ep_info_buffer": _episodes(model.ep_info_buffer),
            "ep_success_buffer": _episodes(model.ep_success_buffer),
        },
        "rng": {
            "numpy": {
                "bit_generator": numpy_state["bit_generator"],
                "pos": int(numpy_state["state"]["pos"]),
                "has_gauss": int(numpy_state["has_gauss"]),
                "gauss": float(numpy_state["gauss"]),
            },
            "python": [python_state[0], list(python_state[1]), python_state[2]],
            "action_space": _space_generator(model.action_space),
        },
    }
    for name, value in arrays.items():
        if value.dtype.hasobject:
            raise TypeError(f"resume state: {name} is an object array, which cannot be saved without pickle")
    return arrays, meta


def _episodes(buffer: Any) -> list[Any] | None:
    """A deque of SB3's episode infos (or successes) as JSON-ready data."""
    if buffer is None:
        return None
    plain = lambda value: value.item() if isinstance(value, np.generic) else value  # noqa: E731
    return [{key: plain(v) for key, v in item.items()} if isinstance(item, dict) else plain(item) for item in buffer]


def _space_generator(space: Any) -> dict[str, Any] | None:
    generator = getattr(space, "_np_random", None)
    return generator.bit_generator.state if isinstance(generator, np.random.Generator) else None


def save_resume_state(model: PPO, venv: VecNormalize, folder: Path) -> None:
    """Write :func:`resume_state` as ``folder/resume_state.npz`` and ``folder/resume_state.json``."""
    arrays, meta = resume_state(model, venv)
    with (folder / RESUME_ARRAYS).open("wb") as stream:
        np.savez(stream, **arrays)
    (folder / RESUME_STATE).write_text(json.dumps(meta))


def has_resume_state(checkpoint: Path) -> bool:
    """Whether a checkpoint holds PPO's exact state (checkpoints written before it do not)."""
    return (checkpoint / RESUME_STATE).is_file() and (checkpoint / RESUME_ARRAYS).is_file()


def restore_resume_state(model: PPO, venv: VecNormalize, checkpoint: Path) -> None:
    """Load :func:`save_resume_state`'s files into a model and env built from the run's config, so that
    ``learn(reset_num_timesteps=False)`` continues without resetting the env and draws exactly what the
    uninterrupted run would: call it last before ``learn`` (it sets the global generators)."""
    from asvdock.envs.sb3 import SB3VecEnv

    path = checkpoint / RESUME_STATE
    try:
        meta = json.loads(path.read_text())
        with np.load(checkpoint / RESUME_ARRAYS, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        if meta.get("format") != 1:
            raise ValueError(f"format {meta.get('format')!r}, this version reads 1")
        if meta["num_timesteps"] != model.num_timesteps:
            raise ValueError(
                f"written at step {meta['num_timesteps']}, the checkpoint's model at {model.num_timesteps}"
            )
        env_arrays = {name[4:]: value for name, value in arrays.items() if name.startswith("env.")}
        _wrapper(venv, SB3VecEnv).set_state(env_arrays, meta["env"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise RunError(f"{path}: PPO's resume state cannot be restored ({type(error).__name__}: {error})") from error
    monitor = _wrapper(venv, VecMonitor)
    if monitor is not None and "monitor.episode_returns" in arrays:
        monitor.episode_returns = arrays["monitor.episode_returns"].copy()
        monitor.episode_lengths = arrays["monitor.episode_lengths"].copy()
        monitor.episode_count = int(meta["monitor_episode_count"])
    for name in ("returns", "old_obs", "old_reward"):
        if f"normalisation.{name}" in arrays:
            setattr(venv, name, arrays[f"normalisation.{name}"].copy())
    for name in ("_last_obs", "_last_episode_starts", "_last_original_obs"):
        setattr(model, name, arrays[f"model.{name}"].copy() if f"model.{name}" in arrays else None)
    from collections import deque

    saved = meta["model"]
    model._n_updates, model._episode_num = int(saved["_n_updates"]), int(saved["_episode_num"])
    for name in ("ep_info_buffer", "ep_success_buffer"):
        if saved[name] is not None:
            setattr(model, name, deque(saved[name], maxlen=model._stats_window_size))
    rng = meta["rng"]
    if rng["action_space"] is not None:
        generator = np.random.Generator(getattr(np.random, rng["action_space"]["bit_generator"])())
        generator.bit_generator.state = rng["action_space"]
        model.action_space._np_random = generator
    version, internal, gauss = rng["python"]
    random.setstate((version, tuple(internal), gauss))
    numpy_state = rng["numpy"]
    np.random.set_state(
        {
            "bit_generator": numpy_state["bit_generator"],
            "state": {"key": arrays["rng.numpy_key"].astype(np.uint32), "pos": numpy_state["pos"]},
            "has_gauss": numpy_state["has_gauss"],
            "gauss": numpy_state["gauss"],
        }
    )
    torch.set_rng_state(torch.from_numpy(arrays["rng.torch"].copy()))


def _file_entry(path: Path) -> dict[str, Any]:
    return {"bytes": path.stat().st_size, "sha256": file_sha256(path)}


def _fsync_tree(folder: Path) -> None:
    """Sync every file of ``folder``, then the folder itself (its entries)."""
    for item in folder.iterdir():
        with item.open("rb") as stream:
            os.fsync(stream.fileno())
    _fsync_directory(folder)


def _fsync_directory(folder: Path) -> None:
    descriptor = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


# --------------------------------------------------------------------------- the lock of a run
class RunLock:
    """An exclusive lock on a run directory, so that two processes never write into one run.

    ``DIR/train.lock`` is held with ``fcntl.flock``, which the kernel releases when its process ends
    however it ends, so the lock of a killed run is stale by construction and the next taker takes it
    over; the file holds the pid of its holder, for the message a second writer gets. A file left
    by a killed run is kept as it is until the lock is :meth:`claim`-ed, so that a command which only
    looks (and then refuses) changes nothing; the holder removes the file when it releases the lock.
    """

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_FILE
        self.descriptor: int | None = None
        self.created = self.claimed = False
        self.stale_pid: int | None = None
        """The pid in a lock file that was left behind by a process which ended without releasing it."""

    def acquire(self) -> RunLock:
        """Take the lock, or raise :class:`RunLockedError` naming the process that holds it."""
        while True:
            created = False
            try:
                descriptor = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
                created = True
            except FileExistsError:
                try:
                    descriptor = os.open(self.path, os.O_RDWR)
                except FileNotFoundError:
                    continue  # released in between: try again
            try:
                fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_pid(descriptor)
                os.close(descriptor)
                who = f"process {holder}" if holder else "another process"
                raise RunLockedError(
                    f"{self.run_dir} is in use: {who} is training into it (lock {self.path}); "
                    "wait for it to finish or stop it, then resume"
                ) from None
            try:
                same = os.fstat(descriptor).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # its holder removed the file between our open and our lock
                os.close(descriptor)
                continue
            self.descriptor, self.created = descriptor, created
            if not created:
                self.stale_pid = _read_pid(descriptor)
            if created:
                self.claim()
            return self

    def claim(self) -> None:
        """Write this process's pid into the lock file (the holder is now about to change the run)."""
        if self.descriptor is None or self.claimed:
            return
        os.ftruncate(self.descriptor, 0)
        os.pwrite(self.descriptor, f"{os.getpid()}\n".encode(), 0)
        os.fsync(self.descriptor)
        self.claimed = True

    def release(self) -> None:
        """Give the lock up; the file is removed unless it was there before and never claimed."""
        if self.descriptor is None:
            return
        if self.created or self.claimed:
            try:
                if os.stat(self.path).st_ino == os.fstat(self.descriptor).st_ino:
                    os.unlink(self.path)
            except FileNotFoundError:
                pass
        os.close(self.descriptor)
        self.descriptor = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc_info: object) -> None:
        self.release()


def _read_pid(descriptor: int) -> int | None:
    try:
        text = os.pread(descriptor, 64, 0).decode(errors="replace").strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None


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
