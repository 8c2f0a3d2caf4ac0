"""The configs of the robust-agent tries load, with their phases beside them, and train under drawn
disturbances, sensing and model error."""

from __future__ import annotations

from pathlib import Path

import pytest
import shapely

from asvdock.rl.config import config_phase, load_train_config
from asvdock.sim.phase import load_phase

HERE = Path(__file__).parent


@pytest.mark.parametrize("path", sorted(HERE.glob("lp*-robust-*.toml")), ids=lambda p: p.stem)
def test_each_try_trains_under_drawn_weather_noisy_sensing_and_model_error(path):
    config = load_train_config(path)
    phase = config_phase(config)
    assert config.model_error == 0.2 and config.init_from in ("LP4", "LP5")
    assert set(phase.disturbances.drawn) == {
        "wind_speed",
        "wind_direction",
        "gust_sigma",
        "wave_height",
        "wave_direction",
    }
    assert phase.sensing.gnss_sigma_m == 0.5 and phase.start.current_speed == (0.0, 0.3)


def test_the_margin_phase_moves_the_target_half_a_metre_off_the_quay():
    plain, margin = load_phase("LP4"), load_phase(HERE / "LP4-margin.toml")
    assert abs(float(((margin.target_pose - plain.target_pose)[:2] ** 2).sum()) ** 0.5 - 0.5) < 1e-9
    quay = plain.harbour.docking_area.polygon.exterior
    gap = [quay.distance(shapely.Point(p.target_pose[:2])) for p in (plain, margin)]
    assert abs(gap[1] - gap[0] - 0.5) < 1e-6  # off the quay, not onto it
