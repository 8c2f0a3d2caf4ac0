"""Reward terms by name: what a phase pays its agent for, one registry entry per term (docs/model.md section 5,
thesis eqs. 3.22-3.27).

A phase lists its terms by name (``terms = ["dd", "psi", "obs", "ddot"]``); each name is a :class:`RewardTerm`
of :data:`REWARD_TERMS`: the thesis's scalar formula for one vessel (a numba function), what it pays and for
what (equation, units), the parameters it owns (its weights with their defaults: the keys of a phase file's
``[reward]`` table) and the named inputs it reads (:data:`REWARD_INPUTS`). Everything else is built from these
entries: :class:`RewardConfig`, the validated weights of a phase (:func:`reward_config`), and the compiled pass
of :class:`PhaseReward`, which evaluates a phase's terms for N vessels at once and returns the total and each
term under its name in ``info`` (``r_obs``, ``r_dd`` ...). Adding a term is one entry here: its formula's
arguments are its inputs, then its own parameters, then those it reads from other terms, in that order.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Mapping
from dataclasses import dataclass, field, make_dataclass, replace
from difflib import get_close_matches
from typing import Annotated, Any

import numpy as np
from numba import njit
from pydantic import AfterValidator, Field, StrictFloat, StrictStr, create_model

from asvdock.util.schema import StrictModel


@njit(cache=True)
def gaussian(value: float, scale: float, width: float) -> float:
    """``scale * exp(-value^2 / (2 width^2))``."""
    return scale * np.exp(-(value * value) / (2.0 * width * width))


# The formulas, one vessel at a time. Argument names are the term's inputs and parameters (checked on import).


@njit(cache=True)
def r_obs(l: float, d_obs: float, C_obsT: float, C_obs: float, s_obs: float) -> float:  # noqa: E741
    """Obstacle term (eq. 3.22): C_obsT on contact, else a Gaussian in d_obs [m]."""
    return C_obsT if l > 0.5 else gaussian(d_obs, C_obs, s_obs)


@njit(cache=True)
def r_dd(l: float, d_d: float, psi_tilde: float, C_dd: float, s_dd: float) -> float:  # noqa: E741
    """Distance term (eq. 3.23b): Gaussian in d_d [m] while facing the target heading (|psi~| < pi/2)."""
    contact = l > 0.5
    return gaussian(d_d, C_dd, s_dd) if not contact and abs(psi_tilde) < np.pi / 2 else 0.0


@njit(cache=True)
def r_psi(l: float, psi_tilde: float, r_dd: float, C_psi: float, s_psi: float, C_dd: float) -> float:  # noqa: E741
    """Heading term (eq. 3.23c): Gaussian in psi~ [rad], paid only close to the target (r_dd > C_dd/2)."""
    contact = l > 0.5
    return gaussian(psi_tilde, C_psi, s_psi) if not contact and r_dd > C_dd / 2 else 0.0


@njit(cache=True)
def r_fa(l: float, f_a: float, psi_tilde: float, C_fa: float, s_fa: float) -> float:  # noqa: E741
    """Overlap term (eq. 3.24): Gaussian in 1 - f_a while facing the target heading."""
    contact = l > 0.5
    return gaussian(1.0 - f_a, C_fa, s_fa) if not contact and abs(psi_tilde) < np.pi / 2 else 0.0


@njit(cache=True)
def r_ddot(d_d_dot: float, psi_tilde: float, C_ddot: float, ddot_saturation: float) -> float:
    """Approach term (eq. 3.25): ``-C_ddot d_d_dot`` [d_d_dot in m/s], saturated at C_ddot for fast approach.

    Zero when moving away while facing away from the target heading.
    """
    if d_d_dot < -ddot_saturation:
        return C_ddot * ddot_saturation
    if d_d_dot > 0 and abs(psi_tilde) > np.pi / 2:
        return 0.0
    return -C_ddot * d_d_dot


@njit(cache=True)
def r_u(
    zone_gap: float,
    u: float,
    speed_limit: float,
    C_u: float,
    speed_margin: float,
    zone_deceleration: float,
    speed_limit_margin: float,
) -> float:
    """Speed-limit term (eq. 3.26): C_u each step the surge u [m/s] exceeds the limit inside S_h.

    The limit is the harbour's ``speed_limit`` less ``speed_limit_margin``. ``zone_gap`` [m] is how far the
    hull is outside S_h (0 inside); with ``speed_margin > 0`` the term also applies within that distance of
    the harbour (thesis 5.3); with ``zone_deceleration`` a > 0 [m/s^2] (not in the thesis) also outside it
    wherever slowing down at a could no longer bring the surge to the limit by the zone's edge,
    ``u^2 > limit^2 + 2 a zone_gap``.
    """
    limit = speed_limit - speed_limit_margin
    if u <= limit:
        return 0.0
    if zone_gap <= speed_margin:
        return C_u
    too_fast = u * u > limit * limit + 2.0 * zone_deceleration * zone_gap
    return C_u if zone_deceleration > 0.0 and too_fast else 0.0


@njit(cache=True)
def r_rate(action_change: tuple, action_range: np.ndarray, C_f: float, C_a: float) -> float:
    """Rate penalty (thesis 4.7): sum of C |x_dot| / range over the [f1, f2, f3, a1, a2] changes (5 values)."""
    change = action_change
    forces = abs(change[0]) / action_range[0] + abs(change[1]) / action_range[1] + abs(change[2]) / action_range[2]
    angles = abs(change[3]) / action_range[3] + abs(change[4]) / action_range[4]
    return C_f * forces + C_a * angles


@njit(cache=True)
def r_brake(d_obs: float, psi_tilde_obs: float, u: float, v: float, C_brake: float, brake_deceleration: float) -> float:
    """Braking term (not in the thesis): C_brake each step the vessel closes on the closest obstacle
    faster than it could stop before it at ``brake_deceleration`` [m/s^2], closing^2 > 2 a d_obs.

    The closing speed [m/s] is the body velocity (u, v) along the direction of the obstacle,
    which lies at -psi~_obs from the bow.
    """
    closing = u * np.cos(psi_tilde_obs) - v * np.sin(psi_tilde_obs)
    return C_brake if closing > 0 and closing * closing > 2.0 * brake_deceleration * d_obs else 0.0


@njit(cache=True)
def r_shield(unsafe: bool, C_shield: float) -> float:
    """Shield term (not in the thesis): C_shield each step whose action fails the contact shield's check."""
    return C_shield if unsafe else 0.0


