"""Gymnasium environments of the learning phases and their Stable-Baselines3 adapter."""

from asvdock.envs.docking import DockingEnv
from asvdock.envs.sb3 import SB3VecEnv
from asvdock.envs.vector import DockingVectorEnv
from asvdock.envs.wrappers import SteadyStateCompensation, SteadyStateCompensator

__all__ = ["DockingEnv", "DockingVectorEnv", "SB3VecEnv", "SteadyStateCompensation", "SteadyStateCompensator"]
