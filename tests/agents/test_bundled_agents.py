"""The bundled agents do what docs/results.md reports, on a few seeded starts.

The full figures (500 starts per phase) come from ``benchmarks/results_report.py``; these
checks are small enough for the default run and fail if a re-bundled agent regresses.
"""

from __future__ import annotations

import pytest

from asvdock.agents.files import load_agent
from asvdock.evaluation.rollout import THESIS_CURRENT, evaluate, evaluate_thesis_starts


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


@pytest.mark.parametrize("name", ["LP4-current", "LP4-current-evolved"])
def test_bundled_lp4_current_docks_under_the_thesis_current(name):
    result = evaluate(name, "LP4", episodes=20, seed=0, current=THESIS_CURRENT)
    successes = sum(record["success"] for record in result.records)
    assert successes >= 18, f"{name}: {successes} of 20 seeded starts under the current succeeded"


@pytest.mark.parametrize(
    ("evolved", "source", "current", "most_touching"),
    [
        ("LP2-a-evolved", "LP2-a", None, 2),
        ("LP2-eta-evolved", "LP2-eta", None, 2),
        ("LP4-evolved", "LP4", None, 0),
        ("LP3-evolved", "LP3", None, 12),
        ("LP5-evolved", "LP5", None, 0),
        ("LP4-current-evolved", "LP4-current", THESIS_CURRENT, 14),
    ],
)
def test_an_evolved_agent_keeps_clear_where_its_source_touched(evolved, source, current, most_touching):
    """The starts among the report's 500 test starts where the source agent touches (LP2-a: 3, LP2-eta: 4,
    LP4: 5, LP3: 21, LP5: 5; LP4-current under the thesis's current: 19): LP4-evolved and LP5-evolved dock
    from all of them, LP2-a-evolved and LP2-eta-evolved touch at 2, LP3-evolved at 12 and
    LP4-current-evolved at 14 (docs/results.md)."""
    from asvdock.evaluation.rollout import recorded_starts

    phase = load_agent(source).evaluation_phase
    run = evaluate(source, phase, episodes=500, seed=0, current=current)
    touched = [record for record in run.records if record["contact"]]
    starts, targets = recorded_starts(touched)
    again = evaluate(evolved, phase, starts=starts, targets=targets, current=current).records
    assert touched and sum(record["contact"] for record in again) <= most_touching
    if most_touching == 0:
        assert all(record["success"] for record in again)
