"""Can any action avoid a contact from a given start? A brute-force search with the batched simulator.

For each start ``x,y,psi,u,target_psi`` (v = r = 0, as the phase's starts), every constant action
of a 5-level grid over [-1, 1]^5 (3125) and 20,000 random piecewise-constant sequences (six 10 s
pieces) are simulated for 60 s; the script prints how many of each end without contact. Used for
the LP2 contacts discussed in docs/results.md::

    python benchmarks/contact_avoidance.py LP2-eta 643.789,545.116,-0.535,0.46,-0.116 \\
        682.564,558.638,2.279,-0.43,3.025
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from asvdock.phases import load_phase
from asvdock.simulator import DockingSimulator

SECONDS, PIECES, SEQUENCES, LEVELS = 60, 6, 20_000, 5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("phase")
    parser.add_argument("starts", nargs="+", help="x,y,psi,u,target_psi")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    phase = load_phase(args.phase)
    k = len(phase.actions)
    grid = np.array(list(itertools.product(np.linspace(-1.0, 1.0, LEVELS), repeat=k)))
    rng = np.random.default_rng(args.seed)
    for text in args.starts:
        x, y, psi, u, target_psi = (float(value) for value in text.split(","))
        n = len(grid) + SEQUENCES
        sim = DockingSimulator(phase, n)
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


if __name__ == "__main__":
    main()
