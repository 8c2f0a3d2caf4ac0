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
from typing import Annotated, Any, Literal

import numpy as np
import shapely
from pydantic import (
    AfterValidator,
    BeforeValidator,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    model_validator,
)

from asvdock.model.disturbances import Disturbances, disturbances_from
from asvdock.model.geometry import wrap_angle
from asvdock.model.harbour import Harbour, load_harbour, resolve_harbour_path
from asvdock.model.sensing import Sensing
from asvdock.model.vessel import ACTION_NAMES
from asvdock.sim.observations import expand, state_vector_of
from asvdock.sim.rewards import RewardConfig, RewardTable, inputs_read, reward_config
from asvdock.util.config import ConfigError, data_path, deep_merge, read_toml
from asvdock.util.schema import NonNegative, Range, Share, StrictModel, validated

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
    """CSV of start states to practise again (variants; a path relative to the phase file): the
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
    sensing: Sensing | None = None
    """The ``[sensing]`` table (variants): GNSS and heading errors, the observer in the loop
    (:class:`asvdock.model.sensing.Sensing`); None: the agent sees the true state, as in the thesis phases."""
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


def _paths_from(table: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``table`` with its relative paths (a ``harbour`` file, ``start.replay_file``) made relative to ``folder``,
    that of the file naming them, so that a phase file means the same from any working directory and through
    ``extends``; a bundled harbour name stays a name."""
    harbour = table.get("harbour")
    if isinstance(harbour, str) and resolve_harbour_path(harbour) == Path(harbour):
        table["harbour"] = str(folder / harbour)
    start = table.get("start")
    if isinstance(start, dict) and isinstance(start.get("replay_file"), str):
        start["replay_file"] = str(folder / start["replay_file"])
    return table


def _resolved_table(path: Path, seen: tuple[Path, ...]) -> dict[str, Any]:
    """The phase table with its ``extends`` chain merged in (base first)."""
    if path.resolve() in seen:
        raise ConfigError(f"{path}: 'extends' forms a cycle")
    table = _paths_from(read_toml(path), path.parent)
    base = table.pop("extends", None)
    if base is None:
        return table
    base_path = _phase_path(base) if bundled_phase_name(base) else (path.parent / base)
    return deep_merge(_resolved_table(base_path, (*seen, path.resolve())), table)


KeptShare = Annotated[StrictFloat, Field(gt=0.0, le=1.0)]
"""A share of starts kept, in (0, 1]."""
Pose = tuple[StrictFloat, StrictFloat, StrictFloat]
REPLAY_KEYS = ("replay_fraction", "replay_jitter", "replay_current", "replay_target")
"""The ``[start]`` keys that need a ``replay_file``."""


class StartTable(StrictModel):
    """A phase file's ``[start]`` table (:class:`StartConfig` has each key's meaning and unit)."""

    x: Range
    y: Range
    psi: Range
    surge: Range
    target_heading_offsets: list[StrictFloat] = Field([0.0], min_length=1)
    sea_surge: Range | None = None
    sea_heading: Range | None = None
    sea_heading_reference: Literal["ned", "berth", "entrance"] = "ned"
    offset_frame: Literal["ned", "berth"] = "ned"
    current_speed: Range = (0.0, 0.0)
    current_direction: Range = (0.0, 0.0)
    admissible_braking: StrictBool = False
    admissible_margin: NonNegative = 0.0
    recoverable: StrictBool = False
    near_fraction: Share = 0.0
    near_offset: Range = (-10.0, 10.0)
    harbour_keep: KeptShare = 1.0
    open_keep: KeptShare = 1.0
    open_clearance: NonNegative = 30.0
    replay_file: StrictStr | None = None
    replay_fraction: Share = 0.0
    replay_jitter: tuple[NonNegative, NonNegative] = (5.0, 0.1)
    replay_current: StrictBool = False
    replay_target: StrictBool = False

    @model_validator(mode="after")
    def _options_fit_together(self) -> StartTable:
        if (self.sea_surge is None) != (self.sea_heading is None):
            raise ValueError("sea_surge and sea_heading must be given together")
        if self.harbour_keep < 1.0 and self.sea_surge is None:
            raise ValueError(f"harbour_keep: a share of a phase with sea starts (sea_surge), got {self.harbour_keep}")
        if self.admissible_margin > 0 and not self.admissible_braking:
            raise ValueError("admissible_margin: a margin of admissible_braking, which is off")
        given = [key for key in REPLAY_KEYS if key in self.model_fields_set]
        if given and self.replay_file is None:
            raise ValueError(f"{given[0]}: needs replay_file, the start states to replay")
        return self