@njit(cache=True)
def r_brake_hull(d_obs: float, hull_closing: float, C_brake: float, brake_deceleration: float) -> float:
    """Hull braking term (not in the thesis): r_brake with the closing speed [m/s] of the safety hull's
    vertex closest to the obstacle, yaw included, so that a stern swinging towards a wall counts."""
    a = brake_deceleration
    return C_brake if hull_closing > 0 and hull_closing * hull_closing > 2.0 * a * d_obs else 0.0


@dataclass(frozen=True)
class RewardInput:
    """One named quantity the reward terms read: its unit, meaning and shape."""

    name: str
    unit: str
    doc: str
    shape: tuple[int | str, ...] = ("N",)
    """``("N",)``: one value per vessel; ``("N", 5)``: a row per vessel; ``(5,)``: one array for all
    vessels, given at each evaluation; ``()``: a number given when the :class:`PhaseReward` is made."""
    dtype: type = float

    @property
    def per_vessel(self) -> bool:
        return bool(self.shape) and self.shape[0] == "N"


REWARD_INPUTS: dict[str, RewardInput] = {
    entry.name: entry
    for entry in (
        RewardInput("l", "-", "Contact: 1 where a safety-hull vertex is outside the docking area (above 0.5 counts)."),
        RewardInput("d_obs", "m", "Distance from the safety hull to the closest obstacle (eq. 3.17)."),
        RewardInput("d_d", "m", "Distance from the vessel to its target position."),
        RewardInput("psi_tilde", "rad", "Heading error psi - psi_d, wrapped to [-pi, pi)."),
        RewardInput("d_d_dot", "m/s", "Rate of change of d_d over the last step (negative: approaching)."),
        RewardInput("u", "m/s", "Surge velocity over ground."),
        RewardInput("zone_gap", "m", "How far the safety hull is outside the speed zone S_h (0 inside)."),
        RewardInput("f_a", "-", "Share of the hull inside the berth rectangle."),
        RewardInput(
            "action_change",
            "kN, rad",
            "Change of the saturated physical action [f1, f2, f3, a1, a2] over the last step.",
            ("N", 5),
        ),
        RewardInput("action_range", "kN, rad", "Range (high - low) of each physical action.", (5,)),
        RewardInput("v", "m/s", "Sway velocity over ground."),
        RewardInput("psi_tilde_obs", "rad", "Heading relative to the closest obstacle's direction."),
        RewardInput("unsafe", "-", "True where the step's action failed the contact shield's check.", dtype=bool),
        RewardInput(
            "hull_closing",
            "m/s",
            "Speed at which the safety-hull vertex closest to the obstacle (that of d_obs) moves towards it, "
            "yaw included (negative: away; Measurements.hull_closing).",
        ),
        RewardInput("speed_limit", "m/s", "The harbour's speed limit (PhaseReward(w, speed_limit)).", ()),
    )
}
"""Every quantity a reward term may read, by name. A term may also read another term's value, ``r_<term>``,
of a term before it in :data:`REWARD_TERMS`."""


