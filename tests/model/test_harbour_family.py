"""Generated harbours: the same seed gives the same bytes, every harbour passes the harbour checks and lies in
its family's ranges, berths sit as Trondheim's, and the approach numbers are the classical guidance's."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from asvdock.control.gains import ControllerGains
from asvdock.model.harbour import harbour_from_table, load_harbour
from asvdock.model.harbour_family import (
    APPROACH_ALONG,
    APPROACH_OFF,
    CLEAR_RADIUS,
    FAMILIES,
    QUAY_OFFSET,
    berth_is_open,
    generate_harbour,
    harbour_measures,
    harbour_toml,
)

SEEDS = range(12)


def _text(family: str, seed: int) -> str:
    return harbour_toml(generate_harbour(FAMILIES[family], np.random.default_rng(seed), f"{family}-{seed}"), "test")


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_same_seed_same_bytes(family):
    assert _text(family, 3) == _text(family, 3)
    assert _text(family, 3) != _text(family, 4)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_harbour_passes_the_checks_within_its_family(family):
    for seed in SEEDS:
        table = tomllib.loads(_text(family, seed))
        harbour = harbour_from_table(table, f"{family}-{seed}")  # raises on any failed check
        assert FAMILIES[family].outside(harbour) == [], seed
        for berth in harbour.berths:
            assert berth_is_open(harbour.docking_area.vertices, [o.vertices for o in harbour.obstacles], berth.pose)


def test_families_differ_as_stated():
    measures = {
        family: [harbour_measures(harbour_from_table(tomllib.loads(_text(family, s)), "h")) for s in SEEDS]
        for family in FAMILIES
    }
    assert all(m["piers"] == 0 and m["obstacles"] == 0 for m in measures["convex"])
    assert all(m["piers"] >= 1 and m["obstacles"] == 0 for m in measures["piers"])
    assert all(m["piers"] == 0 and m["obstacles"] >= 1 for m in measures["moored"])
    assert all(400 <= m["span_m"] <= 1500 for family in measures.values() for m in family)


def test_outside_names_what_leaves_the_ranges():
    trondheim = load_harbour("trondheim")
    assert FAMILIES["convex"].outside(trondheim) == []
    assert FAMILIES["moored"].outside(trondheim) == ["obstacles 0 outside [1, 4]"]


def test_berths_sit_off_their_quay_as_trondheims():
    trondheim = load_harbour("trondheim")
    area = trondheim.docking_area
    assert np.min(area.b - area.A @ trondheim.berth.pose[:2]) == pytest.approx(QUAY_OFFSET, abs=0.005)


def test_approach_numbers_are_the_classical_guidances():
    gains = ControllerGains()
    assert (
        gains.approach_along,
        gains.approach_off,
        gains.clear_radius,
    ) == (APPROACH_ALONG, APPROACH_OFF, CLEAR_RADIUS)
    assert gains.berth_standoff == 0.0
