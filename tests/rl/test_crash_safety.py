"""Crash-safe training runs: complete-or-absent checkpoints, resume from the newest complete one, the
run directory's lock, config errors found before anything is written, exact restores, and SIGKILL at
seeded random moments (asvdock.rl.checkpoints, asvdock.rl.runner)."""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.save_util import load_from_zip_file
from typer.testing import CliRunner

import asvdock.rl.callbacks
import asvdock.rl.checkpoints
from asvdock.agents.files import load_agent
from asvdock.cli import app
from asvdock.rl.checkpoints import (
    LOCK_FILE,
    RunError,
    RunLock,
    RunLockedError,
    checkpoint_folders,
    checkpoint_problem,
    prune_checkpoints,
    scan_checkpoints,
)
from asvdock.rl.config import algorithm_parameters, load_train_config
from asvdock.rl.runner import resume, train
from asvdock.util.config import ConfigError
from training_helpers import tiny_config

STEPS = 768
"""Total of the interrupted runs: checkpoints at 256 and 512 (every 256, one PPO rollout), final at 768."""
FIRST, SECOND = "step-000000000256", "step-000000000512"


class _CrashError(Exception):
    """What the interrupted runs die of, right after a checkpoint."""


def _interrupted_run(run: Path, algo: str = "ppo", checkpoints: int = 2) -> Path:
    """A run of STEPS that stopped right after its ``checkpoints``-th checkpoint (no agent file)."""
    original = asvdock.rl.callbacks.save_checkpoint
    written = []

    def save_then_crash(*args, **kwargs):
        written.append(original(*args, **kwargs))
        if len(written) == checkpoints:
            raise _CrashError

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(asvdock.rl.callbacks, "save_checkpoint", save_then_crash)
        patch.setattr(asvdock.rl.checkpoints, "CHECKPOINTS_KEPT", 10)
        with pytest.raises(_CrashError):
            train(tiny_config(algo, steps=STEPS, checkpoint_every=256), run, progress=False)
    assert [folder.name for folder in checkpoint_folders(run)] == [SECOND, FIRST][2 - checkpoints :]
    assert not (run / LOCK_FILE).exists()  # released however the process left the run
    return run


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory) -> Path:
    return _interrupted_run(tmp_path_factory.mktemp("ppo") / "run")


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory) -> Path:
    return _interrupted_run(tmp_path_factory.mktemp("sac") / "run", algo="sac")


@pytest.fixture
def run(ppo_run, tmp_path, monkeypatch) -> Path:
    """A fresh copy of the interrupted PPO run; nothing is pruned, so older files can be compared after."""
    monkeypatch.setattr(asvdock.rl.checkpoints, "CHECKPOINTS_KEPT", 10)
    return Path(shutil.copytree(ppo_run, tmp_path / "run"))


def _snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file under ``folder``: its bytes and modification time."""
    return {
        str(path.relative_to(folder)): (path.read_bytes(), path.stat().st_mtime_ns)
        for path in sorted(folder.rglob("*"))
        if path.is_file()
    }


def _older_files(run: Path) -> dict[str, tuple[bytes, int]]:
    """The files a resume from FIRST must leave as they are: FIRST and segment 0's monitor file."""
    files = {f"checkpoints/{FIRST}/{k}": v for k, v in _snapshot(run / "checkpoints" / FIRST).items()}
    monitor = run / "monitor" / "segment-0.monitor.csv"
    files["monitor/segment-0.monitor.csv"] = (monitor.read_bytes(), monitor.stat().st_mtime_ns)
    return files


def _assert_complete_run(run: Path, steps: int = STEPS) -> None:
    assert load_agent(run / "agent.safetensors").metadata["trained_steps"] == steps
    folders = checkpoint_folders(run)
    assert folders and all(checkpoint_problem(folder) is None for folder in folders)
    assert (run / "checkpoints" / "latest").read_text() == folders[0].name
    assert not list((run / "checkpoints").glob(".tmp-*")) and not (run / LOCK_FILE).exists()


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _remove_state(run: Path) -> str:
    (run / "checkpoints" / SECOND / "state.json").unlink()
    return f"skipped checkpoints/{SECOND}: state.json is missing"


