"""Tiny training configurations shared by the training and curriculum tests."""

from __future__ import annotations

from asvdock.rl.config import TrainConfig

TINY_HYPERPARAMETERS = {
    "ppo": {"n_steps": 64, "batch_size": 128, "n_epochs": 2},
    "ddpg": {"learning_starts": 100, "buffer_size": 5_000, "batch_size": 32, "gradient_steps": 1},
    "td3": {"learning_starts": 100, "buffer_size": 5_000, "batch_size": 32, "gradient_steps": 1},
    "sac": {"learning_starts": 100, "buffer_size": 5_000, "batch_size": 32, "gradient_steps": 1},
}


def tiny_config(algo: str = "ppo", phase: str = "LP1-eta", steps: int = 1024, **overrides) -> TrainConfig:
    """A run of a few thousand steps with 4 vessels, small networks and 200-step episodes."""
    critic = "vf" if algo == "ppo" else "qf"
    settings = {
        "phase": phase,
        "algo": algo,
        "steps": steps,
        "seed": 0,
        "n_envs": 4,
        "checkpoint_every": 512,
        "max_episode_steps": 200,
        "net_arch": {"pi": [16, 16], critic: [16, 16]},
        "hyperparameters": dict(TINY_HYPERPARAMETERS[algo]),
    }
    settings.update(overrides)
    return TrainConfig(**settings)
