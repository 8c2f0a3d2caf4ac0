"""Standard scorecards: the frozen suite's files, their regeneration, a scorecard and `asvdock benchmark`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from asvdock.agents.files import bundled_agents, load_agent
from asvdock.cli import app
from asvdock.envs.common import build_simulator
from asvdock.evaluation.scorecard import (
    HEADLINE_COLUMNS,
    THESIS_STARTS,
    generate_suite,
    load_suite,
    main,
    markdown_row,
    run_scorecard,
    write_scorecard,
)
from asvdock.evaluation.starts import THESIS_CURRENT, read_starts_file
from asvdock.model.geometry import wrap_angle
from asvdock.sim.phase import BUNDLED_PHASES
from asvdock.util.config import ConfigError, data_path
from asvdock.util.files import file_sha256
from conftest import cached_phase

SUBSET = 3
"""Starts per condition of the quick scorecards here (the classical controller, 1200-2000 s each)."""


@pytest.fixture(scope="module")
def suite():
    return load_suite("thesis")


def test_the_thesis_suite_describes_itself(suite) -> None:
    assert (suite.name, suite.version, suite.label) == ("thesis", 1, "thesis-v1")
    assert suite.phases == BUNDLED_PHASES
    assert suite.episodes == 500
    assert [c.name for c in suite.conditions] == ["calm", "current"]
    assert suite.conditions[0].current == (0.0, 0.0)
    assert suite.conditions[1].current == THESIS_CURRENT
    assert suite.generated_by.startswith("python -m asvdock.evaluation.scorecard generate")
    assert load_suite("thesis-v1").folder == suite.folder
    # The thesis test starts are the bundled table the suite was frozen with.
    assert suite.thesis_starts["name"] == THESIS_STARTS
    assert file_sha256(data_path(suite.thesis_starts["file"])) == suite.thesis_starts["sha256"]


@pytest.mark.parametrize("phase_name", BUNDLED_PHASES)
def test_suite_starts_load_and_are_valid(suite, phase_name: str) -> None:
    starts, targets = suite.starts(phase_name)
    assert starts.shape == (500, 6) and targets.shape == (500, 3)
    assert np.isfinite(starts).all() and np.isfinite(targets).all()
    again = read_starts_file(suite.starts_file(phase_name))  # what `asvdock evaluate --starts-file` reads
    assert np.array_equal(again[0], starts) and np.array_equal(again[1], targets)
    phase = cached_phase(phase_name)
    assert np.array_equal(targets[:, :2], np.tile(phase.target_pose[:2], (500, 1)))
    headings = wrap_angle(phase.target_pose[2] + np.asarray(phase.start.target_heading_offsets))
    assert np.isclose(targets[:, 2:3], headings[None]).any(axis=1).all()
    sim = build_simulator(phase, 500, None, None, None)
    zero = np.zeros(500)
    valid = sim.valid_starts(starts[:, :3], starts[:, 3:], zero, zero, np.random.default_rng(0))
    assert valid.all(), f"{phase_name}: invalid starts {np.flatnonzero(~valid)}"


def test_regenerating_the_suite_reproduces_its_files_byte_for_byte(suite, tmp_path: Path) -> None:
    written = generate_suite("thesis", tmp_path)
    bundled = sorted(p.name for p in suite.folder.iterdir() if not p.name.startswith("."))
    assert sorted(p.name for p in written) == bundled
    for path in written:
        assert path.read_bytes() == (suite.folder / path.name).read_bytes(), f"{path.name} differs"


def test_unknown_suite_names_the_closest() -> None:
    with pytest.raises(ConfigError, match="did you mean 'thesis'"):
        load_suite("thesys")
    assert main(["generate", "--suite", "thesys", "--out", "unused"]) == 2


@pytest.fixture(scope="module")
def classical_card(suite):
    return run_scorecard("classical", suite, phase="LP4", episodes=SUBSET)


def test_scorecard_of_the_classical_controller(classical_card, tmp_path: Path) -> None:
    card = classical_card.card
    assert card["agent"] == {"name": "classical", "kind": "state", "file": None, "sha256": None}
    assert card["phase"] == "LP4"
    assert card["suite"] == {
        "name": "thesis",
        "version": 1,
        "label": "thesis-v1",
        "episodes": 500,
        "seed": card["suite"]["seed"],
        "first_episodes_only": SUBSET,
    }
    assert card["asvdock"]["version"] and card["asvdock"]["git_commit"]
    assert set(card["conditions"]) == {"calm", "current", THESIS_STARTS}
    for name, entry in card["conditions"].items():
        assert entry["episodes"] == SUBSET, name
        assert 0 <= entry["successes"] <= SUBSET
        assert entry["success_rate"] == entry["successes"] / SUBSET
        low, high = entry["success_ci95"]
        assert 0.0 <= low <= entry["success_rate"] <= high <= 1.0
        for rate in ("contact_rate", "speed_violation_rate"):
            assert 0.0 <= entry[rate] <= 1.0
        for error in ("final_position_error_m", "final_heading_error_rad"):
            assert 0.0 <= entry[error]["median"] <= entry[error]["p95"]
        assert entry["final_heading_error_rad"]["p95"] <= math.pi
        berth = entry["time_to_berth_s"]
        assert 0 <= berth["berthed"] <= SUBSET
        assert berth["median"] is None if berth["berthed"] == 0 else 0.0 <= berth["median"] <= 2000.0
        assert entry["elapsed_s"] > 0.0
        assert len(classical_card.records[name]) == SUBSET
    assert card["conditions"]["current"]["current"] == {"speed_m_s": 0.25, "direction_rad": math.pi / 4}
    paths = write_scorecard(classical_card, tmp_path)
    assert [p.name for p in paths] == [
        "scorecard.json",
        "scorecard.md",
        "episodes-calm.csv",
        "episodes-current.csv",
        f"episodes-{THESIS_STARTS}.csv",
    ]
    assert json.loads(paths[0].read_text()) == card
    starts, _ = read_starts_file(tmp_path / "episodes-calm.csv")
    assert np.array_equal(starts, load_suite("thesis").starts("LP4")[0][:SUBSET])
    table = paths[1].read_text().splitlines()
    assert table[2] == markdown_row(card)
    assert len(table[2].strip("|").split("|")) == len(HEADLINE_COLUMNS)
    assert not list(tmp_path.glob(".*.tmp"))


def test_benchmark_command(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["benchmark", "classical", "--phase", "LP4", "--episodes", "2", "--out", str(tmp_path)]
    )
    assert result.exit_code == 0, result.output
    assert "[1/3] calm: 2 episodes in" in result.output
    assert "| classical | LP4 | thesis-v1 (first 2) |" in result.output
    card = json.loads((tmp_path / "scorecard.json").read_text())
    assert card["conditions"]["calm"]["episodes"] == 2
    assert (tmp_path / "scorecard.md").read_text().splitlines()[2] == markdown_row(card)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["classical", "--phase", "LP4", "--suite", "thesys"], "unknown suite 'thesys'; did you mean 'thesis'?"),
        (["classical", "--phase", "LP4-brake"], "not in suite thesis-v1"),
        (["classical"], "the classical controller needs --phase"),
        (["no-such-agent-xyz"], "cannot load agent 'no-such-agent-xyz'"),
        (["classical", "--phase", "LP4", "--episodes", "0"], "--episodes must be at least 1"),
    ],
)
def test_benchmark_refuses_bad_input_in_one_line(arguments: list[str], message: str, tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["benchmark", *arguments, "--out", str(tmp_path)])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output and isinstance(result.exception, SystemExit)
    assert result.output.strip().count("\n") == 0
    assert not (tmp_path / "scorecard.json").exists()


def test_benchmark_refuses_an_agent_judged_on_a_phase_outside_the_suite(tmp_path: Path) -> None:
    agent = load_agent(next(iter(bundled_agents())))
    agent.metadata = {k: v for k, v in agent.metadata.items() if k != "evaluate_on"} | {"phase": "LP4-brake"}
    path = agent.save(tmp_path / "variant.safetensors")
    result = CliRunner().invoke(app, ["benchmark", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert "is judged on phase 'LP4-brake', which is not in suite thesis-v1" in result.output
    assert "did you mean --phase LP4?" in result.output
