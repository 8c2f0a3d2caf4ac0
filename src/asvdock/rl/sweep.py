"""Seed and hyperparameter sweeps of asvdock training on Ray Tune (optional extra ``asvdock[sweep]``).

A sweep file is TOML with three tables (see ``docs/sweeps.md`` and ``examples/sweeps/``)::

    [train]    a training config (:class:`~asvdock.rl.config.TrainConfig` fields), the base of every trial
    [search]   distributions over TrainConfig fields, dotted into tables, e.g.
               seed = {grid = [0, 1, 2]}
               hyperparameters.learning_rate = {loguniform = [1e-4, 1e-3]}
               phase_overrides.reward.C_psi = {uniform = [1, 5]}
    [tune]     metric, mode, num_samples, searcher (grid | optuna), scheduler (asha | median | none),
               chunks, eval_episodes, eval_seed, ...  (:class:`TuneSettings`)

Every trial trains one run directory ``OUT/trials/<trial_id>`` (the layout of :mod:`asvdock.rl.runner`)
in ``chunks`` segments: train to ``steps * i / chunks`` interactions, evaluate the agent on
``eval_episodes`` seeded episodes (:func:`asvdock.evaluation.rollout.evaluate`, the same starts for every
trial), report, and resume the run with a raised step budget for the next chunk. Each report is
one rung for the early-stopping schedulers (ASHA, median stopping), whose time unit is ``chunk``.

This module imports Ray only inside the functions that need it, so ``import asvdock.rl.sweep`` and the
core package work without the extra. Ray's own experiment state (``OUT/ray``, used by
:func:`run_sweep` with ``resume=True``) is written and read by Ray with pickle: restore only
sweeps you ran yourself.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, StrictFloat, StrictInt, StrictStr, model_validator, with_config

from asvdock.util.config import ConfigError, beside, closest_name, deep_merge, read_toml
from asvdock.util.files import write_text_atomically
from asvdock.util.schema import Count, StrictModel, field_error, validated

DISTRIBUTIONS = ("grid", "choice", "uniform", "loguniform", "randint")
"""Search distributions: grid and choice take a list; uniform, loguniform [low, high] (floats);
randint [low, high) (integers)."""
SEARCHERS = ("grid", "optuna")
SCHEDULERS = ("asha", "median", "none")
TABLE_FIELDS = ("phase_overrides", "hyperparameters", "net_arch")
"""TrainConfig fields that are tables: a search path may go deeper into these."""
METRICS = (
    "success_rate",
    "mean_return",
    "median_final_position_error_m",
    "median_final_heading_error_rad",
    "contact_rate",
    "steps",
)
"""Numbers every trial reports after each chunk (besides ``chunk``)."""
TRIALS_DIR = "trials"


# --------------------------------------------------------------------------- sweep files
@dataclass(frozen=True)
class SearchParam:
    """One searched value: ``path`` into the training config, a distribution and its arguments."""

    path: tuple[str, ...]
    kind: str
    values: tuple[Any, ...]

    @property
    def name(self) -> str:
        """Dotted name, e.g. ``hyperparameters.learning_rate``."""
        return ".".join(self.path)

    def domain(self) -> Any:
        """The Ray Tune search-space object (imports Ray)."""
        from ray import tune

        if self.kind == "grid":
            return tune.grid_search(list(self.values))
        if self.kind == "choice":
            return tune.choice(list(self.values))
        if self.kind == "uniform":
            return tune.uniform(*self.values)
        if self.kind == "loguniform":
            return tune.loguniform(*self.values)
        return tune.randint(*self.values)

    def example(self) -> Any:
        """A representative value (the first of a list, the low end of a range) for validation."""
        return self.values[0]


@with_config(ConfigDict(extra="forbid", allow_inf_nan=False))
@dataclass
class TuneSettings:
    """The ``[tune]`` table; its schema is its fields' types and bounds (checked by pydantic)."""

    metric: Literal[METRICS] = "success_rate"  # type: ignore[valid-type]
    """Reported metric the searcher and scheduler optimise (one of METRICS)."""
    mode: Literal["max", "min"] = "max"
    """max or min."""
    num_samples: Count = 1
    """Samples of the search space (with searcher grid: repeats of the whole grid)."""
    searcher: Literal[SEARCHERS] = "grid"  # type: ignore[valid-type]
    """grid (Ray's grid/random variant generator) or optuna (TPE; no grid distributions)."""
    scheduler: Literal[SCHEDULERS] = "none"  # type: ignore[valid-type]
    """asha, median (median stopping rule) or none."""
    chunks: Count = 4
    """Training segments per trial; one evaluation and report after each."""
    eval_episodes: Count = 20
    """Seeded evaluation episodes per report."""
    eval_seed: Annotated[StrictInt, Field(ge=0)] = 12345
    """Seed of the evaluation starts (the same for every trial and chunk)."""
    eval_max_steps: Count | None = None
    """Evaluation episode length [s]; None = the training's max_episode_steps or the phase's."""
    grace_period: Count = 1
    """Chunks before a trial may be stopped early."""
    reduction_factor: Annotated[StrictInt, Field(ge=2)] = 2
    """ASHA's halving rate."""
    min_samples_required: Count = 3
    """Median stopping: trials needed before comparing."""
    max_concurrent: Count | None = None
    """Trials running at once; None = as many as the CPUs allow."""
    searcher_seed: StrictInt | None = 0
    """Seed of Optuna's sampler or the random variant generator."""
    name: StrictStr = "sweep"
    """Ray experiment name (folder under storage_path)."""
    storage_path: StrictStr | None = None
    """Where Ray keeps results and experiment state: a shared folder or s3://... on a cluster;
    None = OUT/ray."""

    def validate(self, steps: int) -> None:
        """The rules between the settings and the training budget (the types and bounds are the schema's)."""
        if self.chunks > steps:
            raise ConfigError(f"tune.chunks: {self.chunks} chunks do not fit in train.steps = {steps}")
        if self.scheduler != "none" and self.grace_period > self.chunks:
            raise ConfigError(f"tune.grace_period: {self.grace_period} exceeds tune.chunks = {self.chunks}")


