"""Classical docking control (issue 7): approach guidance, heading reference, DP PID, thrust allocation.

``ClassicalController(phase)`` is a state-based controller (``needs_state = True``) with
``reset(indices)`` and ``act_state(eta, nu, target) -> actions (N, k)`` in [-1, 1]; see
``docs/control.md`` for the design, its gains and measured results.
"""

from asvdock.control.allocation import ThrustAllocator, normalised_action
from asvdock.control.controller import ClassicalController
from asvdock.control.dp import DynamicPositioning, HeadingReference
from asvdock.control.gains import ControllerGains, pid_matrices
from asvdock.control.guidance import STAGE_NAMES, ApproachGuidance

__all__ = [
    "STAGE_NAMES",
    "ApproachGuidance",
    "ClassicalController",
    "ControllerGains",
    "DynamicPositioning",
    "HeadingReference",
    "ThrustAllocator",
    "normalised_action",
    "pid_matrices",
]
