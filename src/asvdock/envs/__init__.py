"""Gymnasium environments of the learning phases and their Stable-Baselines3 adapter.

``SB3VecEnv`` is imported on first use, so that ``import asvdock`` does not load
Stable-Baselines3 and torch.
"""

from asvdock.envs.docking import DockingEnv
from asvdock.envs.vector import DockingVectorEnv
from asvdock.envs.wrappers import SteadyStateCompensation, SteadyStateCompensator

__all__ = ["DockingEnv", "DockingVectorEnv", "SB3VecEnv", "SteadyStateCompensation", "SteadyStateCompensator"]


def __getattr__(name: str):
    if name == "SB3VecEnv":
        from asvdock.envs.sb3 import SB3VecEnv

        return SB3VecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
