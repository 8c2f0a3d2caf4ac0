"""Training configurations: what defines a run, read from TOML and validated without loading torch.

:class:`TrainConfig` holds every setting of a run; :func:`load_train_config` reads one from a file.
Validation needs only the presets and the phase files, so that checking a config is quick and a
config error is found before anything heavy is imported or any run directory is written.
"""

from __future__ import annotations

import ast
import difflib
import importlib.util
from dataclasses import dataclass, field, fields
from functools import cache
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StrictStr, with_config

from asvdock.model.harbour_family import read_harbour_set
from asvdock.model.plant import MAX_MODEL_ERROR
from asvdock.rl.presets import ALGORITHMS, PRESETS, preset
from asvdock.sim.phase import Phase, load_phase
from asvdock.util.config import ConfigError, beside, read_toml
from asvdock.util.schema import Count, NonNegative, PositiveNumber, Share, validated

CHECKPOINTS_KEPT = 2
PATH_FIELDS = ("phase", "harbour", "harbours", "vessel", "init_from")
"""The fields of a training config that may name a file or a run directory."""


ACTIVATIONS = ("relu", "tanh")
"""Hidden-layer activations a network may use (names of torch modules)."""


Algorithm = Literal[ALGORITHMS]  # type: ignore[valid-type]
Preset = Literal[tuple(PRESETS)]  # type: ignore[valid-type]
Activation = Literal[ACTIVATIONS]  # type: ignore[valid-type]