@dataclass(frozen=True)
class Parameter:
    """One parameter of a reward term: a key of the phase file's ``[reward]`` table."""

    name: str
    default: float
    unit: str
    doc: str
    bound: str = ""
    """``"positive"``, ``"non-negative"`` or ``""`` (any finite value)."""
    term: str = ""
    """The term that owns it (filled in by the registry)."""


@dataclass(frozen=True)
class RewardTerm:
    """One reward term: its formula for one vessel, what it pays, its parameters and inputs."""

    name: str
    formula: Any
    """The numba function ``(*inputs, *own parameters, *reads) -> float`` for one vessel."""
    doc: str
    inputs: tuple[str, ...]
    """Names of :data:`REWARD_INPUTS`, or ``r_<term>``: the value of an earlier term."""
    parameters: tuple[Parameter, ...] = ()
    """The parameters it owns, with their defaults."""
    reads: tuple[str, ...] = ()
    """Parameters of other terms that it reads too (they stay where they belong)."""
    thesis: bool = True
    """False for the terms that are not in the thesis."""

    @property
    def info_name(self) -> str:
        """Its name in ``info`` and in :meth:`PhaseReward.evaluate`'s components: ``r_<name>``."""
        return f"r_{self.name}"

    @property
    def arguments(self) -> tuple[str, ...]:
        """The formula's arguments, in order."""
        return (*self.inputs, *(p.name for p in self.parameters), *self.reads)


