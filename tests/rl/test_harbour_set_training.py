"""Training over a set of harbours: ``TrainConfig.harbours`` (issue 29, item 5's plumbing)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from asvdock.rl.config import TrainConfig, resolved_settings
from asvdock.rl.runner import build_env
from asvdock.util.config import ConfigError

GENERATED = Path(__file__).parents[2] / "examples" / "harbours" / "generated"


def test_the_training_envs_draw_their_harbours_from_the_set():
    config = TrainConfig(phase="LP4", harbours=str(GENERATED), n_envs=64, steps=1024)
    config.validate()
    venv = build_env(config, resolved_settings(config), None)
    venv.reset()
    simulator = venv.venv.env.simulator
    assert sorted(h.name for h in simulator.harbours) == sorted(p.stem for p in GENERATED.glob("*.toml"))
    assert len(np.unique(simulator.harbour_index)) == len(simulator.harbours)  # 64 vessels over 6 harbours


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"harbour": "basin"}, "give harbour or harbours, not both"),
        ({"harbours": "."}, r"no index\.csv"),
    ],
)
def test_a_bad_harbour_set_is_refused(settings, message):
    config = TrainConfig(phase="LP4", **({"harbours": str(GENERATED)} | settings))
    with pytest.raises(ConfigError, match=message):
        config.validate()
