"""Controllers docking in one harbour file: seeded starts of a phase's own distribution, per berth.

    python experiments/chart-harbour/dockability.py examples/harbours/trondheim-brattora.toml \
        --run classical:LP4 --run classical:LP5 --run LP4:LP4 --run LP5:LP5 --episodes 100 --seed 0

Each ``--run CONTROLLER:PHASE`` evaluates the controller (``classical``, or a bundled agent's name) in the phase
moved to the harbour, with its target at each berth in turn: ``--episodes`` starts drawn with ``--seed`` (the
same starts for every controller of a phase), episodes of the phase's length unless ``--max-steps``. Prints one
markdown row per run and berth (success with its 95 % Wilson interval, contact, speeding) and, with ``--out``,
writes every episode's row.
"""

from __future__ import annotations

import argparse
import csv
import time

from asvdock.evaluation.rollout import evaluate
from asvdock.model.harbour import load_harbour
from asvdock.sim.phase import load_phase


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("harbour", help="harbour file (TOML) or bundled name")
    parser.add_argument("--run", action="append", required=True, help="CONTROLLER:PHASE, e.g. classical:LP4")
    parser.add_argument("--episodes", type=int, default=100, help="seeded starts per run and berth")
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts")
    parser.add_argument("--max-steps", type=int, default=None, help="episode length [s] (default: the phase's)")
    parser.add_argument("--out", default=None, help="CSV of every episode")
    args = parser.parse_args()
    harbour = load_harbour(args.harbour)
    rows = []
    print("| controller | phase | berth | episodes | success (95 % CI) | contact | speeding | time [s] |")
    print("|---|---|---|---:|---|---:|---:|---:|")
    for run in args.run:
        controller, _, phase_name = run.partition(":")
        for berth_index, berth in enumerate(harbour.berths):
            phase = load_phase(phase_name, harbour=harbour, overrides={"target": {"berth": berth_index}})
            began = time.perf_counter()
            result = evaluate(controller, phase, episodes=args.episodes, seed=args.seed, max_steps=args.max_steps)
            elapsed = time.perf_counter() - began
            summary = result.summary
            low, high = summary["success_ci95"]
            print(
                f"| {controller} | {phase_name} | {berth.name} | {summary['episodes']} "
                f"| {summary['success_rate']:.1%} ({low:.1%}-{high:.1%}) | {summary['contact_rate']:.1%} "
                f"| {summary['violation_rate']:.1%} | {elapsed:.0f} |",
                flush=True,
            )
            rows += [{"controller": controller, "berth": berth.name, **record} for record in result.records]
    if args.out:
        with open(args.out, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
