"""CPU cost of a simulator step with every environmental disturbance on, and with them and the sensors and
observer on, against the plain step (issue 30 items 1 and 2).

Times ``DockingSimulator.step`` (observations and rewards included) of one phase at N vessels with random
actions drawn in advance, plain, with wind, gusts, wave drift and a varying current all on, and with those
and every sensor error (GNSS noise, bias and dropouts, heading noise and offset: the passive observer and
the measurement of its estimate in the loop), in alternating rounds so that a shared machine's load falls
on all alike; once without a current and once with a constant one (today's current, whose velocity-over-
ground path the varying current also takes, costs by itself). numpy is pinned to one thread; the clock is
this process's CPU time. Prints a markdown table::

    python benchmarks/disturbance_speed.py
    python benchmarks/disturbance_speed.py --phase LP5 --sizes 256 1024 --steps 300
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from asvdock.model.disturbances import Disturbances  # noqa: E402
from asvdock.model.sensing import Sensing  # noqa: E402
from asvdock.sim.phase import load_phase  # noqa: E402
from asvdock.sim.simulator import DockingSimulator  # noqa: E402

ALL_ON = Disturbances(
    wind_speed=10.0,
    wind_direction=1.0,
    gust_sigma=2.0,
    gust_time_constant=30.0,
    wave_height=1.0,
    wave_period=7.0,
    wave_direction=2.0,
    current_sigma=0.05,
    current_time_constant=600.0,
)
ALL_SENSING = Sensing(
    gnss_sigma_m=0.5,
    gnss_bias_sigma_m=0.25,
    gnss_dropout_probability=0.01,
    heading_sigma_deg=0.5,
    heading_bias_sigma_deg=0.2,
)
CURRENT = (0.2, 1.0)
"""The constant current (speed [m/s], direction [rad]) of the second pair of rows."""


def seconds_per_step(sim: DockingSimulator, actions: np.ndarray) -> float:
    """CPU seconds per ``step`` over ``actions`` (steps, N, k); episodes that end are reset."""
    rng = np.random.default_rng(0)
    sim.reset(rng)
    start = time.process_time()
    for action in actions:
        _, _, terminated, elapsed, _ = sim.step(action)
        done = np.flatnonzero(terminated | (elapsed >= sim.phase.episode_steps))
        if len(done):
            sim.reset(rng, done)
    return (time.process_time() - start) / len(actions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phase", default="LP4")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1024])
    parser.add_argument("--steps", type=int, default=200, help="steps per round")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    phase = load_phase(args.phase)
    print(f"phase {args.phase}, CPU time per step, best of {args.rounds} rounds of {args.steps} steps\n")
    print("| N | constant current | plain [ms] | all disturbances [ms] | ratio | + sensing and observer [ms] | ratio |")
    print("|---|---|---|---|---|---|---|")
    for n in args.sizes:
        actions = np.random.default_rng(1).uniform(-1, 1, size=(args.steps, n, len(phase.actions)))
        sims = {}
        for current in (None, CURRENT):
            sims["plain", current] = DockingSimulator(phase, n, current=current)
            sims["on", current] = DockingSimulator(phase, n, current=current, disturbances=ALL_ON)
            sims["sensed", current] = DockingSimulator(
                phase, n, current=current, disturbances=ALL_ON, sensing=ALL_SENSING
            )
        for sim in sims.values():  # compile
            seconds_per_step(sim, actions[:3])
        best = dict.fromkeys(sims, np.inf)
        for _ in range(args.rounds):
            for key, sim in sims.items():
                best[key] = min(best[key], seconds_per_step(sim, actions))
        for current in (None, CURRENT):
            plain, on, sensed = best["plain", current], best["on", current], best["sensed", current]
            name = "none" if current is None else f"{current[0]} m/s"
            print(
                f"| {n} | {name} | {1e3 * plain:.3f} | {1e3 * on:.3f} | {on / plain:.3f} | {1e3 * sensed:.3f} "
                f"| {sensed / plain:.3f} |"
            )


if __name__ == "__main__":
    main()
