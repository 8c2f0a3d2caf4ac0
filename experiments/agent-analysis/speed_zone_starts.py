"""How hard an LP5 start makes the speed limit, and where an agent breaks it, from an evaluation's metrics.csv.

    asvdock evaluate LP5 --episodes 1000 --seed 1 --out /tmp/lp5
    python experiments/agent-analysis/speed_zone_starts.py /tmp/lp5/metrics.csv --agent LP5

For each start outside the harbour faster than the limit, the constant deceleration that would bring
its surge to the limit exactly at the speed zone's edge, ``(u^2 - limit^2) / (2 zone_gap)`` [m/s^2]
(its straight-line distance, ``zone_gap``, as r_u measures it); prints the episodes with a speed
violation and, per band of that deceleration, how many starts it holds and how many of them break the
limit. With ``--agent`` (the evaluated agent) it replays the violating episodes (deterministic, as the
evaluation) and prints for each one its highest surge inside the zone, its surge when the safety hull
first lies wholly inside (h = 1) beside full astern's from the same start, and its mean surge force X
and mean |sway force Y| [kN] before then: a ship whose X is near zero or forward has not braked astern
and slows by hull drag alone; then counts the episodes the agent still sails above the limit. Since
the rows only name starts, ``METRICS`` may also be a replay file of speeding starts (another agent's
``--failed-starts``, such as ``experiments/training-studies/configs/lp5-speeding-starts.csv``), to see whether a new
agent keeps to the limit from them. With ``--brake-first SECONDS`` too it sails those episodes once more
with full astern for their first SECONDS, then the agent, and prints the share that still speeds and
the mean return (the phase's reward) of both ways. ``--write-speeding CSV`` writes the rows with a
violation, a replay file of speeding starts (``experiments/training-studies/configs/lp5-speeding-starts-2.csv``). Used
in experiments/history/results-2026-12-20.md.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import replace
from itertools import pairwise
from pathlib import Path

import numpy as np
from sea_starts import started

from asvdock.agents.controllers import constant_controller
from asvdock.agents.files import load_agent
from asvdock.evaluation.rollout import evaluate, write_csv
from asvdock.evaluation.starts import recorded_starts
from asvdock.model.vessel import ACTION_NAMES, load_vessel, thrust
from asvdock.sim.phase import load_phase, observing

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


def full_astern(phase, vessel) -> np.ndarray:
    """The normalised action of full astern (f1 = f2 = their minimum, alpha = 0, f3 = 0) on ``phase``'s actuators:
    the manoeuvre that ``admissible_braking`` tests."""
    physical = np.zeros(5)
    physical[:2] = vessel.action_low[:2]
    indices = [ACTION_NAMES.index(name) for name in phase.actions]
    return (physical[indices] - vessel.action_mean[indices]) / vessel.action_scale[indices]


def replay_violations(agent, phase, rows: list[dict[str, str]]) -> tuple[list[str], int]:
    """One line per episode, the agent (deterministic) against full astern from the same start, and how
    many of the episodes the agent still sails above the limit inside the zone."""
    vessel = load_vessel()  # the simulator's
    starts, targets = recorded_starts(rows)
    common = {"starts": starts, "targets": targets, "keep": len(rows)}
    sailed = evaluate(agent, phase, **common).trajectories
    braked = evaluate(constant_controller(full_astern(phase, vessel)), phase, **common).trajectories
    astern_force = thrust(vessel, braked[0].action[:1])[0, 0]
    lines, still_speeding = [], 0
    for mine, astern in zip(sailed, braked, strict=True):
        if not np.any(mine.h > 0.5):
            lines.append(f"never wholly inside the zone ({'contact' if mine.l.any() else 'held outside'})")
            continue
        entry, astern_entry = int(np.argmax(mine.h > 0.5)), int(np.argmax(astern.h > 0.5))
        tau = thrust(vessel, mine.action[:entry])
        peak = mine.nu[mine.h > 0.5, 0].max()
        still_speeding += bool(peak > phase.harbour.speed_limit)
        lines.append(
            f"at most {peak:.2f} m/s in the zone; at its edge ({entry} s) {mine.nu[entry, 0]:.2f} m/s, full astern "
            f"{astern.nu[astern_entry, 0]:.2f} m/s; before it X {tau[:, 0].mean():.0f} kN, "
            f"|Y| {np.abs(tau[:, 1]).mean():.0f} kN (full astern X {astern_force:.0f} kN)"
        )
    return lines, still_speeding


def astern_first(agent, astern: np.ndarray, seconds: int):
    """A controller that holds the action ``astern`` for the first ``seconds`` steps of the episodes, then
    lets the agent sail (all episodes start together, as in :func:`asvdock.evaluation.rollout.evaluate`)."""
    steps = [0]

    def act(observations: np.ndarray) -> np.ndarray:
        steps[0] += 1
        return np.tile(astern, (len(observations), 1)) if steps[0] <= seconds else agent.act(observations)

    return act


def compare_braking_first(agent, phase, rows: list[dict[str, str]], seconds: int) -> str:
    """How the agent fares from these starts alone and after full astern for the first ``seconds``."""
    starts, targets = recorded_starts(rows)
    braking_first = astern_first(agent, full_astern(phase, load_vessel()), seconds)
    parts = []
    for label, controller in (("the agent", agent), (f"full astern for {seconds} s, then the agent", braking_first)):
        run = evaluate(controller, phase, starts=starts, targets=targets)
        returns = np.array([record["return"] for record in run.records])
        parts.append(f"{label}: {run.summary['violation_rate']:.0%} speeding, mean return {returns.mean():.0f}")
    return "; ".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("metrics", help="metrics.csv of asvdock evaluate")
    parser.add_argument("--phase", default="LP5")
    parser.add_argument("--agent", help="the evaluated agent: print the peak surge in the zone of each violation")
    parser.add_argument(
        "--brake-first",
        type=int,
        metavar="SECONDS",
        help="with --agent: also sail the violating "
        "episodes with full astern for the first SECONDS, then the agent, and compare",
    )
    parser.add_argument("--write-speeding", metavar="CSV", help="write the rows with a speed violation (a replay file)")
    args = parser.parse_args()
    with open(args.metrics) as handle:
        rows = list(csv.DictReader(handle))
    need = needed_deceleration(rows, args.phase)
    speeding = np.array([float(row["speed_violation_s"]) > 0 for row in rows])
    print(f"{len(rows)} starts, {speeding.sum()} with a speed violation")
    violating = np.flatnonzero(speeding)
    if args.write_speeding:  # a phase's replay_file: a violation is a failure, so every row replays
        if not len(violating):
            raise SystemExit(f"no episode with a speed violation: {args.write_speeding} not written")
        write_csv(Path(args.write_speeding), [rows[i] for i in violating])
    replays, still_speeding = None, 0
    if args.agent:
        agent = load_agent(args.agent)
        phase = observing(load_phase(args.phase), agent.observation_names)
        episodes = [rows[i] for i in violating]
        replays, still_speeding = replay_violations(agent, phase, episodes)
    for order, index in enumerate(violating):
        row = rows[index]
        replay = f"; {replays[order]}" if replays is not None else ""
        print(f"  episode {row['episode']}: needs {need[index]:.4f} m/s^2, {row['speed_violation_s']} s over{replay}")
    if replays is not None:
        print(f"{still_speeding} of {len(violating)} still break the limit when {args.agent} sails them")
        if args.brake_first:
            print(compare_braking_first(agent, phase, episodes, args.brake_first))
    print("deceleration needed [m/s^2] | starts | with a violation")
    for low, high in pairwise(BANDS):
        band = (need > low) & (need <= high)
        print(f"  ({low:g}, {high:g}] | {band.sum()} | {(band & speeding).sum()}")


if __name__ == "__main__":
    main()
