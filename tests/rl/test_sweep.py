"""Sweep files, chunked trials and a tiny Ray Tune sweep (skipped without the sweep extra)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from asvdock.rl.sweep import chunk_targets, load_sweep_config, parse_search
from asvdock.util.config import ConfigError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "sweeps"

TINY_SWEEP = """
[train]
phase = "LP1-eta"
algo = "ppo"
steps = 2048
n_envs = 4
checkpoint_every = 512
max_episode_steps = 200
net_arch = {pi = [16, 16], vf = [16, 16]}
hyperparameters = {n_steps = 64, batch_size = 128, n_epochs = 2}

[search]
seed = {grid = [0, 1]}
hyperparameters.learning_rate = {grid = [1e-4, 1e-3]}

[tune]
metric = "success_rate"
searcher = "grid"
scheduler = "none"
chunks = 2
eval_episodes = 4
eval_max_steps = 100
name = "tiny"
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return path


def test_tiny_sweep_file_parses(tmp_path):
    config = load_sweep_config(write(tmp_path, TINY_SWEEP))
    assert [p.name for p in config.search] == ["seed", "hyperparameters.learning_rate"]
    assert config.num_trials() == 4
    example = config.example_config()
    assert example["hyperparameters"] == {"n_steps": 64, "batch_size": 128, "n_epochs": 2, "learning_rate": 1e-4}
    assert example["seed"] == 0


def test_nested_search_paths_and_distributions():
    params = parse_search({"phase_overrides": {"reward": {"C_psi": {"uniform": [1, 5]}}}, "seed": {"randint": [0, 10]}})
    assert [(p.path, p.kind, p.values) for p in params] == [
        (("phase_overrides", "reward", "C_psi"), "uniform", (1.0, 5.0)),
        (("seed",), "randint", (0, 10)),
    ]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("seed = {grid = [0, 1]}", "seed = {gird = [0, 1]}"), "search.seed.gird"),
        (("seed = {grid = [0, 1]}", "sed = {grid = [0, 1]}"), "'sed' is not a TrainConfig field"),
        (("seed = {grid = [0, 1]}", "seed.x = {grid = [0, 1]}"), "only phase_overrides"),
        (("{grid = [1e-4, 1e-3]}", "{loguniform = [0, 1e-3]}"), "loguniform[0]: must be more than 0"),
        (("{grid = [1e-4, 1e-3]}", "{uniform = [1e-3, 1e-4]}"), "low must be below high"),
        (('searcher = "grid"', 'searcher = "optuna"'), "grid needs tune.searcher = 'grid'"),
        (('scheduler = "none"', 'scheduler = "hyperband"'), "tune.scheduler"),
        (('metric = "success_rate"', 'metric = "reward"'), "tune.metric"),
        (("chunks = 2", "chunks = 5000"), "do not fit"),
        (("chunks = 2", 'chunks = "2"'), "tune.chunks: must be a whole number, got '2'"),
        (("chunks = 2", "chunks = 0"), "tune.chunks: must be at least 1, got 0"),
        (('algo = "ppo"', 'algo = "ppo"\nstep = 3'), "train.step: unknown field; did you mean 'steps'"),
        (("chunks = 2", "chunkz = 2"), "tune.chunkz: unknown field; did you mean 'chunks'"),
        (('algo = "ppo"', 'algo = "a2c"'), "algo"),
        (('name = "tiny"', 'name = "tiny"\n[extra]\nx = 1'), "extra: unknown field"),
    ],
)
def test_bad_sweep_files_name_the_field(tmp_path, edit, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("(", r"\(")):
        load_sweep_config(write(tmp_path, TINY_SWEEP.replace(*edit)))


def test_reward_override_checked_against_the_phase(tmp_path):
    text = TINY_SWEEP.replace("seed = {grid = [0, 1]}", "phase_overrides.reward.C_nonsense = {grid = [1, 2]}")
    with pytest.raises(ConfigError):
        load_sweep_config(write(tmp_path, text))


def test_examples_are_valid():
    for path in sorted(EXAMPLES.glob("*.toml")):
        assert load_sweep_config(path).num_trials() >= 1, path


def test_chunk_targets_end_at_the_budget():
    assert chunk_targets(1000, 3) == [333, 667, 1000]
    assert chunk_targets(7, 1) == [7]


def test_reward_weight_search_rejects_return_metric(tmp_path):
    text = TINY_SWEEP.replace("seed = {grid = [0, 1]}", "phase_overrides.reward.C_psi = {grid = [1.0, 2.0]}")
    text = text.replace('metric = "success_rate"', 'metric = "mean_return"')
    with pytest.raises(ConfigError, match="not comparable across reward weights"):
        load_sweep_config(write(tmp_path, text))