def _terms() -> dict[str, RewardTerm]:
    P = Parameter
    terms = [
        RewardTerm(
            "obs",
            r_obs,
            "Obstacle term (eq. 3.22): C_obsT on contact (l = 1, which ends the episode), else "
            "C_obs exp(-d_obs^2 / (2 s_obs^2)), a Gaussian in the distance d_obs [m] to the closest obstacle.",
            ("l", "d_obs"),
            (
                P("C_obsT", -600.0, "-", "Reward on contact (l = 1), which ends the episode."),
                P("C_obs", -2.5, "-", "Scale of the obstacle-proximity Gaussian."),
                P("s_obs", 1.0, "m", "Width of the obstacle Gaussian.", "positive"),
            ),
        ),
        RewardTerm(
            "dd",
            r_dd,
            "Distance term (eq. 3.23b): C_dd exp(-d_d^2 / (2 s_dd^2)), a Gaussian in the distance d_d [m] to the "
            "target, where l = 0 and the vessel faces within 90 degrees of the target heading (|psi~| < pi/2); "
            "else 0.",
            ("l", "d_d", "psi_tilde"),
            (
                P("C_dd", 2.5, "-", "Scale of the distance-to-target Gaussian (r_psi reads it too)."),
                P("s_dd", 10.0, "m", "Width of the distance Gaussian (30 for DDPG, table 3.4).", "positive"),
            ),
        ),
        RewardTerm(
            "psi",
            r_psi,
            "Heading term (eq. 3.23c): C_psi exp(-psi~^2 / (2 s_psi^2)), a Gaussian in the heading error psi~ "
            "[rad], paid only close to the target: where l = 0 and r_dd > C_dd / 2 (r_dd's value and weight, "
            "even in a phase that does not sum r_dd); else 0.",
            ("l", "psi_tilde", "r_dd"),
            (
                P("C_psi", 2.5, "-", "Scale of the heading Gaussian."),
                P("s_psi", 0.17, "rad", "Width of the heading Gaussian.", "positive"),
            ),
            reads=("C_dd",),
        ),
        RewardTerm(
            "fa",
            r_fa,
            "Overlap term (eq. 3.24): C_fa exp(-(1 - f_a)^2 / (2 s_fa^2)), a Gaussian in the share 1 - f_a of "
            "the hull outside the berth rectangle, where l = 0 and |psi~| < pi/2; else 0.",
            ("l", "f_a", "psi_tilde"),
            (
                P("C_fa", 5.0, "-", "Scale of the overlap Gaussian."),
                P("s_fa", 0.4, "-", "Width of the overlap Gaussian (in units of f_a).", "positive"),
            ),
        ),
        RewardTerm(
            "ddot",
            r_ddot,
            "Approach term (eq. 3.25): -C_ddot d_d_dot for the rate d_d_dot [m/s] of the distance to the target, "
            "C_ddot S for approach faster than S = ddot_saturation, and 0 while moving away (d_d_dot > 0) facing "
            "away from the target heading (|psi~| > pi/2).",
            ("d_d_dot", "psi_tilde"),
            (
                P("C_ddot", 1.0, "s/m", "Reward per m/s of approach speed, saturated at ddot_saturation."),
                P("ddot_saturation", 1.0, "m/s", "Approach speed above which r_ddot stays at C_ddot.", "positive"),
            ),
        ),
        RewardTerm(
            "u",
            r_u,
            "Speed-limit term (eq. 3.26): C_u each step the surge u [m/s] exceeds limit = speed_limit - "
            "speed_limit_margin inside the speed zone S_h (zone_gap [m] at most speed_margin); with "
            "zone_deceleration a > 0 also outside it wherever u^2 > limit^2 + 2 a zone_gap; else 0.",
            ("zone_gap", "u", "speed_limit"),
            (
                P("C_u", -5.0, "-", "Reward per step for surge above the limit inside the harbour."),
                P(
                    "speed_margin",
                    0.0,
                    "m",
                    "r_u also applies this far outside the harbour (0: inside only, the thesis). Thesis 5.3 "
                    "proposes penalising speed already while the vessel gets closer to the harbour.",
                    "non-negative",
                ),
                P(
                    "zone_deceleration",
                    0.0,
                    "m/s^2",
                    "With a > 0, r_u also applies outside the harbour wherever slowing down at a could no longer "
                    "bring the surge to the limit by the zone's edge, u^2 > limit^2 + 2 a zone_gap (variants; not "
                    "in the thesis): the braking term's test for a wall, applied to the speed zone. 0: off.",
                    "non-negative",
                ),
                P(
                    "speed_limit_margin",
                    0.0,
                    "m/s",
                    "r_u already applies to surge above the harbour's limit less this (variants; not in the "
                    "thesis): a margin below the limit the agent is judged on, as a pilot keeps, so that a small "
                    "overshoot of its target speed stays legal. The evaluation's speed violation keeps the "
                    "harbour's own limit.",
                    "non-negative",
                ),
            ),
        ),
        RewardTerm(
            "rate",
            r_rate,
            "Rate penalty (thesis 4.7): C_f sum_i |df_i| / range(f_i) + C_a sum_j |da_j| / range(a_j) over the "
            "changes [kN, rad] of the physical actions f1, f2, f3 and a1, a2 in one step.",
            ("action_change", "action_range"),
            (
                P("C_f", -0.15, "-", "Rate penalty per unit of |f_dot| / f_range (thesis 4.7)."),
                P("C_a", -0.15, "-", "Rate penalty per unit of |alpha_dot| / alpha_range (thesis 4.7)."),
            ),
        ),
        RewardTerm(
            "brake",
            r_brake,
            "Braking term (not in the thesis): C_brake each step the vessel closes on the closest obstacle faster "
            "than it could stop before it at a = brake_deceleration: c > 0 and c^2 > 2 a d_obs, where "
            "c = u cos(psi~_obs) - v sin(psi~_obs) [m/s] is its velocity towards the obstacle; else 0.",
            ("d_obs", "psi_tilde_obs", "u", "v"),
            (
                P(
                    "C_brake",
                    -1.0,
                    "-",
                    "Reward per step while the vessel closes on the closest obstacle too fast to stop before it "
                    "(variants; not in the thesis; r_brake_hull reads it too).",
                ),
                P(
                    "brake_deceleration",
                    0.04,
                    "m/s^2",
                    "Deceleration the braking terms assume: too fast is closing speed^2 > 2 a d_obs (r_brake, and "
                    "r_brake_hull for the closing speed of the hull's closest vertex).",
                    "positive",
                ),
            ),
            thesis=False,
        ),
        RewardTerm(
            "shield",
            r_shield,
            "Shield term (not in the thesis): C_shield each step whose action fails the contact shield's check "
            "(unsafe); else 0.",
            ("unsafe",),
            (
                P(
                    "C_shield",
                    -1.0,
                    "-",
                    "Reward each step whose action leaves no safe way to stop: one step of it, then the contact "
                    "shield's stopping manoeuvre, predicts a contact or speeding in the zone "
                    "(asvdock.safety.shield; variants).",
                ),
            ),
            thesis=False,
        ),
        RewardTerm(
            "brake_hull",
            r_brake_hull,
            "Hull braking term (not in the thesis): r_brake's test and weights (C_brake, brake_deceleration of "
            "term brake) with the closing speed hull_closing [m/s] of the safety-hull vertex closest to the "
            "obstacle, yaw included, so that a stern swinging towards a wall counts: C_brake where "
            "hull_closing > 0 and hull_closing^2 > 2 a d_obs; else 0.",
            ("d_obs", "hull_closing"),
            reads=("C_brake", "brake_deceleration"),
            thesis=False,
        ),
    ]
    return {
        term.name: replace(term, parameters=tuple(replace(p, term=term.name) for p in term.parameters))
        for term in terms
    }


