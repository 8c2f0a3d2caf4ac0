"""Evaluation over a set of harbours (asvdock.evaluation.harbour_set, ``asvdock harbour evaluate``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from asvdock.evaluation.harbour_set import evaluate_harbour_set
from asvdock.model.harbour_family import read_harbour_set
from asvdock.util.config import ConfigError

GENERATED = Path(__file__).parents[2] / "examples" / "harbours" / "generated"


@pytest.fixture(scope="module")
def short_runs():
    """The LP4 agent and the classical controller for 60 s from the same 2 starts in each example harbour."""
    return [evaluate_harbour_set(c, "LP4", GENERATED, episodes=2, seed=3, max_steps=60) for c in ("LP4", "classical")]


def test_every_harbour_of_the_set_gets_its_episodes_with_its_family(short_runs):
    rows = read_harbour_set(GENERATED)
    for result in short_runs:
        assert len(result.records) == 2 * len(rows)
        assert [r["family"] for r in result.records[::2]] == [row["family"] for row in rows]
        families = result.families()
        assert set(families) == {row["family"] for row in rows} | {"all"}
        assert families["all"]["episodes"] == len(result.records)
        assert sum(families[name]["episodes"] for name in families if name != "all") == len(result.records)


def test_every_controller_meets_the_same_starts(short_runs):
    agent, classical = short_runs
    columns = ("harbour", "start_x", "start_y", "start_psi", "start_u", "target_x", "target_y")
    assert [[r[c] for c in columns] for r in agent.records] == [[r[c] for c in columns] for r in classical.records]


def test_the_results_are_written_with_a_row_per_family(short_runs, tmp_path):
    paths = short_runs[0].write(tmp_path)
    assert [p.name for p in paths] == ["metrics.csv", "families.csv", "metrics.json"]
    with (tmp_path / "families.csv").open() as handle:
        assert [row["family"] for row in csv.DictReader(handle)][-1] == "all"
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert record["episodes_per_harbour"] == 2 and record["families"]["all"]["episodes"] == 12


def test_a_folder_without_an_index_or_with_a_missing_file_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"no index\.csv"):
        read_harbour_set(tmp_path)
    (tmp_path / "index.csv").write_text("file,family\nnone.toml,convex\n")
    with pytest.raises(ConfigError, match=r"names none\.toml, which is not in"):
        read_harbour_set(tmp_path)


def test_results_md_shows_each_run_per_family(short_runs, tmp_path):
    from asvdock.evaluation.report import held_out_section

    assert held_out_section(tmp_path) == []  # no run: no section
    short_runs[0].write(tmp_path / "LP4-LP4")
    short_runs[1].write(tmp_path / "classical-LP4")
    lines = held_out_section(tmp_path)
    rows = [line for line in lines if line.startswith("| LP4 |") or line.startswith("| classical |")]
    assert len(rows) == 2 * 4  # convex, moored, piers, all for each
    assert rows[3].startswith("| LP4 | LP4 | all | 6 | 12 |")
