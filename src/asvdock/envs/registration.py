"""Gymnasium ids of the bundled learning phases (``asvdock/LP1a-v0`` ... ``asvdock/LP5-v0``)."""

from __future__ import annotations

import gymnasium as gym

ENV_IDS = {
    "asvdock/LP1a-v0": "LP1-a",
    "asvdock/LP1eta-v0": "LP1-eta",
    "asvdock/LP2a-v0": "LP2-a",
    "asvdock/LP2eta-v0": "LP2-eta",
    "asvdock/LP3-v0": "LP3",
    "asvdock/LP4-v0": "LP4",
    "asvdock/LP4penalty-v0": "LP4-penalty",
    "asvdock/LP4extended-v0": "LP4-extended",
    "asvdock/LP5-v0": "LP5",
}
"""Registered id -> bundled phase name."""

DEFAULT_EPISODE_STEPS = 1200


def register_envs() -> None:
    """Register every id with a single-env and a batched (``vector_entry_point``) constructor."""
    for env_id, phase in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="asvdock.envs.docking:DockingEnv",
            vector_entry_point="asvdock.envs.vector:DockingVectorEnv",
            max_episode_steps=DEFAULT_EPISODE_STEPS,
            kwargs={"phase": phase},
        )
