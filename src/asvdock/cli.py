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


# --------------------------------------------------------------------------- training (issue 3)
@app.command()
def train(
    phase: Annotated[str | None, typer.Argument(help="Phase name (LP1-a ... LP5) or phase file")] = None,
    algo: Annotated[str | None, typer.Option(help="ppo, ddpg, td3 or sac")] = None,
    steps: Annotated[int | None, typer.Option(help="Total interactions (vessel-steps)")] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of networks, exploration and start states")] = None,
    out: Annotated[str | None, typer.Option(help="Run directory to create")] = None,
    preset: Annotated[str | None, typer.Option(help="Hyperparameters: thesis or fast")] = None,
    config: Annotated[str | None, typer.Option(help="TOML file overriding any TrainConfig field")] = None,
    n_envs: Annotated[int | None, typer.Option(help="Parallel vessels (default: the preset's)")] = None,
    checkpoint_every: Annotated[int | None, typer.Option(help="Interactions between checkpoints")] = None,
    resume: Annotated[str | None, typer.Option(help="Continue the run in this directory")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar")] = True,
) -> None:
    """Train an agent on a phase with Stable-Baselines3; writes a run directory and agent.safetensors."""
    from asvdock import training
    from asvdock.config import ConfigError

    try:
        if resume:
            agent = training.resume(resume, progress=progress)
        else:
            fields = {
                "phase": phase,
                "algo": algo,
                "steps": steps,
                "seed": seed,
                "preset": preset,
                "n_envs": n_envs,
                "checkpoint_every": checkpoint_every,
            }
            if config:
                run_config = training.load_train_config(config, **fields)
            else:
                run_config = training.TrainConfig(**{k: v for k, v in fields.items() if v is not None})
            if run_config.phase is None:
                raise ConfigError("give a PHASE (or phase in --config)")
            agent = training.train(
                run_config, out or f"runs/{run_config.phase}-{run_config.algo}-{run_config.seed}", progress=progress
            )
    except (ConfigError, FileExistsError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    typer.echo(f"agent written to {agent}")


@app.command()
def curriculum(
    out: Annotated[str, typer.Option(help="Directory holding one run directory per phase")] = "runs/curriculum",
    steps: Annotated[int, typer.Option(help="Interactions per phase (unless --config sets [steps])")] = 2_000_000,
    seed: Annotated[int, typer.Option(help="Seed of every phase")] = 0,
    preset: Annotated[str, typer.Option(help="Hyperparameters: thesis or fast")] = "fast",
    config: Annotated[str | None, typer.Option(help="TOML with [steps] per phase and an optional chain")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar")] = True,
) -> None:
    """Run the progressive methodology (thesis fig. 3.10), each phase starting from the one before it."""
    from asvdock.config import ConfigError
    from asvdock.curriculum import DEFAULT_CHAIN, load_curriculum_config, run_curriculum
    from asvdock.training import TrainConfig

    per_phase, chain = load_curriculum_config(config) if config else ({}, DEFAULT_CHAIN)
    try:
        agents = run_curriculum(out, TrainConfig(steps=steps, seed=seed, preset=preset), per_phase, chain, progress)
    except (ConfigError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    for phase_name, agent in agents.items():
        typer.echo(f"{phase_name}: {agent}")


def main() -> None:
    """Entry point of the ``asvdock`` script."""
    app()


if __name__ == "__main__":
    main()
