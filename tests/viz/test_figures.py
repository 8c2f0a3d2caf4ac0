"""Figures: written as PNG and SVG, non-empty images of the expected size; reward maps' values."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from asvdock.agents.controllers import constant_controller
from asvdock.chart.plotting import save_figure
from asvdock.evaluation.rollout import evaluate
from asvdock.sim.phase import load_phase
from asvdock.viz.figures import (
    episode_figures,
    outcome,
    reward_map,
    reward_map_figure,
    robustness_figure,
    summary_figure,
    trajectory_figure,
)
from conftest import SHIELD_TERM, variant_phase


@pytest.fixture(scope="module")
def result():
    return evaluate(
        constant_controller([0.3, 0.3, 0.2, 0.1, 0.1]), "LP4", episodes=8, seed=2, max_steps=150, current=(0.25, 0.785),
        keep=1,
    )  # fmt: skip


def assert_image(path, size):
    image = iio.imread(path)
    assert image.shape[:2] == size, path
    assert image[..., :3].std() > 10, f"{path} looks blank"


def test_trajectory_figure_is_written_as_png_and_svg(tmp_path, result):
    paths = save_figure(trajectory_figure(result.trajectories[0], load_phase("LP4").harbour), tmp_path / "map")
    assert [p.name for p in paths] == ["map.png", "map.svg"]
    assert_image(paths[0], (1080, 720))  # 6 x 9 inch at 120 dpi
    svg = paths[1].read_text()
    assert svg.lstrip().startswith("<?xml") and "current" in svg


def test_episode_figures_are_all_written(tmp_path, result):
    paths = episode_figures(result.trajectories[0], load_phase("LP4").harbour, tmp_path, prefix="e0-")
    names = sorted(p.name for p in paths)
    assert names == sorted(
        f"e0-{n}.{f}" for n in ("trajectory", "states", "thrusters", "rewards") for f in ("png", "svg")
    )
    assert_image(tmp_path / "e0-states.png", (840, 1080))  # 9 x 7 inch
    assert_image(tmp_path / "e0-thrusters.png", (660, 1080))
    assert_image(tmp_path / "e0-rewards.png", (660, 1080))


def test_summary_figure(tmp_path, result):
    classes = {outcome(r) for r in result.records}
    assert classes <= {"success", "contact", "speed violation", "not docked"}
    paths = save_figure(summary_figure(result.records, load_phase("LP4").harbour), tmp_path / "summary")
    assert_image(paths[0], (960, 1320))


def test_reward_map_values_at_and_away_from_the_berth():
    phase = load_phase("LP4")
    xs, ys, maps = reward_map(phase, spacing=10.0, radius=100.0)
    assert set(maps) == {"r_obs", "r_dd", "r_psi"}
    i, j = np.argmin(np.abs(xs - 700.0)), np.argmin(np.abs(ys - 529.5))
    assert maps["r_dd"][i, j] == pytest.approx(2.5)  # at the berth pose, at its heading
    assert maps["r_psi"][i, j] == pytest.approx(2.5)
    assert maps["r_dd"][0, -1] < 1e-6  # 100 m away
    assert np.isnan(maps["r_dd"][:, 0]).all()  # 100 m west of the berth is land
    turned = reward_map(phase, heading=phase.target_pose[2] + np.pi, spacing=10.0, radius=100.0)[2]
    assert np.nanmax(turned["r_dd"]) == 0.0  # facing away: no distance reward (eq. 3.23b)


@pytest.mark.parametrize(
    ("base", "plain_name", "table"), [("LP5-brake", "LP5", {}), ("LP3-near-field", "LP3", SHIELD_TERM)]
)
def test_reward_map_of_a_variant_with_motion_terms_shows_its_static_terms(base, plain_name, table):
    plain = reward_map(load_phase(plain_name), spacing=50.0)[2]
    maps = reward_map(variant_phase(base, **table), spacing=50.0)[2]
    assert set(maps) == set(plain)


def test_reward_map_figure(tmp_path):
    paths = save_figure(reward_map_figure("LP2-a", spacing=10.0), tmp_path / "reward-map")
    assert_image(paths[0], (456, 1296))  # 3 panels (r_obs, r_fa, sum) of 3.6 x 3.8 inch


def test_robustness_figure_has_one_panel_per_axis_with_both_controllers():
    rows = [
        {"axis": axis, "unit": unit, "magnitude": m, "controller": c, "success_rate": 1 - m / 20, "contact_rate": 0.1}
        for axis, unit in (("wind", "m/s"), ("current", "m/s"))
        for m in (0.0, 10.0)
        for c in ("LP4", "classical")
    ]
    figure = robustness_figure(rows, "title")
    panels = [ax for ax in figure.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == ["wind", "current"]
    assert panels[0].get_xlabel() == "mean wind speed V_w [m/s]"
    assert all(len(ax.lines) == 4 for ax in panels)  # success and contact of two controllers