REWARD_TERMS: dict[str, RewardTerm] = _terms()
"""Every reward term by name, in the order a phase's terms are summed."""

PARAMETERS: dict[str, Parameter] = {p.name: p for term in REWARD_TERMS.values() for p in term.parameters}
"""Every parameter of every term by name (the keys of a phase file's ``[reward]`` table besides ``terms``)."""


def _check_registry() -> None:
    """Raise ``TypeError`` where an entry's formula, inputs or parameters do not fit together."""
    earlier: set[str] = set()
    owned = [p.name for term in REWARD_TERMS.values() for p in term.parameters]
    if len(owned) != len(set(owned)):
        raise TypeError(f"reward parameters owned twice: {sorted({n for n in owned if owned.count(n) > 1})}")
    for term in REWARD_TERMS.values():
        arguments = tuple(inspect.signature(term.formula.py_func).parameters)
        if arguments != term.arguments:
            raise TypeError(f"reward term {term.name}: formula takes {arguments}, the entry says {term.arguments}")
        for name in term.inputs:
            if name not in REWARD_INPUTS and name not in earlier:
                raise TypeError(f"reward term {term.name}: input {name} is neither a reward input nor an earlier term")
        for name in term.reads:
            if name not in PARAMETERS or PARAMETERS[name].term == term.name:
                raise TypeError(f"reward term {term.name}: reads {name}, which is no other term's parameter")
        earlier.add(term.info_name)