Number = StrictInt | StrictFloat


class Distribution(StrictModel):
    """A searched value's distribution: exactly one of its keys (:data:`DISTRIBUTIONS`)."""

    grid: list[Any] | None = Field(None, min_length=1)
    choice: list[Any] | None = Field(None, min_length=1)
    uniform: tuple[Number, Number] | None = None
    loguniform: tuple[Annotated[Number, Field(gt=0)], Annotated[Number, Field(gt=0)]] | None = None
    randint: tuple[StrictInt, StrictInt] | None = None

    @model_validator(mode="after")
    def _one_distribution(self) -> Distribution:
        given = [kind for kind in DISTRIBUTIONS if getattr(self, kind) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of {', '.join(DISTRIBUTIONS)}, got {given}")
        if given[0] in ("uniform", "loguniform", "randint"):
            low, high = getattr(self, given[0])
            if not low < high:
                raise ValueError(f"{given[0]}: low must be below high, got {[low, high]}")
        return self

    @property
    def kind(self) -> str:
        return next(kind for kind in DISTRIBUTIONS if getattr(self, kind) is not None)

    @property
    def values(self) -> tuple[Any, ...]:
        """The list of grid and choice; the floats [low, high] of uniform and loguniform; randint's ints."""
        values = getattr(self, self.kind)
        return tuple(float(v) for v in values) if self.kind in ("uniform", "loguniform") else tuple(values)


class SweepFile(StrictModel):
    """A sweep file's tables; ``[train]`` is checked as a :class:`~asvdock.rl.config.TrainConfig`, ``[search]``
    leaf by leaf as :class:`Distribution`, ``[tune]`` as :class:`TuneSettings`."""

    train: dict[str, Any]
    search: dict[str, Any] = {}
    tune: dict[str, Any] = {}


@dataclass
class SweepConfig:
    """A parsed sweep file: the base training table, the searched values and the Tune settings."""

    train: dict[str, Any]
    search: list[SearchParam]
    tune: TuneSettings = field(default_factory=TuneSettings)

    def param_space(self) -> dict[str, Any]:
        """The training table with Ray search-space objects at the searched paths (imports Ray)."""
        overlay: dict[str, Any] = {}
        for param in self.search:
            _set_path(overlay, param.path, param.domain())
        return deep_merge(self.train, overlay)

    def example_config(self) -> dict[str, Any]:
        """The training table with one representative value per searched path (for validation)."""
        overlay: dict[str, Any] = {}
        for param in self.search:
            _set_path(overlay, param.path, param.example())
        return deep_merge(self.train, overlay)

    def num_trials(self) -> int:
        """Trials the sweep runs (grid points x num_samples)."""
        grid = math.prod(len(p.values) for p in self.search if p.kind == "grid")
        return grid * self.tune.num_samples


def load_sweep_config(path: str | Path, trials: int | None = None) -> SweepConfig:
    """Read and validate a sweep file; ``trials`` overrides ``tune.num_samples``. Errors name the file and
    the dotted field."""
    path = Path(path)
    where = str(path)
    file = validated(SweepFile, read_toml(path), where)
    train = _absolute_paths(dict(file.train), path.parent)
    search = parse_search(file.search, where=where)
    tune_table = dict(file.tune)
    if trials is not None:
        tune_table["num_samples"] = trials
    config = SweepConfig(train, search, validated(TuneSettings, tune_table, where, at=("tune",)))
    validate_sweep(config, where)
    return config


def parse_search(table: dict[str, Any], prefix: tuple[str, ...] = (), where: str = "") -> list[SearchParam]:
    """Turn the nested ``[search]`` table into :class:`SearchParam` s (a table with a distribution key is a
    leaf, checked as a :class:`Distribution`; any other table is descended)."""
    params = []
    for key, value in table.items():
        path = (*prefix, key)
        if not isinstance(value, dict):
            message = f"expected a distribution table such as {{grid = [0, 1]}}, got {value!r}"
            raise field_error(where, ("search", *path), message)
        if not any(kind in value for kind in DISTRIBUTIONS):
            params.extend(parse_search(value, path, where))
            continue
        distribution = validated(Distribution, value, where, at=("search", *path))
        params.append(SearchParam(path, distribution.kind, distribution.values))
    return params


def validate_sweep(config: SweepConfig, where: str = "") -> None:
    """Check the search paths, the Tune settings and one example trial config (TrainConfig and its phase)."""
    from asvdock.rl.config import TrainConfig, config_phase, resolved_settings

    validated(TrainConfig, config.train, where, at=("train",))
    known = {f.name for f in fields(TrainConfig)}
    names = [p.name for p in config.search]
    for param in config.search:
        loc = ("search", param.name)
        if param.path[0] not in known:
            close = closest_name(param.path[0], known)
            hint = f"; did you mean '{close}'?" if close else ""
            raise field_error(where, loc, f"'{param.path[0]}' is not a TrainConfig field{hint}")
        if len(param.path) > 1 and param.path[0] not in TABLE_FIELDS:
            raise field_error(where, loc, f"only {', '.join(TABLE_FIELDS)} are tables")
        if param.kind == "grid" and config.tune.searcher != "grid":
            raise field_error(where, loc, "grid needs tune.searcher = 'grid' (Optuna samples; use choice instead)")
        if any(other != param.name and other.startswith(param.name + ".") for other in names):
            raise field_error(where, loc, "searched both as a value and as a table")
    train_config = validated(TrainConfig, config.example_config(), where, at=("train",))
    train_config.validate()
    resolved_settings(train_config)
    config_phase(train_config)
    config.tune.validate(train_config.steps)
    if config.tune.metric == "mean_return" and any(p.path[:2] == ("phase_overrides", "reward") for p in config.search):
        raise ConfigError("tune.metric: mean_return is not comparable across reward weights; use success_rate")


def _absolute_paths(train: dict[str, Any], base: Path) -> dict[str, Any]:
    """Make file paths of the training table absolute (trials run in other working directories), each found
    beside the sweep file first, as a training config's are (:func:`asvdock.util.config.beside`)."""
    from asvdock.rl.config import PATH_FIELDS

    for key in PATH_FIELDS:
        value = train.get(key)
        if isinstance(value, str) and Path(beside(value, base)).exists():
            train[key] = str(Path(beside(value, base)).resolve())
    return train


def _set_path(table: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    for key in path[:-1]:
        table = table.setdefault(key, {})
    table[path[-1]] = value


def get_path(table: dict[str, Any], path: tuple[str, ...]) -> Any:
    """The value at ``path`` of a nested dict, or None."""
    for key in path:
        if not isinstance(table, dict) or key not in table:
            return None
        table = table[key]
    return table


# --------------------------------------------------------------------------- one trial
def chunk_targets(steps: int, chunks: int) -> list[int]:
    """Cumulative interaction budgets at the end of each chunk (the last one is ``steps``)."""
    return [round(steps * (index + 1) / chunks) for index in range(chunks)]


def trained_steps(run_dir: Path) -> int:
    """Interactions in the run's newest checkpoint (0 without one)."""
    from asvdock.rl.checkpoints import latest_checkpoint

    checkpoint = latest_checkpoint(run_dir) if run_dir.exists() else None
    if checkpoint is None:
        return 0
    return int(json.loads((checkpoint / "state.json").read_text())["num_timesteps"])


def train_to(config_table: dict[str, Any], run_dir: Path, steps: int) -> Path:
    """Train the run in ``run_dir`` up to ``steps`` interactions: a new run, or a resume of the
    existing one with its config.json's step budget raised to ``steps``; returns the agent file."""
    from asvdock.rl.config import TrainConfig
    from asvdock.rl.runner import resume, train

    record_path = run_dir / "config.json"
    if not record_path.exists():
        return train(TrainConfig(**{**config_table, "steps": steps}), run_dir, progress=False)
    record = json.loads(record_path.read_text())
    record["config"]["steps"] = steps
    write_text_atomically(record_path, json.dumps(record, indent=2, default=str))
    return resume(run_dir, progress=False)


def evaluate_run(config_table: dict[str, Any], agent_file: Path, settings: TuneSettings) -> dict[str, float]:
    """Success rate, mean return and final errors of the agent on the sweep's seeded evaluation starts."""
    from asvdock.agents.files import load_agent
    from asvdock.evaluation.rollout import evaluate
    from asvdock.rl.config import TrainConfig, config_phase

    train_config = TrainConfig(**config_table)
    result = evaluate(
        load_agent(agent_file),
        config_phase(train_config),
        episodes=settings.eval_episodes,
        seed=settings.eval_seed,
        current=tuple(train_config.current) if train_config.current is not None else None,
        max_steps=settings.eval_max_steps or train_config.max_episode_steps,
    )
    summary = result.summary
    return {
        "success_rate": float(summary["success_rate"]),
        "success_ci95_low": float(summary["success_ci95"][0]),
        "success_ci95_high": float(summary["success_ci95"][1]),
        "mean_return": float(summary["return"]["mean"]),
        "median_final_position_error_m": float(summary["final_position_error_m"]["median"]),
        "median_final_heading_error_rad": float(summary["final_heading_error_rad"]["median"]),
        "contact_rate": float(summary["contact_rate"]),
    }


def run_trial(config: dict[str, Any], out: str, settings: dict[str, Any]) -> None:
    """The Ray Tune function trainable: train ``config`` (a TrainConfig dict) in chunks into
    ``out/trials/<trial_id>``, reporting evaluation metrics and a small Ray checkpoint (chunk number,
    metrics, agent file and the run's config.json; Ray copies it to ``storage_path``) after each chunk.
    A restarted trial continues from its run directory. Training uses ``config["torch_threads"]``
    threads (TrainConfig's default: 1) whatever Ray reserves."""
    from ray import tune

    tune_settings = TuneSettings(**settings)
    trial_id = tune.get_context().get_trial_id()
    run_dir = Path(out) / TRIALS_DIR / trial_id
    done = 0
    restored = tune.get_checkpoint()
    if restored is not None:
        with restored.as_directory() as folder:
            done = int(json.loads((Path(folder) / "chunk.json").read_text())["chunk"])
    targets = chunk_targets(int(config["steps"]), tune_settings.chunks)
    for chunk, target in enumerate(targets, start=1):
        if chunk <= done:
            continue
        started = time.monotonic()
        agent_file = run_dir / "agent.safetensors"
        if trained_steps(run_dir) < target or not agent_file.exists():
            agent_file = train_to(config, run_dir, target)
        train_seconds = time.monotonic() - started
        metrics = evaluate_run(config, agent_file, tune_settings)
        metrics.update(chunk=chunk, steps=trained_steps(run_dir), chunk_wall_s=train_seconds)
        with tempfile.TemporaryDirectory() as folder:
            (Path(folder) / "chunk.json").write_text(json.dumps({"chunk": chunk, "run_dir": str(run_dir), **metrics}))
            shutil.copy2(agent_file, Path(folder) / "agent.safetensors")
            shutil.copy2(run_dir / "config.json", Path(folder) / "config.json")
            tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(folder))


# --------------------------------------------------------------------------- the sweep
def init_ray(address: str = "local", num_cpus: int | None = None) -> None:
    """Connect to Ray: ``local`` starts a private instance (``num_cpus`` CPUs, no dashboard);
    ``auto`` joins the cluster this machine belongs to; ``ray://host:10001`` a remote head."""
    import ray

    if ray.is_initialized():
        return
    if address == "local":
        ray.init(num_cpus=num_cpus, include_dashboard=False, configure_logging=False)
    else:
        ray.init(address=address)


def experiment_path(config: SweepConfig, out: Path) -> str:
    """Where Ray keeps this sweep's experiment state (a folder or URI)."""
    storage = config.tune.storage_path or str(out / "ray")
    return f"{storage.rstrip('/')}/{config.tune.name}"


def build_tuner(config: SweepConfig, out: Path, cpus_per_trial: float = 1, resume: bool = False) -> Any:
    """A Ray ``Tuner`` for the sweep, or (``resume``) the restored one of an interrupted sweep."""
    from ray import tune

    trainable = tune.with_resources(
        tune.with_parameters(run_trial, out=str(out), settings=asdict(config.tune)),
        {"cpu": cpus_per_trial},
    )
    path = experiment_path(config, out)
    if resume:
        if not tune.Tuner.can_restore(path):
            raise FileNotFoundError(f"no sweep to resume at {path}")
        return tune.Tuner.restore(path, trainable, resume_unfinished=True, resume_errored=True)
    if tune.Tuner.can_restore(path):
        raise FileExistsError(f"{path} already holds this sweep: pass --resume to continue it, or choose another --out")
    settings = config.tune
    return tune.Tuner(
        trainable,
        param_space=config.param_space(),
        tune_config=tune.TuneConfig(
            metric=settings.metric,
            mode=settings.mode,
            num_samples=settings.num_samples,
            search_alg=_searcher(settings),
            scheduler=_scheduler(settings),
            max_concurrent_trials=settings.max_concurrent,
        ),
        run_config=tune.RunConfig(
            name=settings.name,
            storage_path=settings.storage_path or str(out / "ray"),
            checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
            verbose=1,
        ),
    )


def _searcher(settings: TuneSettings) -> Any:
    if settings.searcher == "optuna":
        from ray.tune.search.optuna import OptunaSearch

        return OptunaSearch(seed=settings.searcher_seed)
    from ray.tune.search import BasicVariantGenerator

    return BasicVariantGenerator(random_state=settings.searcher_seed)


def _scheduler(settings: TuneSettings) -> Any:
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler, MedianStoppingRule

    if settings.scheduler == "asha":
        return ASHAScheduler(
            time_attr="chunk",
            max_t=settings.chunks,
            grace_period=settings.grace_period,
            reduction_factor=settings.reduction_factor,
        )
    if settings.scheduler == "median":
        return MedianStoppingRule(
            time_attr="chunk", grace_period=settings.grace_period, min_samples_required=settings.min_samples_required
        )
    return FIFOScheduler()


@dataclass
class SweepResult:
    """Rows of the results table (one per trial), the per-chunk history and the written files."""

    rows: list[dict[str, Any]]
    history: list[dict[str, Any]]
    best: dict[str, Any] | None
    files: dict[str, Path]


def run_sweep(
    config: SweepConfig,
    out: str | Path,
    *,
    address: str = "local",
    num_cpus: int | None = None,
    cpus_per_trial: float = 1,
    resume: bool = False,
) -> SweepResult:
    """Run (or resume) the sweep on Ray and write its results into ``out`` (see :func:`write_results`)."""
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    init_ray(address, num_cpus)
    tuner = build_tuner(config, out, cpus_per_trial, resume)
    grid = tuner.fit()
    return write_results(config, out, grid)


# --------------------------------------------------------------------------- results
def write_results(config: SweepConfig, out: Path, grid: Any) -> SweepResult:
    """From a Ray ``ResultGrid``: ``results.csv`` (one row per trial: searched values, final
    metrics, status), ``history.csv`` (every report), ``sweep.png`` (metric vs interactions per
    trial and final metric vs every searched value), ``best.toml`` (a training config for
    ``asvdock train --config``) and ``best.json``."""
    rows, history = [], []
    statuses = ray_statuses(grid)
    for result in grid:
        rows.append(trial_row(config, out, result, statuses))
        frame = result.metrics_dataframe
        if frame is not None:
            for record in frame.to_dict("records"):
                history.append({"trial_id": rows[-1]["trial_id"], **{k: record.get(k) for k in ("chunk", *METRICS)}})
    rows.sort(key=lambda row: row["trial_id"])
    files = {"results": out / "results.csv", "history": out / "history.csv"}
    _write_csv(files["results"], rows)
    _write_csv(files["history"], history)
    files["figure"] = plot_sweep(config, rows, history, out / "sweep.png")
    best = best_row(config, rows)
    if best is not None:
        files["best_config"] = write_best_config(best["config"], out / "best.toml", best)
        files["best"] = out / "best.json"
        files["best"].write_text(json.dumps({k: v for k, v in best.items() if k != "config"}, indent=2, default=str))
    return SweepResult(rows, history, best, files)


def ray_statuses(grid: Any) -> dict[str, str]:
    """Ray's status (TERMINATED, ERROR, PENDING, RUNNING, PAUSED) of every trial id, where the
    ResultGrid exposes it (its experiment analysis; empty otherwise)."""
    trials = getattr(getattr(grid, "_experiment_analysis", None), "trials", None) or []
    return {trial.trial_id: str(trial.status) for trial in trials}


def trial_row(config: SweepConfig, out: Path, result: Any, statuses: dict[str, str] | None = None) -> dict[str, Any]:
    """One results-table row of a Ray ``Result``; status is complete, stopped early (by the
    scheduler), interrupted (continue with ``resume``) or error."""
    metrics = result.metrics or {}
    trial_id = metrics.get("trial_id") or _trial_id_from_path(result.path, statuses or {})
    chunk = metrics.get("chunk")
    if result.error is not None:
        status = "error"
    elif (statuses or {}).get(trial_id) in ("PENDING", "RUNNING", "PAUSED"):
        status = "interrupted"
    elif chunk is None:
        status = "no report"
    else:
        status = "complete" if chunk >= config.tune.chunks else "stopped early"
    row: dict[str, Any] = {"trial_id": trial_id, "status": status}
    for param in config.search:
        row[param.name] = get_path(result.config, param.path)
    row["chunk"] = chunk
    for name in (*METRICS, "success_ci95_low", "success_ci95_high"):
        row[name] = metrics.get(name)
    row["run_dir"] = str(out / TRIALS_DIR / trial_id)
    row["config"] = result.config
    return row


def _trial_id_from_path(path: str, statuses: dict[str, str]) -> str:
    name = Path(path).name
    return next((trial_id for trial_id in statuses if f"_{trial_id}_" in f"{name}_"), name)


def best_row(config: SweepConfig, rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The trial with the best final metric; ties go to the trial trained longest, then the lower id."""
    metric, sign = config.tune.metric, (1 if config.tune.mode == "max" else -1)
    candidates = [r for r in rows if r["status"] != "error" and _finite(r.get(metric))]
    if not candidates:
        return None
    return max(candidates, key=lambda r: (sign * r[metric], r["steps"] or 0, [-ord(c) for c in r["trial_id"]]))


def write_best_config(train_table: dict[str, Any], path: Path, best: dict[str, Any]) -> Path:
    """The best trial's training config as TOML that :func:`asvdock.rl.config.load_train_config` reads."""
    import tomli_w

    from asvdock.rl.config import TrainConfig

    table = _without_none(asdict(TrainConfig(**train_table)))
    header = (
        f"# Best trial {best['trial_id']} of an asvdock sweep: "
        + ", ".join(f"{name} = {best[name]}" for name in ("success_rate", "mean_return", "steps"))
        + f"\n# Run directory: {best['run_dir']}\n# Train it again with: asvdock train --config {path.name}\n"
    )
    path.write_text(header + tomli_w.dumps(table))
    return path


def plot_sweep(
    config: SweepConfig, rows: list[dict[str, Any]], history: list[dict[str, Any]], path: Path
) -> Path | None:
    """Two rows: the sweep's metric and a second one (mean return, or the final position error when
    the metric is the return), each against interactions for every trial and, finally, against every
    searched value (blue: complete trials, red: stopped early)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    second = "mean_return" if config.tune.metric != "mean_return" else "median_final_position_error_m"
    params = [p for p in config.search if p.kind not in ("choice", "grid") or _numeric(p.values)]
    width = 1 + len(params)
    fig, axes = plt.subplots(2, width, figsize=(4.5 * width, 6.6), squeeze=False)
    for axes_row, metric in zip(axes, (config.tune.metric, second), strict=True):
        _plot_curves(axes_row[0], rows, history, metric)
        for axis, param in zip(axes_row[1:], params, strict=True):
            done = [r for r in rows if _finite(r.get(metric)) and r.get(param.name) is not None]
            colours = ["C0" if r["status"] == "complete" else "C3" for r in done]
            axis.scatter([r[param.name] for r in done], [r[metric] for r in done], c=colours)
            if param.kind == "loguniform":
                axis.set_xscale("log")
            axis.set_xlabel(param.name)
            axis.set_ylabel(f"final {metric}")
    axes[0, 0].set_title("every trial")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_curves(axis: Any, rows: list[dict[str, Any]], history: list[dict[str, Any]], metric: str) -> None:
    for row in rows:
        points = [(h["steps"], h[metric]) for h in history if h["trial_id"] == row["trial_id"]]
        points = sorted(p for p in points if _finite(p[0]) and _finite(p[1]))
        if points:
            axis.plot(*zip(*points, strict=True), marker="o", label=row["trial_id"][-5:])
    axis.set_xlabel("interactions")
    axis.set_ylabel(metric)
    if 0 < len(rows) <= 12:
        axis.legend(fontsize=7)


def format_table(config: SweepConfig, rows: list[dict[str, Any]]) -> str:
    """The results table as aligned text."""
    columns = ["trial_id", "status", *(p.name for p in config.search), "steps", "success_rate", "mean_return"]
    cells = [[_cell(row.get(c)) for c in columns] for row in rows]
    widths = [max(len(c), *(len(line[i]) for line in cells)) if cells else len(c) for i, c in enumerate(columns)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(line, widths, strict=True)) for line in cells]
    return "\n".join(lines)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    names: list[str] = []
    for row in rows:
        names += [k for k in row if k not in names and k != "config"]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=names, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def _without_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None and v != {}}
    if isinstance(value, list | tuple):
        return [_without_none(v) for v in value]
    return value


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def _numeric(values: tuple[Any, ...]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
