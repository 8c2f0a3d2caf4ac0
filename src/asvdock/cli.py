"""The ``asvdock`` command line (typer). Each command is a thin layer over the Python API."""

from __future__ import annotations

import json
from typing import Annotated

import numpy as np
import typer
from typer.core import TyperCommand

app = typer.Typer(
    add_completion=False, no_args_is_help=True, rich_markup_mode=None, help="Automatic docking of an ASV with deep RL."
)


Overwrite = Annotated[bool, typer.Option(help="Replace the results an earlier run left in --out")]
"""The --overwrite option of every command that writes results into --out (refused otherwise)."""
Wind = Annotated[
    tuple[float, float] | None,
    typer.Option(help="Mean wind: SPEED [m/s] DIRECTION [deg, towards] (docs/model.md, disturbances)"),
]
Gust = Annotated[float, typer.Option(help="Gusts on the wind speed: standard deviation [m/s] (with --wind)")]
Waves = Annotated[
    tuple[float, float, float] | None,
    typer.Option(help="Sea state: HS [m] TP [s] DIRECTION [deg, towards]; its mean wave drift"),
]
Gnss = Annotated[
    float | None,
    typer.Option(help="GNSS position noise: SIGMA [m] per axis; puts the observer in the loop (docs/model.md)"),
]
GnssBias = Annotated[
    tuple[float, float] | None,
    typer.Option(help="GNSS bias, a Gauss-Markov drift: SIGMA [m] per axis, TIME_CONSTANT [s]"),
]
GnssDropout = Annotated[
    tuple[float, float] | None,
    typer.Option(help="GNSS dropouts: PROBABILITY per step [0-1], MEAN_DURATION [s]; the last fix is held"),
]
HeadingNoise = Annotated[float | None, typer.Option(help="Heading noise: SIGMA [deg] (degrees, not radians)")]
HeadingBias = Annotated[
    float | None, typer.Option(help="Compass offset drawn per episode: SIGMA [deg] (degrees, not radians)")
]
Vessel = Annotated[
    str | None,
    typer.Option(
        help="Vessel file (TOML, docs/model.md section 2; default the bundled one); its [uncertainty] table, "
        "if any, draws the simulated vessel's parameters per episode"
    ),
]
ModelError = Annotated[
    float | None,
    typer.Option(
        help="Model error F in [0, 0.9]: the simulated vessel's mass, damping and thruster force limits each "
        "scaled by its own factor drawn per episode from U[1-F, 1+F] (instead of the vessel file's "
        "[uncertainty]; 0: none); controllers keep the nominal model (docs/model.md, model error)"
    ),
]


@app.callback()
def _group() -> None:
    """asvdock: simulate, train, evaluate and explain docking controllers."""


