"""How many of a phase's starts can the contact shield not keep clear? (``start.recoverable``)

A start is recoverable where the shield's backup manoeuvre from it (stopping; under a current,
station keeping) keeps the ship clear of the walls and under the speed limit for the shield's
horizon (``asvdock.shield.ContactShield.recoverable``). The ``*-recoverable`` phase variants redraw
the others. For each phase this prints the share of unrecoverable starts among ``--starts`` draws
of ``--seed``::

    python benchmarks/recoverable_starts.py LP2-a LP2-eta LP3 LP4 LP5

``--contacts METRICS_CSV`` instead says, for each episode of an evaluation (``asvdock evaluate
--out DIR``: DIR/metrics.csv) that ended in contact, whether its start was recoverable, with that
episode's target and current (one phase: the evaluation's)::

    python benchmarks/recoverable_starts.py LP2-a --contacts DIR/metrics.csv
"""

from __future__ import annotations

import argparse

import numpy as np

from asvdock.phases import load_phase
from asvdock.shield import ContactShield
from asvdock.simulator import DockingSimulator
from replays import metric_rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("phases", nargs="+")
    parser.add_argument("--starts", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--current", nargs=2, type=float, metavar=("SPEED", "DIRECTION"), help="[m/s, degrees]")
    parser.add_argument("--contacts", metavar="METRICS_CSV", help="the contact episodes of an evaluation")
    args = parser.parse_args()
    current = None if args.current is None else (args.current[0], float(np.deg2rad(args.current[1])))
    if args.contacts:
        if len(args.phases) != 1:
            parser.error("--contacts takes the evaluation's one phase")
        contact_starts(args.phases[0], args.contacts)
        return
    for name in args.phases:
        sim = DockingSimulator(load_phase(name), args.starts, current=current)
        eta, nu_r, _, speed, direction = sim.sample_starts(np.random.default_rng(args.seed), args.starts)
        unrecoverable = ~ContactShield(sim).recoverable(eta, nu_r, speed, direction)
        print(f"{name}: {unrecoverable.sum()} of {args.starts} starts unrecoverable ({unrecoverable.mean():.2%})")


def contact_starts(phase_name: str, metrics_csv: str) -> None:
    rows = metric_rows(metrics_csv, lambda row: row["contact"] == "True")
    if not rows:
        print("no episode ended in contact")
        return
    column = lambda *names: np.array([[float(row[name]) for name in names] for row in rows])  # noqa: E731
    states = column("start_x", "start_y", "start_psi", "start_u", "start_v", "start_r")
    targets = column("target_x", "target_y", "target_psi")
    speed, direction = column("current_speed_m_s", "current_direction_rad").T
    sim = DockingSimulator(load_phase(phase_name), len(rows))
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
