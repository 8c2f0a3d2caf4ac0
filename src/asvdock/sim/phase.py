"""Learning phases as declarative configs (docs/model.md sections 4-7).

A phase is a TOML file naming its state vector, action set, reward terms with
weights, target, start-state distribution and episode length. The nine
thesis phases are bundled in ``asvdock/data/phases``; a user's own file may
``extends = "LP4"`` (or a path) and override only what differs::

    extends = "LP4"
    name = "LP4-soft"
    [reward]
    C_psi = 1.0
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field, replace
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import numpy as np

from asvdock.model.disturbances import Disturbances, disturbances_from
from asvdock.model.geometry import wrap_angle
from asvdock.model.harbour import Harbour, load_harbour
from asvdock.model.vessel import ACTION_NAMES
from asvdock.sim.observations import expand, state_vector_of
from asvdock.sim.rewards import RewardConfig, inputs_read, reward_config
from asvdock.util.config import (
    ConfigError,
    as_array,
    as_bool,
    as_float,
    as_int,
    as_range,
    data_path,
    deep_merge,
    read_toml,
    refuse_unknown_keys,
    require,
)

BUNDLED_PHASES = ("LP1-a", "LP1-eta", "LP2-a", "LP2-eta", "LP3", "LP4", "LP4-penalty", "LP4-extended", "LP5")
"""The thesis's phases, unchanged."""
VARIANT_PHASES = (
    "LP1-a-precise",
    "LP1-eta-precise",
    "LP2-a-precise",
    "LP2-eta-precise",
    "LP3-precise",
    "LP3-near-field",
    "LP4-precise",
    "LP4-near-field",
    "LP4-brake",
    "LP4-penalty-precise",
    "LP4-extended-precise",
    "LP5-precise",
    "LP5-near-field",
    "LP5-brake",
)
"""Bundled variants that are not in the thesis, those the shipped agents were trained on and their bases
(each file says what it changes and why); the variants of other experiments are experiments/training-studies/phases/."""
KNOWN_PHASES = BUNDLED_PHASES + VARIANT_PHASES


FRAMES = ("ned", "berth")
"""Frames of the start offsets ``x``, ``y``: north and east, or along and across the berth heading."""
HEADING_REFERENCES = ("ned", "berth", "entrance")
"""What a sea start's heading range is measured from: north, the berth heading, the harbour's entrance."""
ANY_BERTH = "any"
"""``[target] berth = "any"``: each episode's berth drawn uniformly from the harbour's berths."""