def _remove_folder(run: Path) -> str:
    shutil.rmtree(run / "checkpoints" / SECOND)
    return f"checkpoints/latest names {SECOND}, whose folder is missing"


def _truncate_model(run: Path) -> str:
    _truncate(run / "checkpoints" / SECOND / "model.zip")
    return f"skipped checkpoints/{SECOND}: model.zip is truncated ("


def _truncate_state(run: Path) -> str:
    _truncate(run / "checkpoints" / SECOND / "state.json")
    return f"skipped checkpoints/{SECOND}: state.json is truncated ("


def _truncate_manifest(run: Path) -> str:
    _truncate(run / "checkpoints" / SECOND / "manifest.json")
    return f"skipped checkpoints/{SECOND}: manifest.json is unreadable or truncated"


def _corrupt_normalisation(run: Path) -> str:
    path = run / "checkpoints" / SECOND / "normalisation.json"
    path.write_text(path.read_text().replace("0", "1", 1))
    return f"skipped checkpoints/{SECOND}: normalisation.json does not match its SHA-256"


def _empty_latest_and_missing_state(run: Path) -> str:
    (run / "checkpoints" / "latest").write_text("")
    _remove_state(run)
    return "checkpoints/latest is empty"


@pytest.mark.parametrize(
    "fault",
    [
        _remove_state,
        _remove_folder,
        _truncate_model,
        _truncate_state,
        _truncate_manifest,
        _corrupt_normalisation,
        _empty_latest_and_missing_state,
    ],
)
def test_a_broken_newest_checkpoint_is_skipped_and_the_older_one_resumed(run, fault, capsys):
    message = fault(run)
    older = _older_files(run)
    broken = _snapshot(run / "checkpoints" / SECOND) if (run / "checkpoints" / SECOND).exists() else None

    resume(run, progress=False)

    err = capsys.readouterr().err
    assert message in err
    assert f"resuming {run} from checkpoints/{FIRST} (256 steps)" in err
    assert _older_files(run) == older  # bytes and mtimes of the older checkpoint and monitor file
    if broken is not None:  # set aside, not deleted
        assert _snapshot(run / "checkpoints" / "broken" / SECOND) == broken
    assert json.loads((run / "checkpoints" / SECOND / "state.json").read_text())["segment"] == 1
    _assert_complete_run(run)
    assert sorted(p.name for p in (run / "monitor").glob("*.csv")) == ["segment-0.monitor.csv", "segment-1.monitor.csv"]


def test_an_empty_latest_pointer_does_not_hide_a_complete_checkpoint(run, capsys):
    (run / "checkpoints" / "latest").write_text("")
    older = _older_files(run)
    resume(run, progress=False)
    err = capsys.readouterr().err
    assert "checkpoints/latest is empty" in err and f"from checkpoints/{SECOND} (512 steps)" in err
    assert _older_files(run) == older
    _assert_complete_run(run)


def test_without_a_complete_checkpoint_resume_refuses_and_changes_nothing(run):
    (run / "checkpoints" / FIRST / "state.json").unlink()
    _truncate(run / "checkpoints" / SECOND / "model.zip")
    (run / "checkpoints" / ".tmp-step-000000000768-1").mkdir()  # what a kill during a checkpoint leaves
    (run / LOCK_FILE).write_text("999999999\n")  # and a stale lock
    before = _snapshot(run)

    result = CliRunner().invoke(app, ["train", "--resume", str(run), "--no-progress"])

    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in result.output
    assert "no complete checkpoint" in lines[0] and "nothing was changed" in lines[0]
    assert f"{FIRST}: state.json is missing" in lines[0] and f"{SECOND}: model.zip is truncated" in lines[0]
    assert _snapshot(run) == before
    assert (run / "checkpoints" / ".tmp-step-000000000768-1").is_dir()
    with pytest.raises(RunError, match="no complete checkpoint"):
        resume(run, progress=False)
    assert _snapshot(run) == before