@with_config(ConfigDict(extra="forbid", allow_inf_nan=False))
@dataclass
class TrainConfig:
    """Everything that defines a training run; readable from a TOML file (see :func:`load_train_config`).

    Its schema is its fields' types: pydantic checks a config against them (:meth:`validate`), strictly
    (``steps = 1.9``, ``"lots"`` or ``true`` is no whole number), with each field's bounds."""

    phase: StrictStr = "LP2-eta"
    """Bundled phase name or phase file."""
    algo: Algorithm = "ppo"
    """One of ppo, ddpg, td3, sac."""
    steps: Count = 1_000_000
    """Total environment interactions (vessel-steps)."""
    seed: Annotated[StrictInt, Field(ge=0)] = 0
    preset: Preset = "fast"
    """Hyperparameter preset: thesis or fast (asvdock.rl.presets)."""
    n_envs: Count | None = None
    """Parallel vessels; None = the preset's."""
    checkpoint_every: Count = 100_000
    """Interactions between checkpoints (PPO checkpoints at the end of the rollout reaching it)."""
    keep_agents: StrictBool = False
    """At each checkpoint also write the actor as an agent file ``DIR/agents/step-N.safetensors`` and keep
    it (of the checkpoints only the last two are kept), to evaluate the run along the way
    (``asvdock progress DIR``, asvdock.evaluation.progress)."""
    max_episode_steps: Count | None = None
    """Episode length; None = the phase's (1200)."""
    current: Annotated[list[StrictFloat], Field(min_length=2, max_length=2)] | None = None
    """Constant current [speed m/s, direction rad] for every episode; None = the phase's."""
    harbour: StrictStr | None = None
    """Harbour name or file; None = the phase's."""
    harbours: StrictStr | None = None
    """A harbour set, the folder of ``asvdock harbour generate`` with its ``index.csv``: each episode in one of
    its harbours, drawn uniformly (``DockingSimulator(harbours=...)``), at the berth the phase's target names
    (``phase_overrides = {target = {berth = "any"}}`` draws one per episode); None: one harbour."""
    vessel: StrictStr | None = None
    """Vessel file (docs/model.md, "Vessel file"); None = the bundled vessel. Its ``[uncertainty]`` table draws
    each episode's plant."""
    model_error: Annotated[StrictFloat, Field(ge=0.0, le=MAX_MODEL_ERROR)] | None = None
    """Per-episode model error of the simulated vessel, a fraction f [-]: mass, damping and thruster force
    limits each scaled by its own U[1 - f, 1 + f] (``evaluate --model-error``), instead of the vessel file's
    ``[uncertainty]``; None: the vessel file's."""
    phase_overrides: dict[str, Any] = field(default_factory=dict)
    """Table merged over the phase's (e.g. {"reward": {"C_psi": 1.0}})."""
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    """SB3 constructor keywords overriding the preset's."""
    net_arch: dict[str, list[Count]] | None = None
    """Hidden layer sizes of the actor (``pi``) and the critic (``vf`` for PPO, ``qf`` for the others)."""
    activation: Activation | None = None
    """Hidden-layer activation (:data:`ACTIVATIONS`); None = the preset's."""
    normalize_reward: StrictBool | None = None
    init_from: StrictStr | None = None
    """Run directory whose final weights and normalisation start this run (curriculum transfer), or a
    PPO agent file or bundled agent name whose actor starts it (the critic starts fresh)."""
    imitate: Literal["classical", "shield"] | None = None
    """``"classical"``: start PPO from a clone of the classical controller; ``"shield"``: from the
    ``init_from`` agent distilled with its actions behind the contact shield (asvdock.rl.imitation)."""
    imitation: dict[str, Any] = field(default_factory=dict)
    """Settings of the cloning (:class:`asvdock.rl.imitation.ImitationSettings`)."""
    critic_warmup: Annotated[StrictInt, Field(ge=0)] = 0
    """PPO only: interactions at the start of training with the actor (mean and log-std) frozen, so
    that a critic that starts untrained (after cloning or a transfer to a new reward) learns first."""
    bounded_mean: StrictBool = False
    """PPO only: the Gaussian's mean is tanh of the network's output (:class:`BoundedMeanPolicy`), so
    it stays inside the action range, where exploration noise changes the applied action."""
    saturation_penalty: NonNegative = 0.0
    """PPO (not with ``squashed_gaussian``): weight w of a loss ``w * mean(sum(relu(|z| - b)^2))`` on the
    network's output z, the Gaussian's mean (b = 1, the action clip) or, with ``bounded_mean``, the
    output before the mean's tanh (b = 2). Beyond the clip noise never changes the applied action,
    and where |z| is large tanh'(z) (0.004 at |z| = 3.4) scales the policy gradient on the mean down:
    either way the mean cannot leave the end of the range where it sits (:class:`SaturationPenalty`);
    0: none."""
    tanh_gradient_floor: Share = 0.0
    """PPO with ``bounded_mean`` only: in training, the mean's tanh passes back at least this share of
    the gradient, ``max(tanh'(z), floor)`` (:class:`FlooredTanh`); the actions are unchanged. Where the
    output z sits deep in the tanh's saturation, tanh'(z) (0.004 at |z| = 3.4) would scale the policy
    gradient on the mean down by as much; 0: none."""
    squashed_gaussian: StrictBool = False
    """PPO only: actions are tanh of a Gaussian sample, with the tanh's Jacobian in the log-likelihood
    (:class:`SquashedGaussianPolicy`, SAC's distribution), instead of a Gaussian clipped to the range."""
    new_input_statistics: Literal["starts", "raw"] = "starts"
    """With init_from an agent file or name: where the observation statistics of the inputs the agent
    lacks come from. ``"starts"``: the observations at ``START_SAMPLES`` starts of the phase; ``"raw"``:
    none, mean 0 and variance 1 (the raw values), for inputs of order one by design that starts hardly
    vary, such as the wall inputs, 0 in open water (asvdock.rl.transfer.transfer_from_agent)."""
    freeze_obs_statistics: StrictBool = False
    """With init_from only: keep the observation normalisation statistics the run starts with (the
    source's, by name) instead of updating them with its own data, so that the transferred actor keeps
    seeing its inputs as its source did."""
    exploration_std: Annotated[StrictFloat, Field(gt=0.0, le=2.0)] | None = None
    """PPO with init_from only: set the transferred policy's action standard deviation (in units of the
    [-1, 1] action range) to this value, for every action, before training; None keeps the source's."""
    torch_threads: Count = 1
    """torch intra-op threads. The networks are small: on a shared machine more threads slow training
    down (2.6x with two runs on two cores; a lone run on an idle machine gains 1.4x from two; docs/performance.md)."""

    def validate(self) -> None:
        """Check every field against the schema (types and bounds), then the rules that tie fields together,
        the phase and the SB3 hyperparameter names, so that a config error is found before a run directory
        is written; a :class:`ConfigError` names the field. Hyperparameters that SB3 types as ints may be
        written as whole floats (``buffer_size = 1e6``); they become ints."""
        checked = validated(TrainConfig, {item.name: getattr(self, item.name) for item in fields(self)}, "")
        for item in fields(self):
            setattr(self, item.name, getattr(checked, item.name))
        if self.net_arch is not None:
            wanted = {"pi", "vf" if self.algo == "ppo" else "qf"}  # PPO may leave one out (no hidden layers)
            keys = set(self.net_arch)
            if not (keys <= wanted if self.algo == "ppo" else keys == wanted):
                raise ConfigError(
                    f"net_arch: hidden layer sizes for {' and '.join(sorted(wanted))}, got {self.net_arch}"
                )
        check_hyperparameters(self.algo, self.hyperparameters)
        config_phase(self)  # an unknown phase, harbour or override fails here
        if self.harbours is not None:
            if self.harbour is not None:
                raise ConfigError("harbours: a set of harbours instead of one; give harbour or harbours, not both")
            config_harbours(self)
        self._check_options()

    def _check_options(self) -> None:
        """The rules between fields: which options need which algorithm or source."""
        if self.critic_warmup and self.algo != "ppo":
            raise ConfigError(f"critic_warmup: PPO interactions (algo = 'ppo'), got {self.critic_warmup}")
        if self.new_input_statistics != "starts" and not self.init_from:
            raise ConfigError("new_input_statistics: sets the statistics of inputs an init_from agent lacks")
        if self.freeze_obs_statistics and not self.init_from:
            raise ConfigError("freeze_obs_statistics: keeps the statistics of an init_from source; this run has none")
        if self.bounded_mean and self.algo != "ppo":
            raise ConfigError("bounded_mean: a PPO option (the other algorithms' actors end in tanh already)")
        if self.saturation_penalty and (self.algo != "ppo" or self.squashed_gaussian):
            raise ConfigError(
                f"saturation_penalty: a PPO weight (not squashed_gaussian), got {self.saturation_penalty}"
            )
        if self.tanh_gradient_floor and not self.bounded_mean:
            raise ConfigError(f"tanh_gradient_floor: a share with bounded_mean, got {self.tanh_gradient_floor}")
        if self.squashed_gaussian and (self.algo != "ppo" or self.bounded_mean):
            raise ConfigError("squashed_gaussian: a PPO option, and one of it and bounded_mean at most")
        if self.exploration_std is not None and (self.algo != "ppo" or not self.init_from):
            raise ConfigError(f"exploration_std: a value for a PPO run with init_from, got {self.exploration_std}")
        if self.imitate is None:
            if self.imitation:
                raise ConfigError("imitation: settings given but imitate is not set")
            return
        if self.imitate == "classical" and (self.algo != "ppo" or self.init_from):
            raise ConfigError("imitate: clones the controller into a fresh PPO run (algo = 'ppo', no init_from)")
        if self.imitate == "shield" and (self.algo != "ppo" or not self.init_from):
            raise ConfigError("imitate = 'shield': distils the init_from agent (algo = 'ppo' and init_from)")
        imitation = ImitationSettings.from_table(self.imitation)
        if imitation.before_tanh and not (self.imitate == "shield" and self.bounded_mean):
            raise ConfigError("imitation.before_tanh: distils the shield into a bounded_mean agent")
        linear_mean = not (self.bounded_mean or self.squashed_gaussian)
        if imitation.hold_kept and not (self.imitate == "shield" and linear_mean):
            raise ConfigError("imitation.hold_kept: distils the shield into an agent with a linear mean")


