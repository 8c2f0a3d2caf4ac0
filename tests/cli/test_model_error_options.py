"""``--vessel`` and ``--model-error`` of ``asvdock evaluate`` and ``asvdock dock``: recorded in metrics.json."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from asvdock.cli import app
from asvdock.util.config import data_path


def test_evaluate_records_the_vessel_file_and_the_model_error(tmp_path):
    vessel = tmp_path / "vessel.toml"
    vessel.write_text(data_path("vessel.toml").read_text() + "\n[uncertainty]\nthrust_time_constant = [1.0, 2.0]\n")
    base = ["evaluate", "classical", "--phase", "LP4", "--episodes", "2", "--max-steps", "5"]
    result = CliRunner().invoke(app, [*base, "--vessel", str(vessel), "--out", str(tmp_path / "a")])
    assert result.exit_code == 0, result.output
    settings = json.loads((tmp_path / "a" / "metrics.json").read_text())["settings"]
    assert settings["vessel"]["file"] == str(vessel) and settings["vessel"]["name"] == "supply-vessel-76m"
    assert settings["model_error"] == {"thrust_time_constant": [1.0, 2.0]}
    args = [*base, "--vessel", str(vessel), "--model-error", "0.25", "--out", str(tmp_path / "b")]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    settings = json.loads((tmp_path / "b" / "metrics.json").read_text())["settings"]
    factor = {"uniform": [0.75, 1.25]}
    assert settings["model_error"] == {"mass": factor, "damping": factor, "force_limits": factor}  # replaces the file's


@pytest.mark.slow  # about 15 s: dock writes its figures
def test_dock_takes_the_model_error(tmp_path, monkeypatch):
    monkeypatch.setattr("asvdock.viz.animation.animate", lambda *args, **kwargs: [])
    args = ["dock", "--controller", "classical", "--phase", "LP4", "--steps", "3", "--model-error", "0.1"]
    result = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "d")])
    assert result.exit_code == 0, result.output
    settings = json.loads((tmp_path / "d" / "metrics.json").read_text())["settings"]
    assert settings["model_error"]["mass"] == {"uniform": [0.9, 1.1]}
