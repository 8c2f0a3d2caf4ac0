"""The robustness sweep (issue 30 item 4): its axes, their conditions, and the sweep's rows and files."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from asvdock.evaluation.robustness import (
    AXES,
    ROBUSTNESS_FILES,
    Condition,
    axes_named,
    onshore_direction,
    robustness_sweep,
)
from asvdock.evaluation.rollout import evaluate
from asvdock.evaluation.scorecard import draw_starts
from asvdock.viz.figures import robustness_figure
from conftest import cached_phase

EPISODES, STEPS, SEED = 3, 5, 4
"""A tiny sweep: a few starts, a few steps (enough for the disturbances to move the vessels)."""
DIRECTION = -1.5


@pytest.fixture(scope="module")
def sweep():
    return robustness_sweep("LP4", episodes=EPISODES, seed=SEED, axes="wind,current", max_steps=STEPS)


@pytest.mark.parametrize("name", sorted(AXES))
def test_magnitude_zero_of_every_axis_is_calm_water(name):
    condition = AXES[name].condition(0.0, DIRECTION)
    assert condition == Condition()
    assert condition.options() == {"current": None, "disturbances": None, "sensing": None, "model_error": None}
    assert AXES[name].magnitudes[0] == 0.0 and list(AXES[name].magnitudes) == sorted(AXES[name].magnitudes)


def test_each_magnitude_becomes_the_stated_settings():
    wind = AXES["wind"].condition(10.0, DIRECTION).disturbances
    assert (wind.wind_speed, wind.gust_sigma, wind.wind_direction, wind.wave_height) == (10.0, 1.5, DIRECTION, 0.0)
    waves = AXES["waves"].condition(1.0, DIRECTION).disturbances
    assert (waves.wave_height, waves.wave_period, waves.wave_direction, waves.wind_speed) == (1.0, 4.0, DIRECTION, 0.0)
    current = AXES["current"].condition(0.25, DIRECTION)
    assert current.current == (0.25, DIRECTION) and current.disturbances is None
    half = AXES["combined"].condition(0.5, DIRECTION)
    d = half.disturbances
    assert (d.wind_speed, d.gust_sigma, d.wave_height, half.current) == (5.0, 0.75, 0.5, (0.125, DIRECTION))
    assert d.wave_period == pytest.approx(4.0 * math.sqrt(0.5))
    assert half.columns() == {
        "wind_speed_m_s": 5.0,
        "gust_sigma_m_s": 0.75,
        "wave_height_m": 0.5,
        "wave_period_s": d.wave_period,
        "current_speed_m_s": 0.125,
        "gnss_sigma_m": 0.25,
        "gnss_bias_sigma_m": 0.125,
        "heading_sigma_deg": 0.25,
        "model_error": 0.1,
    }
    gnss = AXES["gnss"].condition(2.0, DIRECTION)
    assert gnss.disturbances is None and gnss.current is None
    s = gnss.sensing
    assert (s.gnss_sigma_m, s.gnss_bias_sigma_m, s.gnss_bias_time_constant_s, s.heading_sigma_deg) == (2, 1, 300, 2)
    assert AXES["gnss"].condition(0.0, DIRECTION) == AXES["wind"].condition(0.0, DIRECTION)  # calm: run once
    assert half.options()["model_error"] == 0.1 and AXES["combined"].condition(1.0, DIRECTION).model_error == 0.2
    model_error = AXES["model_error"].condition(0.4, DIRECTION)
    assert model_error == Condition(model_error=0.4) and model_error.options()["model_error"] == 0.4
    assert AXES["model_error"].magnitudes[-1] == 0.4


def test_the_disturbances_go_onto_the_quay_beam_on_to_the_berth():
    phase = cached_phase("LP4")
    direction = onshore_direction(phase)
    berth_heading = phase.target_pose[2]
    assert direction == pytest.approx(berth_heading - math.pi / 2, abs=1e-3)  # the quay line, to its rounding
    beyond = phase.target_pose[:2] + 20.0 * np.array([math.cos(direction), math.sin(direction)])
    assert not phase.harbour.docking_area.contains(beyond[None])  # 20 m that way is land


def test_axes_are_chosen_by_name_with_clear_errors():
    assert [axis.name for axis in axes_named(None)] == list(AXES)
    assert [axis.name for axis in axes_named(" waves,wind,waves ")] == ["waves", "wind"]
    with pytest.raises(ValueError, match="unknown axis 'wnd'; did you mean 'wind'"):
        axes_named("wnd")
    assert [axis.name for axis in axes_named(["gnss", "model_error"])] == ["gnss", "model_error"]
    with pytest.raises(ValueError, match="at least one"):
        axes_named(",")


def test_calm_water_gives_exactly_a_plain_evaluation_on_the_same_starts(sweep):
    phase = cached_phase("LP4")
    starts, targets = draw_starts(phase, EPISODES, SEED)
    plain = evaluate("LP4", phase, starts=starts, targets=targets, seed=SEED, max_steps=STEPS)
    calm = [cell for cell in sweep.cells if cell.magnitude == 0.0 and cell.controller == "LP4"]
    assert len(calm) == 2  # one per axis, the same evaluation
    for cell in calm:
        assert json.dumps(cell.evaluation.records) == json.dumps(plain.records)


def test_agent_and_classical_meet_the_same_starts_in_every_condition(sweep):
    columns = [f"start_{k}" for k in ("x", "y", "psi", "u", "v", "r")] + [f"target_{k}" for k in ("x", "y", "psi")]
    first = [[r[c] for c in columns] for r in sweep.cells[0].evaluation.records]
    for cell in sweep.cells:
        assert [[r[c] for c in columns] for r in cell.evaluation.records] == first
    assert {cell.controller for cell in sweep.cells} == {"LP4", "classical"}


def test_the_disturbances_reach_the_vessels(sweep):
    calm, windy = (
        next(c for c in sweep.cells if c.axis.name == "wind" and c.magnitude == m and c.controller == "classical")
        for m in (0.0, 20.0)
    )
    moved = [r["final_x_m"] for r in windy.evaluation.records] != [r["final_x_m"] for r in calm.evaluation.records]
    assert moved
    current = next(c for c in sweep.cells if c.axis.name == "current" and c.magnitude == 0.5)
    assert {r["current_speed_m_s"] for r in current.evaluation.records} == {0.5}


def test_the_rows_cover_the_grid_and_calm_water_is_run_once(sweep):
    rows = sweep.rows()
    grid = [(a, m, c) for a in ("wind", "current") for m in AXES[a].magnitudes for c in ("LP4", "classical")]
    assert [(r["axis"], r["magnitude"], r["controller"]) for r in rows] == grid
    assert sweep.settings["evaluations"] == len(grid) - 2
    assert all(r["episodes"] == EPISODES for r in rows)
    assert sweep.settings["agent"]["sha256"] and sweep.settings["max_steps"] == STEPS


def test_a_seeded_sweep_is_reproducible(sweep):
    again = robustness_sweep("LP4", episodes=EPISODES, seed=SEED, axes=["wind", "current"], max_steps=STEPS)
    assert json.dumps(again.rows()) == json.dumps(sweep.rows())


def test_the_sweep_writes_its_table_figure_and_record(sweep, tmp_path):
    paths = sweep.write(tmp_path, robustness_figure(sweep.rows(), "test"))
    assert sorted(path.name for path in paths) == sorted(ROBUSTNESS_FILES)
    with (tmp_path / "robustness.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == len(sweep.rows()) and rows[0]["axis"] == "wind" and rows[0]["controller"] == "LP4"
    record = json.loads((tmp_path / "robustness.json").read_text())
    assert record["settings"]["episodes"] == EPISODES and record["asvdock"]["git_commit"]
    assert set(record["settings"]["axes"]) == {"wind", "current"}
    assert (tmp_path / "robustness.png").stat().st_size > 0 and (tmp_path / "robustness.svg").stat().st_size > 0
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary file left


def test_bad_settings_are_refused_before_any_rollout():
    with pytest.raises(ValueError, match="--episodes must be at least 1, got 0"):
        robustness_sweep("LP4", episodes=0)
    with pytest.raises(ValueError, match="classical controller runs beside it"):
        robustness_sweep("classical", phase="LP4")


def test_any_direction_draws_each_episode_its_own_directions():
    """``directions="any"``: the wind's, the waves' and the current's directions drawn per episode, apart."""
    swept = robustness_sweep("LP4", episodes=8, seed=SEED, axes="combined", max_steps=STEPS, directions="any")
    assert swept.settings["directions"] == "any" and swept.settings["direction_deg"] == [-180.0, 180.0]
    full = next(c for c in swept.cells if c.magnitude == 1.0 and c.controller == "classical")
    assert full.condition.disturbances.wind_direction == (-math.pi, math.pi)
    currents = [r["current_direction_rad"] for r in full.evaluation.records]
    assert len(set(currents)) == 8 and all(-math.pi <= d <= math.pi for d in currents)
    onshore = robustness_sweep("LP4", episodes=8, seed=SEED, axes="combined", max_steps=STEPS)
    same = next(c for c in onshore.cells if c.magnitude == 1.0 and c.controller == "classical")
    assert len({r["current_direction_rad"] for r in same.evaluation.records}) == 1
    with pytest.raises(ValueError, match="--directions must be one of onshore, any, got 'north'"):
        robustness_sweep("LP4", episodes=2, directions="north")