_check_registry()


def _reward_config_class() -> type:
    """:class:`RewardConfig`: ``terms`` and one field per parameter of :data:`PARAMETERS`, its default the
    parameter's."""
    columns: list[Any] = [("terms", tuple, field(metadata={"doc": "The terms summed, names of REWARD_TERMS."}))]
    for p in PARAMETERS.values():
        metadata = {"term": p.term, "unit": p.unit, "doc": p.doc}
        columns.append((p.name, float, field(default=p.default, metadata=metadata)))
    cls = make_dataclass("RewardConfig", columns, frozen=True)
    cls.__module__ = __name__
    cls.__doc__ = (
        "Reward terms and weights of a phase (docs/model.md section 5, thesis table 3.3): ``terms``, which "
        "terms of REWARD_TERMS are summed, and one field per parameter of every term, built from the registry "
        "(:data:`PARAMETERS` has each one's term, unit and meaning)."
    )
    return cls


RewardConfig = _reward_config_class()


def _hint(name: Any, known: Mapping[str, Any], describe: Any = None) -> str:
    close = get_close_matches(str(name), list(known), n=1)
    if not close:
        return f"; known: {', '.join(known)}"
    return f"; did you mean '{close[0]}'{describe(close[0]) if describe else ''}?"


def _known_terms(terms: list[str]) -> list[str]:
    for term in terms:
        if term not in REWARD_TERMS:
            raise ValueError(f"unknown term {term!r}{_hint(term, REWARD_TERMS)}")
    return terms


_BOUNDS = {"positive": {"gt": 0.0}, "non-negative": {"ge": 0.0}, "": {}}


def _reward_table_schema() -> type[StrictModel]:
    """The schema of a phase file's ``[reward]`` table: ``terms`` (names of :data:`REWARD_TERMS`) and, optional,
    one number per parameter of :data:`PARAMETERS` within the parameter's bound, built from the registry."""
    weights = {p.name: (StrictFloat | None, Field(None, **_BOUNDS[p.bound])) for p in PARAMETERS.values()}
    terms = Annotated[list[StrictStr], AfterValidator(_known_terms)]
    return create_model("RewardTable", __base__=StrictModel, terms=(terms, ...), **weights)


RewardTable = _reward_table_schema()


def reward_config(table: RewardTable) -> RewardConfig:
    """The :class:`RewardConfig` of a phase file's checked ``[reward]`` table: its terms, and its weights
    where it gives them (the parameters' defaults elsewhere)."""
    weights = table.model_dump(exclude_unset=True, exclude={"terms"})
    return RewardConfig(terms=tuple(table.terms), **weights)


# The compiled pass is generated from the registry: one loop over the vessels that evaluates the terms the phase
# lists (``summed``) and those they read (``computed``) and adds every term, 0 where it is not summed, in registry
# order (adding 0 leaves the total as it is, bit for bit). ``k`` holds every parameter (PARAMETERS' order), then
# the inputs of shape ``()``; the arrays follow in REWARD_INPUTS' order.
_ARRAY_INPUTS = tuple(name for name, entry in REWARD_INPUTS.items() if entry.shape)
"""The inputs given to :meth:`PhaseReward.evaluate`, in the order the pass takes them."""
_FIXED_INPUTS = tuple(name for name, entry in REWARD_INPUTS.items() if not entry.shape)
"""The inputs given when a :class:`PhaseReward` is made, in the order they follow the parameters in ``k``."""
_TERM_VALUES = {term.info_name: index for index, term in enumerate(REWARD_TERMS.values())}
"""``r_<term>`` -> the term's index: the values a term may read."""
_SLOTS = {name: slot for slot, name in enumerate((*PARAMETERS, *_FIXED_INPUTS))}
_PLACEHOLDERS = {
    name: np.zeros(tuple(0 if n == "N" else n for n in REWARD_INPUTS[name].shape), REWARD_INPUTS[name].dtype)
    for name in _ARRAY_INPUTS
}
"""Arrays passed for the inputs no term of the phase reads."""


