"""SIGKILL at seeded random moments of ``asvdock evaluate`` and ``asvdock reproduce``: afterwards no output file
is truncated, an evaluation's ``metrics.json`` always sits beside the ``metrics.csv`` of its own run, and running
the same command again finishes the work (issue 31; the kills of ``asvdock train`` are in
tests/rl/test_crash_safety.py). One kill of each in the default run, ten of each with ``-m slow``."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

CONTROLLER = "import numpy as np\n\ndef ahead(obs):\n    return np.tile([0.2, 0.2, 0.0, 0.0, 0.0], (len(obs), 1))\n"
RECIPE = """agent = "LP1-eta-thesis-v1"
description = "a tiny stand-in: two short training stages"

[[stage]]
kind = "train"
[stage.config]
phase = "LP1-eta"
steps = {steps}
seed = 0
preset = "fast"
n_envs = 8
checkpoint_every = 1024

[[stage]]
kind = "train"
[stage.config]
phase = "LP1-eta-precise"
steps = {steps}
seed = 0
preset = "fast"
n_envs = 8
checkpoint_every = 1024
init_from = "previous"
"""


def _asvdock(args: list[str], cwd: Path) -> subprocess.Popen:
    environment = {**os.environ, "PYTHONPATH": str(cwd), "OMP_NUM_THREADS": "1"}
    command = [sys.executable, "-c", "from asvdock.cli import main; main()", *args]
    return subprocess.Popen(command, cwd=cwd, env=environment, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _killed_after(process: subprocess.Popen, seconds: float) -> bool:
    """SIGKILL ``process`` after ``seconds`` unless it ended before; True if it was killed."""
    try:
        process.wait(timeout=seconds)
        return False
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGKILL)
        process.wait()
        return True


def _check_evaluation(out: Path) -> None:
    """metrics.csv (if any) is whole rows; metrics.json (if any) parses and lists the same episodes."""
    csv_path, json_path = out / "metrics.csv", out / "metrics.json"
    if csv_path.exists():
        with csv_path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert all(None not in row and None not in row.values() for row in rows), "a truncated row"
    if json_path.exists():
        record = json.loads(json_path.read_text())
        assert csv_path.exists()
        assert [str(e["episode"]) for e in record["episodes"]] == [row["episode"] for row in rows]


def _evaluate_with_kills(tmp_path: Path, kills: int, seed: int) -> int:
    (tmp_path / "kill_controllers.py").write_text(CONTROLLER)
    out = tmp_path / "eval"
    rng = np.random.default_rng(seed)
    args = ["evaluate", "kill_controllers:ahead", "--phase", "LP4", "--episodes", "3000", "--out", str(out)]
    landed = 0
    for attempt in range(kills):
        process = _asvdock([*args, "--seed", str(attempt), "--overwrite"], tmp_path)
        landed += _killed_after(process, float(rng.uniform(1.5, 7.0)))
        _check_evaluation(out)
    final = _asvdock([*args, "--overwrite"], tmp_path)
    assert final.wait(timeout=300) == 0, final.stdout.read().decode()
    _check_evaluation(out)
    assert len(json.loads((out / "metrics.json").read_text())["episodes"]) == 3000
    return landed


def _reproduce_with_kills(tmp_path: Path, kills: int, seed: int, steps: int = 4096) -> int:
    recipe = tmp_path / "tiny.toml"
    recipe.write_text(RECIPE.replace("{steps}", str(steps)))
    out = tmp_path / "reproduce"
    args = ["reproduce", "LP1-eta-thesis-v1", "--recipe", str(recipe), "--out", str(out), "--no-progress"]
    rng = np.random.default_rng(seed)
    landed = 0
    for _ in range(kills):
        landed += _killed_after(_asvdock(args, tmp_path), float(rng.uniform(3.0, 10.0)))
        for agent in out.rglob("*.safetensors"):  # every agent file written is whole
            from asvdock.agents.files import load_agent

            load_agent(agent)
    final = _asvdock(args, tmp_path)
    assert final.wait(timeout=600) == 0, final.stdout.read().decode()
    record = json.loads((out / "reproduce.json").read_text())
    assert [stage["interactions"] for stage in record["stages"]] == [steps, steps]
    return landed


def test_a_killed_evaluation_leaves_whole_files_and_reruns(tmp_path):
    started = time.perf_counter()
    _evaluate_with_kills(tmp_path, kills=1, seed=0)
    assert time.perf_counter() - started < 180


def test_a_killed_reproduction_continues_to_its_end(tmp_path):
    _reproduce_with_kills(tmp_path, kills=1, seed=0)


@pytest.mark.slow
def test_ten_killed_evaluations_leave_whole_files(tmp_path):
    assert _evaluate_with_kills(tmp_path, kills=10, seed=1) >= 5


@pytest.mark.slow
def test_ten_killed_reproductions_lose_nothing_finished(tmp_path):
    assert _reproduce_with_kills(tmp_path, kills=10, seed=2, steps=16384) >= 5