def test_chunks_resume_the_run_with_a_raised_budget(tmp_path):
    """Each chunk continues the same run directory (the mechanism a trial and a resumed sweep use)."""
    from asvdock.rl.sweep import train_to, trained_steps

    config = load_sweep_config(write(tmp_path, TINY_SWEEP)).example_config()
    run = tmp_path / "run"
    train_to(config, run, 1024)
    assert trained_steps(run) == 1024
    agent = train_to(config, run, 2048)
    assert trained_steps(run) == 2048 and agent.exists()
    assert json.loads((run / "config.json").read_text())["config"]["steps"] == 2048
    assert sorted(p.name for p in (run / "monitor").iterdir()) == ["segment-0.monitor.csv", "segment-1.monitor.csv"]


def test_core_package_does_not_import_ray():
    code = (
        "import sys, asvdock, asvdock.rl.sweep, asvdock.rl.runner, asvdock.evaluation.rollout\n"
        "from typer.testing import CliRunner\n"
        "from asvdock.cli import app\n"
        "result = CliRunner().invoke(app, ['--help'])\n"
        "assert result.exit_code == 0 and 'sweep' in result.output, result.output\n"
        "assert not any(m == 'ray' or m.startswith('ray.') for m in sys.modules), 'ray imported'\n"
        "assert 'optuna' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.slow
def test_tiny_sweep_on_local_ray(tmp_path):
    """Two seeds x two learning rates, 2048 steps each in two chunks, on a local Ray with 2 CPUs."""
    pytest.importorskip("ray.tune")
    pytest.importorskip("tomli_w")
    import ray

    from asvdock.rl.config import load_train_config
    from asvdock.rl.sweep import run_sweep

    config = load_sweep_config(write(tmp_path, TINY_SWEEP))
    out = tmp_path / "out"
    try:
        result = run_sweep(config, out, address="local", num_cpus=2, cpus_per_trial=1)
    finally:
        ray.shutdown()
    assert len(result.rows) == 4
    pairs = {(row["seed"], row["hyperparameters.learning_rate"]) for row in result.rows}
    assert pairs == {(0, 1e-4), (0, 1e-3), (1, 1e-4), (1, 1e-3)}
    for row in result.rows:
        assert row["status"] == "complete", row
        assert row["steps"] >= 2048
        assert 0.0 <= row["success_rate"] <= 1.0
        assert (Path(row["run_dir"]) / "agent.safetensors").exists()
        recorded = json.loads((Path(row["run_dir"]) / "config.json").read_text())["config"]
        assert recorded["seed"] == row["seed"] and recorded["steps"] == 2048
        assert recorded["hyperparameters"]["learning_rate"] == row["hyperparameters.learning_rate"]
    assert sorted(h["chunk"] for h in result.history) == [1, 1, 1, 1, 2, 2, 2, 2]
    for name in ("results", "history", "figure", "best_config", "best"):
        assert result.files[name].exists(), name
    best = load_train_config(result.files["best_config"])
    assert best.phase == "LP1-eta" and best.steps == 2048 and best.n_envs == 4
    assert (best.seed, best.hyperparameters["learning_rate"]) in pairs
    assert best.hyperparameters["n_steps"] == 64


@pytest.mark.slow
def test_interrupted_sweep_resumes(tmp_path):
    """SIGINT the CLI after the first report, then `--resume`: every trial completes, in its first run directory."""
    pytest.importorskip("ray.tune")
    pytest.importorskip("tomli_w")
    import signal
    import time

    text = (
        TINY_SWEEP.replace("hyperparameters.learning_rate = {grid = [1e-4, 1e-3]}\n", "")
        .replace("chunks = 2", "chunks = 4")
        .replace("steps = 2048", "steps = 4096")
    )
    path = write(tmp_path, text)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "asvdock.cli", "sweep", str(path), "--out", str(out), "--num-cpus", "2"]
    first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while not list((out / "ray").glob("*/run_trial_*/checkpoint_*")) and time.monotonic() < deadline:
        time.sleep(0.5)
    first.send_signal(signal.SIGINT)
    first.wait(timeout=120)
    reported_before = {p.parent.name for p in (out / "ray").glob("*/run_trial_*/checkpoint_*")}
    assert reported_before, "no trial reported before the interrupt"
    second = subprocess.run([*command, "--resume"], capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stdout + second.stderr
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 2
    assert all(row["status"] == "complete" and int(row["steps"]) >= 4096 for row in rows), rows
    assert sorted(p.name for p in (out / "trials").iterdir()) == sorted(row["trial_id"] for row in rows)
    assert (out / "best.toml").exists()