@dataclass(frozen=True)
class StartConfig:
    """Start-state distribution (spec section 7, table 3.5); offsets are from the target, so that a phase
    file fits any harbour."""

    x: tuple[float, float]
    """Offset of x from the target [m]: north, or along the berth heading with ``offset_frame = "berth"``."""
    y: tuple[float, float]
    """Offset of y from the target [m]: east, or across the berth heading (to starboard) with ``"berth"``."""
    psi: tuple[float, float]
    """Offset of psi from psi_d [rad]."""
    surge: tuple[float, float]
    """|u| [m/s]; its sign points the vessel towards its target."""
    target_heading_offsets: tuple[float, ...] = (0.0,)
    """psi_d is drawn uniformly from psi_target + these [rad] (quay on port or starboard)."""
    sea_surge: tuple[float, float] | None = None
    """If set, starts outside the speed zone get forward surge in this range [m/s] (LP5)."""
    sea_heading: tuple[float, float] | None = None
    """Heading range [rad] of sea starts (LP5), from ``sea_heading_reference``."""
    sea_heading_reference: str = "ned"
    """What ``sea_heading`` is measured from (:data:`HEADING_REFERENCES`): north (absolute headings), the
    berth heading of the episode's berth, or the harbour's ``[entrance] heading``."""
    offset_frame: str = "ned"
    """Frame of the ``x``, ``y`` offsets (:data:`FRAMES`): north and east, or along and across the heading
    of the episode's berth (not the target heading, which may be turned by ``target_heading_offsets``)."""
    admissible_braking: bool = False
    """Keep a sea start only if full astern stops it without contact or speeding (spec 7)."""
    admissible_margin: float = 0.0
    """[m/s] With ``admissible_braking``: full astern must keep the surge this far under the speed limit
    in the zone (variants; the spec's rule, 0, admits starts that only full astern from the first
    second keeps, by a few centimetres per second, under the limit)."""
    recoverable: bool = False
    """Keep a start only if the contact shield's backup manoeuvre from it stops the vessel without contact
    or speeding (:meth:`asvdock.safety.shield.ContactShield.recoverable`; variants: the thesis's distribution
    puts a few ships so close to a wall for their speed that no stop keeps them off it)."""
    current_speed: tuple[float, float] = (0.0, 0.0)
    """Per-episode current speed range [m/s] (variants; the thesis phases have none)."""
    current_direction: tuple[float, float] = (0.0, 0.0)
    """Per-episode current direction range [rad] (direction the water moves towards)."""
    near_fraction: float = 0.0
    """Share of draws placed close to the target instead (variants: practice of the last metres); the
    share of starts is larger where far draws are often redrawn (in contact)."""
    near_offset: tuple[float, float] = (-10.0, 10.0)
    """Offset range of x and y from the target [m] of those close starts."""
    harbour_keep: float = 1.0
    """With sea starts: the share of starts inside the speed zone kept, the rest redrawn (variants: more
    practice arriving from sea while the sea starts keep their distribution)."""
    open_keep: float = 1.0
    """The share kept of the starts whose safety hull is farther than ``open_clearance`` from the docking
    area's edges, the rest redrawn (variants: more practice beside the walls)."""
    open_clearance: float = 30.0
    """[m] Clearance beyond which a start counts as in open water for ``open_keep``."""
    replay_file: str | None = None
    """CSV of start states to practise again (variants; a path from the working directory): the
    ``metrics.csv`` of ``asvdock evaluate``, or the file its ``--failed-starts`` writes; where it has a
    ``success`` column only the failed rows count."""
    replay_states: tuple[tuple[float, ...], ...] = ()
    """The [x, y, psi, u, v, r] rows read from ``replay_file``."""
    replay_currents: tuple[tuple[float, float], ...] = ()
    """With ``replay_current = true``: the recorded current (speed [m/s], direction [rad]) of each row of
    ``replay_states``, which a replayed start then keeps; empty: its current is drawn as usual."""
    replay_targets: tuple[tuple[float, float, float], ...] = ()
    """With ``replay_target = true``: the recorded target pose (x, y [m], psi [rad]) of each row of
    ``replay_states``, which a replayed start then keeps (in a phase with several berth headings, so that
    a replayed start heads for the berth it failed); empty: its target is drawn as usual."""
    replay_fraction: float = 0.0
    """Share of draws that replay one of ``replay_states`` (its target drawn as usual unless
    ``replay_target``); as with
    ``near_fraction``, the share of starts is larger where other draws are often redrawn."""
    replay_jitter: tuple[float, float] = (5.0, 0.1)
    """Half-widths of the uniform offsets added to a replayed x and y [m] and psi [rad]."""


