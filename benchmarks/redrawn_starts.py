"""How many of a phase's starts does a variant's start rules redraw?

Draws ``--starts`` starts of PHASE (``--seed``) and counts those VARIANT would not keep
(``DockingSimulator.valid_starts``: for the ``*-recoverable`` variants the starts that the contact
shield cannot keep clear, for ``LP5-braking-margin`` the sea starts that full astern keeps less than
0.2 m/s under the speed limit)::

    python benchmarks/redrawn_starts.py LP2-a LP2-a-recoverable
    python benchmarks/redrawn_starts.py LP4 LP4-recoverable --current 0.25 45
    python benchmarks/redrawn_starts.py LP5 LP5-braking-margin

Used in docs/results.md.
"""

from __future__ import annotations

import argparse

import numpy as np

from asvdock.phases import load_phase
from asvdock.simulator import DockingSimulator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("phase")
    parser.add_argument("variant")
    parser.add_argument("--starts", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--current", nargs=2, type=float, metavar=("SPEED", "DIRECTION"), help="[m/s, degrees]")
    args = parser.parse_args()
    current = None if args.current is None else (args.current[0], float(np.deg2rad(args.current[1])))
    rng = np.random.default_rng(args.seed)
    drawn = DockingSimulator(load_phase(args.phase), args.starts, current=current).sample_starts(rng, args.starts)
    eta, nu_r, _, speed, direction = drawn
    variant = DockingSimulator(load_phase(args.variant), args.starts, current=current)
    redrawn = ~variant.valid_starts(eta, nu_r, speed, direction, rng)
    print(f"{args.variant} redraws {redrawn.sum()} of {args.starts} starts of {args.phase} ({redrawn.mean():.2%})")


if __name__ == "__main__":
    main()
