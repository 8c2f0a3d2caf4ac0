"""Benchmark the classical docking controller on seeded starts (issue 7).

Runs ``--starts`` episodes drawn by ``DockingSimulator.sample_starts`` with ``--seed``, all
vessels batched in one simulator, and prints per phase: success rate (no contact, no speed
violation, mean position error <= 1 m and mean heading error <= 0.05 rad over the last 100 s),
contacts, speed violations, final errors, time to berth and controller compute time per step.

    python experiments/training-studies/classical_controller.py --phases LP4 LP5 --starts 500 --seed 0 --steps 1200 2000
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from asvdock.control import ClassicalController
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator

POSITION_TOLERANCE = 1.0  # [m]
HEADING_TOLERANCE = 0.05  # [rad]
FINAL_WINDOW = 100  # [steps] averaged for the final errors


def run(phase_name: str, starts: int, seed: int, steps: int, current: tuple[float, float] | None = None) -> dict:
    """Simulate ``starts`` episodes of ``steps`` steps; per-episode arrays and timing."""
    phase = load_phase(phase_name)
    sim = DockingSimulator(phase, starts, current=current)
    sim.reset(np.random.default_rng(seed))
    controller = ClassicalController(phase, sim.vessel)
    controller.reset()
    limit = phase.harbour.speed_limit
    contact = np.zeros(starts, dtype=bool)
    speeding = np.zeros(starts, dtype=bool)
    distance = np.zeros((steps, starts))
    heading = np.zeros((steps, starts))
    compute = 0.0
    for t in range(steps):
        m = sim.measurements
        nu = m.nu
        clock = time.perf_counter()
        action = controller.act_state(sim.eta, nu, sim.target)
        compute += time.perf_counter() - clock
        _, _, terminated, _, info = sim.step(action)
        contact |= terminated
        speeding |= (info["h"] > 0.5) & (info["nu"][:, 0] > limit)
        distance[t], heading[t] = info["d_d"], np.abs(info["psi_tilde"])
    final_distance = distance[-FINAL_WINDOW:].mean(axis=0)
    final_heading = heading[-FINAL_WINDOW:].mean(axis=0)
    docked = (final_distance <= POSITION_TOLERANCE) & (final_heading <= HEADING_TOLERANCE)
    inside = (distance <= POSITION_TOLERANCE) & (heading <= HEADING_TOLERANCE)
    arrival = np.where(inside.any(axis=0), inside.argmax(axis=0) + 1, -1).astype(float)
    return {
        "success": docked & ~contact & ~speeding,
        "contact": contact,
        "speeding": speeding,
        "final_distance": final_distance,
        "final_heading": final_heading,
        "arrival": arrival,
        "compute_per_step": compute / steps,
        "stage": controller.stage.copy(),
    }


def summary(name: str, steps: int, result: dict) -> str:
    """One Markdown table row."""
    ok = result["success"]
    arrival = result["arrival"][ok]
    return (
        f"| {name} | {steps} | {100 * ok.mean():.1f} % | {int(result['contact'].sum())} | "
        f"{int(result['speeding'].sum())} | {np.median(result['final_distance']):.3f} | "
        f"{np.median(result['final_heading']):.4f} | "
        f"{np.median(arrival) if len(arrival) else float('nan'):.0f} / {arrival.max() if len(arrival) else 0:.0f} | "
        f"{1e3 * result['compute_per_step']:.2f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", nargs="+", default=["LP4", "LP5"])
    parser.add_argument("--starts", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, nargs="+", default=[1200])
    parser.add_argument("--current", type=float, nargs=2, default=None, metavar=("SPEED", "DIRECTION_RAD"))
    args = parser.parse_args()
    print(
        "| phase | steps | success | contacts | speed violations | median final d_d [m] | "
        "median final abs(psi~) [rad] | time to berth median / max [s] | compute per step, batch [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for phase in args.phases:
        for steps in args.steps:
            current = tuple(args.current) if args.current else None
            result = run(phase, args.starts, args.seed, steps, current)
            print(summary(phase, steps, result), flush=True)
            failed = np.flatnonzero(~result["success"])
            if len(failed):
                print(
                    f"<!-- {phase} failures (index: stage, d_d, psi~): "
                    + ", ".join(
                        f"{i}: {result['stage'][i]}, {result['final_distance'][i]:.1f}, "
                        f"{result['final_heading'][i]:.3f}"
                        for i in failed[:20]
                    )
                    + " -->",
                    flush=True,
                )


if __name__ == "__main__":
    main()