@dataclass(frozen=True)
class TargetConfig:
    """The target of a phase (spec section 7): a berth of the harbour, optionally offset in the berth's
    frame, or an absolute pose. Relative to a berth, one phase file fits any harbour."""

    berth: int | str | None = 0
    """The berth by index or name, :data:`ANY_BERTH` (drawn per episode), or None with :attr:`pose`."""
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """(along, across [m], heading [rad]) from the berth pose in its frame: ``p_d = p_b + R(psi_b) (along,
    across)``, ``psi_d = wrap(psi_b + heading)``."""
    pose: tuple[float, float, float] | None = None
    """An absolute target (x, y, psi) [m, m, rad] instead of a berth (a ``pose`` key wins over ``berth``)."""

    def berth_choices(self, harbour: Harbour) -> np.ndarray:
        """The indices of the berths an episode in ``harbour`` may head for (one unless ``any``)."""
        if self.berth == ANY_BERTH:
            return np.arange(len(harbour.berths))
        return np.array([0 if self.berth is None else harbour.berth_index(self.berth)])

    def pose_in(self, harbour: Harbour, berth: int | None = None) -> np.ndarray:
        """The target pose (3,) in ``harbour`` at berth index ``berth`` (default: the first choice)."""
        if self.pose is not None:
            return np.array(self.pose, dtype=float)
        base = harbour.berths[self.berth_choices(harbour)[0] if berth is None else berth].pose
        if self.offset == (0.0, 0.0, 0.0):
            return base.copy()
        along, across, heading = self.offset
        c, s = np.cos(base[2]), np.sin(base[2])
        return np.array(
            [base[0] + (c * along - s * across), base[1] + (s * along + c * across), wrap_angle(base[2] + heading)]
        )


@dataclass(frozen=True)
class Phase:
    """One learning phase: what the agent sees, does and is paid for, and where it starts."""

    name: str
    description: str
    observations: tuple[str, ...]
    """The agent's inputs by feature name (:data:`asvdock.sim.observations.FEATURES`), in order."""
    actions: tuple[str, ...]
    """Names of the controlled physical actions, a subset of ``f1, f2, f3, a1, a2`` in that order."""
    reward: RewardConfig
    start: StartConfig
    harbour: Harbour
    target: TargetConfig
    """Where the episodes head for (a berth of the harbour, or a pose)."""
    position_only: bool = False
    """True if only the position is the objective (LP3)."""
    episode_steps: int = 1200
    """Default episode length [steps of h seconds]."""
    shielded: bool = False
    """True if every action passes the contact shield (asvdock.safety.shield) before it is applied, as
    ``asvdock evaluate --shield`` does (variants: training behind the shield)."""
    fender_speed: float = 0.0
    """[m/s] Above 0, the quay has fenders (variants; the thesis ends an episode at every contact): a
    contact of the safety hull with the quay, the docking-area edge beside the berths, is a fender touch,
    not a crash (``l`` stays 0, the episode goes on), while every safety-hull vertex beyond the quay moves
    towards it at no more than this speed and the hull itself (the safety hull less its margin) stays
    clear of every edge (:meth:`asvdock.sim.simulator.Scene.fender_touch`). 0: off."""
    disturbances: Disturbances | None = None
    """The ``[disturbances]`` table (variants): wind with gusts, wave drift, a varying current
    (:class:`asvdock.model.disturbances.Disturbances`); None: none, as in the thesis phases."""
    source: str = field(default="", compare=False)
    """Where the phase was read from."""

    @property
    def target_pose(self) -> np.ndarray:
        """(3,): target (x, y, psi) [m, m, rad] in the phase's harbour, at its first berth choice, before
        the heading offset is drawn."""
        return self.target.pose_in(self.harbour)

    @property
    def observation_names(self) -> tuple[str, ...]:
        """The agent's inputs by feature name (the same as :attr:`observations`)."""
        return self.observations

    @property
    def state_vector(self) -> str:
        """The thesis state vector the inputs start with, e.g. ``SV1`` or ``SV1 + 2`` (docs and tables)."""
        return state_vector_of(self.observations)

    def column(self, feature: str) -> int | None:
        """Column of ``feature`` in the observations, None if the phase does not observe it."""
        return self.observations.index(feature) if feature in self.observations else None

    @property
    def near_field_column(self) -> int | None:
        """Column of x_near in the observations (y_near follows), None without the near-field inputs."""
        return self.column("x_near")

    @property
    def action_indices(self) -> np.ndarray:
        """Columns of the 5 physical actions that the policy controls."""
        return np.array([ACTION_NAMES.index(name) for name in self.actions])

    @property
    def needs_overlap(self) -> bool:
        """True if f_a must be computed: an input observes it or a reward term reads it."""
        return "f_a" in self.observations or "f_a_dot" in self.observations or "f_a" in inputs_read(self.reward.terms)

    @property
    def needs_zone_gap(self) -> bool:
        """True if the distance outside the harbour must be computed: observed or read by a reward term."""
        return "zone_gap" in self.observations or "zone_gap" in inputs_read(self.reward.terms)


