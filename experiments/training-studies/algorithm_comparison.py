"""PPO, DDPG, TD3 and SAC with the same interaction budget (thesis section 4.4), trained and evaluated.

    python experiments/training-studies/algorithm_comparison.py --out runs/algorithms --steps 500000 --episodes 200

For every phase and algorithm: train with the ``fast`` preset for ``--steps``
interactions (resuming or skipping runs that exist), then evaluate the agent on
``--episodes`` seeded starts of the phase with asvdock's default success
definition. Writes ``comparison.json`` and prints a markdown table of success
rate, contact rate, final errors, return and training cost.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from asvdock.agents.files import load_agent
from asvdock.evaluation.rollout import evaluate
from asvdock.rl.config import TrainConfig
from asvdock.rl.runner import resume, train

PHASES = ("LP1-eta", "LP2-eta", "LP3")
ALGORITHMS = ("ppo", "ddpg", "td3", "sac")


def trained_agent(out: Path, phase: str, algo: str, steps: int, seed: int) -> Path:
    """The agent of the run ``out/<phase>-<algo>``, training or resuming it first if needed."""
    run_dir = out / f"{phase}-{algo}"
    if (run_dir / "agent.safetensors").exists():
        return run_dir / "agent.safetensors"
    if (run_dir / "config.json").exists():
        return resume(run_dir, progress=False)
    config = TrainConfig(phase=phase, algo=algo, steps=steps, seed=seed, checkpoint_every=max(steps // 5, 1))
    return train(config, run_dir, progress=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("runs/algorithms"))
    parser.add_argument("--phases", nargs="+", default=list(PHASES))
    parser.add_argument("--algos", nargs="+", default=list(ALGORITHMS))
    parser.add_argument("--steps", type=int, default=500_000)
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--doc", type=Path, help="Also write the table as a markdown page")
    parser.add_argument("--report-only", action="store_true", help="Only rewrite --doc from comparison.json")
    args = parser.parse_args()
    if args.report_only:
        write_doc(args.doc, json.loads((args.out / "comparison.json").read_text()), args)
        return
    rows = []
    for phase in args.phases:
        for algo in args.algos:
            path = trained_agent(args.out, phase, algo, args.steps, args.seed)
            agent = load_agent(path)
            summary = evaluate(path, phase, episodes=args.episodes, seed=1000 + args.seed).summary
            rows.append(
                {
                    "phase": phase,
                    "algorithm": algo,
                    "interactions": agent.metadata["trained_steps"],
                    "wall_seconds": agent.metadata["wall_seconds"],
                    "summary": summary,
                }
            )
            (args.out / "comparison.json").write_text(json.dumps(rows, indent=2, default=str))
    print(markdown_table(rows))
    if args.doc:
        write_doc(args.doc, rows, args)


def write_doc(path: Path, rows: list[dict], args: argparse.Namespace) -> None:
    """A markdown page with the comparison table and the command that made it."""
    steps = sorted({row["interactions"] for row in rows})
    path.write_text(
        "# PPO, DDPG, TD3 and SAC with the same budget (thesis section 4.4)\n\n"
        f"`python experiments/training-studies/algorithm_comparison.py --out {args.out} --steps {args.steps} "
        f"--episodes {args.episodes}`: each algorithm trained with its fast preset (docs/training.md) for the "
        f"same number of interactions (PPO rounds up to whole rollouts: {', '.join(f'{s:,}' for s in steps)}), "
        f"then evaluated on {args.episodes} seeded starts of the phase with asvdock's default success "
        "definition. Training wall-clock is on the shared 2-core development machine.\n\n" + markdown_table(rows) + "\n"
    )


def markdown_table(rows: list[dict]) -> str:
    """The comparison as a markdown table."""
    lines = [
        "| phase | algorithm | interactions | training wall [min] | success | contact | "
        "final position error median [m] | final heading error median [rad] | return median |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        s = row["summary"]
        low, high = s["success_ci95"]
        lines.append(
            f"| {row['phase']} | {row['algorithm']} | {row['interactions']:,} | {row['wall_seconds'] / 60:.1f} | "
            f"{100 * s['success_rate']:.1f} % ({100 * low:.1f}-{100 * high:.1f}) | {100 * s['contact_rate']:.1f} % | "
            f"{s['final_position_error_m']['median']:.2f} | {s['final_heading_error_rad']['median']:.3f} | "
            f"{s['return']['median']:.0f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
