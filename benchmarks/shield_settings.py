"""An agent behind the contact shield with other perturbation settings (docs/evaluation.md).

    python benchmarks/shield_settings.py LP5 --settings 0:0.8 8:0.3 8:0.8
    python benchmarks/shield_settings.py LP3 --settings 0:0.8 8:0.8 16:0.8 8:1.2
    python benchmarks/shield_settings.py LP4 --current 0.25 45 --settings 8:0.8 16:1.2

Each setting is ``CANDIDATES:PERTURBATION`` (``ContactShield(candidates=..., perturbation=...)``;
0 candidates: the stopping manoeuvre alone). The agent runs on its evaluation phase over the same
seeded starts for every setting (300 validation starts of ``--seed 1`` by default).
"""

from __future__ import annotations

import argparse

import numpy as np

from asvdock.agents import load_agent
from asvdock.evaluation import evaluate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agent")
    parser.add_argument("--settings", nargs="+", default=["0:0.8", "8:0.8"])
    parser.add_argument("--current", nargs=2, type=float, metavar=("SPEED", "DIRECTION"))
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    phase = load_agent(args.agent).evaluation_phase
    current = None if args.current is None else (args.current[0], float(np.deg2rad(args.current[1])))
    print(f"{args.agent} on {phase}, {args.episodes} starts of seed {args.seed}, current {args.current}")
    print("| candidates | perturbation | success | contact | speed violation |")
    print("|---:|---:|---:|---:|---:|")
    for setting in args.settings:
        candidates, perturbation = setting.split(":")
        shield = {"candidates": int(candidates), "perturbation": float(perturbation)}
        s = evaluate(args.agent, phase, episodes=args.episodes, seed=args.seed, current=current, shield=shield).summary
        print(
            f"| {candidates} | {perturbation} | {100 * s['success_rate']:.1f} % | {100 * s['contact_rate']:.1f} % | "
            f"{100 * s['violation_rate']:.1f} % |"
        )


if __name__ == "__main__":
    main()
