"""asvdock: automatic docking of an autonomous surface vessel with deep reinforcement learning.

Importing the package registers the Gymnasium ids ``asvdock/LP1a-v0`` ... ``asvdock/LP5-v0``.
"""

from asvdock.envs.registration import register_envs

__version__ = "0.1.0"

register_envs()