class TargetTable(StrictModel):
    """A phase file's ``[target]`` table (:class:`TargetConfig`): a ``berth`` (index, name or ``"any"``) with
    an ``offset`` (along, across [m], heading [rad]) in its frame, or an absolute ``pose`` [m, m, rad]."""

    berth: StrictInt | StrictStr | None = None
    offset: Pose = (0.0, 0.0, 0.0)
    pose: Pose | None = None
    """Wins over ``berth``, so that a phase extending a berth-relative one can give a pose."""
    position_only: StrictBool = False

    @model_validator(mode="after")
    def _berth_or_pose(self) -> TargetTable:
        if self.berth is None and self.pose is None:
            raise ValueError("missing field 'berth' (or a 'pose')")
        return self


def _ordered_actions(actions: list[str]) -> list[str]:
    if not actions or any(a not in ACTION_NAMES for a in actions) or actions != sorted(actions, key=ACTION_NAMES.index):
        raise ValueError(f"expected a subset of {list(ACTION_NAMES)} in that order, got {actions}")
    return actions


class PhaseFile(StrictModel):
    """A phase file, its ``extends`` chain merged in (docs/model.md sections 4-7)."""

    name: StrictStr
    description: StrictStr = ""
    observations: Annotated[
        list[StrictStr], BeforeValidator(lambda names: [names] if isinstance(names, str) else names)
    ]
    """Feature and state-vector names (``["SV1", "x_near"]``), checked against the feature registry."""
    actions: Annotated[list[StrictStr], AfterValidator(_ordered_actions)]
    reward: RewardTable
    start: StartTable
    harbour: StrictStr | None = None
    """A bundled harbour name or a harbour file (relative to the phase file that names it)."""
    target: TargetTable
    episode_steps: StrictInt = Field(1200, ge=1)
    shielded: StrictBool = False
    fender_speed: NonNegative = 0.0
    disturbances: dict[str, Any] | None = None
    """Checked by :class:`asvdock.model.disturbances.Disturbances`."""
    sensing: Sensing | None = None
    """GNSS and heading errors (m, s, deg: the keys say which)."""


PHASE_KEYS = tuple(PhaseFile.model_fields)
"""The keys of a phase file (besides ``extends``)."""
START_KEYS = tuple(StartTable.model_fields)
"""The keys of a phase file's ``[start]`` table."""


def phase_from_table(table: dict[str, Any], where: str, harbour: str | Path | Harbour | None = None) -> Phase:
    """Build a validated :class:`Phase` from a (merged) TOML table, checked by :class:`PhaseFile`; an unknown
    key is refused with the closest known one (a misspelt key would otherwise be silently ignored)."""
    file = validated(PhaseFile, table, where)
    if not isinstance(harbour, Harbour):
        harbour = load_harbour(harbour if harbour is not None else file.harbour)
    return Phase(
        name=file.name,
        description=file.description,
        observations=expand(file.observations, f"{where}: observations"),
        actions=tuple(file.actions),
        reward=reward_config(file.reward),
        start=_start(file.start, where),
        harbour=harbour,
        target=_target(file.target, harbour, f"{where}: target"),
        position_only=file.target.position_only,
        episode_steps=file.episode_steps,
        shielded=file.shielded,
        fender_speed=file.fender_speed,
        disturbances=_disturbances(file.disturbances, f"{where}: disturbances"),
        sensing=file.sensing if file.sensing is not None and file.sensing.active else None,
        source=where,
    )


