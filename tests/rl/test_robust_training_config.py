"""Training under model error and in a phase of drawn disturbances: ``TrainConfig.model_error`` and
``vessel`` reach the training envs (issue 30, item 5's plumbing)."""

from __future__ import annotations

import importlib.resources as resources

import numpy as np
import pytest

from asvdock.rl.config import TrainConfig, load_train_config, resolved_settings
from asvdock.rl.runner import build_env
from asvdock.util.config import ConfigError


def test_model_error_draws_each_training_episode_its_own_plant():
    config = TrainConfig(phase="LP4", model_error=0.2, n_envs=32, steps=1024)
    config.validate()
    venv = build_env(config, resolved_settings(config), None)
    venv.reset()
    factors = venv.venv.env.simulator.plant_factors
    mass = np.asarray(factors[0])
    assert mass.min() >= 0.8 and mass.max() <= 1.2 and np.ptp(mass) > 0.1


def test_a_vessel_file_beside_the_config_is_read(tmp_path):
    bundled = resources.files("asvdock.data").joinpath("vessel.toml").read_text()
    (tmp_path / "vessel.toml").write_text(bundled.replace('name = "supply-vessel-76m"', 'name = "mine"'))
    (tmp_path / "c.toml").write_text('phase = "LP4"\nvessel = "vessel.toml"\nsteps = 1024\nn_envs = 2\n')
    config = load_train_config(tmp_path / "c.toml")
    venv = build_env(config, resolved_settings(config), None)
    assert venv.venv.env.simulator.vessel.name == "mine"


@pytest.mark.parametrize(("value", "message"), [(1.5, "model_error"), ("0.2", "model_error")])
def test_a_bad_model_error_is_refused(tmp_path, value, message):
    (tmp_path / "c.toml").write_text(f'phase = "LP4"\nmodel_error = {value!r}\n'.replace("'", '"'))
    with pytest.raises(ConfigError, match=message):
        load_train_config(tmp_path / "c.toml")
