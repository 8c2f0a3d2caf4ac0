"""Hyperparameter presets for training (thesis section 3.4, tables 3.3-3.4).

``thesis`` reproduces the thesis's settings as closely as Stable-Baselines3 allows;
``fast`` is what trains best per wall-clock second on a small CPU machine.
Each preset gives, per algorithm, the number of parallel environments, whether
rewards are normalised, the network (``net_arch``, ``activation``) and the SB3
constructor keywords.

Differences from the thesis that SB3 cannot express (documented in docs/training.md):
- PPO's value function shares the policy's epoch loop and KL early stop (Spinning Up
  trains it for 80 iterations at its own learning rate of 1e-3 without early stop).
- The policy mean is not passed through tanh; actions are clipped to [-1, 1] instead.
- DDPG uses one learning rate (1e-4) for actor and critic (thesis: 1e-4 / 1e-3) and no
  batch normalisation.
"""

from __future__ import annotations

from copy import deepcopy
from typing import Any

ALGORITHMS = ("ppo", "ddpg", "td3", "sac")


def _add_td3_and_sac(table: dict[str, dict[str, Any]]) -> None:
    """TD3 and SAC take DDPG's settings; SAC explores by its own entropy, without action noise."""
    table["td3"] = deepcopy(table["ddpg"])
    table["sac"] = {key: deepcopy(value) for key, value in table["ddpg"].items() if key != "action_noise"}


_THESIS: dict[str, dict[str, Any]] = {
    "ppo": {
        "n_envs": 16,
        "normalize_reward": False,
        "net_arch": {"pi": [400, 400], "vf": [400, 400]},
        "activation": "relu",
        "kwargs": {
            "n_steps": 1250,  # 16 x 1250 = 20,000 steps per update
            "batch_size": 20000,  # full-batch updates, as Spinning Up
            "n_epochs": 80,
            "learning_rate": 3e-4,
            "gamma": 0.99,
            "gae_lambda": 0.97,
            "clip_range": 0.2,
            "target_kl": 0.015,
            "ent_coef": 0.0,
        },
    },
    "ddpg": {
        "n_envs": 1,
        "normalize_reward": False,
        "net_arch": {"pi": [400, 300], "qf": [400, 300]},
        "activation": "relu",
        "action_noise": 0.1,
        "kwargs": {
            "learning_rate": 1e-4,
            "buffer_size": 1_000_000,
            "batch_size": 64,
            "tau": 1e-3,
            "gamma": 0.99,
            "learning_starts": 10_000,
            "train_freq": 1,
            "gradient_steps": 1,
        },
    },
}
_add_td3_and_sac(_THESIS)

_FAST: dict[str, dict[str, Any]] = {
    "ppo": {
        "n_envs": 64,
        "normalize_reward": True,
        "net_arch": {"pi": [64, 64], "vf": [64, 64]},
        "activation": "tanh",
        "kwargs": {
            "n_steps": 128,  # 64 x 128 = 8192 steps per update
            "batch_size": 2048,
            "n_epochs": 10,
            "learning_rate": 3e-4,
            "gamma": 0.99,
            "gae_lambda": 0.95,
            "clip_range": 0.2,
            "ent_coef": 0.0,
        },
    },
    "ddpg": {
        "n_envs": 16,
        "normalize_reward": True,
        "net_arch": {"pi": [64, 64], "qf": [64, 64]},
        "activation": "relu",
        "action_noise": 0.1,
        "kwargs": {
            "learning_rate": 1e-3,
            "buffer_size": 1_000_000,
            "batch_size": 256,
            "tau": 5e-3,
            "gamma": 0.99,
            "learning_starts": 5_000,
            "train_freq": 1,
            "gradient_steps": 2,
        },
    },
}
_add_td3_and_sac(_FAST)

PRESETS = {"thesis": _THESIS, "fast": _FAST}


def preset(name: str, algorithm: str) -> dict[str, Any]:
    """A copy of the preset's settings for an algorithm."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset '{name}': use one of {', '.join(PRESETS)}")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm '{algorithm}': use one of {', '.join(ALGORITHMS)}")
    return deepcopy(PRESETS[name][algorithm])
