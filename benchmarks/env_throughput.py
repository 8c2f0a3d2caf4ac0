"""Vessel-steps per second of the docking environments (issue 2, "Speed").

Measures ``step`` throughput, observations and rewards included, with uniformly
random actions in [-1, 1] (drawn in advance, so the random number generator is
not timed) and episodes resetting as they end:

* the single env through ``gymnasium.make(id)`` (with Gymnasium's wrappers),
* the raw single env ``DockingEnv.step``,
* the batched ``DockingVectorEnv`` at N = 1, 16, 64, 256, 1024, 4096 vessels.

numpy is pinned to one thread (the variables are set before numpy is imported),
so the figures are per core. Prints a markdown table::

    python benchmarks/env_throughput.py
    python benchmarks/env_throughput.py --phases LP4 --sizes 1024 4096 --seconds 2
    python benchmarks/env_throughput.py --clock cpu   # CPU time of this process (shared machines)
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import asvdock  # noqa: E402, F401 - registers the ids
from asvdock.envs import DockingEnv, DockingVectorEnv  # noqa: E402
from asvdock.envs.registration import ENV_IDS  # noqa: E402

PHASE_IDS = {phase: env_id for env_id, phase in ENV_IDS.items()}
ACTION_POOL = 64  # distinct random action batches cycled through
CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}
clock = time.perf_counter


def timed(step: Callable[[int], None], seconds: float, warmup: int = 3) -> tuple[int, float]:
    """Call ``step(i)`` repeatedly for at least ``seconds``; returns (calls, elapsed seconds)."""
    for i in range(warmup):
        step(i)
    calls, start = 0, clock()
    deadline = start + seconds
    while True:
        for _ in range(8):
            step(calls)
            calls += 1
        now = clock()
        if now >= deadline:
            return calls, now - start


def single_rate(env: gym.Env, seconds: float, seed: int) -> float:
    """Steps/s of a single env (reset when an episode ends; resets are timed too)."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, size=(ACTION_POOL, *env.action_space.shape)).astype(np.float32)
    env.reset(seed=seed)

    def step(i: int) -> None:
        _, _, terminated, truncated, _ = env.step(actions[i % ACTION_POOL])
        if terminated or truncated:
            env.reset()

    calls, elapsed = timed(step, seconds)
    env.close()
    return calls / elapsed


def batched_rate(phase: str, n: int, seconds: float, seed: int) -> float:
    """Vessel-steps/s of ``DockingVectorEnv`` with n vessels (same-step autoreset included)."""
    env = DockingVectorEnv(num_envs=n, phase=phase)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, size=(ACTION_POOL, *env.action_space.shape)).astype(np.float32)
    env.reset(seed=seed)

    def step(i: int) -> None:
        env.step(actions[i % ACTION_POOL])

    calls, elapsed = timed(step, seconds)
    env.close()
    return calls * n / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--phases", nargs="+", default=["LP4", "LP2-a", "LP5"], help="bundled phase names")
    parser.add_argument("--sizes", nargs="+", type=int, default=[1, 16, 64, 256, 1024, 4096], help="batch sizes N")
    parser.add_argument("--seconds", type=float, default=1.0, help="measuring time per cell [s]")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per cell; the best is reported")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--clock",
        choices=sorted(CLOCKS),
        default="wall",
        help="wall: elapsed time; cpu: this process's CPU time (fairer on a shared machine)",
    )
    args = parser.parse_args()
    global clock
    clock = CLOCKS[args.clock]

    def best(measure: Callable[..., float], *measure_args) -> float:
        return max(measure(*measure_args) for _ in range(args.repeats))

    def make_single(phase: str) -> float:
        return single_rate(gym.make(PHASE_IDS[phase]), args.seconds, args.seed)

    def raw_single(phase: str) -> float:
        return single_rate(DockingEnv(phase), args.seconds, args.seed)

    columns = ["gym.make", "DockingEnv", *(f"N={n}" for n in args.sizes)]
    print(
        f"vessel-steps/s ({args.clock} clock), best of {args.repeats} x {args.seconds} s, 1 thread; "
        f"numpy {np.__version__}, "
        f"Python {platform.python_version()}, {platform.processor() or platform.machine()}\n"
    )
    print("| phase | " + " | ".join(columns) + " |")
    print("|---|" + "---:|" * len(columns))
    for phase in args.phases:
        cells = [best(make_single, phase), best(raw_single, phase)]
        cells += [best(batched_rate, phase, n, args.seconds, args.seed) for n in args.sizes]
        print(f"| {phase} | " + " | ".join(f"{cell:,.0f}" for cell in cells) + " |", flush=True)


if __name__ == "__main__":
    main()
