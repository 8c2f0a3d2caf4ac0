"""Where an LP5 agent fails, from the metrics.csv of an evaluation, and how far its outputs are clipped.

    asvdock evaluate LP5 --episodes 300 --seed 1 --out /tmp/lp5
    python experiments/agent-analysis/sea_starts.py /tmp/lp5/metrics.csv --agent LP5

Prints the outcomes by kind of start (from sea, |u| above the phase's harbour surge range, or in
the harbour; towards the normal or the reversed target heading); for the sea starts, the clearance
that holding full astern from the start would keep (the smallest d_obs over 200 s, as the
admissible-braking test of spec 7 but measured) by outcome; and with ``--agent`` the share of the
start states where each unclipped network output lies beyond 1.5, where PPO's exploration noise
(its standard deviation is printed too) never changes the applied action. Used in experiments/history/results-2026-12-20.md.
"""

from __future__ import annotations

import argparse
import collections
import csv

import numpy as np

from asvdock.agents.files import load_agent
from asvdock.evaluation.starts import recorded_starts
from asvdock.sim.phase import load_phase, observing
from asvdock.sim.simulator import DockingSimulator

BRAKING_SECONDS = 200
SATURATED = 1.5


def outcome(row: dict[str, str]) -> str:
    if row["success"] == "True":
        return "success"
    if row["contact"] == "True":
        return "contact"
    return "speeding" if float(row["speed_violation_s"]) > 0 else "off the berth"


def started(phase, rows: list[dict[str, str]]) -> DockingSimulator:
    """A simulator of ``phase`` reset to the episodes' start states and targets."""
    sim = DockingSimulator(phase, len(rows))
    states, targets = recorded_starts(rows)
    sim.reset(np.random.default_rng(0), states=states, targets=targets)
    return sim


def braking_clearance(phase, rows: list[dict[str, str]]) -> tuple[np.ndarray, np.ndarray]:
    """Smallest d_obs [m] while holding full astern (f1 = f2 = min, azimuths ahead) from each start,
    and the time [s] until the surge falls below 0.05 m/s (nan if it does not within 200 s)."""
    sim = started(phase, rows)
    astern = np.zeros((len(rows), len(phase.actions)))
    astern[:, :2] = -1.0
    clearance = sim.measurements.d_obs.copy()
    stopped = np.full(len(rows), np.nan)
    for second in range(1, BRAKING_SECONDS + 1):
        sim.step(astern)
        clearance = np.minimum(clearance, sim.measurements.d_obs)
        stopped[np.isnan(stopped) & (sim.measurements.nu[:, 0] < 0.05)] = second
    return clearance, stopped


def print_outcomes(rows: list[dict[str, str]], at_sea: np.ndarray) -> None:
    counts = collections.Counter(
        ("sea" if sea else "harbour", "reversed" if abs(float(r["target_psi"])) > np.pi / 2 else "normal", outcome(r))
        for r, sea in zip(rows, at_sea, strict=True)
    )
    for key in sorted(counts):
        print(f"{key[0]:>8} start, {key[1]:>8} target heading, {key[2]:>13}: {counts[key]}")


def print_braking(phase, sea_rows: list[dict[str, str]]) -> None:
    clearance, stopped = braking_clearance(phase, sea_rows)
    kinds = np.array([outcome(r) for r in sea_rows])
    for kind in dict.fromkeys(kinds):
        values = clearance[kinds == kind]
        print(
            f"sea starts, {kind}: full astern keeps a median {np.median(values):.1f} m (10th percentile "
            f"{np.percentile(values, 10):.1f} m) from the nearest obstacle and stops after a median "
            f"{np.nanmedian(stopped[kinds == kind]):.0f} s"
        )


def print_clipped_outputs(agent_name: str, phase, rows: list[dict[str, str]], at_sea: np.ndarray) -> None:
    agent = load_agent(agent_name)
    raw = agent.raw_action(started(observing(phase, agent.observation_names), rows).observations())
    beyond = np.abs(raw) > SATURATED
    print(
        f"outputs ({', '.join(agent.action_names)}) beyond {SATURATED}: sea starts "
        f"{np.round(beyond[at_sea].mean(axis=0), 2)}, harbour starts {np.round(beyond[~at_sea].mean(axis=0), 2)}; "
        f"noise std {np.round(np.exp(agent.log_std.double().numpy()), 2)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("metrics", help="metrics.csv of asvdock evaluate")
    parser.add_argument("--phase", default="LP5")
    parser.add_argument("--agent", help="agent whose unclipped outputs at the starts are inspected")
    args = parser.parse_args()
    phase = load_phase(args.phase)
    with open(args.metrics, newline="") as file:
        rows = list(csv.DictReader(file))
    at_sea = np.array([abs(float(r["start_u"])) > phase.start.surge[1] for r in rows])
    print_outcomes(rows, at_sea)
    print_braking(phase, [r for r, sea in zip(rows, at_sea, strict=True) if sea])
    if args.agent:
        print_clipped_outputs(args.agent, phase, rows, at_sea)


if __name__ == "__main__":
    main()