def test_a_run_killed_before_its_first_checkpoint_trains_again_beside_its_files(run, capsys):
    shutil.rmtree(run / "checkpoints")
    monitor = (run / "monitor" / "segment-0.monitor.csv").read_bytes()
    resume(run, progress=False)
    assert "no checkpoint yet" in capsys.readouterr().err
    assert (run / "monitor" / "segment-0.monitor.csv").read_bytes() == monitor
    _assert_complete_run(run)


def test_a_finished_run_with_a_broken_final_checkpoint_is_left_as_it_is(run, capsys):
    resume(run, progress=False)
    (run / "checkpoints" / "step-000000000768" / "state.json").unlink()
    before = _snapshot(run)
    assert resume(run, progress=False) == run / "agent.safetensors"
    err = capsys.readouterr().err
    assert "is finished" in err and "step-000000000768: state.json is missing" in err
    assert _snapshot(run) == before


def _crash_on_second(monkeypatch, module, name: str) -> None:
    """Make ``module.name`` raise on its second call, as a kill at that point of a checkpoint would."""
    original, calls = getattr(module, name), []

    def crash(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise _CrashError
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, crash)


def test_a_checkpoint_cut_off_while_written_leaves_its_temporary_folder_only(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    with monkeypatch.context() as patch:
        _crash_on_second(patch, asvdock.rl.checkpoints, "_fsync_tree")  # files written, not yet renamed
        with pytest.raises(_CrashError):
            train(tiny_config(steps=STEPS, checkpoint_every=256), run, progress=False)
    assert [p.name for p in checkpoint_folders(run)] == [FIRST]
    assert [p.name for p in (run / "checkpoints").glob(".tmp-*")] == [f".tmp-{SECOND}-{os.getpid()}"]
    resume(run, progress=False)
    err = capsys.readouterr().err
    assert f"removed checkpoints/.tmp-{SECOND}" in err and f"from checkpoints/{FIRST}" in err
    _assert_complete_run(run)


def test_a_crash_between_the_rename_and_the_pointer_resumes_from_the_renamed_checkpoint(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    with monkeypatch.context() as patch:
        _crash_on_second(patch, asvdock.rl.checkpoints, "write_text_atomically")  # latest not updated
        with pytest.raises(_CrashError):
            train(tiny_config(steps=STEPS, checkpoint_every=256), run, progress=False)
    assert (run / "checkpoints" / "latest").read_text() == FIRST
    assert checkpoint_problem(run / "checkpoints" / SECOND) is None
    resume(run, progress=False)
    assert f"from checkpoints/{SECOND} (512 steps)" in capsys.readouterr().err
    _assert_complete_run(run)


def test_training_a_finished_run_further_keeps_its_earlier_agent(run, capsys):
    resume(run, progress=False)
    earlier = (run / "agent.safetensors").read_bytes()
    resume(run, progress=False, steps=1024)
    assert "kept as agent.step-000000000768.safetensors" in capsys.readouterr().err
    assert (run / "agent.step-000000000768.safetensors").read_bytes() == earlier
    _assert_complete_run(run, 1024)


def test_a_checkpoint_from_before_manifests_is_checked_by_its_files(run):
    checkpoint = run / "checkpoints" / SECOND
    (checkpoint / "manifest.json").unlink()
    assert checkpoint_problem(checkpoint) is None
    assert scan_checkpoints(run).chosen == checkpoint
    _truncate(checkpoint / "model.zip")
    assert checkpoint_problem(checkpoint).startswith("model.zip is truncated or corrupted")
    (checkpoint / "state.json").unlink()
    assert checkpoint_problem(checkpoint) == "state.json is missing (and there is no manifest.json)"


def test_pruning_keeps_a_complete_checkpoint_until_two_newer_complete_ones_exist(run, monkeypatch):
    monkeypatch.setattr(asvdock.rl.checkpoints, "CHECKPOINTS_KEPT", 2)
    folder = run / "checkpoints"
    (folder / SECOND / "state.json").unlink()  # broken
    shutil.copytree(folder / FIRST, folder / "step-000000000768")
    prune_checkpoints(run, folder / "step-000000000768")
    assert {p.name for p in checkpoint_folders(run)} == {FIRST, SECOND, "step-000000000768"}
    shutil.copytree(folder / FIRST, folder / "step-000000001024")
    prune_checkpoints(run, folder / "step-000000001024")
    assert {p.name for p in checkpoint_folders(run)} == {"step-000000000768", "step-000000001024"}


# --------------------------------------------------------------------------- the lock
def test_a_second_writer_is_refused_while_the_lock_is_held(run, tmp_path):
    before = _snapshot(run)
    with RunLock(run):
        with pytest.raises(RunLockedError, match=f"process {os.getpid()} is training into it"):
            resume(run, progress=False)
        fresh = tmp_path / "fresh"
        fresh.mkdir()
        with RunLock(fresh), pytest.raises(RunLockedError, match="in use"):
            train(tiny_config(steps=256), fresh, progress=False)
        with pytest.raises(RunLockedError, match="in use"):  # a run in use is named so, not "already holds a run"
            train(tiny_config(steps=256), run, progress=False)
    assert _snapshot(run) == before and not (fresh / "config.json").exists()


def test_the_lock_of_another_live_process_refuses_the_cli(run):
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, os, sys, time\n"
            f"fd = os.open({str(run / LOCK_FILE)!r}, os.O_RDWR | os.O_CREAT)\n"
            "fcntl.flock(fd, fcntl.LOCK_EX)\n"
            "os.write(fd, f'{os.getpid()}\\n'.encode())\n"
            "print('held', flush=True)\n"
            "time.sleep(60)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        result = CliRunner().invoke(app, ["train", "--resume", str(run), "--no-progress"])
        assert result.exit_code == 2 and f"process {holder.pid} is training into it" in result.output
        assert "Traceback" not in result.output
    finally:
        holder.kill()
        holder.wait()


def test_a_stale_lock_of_a_dead_process_is_taken_over(run, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (run / LOCK_FILE).write_text(f"{dead.pid}\n")
    resume(run, progress=False)
    assert f"left by process {dead.pid}, which has ended" in capsys.readouterr().err
    _assert_complete_run(run)
    (run / LOCK_FILE).write_text(f"{dead.pid}\n")  # killed after its agent was written
    resume(run, progress=False)
    assert "is finished" in capsys.readouterr().err
    _assert_complete_run(run)


# --------------------------------------------------------------------------- config errors
def _cli_train(*args: str):
    result = CliRunner().invoke(app, ["train", *args, "--no-progress"])
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2, result.output
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in result.output
    return lines[0]


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("[hyperparameters]\nlearning_rat = 1e-3\n", "hyperparameters.learning_rat: not a parameter of"),
        ("learning_rat = 1e-3\n", "did you mean 'learning_rate' in the [hyperparameters] table"),
        ('steps = "lots"\n', "bad.toml: steps: must be a whole number, got 'lots'"),
        ('n_envs = "four"\n', "bad.toml: n_envs: must be a whole number, got 'four'"),
        ("steps = 0\n", "bad.toml: steps: must be at least 1, got 0"),
        ("keep_agents = 1\n", "bad.toml: keep_agents: must be true or false, got 1"),
        ('preset = "fats"\n', "bad.toml: preset: did you mean 'fast'? expected one of thesis, fast"),
        ("[hyperparameters]\nn_steps = 1.5\n", "hyperparameters.n_steps: expected an integer, got 1.5"),
        ("[hyperparameters]\nseed = 3\n", "hyperparameters.seed: set by asvdock"),
        ("[hyperparameters]\nbatch_size = 1\n", "Stable-Baselines3's PPO refuses the settings"),
        ('phase = "LP9"\n', "unknown phase 'LP9'"),
    ],
)
def test_a_config_error_is_one_line_and_writes_nothing(tmp_path, toml, message):
    config = tmp_path / "bad.toml"
    defaults = {"phase": '"LP1-eta"', "steps": "256", "n_envs": "4"}
    config.write_text("".join(f"{k} = {v}\n" for k, v in defaults.items() if not toml.startswith(k)) + toml)
    line = _cli_train("--config", str(config), "--out", str(tmp_path / "out" / "run"))
    assert message in line
    assert not (tmp_path / "out").exists()


def test_the_typo_suggests_the_closest_name_and_a_fixed_config_then_trains(tmp_path):
    config = tmp_path / "c.toml"
    body = 'phase = "LP1-eta"\nsteps = 256\nn_envs = 4\nmax_episode_steps = 200\n[net_arch]\npi = [16]\nvf = [16]\n'
    config.write_text(body + "[hyperparameters]\nn_steps = 64\nbatch_size = 128\nlearning_rat = 1e-3\n")
    line = _cli_train("--config", str(config), "--out", str(tmp_path / "run"))
    assert "did you mean 'learning_rate'?" in line and not (tmp_path / "run").exists()
    config.write_text(body + "[hyperparameters]\nn_steps = 64\nbatch_size = 128\nlearning_rate = 1e-3\n")
    result = CliRunner().invoke(
        app, ["train", "--config", str(config), "--out", str(tmp_path / "run"), "--no-progress"]
    )
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize("algo", ["ppo", "ddpg", "td3", "sac"])
def test_hyperparameter_names_are_the_sb3_constructor_signature(algo):
    import inspect

    import stable_baselines3

    cls = getattr(stable_baselines3, algo.upper())
    expected = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env"}
    assert set(algorithm_parameters(algo)) == expected


def test_resume_refuses_a_phase_or_setting_other_than_the_runs(run, tmp_path):
    before = _snapshot(run)
    line = _cli_train("LP5", "--resume", str(run))
    assert "phase: 'LP5' differs from the run's 'LP1-eta'" in line
    assert "algo: 'sac' differs" in _cli_train("--algo", "sac", "--resume", str(run))
    config = tmp_path / "c.toml"
    config.write_text('phase = "LP1-eta"\nseed = 7\n')
    assert "seed: 7 differs from the run's 0" in _cli_train("--config", str(config), "--resume", str(run))
    assert "--out: a resumed run stays" in _cli_train("--out", str(tmp_path / "x"), "--resume", str(run))
    assert _snapshot(run) == before
    with pytest.raises(ConfigError, match="differs"):
        resume(run, progress=False, expect={"n_envs": 8})
    # the run's own phase (and a config with its own values) are fine
    config.write_text('phase = "LP1-eta"\nseed = 0\n')
    result = CliRunner().invoke(
        app, ["train", "LP1-eta", "--config", str(config), "--resume", str(run), "--no-progress"]
    )
    assert result.exit_code == 0, result.output


def test_load_train_config_refuses_wrong_types_before_training(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text('phase = "LP1-eta"\nkeep_agents = "yes"\n')
    with pytest.raises(ConfigError, match=r"c\.toml: keep_agents: must be true or false"):
        load_train_config(config).validate()


# --------------------------------------------------------------------------- exact restores
def _tensors_equal(a, b) -> None:
    """Nested state dicts (optimiser states included) are equal tensor by tensor."""
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, torch.as_tensor(b)), (a, b)
    elif isinstance(a, dict):
        assert set(a) == set(b)
        for key in a:
            _tensors_equal(a[key], b[key])
    elif isinstance(a, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _tensors_equal(x, y)
    else:
        assert a == b


class _StopError(Exception):
    pass


def _state_at_learn(monkeypatch, algorithm, run: Path) -> dict:
    """Resume ``run`` and capture the model and normalisation when ``learn`` starts, then stop."""
    captured = {}

    def capture(self, *args, **kwargs):
        captured["model"], captured["venv"] = self, self.get_env()
        raise _StopError

    monkeypatch.setattr(algorithm, "learn", capture)
    with pytest.raises(_StopError):
        resume(run, progress=False)
    return captured


def _assert_normalisation(venv, checkpoint: Path) -> None:
    saved = json.loads((checkpoint / "normalisation.json").read_text())
    np.testing.assert_array_equal(venv.obs_rms.mean, saved["obs_mean"])
    np.testing.assert_array_equal(venv.obs_rms.var, saved["obs_var"])
    assert venv.obs_rms.count == saved["obs_count"]
    assert (venv.ret_rms.mean, venv.ret_rms.var, venv.ret_rms.count) == (
        saved["ret_mean"],
        saved["ret_var"],
        saved["ret_count"],
    )


def test_a_resumed_ppo_run_starts_from_exactly_the_checkpoints_weights_optimiser_and_statistics(run, monkeypatch):
    checkpoint = run / "checkpoints" / SECOND
    captured = _state_at_learn(monkeypatch, PPO, run)
    _, params, _ = load_from_zip_file(str(checkpoint / "model.zip"), load_data=False, device="cpu")
    model = captured["model"]
    _tensors_equal(model.policy.state_dict(), params["policy"])
    _tensors_equal(model.policy.optimizer.state_dict(), params["policy.optimizer"])
    assert model.policy.optimizer.state_dict()["state"]  # the Adam moments exist, so the comparison means something
    _assert_normalisation(captured["venv"], checkpoint)


def test_a_resumed_sac_run_starts_from_exactly_the_checkpoints_state_and_replay_buffer(sac_run, tmp_path, monkeypatch):
    run = Path(shutil.copytree(sac_run, tmp_path / "run"))
    checkpoint = run / "checkpoints" / SECOND
    captured = _state_at_learn(monkeypatch, SAC, run)
    _, params, variables = load_from_zip_file(str(checkpoint / "model.zip"), load_data=False, device="cpu")
    model = captured["model"]
    _tensors_equal(model.policy.state_dict(), params["policy"])
    for name in ("actor.optimizer", "critic.optimizer", "ent_coef_optimizer"):
        optimiser = model
        for part in name.split("."):
            optimiser = getattr(optimiser, part)
        _tensors_equal(optimiser.state_dict(), params[name])
    # SB3's set_parameters leaves the entropy coefficient out: the restore sets it too
    assert not torch.equal(variables["log_ent_coef"], torch.zeros(1))
    _tensors_equal(model.log_ent_coef.detach(), variables["log_ent_coef"])
    buffer = model.replay_buffer
    with np.load(checkpoint / "replay_buffer.npz") as saved:
        assert (buffer.pos, buffer.full) == (int(saved["pos"]), bool(saved["full"])) and buffer.pos > 0
        for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
            np.testing.assert_array_equal(getattr(buffer, name), saved[name])
    _assert_normalisation(captured["venv"], checkpoint)


# --------------------------------------------------------------------------- SIGKILL
_KILL_CONFIG = (
    'phase = "LP1-eta"\nalgo = "{algo}"\nsteps = {steps}\nseed = 3\nn_envs = 4\ncheckpoint_every = 256\n'
    "max_episode_steps = 200\n[net_arch]\npi = [16, 16]\n{critic} = [16, 16]\n[hyperparameters]\n{hyperparameters}"
)
_KILL_HYPERPARAMETERS = {
    "ppo": "n_steps = 64\nbatch_size = 128\nn_epochs = 2\n",
    "sac": "learning_starts = 100\nbuffer_size = 100000\nbatch_size = 32\ngradient_steps = 1\n",  # 10 MB to write
}


def _killed_and_resumed(
    tmp_path: Path, algo: str, kills: int, steps: int, seed: int, window: float = 1.5, aimed: int = 0
) -> tuple[Path, int]:
    """Kill ``asvdock train`` at ``kills`` seeded random moments of its training, up to ``window``
    seconds after it takes the run's lock (each run after the first a ``--resume``), then resume it
    to the end; returns the run and the kills that landed. Every ``aimed``-th kill (0: none), the
    first included, is aimed at a checkpoint being written instead: it waits for a temporary
    checkpoint folder to appear, then kills within a seeded random 3 ms."""
    run, config = tmp_path / "run", tmp_path / "train.toml"
    critic = "vf" if algo == "ppo" else "qf"
    config.write_text(
        _KILL_CONFIG.format(algo=algo, steps=steps, critic=critic, hyperparameters=_KILL_HYPERPARAMETERS[algo])
    )
    base = [sys.executable, "-m", "asvdock.cli", "train", "--no-progress"]
    rng = random.Random(seed)
    landed = 0
    environment = {**os.environ, "OMP_NUM_THREADS": "1"}
    logs = []
    for attempt in range(kills):
        log = tmp_path / f"stderr-{attempt}.txt"
        logs.append(log)
        args = (
            ["--resume", str(run)] if (run / "config.json").exists() else ["--config", str(config), "--out", str(run)]
        )
        with log.open("w") as stderr:
            process = subprocess.Popen([*base, *args], stdout=subprocess.DEVNULL, stderr=stderr, env=environment)
        deadline = time.monotonic() + 120
        while process.poll() is None and time.monotonic() < deadline:  # until it holds the run's lock
            lock = run / LOCK_FILE
            if lock.exists() and lock.read_text().strip() == str(process.pid):
                break
            time.sleep(0.01)
        delay = rng.uniform(0.0, window)
        if aimed and attempt % aimed == 0:
            while process.poll() is None and not any(run.glob("checkpoints/.tmp-*")):
                time.sleep(0.0005)
            time.sleep(delay * 0.003 / window)
        else:
            time.sleep(delay)
        if process.poll() is not None:  # it finished first
            assert process.returncode == 0, log.read_text()
            break
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        landed += 1
    final = subprocess.run([*base, "--resume", str(run)], capture_output=True, text=True, env=environment)
    assert final.returncode == 0, final.stderr
    texts = [log.read_text() for log in logs] + [final.stderr]
    during_checkpoint = sum("removed checkpoints/.tmp-" in text for text in texts)
    print(f"{landed} kills landed ({during_checkpoint} while a checkpoint was being written)")
    return run, landed


def _assert_killed_run_is_complete(run: Path, steps: int) -> None:
    _assert_complete_run(run, steps)
    assert scan_checkpoints(run).skipped == []
    assert not list((run / "checkpoints").glob("broken/*"))  # a kill never leaves an incomplete step-N
    segments = sorted(int(p.name.split("-")[1].split(".")[0]) for p in (run / "monitor").glob("*.csv"))
    assert segments == list(range(len(segments)))


def test_sigkill_at_seeded_moments_then_resume_ends_with_a_complete_run(tmp_path):
    run, landed = _killed_and_resumed(tmp_path, "ppo", kills=2, steps=4096, seed=0, aimed=2)
    assert landed == 2
    _assert_killed_run_is_complete(run, 4096)


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_many_sigkills_at_seeded_moments_end_with_a_complete_run(tmp_path, algo):
    steps = 65536 if algo == "ppo" else 16384  # long enough that the kills land before it ends on a fast machine
    run, landed = _killed_and_resumed(tmp_path, algo, kills=24, steps=steps, seed=1, window=4.0, aimed=3)
    assert landed >= 20
    _assert_killed_run_is_complete(run, steps)


def test_a_config_reads_its_phase_file_from_its_own_folder(tmp_path, monkeypatch):
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "soft.toml").write_text('extends = "LP1-eta"\nname = "soft"\n')
    (folder / "c.toml").write_text('phase = "soft.toml"\nsteps = 256\n')
    monkeypatch.chdir(tmp_path)  # not the config's folder
    config = load_train_config(folder / "c.toml")
    assert config.phase == str(folder / "soft.toml")
    config.validate()
