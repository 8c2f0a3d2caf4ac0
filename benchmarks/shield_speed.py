"""What the contact shield costs: its prediction per step, and the env step of a phase with r_shield.

    python benchmarks/shield_speed.py

For N = 64 (a training batch) and N = 500 (an evaluation chunk) vessels at the phase's random
starts with uniformly random actions (the starts sail on between repeats), prints the best of
``--repeats`` timings of ``ContactShield.stops_safely`` (120 predicted seconds per vessel, one
compiled pass) and of ``DockingVectorEnv.step`` on a phase without and with the shield term; then
the escape search (``ContactShield.filtered`` for one vessel whose backup itself fails: the start of
LP2-a's test episode 468, 12,500 candidates). Numpy is pinned to one thread.
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from asvdock.envs import DockingVectorEnv  # noqa: E402
from asvdock.safety.shield import ContactShield  # noqa: E402
from asvdock.sim.phase import Phase, load_phase  # noqa: E402
from asvdock.sim.simulator import DockingSimulator  # noqa: E402

PHASES = ("LP3-near-field", "LP4-brake", "LP5-brake")
SHIELD_WEIGHT = -2.0
"""C_shield of the shield term added to each phase's reward (its value in the experiments, docs/training.md)."""
STRANDED = ("LP2-a", [643.79, 545.12, -0.535, 0.46, 0.0, 0.0])
"""A start whose backup manoeuvre touches (tests/test_shield.py: UNRECOVERABLE_LP2_START)."""


def best_ms(function, repeats: int) -> float:
    """Best wall-clock of ``repeats`` calls [ms] after one warm-up call (numba compiles there)."""
    function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e3 * min(times)


def prediction_ms(phase: str, n: int, repeats: int) -> float:
    sim = DockingSimulator(load_phase(phase), n)
    rng = np.random.default_rng(0)
    sim.reset(rng)
    shield = ContactShield(sim)
    actions = rng.uniform(-1.0, 1.0, (n, len(sim.action_indices)))
    return best_ms(lambda: shield.stops_safely(actions), repeats)


def escape_ms(repeats: int) -> float:
    """One filtered step of a stranded vessel: the full escape search (no plan held yet)."""
    phase, start = STRANDED
    sim = DockingSimulator(load_phase(phase), 1)
    shield = ContactShield(sim)
    action = np.zeros((1, len(sim.action_indices)))

    def search():
        sim.reset(np.random.default_rng(0), states=np.array([start]))
        shield.reset()
        shield.filtered(action)

    return best_ms(search, repeats)


def with_shield_term(name: str) -> Phase:
    """The phase with the shield term r_shield added to its reward."""
    terms = [*load_phase(name).reward.terms, "shield"]
    return load_phase(name, overrides={"reward": {"terms": terms, "C_shield": SHIELD_WEIGHT}})


def env_step_ms(phase: str | Phase, n: int, repeats: int) -> float:
    env = DockingVectorEnv(n, phase=phase)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    size = (n, env.single_action_space.shape[0])
    return best_ms(lambda: env.step(rng.uniform(-1.0, 1.0, size)), repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    print("| phase | N | stops_safely [ms] | env step [ms] | env step with r_shield [ms] |")
    print("|---|---:|---:|---:|---:|")
    for plain in PHASES:
        shielded = with_shield_term(plain)
        for n in (64, 500):
            print(
                f"| {plain} | {n} | {prediction_ms(plain, n, args.repeats):.2f} | "
                f"{env_step_ms(plain, n, args.repeats):.2f} | {env_step_ms(shielded, n, args.repeats):.2f} |"
            )
    print(f"\nescape search, one stranded {STRANDED[0]} vessel: {escape_ms(args.repeats):.1f} ms")


if __name__ == "__main__":
    main()
