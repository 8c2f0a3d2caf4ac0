"""The ``asvdock`` command line (typer). Each command is a thin layer over the Python API."""

from __future__ import annotations

import json
from typing import Annotated

import numpy as np
import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Automatic docking of an ASV with deep RL.")


@app.callback()
def _group() -> None:
    """asvdock: simulate, train, evaluate and explain docking controllers."""


@app.command()
def simulate(
    phase: Annotated[str, typer.Argument(help="Phase name (LP1-a ... LP5) or phase file")] = "LP4",
    steps: Annotated[int, typer.Option(help="Steps of 1 s to simulate")] = 200,
    seed: Annotated[int, typer.Option(help="Seed of the start state and actions")] = 0,
) -> None:
    """Simulate one episode with random actions and print its summary (a smoke test of the simulator)."""
    from asvdock.envs import DockingEnv

    env = DockingEnv(phase)
    _, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    total, start, step = 0.0, info["eta"].copy(), 0
    while step < steps:
        step += 1
        _, reward, terminated, _, info = env.step(env.action_space.sample())
        total += reward
        if terminated:
            break
    summary = {
        "phase": env.phase.name,
        "steps": step,
        "contact": bool(terminated),
        "start_eta": np.round(start, 3).tolist(),
        "final_eta": np.round(info["eta"], 3).tolist(),
        "final_d_d_m": round(float(info["d_d"]), 3),
        "return": round(total, 3),
    }
    typer.echo(json.dumps(summary, indent=2))


def main() -> None:
    """Entry point of the ``asvdock`` script."""
    app()


if __name__ == "__main__":
    main()