def observing(phase: Phase, observation_names: tuple[str, ...] | None) -> Phase:
    """``phase`` observing ``observation_names`` where they are its own inputs followed by more (an agent of a
    near-field, zone, ... variant judged on the phase it varies: the same starts, dynamics and success);
    else ``phase`` itself (an agent that does not fit it is refused where it is checked)."""
    if observation_names is None:
        return phase
    names = tuple(observation_names)
    if names == phase.observations or names[: len(phase.observations)] != phase.observations:
        return phase
    return replace(phase, observations=expand(names, f"{phase.name}: observations"))


def load_phase(
    name_or_path: str | Path,
    harbour: str | Path | Harbour | None = None,
    overrides: dict[str, Any] | None = None,
) -> Phase:
    """Load a bundled phase by name (``"LP4"``) or a phase file.

    ``harbour`` overrides the phase's harbour; ``overrides`` is a table merged over
    the phase's own (e.g. ``{"reward": {"C_psi": 1.0}}``), as a training config does.
    """
    path = _phase_path(name_or_path)
    table = phase_table(path)
    if overrides:
        table = deep_merge(table, overrides)
    return phase_from_table(table, str(path), harbour)


def phase_table(name_or_path: str | Path) -> dict[str, Any]:
    """The raw phase table of a bundled phase or file, with its ``extends`` chain merged in."""
    return _resolved_table(_phase_path(name_or_path), seen=())


def bundled_phase_name(spelling: str) -> str | None:
    """The bundled phase that ``spelling`` names: its name (``LP1-eta``), in any case, or its Gymnasium id's
    spelling (``LP1eta``, ``asvdock/LP1eta-v0``); None if none."""
    key = spelling.removeprefix("asvdock/").removesuffix("-v0").replace("-", "").lower()
    return next((name for name in KNOWN_PHASES if name.replace("-", "").lower() == key), None)


def _phase_path(name_or_path: str | Path) -> Path:
    if isinstance(name_or_path, str) and (name := bundled_phase_name(name_or_path)) is not None:
        return data_path("phases", f"{name}.toml")
    path = Path(name_or_path)
    if not path.exists() and isinstance(name_or_path, str) and not name_or_path.endswith(".toml"):
        close = get_close_matches(name_or_path, KNOWN_PHASES, n=1, cutoff=0.5)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise ConfigError(f"unknown phase '{name_or_path}': {hint}use a bundled phase name or a .toml file")
    return path


def _resolved_table(path: Path, seen: tuple[Path, ...]) -> dict[str, Any]:
    """The phase table with its ``extends`` chain merged in (base first)."""
    if path.resolve() in seen:
        raise ConfigError(f"{path}: 'extends' forms a cycle")
    table = read_toml(path)
    base = table.pop("extends", None)
    if base is None:
        return table
    base_path = _phase_path(base) if bundled_phase_name(base) else (path.parent / base)
    return deep_merge(_resolved_table(base_path, (*seen, path.resolve())), table)