def _argument(name: str) -> str:
    """The expression the pass gives a formula for ``name``: a row per vessel is a tuple of its entries (a
    row view of the array would cost a reference count per vessel)."""
    if name in _SLOTS:
        return f"k_{name}"
    if name in _TERM_VALUES:
        return f"value_{name[2:]}"  # an earlier term's value, computed even where it is not summed
    entry = REWARD_INPUTS[name]
    if not entry.per_vessel:
        return name
    if len(entry.shape) == 1:
        return f"{name}[i]"
    (width,) = entry.shape[1:]
    return "(" + ", ".join(f"{name}[i, {column}]" for column in range(int(width))) + ")"


def _pass_source() -> str:
    """The pass: flags and parameters read once into locals, then one loop over the vessels that evaluates
    each term the phase sums, and each term another one reads (``computed``); a term not summed adds 0."""
    terms = REWARD_TERMS.values()
    read = {name[2:] for term in terms for name in term.inputs if name in _TERM_VALUES}
    lines = [f"def _reward_pass(summed, computed, k, {', '.join(_ARRAY_INPUTS)}, out):"]
    lines += [f"    k_{name} = k[{slot}]" for name, slot in _SLOTS.items()]
    lines += [f"    sum_{t.name} = summed[{index}]" for index, t in enumerate(terms)]
    lines += [f"    on_{t.name} = computed[{index}]" for index, t in enumerate(terms) if t.name in read]
    lines.append("    for i in range(out.shape[1]):")
    for index, term in enumerate(terms):
        call = f"_{term.name}({', '.join(_argument(name) for name in term.arguments)})"
        if term.name in read:
            lines.append(f"        value_{term.name} = {call} if on_{term.name} else 0.0")
            lines.append(f"        {term.info_name} = value_{term.name} if sum_{term.name} else 0.0")
        else:  # computed where summed
            lines.append(f"        {term.info_name} = {call} if sum_{term.name} else 0.0")
        lines.append(f"        out[{1 + index}, i] = {term.info_name}")
    lines.append("        total = 0.0")
    lines += [f"        total += {t.info_name}" for t in terms]
    lines.append("        out[0, i] = total")
    return "\n".join(lines) + "\n"


def _compiled_pass(source: str) -> Any:
    """The pass, compiled with numba and cached with this module's other kernels: its code is attributed to
    this file so that numba's cache finds it and drops it when this file changes; its name carries a hash of
    its source, so that a cached pass of another registry is never loaded."""
    name = f"_reward_pass_{hashlib.sha256(source.encode()).hexdigest()[:16]}"
    namespace: dict[str, Any] = {"__name__": __name__, **{f"_{t.name}": t.formula for t in REWARD_TERMS.values()}}
    exec(compile(source.replace("_reward_pass", name, 1), __file__, "exec"), namespace)
    return njit(cache=True)(namespace[name])


PASS_SOURCE = _pass_source()
"""The Python source of the compiled pass (generated from :data:`REWARD_TERMS`)."""
_reward_pass = _compiled_pass(PASS_SOURCE)


def computed_terms(terms: tuple[str, ...]) -> np.ndarray:
    """``(len(REWARD_TERMS),)`` bool: the terms the pass evaluates for a phase summing ``terms``: those, and
    every term whose value one of them reads."""
    names = tuple(REWARD_TERMS)
    computed = np.array([name in terms for name in names])
    for index in reversed(range(len(names))):  # a term reads only earlier terms' values
        if computed[index]:
            for name in REWARD_TERMS[names[index]].inputs:
                if name in _TERM_VALUES:
                    computed[_TERM_VALUES[name]] = True
    return computed


