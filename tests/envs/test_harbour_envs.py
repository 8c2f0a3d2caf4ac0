"""The environments in another harbour: a non-convex one by ``harbour=``, berths and harbours as reset options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asvdock  # noqa: F401 - registers the ids
from asvdock.control import ClassicalController
from asvdock.envs import DockingVectorEnv
from asvdock.model.harbour import load_harbour


def test_a_random_policy_runs_in_the_non_convex_basin():
    env = gym.make("asvdock/LP4-v0", harbour="basin")
    assert env.unwrapped.phase.harbour.name == "basin"
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["target"][:2], [650.0, 158.6])
    rng = np.random.default_rng(0)
    for _ in range(400):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 5).astype(np.float32))
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        if terminated or truncated:
            obs, info = env.reset()
    obs, info = env.reset(options={"berth": "north quay"})
    np.testing.assert_allclose(info["target"][:2], load_harbour("basin").berths[1].pose[:2])
    env.close()


def test_the_classical_controller_runs_in_the_basin():
    env = gym.make("asvdock/LP5-v0", harbour="basin")
    controller = ClassicalController(env.unwrapped.phase)
    controller.reset(1)
    env.reset(seed=1)
    sim = env.unwrapped.simulator
    for _ in range(200):
        action = controller.act_state(sim.eta.copy(), sim.measurements.nu.copy(), sim.target.copy())
        _, reward, terminated, truncated, _ = env.step(np.asarray(action[0], dtype=np.float32))
        assert np.isfinite(reward)
        if terminated or truncated:
            break
    env.close()


def test_a_vector_env_over_several_harbours():
    env = DockingVectorEnv(num_envs=16, phase="LP4", harbour=["trondheim", "basin"])
    env.reset(seed=0)
    sim = env.simulator
    assert set(sim.harbour_index) == {0, 1}
    env.reset(seed=0, options={"harbour": "basin", "berth": ["west quay", "north quay"] * 8})
    assert np.all(sim.harbour_index == 1)
    np.testing.assert_array_equal(sim.berth_index, [0, 1] * 8)
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs, *_ = env.step(rng.uniform(-1, 1, (16, 5)))
        assert np.all(np.isfinite(obs))
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"harbours": "basin"})
    env.close()


def test_a_step_before_reset_is_refused():
    from asvdock.envs.docking import DockingEnv

    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        DockingEnv("LP4").step(np.zeros(5))
