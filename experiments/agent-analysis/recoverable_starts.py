"""Did an evaluation's contacts start where the contact shield could have kept the ship clear?

A start is recoverable where the shield's backup manoeuvre from it (stopping; under a current,
station keeping) keeps the ship clear of the walls and under the speed limit for the shield's
horizon (``asvdock.safety.shield.ContactShield.recoverable``); the ``*-recoverable`` phase variants redraw
the others (``experiments/agent-analysis/redrawn_starts.py`` counts them). For each episode of an evaluation
(``asvdock evaluate --out DIR``) that ended in contact, this says whether its start was recoverable,
with that episode's target and current; PHASE is the evaluation's::

    asvdock evaluate LP2-a --episodes 500 --seed 0 --shield --out DIR
    python experiments/agent-analysis/recoverable_starts.py LP2-a DIR/metrics.csv

Used in experiments/history/results-2026-12-20.md.
"""

from __future__ import annotations

import argparse

import numpy as np
from replays import metric_rows

from asvdock.evaluation.starts import recorded_starts
from asvdock.safety.shield import ContactShield
from asvdock.sim.phase import REPLAY_CURRENT_COLUMNS, load_phase
from asvdock.sim.simulator import DockingSimulator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("phase")
    parser.add_argument("metrics", help="metrics.csv of asvdock evaluate")
    args = parser.parse_args()
    rows = metric_rows(args.metrics, lambda row: row["contact"] == "True")
    if not rows:
        print("no episode ended in contact")
        return
    states, targets = recorded_starts(rows)
    speed, direction = np.array([[float(row[name]) for name in REPLAY_CURRENT_COLUMNS] for row in rows]).T
    sim = DockingSimulator(load_phase(args.phase), len(rows))
    sim.reset(np.random.default_rng(0), states=states, targets=targets)
    recoverable = ContactShield(sim).recoverable(sim.eta, sim.nu_r, speed, direction)
    for row, ok in zip(rows, recoverable, strict=True):
        print(
            f"episode {row['episode']}: contact after {float(row['contact_time_s']):.0f} s, "
            f"start {'recoverable' if ok else 'unrecoverable'}"
        )
    print(f"{recoverable.sum()} of {len(rows)} contacts from recoverable starts")


if __name__ == "__main__":
    main()
