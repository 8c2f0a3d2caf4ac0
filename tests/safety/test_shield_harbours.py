"""The contact shield in a general harbour and in a batch of harbours (issue 29)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from asvdock.model.harbour import load_harbour
from asvdock.safety import ContactShield
from asvdock.sim.simulator import DockingSimulator
from conftest import cached_phase


def basin():
    return load_harbour("basin")


def test_the_shield_predicts_contacts_in_a_general_harbour(harbour):
    phase = replace(cached_phase("LP4"), harbour=basin())
    sim = DockingSimulator(phase, 2)
    shield = ContactShield(sim)
    # 18 m south of the pier's end, heading for it at 2 m/s, and the same ship heading away
    states = np.array([[390.0, 575.0, 0.0, 2.0, 0.0, 0.0], [390.0, 575.0, np.pi, 2.0, 0.0, 0.0]])
    sim.reset(np.random.default_rng(0), states=states)
    full_ahead = np.ones((2, 5))
    full_ahead[:, 3:] = 0.0
    np.testing.assert_array_equal(shield.stops_safely(full_ahead), [False, True])
    # 18 m off at 2 m/s even braking at once cannot keep it off the pier
    np.testing.assert_array_equal(shield.recoverable(sim.eta, sim.nu_r, np.zeros(2), np.zeros(2)), [False, True])
    _, replaced = shield.filtered(full_ahead)
    assert replaced[0] and not replaced[1]
    # in a batch of harbours each vessel's prediction uses its own
    mixed = DockingSimulator(phase, 2, harbours=[harbour, basin()])
    mixed.reset(np.random.default_rng(0), states=states, harbours=["basin", "trondheim"])
    trondheim = DockingSimulator(cached_phase("LP4"), 2)
    trondheim.reset(np.random.default_rng(0), states=states)
    expected = [shield.stops_safely(full_ahead)[0], ContactShield(trondheim).stops_safely(full_ahead)[1]]
    np.testing.assert_array_equal(ContactShield(mixed).stops_safely(full_ahead), expected)


def test_the_shield_keeps_a_random_policy_off_the_basins_land():
    phase = replace(cached_phase("LP4"), harbour=basin(), shielded=True)
    sim = DockingSimulator(phase, 32)
    sim.attach_shield(ContactShield(sim))
    sim.reset(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    contacts = 0
    for _ in range(150):
        _, _, terminated, _, _ = sim.step(rng.uniform(-1, 1, (32, 5)))
        contacts += int(terminated.sum())
        if terminated.any():
            sim.reset(rng, indices=np.flatnonzero(terminated))
    assert contacts <= 2  # the shield's backup cannot save a ship started too close for its speed
