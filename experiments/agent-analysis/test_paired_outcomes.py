"""Checks of paired_outcomes.py (run from the repository root: pytest experiments/agent-analysis)."""

from __future__ import annotations

import csv
import subprocess
import sys


def write_outcomes(path, successes, start_x=(1.0, 2.0, 3.0, 4.0)):
    """A metrics.csv of four episodes with the given success flags (a failure is a contact)."""
    states = ("x", "y", "psi", "u", "v", "r")
    columns = ("episode", *(f"start_{k}" for k in states), "target_x", "target_y", "target_psi")
    rows = [
        {**dict.fromkeys(columns, "0"), "episode": str(i), "start_x": str(x), "success": str(s), "contact": str(not s)}
        for i, (x, s) in enumerate(zip(start_x, successes, strict=True))
    ]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def run_paired_outcomes(*paths):
    script = ["experiments/agent-analysis/paired_outcomes.py", *map(str, paths)]
    return subprocess.run([sys.executable, *script], capture_output=True, text=True)


def test_paired_outcomes_counts_the_starts_only_one_agent_docks_from(tmp_path):
    base = write_outcomes(tmp_path / "base.csv", (True, True, False, False))
    other = write_outcomes(tmp_path / "other.csv", (True, False, True, True))
    result = run_paired_outcomes(base, other)
    assert result.returncode == 0, result.stderr
    success_line = result.stdout.splitlines()[0]
    assert "base 2 / 4" in success_line and "other 3" in success_line
    assert "only base 1, only other 2" in success_line
    assert "p = 1" in success_line  # 1 against 2 discordant starts is no evidence either way


def test_paired_outcomes_refuses_evaluations_of_different_starts(tmp_path):
    base = write_outcomes(tmp_path / "base.csv", (True, True, False, False))
    other = write_outcomes(tmp_path / "other.csv", (True, True, False, False), start_x=(1.0, 2.0, 3.5, 4.0))
    result = run_paired_outcomes(base, other)
    assert result.returncode != 0
    assert "episode 2 starts differently" in result.stderr


def test_paired_outcomes_refuses_a_file_without_episodes(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("episode,success,contact\n")
    result = run_paired_outcomes(empty, empty)
    assert result.returncode != 0
    assert "no rows" in result.stderr
