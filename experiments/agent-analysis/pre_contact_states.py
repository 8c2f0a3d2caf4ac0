"""States shortly before an agent's contacts, written as a replay file to practise those moments.

    asvdock evaluate LP3 --phase LP3-near-field --episodes 4000 --seed 11 --out runs/mine-lp3-11 \
        --failed-starts experiments/training-studies/configs/lp3-failed-starts-5.csv
    python experiments/agent-analysis/pre_contact_states.py LP3 experiments/training-studies/configs/lp3-failed-starts-5.csv \
        --phase LP3-near-field --leads 5 15 30 --out experiments/training-studies/configs/lp3-pre-contact-states.csv

Replaying the starts an agent failed (``replay_file``) trains it on whole episodes again, but an LP3
contact comes a median 146 s into the episode (of the 124 contacts in lp3-failed-starts-5.csv; this
script prints it), so the deciding seconds are a small share of what it practises, and a stochastic
policy may not even reach them again. This replays the agent (deterministic, as the evaluation) from the
start of every episode of the ``metrics.csv`` that ended in contact, on the evaluation's phase and
current (``--phase``, ``--current SPEED DIRECTION`` [m/s, degrees towards], as ``asvdock evaluate``),
and writes, for each lead L of ``--leads`` [s], the ship's state L seconds before the contact (pose, and
velocity through the water: the columns ``replay_file`` reads) with the episode's current and target; a
lead that reaches back to the start or before it is left out. The episode's own start is written too
unless ``--no-start``.
A training phase with ``replay_file`` set to the output then starts a share of its episodes from
those states (``replay_jitter`` should be small there: a 5 m offset moves a ship beside a wall into it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from replays import metric_rows, replay_parser, replay_setup

from asvdock.evaluation.rollout import evaluate, write_csv
from asvdock.evaluation.starts import recorded_starts
from asvdock.model.vessel import current_in_body_of


def main() -> None:
    parser = replay_parser(__doc__)
    parser.add_argument("--leads", nargs="+", type=float, default=[5.0, 15.0, 30.0], help="seconds before contact")
    parser.add_argument("--no-start", action="store_true", help="leave out the episodes' own starts")
    parser.add_argument("--out", required=True, help="the replay CSV to write")
    args = parser.parse_args()
    if any(lead <= 0 for lead in args.leads):
        parser.error(f"--leads must be positive seconds, got {args.leads}")
    rows = metric_rows(args.metrics, lambda row: row["contact"] == "True")
    if not rows:
        parser.error(f"{args.metrics} has no episode that ended in contact")
    agent, phase, current = replay_setup(args)
    starts, targets = recorded_starts(rows)
    run = evaluate(agent, phase, starts=starts, targets=targets, current=current, keep=len(rows))
    records, touched = [], 0
    for row, trajectory in zip(rows, run.trajectories, strict=True):
        contact = int(np.argmax(trajectory.l > 0.5))
        if trajectory.l[contact] < 0.5:
            continue  # the replay did not touch (a rare difference from the evaluation's run)
        steps = {contact - round(lead / trajectory.time_step) for lead in args.leads}
        steps = {step for step in steps if step > 0} | (set() if args.no_start else {0})
        records += [state_record(row, trajectory, step, contact) for step in sorted(steps)]
        touched += 1
    write_csv(Path(args.out), records)
    median = np.median([float(row["contact_time_s"]) for row in rows])
    print(f"{len(rows)} contacts, a median {median:.0f} s into the episode")
    print(f"{len(records)} states from {touched} of {len(rows)} contacts written to {args.out}")


def state_record(row: dict[str, str], trajectory, step: int, contact: int) -> dict[str, object]:
    """The replay row of ``trajectory``'s state at ``step`` (velocity relative to the water)."""
    eta, nu = trajectory.eta[step], trajectory.nu[step].astype(float)
    speed, direction = trajectory.current
    water_u, water_v = current_in_body_of(float(eta[2]), speed, direction)
    u_r, v_r = nu[0] - water_u, nu[1] - water_v
    return {
        "episode": row["episode"],
        "seconds_before_contact": (contact - step) * trajectory.time_step,
        "start_x": eta[0],
        "start_y": eta[1],
        "start_psi": eta[2],
        "start_u": u_r,
        "start_v": v_r,
        "start_r": nu[2],
        "current_speed_m_s": speed,
        "current_direction_rad": direction,
        "target_x": trajectory.target[0],
        "target_y": trajectory.target[1],
        "target_psi": trajectory.target[2],
        "success": False,
    }


if __name__ == "__main__":
    main()
