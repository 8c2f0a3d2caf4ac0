"""A corpus of bad input a user can give the command line: each case must end with exit code 2, one message
that names the problem, no traceback, and no file changed (issue 31).

Each case is a command line (``{tmp}`` is the case's folder) and the files it needs, written before it runs.
The folder's files, bytes and modification times, are compared before and after.
"""

from __future__ import annotations

import json
import pickle
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file
from typer.testing import CliRunner

from asvdock.agents.files import tensor_digest
from asvdock.cli import app
from asvdock.util.config import data_path

SHIPPED_LP4 = data_path("agents", "LP4-v3.safetensors")
QUICK = ["--episodes", "2", "--max-steps", "5"]


def _agent_with(metadata=None, tensors=None):
    """Writer of the shipped LP4 agent file with changed metadata or tensors (the digest kept consistent, so
    that the change itself is what must be refused)."""

    def write(folder: Path) -> None:
        with safe_open(str(SHIPPED_LP4), "pt") as handle:
            header = json.loads(handle.metadata()["asvdock"])
        weights = load_file(str(SHIPPED_LP4))
        if tensors:
            tensors(weights)
        header = {**header, **(metadata or {}), "tensor_sha256": tensor_digest(weights)}
        save_file(weights, str(folder / "agent.safetensors"), metadata={"asvdock": json.dumps(header)})

    return write


def _text(name: str, text: str):
    def write(folder: Path) -> None:
        (folder / name).write_text(text)

    return write


def _bytes(name: str, data: bytes):
    def write(folder: Path) -> None:
        (folder / name).write_bytes(data)

    return write


def _pickled_agent(folder: Path) -> None:
    with (folder / "agent.safetensors").open("wb") as handle:
        pickle.dump({"weights": np.zeros(3)}, handle)


