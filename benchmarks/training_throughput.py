"""Training throughput of the presets: environment interactions per second of wall-clock.

    python benchmarks/training_throughput.py                      # both presets, PPO, LP2-eta
    python benchmarks/training_throughput.py --algos ppo td3 --steps-fast 200000
    python benchmarks/training_throughput.py --presets fast --n-envs 64 256 1024 --steps-fast 2000000

Each run trains from scratch into a temporary run directory (checkpoints, monitor
and TensorBoard included, as a real run) and reports interactions per second and
the wall-clock per million interactions. The thesis preset's PPO does 20,000
interactions per update with up to 80 full-batch epochs on 400-400 networks, so its
measurement needs at least one full update (``--steps-thesis``, default 40,000).
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
from pathlib import Path

from asvdock.rl.config import TrainConfig
from asvdock.rl.runner import train


def measure(
    phase: str, algo: str, preset: str, steps: int, seed: int, threads: int, n_envs: int | None
) -> tuple[int, float]:
    """Interactions trained and wall seconds of one run (``n_envs`` None: the preset's vessels)."""
    with tempfile.TemporaryDirectory() as folder:
        config = TrainConfig(
            phase=phase,
            algo=algo,
            preset=preset,
            steps=steps,
            seed=seed,
            checkpoint_every=steps,
            torch_threads=threads,
            n_envs=n_envs,
        )
        start = time.perf_counter()
        agent = train(config, Path(folder) / "run", progress=False)
        seconds = time.perf_counter() - start
        from asvdock.agents.files import load_agent

        trained = load_agent(agent).metadata["trained_steps"]
    return trained, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--phase", default="LP2-eta")
    parser.add_argument("--algos", nargs="+", default=["ppo"])
    parser.add_argument("--presets", nargs="+", default=["fast", "thesis"])
    parser.add_argument("--steps-fast", type=int, default=200_000)
    parser.add_argument("--steps-thesis", type=int, default=40_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--torch-threads", type=int, nargs="+", default=[1], help="torch intra-op threads to try")
    parser.add_argument(
        "--n-envs", type=int, nargs="+", default=[None], help="parallel vessels to try (default: the preset's)"
    )
    args = parser.parse_args()
    print("| preset | algorithm | torch threads | vessels | interactions | wall [s] | interactions/s | per 1M [min] |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for preset, algo, threads, n_envs in itertools.product(args.presets, args.algos, args.torch_threads, args.n_envs):
        steps = args.steps_fast if preset == "fast" else args.steps_thesis
        trained, seconds = measure(args.phase, algo, preset, steps, args.seed, threads, n_envs)
        rate = trained / seconds
        row = (
            f"| {preset} | {algo} | {threads} | {n_envs or 'preset'} | {trained:,} | {seconds:.1f} | {rate:,.0f} | "
            f"{1e6 / rate / 60:.1f} |"
        )
        print(row, flush=True)


if __name__ == "__main__":
    main()