PHASE_KEYS = (
    "name",
    "description",
    "observations",
    "actions",
    "reward",
    "start",
    "harbour",
    "target",
    "episode_steps",
    "shielded",
    "fender_speed",
    "disturbances",
)
"""The keys of a phase file (besides ``extends``)."""
START_KEYS = (
    "x",
    "y",
    "psi",
    "surge",
    "target_heading_offsets",
    "sea_surge",
    "sea_heading",
    "sea_heading_reference",
    "offset_frame",
    "current_speed",
    "current_direction",
    "admissible_braking",
    "admissible_margin",
    "recoverable",
    "near_fraction",
    "near_offset",
    "harbour_keep",
    "open_keep",
    "open_clearance",
    "replay_file",
    "replay_fraction",
    "replay_jitter",
    "replay_current",
    "replay_target",
)
"""The keys of a phase file's ``[start]`` table."""


def phase_from_table(table: dict[str, Any], where: str, harbour: str | Path | Harbour | None = None) -> Phase:
    """Build a validated :class:`Phase` from a (merged) TOML table; an unknown key is refused with the closest
    known one (a misspelt key would otherwise be silently ignored)."""
    refuse_unknown_keys(table, PHASE_KEYS, where)
    observations = _observations(table, where)
    actions = tuple(require(table, "actions", where))
    if (
        not actions
        or any(a not in ACTION_NAMES for a in actions)
        or list(actions) != sorted(actions, key=ACTION_NAMES.index)
    ):
        raise ConfigError(
            f"{where}: actions: expected a subset of {list(ACTION_NAMES)} in that order, got {list(actions)}"
        )
    if not isinstance(harbour, Harbour):
        harbour = load_harbour(harbour if harbour is not None else table.get("harbour"))
    target = require(table, "target", where)
    steps = as_int(table.get("episode_steps", 1200), f"{where}: episode_steps", 1)
    return Phase(
        name=str(require(table, "name", where)),
        description=str(table.get("description", "")),
        observations=observations,
        actions=actions,
        reward=_reward(require(table, "reward", where), f"{where}: reward"),
        start=_start(require(table, "start", where), f"{where}: start"),
        harbour=harbour,
        target=_target(target, harbour, f"{where}: target"),
        position_only=as_bool(target.get("position_only", False), f"{where}: target.position_only"),
        episode_steps=steps,
        shielded=as_bool(table.get("shielded", False), f"{where}: shielded"),
        fender_speed=as_float(table.get("fender_speed", 0.0), f"{where}: fender_speed", 0.0),
        disturbances=_disturbances(table.get("disturbances"), f"{where}: disturbances"),
        source=where,
    )


def _disturbances(table: Any, where: str) -> Disturbances | None:
    """The ``[disturbances]`` table: keys :data:`asvdock.model.disturbances.DISTURBANCE_KEYS` (m/s, s, m,
    rad); None where absent or all off."""
    try:
        disturbances = disturbances_from(table)
    except ValueError as error:
        raise ConfigError(f"{where}: {str(error).removeprefix('disturbances: ')}") from None
    return disturbances if disturbances is not None and disturbances.active else None


def _target(table: dict[str, Any], harbour: Harbour, where: str) -> TargetConfig:
    """The ``[target]`` table: ``berth`` (index, name or ``"any"``) with an optional ``offset`` in the
    berth's frame, or an absolute ``pose``; the berth checked against ``harbour``."""
    refuse_unknown_keys(table, ("berth", "offset", "pose", "position_only"), where)
    if "pose" in table:  # wins over a berth, so that a phase extending a berth-relative one can give a pose
        return TargetConfig(berth=None, pose=tuple(float(v) for v in as_array(table["pose"], f"{where}.pose", (3,))))
    berth = require(table, "berth", where)
    if isinstance(berth, bool) or not isinstance(berth, int | str):
        raise ConfigError(f"{where}.berth: a berth index, a berth name or '{ANY_BERTH}', got {berth!r}")
    if berth != ANY_BERTH:
        try:
            harbour.berth_index(berth)
        except ValueError as error:
            raise ConfigError(f"{where}.berth: {error}") from None
    offset = as_array(table.get("offset", [0.0, 0.0, 0.0]), f"{where}.offset", (3,))
    return TargetConfig(berth=berth, offset=tuple(float(v) for v in offset))


