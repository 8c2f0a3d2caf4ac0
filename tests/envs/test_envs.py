"""Gymnasium environments: checker, determinism, single vs batched, make_vec, SB3 adapter, render, compensation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.vec_env import VecEnv

import asvdock  # noqa: F401 - registers the ids
from asvdock.envs import DockingEnv, DockingVectorEnv, SB3VecEnv, SteadyStateCompensation, SteadyStateCompensator
from asvdock.envs.registration import ENV_IDS
from asvdock.model.scene import near_fields


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_check_env_passes_for_every_id(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == 1200
    env.close()


def test_render_rgb_array():
    env = gym.make("asvdock/LP4-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5
    env.close()
    vector = DockingVectorEnv(2, "LP4", render_mode="rgb_array")
    vector.reset(seed=0)
    assert vector.render().shape == (480, 640, 3)
    vector.close()


def test_render_draws_the_first_vessels_own_harbour():
    """With several harbours the frame is of the harbour vessel 0's episode is in, redrawn when it changes."""
    vector = DockingVectorEnv(2, "LP4", harbour=["trondheim", "basin"], render_mode="rgb_array")
    frames = {}
    for seed in range(20):
        vector.reset(seed=seed)
        sim = vector.simulator
        frames.setdefault(sim.harbours[int(sim.harbour_index[0])].name, vector.render())
        if len(frames) == 2:
            break
    assert set(frames) == {"trondheim", "basin"}
    assert not np.array_equal(frames["trondheim"], frames["basin"])
    vector.close()


