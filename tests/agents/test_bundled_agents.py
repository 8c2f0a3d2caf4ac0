"""The bundled agents do what experiments/history/results-2026-12-20.md reports, on a few seeded starts.

The full figures (500 starts per phase) come from ``experiments/history/results_report.py``; these
checks are small enough for the default run and fail if a re-bundled agent regresses.
"""

from __future__ import annotations

import pytest

from asvdock.agents.files import load_agent
from asvdock.agents.registry import manifest
from asvdock.evaluation.headlines import headline
from asvdock.evaluation.rollout import evaluate, evaluate_thesis_starts
from asvdock.evaluation.starts import THESIS_CURRENT


@pytest.mark.parametrize("name", ["LP1-eta", "LP1-a", "LP4", "LP4-evolved"])
def test_bundled_agent_succeeds_on_seeded_starts(name):
    agent = load_agent(name)
    result = evaluate(agent, agent.evaluation_phase, episodes=20, seed=0)
    successes = sum(record["success"] for record in result.records)
    assert successes >= 18, f"{name}: {successes} of 20 seeded starts succeeded"


@pytest.mark.parametrize("name", ["LP5", "LP5-evolved"])
def test_bundled_lp5_docks_from_every_thesis_start(name):
    result = evaluate_thesis_starts(name, "LP5")
    assert len(result.records) == 6
    assert all(record["success"] for record in result.records)
    assert not any(record["contact"] for record in result.records)


def test_with_fenders_the_bundled_lp2_eta_rests_on_the_quay_and_docks_where_it_crashed_without():
    """Episode 255 of ``asvdock evaluate LP2-eta --episodes 500 --seed 0``: touches the quay 8 s in at 0.1 m/s."""
    start = [[717.5513158160823, 549.4433291543972, -0.8789730628229375, 0.3880077641231868, 0.0, 0.0]]
    plain = evaluate("LP2-eta", "LP2-eta", starts=start).records[0]
    fendered = evaluate("LP2-eta", "LP2-eta", starts=start, fender_speed=0.1).records[0]
    assert plain["contact"] and not plain["success"] and plain["fender_touch_s"] == 0.0
    assert not fendered["contact"] and fendered["success"] and fendered["fender_touch_s"] > 0.0


@pytest.mark.parametrize("name", ["LP4-current-v2"])
def test_bundled_lp4_current_docks_under_the_thesis_current(name):
    result = evaluate(name, "LP4", episodes=20, seed=0, current=THESIS_CURRENT)
    successes = sum(record["success"] for record in result.records)
    assert successes >= 18, f"{name}: {successes} of 20 seeded starts under the current succeeded"


QUICK_HEADLINES = ("LP1-eta-v1", "LP2-eta-v2", "LP5-v4")
"""Agents whose headline the default run checks (a few seconds each); ``pytest -m slow`` checks them all."""


@pytest.mark.parametrize(
    "name",
    [name if name in QUICK_HEADLINES else pytest.param(name, marks=pytest.mark.slow) for name in manifest().agents],
)
def test_every_shipped_agent_gives_its_manifest_headline(name):
    """The manifest's figures (``python -m asvdock.evaluation.headlines``) are what a seeded evaluation gives."""
    agent = manifest().agents[name]
    assert agent.headline, f"{name}: no headline figures in the manifest"
    assert headline(agent) == agent.headline