def _observations(table: dict[str, Any], where: str) -> tuple[str, ...]:
    """The phase's inputs: ``observations``, a list of feature and state-vector names (``["SV1", "x_near"]``)."""
    names = require(table, "observations", where)
    if isinstance(names, str):
        names = [names]
    if not isinstance(names, list):
        raise ConfigError(f"{where}: observations: a list of feature names, got {names!r}")
    return expand(names, f"{where}: observations")


def _reward(table: dict[str, Any], where: str) -> RewardConfig:
    """The ``[reward]`` table: ``terms``, names of :data:`asvdock.sim.rewards.REWARD_TERMS`, and their weights."""
    return reward_config(table, where)


def _share(table: dict[str, Any], key: str, where: str) -> float:
    """A share of starts kept: in (0, 1], default 1."""
    keep = as_float(table.get(key, 1.0), f"{where}.{key}", 0.0, 1.0)
    if keep == 0.0:
        raise ConfigError(f"{where}.{key}: a share in (0, 1], got 0")
    return keep


def _harbour_keep(table: dict[str, Any], where: str, has_sea_starts: bool) -> float:
    keep = _share(table, "harbour_keep", where)
    if keep < 1.0 and not has_sea_starts:
        raise ConfigError(f"{where}.harbour_keep: a share in (0, 1] of a phase with sea starts, got {keep}")
    return keep


def _admissible_margin(table: dict[str, Any], where: str) -> float:
    margin = as_float(table.get("admissible_margin", 0.0), f"{where}.admissible_margin", 0.0)
    if margin > 0 and not table.get("admissible_braking", False):
        raise ConfigError(f"{where}.admissible_margin: a margin of admissible_braking, which is off")
    return margin