def rollout(env, seed, actions, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    trajectory = [obs]
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        trajectory.append(np.append(obs, [reward, terminated, truncated]))
        if terminated or truncated:
            break
    return trajectory


@pytest.mark.parametrize("env_id", ["asvdock/LP2a-v0", "asvdock/LP5-v0", "asvdock/LP4extended-v0"])
def test_seeded_resets_and_steps_are_deterministic(env_id):
    actions = np.random.default_rng(0).uniform(-1, 1, (60, 5)).astype(np.float32)
    first = rollout(gym.make(env_id), 3, actions)
    second = rollout(gym.make(env_id), 3, actions)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    other = rollout(gym.make(env_id), 4, actions)
    assert not np.array_equal(first[0], other[0])


def test_reset_options_and_info():
    env = DockingEnv("LP4")
    state = [620.0, 600.0, 0.1, 0.5, 0.0, 0.0]
    obs, info = env.reset(seed=0, options={"state": state, "target": [700.0, 640.0, 0.0]})
    np.testing.assert_allclose(info["eta"], state[:3])
    np.testing.assert_allclose(info["target"], [700, 640, 0])
    assert obs.dtype == np.float32 and obs.shape == (9,)
    _, _, _, _, info = env.step(np.zeros(5, dtype=np.float32))
    for key in ("r_obs", "r_dd", "r_psi", "r_ddot", "d_d", "d_d_dot", "psi_tilde", "l", "h", "d_obs", "eta", "nu"):
        assert key in info, key
    np.testing.assert_allclose(info["action"], [15.0, 15.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="entry 3"):
        env.step(np.array([0, 0, 0, np.nan, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"start": state})
    with pytest.raises(ValueError, match="state"):
        env.reset(options={"state": [1.0, 2.0]})


def test_make_kwargs_configure_the_scene(tmp_path):
    env = gym.make("asvdock/LP4-v0", current=(0.25, np.pi / 4), max_episode_steps=7)
    env.reset(seed=0, options={"state": [600.0, 650.0, 0.0, 0.0, 0.0, 0.0]})
    for step in range(7):
        _, _, terminated, truncated, info = env.step(np.zeros(5, dtype=np.float32))
        assert truncated == (step == 6) and not terminated
    # action 0 is 15 kN ahead on both azimuths (the centre of [-70, 100]); sway is the current's alone
    assert info["nu"][1] == pytest.approx(0.25 / np.sqrt(2), abs=1e-9)
    assert info["nu"][0] > 0.25 / np.sqrt(2)
    with pytest.raises(ValueError, match="current"):
        DockingEnv("LP4", current=(-1.0, 0.0))


def test_batched_env_equals_single_env_vessel_for_vessel():
    n, steps = 6, 40
    vector = DockingVectorEnv(n, "LP2-a", max_episode_steps=25)
    obs, info = vector.reset(seed=11)
    states = np.hstack([info["eta"], vector.simulator.nu_r])
    targets = info["target"]
    actions = np.random.default_rng(12).uniform(-1.2, 1.2, (steps, n, 5)).astype(np.float32)
    vector_obs = [obs]
    vector_steps = []
    for t in range(steps):
        obs, reward, terminated, truncated, info = vector.step(actions[t])
        vector_steps.append((obs, reward, terminated, truncated, info))
    for i in range(n):
        single = gym.make("asvdock/LP2a-v0", max_episode_steps=25)
        s_obs, _ = single.reset(seed=0, options={"state": states[i], "target": targets[i]})
        np.testing.assert_allclose(s_obs, vector_obs[0][i], rtol=1e-6, atol=1e-6)
        for t in range(steps):
            s_obs, s_reward, s_term, s_trunc, s_info = single.step(actions[t, i])
            v_obs, v_reward, v_term, v_trunc, v_info = vector_steps[t]
            assert (s_term, s_trunc) == (v_term[i], v_trunc[i])
            assert s_reward == pytest.approx(v_reward[i], abs=1e-9)
            np.testing.assert_allclose(s_info["eta"], v_info["eta"][i], atol=1e-9)
            if s_term or s_trunc:
                # same-step autoreset: the vector env returns the new episode, final_obs the old one's last
                assert v_info["_final_obs"][i]
                np.testing.assert_allclose(v_info["final_obs"][i], s_obs, rtol=1e-6, atol=1e-6)
                np.testing.assert_allclose(v_info["final_info"]["eta"][i], s_info["eta"], atol=1e-9)
                assert not np.allclose(v_obs[i], s_obs)
                break
            np.testing.assert_allclose(v_obs[i], s_obs, rtol=1e-6, atol=1e-6)
        else:
            pytest.fail("episodes should end within 25 steps")


def test_make_vec_returns_the_batched_env():
    env = gym.make_vec("asvdock/LP4-v0", num_envs=4, vectorization_mode="vector_entry_point", max_episode_steps=3)
    assert isinstance(env, DockingVectorEnv) and env.num_envs == 4
    env.reset(seed=0)
    for _ in range(3):
        _, _, terminated, truncated, info = env.step(np.zeros((4, 5), dtype=np.float32))
    assert np.all(truncated | terminated) and np.all(info["_final_obs"])
    _, _, _, truncated, _ = env.step(np.zeros((4, 5), dtype=np.float32))
    assert not np.any(truncated)  # the episodes were reset in the same step
    env.close()


def test_sb3_adapter_terminal_observation_and_time_limit():
    from stable_baselines3.common.env_checker import check_env as _unused  # noqa: F401 - importable

    vec = SB3VecEnv(DockingVectorEnv(3, "LP4", max_episode_steps=5))
    assert isinstance(vec, VecEnv) and vec.num_envs == 3
    vec.seed(1)
    obs = vec.reset()
    assert obs.shape == (3, 9)
    for _ in range(5):
        obs, reward, dones, infos = vec.step(np.zeros((3, 5), dtype=np.float32))
        assert reward.dtype == np.float32 and len(infos) == 3
    assert np.all(dones)
    for i in range(3):
        assert infos[i]["TimeLimit.truncated"] is True
        assert infos[i]["terminal_observation"].shape == (9,)
        assert not np.allclose(infos[i]["terminal_observation"], obs[i])
    # a contact ends an episode early and is not a time-limit truncation
    vec.env.reset(seed=0, options={"state": [125.0, 700.0, np.pi, 2.0, 0.0, 0.0]})
    _, _, dones, infos = vec.step(np.zeros((3, 5), dtype=np.float32))
    assert np.all(dones) and all(info["TimeLimit.truncated"] is False for info in infos)
    assert vec.get_attr("max_episode_steps") == [5, 5, 5]
    assert vec.env_is_wrapped(gym.Wrapper) == [False] * 3
    vec.close()


def test_sb3_can_train_on_the_adapter():
    from stable_baselines3 import PPO

    vec = SB3VecEnv(DockingVectorEnv(2, "LP4", max_episode_steps=20))
    model = PPO("MlpPolicy", vec, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=32)
    vec.close()


def test_steady_state_compensation_integrates_and_saturates():
    comp = SteadyStateCompensator(2)
    obs = np.zeros((2, 9))
    obs[:, 0] = [10.0, -1e6]
    obs[:, 1] = [100.0, 1e6]
    first = comp(obs)
    np.testing.assert_allclose(comp.error[0], [1e-4 * 10.0, 1e-5 * 100.0])
    np.testing.assert_allclose(first[0, :2], [10.0 + 1e-3, 100.0 + 1e-3])
    np.testing.assert_allclose(comp.error[1], [-10.0, 10.0])  # clipped at (10 m, 50 m)
    comp(obs)
    np.testing.assert_allclose(comp.error[0], [2e-3, 2e-3])
    for _ in range(10):
        comp(obs)
    np.testing.assert_allclose(comp.error[1], [-10.0, 50.0])
    assert np.all(obs[:, 2:] == 0) and obs[0, 0] == 10.0  # the input is not modified
    comp.reset([1])
    assert np.all(comp.error[1] == 0) and np.all(comp.error[0] != 0)
    env = SteadyStateCompensation(DockingEnv("LP4"))
    raw, _ = env.unwrapped.reset(seed=0, options={"state": [600.0, 600.0, 0.0, 0.0, 0.0, 0.0]})
    compensated, _ = env.reset(seed=0, options={"state": [600.0, 600.0, 0.0, 0.0, 0.0, 0.0]})
    np.testing.assert_allclose(compensated[:2], raw[:2] + np.array([1e-4 * raw[0], 1e-5 * raw[1]]), rtol=1e-6)
    np.testing.assert_array_equal(compensated[2:], raw[2:])


def test_compensation_recomputes_the_near_field_inputs_from_the_shifted_position():
    assert SteadyStateCompensation(DockingEnv("LP3-near-field")).compensator.near_field_column == 9
    comp = SteadyStateCompensator(1, gains=(0.0, 0.0), near_field_column=9)
    comp.error[:] = [2.0, -1.0]
    obs = np.zeros((1, 11))
    obs[0, :2] = [3.0, 0.0]
    obs[0, -2:] = near_fields(np.array([3.0]), np.array([0.0])).T
    compensated = comp(obs)
    np.testing.assert_allclose(compensated[0, :2], [5.0, -1.0])
    np.testing.assert_allclose(compensated[0, -2:], near_fields(np.array([5.0]), np.array([-1.0]))[:, 0])