def _readers(computed: np.ndarray) -> dict[str, str]:
    names = tuple(REWARD_TERMS)
    return {name: term for term in reversed(names) if computed[names.index(term)] for name in REWARD_TERMS[term].inputs}


def inputs_read(terms: tuple[str, ...]) -> frozenset[str]:
    """The named inputs (:data:`REWARD_INPUTS`) that a phase summing ``terms`` reads."""
    return frozenset(name for name in _readers(computed_terms(terms)) if name in REWARD_INPUTS)


class PhaseReward:
    """The reward of one phase: ``PhaseReward(w, speed_limit).evaluate(inputs)`` gives the total and the terms.

    ``inputs`` maps names of :data:`REWARD_INPUTS` to arrays, ``(N,)`` per vessel (``action_change``
    ``(N, 5)``, ``action_range`` ``(5,)``); only those the phase's terms read (:attr:`inputs`) must be given,
    others are ignored. One compiled pass over the vessels evaluates every term; ``speed_limit`` is the
    harbour's, in m/s (r_u acts above it less the phase's ``speed_limit_margin``).
    """

    def __init__(self, w: RewardConfig, speed_limit: float) -> None:
        names = tuple(REWARD_TERMS)
        self.terms = tuple(name for name in names if name in w.terms)
        """The phase's terms, in the order they are summed."""
        summed = np.array([name in w.terms for name in names])
        computed = computed_terms(w.terms)
        self._flags = (summed, computed)
        self._readers = _readers(computed)
        """Input -> a term of the pass that reads it (for errors)."""
        self.inputs = tuple(name for name in _ARRAY_INPUTS if name in self._readers)
        """The inputs :meth:`evaluate` needs, by name."""
        self.rows = tuple((REWARD_TERMS[name].info_name, 1 + names.index(name)) for name in self.terms)
        """(name, row of the pass's output) of each component of the phase."""
        fixed = {"speed_limit": float(speed_limit)}
        self.weights = np.array([*(getattr(w, name) for name in PARAMETERS), *(fixed[n] for n in _FIXED_INPUTS)])
        """The parameters, then the fixed inputs, in the order the pass reads them."""
        self._placeholders = [_PLACEHOLDERS[name] for name in _ARRAY_INPUTS]
        self._slots = tuple((_ARRAY_INPUTS.index(name), name) for name in self.inputs)
        per_vessel = [slot for slot, name in self._slots if REWARD_INPUTS[name].per_vessel]
        self._length_slot = per_vessel[0] if per_vessel else None
        """The argument whose length is N."""

    def evaluate(self, inputs: Mapping[str, np.ndarray | None]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The total reward ``(N,)`` and the phase's components by name (``r_obs`` ...) for ``inputs``."""
        arrays = self._placeholders.copy()
        for slot, name in self._slots:
            value = inputs.get(name)
            if value is None:
                raise KeyError(f"reward input '{name}' is missing: term {self._readers[name]} reads it")
            arrays[slot] = value
        if self._length_slot is not None:
            count = len(arrays[self._length_slot])
        else:  # no term reads a per-vessel input
            count = next((len(inputs[n]) for n in _ARRAY_INPUTS if n in inputs and REWARD_INPUTS[n].per_vessel), 0)
        values = np.empty((1 + len(REWARD_TERMS), count))
        _reward_pass(*self._flags, self.weights, *arrays, values)
        return values[0], {name: values[row] for name, row in self.rows}

    __call__ = evaluate


def reward_components(w: RewardConfig, q: Mapping[str, np.ndarray | None], speed_limit: float) -> dict[str, np.ndarray]:
    """The phase's reward components by name (``r_<term>``); see :class:`PhaseReward`."""
    return PhaseReward(w, speed_limit).evaluate(q)[1]


__all__ = [
    "PARAMETERS",
    "REWARD_INPUTS",
    "REWARD_TERMS",
    "Parameter",
    "PhaseReward",
    "RewardConfig",
    "RewardInput",
    "RewardTerm",
    "gaussian",
    "reward_components",
    "reward_config",
]