def _choice(table: dict[str, Any], key: str, choices: tuple[str, ...], where: str) -> str:
    """``table[key]``, one of ``choices`` (the first by default)."""
    value = table.get(key, choices[0])
    if value not in choices:
        close = get_close_matches(str(value), choices, n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise ConfigError(f"{where}.{key}: {hint}expected one of {', '.join(choices)}, got {value!r}")
    return value


def _start(table: dict[str, Any], where: str) -> StartConfig:
    refuse_unknown_keys(table, START_KEYS, where)
    optional = {}
    for key in ("sea_surge", "sea_heading", "current_speed", "current_direction", "near_offset"):
        if key in table:
            optional[key] = as_range(table[key], f"{where}.{key}")
    if ("sea_surge" in optional) != ("sea_heading" in optional):
        raise ConfigError(f"{where}: sea_surge and sea_heading must be given together")
    optional["sea_heading_reference"] = _choice(table, "sea_heading_reference", HEADING_REFERENCES, where)
    optional["offset_frame"] = _choice(table, "offset_frame", FRAMES, where)
    offsets = tuple(as_array(table.get("target_heading_offsets", [0.0]), f"{where}.target_heading_offsets", (None,)))
    if not offsets:
        raise ConfigError(f"{where}.target_heading_offsets: must not be empty")
    return StartConfig(
        x=as_range(require(table, "x", where), f"{where}.x"),
        y=as_range(require(table, "y", where), f"{where}.y"),
        psi=as_range(require(table, "psi", where), f"{where}.psi"),
        surge=as_range(require(table, "surge", where), f"{where}.surge"),
        target_heading_offsets=tuple(float(o) for o in offsets),
        admissible_braking=as_bool(table.get("admissible_braking", False), f"{where}.admissible_braking"),
        admissible_margin=_admissible_margin(table, where),
        recoverable=as_bool(table.get("recoverable", False), f"{where}.recoverable"),
        near_fraction=as_float(table.get("near_fraction", 0.0), f"{where}.near_fraction", 0.0, 1.0),
        harbour_keep=_harbour_keep(table, where, "sea_surge" in optional),
        open_keep=_share(table, "open_keep", where),
        open_clearance=as_float(table.get("open_clearance", 30.0), f"{where}.open_clearance", 0.0),
        **_replay(table, where),
        **optional,
    )


REPLAY_COLUMNS = ("start_x", "start_y", "start_psi", "start_u", "start_v", "start_r")
"""The columns of ``asvdock evaluate``'s metrics.csv that hold a start state."""
REPLAY_CURRENT_COLUMNS = ("current_speed_m_s", "current_direction_rad")
"""The columns of ``asvdock evaluate``'s metrics.csv that hold an episode's current."""
REPLAY_TARGET_COLUMNS = ("target_x", "target_y", "target_psi")
"""The columns of ``asvdock evaluate``'s metrics.csv that hold an episode's target pose."""


def _replay(table: dict[str, Any], where: str) -> dict[str, Any]:
    fraction = as_float(table.get("replay_fraction", 0.0), f"{where}.replay_fraction", 0.0, 1.0)
    if "replay_file" not in table:
        for key in ("replay_fraction", "replay_jitter", "replay_current", "replay_target"):
            if key in table:
                raise ConfigError(f"{where}.{key}: needs replay_file, the start states to replay")
        return {}
    path = str(table["replay_file"])
    jitter = as_array(table.get("replay_jitter", [5.0, 0.1]), f"{where}.replay_jitter", (2,))
    if np.any(jitter < 0):
        raise ConfigError(f"{where}.replay_jitter: two non-negative half-widths [m, rad], got {list(jitter)}")
    states = replay_states(path)
    keeps_current = as_bool(table.get("replay_current", False), f"{where}.replay_current")
    currents = replay_currents(path) if keeps_current else ()
    keeps_target = as_bool(table.get("replay_target", False), f"{where}.replay_target")
    targets = _failed_rows(path, REPLAY_TARGET_COLUMNS, "targets") if keeps_target else ()
    return {
        "replay_file": path,
        "replay_states": tuple(tuple(float(v) for v in row) for row in states),
        "replay_currents": tuple((float(speed), float(direction)) for speed, direction in currents),
        "replay_targets": tuple((float(x), float(y), float(psi)) for x, y, psi in targets),
        "replay_fraction": fraction,
        "replay_jitter": (float(jitter[0]), float(jitter[1])),
    }


def replay_states(path: str | Path) -> np.ndarray:
    """The start states ``(R, 6)`` [x, y, psi, u, v, r] of a CSV with :data:`REPLAY_COLUMNS`; where the CSV
    has a ``success`` column (an evaluation's metrics.csv), those of the failed episodes only."""
    return _failed_rows(path, REPLAY_COLUMNS, "start states")


def replay_currents(path: str | Path) -> np.ndarray:
    """The currents ``(R, 2)`` (speed [m/s], direction [rad]) of the rows that :func:`replay_states` reads."""
    currents = _failed_rows(path, REPLAY_CURRENT_COLUMNS, "currents")
    if np.any(currents[:, 0] < 0):
        raise ConfigError(f"replay_file {path}: current speeds must be non-negative")
    return currents


def _failed_rows(path: str | Path, columns: tuple[str, ...], what: str) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"replay_file: no file {path}")
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    missing = [name for name in columns if rows and name not in rows[0]]
    if missing:
        raise ConfigError(f"replay_file {path}: no column {', '.join(missing)}")
    rows = [row for row in rows if row.get("success", "False") == "False"]
    if not rows:
        raise ConfigError(f"replay_file {path}: no start states (failed episodes) to replay")
    try:
        values = np.array([[float(row[name]) for name in columns] for row in rows])
    except ValueError as error:
        raise ConfigError(f"replay_file {path}: {error}") from error
    if not np.all(np.isfinite(values)):
        raise ConfigError(f"replay_file {path}: {what} must be finite")
    return values
