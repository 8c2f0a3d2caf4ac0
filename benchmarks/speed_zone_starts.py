"""How hard an LP5 start makes the speed limit, and where an agent breaks it, from an evaluation's metrics.csv.

    asvdock evaluate LP5 --episodes 1000 --seed 1 --out /tmp/lp5
    python benchmarks/speed_zone_starts.py /tmp/lp5/metrics.csv --agent LP5

For each start outside the harbour faster than the limit, the constant deceleration that would bring
its surge to the limit exactly at the speed zone's edge, ``(u^2 - limit^2) / (2 zone_gap)`` [m/s^2]
(its straight-line distance, ``zone_gap``, as r_u measures it); prints the episodes with a speed
violation and, per band of that deceleration, how many starts it holds and how many of them break the
limit. With ``--agent`` (the evaluated agent) it replays the violating episodes and prints each one's
highest surge inside the zone too. Used in docs/results.md.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import replace
from itertools import pairwise

import numpy as np

from asvdock.agents import load_agent
from asvdock.phases import load_phase, observing
from sea_starts import started

BANDS = (0.0, 0.02, 0.03, 0.04, 0.05, np.inf)
"""Edges [m/s^2] of the deceleration bands."""


def needed_deceleration(rows: list[dict[str, str]], phase_name: str) -> np.ndarray:
    """(E,) [m/s^2] deceleration each start needs to meet the limit at the zone's edge (0: none needed)."""
    phase = replace(load_phase(phase_name), zone_input=True)
    sim = started(phase, rows)
    gap, surge = sim.measurements.zone_gap, sim.measurements.nu[:, 0]
    limit = phase.harbour.speed_limit
    fast = (gap > 0) & (surge > limit)
    return np.where(fast, (surge**2 - limit**2) / (2 * np.maximum(gap, 1e-9)), 0.0)


def peak_surge_in_zone(agent_name: str, rows: list[dict[str, str]], phase_name: str) -> np.ndarray:
    """(E,) [m/s] the highest surge inside the speed zone when the agent sails each episode (deterministic)."""
    agent = load_agent(agent_name)
    phase = observing(load_phase(phase_name), agent.observation_names)
    sim = started(phase, rows)
    observations = sim.observations()
    peak = np.zeros(len(rows))
    for _ in range(phase.episode_steps):
        observations, *_ = sim.step(agent.act(observations))
        inside = sim.measurements.h > 0.5
        peak = np.maximum(peak, np.where(inside, sim.measurements.nu[:, 0], 0.0))
    return peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("metrics", help="metrics.csv of asvdock evaluate")
    parser.add_argument("--phase", default="LP5")
    parser.add_argument("--agent", help="the evaluated agent: print the peak surge in the zone of each violation")
    args = parser.parse_args()
    with open(args.metrics) as handle:
        rows = list(csv.DictReader(handle))
    need = needed_deceleration(rows, args.phase)
    speeding = np.array([float(row["speed_violation_s"]) > 0 for row in rows])
    print(f"{len(rows)} starts, {speeding.sum()} with a speed violation")
    violating = np.flatnonzero(speeding)
    peaks = peak_surge_in_zone(args.agent, [rows[i] for i in violating], args.phase) if args.agent else None
    for order, index in enumerate(violating):
        row = rows[index]
        peak = f", at most {peaks[order]:.2f} m/s in the zone" if peaks is not None else ""
        print(f"  episode {row['episode']}: needs {need[index]:.4f} m/s^2, {row['speed_violation_s']} s over{peak}")
    print("deceleration needed [m/s^2] | starts | with a violation")
    for low, high in pairwise(BANDS):
        band = (need > low) & (need <= high)
        print(f"  ({low:g}, {high:g}] | {band.sum()} | {(band & speeding).sum()}")


if __name__ == "__main__":
    main()
