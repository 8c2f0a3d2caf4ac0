"""Are an agent's failures without contact slow arrivals? Replay them for longer and see.

    asvdock evaluate LP4 --episodes 1000 --seed 1 --current 0.25 45 --out /tmp/lp4c
    python experiments/agent-analysis/slow_arrivals.py LP4 /tmp/lp4c/metrics.csv --current 0.25 45

Replays the agent (deterministic, as the evaluation) from the start of every episode of the
``metrics.csv`` that failed without contact, on the evaluation's phase and current (``--phase``,
``--current SPEED DIRECTION`` [m/s, degrees towards], as ``asvdock evaluate``), for ``--steps`` seconds
(default 3000 instead of the phase's 1200). For each it prints the final position error the evaluation
measured, whether the longer episode succeeds (the same success criteria, judged at its end), and the
distance to the target [m] every 600 s. Then counts the episodes that dock given the time. Used in
experiments/history/results-2026-12-20.md.
"""

from __future__ import annotations

from replays import metric_rows, replay_parser, replay_setup

from asvdock.evaluation.rollout import evaluate
from asvdock.evaluation.starts import recorded_starts

REPORT_EVERY = 600
"""[s] Interval of the printed distances to the target."""


def main() -> None:
    parser = replay_parser(__doc__)
    parser.add_argument("--steps", type=int, default=3000, help="length of the replayed episodes [s]")
    args = parser.parse_args()
    rows = metric_rows(args.metrics, lambda row: row["success"] == "False" and row["contact"] == "False")
    if not rows:
        parser.error(f"{args.metrics} has no episode that failed without contact")
    agent, phase, current = replay_setup(args)
    starts, targets = recorded_starts(rows)
    run = evaluate(agent, phase, starts=starts, targets=targets, current=current, max_steps=args.steps, keep=len(rows))
    times = list(range(REPORT_EVERY, args.steps + 1, REPORT_EVERY))
    header = ("episode", "final error then [m]", f"success in {args.steps} s", *(f"d_d at {t} s" for t in times))
    print(" | ".join(header))
    docked = 0
    for row, record, trajectory in zip(rows, run.records, run.trajectories, strict=True):
        docked += record["success"]
        distances = [f"{trajectory.d_d[t]:.1f}" if t < len(trajectory.d_d) else "-" for t in times]
        error = f"{float(row['final_position_error_m']):.1f}"
        print(" | ".join((row["episode"], error, str(record["success"]), *distances)))
    print(f"{docked} of {len(rows)} failures without contact dock within {args.steps} s")


if __name__ == "__main__":
    main()