def load_train_config(path: str | Path, **overrides: Any) -> TrainConfig:
    """Read a training config TOML (top-level keys are :class:`TrainConfig` fields); ``overrides`` win.

    A relative path (:data:`PATH_FIELDS`) is found beside the config file where it is there, else read from
    the working directory. Unknown keys are refused here, with the closest field (or SB3 hyperparameter)
    suggested, and each value is checked against its field's type and bounds, the error naming the file;
    the rules between fields, the phase and the hyperparameters are checked by :meth:`TrainConfig.validate`."""
    table = read_toml(path)
    known = {f.name for f in fields(TrainConfig)}
    unknown = sorted(set(table) - known)
    if unknown:
        algo = table.get("algo") if table.get("algo") in ALGORITHMS else TrainConfig.algo
        hints = [hint for name in unknown if (hint := _unknown_field_hint(name, known, algo))]
        if len(hints) < len(unknown):
            hints.append(f"known: {', '.join(sorted(known))}")
        raise ConfigError(f"{path}: unknown field(s) {unknown}; {'; '.join(hints)}")
    for key in PATH_FIELDS:
        if isinstance(table.get(key), str):
            table[key] = beside(table[key], Path(path).parent)
    table.update({k: v for k, v in overrides.items() if v is not None})
    return validated(TrainConfig, table, str(path))


def _unknown_field_hint(name: str, known: set[str], algo: str) -> str | None:
    """The closest field, or SB3 hyperparameter of ``algo``, to an unknown top-level key."""
    close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.75)
    if close:
        return f"'{name}': did you mean '{close[0]}'?"
    close = difflib.get_close_matches(name, sorted(algorithm_parameters(algo)), n=1, cutoff=0.75)
    if close:
        return f"'{name}': did you mean '{close[0]}' in the [hyperparameters] table ({algo} hyperparameter)?"
    return None


