"""asvdock: automatic docking of an autonomous surface vessel with deep reinforcement learning.

Importing the package registers the Gymnasium ids ``asvdock/LP1a-v0`` ... ``asvdock/LP5-v0``.
"""

from asvdock.envs.registration import register_envs
from asvdock.util.provenance import asvdock_version

__version__ = asvdock_version()

register_envs()


def load_agent(path_or_name, phase=None):
    """Load an agent file or a bundled agent by name (see :func:`asvdock.agents.files.load_agent`)."""
    from asvdock.agents.files import load_agent as _load_agent

    return _load_agent(path_or_name, phase)