@app.command()
def simulate(
    phase: Annotated[str, typer.Argument(help="Phase name (LP1-a ... LP5) or phase file")] = "LP4",
    steps: Annotated[int, typer.Option(min=1, help="Steps of 1 s to simulate")] = 200,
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
    harbours: Annotated[
        str | None,
        typer.Option(help="A harbour set (asvdock harbour generate's folder): each episode in one of its harbours"),
    ] = None,
    keep_agents: Annotated[
        bool | None,
        typer.Option("--keep-agents/--no-keep-agents", help="Keep the actor of every checkpoint (asvdock progress)"),
    ] = None,
    resume: Annotated[
        str | None, typer.Option(help="Continue the run in this directory (with --steps: up to a new total)")
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar")] = True,
) -> None:
    """Train an agent on a phase with Stable-Baselines3; writes a run directory and agent.safetensors.

    With --resume, continue a run from its newest complete checkpoint; any other option given must
    match the run's config (only --steps may raise its total)."""
    from pathlib import Path

    from asvdock.rl.config import TrainConfig, load_train_config
    from asvdock.rl.runner import resume as resume_run
    from asvdock.rl.runner import train as train_run
    from asvdock.util.config import ConfigError, read_toml

    try:
        fields = {
            "phase": phase,
            "algo": algo,
            "steps": steps,
            "seed": seed,
            "preset": preset,
            "n_envs": n_envs,
            "checkpoint_every": checkpoint_every,
            "harbours": harbours,
            "keep_agents": keep_agents,
        }
        if resume:
            if out is not None and Path(out).resolve() != Path(resume).resolve():
                raise ConfigError(f"--out: a resumed run stays in its directory ({resume}); leave --out out")
            expect = {}
            if config:
                load_train_config(config)  # unknown keys are refused
                expect = read_toml(config)
                if steps is not None:
                    expect.pop("steps", None)
            expect.update({k: v for k, v in fields.items() if v is not None and k != "steps"})
            agent = resume_run(resume, progress=progress, steps=steps, expect=expect)
        else:
            if config:
                run_config = load_train_config(config, **fields)
            else:
                run_config = TrainConfig(**{k: v for k, v in fields.items() if v is not None})
            if run_config.phase is None:
                raise ConfigError("give a PHASE (or phase in --config)")
            agent = train_run(
                run_config, out or f"runs/{run_config.phase}-{run_config.algo}-{run_config.seed}", progress=progress
            )
    except (ConfigError, OSError, ValueError) as error:  # config and run-directory errors (RunError is one)
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    typer.echo(f"agent written to {agent}")


@app.command()
def curriculum(
    out: Annotated[str, typer.Option(help="Directory holding one run directory per phase")] = "runs/curriculum",
    steps: Annotated[int, typer.Option(help="Interactions per phase (unless --config sets [steps])")] = 2_000_000,
    seed: Annotated[int, typer.Option(help="Seed of every phase")] = 0,
    preset: Annotated[str, typer.Option(help="Hyperparameters: thesis or fast")] = "fast",
    config: Annotated[str | None, typer.Option(help="TOML: [steps] per phase, chain, [hyperparameters]")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar")] = True,
) -> None:
    """Run the progressive methodology (thesis fig. 3.10), each phase starting from the one before it."""
    from asvdock.rl.config import TrainConfig
    from asvdock.rl.curriculum import DEFAULT_CHAIN, load_curriculum_config, run_curriculum
    from asvdock.util.config import ConfigError

    try:
        per_phase, chain, hyperparameters = load_curriculum_config(config) if config else ({}, DEFAULT_CHAIN, {})
        base = TrainConfig(steps=steps, seed=seed, preset=preset, hyperparameters=hyperparameters)
        agents = run_curriculum(out, base, per_phase, chain, progress)
    except (ConfigError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    for phase_name, agent in agents.items():
        typer.echo(f"{phase_name}: {agent}")


@app.command()
def evaluate(
    controller: Annotated[str, typer.Argument(help="Agent file, bundled agent name, 'classical' or module:callable")],
    phase: Annotated[str | None, typer.Option(help="Phase name or file (default: the agent's phase)")] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Episodes from the phase's start distribution")] = 100,
    seed: Annotated[int, typer.Option(help="Seed of the start states")] = 0,
    current: Annotated[
        tuple[float, float] | None, typer.Option(help="Ocean current: SPEED [m/s] DIRECTION [deg, towards]")
    ] = None,
    sse: Annotated[bool, typer.Option(help="Steady-state error compensation (thesis 3.3.6)")] = False,
    sse_mode: Annotated[str, typer.Option(help="Compensation settings: thesis (table 3.6) or gated")] = "thesis",
    shield: Annotated[
        bool, typer.Option(help="Filter the actions with the contact shield (asvdock.safety.shield; not in the thesis)")
    ] = False,
    shield_margin: Annotated[
        float | None,
        typer.Option(
            min=0.0,
            max=50.0,
            help="With --shield: the margin [m] its check adds around the safety hull (docs/robustness.md)",
        ),
    ] = None,
    fender_speed: Annotated[
        float | None,
        typer.Option(
            help="Fenders on the quay: a quay contact closing at most this fast [m/s] is not a crash "
            "(not in the thesis; 0: every contact is one; default: the phase's)"
        ),
    ] = None,
    thesis_states: Annotated[bool, typer.Option(help="Run the thesis's test starts of the phase instead")] = False,
    starts_file: Annotated[
        str | None,
        typer.Option(help="Run every row's start and target of this CSV instead (a metrics.csv or replay file)"),
    ] = None,
    max_steps: Annotated[int | None, typer.Option(min=1, help="Episode length [steps of 1 s]")] = None,
    position_tolerance: Annotated[float, typer.Option(help="Success: final position error [m]")] = 1.0,
    heading_tolerance: Annotated[float, typer.Option(help="Success: final heading error [rad]")] = 0.05,
    out: Annotated[str, typer.Option(help="Directory for metrics.json and metrics.csv")] = "asvdock-eval",
    figures: Annotated[
        bool, typer.Option(help="Also write the summary figure and the first episode's figures")
    ] = False,
    failed_starts: Annotated[
        str | None, typer.Option(help="Also write the failed episodes' rows to this CSV (a phase's replay_file)")
    ] = None,
    wind: Wind = None,
    gust: Gust = 0.0,
    waves: Waves = None,
    gnss: Gnss = None,
    gnss_bias: GnssBias = None,
    gnss_dropout: GnssDropout = None,
    heading_noise: HeadingNoise = None,
    heading_bias: HeadingBias = None,
    vessel: Vessel = None,
    model_error: ModelError = None,
    overwrite: Overwrite = False,
) -> None:
    """Evaluate a controller over seeded episodes (batched); write metrics.json and metrics.csv and print a table."""
    from pathlib import Path

    from asvdock.agents.controllers import ControllerError
    from asvdock.evaluation.metrics import SuccessCriteria
    from asvdock.evaluation.rollout import RESULT_FILES, evaluate_thesis_starts
    from asvdock.evaluation.rollout import evaluate as run_evaluation
    from asvdock.evaluation.starts import read_starts_file
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output

    criteria = SuccessCriteria(position_tolerance=position_tolerance, heading_tolerance=heading_tolerance)
    current_rad = None if current is None else (current[0], float(np.deg2rad(current[1])))
    compensation = sse_mode if sse else False
    try:
        prepare_output(out, [*RESULT_FILES, *(FIGURE_FILES if figures else ())], overwrite)
        if failed_starts is not None:
            prepare_output(Path(failed_starts).parent, [Path(failed_starts).name], overwrite)
        ctrl, phase_obj = _controller_and_phase(controller, phase)
        options = {"current": current_rad, "max_steps": max_steps, "sse": compensation, "shield": shield}
        if shield_margin is not None:
            if not shield:
                raise ValueError("--shield-margin: a margin of the contact shield; give --shield too")
            options["shield"] = {"margin_m": shield_margin}
        options["disturbances"] = _disturbances(wind, gust, waves)
        options["sensing"] = _sensing(gnss, gnss_bias, gnss_dropout, heading_noise, heading_bias)
        options |= {"vessel": vessel, "model_error": model_error}
        options |= {"fender_speed": fender_speed, "criteria": criteria, "keep": 1}
        if thesis_states and starts_file:
            raise ValueError("--thesis-states and --starts-file each choose the starts: give one")
        if thesis_states:
            result = evaluate_thesis_starts(ctrl, phase_obj, **options)
        elif starts_file:
            starts, targets = read_starts_file(starts_file, role="--starts-file")
            result = run_evaluation(ctrl, phase_obj, starts=starts, targets=targets, **options)
        else:
            result = run_evaluation(ctrl, phase_obj, episodes=episodes, seed=seed, **options)
    except (ConfigError, ControllerError, OutputError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    paths = list(result.write(out))
    if failed_starts is not None:
        paths.append(result.write_failed_starts(failed_starts))
    if figures:
        paths += _evaluation_figures(result, phase_obj.harbour, out)
    _print_evaluation(result)
    for path in paths:
        typer.echo(f"wrote {path}")


@app.command()
def progress(
    run: Annotated[str, typer.Argument(help="Run directory trained with keep_agents = true")],
    phase: Annotated[
        str | None, typer.Option(help="Phase name or file (default: the agents' evaluation phase)")
    ] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Episodes per kept agent, the same starts for each")] = 300,
    seed: Annotated[
        int, typer.Option(help="Seed of the start states (default 1: seed 0's stay for the final report)")
    ] = 1,
    current: Annotated[
        tuple[float, float] | None, typer.Option(help="Ocean current: SPEED [m/s] DIRECTION [deg, towards]")
    ] = None,
    starts_file: Annotated[
        str | None,
        typer.Option(help="Run every row's start and target of this CSV instead (a metrics.csv or replay file)"),
    ] = None,
    out: Annotated[
        str | None, typer.Option(help="Directory for progress.csv and the figure (default: RUN/progress)")
    ] = None,
) -> None:
    """Evaluate the agents a run kept at its checkpoints: success, contact and precision vs interactions."""
    from pathlib import Path

    from asvdock.evaluation.progress import evaluate_progress
    from asvdock.util.config import ConfigError
    from asvdock.viz.curves import write_progress

    current_rad = None if current is None else (current[0], float(np.deg2rad(current[1])))
    rows = []
    try:
        for row in evaluate_progress(run, phase, episodes, seed, current_rad, starts_file):
            rows.append(row)
            typer.echo(
                f"{row['interactions']:>12,d} interactions: success {row['success_rate']:.1%}, contact "
                f"{row['contact_rate']:.1%}, violation {row['violation_rate']:.1%}, median final error "
                f"{row['median_final_position_error_m']:.3f} m"
            )
    except (ConfigError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    for path in write_progress(rows, Path(out) if out else Path(run) / "progress", title=Path(run).name):
        typer.echo(f"wrote {path}")


@app.command()
def evolve(
    agent: Annotated[str, typer.Argument(help="Bundled agent name or agent file to start from")],
    out: Annotated[str, typer.Option(help="Run directory: evolution.json, evolution.csv, agents/step-N.safetensors")],
    phase: Annotated[str | None, typer.Option(help="Phase to score on (default: the agent's evaluation phase)")] = None,
    generations: Annotated[int, typer.Option(help="CMA-ES generations")] = 40,
    population: Annotated[int, typer.Option(help="Candidates per generation (at least 4)")] = 16,
    sigma: Annotated[float, typer.Option(help="Initial step size, in units of the actor's weights")] = 0.01,
    layers: Annotated[str, typer.Option(help="Comma-separated linear layers of the actor to search (0 = input)")] = (
        "0,1,2"
    ),
    episodes: Annotated[int, typer.Option(help="Fresh random starts per generation, shared by its candidates")] = 512,
    replay_file: Annotated[
        str | None, typer.Option(help="metrics.csv or failed-starts file whose failed starts are replayed too")
    ] = None,
    replay_episodes: Annotated[int, typer.Option(help="Replayed failed starts per generation")] = 128,
    error_weight: Annotated[
        float, typer.Option(help="Score lost per metre of mean final position error (each capped at 1 m)")
    ] = 0.0,
    current: Annotated[
        tuple[float, float] | None,
        typer.Option(help="Ocean current of every episode: SPEED [m/s] DIRECTION [deg, towards]"),
    ] = None,
    current_share: Annotated[
        float, typer.Option(help="Share of the episodes run under --current, the others without (0-1)")
    ] = 1.0,
    harbours: Annotated[
        str | None,
        typer.Option(help="Harbour set (folder of `asvdock harbour generate`): each episode in one of its harbours"),
    ] = None,
    berth: Annotated[
        str | None, typer.Option(help="Target berth: a berth name or index, or 'any' (drawn per episode)")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the search and of its generations' starts")] = 0,
) -> None:
    """Fine-tune an agent's actor with CMA-ES on deterministic episodes (docs/training.md, "Evolution"):
    each generation's candidates run on the same starts; the score is success less contact and violation
    rates plus 1e-4 x the mean return (--error-weight adds the final position error). With --harbours the
    starts are spread over a harbour set (a harbour per episode; --berth any draws the berth too). Evaluate
    the kept means with `asvdock progress OUT`."""
    from asvdock.agents.files import AgentFileError
    from asvdock.rl.evolution import EvolutionConfig, evolve

    try:
        config = EvolutionConfig(
            agent=agent,
            phase=phase,
            generations=generations,
            population=population,
            sigma=sigma,
            layers=_layer_indices(layers),
            episodes=episodes,
            replay_file=replay_file,
            replay_episodes=replay_episodes,
            error_weight=error_weight,
            current=None if current is None else (current[0], float(np.deg2rad(current[1]))),
            current_share=current_share,
            harbours=harbours,
            phase_overrides=None if berth is None else {"target": {"berth": _berth_value(berth)}},
            seed=seed,
        )

        def report(result) -> None:
            row = result.row()
            typer.echo(
                f"generation {row['generation']:>4d} ({row['interactions']:,d} interactions, "
                f"{row['elapsed_s']:.0f} s): score {row['score']:.4f}, success {row['success_rate']:.1%}, "
                f"contact {row['contact_rate']:.1%}, violation {row['violation_rate']:.1%}, "
                f"best candidate {row['best_candidate_score']:.4f}, sigma {row['sigma']:.4f}"
            )

        path = evolve(config, out, progress=report)
    except (AgentFileError, FileExistsError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    typer.echo(f"agent written to {path}")


def _berth_value(text: str) -> str | int:
    """``--berth``: an index where it is digits, else a name (or ``any``)."""
    return int(text) if text.isdigit() else text


def _layer_indices(text: str) -> tuple[int, ...]:
    """``--layers 0,1,2`` as indices; ValueError with the option named for anything else."""
    try:
        return tuple(int(layer) for layer in text.split(","))
    except ValueError as error:
        raise ValueError(f"--layers: comma-separated layer indices such as 0,1,2, got {text!r}") from error


def _controller_and_phase(controller: str, phase: str | None):
    """The resolved controller and the phase to run it in (the agent's own phase by default)."""
    from asvdock.agents.controllers import ControllerError, resolve_controller
    from asvdock.sim.phase import load_phase

    if phase is not None:
        phase_obj = load_phase(phase)
        return resolve_controller(controller, phase_obj), phase_obj
    if controller == "classical":
        raise ControllerError("the classical controller needs --phase")
    ctrl = resolve_controller(controller)
    if ctrl.phase is None:
        raise ControllerError(f"controller '{controller}' does not say its phase: give --phase")
    return ctrl, load_phase(ctrl.phase)


def _disturbances(wind, gust: float, waves) -> dict[str, float] | None:
    """The --wind, --gust and --waves options as disturbance settings (directions from degrees to radians);
    None where none is given."""
    settings: dict[str, float] = {}
    if gust and wind is None:
        raise ValueError("--gust needs --wind, the mean wind the gusts vary")
    for option, values, directed in (("--wind", wind, 1), ("--waves", waves, 2)):
        if values is not None and not -360.0 <= values[directed] <= 360.0:
            raise ValueError(f"{option}: DIRECTION is in degrees, within [-360, 360], got {values[directed]}")
    if wind is not None:
        settings |= {"wind_speed": wind[0], "wind_direction": float(np.deg2rad(wind[1])), "gust_sigma": gust}
    if waves is not None:
        settings |= {"wave_height": waves[0], "wave_period": waves[1], "wave_direction": float(np.deg2rad(waves[2]))}
    return settings or None


def _sensing(gnss, gnss_bias, gnss_dropout, heading_noise, heading_bias) -> dict[str, float] | None:
    """The --gnss, --gnss-bias, --gnss-dropout, --heading-noise and --heading-bias options as sensing settings
    (:class:`asvdock.model.sensing.Sensing`: m, s, deg); None where none is given. A bad value is a one-line
    error naming the option."""
    from asvdock.model.sensing import sensing_from

    given = {
        "--gnss": {"gnss_sigma_m": gnss} if gnss is not None else {},
        "--gnss-bias": dict(zip(("gnss_bias_sigma_m", "gnss_bias_time_constant_s"), gnss_bias or (), strict=False)),
        "--gnss-dropout": dict(
            zip(("gnss_dropout_probability", "gnss_dropout_duration_s"), gnss_dropout or (), strict=False)
        ),
        "--heading-noise": {"heading_sigma_deg": heading_noise} if heading_noise is not None else {},
        "--heading-bias": {"heading_bias_sigma_deg": heading_bias} if heading_bias is not None else {},
    }
    settings: dict[str, float] = {}
    for option, values in given.items():
        sensing_from(values, where=option)  # ConfigError "--gnss: gnss_sigma_m: must be at least 0.0, got -1.0"
        settings |= values
    return settings or None


FIGURE_FILES = ("summary.png", "summary.svg")
"""Figures an evaluation with --figures writes (beside the first episode's, named episode0-*)."""


def _evaluation_figures(result, harbour, out: str) -> list:
    """The summary figure and the first episode's trajectory, state, thruster and reward figures."""
    from pathlib import Path

    from asvdock.chart.plotting import save_figure
    from asvdock.viz.figures import episode_figures, summary_figure

    paths = []
    if result.trajectories:
        paths += episode_figures(result.trajectories[0], harbour, Path(out), prefix="episode0-")
    criteria = result.settings["criteria"]
    figure = summary_figure(result.records, harbour, criteria["position_tolerance"], criteria["heading_tolerance"])
    return paths + save_figure(figure, Path(out) / "summary")


def _print_evaluation(result) -> None:
    """A summary table (and one row per episode for up to 20 episodes), with rich."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    s = result.summary
    table = Table(title=f"{result.controller} on {result.phase}: {s['episodes']} episodes")
    table.add_column("metric")
    table.add_column("value", justify="right")
    low, high = s["success_ci95"]
    table.add_row("success rate (95 % CI)", f"{s['success_rate']:.1%} ({low:.1%} – {high:.1%})")
    table.add_row("contact rate", f"{s['contact_rate']:.1%}")
    table.add_row("speed-violation rate", f"{s['violation_rate']:.1%}")
    if "shielded_rate" in s:
        table.add_row("episodes the shield stepped in", f"{s['shielded_rate']:.1%}")
    if result.settings.get("fender_speed"):
        table.add_row("episodes resting on the fenders", f"{s['fender_touch_rate']:.1%}")
    for key, label in (
        ("final_position_error_m", "final position error [m]"),
        ("final_heading_error_rad", "final heading error [rad]"),
        ("time_to_berth_s", "time to berth [s]"),
        ("thrust_energy_kNs", "thrust energy [kN s]"),
        ("mean_f_rate", "mean |Δf| / range"),
        ("mean_alpha_rate", "mean |Δα| / range"),
        ("return", "return"),
        ("min_clearance_m", "min clearance [m]"),
    ):
        entry = s[key]
        table.add_row(escape(f"{label}: median / p95"), f"{entry['median']:.4g} / {entry['p95']:.4g}")
    console = Console()
    console.print(table)
    if len(result.records) <= 20:
        episodes = Table(title="episodes")
        for name in ("#", "start x, y", "ok", "contact", "pos err [m]", "psi err", "berth [s]", "return"):
            episodes.add_column(escape(name), justify="right")
        for r in result.records:
            berth = r["time_to_berth_s"]
            episodes.add_row(
                str(r["episode"]),
                f"{r['start_x']:.0f}, {r['start_y']:.0f}",
                "yes" if r["success"] else "no",
                "yes" if r["contact"] else "no",
                f"{r['final_position_error_m']:.3f}",
                f"{r['final_heading_error_rad']:.3f}",
                "-" if np.isnan(berth) else f"{berth:.0f}",
                f"{r['return']:.1f}",
            )
        console.print(episodes)


LP5_THESIS_START = (317.0, 664.0, 0.334, 3.0, 0.0, 0.0)
"""The first LP5 test start of thesis table 4.7: from sea at 3 m/s, just outside the harbour."""


@app.command()
def dock(
    phase: Annotated[str, typer.Option(help="Phase name or file")] = "LP5",
    harbour: Annotated[
        str | None, typer.Option(help="Harbour file or bundled name to dock in (default: the phase's, Trondheim)")
    ] = None,
    berth: Annotated[
        str | None, typer.Option(help="Berth name (or index) in --harbour (default: the phase's, the first)")
    ] = None,
    start: Annotated[
        tuple[float, float, float, float, float, float] | None,
        typer.Option(
            help="Start state x y psi u v r [m, m, rad, m/s, m/s, rad/s] (default: the thesis's first LP5 test "
            "start, or with --harbour a start drawn from the phase's distribution there)"
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the start drawn with --harbour and no --start")] = 0,
    current: Annotated[
        tuple[float, float] | None, typer.Option(help="Ocean current: SPEED [m/s] DIRECTION [deg, towards]")
    ] = None,
    controller: Annotated[
        str | None, typer.Option(help="Controller (default: the bundled agent of the phase); e.g. classical")
    ] = None,
    steps: Annotated[int, typer.Option(min=1, help="Episode length [s] (the thesis's LP5 tests last 2000 s)")] = 2000,
    out: Annotated[str, typer.Option(help="Output directory")] = "asvdock-out",
    frame_every: Annotated[float, typer.Option(min=1.0, help="Seconds of simulation between animation frames")] = 10.0,
    shield: Annotated[
        bool, typer.Option(help="Behind the contact shield (asvdock.safety.shield; not in the thesis)")
    ] = False,
    wind: Wind = None,
    gust: Gust = 0.0,
    waves: Waves = None,
    gnss: Gnss = None,
    gnss_bias: GnssBias = None,
    gnss_dropout: GnssDropout = None,
    heading_noise: HeadingNoise = None,
    heading_bias: HeadingBias = None,
    vessel: Vessel = None,
    model_error: ModelError = None,
    overwrite: Overwrite = False,
) -> None:
    """Dock the ship once (by default the bundled LP5 agent from the thesis's sea start); print its metrics and
    write the trajectory figure, time series and the animation to ./asvdock-out/. With --harbour, dock in that
    harbour (at --berth), from --start or a seeded start of the phase's distribution there."""
    from pathlib import Path

    from asvdock.agents.controllers import ControllerError, resolve_controller
    from asvdock.evaluation.rollout import RESULT_FILES
    from asvdock.evaluation.rollout import evaluate as run_evaluation
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output
    from asvdock.viz.animation import animate
    from asvdock.viz.figures import episode_figures

    name = controller or phase
    current_rad = None if current is None else (current[0], float(np.deg2rad(current[1])))
    try:
        prepare_output(out, [*RESULT_FILES, "dock.gif"], overwrite)
        if harbour is None:
            if berth is not None:
                raise ValueError("--berth needs --harbour, the harbour the berth is in")
            ctrl, phase_obj = _controller_and_phase(name, phase)
            starts = {"starts": np.array([start or LP5_THESIS_START])}
        else:
            phase_obj = _phase_in_harbour(phase, harbour, berth)
            ctrl = resolve_controller(name, phase_obj)
            starts = _dock_start(phase_obj, start, seed)
            _warn_outside_families(phase_obj.harbour)
        result = run_evaluation(
            ctrl,
            phase_obj,
            **starts,
            current=current_rad,
            max_steps=steps,
            shield=shield,
            keep=1,
            disturbances=_disturbances(wind, gust, waves),
            sensing=_sensing(gnss, gnss_bias, gnss_dropout, heading_noise, heading_bias),
            vessel=vessel,
            model_error=model_error,
        )
    except ControllerError as error:
        hint = "" if controller else f"\nno bundled docking agent '{name}' is available yet; try --controller classical"
        typer.echo(f"error: {error}{hint}", err=True)
        raise typer.Exit(2) from error
    except (ConfigError, OutputError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    directory = Path(out)
    paths = list(result.write(directory))
    trajectory = result.trajectories[0]
    paths += episode_figures(trajectory, phase_obj.harbour, directory)
    paths += animate(trajectory, phase_obj.harbour, directory / "dock.gif", every_s=frame_every)
    _print_evaluation(result)
    for path in paths:
        typer.echo(f"wrote {path}")


def _phase_in_harbour(phase: str, harbour: str, berth: str | None):
    """The phase moved to ``harbour`` (its target at ``berth``: a name or an index)."""
    from asvdock.model.harbour import load_harbour
    from asvdock.sim.phase import load_phase

    layout = load_harbour(harbour)
    if berth is None:
        return load_phase(phase, harbour=layout)
    index = layout.berth_index(int(berth) if berth.isdigit() else berth)
    return load_phase(phase, harbour=layout, overrides={"target": {"berth": index}})


def _warn_outside_families(harbour) -> None:
    """A one-line warning on stderr where ``harbour`` lies outside every generated family's ranges (naming what
    falls outside the closest family's); nothing inside one."""
    from asvdock.model.harbour_family import FAMILIES

    outside = min((family.outside(harbour) for family in FAMILIES.values()), key=len)
    if outside:
        typer.echo(
            f"warning: harbour {harbour.name} lies outside the generated families' ranges ({'; '.join(outside)}): "
            "the controllers were measured inside them (docs/harbours.md)",
            err=True,
        )


def _dock_start(phase, start, seed: int) -> dict:
    """The evaluation's start: ``--start`` checked against the harbour (``ValueError`` where the safety hull is
    not in its free water), or one seeded draw of the phase's distribution."""
    from asvdock.model.vessel import load_vessel

    if start is None:
        return {"episodes": 1, "seed": seed}
    phase.harbour.check_start(np.array(start[:3]), load_vessel())
    return {"starts": np.array([start])}


# --------------------------------------------------------------------------- explaining (issue 6)
@app.command()
def explain(
    agent: Annotated[str, typer.Argument(help="Agent file or bundled agent name")],
    phase: Annotated[str | None, typer.Option(help="Phase name or file (default: agent's evaluation phase)")] = None,
    method: Annotated[str, typer.Option(help="exact, kernel (shap KernelExplainer) or deep (DeepExplainer)")] = "exact",
    episode: Annotated[
        tuple[float, float, float, float, float, float] | None,
        typer.Option(help="Also explain the episode from this start: x y psi u v r (m, m, rad, m/s, m/s, rad/s)"),
    ] = None,
    steps: Annotated[int | None, typer.Option(min=1, help="Episode length in seconds (default: the phase's)")] = None,
    animate: Annotated[
        int, typer.Option(help="With --episode: GIF of the contributions beside the ship, a frame every N s (0: none)")
    ] = 0,
    background: Annotated[int, typer.Option(help="Background rows after summarising (0: all)")] = 100,
    summary: Annotated[str, typer.Option(help="Background summary: kmeans, sample or none")] = "kmeans",
    source: Annotated[str, typer.Option(help="States: valid (thesis table 3.7) or rollout (the agent's episodes)")] = (
        "valid"
    ),
    states: Annotated[int, typer.Option(min=5, help="States drawn; 80 % background, 20 % test (thesis 3.5.1)")] = 2000,
    tests: Annotated[int | None, typer.Option(min=1, help="Use only this many test states")] = None,
    output: Annotated[str, typer.Option(help="physical (kN, rad after saturation) or raw network output")] = (
        "physical"
    ),
    nsamples: Annotated[str, typer.Option(help="Kernel SHAP coalition samples per state ('auto' or a number)")] = (
        "auto"
    ),
    compare: Annotated[
        str | None, typer.Option(help="A second agent: compare both on the same states (thesis 4.2.4)")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the states")] = 0,
    threads: Annotated[int, typer.Option(help="torch threads (2 threads on a busy 2-core machine are far slower)")] = 1,
    out: Annotated[str, typer.Option(help="Output directory")] = "explain-out",
    overwrite: Overwrite = False,
) -> None:
    """Explain an agent with Shapley values: general contribution of every state to every action, fidelity of the
    explanation and, with --episode, contributions along one docking episode; CSV, JSON and figures in --out."""
    from asvdock.agents.files import AgentFileError
    from asvdock.explain import agent_subject
    from asvdock.explain import compare as compare_agents
    from asvdock.explain import run as run_explanation
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output

    samples: int | str = int(nsamples) if nsamples.isdigit() else nsamples
    if threads:
        import torch

        torch.set_num_threads(threads)
    try:
        prepare_output(out, ["summary.json", *(["comparison.json"] if compare else [])], overwrite)
        subject = agent_subject(agent, phase, output)
        result = run_explanation(
            subject,
            out,
            method,
            episode_start=None if episode is None else np.array(episode),
            episode_steps=steps,
            total=states,
            test_size=tests,
            background_size=background or None,
            summary=summary,
            source=source,
            nsamples=samples,
            seed=seed,
            animate_every=animate or None,
        )
        if compare:
            other = agent_subject(compare, subject.phase, output)
            compare_agents(subject, other, out, method, states, tests, background or None, summary, samples, seed)
    except (AgentFileError, ConfigError, OutputError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    brief = {key: result[key] for key in ("subject", "phase", "method", "states", "background")}
    brief["test"] = {k: result["test"][k] for k in ("seconds", "max_efficiency_error")}
    brief["test"]["rmse"] = {name: entry["rmse"] for name, entry in result["test"]["fidelity"].items()}
    if "episode" in result:
        brief["episode"] = {k: result["episode"][k] for k in ("steps", "contact", "seconds", "max_efficiency_error")}
    typer.echo(json.dumps(brief, indent=2))
    typer.echo(f"wrote {out}/")


# --------------------------------------------------------------------------- sweeps on Ray Tune (issue 8)
@app.command()
def sweep(
    config: Annotated[str, typer.Argument(help="Sweep file: [train], [search] and [tune] tables (docs/sweeps.md)")],
    address: Annotated[str, typer.Option(help="local (a private Ray), auto (this cluster) or ray://head:10001")] = (
        "local"
    ),
    trials: Annotated[int | None, typer.Option(help="Samples of the search space (overrides tune.num_samples)")] = None,
    cpus_per_trial: Annotated[float, typer.Option(help="CPUs Ray reserves for each trial")] = 1,
    num_cpus: Annotated[int | None, typer.Option(help="CPUs of the local Ray instance (default: all)")] = None,
    out: Annotated[str, typer.Option(help="Sweep directory: trials/<id> run directories, results, best.toml")] = (
        "runs/sweep"
    ),
    resume: Annotated[bool, typer.Option(help="Continue the interrupted sweep in --out")] = False,
) -> None:
    """Sweep seeds, hyperparameters and reward weights with Ray Tune (needs `pip install asvdock[sweep]`):
    every trial trains in chunks, is evaluated after each and may be stopped early; writes results.csv,
    sweep.png and best.toml (for `asvdock train --config`) into --out."""
    from asvdock.util.config import ConfigError

    try:
        from asvdock.rl import sweep as sweeps

        sweep_config = sweeps.load_sweep_config(config, trials=trials)
        import ray  # noqa: F401  (checked here for a clear message)
    except ModuleNotFoundError as error:
        typer.echo(f"error: {error}; install the extra: pip install 'asvdock[sweep]'", err=True)
        raise typer.Exit(2) from error
    except ConfigError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    try:
        result = sweeps.run_sweep(
            sweep_config, out, address=address, num_cpus=num_cpus, cpus_per_trial=cpus_per_trial, resume=resume
        )
    except (FileExistsError, FileNotFoundError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    typer.echo(sweeps.format_table(sweep_config, result.rows))
    for name, path in result.files.items():
        typer.echo(f"{name}: {path}")
    unfinished = sum(row["status"] in ("interrupted", "error", "no report") for row in result.rows)
    if unfinished:
        typer.echo(f"{unfinished} trial(s) unfinished: continue with `asvdock sweep {config} --out {out} --resume`")


# --------------------------------------------------------------------------- robustness (issue 30)
@app.command()
def robustness(
    agent: Annotated[str, typer.Argument(help="Agent: shipped name or alias (LP4), agent file or run directory")],
    phase: Annotated[str | None, typer.Option(help="Phase name or file (default: the agent's phase)")] = None,
    episodes: Annotated[
        int, typer.Option(help="Seeded starts, the same for every condition and both controllers")
    ] = 100,
    axes: Annotated[
        str | None,
        typer.Option(help="Comma-separated axes to sweep (default all: wind,waves,current,gnss,model_error,combined)"),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the start states")] = 0,
    max_steps: Annotated[int | None, typer.Option(help="Episode length [steps of 1 s] (default: the phase's)")] = None,
    directions: Annotated[
        str,
        typer.Option(help="onshore: every disturbance onto the quay; any: each one's direction drawn per episode"),
    ] = "onshore",
    out: Annotated[str, typer.Option(help="Directory for robustness.csv, robustness.json and the figure")] = (
        "asvdock-robustness"
    ),
    progress: Annotated[bool, typer.Option(help="Show a progress bar")] = True,
    overwrite: Overwrite = False,
) -> None:
    """The agent and the classical controller on the same seeded starts under growing wind, waves, current
    (each onto the quay, or with --directions any from a direction drawn per episode), model error of the
    simulated vessel and all of them combined (docs/robustness.md): success, contact, speed violations and
    final errors per axis and magnitude, in robustness.csv, robustness.json and robustness.png/svg."""
    from asvdock.agents.controllers import ControllerError
    from asvdock.agents.files import AgentFileError
    from asvdock.evaluation.robustness import ROBUSTNESS_FILES, markdown_table, robustness_sweep
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output
    from asvdock.viz.figures import robustness_figure

    try:
        prepare_output(out, ROBUSTNESS_FILES, overwrite)
        result = robustness_sweep(
            agent,
            phase,
            episodes=episodes,
            seed=seed,
            axes=axes,
            max_steps=max_steps,
            directions=directions,
            progress=progress,
        )
    except (AgentFileError, ConfigError, ControllerError, OutputError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    rows = result.rows()
    way = "onto the quay" if directions == "onshore" else "from any direction"
    title = f"{agent} and classical on {result.phase}: {episodes} starts (seed {seed}), disturbances {way}"
    paths = result.write(out, robustness_figure(rows, title))
    typer.echo(markdown_table(rows))
    for path in paths:
        typer.echo(f"wrote {path}")


# --------------------------------------------------------------------------- DP capability
@app.command()
def capability(
    vessel: Annotated[
        str | None, typer.Option(help="Vessel file (TOML, docs/model.md section 2; default the bundled one)")
    ] = None,
    wind: Annotated[float, typer.Option(help="Mean wind speed V_w [m/s]")] = 10.0,
    waves: Annotated[float, typer.Option(help="Significant wave height Hs [m] (its mean wave drift)")] = 1.0,
    current: Annotated[float, typer.Option(help="Current speed Vc [m/s]")] = 0.25,
    gust_sigma: Annotated[float, typer.Option(help="Standard deviation of the gusts on the wind speed [m/s]")] = 1.5,
    gust_factor: Annotated[
        float, typer.Option(help="Gust allowance k [-]: the design wind is V_w + k x the gusts' sigma")
    ] = 2.0,
    step: Annotated[float, typer.Option(help="Step of the relative directions [deg]")] = 5.0,
    out: Annotated[str, typer.Option(help="Directory for capability.csv, capability.json and the figure")] = (
        "asvdock-capability"
    ),
    overwrite: Overwrite = False,
) -> None:
    """DP capability (docs/capability.md): per direction of wind, waves and current (all one way, relative to the
    bow) the thrust that holds the vessel still, the share of the thrusters' reach it uses and the largest scale of
    the condition they hold; defaults: the combined condition of docs/robustness.md. Writes capability.csv,
    capability.json and capability.png/svg."""
    from asvdock.control.capability import (
        CAPABILITY_FILES,
        LoadCondition,
        capability_analysis,
        markdown_table,
        non_negative,
    )
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output
    from asvdock.viz.figures import capability_figure

    try:
        for option, value, unit in (
            ("--wind", wind, "m/s"),
            ("--waves", waves, "m"),
            ("--current", current, "m/s"),
            ("--gust-sigma", gust_sigma, "m/s"),
            ("--gust-factor", gust_factor, "-"),
        ):
            non_negative(option, value, unit)
        if not 0.0 < step < 360.0:
            raise ValueError(f"--step must be within (0, 360) deg, got {step}")
        if wind == waves == current == 0.0:
            raise ValueError("--wind, --waves and --current are all 0: no load to hold")
        prepare_output(out, CAPABILITY_FILES, overwrite)
        result = capability_analysis(
            LoadCondition(wind, waves, current), vessel, gust_sigma=gust_sigma, gust_factor=gust_factor, step_deg=step
        )
    except (ConfigError, OutputError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    title = (
        f"{result.settings['vessel']['name']}: wind {wind:g} m/s (gusts {gust_sigma:g} m/s, allowance k = "
        f"{gust_factor:g}), Hs {waves:g} m, current {current:g} m/s, all one way"
    )
    paths = result.write(out, capability_figure(result.rows, title))
    capacities = result.capacities
    typer.echo(
        f"capacity: surge {capacities['surge_ahead_kN']:.1f} kN ahead, {capacities['surge_astern_kN']:.1f} kN astern; "
        f"sway {capacities['sway_starboard_kN']:.1f} kN to starboard, {capacities['sway_port_kN']:.1f} kN to port; "
        f"yaw {capacities['yaw_clockwise_kNm']:.0f} kNm clockwise, {capacities['yaw_anticlockwise_kNm']:.0f} kNm "
        "anticlockwise"
    )
    for label, column in (("mean wind", "utilisation"), ("with the gust allowance", "utilisation_gust")):
        ranges = ", ".join(f"{first:g}..{last:g}" for first, last in result.holdable_directions(column)) or "none"
        typer.echo(f"held at the condition ({label}) over the directions [deg]: {ranges}")
    typer.echo(markdown_table(result))
    for path in paths:
        typer.echo(f"wrote {path}")


# --------------------------------------------------------------------------- standard scorecards
@app.command()
def benchmark(
    agent: Annotated[
        str, typer.Argument(help="Bundled agent name, agent file, 'classical' (with --phase) or module:callable")
    ],
    suite: Annotated[str, typer.Option(help="Suite of frozen starts: NAME (newest version) or NAME-vVERSION")] = (
        "thesis"
    ),
    phase: Annotated[
        str | None, typer.Option(help="Phase of the suite (default: the agent's evaluation phase; classical needs it)")
    ] = None,
    episodes: Annotated[
        int | None, typer.Option(help="Only the first N starts of each condition (tests, quick looks; not comparable)")
    ] = None,
    out: Annotated[str, typer.Option(help="Directory for scorecard.json, scorecard.md and episodes-*.csv")] = (
        "asvdock-benchmark"
    ),
    overwrite: Overwrite = False,
) -> None:
    """Score a controller on a frozen suite of starts (docs/evaluation.md, "Scorecard"): its phase's starts in
    calm water, under the thesis current and the thesis's own test starts; writes scorecard.json and prints the
    headline row (scorecard.md)."""
    from asvdock.agents.controllers import ControllerError
    from asvdock.agents.files import AgentFileError
    from asvdock.evaluation.scorecard import SCORECARD_FILES, markdown_table, run_scorecard, write_scorecard
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output

    try:
        prepare_output(out, SCORECARD_FILES, overwrite)
        scorecard = run_scorecard(
            agent, suite, phase=phase, episodes=episodes, report=lambda line: typer.echo(line, err=True)
        )
    except (AgentFileError, ConfigError, ControllerError, OutputError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    paths = write_scorecard(scorecard, out)
    typer.echo(markdown_table(scorecard.card))
    for path in paths:
        typer.echo(f"wrote {path}")


@app.command()
def reproduce(
    agent: Annotated[str, typer.Argument(help="Shipped agent: versioned name (LP1-eta-thesis-v1) or alias (LP5)")],
    out: Annotated[str | None, typer.Option(help="Directory of the stages (default: runs/reproduce-NAME)")] = None,
    recipe: Annotated[
        str | None, typer.Option(help="Recipe file (default: recipes/NAME.toml of the repository)")
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar")] = True,
) -> None:
    """Reproduce a shipped agent from scratch by running its recipe (the chain of training and CMA-ES stages
    under recipes/); run the same command again to continue after a crash. Prints the interactions and
    wall-clock of each stage and compares the result's headline figures with the manifest's."""
    from asvdock.agents.files import AgentFileError
    from asvdock.agents.registry import manifest
    from asvdock.evaluation.headlines import figures
    from asvdock.rl.recipes import find_recipe, load_recipe
    from asvdock.rl.recipes import reproduce as run_recipe
    from asvdock.util.config import ConfigError

    try:
        plan = load_recipe(recipe or find_recipe(agent))
        shipped = manifest().agents.get(plan.agent)
        if shipped is None:
            raise ConfigError(f"{plan.source}: agent '{plan.agent}' is not a shipped agent's versioned name")
        final = run_recipe(plan, out or f"runs/reproduce-{plan.agent}", say=typer.echo, progress=progress)
    except (AgentFileError, ConfigError, FileExistsError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    measured = figures(str(final), shipped.judged_on)
    typer.echo(f"reproduced {plan.agent}: {final}")
    typer.echo(f"  headline now:     {measured}")
    typer.echo(f"  manifest records: {shipped.headline}")


# --------------------------------------------------------------------------- comparison studies
class _SeveralValues(TyperCommand):
    """A command whose list options take several values after one flag, as argparse's ``nargs="+"``
    (``--phases LP1-eta LP2-eta``): each value is passed on to click as its own ``--phases VALUE``.
    ``several`` maps each such option to True where its values are whole numbers only (so that an argument
    after them is not taken for one)."""

    several: dict[str, bool] = {}

    def parse_args(self, ctx, args: list[str]) -> list[str]:
        return super().parse_args(ctx, _spread_values(args, self.several))


def _spread_values(args: list[str], several: dict[str, bool]) -> list[str]:
    """``--phases A B --seed 1`` as ``--phases A --phases B --seed 1`` for the options in ``several``."""
    out: list[str] = []
    flag, fresh = None, False  # the list option being read; True until its first value
    for index, arg in enumerate(args):
        if arg == "--":
            return out + args[index:]
        if flag is not None and not arg.startswith("-") and (fresh or not several[flag] or arg.isdigit()):
            out += [arg] if fresh else [flag, arg]
            fresh = False
            continue
        name = arg.split("=", 1)[0]
        flag, fresh = (name, "=" not in arg) if name in several else (None, False)
        out.append(arg)
    return out


class _AlgorithmsCommand(_SeveralValues):
    several = {"--phases": False, "--algos": False}


class _ClassicalCommand(_SeveralValues):
    several = {"--max-steps": True}


compare_app = typer.Typer(
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Comparison studies: controllers side by side on the same seeded starts (docs/algorithms.md, control.md).",
)
app.add_typer(compare_app, name="compare")


@compare_app.command("algorithms", cls=_AlgorithmsCommand)
def compare_algorithms(
    phases: Annotated[
        list[str] | None, typer.Option(help="Phases, several after one flag (default: LP1-eta LP2-eta LP3)")
    ] = None,
    algos: Annotated[
        list[str] | None, typer.Option(help="Algorithms, several after one flag (default: ppo ddpg td3 sac)")
    ] = None,
    steps: Annotated[int, typer.Option(help="Interactions per run (PPO rounds up to whole rollouts)")] = 500_000,
    episodes: Annotated[
        int, typer.Option(min=1, help="Evaluation episodes per agent, seeded with 1000 + --seed")
    ] = 200,
    seed: Annotated[int, typer.Option(help="Seed of training (evaluation: 1000 + seed)")] = 0,
    out: Annotated[str, typer.Option(help="Directory of the runs (<phase>-<algo>) and comparison.json")] = (
        "runs/algorithms"
    ),
    doc: Annotated[str | None, typer.Option(help="Also write the table as a markdown page (docs/algorithms.md)")] = (
        None
    ),
    report_only: Annotated[bool, typer.Option(help="Only rewrite --doc from OUT/comparison.json")] = False,
    progress: Annotated[bool, typer.Option(help="Show training's progress bar")] = True,
) -> None:
    """PPO, DDPG, TD3 and SAC with the same interaction budget (thesis section 4.4): train each with the fast
    preset on each phase (runs in OUT that have their agent are skipped, unfinished ones resumed), evaluate it
    on the same seeded starts, write OUT/comparison.json and print the markdown table."""
    from pathlib import Path

    from asvdock.agents.files import AgentFileError
    from asvdock.evaluation.compare import algorithms_page, algorithms_table, read_algorithm_rows
    from asvdock.rl.compare import COMPARISON_FILE
    from asvdock.rl.compare import compare_algorithms as run_comparison
    from asvdock.util.config import ConfigError
    from asvdock.util.files import write_text_atomically

    try:
        if report_only:
            if doc is None:
                raise ValueError("--report-only rewrites --doc: give --doc PAGE")
            rows = read_algorithm_rows(Path(out) / COMPARISON_FILE)
        else:
            options = {"steps": steps, "episodes": episodes, "seed": seed, "progress": progress}
            options["report"] = lambda line: typer.echo(line, err=True)
            if phases:
                options["phases"] = phases
            if algos:
                options["algos"] = algos
            rows = run_comparison(out, **options)
    except (AgentFileError, ConfigError, FileExistsError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    typer.echo(algorithms_table(rows))
    if not report_only:
        typer.echo(f"wrote {Path(out) / COMPARISON_FILE}")
    if doc:
        command = f"asvdock compare algorithms --out {out} --steps {steps} --episodes {episodes}"
        command += f" --phases {' '.join(phases)}" if phases else ""
        command += f" --algos {' '.join(algos)}" if algos else ""
        command += f" --seed {seed}" if seed else ""
        Path(doc).parent.mkdir(parents=True, exist_ok=True)
        write_text_atomically(Path(doc), algorithms_page(rows, command, episodes))
        typer.echo(f"wrote {doc}")


@compare_app.command("classical", cls=_ClassicalCommand)
def compare_classical(
    agents: Annotated[
        list[str] | None,
        typer.Argument(
            metavar="AGENT",
            help="Agents: shipped names or aliases (LP4), agent files or run directories (none: classical only)",
        ),
    ] = None,
    phase: Annotated[
        str | None, typer.Option(help="Phase name or file (default: the agents' evaluation phase)")
    ] = None,
    episodes: Annotated[
        int, typer.Option(help="Episodes from the phase's start distribution (the same starts for each)")
    ] = 500,
    seed: Annotated[int, typer.Option(help="Seed of the start states")] = 0,
    current: Annotated[
        tuple[float, float] | None, typer.Option(help="Ocean current: SPEED [m/s] DIRECTION [deg, towards]")
    ] = None,
    max_steps: Annotated[
        list[int] | None,
        typer.Option(help="Episode length(s) [steps of 1 s], several after one flag (default: the phase's)"),
    ] = None,
    out: Annotated[str, typer.Option(help="Directory for comparison.json, comparison.md and episodes-*.csv")] = (
        "asvdock-compare"
    ),
    figures: Annotated[bool, typer.Option(help="Also write each row's summary figure (summary-ROW.png/svg)")] = False,
    overwrite: Overwrite = False,
) -> None:
    """The classical controller and every AGENT on the same seeded starts (each as `asvdock evaluate` runs it):
    a table of success, contacts, speed violations, final errors, time to berth and compute per step."""
    from pathlib import Path

    from asvdock.agents.controllers import ControllerError
    from asvdock.agents.files import AgentFileError
    from asvdock.evaluation.compare import COMPARISON_FILES, compare_with_classical
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output

    current_rad = None if current is None else (current[0], float(np.deg2rad(current[1])))
    try:
        prepare_output(out, COMPARISON_FILES, overwrite)
        comparison = compare_with_classical(
            agents or [],
            phase,
            episodes=episodes,
            seed=seed,
            current=current_rad,
            max_steps=max_steps or [None],
            report=lambda line: typer.echo(line, err=True),
        )
    except (AgentFileError, ConfigError, ControllerError, OutputError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    paths = comparison.write(out)
    if figures:
        from asvdock.chart.plotting import save_figure
        from asvdock.sim.phase import load_phase
        from asvdock.viz.figures import summary_figure

        harbour = load_phase(comparison.phase).harbour if phase is None else load_phase(phase).harbour
        criteria = comparison.settings["criteria"]
        for run in comparison.runs:
            figure = summary_figure(run.records, harbour, criteria["position_tolerance"], criteria["heading_tolerance"])
            figure.suptitle(f"{run.controller} on {comparison.phase}, {run.steps} steps", fontsize=11)
            figure.tight_layout(rect=(0.0, 0.0, 1.0, 0.97))
            paths += save_figure(figure, Path(out) / f"summary-{run.label}")
    typer.echo(comparison.markdown_table())
    for path in paths:
        typer.echo(f"wrote {path}")


# --------------------------------------------------------------------------- harbours (issue 29)
harbour_app = typer.Typer(
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Harbours: generate seeded ones, import one from a chart's GeoJSON, draw one (docs/harbours.md).",
)
app.add_typer(harbour_app, name="harbour")


@harbour_app.command("generate")
def harbour_generate(
    out: Annotated[str, typer.Option(help="Folder for the harbour files and index.csv")],
    n: Annotated[int, typer.Option("--n", min=1, help="Harbours to generate")] = 10,
    seed: Annotated[int, typer.Option(help="Seed of the geometry and of the dockability starts")] = 0,
    family: Annotated[str, typer.Option(help="convex, piers, moored, or all (the families in turn)")] = "all",
    starts: Annotated[int, typer.Option(min=1, help="Dockability: classical-controller starts per berth")] = 8,
    overwrite: Overwrite = False,
) -> None:
    """Generate N seeded harbours of a family, each checked as any harbour file and kept only where the
    classical controller docks from at least 75 % of its LP4 starts (2000 s); writes FAMILY-SEED-K.toml files
    and index.csv (the same seed gives the same files, byte for byte)."""
    from dataclasses import replace

    from asvdock.evaluation.harbours import (
        DockabilityRule,
        GenerationError,
        generate_harbours,
        index_files,
        write_harbours,
    )
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output

    try:
        prepare_output(out, index_files(n, seed, family), overwrite)
        rule = replace(DockabilityRule(), starts=starts)
        harbours = generate_harbours(n, seed, family, rule, report=lambda line: typer.echo(line, err=True))
    except (ConfigError, GenerationError, OutputError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    for path in write_harbours(harbours, out):
        typer.echo(f"wrote {path}")


@harbour_app.command("import")
def harbour_import(
    geojson: Annotated[
        str, typer.Argument(help="GeoJSON file: the water polygon (holes and other polygons: obstacles)")
    ],
    berth: Annotated[
        list[str],
        typer.Option(help="A berth, NAME:X,Y: a point on its quay in the file's coordinates (lon,lat for WGS84)"),
    ],
    out: Annotated[str, typer.Option(help="Harbour file to write (TOML)")],
    crs: Annotated[
        str | None,
        typer.Option(help="CRS of the coordinates (default: the file's crs member, else EPSG:4326); local: metres"),
    ] = None,
    simplify: Annotated[
        float, typer.Option(min=0.0, help="Simplification tolerance [m] (shapely, topology kept)")
    ] = 1.0,
    speed_limit: Annotated[float, typer.Option(min=0.0, help="Surge limit in the whole water [m/s]")] = 2.5,
    name: Annotated[str | None, typer.Option(help="The harbour's name (default: the GeoJSON file's stem)")] = None,
    overwrite: Overwrite = False,
) -> None:
    """Import a harbour from a chart's GeoJSON: projected to local NED metres with pyproj (origin: the water's
    centroid), simplified and checked with shapely, each berth placed on the quay edge nearest its point."""
    from pathlib import Path

    from asvdock.chart.geojson import BerthPoint, import_geojson
    from asvdock.model.harbour_family import harbour_toml
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output, write_text_atomically

    target = Path(out)
    try:
        prepare_output(target.parent, [target.name], overwrite)
        imported = import_geojson(geojson, [BerthPoint.parse(text) for text in berth], crs, simplify, speed_limit, name)
    except (ConfigError, OutputError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    write_text_atomically(target, harbour_toml(imported.table, imported.header))
    harbour = imported.harbour
    typer.echo(
        f"{harbour.name}: water {harbour.docking_area.area:,.0f} m^2, {len(harbour.obstacles)} obstacle(s), "
        f"berths {[b.name for b in harbour.berths]}"
    )
    typer.echo(f"wrote {target}")


@harbour_app.command("show")
def harbour_show(
    harbour: Annotated[str, typer.Argument(help="Harbour file or bundled harbour name")],
    out: Annotated[str | None, typer.Option(help="PNG file to write (default: HARBOUR's stem .png, here)")] = None,
    phase: Annotated[str, typer.Option(help="Phase whose starts are drawn (berths drawn in turn)")] = "LP4",
    starts: Annotated[int, typer.Option(min=0, help="Starts of the phase to draw")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the starts")] = 0,
    overwrite: Overwrite = False,
) -> None:
    """Draw a harbour: water, obstacles, speed zone, berths with the berthed hull, and starts of a phase."""
    from pathlib import Path

    from asvdock.chart.plotting import save_figure
    from asvdock.evaluation.harbours import phase_starts
    from asvdock.model.harbour import load_harbour, resolve_harbour_path
    from asvdock.sim.phase import load_phase
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output
    from asvdock.viz.figures import harbour_figure

    target = Path(out) if out else Path(f"{resolve_harbour_path(harbour).stem}.png")
    try:
        if target.suffix != ".png":
            raise ValueError(f"--out: give a .png file, got {target}")
        prepare_output(target.parent, [target.name], overwrite)
        layout = load_harbour(harbour)
        phase_obj = load_phase(phase, harbour=layout, overrides={"target": {"berth": "any"}})
        poses = phase_starts(phase_obj, starts, seed) if starts else np.zeros((0, 3))
    except (ConfigError, OutputError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    figure = harbour_figure(layout, poses, title=f"{layout.name}: {len(poses)} {phase_obj.name} starts")
    for path in save_figure(figure, target.with_suffix(""), formats=("png",)):
        typer.echo(f"wrote {path}")


@harbour_app.command("evaluate")
def harbour_evaluate(
    controller: Annotated[str, typer.Argument(help="Agent name or file, or 'classical'")],
    harbours: Annotated[str, typer.Argument(help="Folder of harbours with its index.csv (asvdock harbour generate)")],
    phase: Annotated[str | None, typer.Option(help="Phase (default: the agent's own)")] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Seeded starts per harbour (the berth drawn per episode)")] = 5,
    seed: Annotated[int, typer.Option(help="Seed of the starts: the same for every controller")] = 0,
    max_steps: Annotated[int | None, typer.Option(min=1, help="Episode length [s] (default: the phase's)")] = None,
    out: Annotated[
        str, typer.Option(help="Folder for metrics.csv, families.csv and metrics.json")
    ] = "asvdock-harbours",
    overwrite: Overwrite = False,
) -> None:
    """Evaluate a controller in every harbour of a set, with success, contact and violations per family."""
    from asvdock.agents.controllers import ControllerError
    from asvdock.evaluation.harbour_set import HARBOUR_SET_FILES, evaluate_harbour_set
    from asvdock.model.harbour_family import read_harbour_set
    from asvdock.util.config import ConfigError
    from asvdock.util.files import OutputError, prepare_output

    try:
        prepare_output(out, HARBOUR_SET_FILES, overwrite)
        read_harbour_set(harbours)
        _, phase_obj = _controller_and_phase(controller, phase)
        result = evaluate_harbour_set(
            controller,
            phase or phase_obj.name,
            harbours,
            episodes=episodes,
            seed=seed,
            max_steps=max_steps,
            report=lambda line: typer.echo(line, err=True),
        )
    except (ConfigError, ControllerError, OutputError, FileNotFoundError, ValueError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(2) from error
    for path in result.write(out):
        typer.echo(f"wrote {path}")
    typer.echo("| family | harbours | episodes | success | contact | speeding |")
    typer.echo("|---|---:|---:|---:|---:|---:|")
    for name, summary in result.families().items():
        typer.echo(
            f"| {name} | {summary['harbours']} | {summary['episodes']} | {summary['success_rate']:.1%} "
            f"| {summary['contact_rate']:.1%} | {summary['violation_rate']:.1%} |"
        )


def main() -> None:
    """Entry point of the ``asvdock`` script."""
    app()


if __name__ == "__main__":
    main()
