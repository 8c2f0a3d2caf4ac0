"""``asvdock robustness``: the files it writes, and that it replaces them only when asked."""

from __future__ import annotations

from typer.testing import CliRunner

from asvdock.cli import app
from asvdock.evaluation.robustness import AXES, ROBUSTNESS_FILES

QUICK = ["--episodes", "2", "--max-steps", "3", "--axes", "current", "--no-progress"]


def test_robustness_writes_its_files_and_keeps_them_without_overwrite(tmp_path):
    out = tmp_path / "out"
    first = CliRunner().invoke(app, ["robustness", "LP4", *QUICK, "--out", str(out)])
    assert first.exit_code == 0, first.output
    assert sorted(path.name for path in out.iterdir()) == sorted(ROBUSTNESS_FILES)
    lines = (out / "robustness.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * len(AXES["current"].magnitudes)
    assert "| current | 0.5 m/s | " in first.output and "classical success" in first.output
    before = {path.name: path.read_bytes() for path in out.iterdir()}
    again = CliRunner().invoke(app, ["robustness", "LP4", *QUICK, "--out", str(out)])
    assert again.exit_code == 2 and "--overwrite" in again.output
    assert {path.name: path.read_bytes() for path in out.iterdir()} == before
    replaced = CliRunner().invoke(app, ["robustness", "LP4", *QUICK, "--out", str(out), "--overwrite"])
    assert replaced.exit_code == 0, replaced.output
    assert (out / "robustness.csv").read_bytes() == before["robustness.csv"]  # the same seed, the same rows
