"""A resumed PPO run is the uninterrupted run bit for bit: killed after a checkpoint (in the process,
or with SIGKILL) or trained to fewer steps and extended, it ends with the same agent tensors and
normalisation statistics (asvdock.rl.checkpoints.save_resume_state, asvdock.envs.sb3.SB3VecEnv.get_state)."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file
from stable_baselines3.common.save_util import load_from_zip_file

import asvdock.rl.callbacks
import asvdock.rl.checkpoints
from asvdock.envs import DockingVectorEnv
from asvdock.envs.sb3 import SB3VecEnv
from asvdock.rl.checkpoints import MANIFEST, RESUME_ARRAYS, RESUME_STATE, checkpoint_problem
from asvdock.rl.runner import resume, train
from asvdock.sim.phase import load_phase
from training_helpers import tiny_config

STEPS, EVERY, N_ENVS = 4096, 1024, 8
"""Rollouts of 8 x 64 = 512 steps: checkpoints at 1024, 2048 and 3072, the final one at 4096."""
MIDDLE = "step-000000002048"


def _config(steps: int = STEPS):
    return tiny_config(steps=steps, n_envs=N_ENVS, checkpoint_every=EVERY)


class _CrashError(Exception):
    """What the interrupted run dies of, right after its checkpoint at 2048."""


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted run, every checkpoint kept."""
    run = tmp_path_factory.mktemp("uninterrupted") / "run"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(asvdock.rl.checkpoints, "CHECKPOINTS_KEPT", 10)
        train(_config(), run, progress=False)
    return run


def _assert_same_agent(run: Path, reference: Path) -> None:
    ours, theirs = load_file(str(run / "agent.safetensors")), load_file(str(reference / "agent.safetensors"))
    assert ours.keys() == theirs.keys()
    different = [name for name in ours if not torch.equal(ours[name], theirs[name])]
    assert different == [], f"tensors that differ from the uninterrupted run's: {different}"


def _last_checkpoint(run: Path) -> Path:
    return run / "checkpoints" / (run / "checkpoints" / "latest").read_text().strip()


def _assert_same_normalisation(run: Path, reference: Path) -> None:
    ours, theirs = _last_checkpoint(run), _last_checkpoint(reference)
    assert ours.name == theirs.name == f"step-{STEPS:012d}"
    assert json.loads((ours / "normalisation.json").read_text()) == json.loads(
        (theirs / "normalisation.json").read_text()
    )


def _assert_same_checkpoint(ours: Path, theirs: Path) -> None:
    """Two checkpoints at one step hold the same weights, optimiser, statistics and resume state (the
    episode infos' wall-clock times aside)."""
    _, ours_parameters, _ = load_from_zip_file(str(ours / "model.zip"), load_data=False, device="cpu")
    _, theirs_parameters, _ = load_from_zip_file(str(theirs / "model.zip"), load_data=False, device="cpu")
    for part in ("policy", "policy.optimizer"):
        _assert_nested_equal(ours_parameters[part], theirs_parameters[part])
    for name in ("normalisation.json",):
        assert json.loads((ours / name).read_text()) == json.loads((theirs / name).read_text())
    with (
        np.load(ours / RESUME_ARRAYS, allow_pickle=False) as a,
        np.load(theirs / RESUME_ARRAYS, allow_pickle=False) as b,
    ):
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    meta_ours, meta_theirs = (json.loads((folder / RESUME_STATE).read_text()) for folder in (ours, theirs))
    for meta in (meta_ours, meta_theirs):
        meta["model"]["ep_info_buffer"] = [(e["r"], e["l"]) for e in meta["model"]["ep_info_buffer"]]
    assert meta_ours == meta_theirs