# --------------------------------------------------------------------------- type checks
RESERVED_HYPERPARAMETERS = {
    "policy": "follows algo and the policy fields (bounded_mean, squashed_gaussian)",
    "env": "the environment is the phase's",
    "policy_kwargs": "set net_arch and activation instead",
    "seed": "set the config's seed field instead",
    "device": "training runs on the CPU",
    "verbose": "set by asvdock",
    "tensorboard_log": "the run directory's tb/ folder",
    "action_noise": "the preset's action_noise",
    "_init_setup_model": "internal to Stable-Baselines3",
}
"""SB3 constructor keywords that asvdock sets itself: a config's ``hyperparameters`` may not."""

_SB3_CLASSES = {
    "ppo": ("ppo/ppo.py", "PPO"),
    "ddpg": ("ddpg/ddpg.py", "DDPG"),
    "td3": ("td3/td3.py", "TD3"),
    "sac": ("sac/sac.py", "SAC"),
}
"""Each algorithm's SB3 source file (inside the package) and class."""


@cache
def algorithm_parameters(algo: str) -> dict[str, ast.expr | None]:
    """The keyword parameters of the SB3 algorithm class's constructor (``PPO.__init__`` ...) with their
    annotations as expressions, read from Stable-Baselines3's source so that checking a config loads
    no torch; where the source cannot be read, from ``inspect.signature`` of the imported class
    (names only)."""
    file, name = _SB3_CLASSES[algo]
    try:
        spec = importlib.util.find_spec("stable_baselines3")
        source = Path(spec.submodule_search_locations[0], file).read_text()  # type: ignore[union-attr,index]
        classes = [node for node in ast.parse(source).body if isinstance(node, ast.ClassDef) and node.name == name]
        init = next(node for node in classes[0].body if isinstance(node, ast.FunctionDef) and node.name == "__init__")
        arguments = [*init.args.posonlyargs, *init.args.args, *init.args.kwonlyargs]
        parameters = {argument.arg: argument.annotation for argument in arguments}
    except (AttributeError, IndexError, OSError, StopIteration, SyntaxError, TypeError):
        import inspect

        import stable_baselines3

        signature = inspect.signature(getattr(stable_baselines3, name).__init__)
        parameters = dict.fromkeys(signature.parameters)
    for positional in ("self", "policy", "env"):
        parameters.pop(positional, None)
    return parameters


def check_hyperparameters(algo: str, hyperparameters: dict[str, Any]) -> None:
    """Refuse a ``hyperparameters`` key that is not a keyword of the SB3 class's constructor (with the
    closest name suggested), one asvdock sets itself, or a value of the wrong type."""
    parameters = algorithm_parameters(algo)
    for name, value in list(hyperparameters.items()):
        where = f"hyperparameters.{name}"
        if name in RESERVED_HYPERPARAMETERS:
            raise ConfigError(f"{where}: set by asvdock, not by a config ({RESERVED_HYPERPARAMETERS[name]})")
        if name not in parameters:
            candidates = sorted(set(parameters) - set(RESERVED_HYPERPARAMETERS))
            close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.6)
            hint = f"did you mean '{close[0]}'?" if close else f"it takes {', '.join(candidates)}"
            raise ConfigError(f"{where}: not a parameter of Stable-Baselines3's {_SB3_CLASSES[algo][1]}; {hint}")
        if parameters[name] is not None:
            hyperparameters[name] = _checked(value, parameters[name], where)


def _checked(value: Any, annotation: ast.expr, where: str) -> Any:
    """``value`` if it fits the annotation (a whole float made an int where an int is wanted), else a
    :class:`ConfigError` naming ``where``; an annotation a config file cannot be judged against
    (SB3's own classes) lets any value pass."""
    if _fits(value, annotation) is not False:
        return value
    if isinstance(value, float) and value.is_integer() and _fits(int(value), annotation):
        return int(value)
    raise ConfigError(f"{where}: expected {_describe(annotation)}, got {value!r}")


def _describe(annotation: ast.expr) -> str:
    """The annotation in words, without what a config file cannot hold (None, functions)."""
    words = {"int": "an integer", "float": "a number", "bool": "true or false", "str": "a string"}
    alternatives = []
    stack = [annotation]
    while stack:
        node = stack.pop(0)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitOr):
            stack[:0] = [node.left, node.right]
        elif isinstance(node, ast.Subscript) and _type_name(node.value) in ("Optional", "Union"):
            stack[:0] = list(node.slice.elts) if isinstance(node.slice, ast.Tuple) else [node.slice]
        elif not (isinstance(node, ast.Constant) and node.value is None) and _type_name(node) not in (
            "Callable",
            "Schedule",
        ):
            alternatives.append(words.get(ast.unparse(node), ast.unparse(node)))
    return " or ".join(alternatives) or ast.unparse(annotation)


