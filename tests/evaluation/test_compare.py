"""Comparison studies: agents against the classical controller (asvdock.evaluation.compare, `asvdock compare
classical`) and PPO, DDPG, TD3 and SAC at the same budget (asvdock.rl.compare, `asvdock compare algorithms`) on a
tiny budget. One file for both: tests/rl/test_compare.py would share this module's name (the test folders are not
packages)."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from asvdock.cli import _spread_values, app
from asvdock.evaluation.compare import algorithms_table, compare_with_classical, table_row
from asvdock.evaluation.rollout import evaluate
from asvdock.rl.compare import compare_algorithms, trained_agent


def same(a, b) -> bool:
    """Equal, with NaN equal to NaN (and to JSON's null)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    missing = lambda v: v is None or (isinstance(v, float) and math.isnan(v))  # noqa: E731
    return (missing(a) and missing(b)) or a == b


def test_the_classical_rows_are_asvdock_evaluate_on_the_same_seed(tmp_path):
    runner = CliRunner()
    settings = ["--phase", "LP4", "--episodes", "3", "--seed", "5", "--max-steps", "150"]
    evaluated = runner.invoke(app, ["evaluate", "classical", *settings, "--out", str(tmp_path / "eval")])
    assert evaluated.exit_code == 0, evaluated.output
    compared = runner.invoke(app, ["compare", "classical", *settings, "90", "--out", str(tmp_path / "compare")])
    assert compared.exit_code == 0, compared.output
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    comparison = json.loads((tmp_path / "compare" / "comparison.json").read_text())
    assert [(row["controller"], row["steps"]) for row in comparison["rows"]] == [("classical", 150), ("classical", 90)]
    assert same(comparison["rows"][0]["summary"], metrics["summary"])
    episodes = (tmp_path / "compare" / "episodes-classical-150.csv").read_text().splitlines()
    assert len(episodes) == 4 and episodes[0].startswith("episode,phase,")
    assert "| classical | LP4 | 150 |" in compared.output and "| classical | LP4 | 90 |" in compared.output


def test_every_controller_meets_the_same_starts_and_is_in_table_and_json(tmp_path):
    lines: list[str] = []
    comparison = compare_with_classical(["LP4"], episodes=3, seed=2, max_steps=[60], report=lines.append)
    assert comparison.phase == "LP4"  # the agent's own phase
    classical, agent = comparison.runs
    assert (classical.controller, agent.controller) == ("classical", "LP4")
    for run in comparison.runs:
        alone = evaluate(run.controller, "LP4", episodes=3, seed=2, max_steps=60)
        assert same(run.evaluation.summary, alone.summary)
        assert same(run.records, alone.records)
    starts = [[(r["start_x"], r["start_y"], r["target_psi"]) for r in run.records] for run in comparison.runs]
    assert starts[0] == starts[1]
    assert len(classical.stages) == 3 and agent.stages is None
    assert agent.compute_per_step_s > 0 and agent.batch == 3
    table = comparison.markdown_table()
    assert "| classical | LP4 | 60 |" in table and "| LP4 | LP4 | 60 |" in table
    data = json.loads(json.dumps(comparison.to_json(), allow_nan=False))
    assert [row["controller"] for row in data["rows"]] == ["classical", "LP4"]
    assert all(len(row["failures"]) == 3 - row["summary"]["successes"] for row in data["rows"])
    assert len(lines) == 4 and lines[0].startswith("[1/2] classical on LP4")


def test_table_row_keeps_the_formats_of_docs_control():
    row = {
        "controller": "classical",
        "phase": "LP4",
        "steps": 1200,
        "success_rate": 0.972,
        "contacts": 0,
        "speed_violations": 0,
        "median_final_position_error_m": 0.00449,
        "median_final_heading_error_rad": 1e-6,
        "time_to_berth_median_s": 765.0,
        "time_to_berth_max_s": 1130.0,
        "compute_per_step_s": 0.01204,
    }
    assert table_row(row) == "| classical | LP4 | 1200 | 97.2 % | 0 | 0 | 0.004 | 0.0000 | 765 / 1130 | 12.04 |"
    none = row | {"time_to_berth_median_s": math.nan, "time_to_berth_max_s": 0.0}
    assert "| nan / 0 |" in table_row(none)


def test_an_unknown_phase_or_agent_is_an_error_without_traceback(tmp_path):
    runner = CliRunner()
    bad = runner.invoke(app, ["compare", "classical", "--phase", "LP44", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "did you mean 'LP4'" in bad.output
    assert isinstance(bad.exception, SystemExit) and "Traceback" not in bad.output
    agent = runner.invoke(app, ["compare", "classical", "LP4-vv3", "--phase", "LP4", "--out", str(tmp_path)])
    assert agent.exit_code == 2 and "did you mean" in agent.output and "Traceback" not in agent.output
    nothing = runner.invoke(app, ["compare", "classical", "--out", str(tmp_path)])
    assert nothing.exit_code == 2 and "give --phase" in nothing.output
    assert not (tmp_path / "comparison.json").exists()


def test_several_values_after_one_flag():
    several = {"--phases": False, "--max-steps": True}
    assert _spread_values(["--phases", "A", "B", "--seed", "1", "C"], several) == [
        *("--phases", "A", "--phases", "B", "--seed", "1", "C")
    ]
    assert _spread_values(["--max-steps", "10", "20", "LP4", "--", "x"], several) == [
        *("--max-steps", "10", "--max-steps", "20", "LP4", "--", "x")
    ]
    assert _spread_values(["--phases=A", "B"], several) == ["--phases=A", "--phases", "B"]


@pytest.mark.parametrize("current", [None, (0.25, np.pi / 4)])
def test_a_current_reaches_every_evaluation(current):
    comparison = compare_with_classical([], "LP4", episodes=2, seed=1, max_steps=[20], current=current)
    expected = 0.0 if current is None else 0.25
    assert all(r["current_speed_m_s"] == expected for r in comparison.runs[0].records)


# ----------------------------------------------------------------------------- the algorithm study
TINY = {"steps": 2048, "episodes": 4, "seed": 0}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """One phase, PPO only: trained once for every test here (the fast preset rounds 2048 up to 8192)."""
    out = tmp_path_factory.mktemp("algorithms")
    lines: list[str] = []
    rows = compare_algorithms(out, ["LP1-eta"], ["ppo"], **TINY, report=lines.append)
    return out, rows, lines


def test_the_study_trains_evaluates_and_writes_comparison_json(study):
    out, rows, lines = study
    assert (out / "comparison.json").read_text() == json.dumps(rows, indent=2, default=str)
    (row,) = rows
    assert (row["phase"], row["algorithm"], row["interactions"]) == ("LP1-eta", "ppo", 8192)
    agent = out / "LP1-eta-ppo" / "agent.safetensors"
    alone = evaluate(agent, "LP1-eta", episodes=4, seed=1000).summary
    assert json.dumps(row["summary"]) == json.dumps(alone)
    assert "trained" in lines[-1] and "| LP1-eta | ppo | 8,192 |" in algorithms_table(rows)


def test_a_second_call_skips_the_existing_run(study):
    out, rows, _ = study
    agent = out / "LP1-eta-ppo" / "agent.safetensors"
    before = (agent.read_bytes(), agent.stat().st_mtime_ns)
    lines: list[str] = []
    again = compare_algorithms(out, ["lp1eta"], ["PPO"], **TINY, report=lines.append)  # other spellings, same run
    assert (agent.read_bytes(), agent.stat().st_mtime_ns) == before
    assert "run exists, not trained" in lines[-1]
    assert json.dumps(again) == json.dumps(rows)


def test_an_unfinished_run_is_resumed(study, tmp_path):
    out, _, _ = study
    shutil.copytree(out / "LP1-eta-ppo", tmp_path / "LP1-eta-ppo")
    (tmp_path / "LP1-eta-ppo" / "agent.safetensors").unlink()
    path, done = trained_agent(tmp_path, "LP1-eta", "ppo", TINY["steps"], TINY["seed"])
    assert done == "resumed" and path.exists()


def test_cli_algorithms_report_only_and_doc(study, tmp_path):
    out, rows, _ = study
    runner = CliRunner()
    args = ["compare", "algorithms", "--out", str(out), "--steps", "2048", "--episodes", "4"]
    result = runner.invoke(app, [*args, "--phases", "LP1-eta", "--algos", "ppo", "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "run exists, not trained" in result.output and "| LP1-eta | ppo | 8,192 |" in result.output
    doc = tmp_path / "algorithms.md"
    result = runner.invoke(app, [*args, "--report-only", "--doc", str(doc)])
    assert result.exit_code == 0, result.output
    page = doc.read_text()
    assert page.startswith("# PPO, DDPG, TD3 and SAC")
    assert f"`asvdock compare algorithms --out {out} --steps 2048 --episodes 4`" in page
    assert algorithms_table(rows) in page
    missing = runner.invoke(app, ["compare", "algorithms", "--report-only", "--out", str(tmp_path)])
    assert missing.exit_code == 2 and "give --doc" in missing.output


def test_cli_algorithms_bad_phase_or_algorithm(tmp_path):
    runner = CliRunner()
    args = ["compare", "algorithms", "--out", str(tmp_path / "runs"), "--steps", "2048", "--no-progress"]
    phase = runner.invoke(app, [*args, "--phases", "LP1-eta", "LP2-etaa", "--algos", "ppo"])
    assert phase.exit_code == 2 and "did you mean 'LP2-eta'" in phase.output
    assert isinstance(phase.exception, SystemExit) and "Traceback" not in phase.output
    algo = runner.invoke(app, [*args, "--phases", "LP1-eta", "--algos", "ppo", "sca"])
    assert algo.exit_code == 2 and "did you mean 'sac'" in algo.output
    assert not (tmp_path / "runs").exists()  # checked before anything is trained
