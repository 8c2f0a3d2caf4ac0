"""Can any action avoid a contact from a given start? A brute-force search with the batched simulator.

For each start ``x,y,psi,u,target_psi`` (v = r = 0, as the phase's starts), every constant action
of a 5-level grid over [-1, 1]^5 (3125) and 20,000 random piecewise-constant sequences (six 10 s
pieces) are simulated for 60 s; the script prints how many of each end without contact. Used for
the LP2 contacts discussed in experiments/history/results-2026-12-20.md::

    python experiments/agent-analysis/contact_avoidance.py LP2-eta 643.789,545.116,-0.535,0.46,-0.116 \\
        682.564,558.638,2.279,-0.43,3.025

``--current SPEED DIRECTION`` [m/s, degrees towards] sets a steady current, as ``asvdock evaluate``;
``--contacts METRICS_CSV`` takes the starts of an evaluation's episodes that ended in contact
instead of starts on the command line (the LP4 contacts under the current in experiments/history/results-2026-12-20.md).
"""

from __future__ import annotations

import argparse
import csv
import itertools

import numpy as np

from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator

SECONDS, PIECES, SEQUENCES, LEVELS = 60, 6, 20_000, 5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("phase")
    parser.add_argument("starts", nargs="*", help="x,y,psi,u,target_psi")
    parser.add_argument("--current", nargs=2, type=float, metavar=("SPEED", "DIRECTION"))
    parser.add_argument("--contacts", metavar="METRICS_CSV", help="the contact episodes of an evaluation")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    starts = args.starts + (contact_starts(args.contacts) if args.contacts else [])
    if not starts:
        parser.error("give starts or --contacts")
    current = None if args.current is None else (args.current[0], float(np.deg2rad(args.current[1])))
    phase = load_phase(args.phase)
    k = len(phase.actions)
    grid = np.array(list(itertools.product(np.linspace(-1.0, 1.0, LEVELS), repeat=k)))
    rng = np.random.default_rng(args.seed)
    for text in starts:
        x, y, psi, u, target_psi = (float(value) for value in text.split(","))
        n = len(grid) + SEQUENCES
        sim = DockingSimulator(phase, n, current=current)
        targets = np.tile([*phase.target_pose[:2], target_psi], (n, 1))
        sim.reset(rng, states=np.tile([x, y, psi, u, 0.0, 0.0], (n, 1)), targets=targets)
        pieces = rng.uniform(-1.0, 1.0, (SEQUENCES, PIECES, k))
        touched = np.zeros(n, dtype=bool)
        for t in range(SECONDS):
            _, _, terminated, _, _ = sim.step(np.vstack([grid, pieces[:, t * PIECES // SECONDS]]))
            touched |= terminated
        free = ~touched
        print(
            f"start {text}: {free[: len(grid)].sum()} of {len(grid)} constant actions and "
            f"{free[len(grid) :].sum()} of {SEQUENCES} random sequences avoid contact for {SECONDS} s"
        )


def contact_starts(metrics_csv: str) -> list[str]:
    """``x,y,psi,u,target_psi`` of the episodes of an evaluation's metrics.csv that ended in contact."""
    with open(metrics_csv, newline="") as stream:
        rows = [row for row in csv.DictReader(stream) if row["contact"] == "True"]
    columns = ("start_x", "start_y", "start_psi", "start_u", "target_psi")
    return [",".join(f"{float(row[c]):.3f}" for c in columns) for row in rows]


if __name__ == "__main__":
    main()
