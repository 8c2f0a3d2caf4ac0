"""Return against wall-clock for the thesis and fast presets (PPO), one figure.

    python experiments/training-studies/preset_comparison.py --out runs/presets --steps-fast 3000000 --steps-thesis 1000000

Trains (or resumes, if the run directories exist) one PPO run per preset on the
phase and plots the mean return of the last 100 episodes against wall-clock
seconds from the monitor files, with the thesis's converged LP2-eta return
(about 4800 per 1200-step episode, thesis figure 4.10) as a reference line.
Writes ``preset_comparison.png``/``.svg`` and prints when each run first reached it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from asvdock.chart.plotting import plt
from asvdock.rl.config import TrainConfig
from asvdock.rl.runner import resume, train
from asvdock.viz.curves import read_monitor, smoothed

THESIS_CONVERGED_RETURN = 4800.0


def run(out: Path, phase: str, preset: str, steps: int, seed: int) -> Path:
    run_dir = out / f"{phase}-{preset}"
    if (run_dir / "agent.safetensors").exists():
        return run_dir
    if (run_dir / "config.json").exists():
        resume(run_dir)
    else:
        train(TrainConfig(phase=phase, preset=preset, steps=steps, seed=seed, checkpoint_every=100_000), run_dir)
    return run_dir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("runs/presets"))
    parser.add_argument("--phase", default="LP2-eta")
    parser.add_argument("--steps-fast", type=int, default=3_000_000)
    parser.add_argument("--steps-thesis", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reference", type=float, default=THESIS_CONVERGED_RETURN)
    args = parser.parse_args()
    fig, ax = plt.subplots(figsize=(7, 4))
    for preset, steps in (("fast", args.steps_fast), ("thesis", args.steps_thesis)):
        run_dir = run(args.out, args.phase, preset, steps, args.seed)
        returns, lengths, times = read_monitor(run_dir)
        mean = smoothed(returns, 100)
        ax.plot(times / 60, mean, label=f"{preset} ({np.sum(lengths):,} interactions)")
        reached = np.flatnonzero(mean >= args.reference)
        when = f"{times[reached[0]] / 60:.1f} min" if len(reached) else "not reached"
        print(f"{preset}: final mean return {mean[-1]:.0f} after {times[-1] / 60:.1f} min; {args.reference:.0f} {when}")
    ax.axhline(args.reference, color="black", ls="--", lw=0.8, label="thesis, converged")
    ax.set_xlabel("wall-clock [min]")
    ax.set_ylabel("mean return (last 100 episodes)")
    ax.set_title(f"{args.phase}: PPO presets")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    for suffix in ("png", "svg"):
        fig.savefig(args.out / f"preset_comparison.{suffix}", dpi=120)


if __name__ == "__main__":
    main()
