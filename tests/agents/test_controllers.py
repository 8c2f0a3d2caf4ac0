"""Resolving CONTROLLER strings and the batched interface over every kind of controller."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from asvdock.agents.controllers import (
    BatchedController,
    ControllerError,
    constant_controller,
    resolve_controller,
    wrap_controller,
)
from asvdock.sim.phase import load_phase

OBS = np.zeros((3, 9), dtype=np.float32)
ETA = np.tile([800.0, 600.0, 0.0], (3, 1))
NU = np.zeros((3, 3))
TARGET = np.tile([700.0, 529.5, -np.pi / 27], (3, 1))


class FakeAgent:
    phase = "LP4"
    observation_names = load_phase("LP4").observation_names

    def act(self, obs, deterministic=True):
        assert deterministic
        return np.full((len(obs), 5), 0.5)


class FakeStateController:
    needs_state = True

    def __init__(self):
        self.resets = 0

    def reset(self, indices=None):
        assert indices is None
        self.resets += 1

    def act_state(self, eta, nu, target):
        return np.clip((target[:, :1] - eta[:, :1]) / 100.0, -1, 1) * np.ones((len(eta), 5))


def test_callable_object_and_state_controller_share_one_interface():
    plain = resolve_controller(constant_controller([0.1, 0.2, 0.3, 0.4, 0.5]))
    assert plain.kind == "callable" and not plain.needs_state
    np.testing.assert_allclose(plain.act(OBS, ETA, NU, TARGET, 5)[2], [0.1, 0.2, 0.3, 0.4, 0.5])
    agent = resolve_controller(FakeAgent(), load_phase("LP4"))
    assert agent.kind == "agent" and agent.phase == "LP4"
    assert np.all(agent.act(OBS, ETA, NU, TARGET, 5) == 0.5)
    inner = FakeStateController()
    state = resolve_controller(inner)
    assert state.needs_state
    state.reset(3)
    assert inner.resets == 1
    np.testing.assert_allclose(state.act(OBS, ETA, NU, TARGET, 5), -1.0)


def test_single_action_is_broadcast_and_wrong_shapes_are_named():
    broadcast = resolve_controller(lambda obs: np.array([0.0, 0.0, 0.0, 0.0, 1.0]))
    assert broadcast.act(OBS, ETA, NU, TARGET, 5).shape == (3, 5)
    wrong = wrap_controller(lambda obs: np.zeros((3, 4)), name="mine")
    with pytest.raises(
        ControllerError, match=r"controller 'mine' returned actions of shape \(3, 4\); expected \(3, 5\)"
    ):
        wrong.act(OBS, ETA, NU, TARGET, 5)


def test_not_a_controller_is_rejected():
    with pytest.raises(ControllerError, match="neither callable nor has act"):
        resolve_controller(42)
    with pytest.raises(ControllerError, match="needs_state = True but no act_state"):
        resolve_controller(type("Broken", (), {"needs_state": True})())
    assert isinstance(resolve_controller(resolve_controller(print)), BatchedController)


def test_agent_observing_another_state_vector_is_rejected():
    with pytest.raises(ControllerError, match="evaluate it with --phase LP4"):
        resolve_controller(FakeAgent(), load_phase("LP5"))


def test_module_callable_strings(tmp_path, monkeypatch):
    (tmp_path / "user_ctl.py").write_text(
        "import numpy as np\n"
        "def act(obs):\n    return np.zeros((len(obs), 5))\n"
        "class Policy:\n    def __init__(self, phase):\n        self.phase = phase\n"
        "    def act(self, obs, deterministic=True):\n        return np.ones((len(obs), 5))\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    function = resolve_controller("user_ctl:act", load_phase("LP4"))
    assert function.kind == "callable" and function.name == "user_ctl:act"
    policy = resolve_controller("user_ctl:Policy", load_phase("LP4"))
    assert policy.kind == "agent" and policy.phase == "LP4"
    with pytest.raises(ControllerError, match="module 'user_ctl' has no attribute 'missing'"):
        resolve_controller("user_ctl:missing")
    with pytest.raises(ControllerError, match="cannot import module 'no_such_pkg_abc'"):
        resolve_controller("no_such_pkg_abc:act")
    with pytest.raises(ControllerError, match=r"expected 'package\.module:callable'"):
        resolve_controller("user_ctl:")


def test_unknown_agent_name_or_file_is_a_clear_error(tmp_path):
    with pytest.raises(ControllerError, match="cannot load agent"):
        resolve_controller(str(tmp_path / "missing-agent.safetensors"))
    with pytest.raises(ControllerError, match="empty controller"):
        resolve_controller("  ")


def test_missing_agents_module_is_explained(monkeypatch):
    monkeypatch.setitem(sys.modules, "asvdock.agents.files", None)
    with pytest.raises(ControllerError, match=r"asvdock.agents.files \(issue 3\)"):
        resolve_controller("LP5")


def test_classical_needs_its_module_and_a_phase(monkeypatch):
    monkeypatch.setitem(sys.modules, "asvdock.control", None)
    with pytest.raises(ControllerError, match=r"classical controller \(asvdock.control, issue 7\)"):
        resolve_controller("classical", load_phase("LP4"))
    monkeypatch.undo()
    pytest.importorskip("asvdock.control")
    with pytest.raises(ControllerError, match="needs a phase"):
        resolve_controller("classical")
    classical = resolve_controller("classical", load_phase("LP4"))
    assert classical.needs_state