def _disturbances(table: dict[str, Any] | None, where: str) -> Disturbances | None:
    """The ``[disturbances]`` table: keys :data:`asvdock.model.disturbances.DISTURBANCE_KEYS` (m/s, s, m,
    rad); None where absent or all off."""
    try:
        disturbances = disturbances_from(table)
    except ValueError as error:
        raise ConfigError(f"{where}: {str(error).removeprefix('disturbances: ')}") from None
    return disturbances if disturbances is not None and disturbances.active else None


def _target(table: TargetTable, harbour: Harbour, where: str) -> TargetConfig:
    """The target of a checked ``[target]`` table, its berth checked against ``harbour``, which must hold the
    target pose in its water."""
    if table.pose is not None:
        target = TargetConfig(berth=None, pose=table.pose)
    else:
        if table.berth != ANY_BERTH:
            try:
                harbour.berth_index(table.berth)
            except ValueError as error:
                raise ConfigError(f"{where}.berth: {error}") from None
        target = TargetConfig(berth=table.berth, offset=table.offset)
    _refuse_target_on_land(target, harbour, where)
    return target


def _refuse_target_on_land(target: TargetConfig, harbour: Harbour, where: str) -> None:
    """A :class:`ConfigError` where a target position (of any berth the target may head for) is not in the
    harbour's free water: on land or in an obstacle."""
    free = harbour.free_water()
    choices = [None] if target.pose is not None else target.berth_choices(harbour)
    for berth in choices:
        x, y, _ = target.pose_in(harbour, berth)
        if not free.covers(shapely.Point(x, y)):
            field = "pose" if target.pose is not None else "offset"
            raise ConfigError(f"{where}.{field}: the target ({x:g}, {y:g}) is on land, outside the harbour's water")


def _start(table: StartTable, where: str) -> StartConfig:
    """The :class:`StartConfig` of a checked ``[start]`` table, its replay file read."""
    settings = table.model_dump(exclude={"replay_file", "replay_current", "replay_target"})
    settings["target_heading_offsets"] = tuple(table.target_heading_offsets)
    if table.replay_file is None:
        for key in ("replay_fraction", "replay_jitter"):
            settings.pop(key)
        return StartConfig(**settings)
    try:
        return StartConfig(**settings, **_replay(table))
    except ConfigError as error:
        raise ConfigError(f"{where}: start.{error}") from None


REPLAY_COLUMNS = ("start_x", "start_y", "start_psi", "start_u", "start_v", "start_r")
"""The columns of ``asvdock evaluate``'s metrics.csv that hold a start state."""
REPLAY_CURRENT_COLUMNS = ("current_speed_m_s", "current_direction_rad")
"""The columns of ``asvdock evaluate``'s metrics.csv that hold an episode's current."""
REPLAY_TARGET_COLUMNS = ("target_x", "target_y", "target_psi")
"""The columns of ``asvdock evaluate``'s metrics.csv that hold an episode's target pose."""


def _replay(table: StartTable) -> dict[str, Any]:
    """The start states (and, where asked, currents and targets) the ``replay_file`` of ``table`` holds."""
    path = table.replay_file
    currents = replay_currents(path) if table.replay_current else ()
    targets = _failed_rows(path, REPLAY_TARGET_COLUMNS, "targets") if table.replay_target else ()
    return {
        "replay_file": path,
        "replay_states": tuple(tuple(float(v) for v in row) for row in replay_states(path)),
        "replay_currents": tuple((float(speed), float(direction)) for speed, direction in currents),
        "replay_targets": tuple((float(x), float(y), float(psi)) for x, y, psi in targets),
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
