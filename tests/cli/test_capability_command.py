"""``asvdock capability``: the files it writes, that it replaces them only when asked, and bad input refused in one
line naming the option and its unit."""

from __future__ import annotations

import csv
import json

import pytest
from typer.testing import CliRunner

from asvdock.cli import app
from asvdock.control.capability import CAPABILITY_FILES

QUICK = ["--step", "90"]


def test_capability_writes_its_files_and_keeps_them_without_overwrite(tmp_path):
    out = tmp_path / "out"
    first = CliRunner().invoke(app, ["capability", *QUICK, "--out", str(out)])
    assert first.exit_code == 0, first.output
    assert sorted(path.name for path in out.iterdir()) == sorted(CAPABILITY_FILES)
    rows = list(csv.DictReader((out / "capability.csv").open()))
    assert [float(row["direction_deg"]) for row in rows] == [0.0, 90.0, 180.0, 270.0]
    assert float(rows[1]["utilisation"]) > 1.0 > float(rows[2]["utilisation"])  # beam-on not held, head-on held
    record = json.loads((out / "capability.json").read_text())
    assert record["settings"]["condition"] == {
        "wind_speed_m_s": 10.0,
        "wave_height_m": 1.0,
        "current_speed_m_s": 0.25,
        "gust_sigma_m_s": 1.5,
        "gust_factor": 2.0,
        "design_wind_speed_m_s": 13.0,
    }
    assert record["asvdock"]["git_commit"] and len(record["rows"]) == 4
    assert "| 90 | 0.0 | -143.4 | 168 |" in first.output
    assert "held at the condition (mean wind) over the directions [deg]: 0..0, 180..180" in first.output
    before = {path.name: path.read_bytes() for path in out.iterdir()}
    again = CliRunner().invoke(app, ["capability", *QUICK, "--out", str(out)])
    assert again.exit_code == 2 and "--overwrite" in again.output
    assert {path.name: path.read_bytes() for path in out.iterdir()} == before
    replaced = CliRunner().invoke(app, ["capability", *QUICK, "--wind", "5", "--out", str(out), "--overwrite"])
    assert replaced.exit_code == 0, replaced.output
    assert json.loads((out / "capability.json").read_text())["settings"]["condition"]["wind_speed_m_s"] == 5.0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--wind", "-1"], "--wind must be a finite number >= 0 m/s, got -1.0"),
        (["--waves", "nan"], "--waves must be a finite number >= 0 m, got nan"),
        (["--current", "inf"], "--current must be a finite number >= 0 m/s, got inf"),
        (["--gust-sigma", "-0.5"], "--gust-sigma must be a finite number >= 0 m/s"),
        (["--gust-factor", "nan"], "--gust-factor must be a finite number >= 0 -"),
        (["--step", "0"], "--step must be within (0, 360) deg"),
        (["--wind", "0", "--waves", "0", "--current", "0"], "no load to hold"),
        (["--vessel", "missing.toml"], "missing.toml: no such file"),
    ],
)
def test_capability_refuses_bad_input_in_one_line(tmp_path, arguments, message):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["capability", *arguments, "--out", str(out)])
    assert result.exit_code == 2
    (line,) = result.output.strip().splitlines()
    assert line.startswith("error: ") and message in line
    assert not out.exists()
