"""Where the time of one single-vessel step goes (issue 2: single ``DockingEnv.step``).

Times ``DockingEnv.step`` and the parts of the core's step on one vessel (N = 1) with
``timeit`` (best of the repeats, zero action, no reset), numpy pinned to one thread::

    python benchmarks/step_breakdown.py
    python benchmarks/step_breakdown.py --phase LP5 --number 20000
    python benchmarks/step_breakdown.py --batch 1024   # also: the batched env and its resets

``--batch N`` adds, for N vessels with random actions, the whole ``DockingVectorEnv.step``
(same-step autoreset included), the core's step alone, and the start sampling of the vessels
one step ends (``DockingSimulator.reset`` of those indices, measured over the same run).

The parts are timed on their own, so they do not add up exactly to the whole step: the
step maps the actions, allocates the thrust and takes the Euler step in one compiled call
(``simulator._advance``), and the remainder is its bookkeeping (approach speed, info dict).
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402

import numpy as np  # noqa: E402

from asvdock.envs import DockingEnv, DockingVectorEnv  # noqa: E402
from asvdock.model.vessel import euler_step, thrust  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--phase", default="LP4")
    parser.add_argument("--number", type=int, default=5000, help="calls per measurement")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=0, help="also time N vessels with autoreset")
    args = parser.parse_args()
    single_vessel(args)
    if args.batch:
        batched(args)


def single_vessel(args: argparse.Namespace) -> None:

    env = DockingEnv(args.phase)
    env.reset(seed=0)
    sim = env.simulator
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    batch = action[None].astype(float)
    physical = sim.physical_action(batch)
    tau = thrust(sim.vessel, physical)
    current = (sim.current_speed, sim.current_direction)
    m = sim.measurements
    quantities = m.reward_inputs(np.zeros(1))
    quantities.update(action_change=np.zeros((1, 5)), action_range=sim.action_range, unsafe=np.zeros(1, dtype=bool))
    parts = {
        "DockingEnv.step": lambda: env.step(action),
        "DockingSimulator.step": lambda: sim.step(batch),
        "action mapping (physical_action)": lambda: sim.physical_action(batch),
        "thrust allocation (thrust)": lambda: thrust(sim.vessel, physical),
        "Euler step (euler_step)": lambda: euler_step(sim.vessel, sim.eta, sim.nu_r, tau, current),
        "measurements (Scene.measure)": lambda: sim.scene.measure(sim.eta, sim.nu_r, sim.target),
        "rewards (PhaseReward.evaluate)": lambda: sim.reward.evaluate(quantities),
        "observation vector (observations)": sim.observations,
    }
    print(f"{args.phase}, one vessel, best of {args.repeats} x {args.number:,} calls\n")
    print("| part | us per call |\n|---|---:|")
    for name, call in parts.items():
        best = min(timeit.repeat(call, number=args.number, repeat=args.repeats)) / args.number
        print(f"| {name} | {best * 1e6:.1f} |")


def batched(args: argparse.Namespace, steps: int = 300) -> None:
    """Mean time per step of N vessels: the vector env, its core's step, and the resets within it."""
    env = DockingVectorEnv(num_envs=args.batch, phase=args.phase)
    env.reset(seed=0)
    sim = env.simulator
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (steps, args.batch, len(sim.action_indices)))
    reset, timings = sim.reset, {"resets": 0.0}

    def timed_reset(*reset_args, **reset_kwargs):
        start = time.perf_counter()
        result = reset(*reset_args, **reset_kwargs)
        timings["resets"] += time.perf_counter() - start
        return result

    sim.reset = timed_reset
    start = time.perf_counter()
    for step_actions in actions:
        env.step(step_actions.astype(np.float32))
    whole = (time.perf_counter() - start) / steps
    core = min(timeit.repeat(lambda: sim.step(actions[0]), number=20, repeat=args.repeats)) / 20
    print(f"\n{args.phase}, {args.batch} vessels, random actions, {steps} steps\n")
    print("| part | us per step |\n|---|---:|")
    print(f"| DockingVectorEnv.step | {whole * 1e6:.0f} |")
    print(f"| of which resets of the ended vessels | {timings['resets'] / steps * 1e6:.0f} |")
    print(f"| DockingSimulator.step alone | {core * 1e6:.0f} |")


if __name__ == "__main__":
    main()