def _assert_nested_equal(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _assert_nested_equal(a[key], b[key])
    elif isinstance(a, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _assert_nested_equal(x, y)
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b)
    else:
        assert a == b


def _crashed_after_middle(run: Path) -> None:
    original = asvdock.rl.callbacks.save_checkpoint
    written = []

    def save_then_crash(*args, **kwargs):
        written.append(original(*args, **kwargs))
        if written[-1].name == MIDDLE:
            raise _CrashError

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(asvdock.rl.callbacks, "save_checkpoint", save_then_crash)
        with pytest.raises(_CrashError):
            train(_config(), run, progress=False)
    assert not (run / "agent.safetensors").exists()


@pytest.mark.parametrize(
    "phase",
    [
        "LP1-eta",
        {"shielded": True},  # LP3 with the contact shield (its own generator and per-vessel state)
        {"disturbances": {"wind_speed": 5.0, "gust_sigma": 1.0, "current_sigma": 0.1, "wave_height": 0.5}},
        {  # the sensors, the observer and the estimate's f_a rate (LP3 observes no f_a: LP1-a's SV2 does)
            "observations": ["SV2"],
            "sensing": {
                "gnss_sigma_m": 0.5,
                "gnss_bias_sigma_m": 0.3,
                "gnss_dropout_probability": 0.05,
                "heading_sigma_deg": 0.5,
                "heading_bias_sigma_deg": 0.2,
            },
        },
    ],
    ids=["LP1-eta", "LP3-shielded", "LP3-disturbed", "LP3-sensing"],
)
def test_an_env_restored_from_its_state_steps_exactly_as_the_original(phase):
    if isinstance(phase, dict):
        phase = load_phase("LP3", overrides=phase)

    def make() -> SB3VecEnv:
        return SB3VecEnv(DockingVectorEnv(N_ENVS, phase=phase, max_episode_steps=40))

    original = make()
    original.seed(3)
    original.reset()
    rng = np.random.default_rng(0)
    width = original.action_space.shape[0]
    for _ in range(57):  # mid-episode, after a first round of resets
        original.step(rng.uniform(-1, 1, (N_ENVS, width)))
    arrays, meta = original.get_state()
    stream = io.BytesIO()
    np.savez(stream, **arrays)
    stream.seek(0)
    with np.load(stream, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    restored = make()
    restored.seed(99)  # overwritten by the state
    restored.set_state(arrays, json.loads(json.dumps(meta)))
    for _ in range(150):
        actions = rng.uniform(-1, 1, (N_ENVS, width))
        (obs_a, reward_a, done_a, info_a), (obs_b, reward_b, done_b, info_b) = (
            env.step(actions) for env in (original, restored)
        )
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(reward_a, reward_b)
        np.testing.assert_array_equal(done_a, done_b)
        for a, b in zip(info_a, info_b, strict=True):
            assert a.keys() == b.keys() and all(np.array_equal(a[key], b[key]) for key in a)


def test_a_ppo_checkpoint_lists_its_resume_state_in_its_manifest(reference):
    checkpoint = reference / "checkpoints" / MIDDLE
    files = json.loads((checkpoint / MANIFEST).read_text())["files"]
    assert {RESUME_ARRAYS, RESUME_STATE} <= set(files)
    assert checkpoint_problem(checkpoint) is None
    with np.load(checkpoint / RESUME_ARRAYS, allow_pickle=False) as data:
        assert {"env.simulator.eta", "env.simulator.elapsed", "normalisation.returns", "model._last_obs"} <= set(
            data.files
        )
        assert data["env.simulator.elapsed"].any()  # mid-episode: the resume must not start new ones


def test_a_run_that_crashed_after_a_checkpoint_resumes_to_the_uninterrupted_runs_agent(reference, tmp_path, capsys):
    run = tmp_path / "run"
    _crashed_after_middle(run)
    resume(run, progress=False)
    assert f"from checkpoints/{MIDDLE}" in capsys.readouterr().err
    _assert_same_agent(run, reference)
    _assert_same_normalisation(run, reference)


def test_a_run_trained_to_fewer_steps_and_extended_equals_the_uninterrupted_run(reference, tmp_path):
    run = tmp_path / "run"
    train(_config(steps=2048), run, progress=False)
    # its final checkpoint (after learn returned) holds what the uninterrupted run's checkpoint at the
    # same rollout boundary holds, as a kill would leave it
    _assert_same_checkpoint(run / "checkpoints" / MIDDLE, reference / "checkpoints" / MIDDLE)
    resume(run, progress=False, steps=STEPS)
    _assert_same_agent(run, reference)
    _assert_same_normalisation(run, reference)


def test_a_checkpoint_without_resume_state_still_resumes_with_the_segment_seed(reference, tmp_path):
    run = tmp_path / "run"
    _crashed_after_middle(run)
    checkpoint = run / "checkpoints" / MIDDLE
    for name in (RESUME_ARRAYS, RESUME_STATE):  # as a checkpoint written before the resume state
        (checkpoint / name).unlink()
    manifest = json.loads((checkpoint / MANIFEST).read_text())
    manifest["files"] = {k: v for k, v in manifest["files"].items() if k not in (RESUME_ARRAYS, RESUME_STATE)}
    (checkpoint / MANIFEST).write_text(json.dumps(manifest))
    resume(run, progress=False)
    ours, theirs = load_file(str(run / "agent.safetensors")), load_file(str(reference / "agent.safetensors"))
    assert not all(torch.equal(ours[name], theirs[name]) for name in ours)  # fresh episodes, another seed


_CLI_CONFIG = (
    f'phase = "LP1-eta"\nalgo = "ppo"\nsteps = {STEPS}\nseed = 0\nn_envs = {N_ENVS}\ncheckpoint_every = {EVERY}\n'
    "max_episode_steps = 200\n[net_arch]\npi = [16, 16]\nvf = [16, 16]\n"
    "[hyperparameters]\nn_steps = 64\nbatch_size = 128\nn_epochs = 2\n"
)


def test_sigkill_after_a_checkpoint_then_resume_equals_the_uninterrupted_run(reference, tmp_path):
    run, config = tmp_path / "run", tmp_path / "train.toml"
    config.write_text(_CLI_CONFIG)
    base = [sys.executable, "-m", "asvdock.cli", "train", "--no-progress"]
    environment = {**os.environ, "OMP_NUM_THREADS": "1"}
    with (tmp_path / "stderr.txt").open("w") as stderr:
        process = subprocess.Popen(
            [*base, "--config", str(config), "--out", str(run)],
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            env=environment,
        )
    pointer = run / "checkpoints" / "latest"
    deadline = time.monotonic() + 300
    while process.poll() is None and time.monotonic() < deadline and not pointer.exists():
        time.sleep(0.001)
    assert process.poll() is None, "the run finished before its first checkpoint could be awaited"
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert not (run / "agent.safetensors").exists()
    killed_at = pointer.read_text().strip()
    final = subprocess.run([*base, "--resume", str(run)], capture_output=True, text=True, env=environment)
    assert final.returncode == 0, final.stderr
    assert f"from checkpoints/{killed_at}" in final.stderr
    _assert_same_agent(run, reference)
    _assert_same_normalisation(run, reference)