def _truncated_agent(folder: Path) -> None:
    data = SHIPPED_LP4.read_bytes()
    (folder / "agent.safetensors").write_bytes(data[: len(data) // 2])


def _earlier_result(folder: Path) -> None:
    (folder / "out").mkdir()
    (folder / "out" / "metrics.json").write_text("{}")
    (folder / "out" / "metrics.csv").write_text("episode\n")


def _earlier_robustness(folder: Path) -> None:
    (folder / "out").mkdir()
    (folder / "out" / "robustness.csv").write_text("axis\n")


def _harbour_case(old: str, new: str):
    """A phase in a copy of the bundled basin harbour with ``old`` replaced by ``new``."""

    def write(folder: Path) -> None:
        text = data_path("harbours", "basin.toml").read_text()
        assert old in text
        (folder / "h.toml").write_text(text.replace(old, new))
        (folder / "p.toml").write_text('extends = "LP4"\nharbour = "h.toml"\n[target]\nberth = 0\n')

    return write


HARBOUR_RUN = ["evaluate", "classical", "--phase", "{tmp}/p.toml", *QUICK]


def _vessel_with(table: str):
    """Writer of ``vessel.toml``: the bundled vessel file with ``table`` appended (an ``[uncertainty]``)."""
    return _text("vessel.toml", data_path("vessel.toml").read_text() + "\n" + table + "\n")


VESSEL_RUN = ["evaluate", "classical", "--phase", "LP4", *QUICK, "--vessel", "{tmp}/vessel.toml"]
DOCK_RUN = ["dock", "--controller", "classical", "--phase", "LP4", "--steps", "3", "--vessel", "{tmp}/vessel.toml"]


CASES = {
    # phases by name
    "phase-typo": (["evaluate", "LP4", "--phase", "LP44", *QUICK], None, r"unknown phase 'LP44': did you mean"),
    "phase-lower-typo": (["evaluate", "LP4", "--phase", "lp4-brak", *QUICK], None, "did you mean 'LP4-brake'"),
    "phase-missing-file": (["evaluate", "LP4", "--phase", "{tmp}/none.toml", *QUICK], None, "none.toml"),
    "phase-binary-file": (
        ["evaluate", "LP4", "--phase", "{tmp}/bin.toml", *QUICK],
        _bytes("bin.toml", b"\xff\xfe\x00\x01garbage"),
        "bin.toml",
    ),
    "phase-bad-toml": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\n[reward\n'),
        "p.toml",
    ),
    "phase-extends-cycle": (
        ["evaluate", "LP4", "--phase", "{tmp}/a.toml", *QUICK],
        lambda f: (_text("a.toml", 'extends = "b.toml"\n')(f), _text("b.toml", 'extends = "a.toml"\n')(f)),
        "'extends' forms a cycle",
    ),
    "phase-unknown-feature": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\nobservations = ["SV1", "x_naer"]\n'),
        "did you mean 'x_near'",
    ),
    "phase-unknown-term": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\n[reward]\nterms = ["dd", "psi", "obbs"]\n'),
        "did you mean 'obs'",
    ),
    "phase-misspelt-key": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\nepisode_step = 100\n'),
        "episode_step: unknown field; did you mean 'episode_steps'",
    ),
    "phase-misspelt-start-key": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\n[start]\nsurg = [0.0, 1.0]\n'),
        r"start\.surg: unknown field; did you mean 'surge'",
    ),
    "phase-fractional-steps": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\nepisode_steps = 1.9\n'),
        "episode_steps: must be a whole number, got 1.9",
    ),
    "phase-string-boolean": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\nshielded = "false"\n'),
        "shielded: must be true or false",
    ),
    "phase-target-on-land": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\nharbour = "basin"\n[target]\npose = [650.0, 100.0, 0.0]\n'),
        r"p.toml: target.pose: the target \(650, 100\) is on land",
    ),
    "phase-range-reversed": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\n[start]\nsurge = [2.0, 1.0]\n'),
        "start.surge: lower bound 2.0 exceeds upper bound 1.0",
    ),
    "phase-disturbance-range-reversed": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\n[disturbances]\nwind_speed = [12.0, 2.0]\n'),
        r"p.toml: disturbances: wind_speed range \[low, high\] has low > high",
    ),
    "phase-disturbance-range-in-degrees": (
        ["evaluate", "LP4", "--phase", "{tmp}/p.toml", *QUICK],
        _text("p.toml", 'extends = "LP4"\n[disturbances]\nwind_speed = 5.0\nwind_direction = [0.0, 360.0]\n'),
        "wind_direction is in radians",
    ),
    # harbours
    "harbour-misspelt-key": (
        HARBOUR_RUN,
        _harbour_case("speed_limit = 2.5", "speed_limt = 2.5"),
        "speed_zone.speed_limt: unknown field; did you mean 'speed_limit'",
    ),
    "harbour-misspelt-table": (
        HARBOUR_RUN,
        _harbour_case("[berth_rectangle]", "[berth_rectangl]"),
        "berth_rectangle",
    ),
    "harbour-obstacle-outside-the-water": (
        HARBOUR_RUN,
        _harbour_case("[[450.0, 560.0], [750.0, 560.0]", "[[1450.0, 560.0], [1750.0, 560.0]"),
        r"obstacles\[0\].vertices: obstacle 'pier' is not inside the water",
    ),
    "harbour-berth-on-land": (
        HARBOUR_RUN,
        _harbour_case("pose = [650.0, 158.6, 0.0]", "pose = [650.0, 100.0, 0.0]"),
        r"berths\[0\].pose: berth 'west quay' .* is on land",
    ),
    "harbour-self-intersecting-zone": (
        HARBOUR_RUN,
        _harbour_case("[250.0, 300.0], [250.0, 600.0]", "[1250.0, 300.0], [1250.0, 600.0]"),
        "speed_zone.vertices: self-intersecting polygon",
    ),
    "harbour-missing-file": (
        HARBOUR_RUN,
        lambda f: (f / "p.toml").write_text('extends = "LP4"\nharbour = "nowhere.toml"\n'),
        "nowhere.toml",
    ),
    # training
    "train-hyperparameter-typo": (
        ["train", "--config", "{tmp}/c.toml", "--out", "{tmp}/run"],
        _text("c.toml", 'phase = "LP1-eta"\nsteps = 2048\n[hyperparameters]\nlearning_rat = 0.001\n'),
        "hyperparameters.learning_rat: .*did you mean 'learning_rate'",
    ),
    "train-wrong-type": (
        ["train", "--config", "{tmp}/c.toml", "--out", "{tmp}/run"],
        _text("c.toml", 'phase = "LP1-eta"\nsteps = "lots"\n'),
        "c.toml: steps: must be a whole number, got 'lots'",
    ),
    "train-unknown-field": (
        ["train", "--config", "{tmp}/c.toml", "--out", "{tmp}/run"],
        _text("c.toml", 'phase = "LP1-eta"\nstep = 2048\n'),
        "did you mean 'steps'",
    ),
    "train-phase-typo": (["train", "LP1etaa", "--steps", "100", "--out", "{tmp}/run"], None, "did you mean 'LP1-eta'"),
    "train-unknown-algorithm": (
        ["train", "LP1-eta", "--algo", "a2c", "--out", "{tmp}/run"],
        None,
        "algo: expected one of ppo, ddpg, td3, sac, got 'a2c'",
    ),
    "train-resume-nothing": (["train", "--resume", "{tmp}/nowhere"], None, "not a run directory"),
    # other commands
    "current-not-a-number": (["evaluate", "LP4", *QUICK, "--current", "nan", "0"], None, "current must be"),
    "current-too-fast": (["evaluate", "LP4", *QUICK, "--current", "1e300", "0"], None, r"speed in \[0, 5.0\] m/s"),
    "starts-file-nan": (
        ["evaluate", "LP4", "--starts-file", "{tmp}/s.csv"],
        _text(
            "s.csv",
            "start_x,start_y,start_psi,start_u,start_v,start_r,target_x,target_y,target_psi\n"
            "nan,600,0,0,0,0,700,529.5,-0.116\n",
        ),
        "start state 0 contains NaN or infinity",
    ),
    "compare-without-phase": (["compare", "classical", "--episodes", "2"], None, "needs a phase"),
    "sweep-misspelt-tune-field": (
        ["sweep", "{tmp}/s.toml", "--out", "{tmp}/s"],
        _text("s.toml", '[train]\nphase = "LP1-eta"\nsteps = 2048\n[tune]\nchunkz = 2\n'),
        "s.toml: tune.chunkz: unknown field; did you mean 'chunks'",
    ),
    "train-config-number-as-boolean": (
        ["train", "--config", "{tmp}/c.toml", "--out", "{tmp}/run"],
        _text("c.toml", 'phase = "LP1-eta"\nkeep_agents = 1\n'),
        "c.toml: keep_agents: must be true or false, got 1",
    ),
    "harbour-set-without-index": (
        ["harbour", "evaluate", "LP4", "{tmp}", "--out", "{tmp}/out"],
        None,
        "no index.csv",
    ),
    "shield-margin-without-shield": (
        ["evaluate", "LP4", *QUICK, "--shield-margin", "1.0"],
        None,
        "--shield-margin: a margin of the contact shield; give --shield too",
    ),
    "gnss-negative": (["evaluate", "LP4", *QUICK, "--gnss", "-1"], None, "gnss_sigma_m: must be at least 0.0"),
    "gnss-dropout-probability": (
        ["evaluate", "LP4", *QUICK, "--gnss-dropout", "1.5", "10"],
        None,
        "gnss_dropout_probability: must be at most 1.0, got 1.5",
    ),
    "heading-noise-nan": (["evaluate", "LP4", *QUICK, "--heading-noise", "nan"], None, "must be a finite number"),
    "heading-noise-absurd": (
        ["dock", "--heading-noise", "90", "--out", "{tmp}/d"],
        None,
        "heading_sigma_deg: must be at most 45.0, got 90.0",
    ),
    "sweep-missing-file": (["sweep", "{tmp}/none.toml", "--out", "{tmp}/s"], None, "none.toml: no such file"),
    "explain-unknown-agent": (["explain", "LP9-v1"], None, "no shipped agent 'LP9-v1'"),
    "dock-phase-without-an-agent": (["dock", "--phase", "LP4-near-field"], None, "try --controller classical"),
    "dock-unknown-controller": (["dock", "--controller", "nosuch"], None, "no shipped agent 'nosuch'"),
    # agents
    "agent-unknown-name": (["evaluate", "LP44-v9", *QUICK], None, "LP44-v9"),
    "agent-directory-not-a-run": (["evaluate", "{tmp}", *QUICK], None, "a directory without agent.safetensors"),
    "agent-pickle": (["evaluate", "{tmp}/agent.safetensors", *QUICK], _pickled_agent, "not a readable agent file"),
    "agent-truncated": (["evaluate", "{tmp}/agent.safetensors", *QUICK], _truncated_agent, "not a readable agent"),
    "agent-evaluate-on-a-path": (
        ["evaluate", "{tmp}/agent.safetensors", *QUICK],
        _agent_with({"evaluate_on": "/etc/passwd"}),
        "evaluate_on: '/etc/passwd' is not a bundled phase",
    ),
    "agent-reversed-actions": (
        ["evaluate", "{tmp}/agent.safetensors", *QUICK],
        _agent_with({"action_names": ["a2", "a1", "f3", "f2", "f1"]}),
        "action_names: expected a subset",
    ),
    "agent-negative-clip": (
        ["evaluate", "{tmp}/agent.safetensors", *QUICK],
        _agent_with({"normalisation": {"clip_obs": -10.0, "epsilon": 1e-8}}),
        "normalisation.clip_obs",
    ),
    "agent-future-format": (
        ["evaluate", "{tmp}/agent.safetensors", *QUICK],
        _agent_with({"format_version": 2}),
        "this asvdock reads asvdock-agent v1",
    ),
    "agent-nan-weights": (
        ["evaluate", "{tmp}/agent.safetensors", *QUICK],
        _agent_with(tensors=lambda t: t.update({"actor.0.bias": torch.full_like(t["actor.0.bias"], float("nan"))})),
        "NaN or infinity",
    ),
    "agent-missing-tensor": (
        ["evaluate", "{tmp}/agent.safetensors", *QUICK],
        _agent_with(tensors=lambda t: t.pop("obs_var")),
        "tensor 'obs_var' is missing",
    ),
    "agent-for-another-phase": (
        ["evaluate", "LP4", "--phase", "LP3", *QUICK],
        None,
        r"sets \['f1', 'f2', 'f3', 'a1', 'a2'\], but phase LP3 has the actuators",
    ),
    "classical-without-phase": (["evaluate", "classical", *QUICK], None, "needs --phase"),
    "controller-module-missing": (["evaluate", "no_such_module_xyz:act", "--phase", "LP4"], None, "cannot import"),
    # numbers that mean nothing
    "zero-episodes": (["evaluate", "LP4", "--episodes", "0"], None, "--episodes"),
    "zero-max-steps": (["evaluate", "LP4", "--episodes", "2", "--max-steps", "0"], None, "--max-steps"),
    "negative-fender-speed": (["evaluate", "LP2-eta", *QUICK, "--fender-speed", "-1"], None, "fender_speed"),
    "dock-zero-steps": (["dock", "--steps", "0"], None, "--steps"),
    "dock-berth-without-harbour": (["dock", "--berth", "west quay"], None, "--berth needs --harbour"),
    "dock-unknown-berth": (
        ["dock", "--harbour", "basin", "--berth", "west quai", "--controller", "classical"],
        None,
        "has no berth 'west quai'; did you mean 'west quay'",
    ),
    "dock-start-on-land": (
        ["dock", "--harbour", "basin", "--controller", "classical", "--start", "500", "50", "0", "0", "0", "0"],
        None,
        r"start \(500, 50\) is on land, 100 m outside the water of basin",
    ),
    "dock-start-in-an-obstacle": (
        ["dock", "--harbour", "basin", "--controller", "classical", "--start", "600", "575", "0", "0", "0", "0"],
        None,
        "inside obstacle 'pier'",
    ),
    "dock-start-outside-the-water": (
        ["dock", "--harbour", "basin", "--controller", "classical", "--start", "-500", "400", "0", "0", "0", "0"],
        None,
        "500 m outside the water",
    ),
    "dock-start-hull-over-land": (
        ["dock", "--harbour", "basin", "--controller", "classical", "--start", "600", "160", "1.57", "0", "0", "0"],
        None,
        "the safety hull at heading 90 deg reaches over land",
    ),
    "dock-zero-frames": (["dock", "--frame-every", "0"], None, "--frame-every"),
    "explain-zero-tests": (["explain", "LP4", "--tests", "0"], None, "--tests"),
    "simulate-zero-steps": (["simulate", "--steps", "0"], None, "--steps"),
    "compare-zero-episodes": (["compare", "classical", "--phase", "LP4", "--episodes", "0"], None, "--episodes"),
    # start files
    "starts-file-missing": (["evaluate", "LP4", "--starts-file", "{tmp}/none.csv"], None, "no file"),
    "starts-file-empty": (["evaluate", "LP4", "--starts-file", "{tmp}/s.csv"], _text("s.csv", ""), "no rows"),
    "starts-file-columns": (
        ["evaluate", "LP4", "--starts-file", "{tmp}/s.csv"],
        _text("s.csv", "x,y\n1,2\n"),
        "lacks the column",
    ),
    "starts-and-thesis-states": (
        ["evaluate", "LP4", "--thesis-states", "--starts-file", "{tmp}/s.csv"],
        _text("s.csv", "x,y\n1,2\n"),
        "give one",
    ),
    # outputs
    "out-is-a-file": (["evaluate", "LP4", *QUICK, "--out", "{tmp}/f"], _text("f", "x"), "exists and is not a folder"),
    "out-holds-a-result": (["evaluate", "LP4", *QUICK, "--out", "{tmp}/out"], _earlier_result, "--overwrite"),
    "dock-out-holds-a-result": (["dock", "--steps", "5", "--out", "{tmp}/out"], _earlier_result, "--overwrite"),
    "failed-starts-exists": (
        ["evaluate", "LP4", *QUICK, "--out", "{tmp}/new", "--failed-starts", "{tmp}/f.csv"],
        _text("f.csv", "kept"),
        "f.csv",
    ),
    # the other commands
    "benchmark-unknown-suite": (["benchmark", "LP4", "--suite", "harbourz"], None, "harbourz"),
    "benchmark-classical-without-phase": (["benchmark", "classical"], None, "phase"),
    "reproduce-unknown-agent": (["reproduce", "LP9-v1"], None, "LP9-v1"),
    "compare-bad-phase": (["compare", "classical", "--phase", "LP44"], None, "did you mean"),
    "compare-bad-algorithm": (["compare", "algorithms", "--algos", "a2c", "--out", "{tmp}/c"], None, "a2c"),
    "explain-bad-method": (["explain", "LP4", "--method", "lime"], None, "lime"),
    "robustness-unknown-agent": (["robustness", "LP9", "--phase", "LP4"], None, "cannot load agent 'LP9'"),
    "robustness-bad-phase": (["robustness", "LP4", "--phase", "LP44"], None, "unknown phase 'LP44': did you mean"),
    "robustness-no-episodes": (["robustness", "LP4", "--episodes", "0"], None, "--episodes must be at least 1"),
    "robustness-unknown-axis": (["robustness", "LP4", "--axes", "wind,wavs"], None, "did you mean 'waves'"),
    "robustness-unknown-directions": (
        ["robustness", "LP4", "--directions", "north"],
        None,
        "--directions must be one of onshore, any, got 'north'",
    ),
    # vessel files and model error (docs/model.md, "Model error")
    "vessel-missing": ([*VESSEL_RUN], None, r"vessel.toml: no such file"),
    "vessel-uncertainty-typo": (
        VESSEL_RUN,
        _vessel_with("[uncertainty]\nmas = { uniform = [0.9, 1.1] }"),
        r"vessel.toml: uncertainty.mas: unknown field; did you mean 'mass'\?",
    ),
    "vessel-negative-factor": (
        VESSEL_RUN,
        _vessel_with("[uncertainty]\ndamping = { uniform = [-0.5, 1.1] }"),
        r"vessel.toml: uncertainty.damping.uniform: a factor must be positive",
    ),
    "vessel-nan-factor": (
        VESSEL_RUN,
        _vessel_with("[uncertainty]\nmass = { normal_sigma = nan }"),
        r"vessel.toml: uncertainty.mass.normal_sigma: must be a finite number",
    ),
    "vessel-low-above-high": (
        DOCK_RUN,
        _vessel_with("[uncertainty]\nforce_limits = { uniform = [1.1, 0.9] }"),
        r"vessel.toml: uncertainty.force_limits.uniform: lower bound 1.1 exceeds upper bound 0.9",
    ),
    "vessel-negative-time-constant": (
        DOCK_RUN,
        _vessel_with("[uncertainty]\nthrust_time_constant = [-1.0, 2.0]"),
        r"uncertainty.thrust_time_constant: a time constant is at least 0 s",
    ),
    "model-error-too-large": (
        ["evaluate", "classical", "--phase", "LP4", *QUICK, "--model-error", "1.5"],
        None,
        r"model_error: a fraction in \[0, 0.9\], got 1.5",
    ),
    "robustness-classical-as-agent": (["robustness", "classical", "--phase", "LP4"], None, "give an agent"),
    "robustness-out-holds-a-result": (
        ["robustness", "LP4", "--out", "{tmp}/out"],
        _earlier_robustness,
        "--overwrite",
    ),
}


def _snapshot(folder: Path) -> dict[str, tuple[bytes, int] | None]:
    """Every file's bytes and modification time, and every folder (a bad input must not leave an empty one)."""
    return {
        str(path.relative_to(folder)): (path.read_bytes(), path.stat().st_mtime_ns) if path.is_file() else None
        for path in sorted(folder.rglob("*"))
    }


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_gives_one_clear_line_and_changes_nothing(name, tmp_path, monkeypatch):
    args, prepare, message = CASES[name]
    monkeypatch.chdir(tmp_path)  # default output folders would land here
    if prepare is not None:
        prepare(tmp_path)
    before = _snapshot(tmp_path)
    result = CliRunner().invoke(app, [arg.replace("{tmp}", str(tmp_path)) for arg in args])
    output = result.output
    assert result.exit_code == 2, f"exit {result.exit_code}: {output}"
    assert re.search(message, output), output
    assert "Traceback" not in output and isinstance(result.exception, SystemExit), repr(result.exception)
    assert _snapshot(tmp_path) == before, "a bad input changed files"
    shutil.rmtree(tmp_path, ignore_errors=True)
