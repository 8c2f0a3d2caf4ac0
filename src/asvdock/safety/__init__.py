"""Safety filters handed to the simulator (not in the thesis): the contact shield.

The simulator never builds a filter itself (it sits below this layer); a phase that needs one
(``shielded``, the ``shield`` reward term, ``recoverable`` starts) gets it from
:func:`shielded_simulator`, which every environment and tool that builds a simulator goes through.
"""

from __future__ import annotations

from asvdock.model.vessel import VesselParams
from asvdock.safety.shield import ContactShield
from asvdock.sim.phase import Phase
from asvdock.sim.simulator import DockingSimulator

__all__ = ["ContactShield", "shielded_simulator"]


def shielded_simulator(
    phase: Phase,
    num_vessels: int,
    vessel: VesselParams | None = None,
    current: tuple[float, float] | None = None,
) -> DockingSimulator:
    """A :class:`DockingSimulator` of ``phase``, with a :class:`ContactShield` attached where the phase needs one."""
    simulator = DockingSimulator(phase, num_vessels, vessel, current)
    if simulator.needs_shield:
        simulator.attach_shield(ContactShield(simulator))
    return simulator