def _fits(value: Any, node: ast.expr) -> bool | None:
    """Whether a TOML value fits a type annotation: True, False, or None where it cannot be judged."""
    if isinstance(node, ast.Constant):
        if node.value is None:
            return value is None
        if isinstance(node.value, str):  # a forward reference
            return _fits(value, ast.parse(node.value, mode="eval").body)
        return None
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitOr):
        return _any(_fits(value, node.left), _fits(value, node.right))
    if isinstance(node, ast.Subscript):
        base = _type_name(node.value)
        arguments = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        if base == "Optional":
            return _any(value is None, _fits(value, arguments[0]))
        if base == "Union":
            return _any(*(_fits(value, argument) for argument in arguments))
        if base in ("list", "List", "Sequence"):
            if not isinstance(value, list):
                return False
            return _all([_fits(item, arguments[0]) for item in value])
        if base in ("tuple", "Tuple"):
            return isinstance(value, list)
        if base in ("dict", "Dict", "Mapping"):
            if not isinstance(value, dict):
                return False
            return _all([_fits(item, arguments[-1]) for item in value.values()]) if len(arguments) == 2 else True
        return None
    base = _type_name(node)
    if base == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if base == "float":
        return isinstance(value, int | float) and not isinstance(value, bool)
    if base == "bool":
        return isinstance(value, bool)
    if base == "str":
        return isinstance(value, str)
    if base in ("Any", "object"):
        return True
    if base in ("Callable", "Schedule"):
        return False  # a config file holds no functions
    return None


def _type_name(node: ast.expr) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return ""


def _any(*results: bool | None) -> bool | None:
    return True if True in results else (None if None in results else False)


def _all(results: list[bool | None]) -> bool | None:
    return False if False in results else (None if None in results else True)


def resolved_settings(config: TrainConfig) -> dict[str, Any]:
    """The preset's settings for the algorithm with the config's overrides applied."""
    settings = preset(config.preset, config.algo)
    settings["kwargs"].update(config.hyperparameters)
    for name in ("n_envs", "net_arch", "activation", "normalize_reward"):
        if getattr(config, name) is not None:
            settings[name] = getattr(config, name)
    return settings


def config_harbours(config: TrainConfig) -> list[Path] | None:
    """The harbour files of the config's harbour set (:attr:`TrainConfig.harbours`), None without one."""
    if config.harbours is None:
        return None
    folder = Path(config.harbours)
    return [folder / row["file"] for row in read_harbour_set(folder)]


def config_phase(config: TrainConfig) -> Phase:
    """The phase of a config, with its harbour and overrides."""
    return load_phase(config.phase, harbour=config.harbour, overrides=config.phase_overrides or None)


@with_config(ConfigDict(extra="forbid", allow_inf_nan=False))
@dataclass(frozen=True)
class ImitationSettings:
    """The ``[imitation]`` table of a training config."""

    rounds: Annotated[StrictInt, Field(ge=0)] = 4
    """DAgger rounds after the controller's own round."""
    vessels: Count = 128
    """Vessels (episodes) per round."""
    episode_steps: Count | None = None
    """Steps per episode; None = the phase's episode length."""
    epochs: Count = 10
    """Passes over the aggregated data after each round."""
    batch_size: Count = 4096
    learning_rate: PositiveNumber = 1e-3
    log_std: StrictFloat = -1.5
    """The PPO policy's log standard deviation after cloning the controller (exploration of the fine-tuning)."""
    override_weight: PositiveNumber = 1.0
    """``imitate = "shield"``: weight in the fit of the pairs whose label the shield changed (the others: 1)."""
    before_tanh: StrictBool = False
    """``imitate = "shield"`` with ``bounded_mean``: fit the network's output before the mean's tanh
    (:func:`tanh_targets`) instead of the mean, through which a pair at a saturated thrust (tanh'
    0.004-0.0001 at LP5's) weighs almost nothing in the fit beside the unsaturated ones."""
    hold_kept: StrictBool = False
    """``imitate = "shield"`` with SB3's linear mean: fit the pairs the shield kept to the agent's own
    mean, unclipped, instead of the applied action in [-1, 1], so that a thrust the agent holds beyond
    the clip is not pulled inside it (``before_tanh`` does the same for a bounded mean)."""

    @classmethod
    def from_table(cls, table: dict[str, Any]) -> ImitationSettings:
        """The settings of a config's ``[imitation]`` table, checked against their types and bounds."""
        return validated(cls, table, "", at=("imitation",))
