"""The batched docking simulator: N vessels in one harbour (or each in one of several), one learning phase.

This is the single physics core behind every environment (the single
``DockingEnv`` is this core with N = 1). All arrays have the vessel as their
first axis; nothing loops over vessels in Python: a step is three compiled
(numba) loops over the vessels, ``_advance`` (actions, delivered thrust, Euler step of each vessel's plant),
``_measure_vessels`` (spec 4) and the reward pass of :class:`asvdock.sim.rewards.PhaseReward`,
so that one vessel costs microseconds and N vessels stay one call.

Units: metres, seconds, radians, kN. Start velocities are relative to the water
(equal to over ground without current); observations use velocity over ground.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numba import njit

from asvdock.model.disturbances import (
    DRAWN_KEYS,
    Disturbances,
    disturbances_from,
    environment_loads,
    gauss_markov_clipped,
    gauss_markov_coefficients,
    hull_dimensions,
    lowest,
    unit_vectors,
    windage_areas,
)
from asvdock.model.geometry import body_to_world, wrap_angle
from asvdock.model.harbour import Harbour
from asvdock.model.plant import delivered_forces_of, draw_factors, nominal_factors, nominal_plant, plant_of
from asvdock.model.scene import Measurements, Scene
from asvdock.model.sensing import Navigation, Sensing, sensing_from
from asvdock.model.vessel import (
    VesselParams,
    current_in_body,
    euler_step,
    euler_step_of,
    load_vessel,
    thrust,
    thrust_of,
    velocity_over_ground,
)
from asvdock.sim.estimate import Estimate
from asvdock.sim.observations import WALL_VERTICES, fill_observations
from asvdock.sim.phase import Phase
from asvdock.sim.rewards import PhaseReward

BRAKING_STOP_SPEED = 0.05  # [m/s] surge at which a braking sea start counts as stopped (spec 7)
BRAKING_HORIZON = 600  # [steps] longest braking simulated for the admissibility test
MAX_REDRAWS = 1000


@njit(cache=True)
def _first_non_finite(action) -> int:
    """Flat index of the first NaN or infinite entry of ``action`` (N, k), or -1."""
    for i in range(action.shape[0]):
        for c in range(action.shape[1]):
            if not np.isfinite(action[i, c]):
                return i * action.shape[1] + c
    return -1


@njit(cache=True)
def _map_action_of(action, i, columns, mean, scale, physical) -> None:
    """Saturate vessel i's ``action[i]`` (k,) to [-1, 1] and map entry c affinely to actuator ``columns[c]``
    of ``physical[i]`` (5,) (spec section 5); actuators the phase does not use are 0."""
    for actuator in range(5):
        physical[i, actuator] = 0.0
    for c in range(action.shape[1]):
        actuator = columns[c]
        physical[i, actuator] = mean[actuator] + scale[actuator] * min(max(action[i, c], -1.0), 1.0)


@njit(cache=True)
def _map_actions(action, columns, mean, scale, physical) -> int:
    """:func:`_map_action_of` for every vessel; returns :func:`_first_non_finite` (nothing mapped if >= 0)."""
    bad = _first_non_finite(action)
    if bad < 0:
        for i in range(action.shape[0]):
            _map_action_of(action, i, columns, mean, scale, physical)
    return bad


@njit(cache=True)
def _advance(
    action, columns, vessel, plant, current, state, last_action, action_change, physical, loads, has_loads
) -> int:
    """One step of every vessel in place: map the actions, record their change, the delivered thrust, Euler step.

    With ``has_loads``, ``loads[i]`` (N, 3) = tau_env [kN, kN, kNm] is added to the thrust of vessel i
    (environmental disturbances); without, ``loads`` is not read and the step is the plain one.

    ``vessel`` = (mean, scale, thrust_matrix, h) of the nominal model (the action map and the thrusters'
    geometry); ``plant`` = (:class:`~asvdock.model.plant.Plant`, thrust_force): each vessel's own dynamics
    and delivered forces (:func:`~asvdock.model.plant.delivered_forces_of`); ``current`` = (speed, direction)
    ``(N,)``; ``state`` = (eta, nu_r, elapsed). ``last_action`` and ``action_change`` (N, 5) are the
    commanded actions normalised to [-1, 1] per actuator; the change is 0 on an episode's first step.
    Returns :func:`_first_non_finite` of ``action``; nothing is changed if it is >= 0.
    """
    bad = _first_non_finite(action)
    if bad >= 0:
        return bad
    mean, scale, thrust_matrix, h = vessel
    dynamics, thrust_force = plant
    eta, nu_r, elapsed = state
    for i in range(action.shape[0]):
        _map_action_of(action, i, columns, mean, scale, physical)
        for a in range(5):
            normalised = (physical[i, a] - mean[a]) / scale[a]
            action_change[i, a] = normalised - last_action[i, a] if elapsed[i] > 0 else 0.0
            last_action[i, a] = normalised
        f1, f2, f3 = delivered_forces_of(physical, i, dynamics, thrust_force)
        tau = thrust_of(f1, f2, f3, physical[i, 3], physical[i, 4], thrust_matrix)
        if has_loads:
            tau = (tau[0] + loads[i, 0], tau[1] + loads[i, 1], tau[2] + loads[i, 2])
        pose, velocity = euler_step_of(
            (eta[i, 0], eta[i, 1], eta[i, 2]),
            (nu_r[i, 0], nu_r[i, 1], nu_r[i, 2]),
            tau,
            current[0][i],
            current[1][i],
            dynamics.velocity_matrix[i],
            dynamics.force_matrix[i],
            h,
        )
        eta[i, 0], eta[i, 1], eta[i, 2] = pose
        nu_r[i, 0], nu_r[i, 1], nu_r[i, 2] = velocity
        elapsed[i] += 1
    return -1


def berth_rectangles(phase: Phase, target: np.ndarray) -> np.ndarray:
    """The berth rectangle S_be centred on each target pose: ``(N, 4, 2)`` counter-clockwise."""
    half_length, half_width = phase.harbour.berth_length / 2, phase.harbour.berth_width / 2
    corners = np.array(
        [[half_length, half_width], [-half_length, half_width], [-half_length, -half_width], [half_length, -half_width]]
    )
    return body_to_world(corners, target)


def _checked_harbours(phase: Phase, harbours: Sequence[Harbour] | None) -> tuple[Harbour, ...]:
    """The simulator's harbours: ``harbours`` or the phase's, checked to fit one batch and the phase."""
    harbours = (phase.harbour,) if harbours is None else tuple(harbours)
    if not harbours:
        raise ValueError("harbours: give at least one harbour")
    names = [harbour.name for harbour in harbours]
    if len(set(names)) != len(names):
        raise ValueError(f"harbours: names must be unique in a batch, got {names}")
    limits = sorted({harbour.speed_limit for harbour in harbours})
    if len(limits) > 1:
        raise ValueError(f"harbours: one speed limit for a batch (the reward's and the shield's), got {limits}")
    for harbour in harbours:
        phase.target.berth_choices(harbour)  # the phase's berth exists in every harbour (ValueError)
        if phase.start.sea_heading_reference == "entrance" and harbour.entrance_heading is None:
            raise ValueError(f"phase {phase.name}: sea headings from the entrance, but {harbour.name} gives none")
    return harbours


def _per_berth(harbours: tuple[Harbour, ...], pose_of) -> np.ndarray:
    """(H, B, 3): ``pose_of(harbour, berth index)`` of every berth of every harbour (B: the most berths
    of a harbour; the rest NaN)."""
    table = np.full((len(harbours), max(len(h.berths) for h in harbours), 3), np.nan)
    for k, harbour in enumerate(harbours):
        for berth in range(len(harbour.berths)):
            table[k, berth] = pose_of(harbour, berth)
    return table


def _per_episode(value: object, n: int) -> list:
    """A name or index for every episode, or one per episode, as a list of n."""
    if isinstance(value, str | int | np.integer):
        return [value] * n
    values = list(value)
    if len(values) != n:
        raise ValueError(f"expected one value or {n}, got {len(values)}")
    return values


def _plain(value: object) -> str | int:
    """A name, or an index as a Python int."""
    return int(value) if isinstance(value, np.integer) else value


def _index_of(value: object, names: list[str], kind: str) -> int:
    """The index of ``value`` (a name or an index) among ``names``; ``ValueError`` naming them."""
    value = _plain(value)
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(names):
        return value
    if value in names:
        return names.index(value)
    raise ValueError(f"no {kind} {value!r}; the simulator's are {names}")


class ActionFilter(Protocol):
    """What the simulator asks of a safety filter (:class:`asvdock.safety.shield.ContactShield` is one)."""

    def reset(self, rows: np.ndarray) -> None:
        """Forget the filter's state of the vessels ``rows`` (new episodes)."""

    def filtered(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The actions ``(N, k)`` to apply instead of ``action``, and where ``action`` was unsafe ``(N,)``."""

    def stops_safely(self, action: np.ndarray) -> np.ndarray:
        """``(N,)``: True where ``action`` for one step still leaves a way to stop without contact."""

    def recoverable(
        self,
        eta: np.ndarray,
        nu_r: np.ndarray,
        speed: np.ndarray,
        direction: np.ndarray,
        harbours: np.ndarray | None = None,
    ) -> np.ndarray:
        """``(M,)``: True where the filter's backup manoeuvre from these starts (in harbours ``harbours``,
        indices into the simulator's) stops without contact."""


def phase_scene(vessel: VesselParams, phase: Phase, harbours: Sequence[Harbour] | None = None) -> Scene:
    """The :class:`~asvdock.model.scene.Scene` of ``vessel`` in the phase's harbour (or in ``harbours``),
    measuring what the phase needs."""
    return Scene(vessel, harbours or phase.harbour, overlap=phase.needs_overlap, zone_gap=phase.needs_zone_gap)


MAX_CURRENT_SPEED = 5.0
"""[m/s] The fastest constant current accepted (about 10 kn, beyond any harbour's and the vessel's own top
speed)."""


def _fixed_current(current: tuple) -> tuple[float, float | tuple[float, float]]:
    """The ``current`` option as (speed [m/s], direction [rad] or a range ``(low, high)`` of directions drawn
    per episode); ValueError where the speed is outside [0, MAX_CURRENT_SPEED], a direction is not finite or a
    range is reversed."""
    speed, direction = current
    ranged = isinstance(direction, list | tuple)
    directions = [float(d) for d in direction] if ranged else [float(direction)]
    speed = float(speed)
    good = np.isfinite(speed) and 0 <= speed <= MAX_CURRENT_SPEED and np.all(np.isfinite(directions))
    if not good or (ranged and (len(directions) != 2 or directions[0] > directions[1])):
        raise ValueError(
            f"current must be (speed in [0, {MAX_CURRENT_SPEED}] m/s, finite direction in rad or a range "
            f"[low, high] of them), got {current}"
        )
    return speed, (directions[0], directions[1]) if ranged else directions[0]


class DockingSimulator:
    """N vessels in one phase: reset, step, observe and reward, all batched.

    Parameters
    ----------
    phase:
        The learning phase (observations, actions, rewards, starts).
    num_vessels:
        N, the batch size.
    vessel:
        Vessel parameters (default: the thesis vessel): the nominal model of the action map, the shield and
        the start rules. With its ``uncertainty`` the plant (:attr:`plant`) is drawn per episode and vessel
        at each reset, after every other draw (:mod:`asvdock.model.plant`, docs/model.md "Model error").
    current:
        Constant ocean current (speed [m/s], direction [rad] the water moves towards); the direction may be
        a range ``(low, high)`` [rad] drawn uniformly per episode. ``None`` uses the phase's per-episode
        current range (none for the thesis phases).
    harbours:
        Several harbours, each vessel in one of them (``harbour_index``): drawn uniformly per episode
        at reset (seeded by its generator) unless the reset names them. ``None``: the phase's harbour.
        They must share the speed limit (the reward's and the shield's), and the berth rectangle where
        the phase computes ``f_a``.
    disturbances:
        Wind with gusts, mean wave drift and a slowly varying current
        (:class:`asvdock.model.disturbances.Disturbances` or a mapping of its fields); ``None`` uses the
        phase's ``[disturbances]`` (none for the thesis phases). Off: the plain, unchanged step.
    sensing:
        GNSS and heading errors with the observer in the loop (:class:`asvdock.model.sensing.Sensing` or a
        mapping of its fields); ``None`` uses the phase's ``[sensing]`` (none for the thesis phases). On,
        the observations (:meth:`observations`) and the state a controller reads (:meth:`seen_state`) are
        the estimate's (:class:`asvdock.sim.estimate.Estimate`); rewards, contact, termination, ``info``'s
        state and the metrics stay the truth's. Off: the true state is seen, the step unchanged.
    """

    def __init__(
        self,
        phase: Phase,
        num_vessels: int,
        vessel: VesselParams | None = None,
        current: tuple[float, float] | None = None,
        harbours: Sequence[Harbour] | None = None,
        disturbances: Disturbances | dict | None = None,
        sensing: Sensing | dict | None = None,
    ) -> None:
        if num_vessels < 1:
            raise ValueError(f"num_vessels must be at least 1, got {num_vessels}")
        self.phase = phase
        self.vessel = vessel or load_vessel()
        self.harbours = _checked_harbours(phase, harbours)
        self.num_vessels = n = num_vessels
        self.harbour_index = np.zeros(n, dtype=np.int64)
        """Each vessel's harbour: an index into :attr:`harbours`."""
        self.berth_index = np.zeros(n, dtype=np.int64)
        """Each vessel's berth: an index into its harbour's berths."""
        self._target_poses = _per_berth(self.harbours, lambda harbour, berth: phase.target.pose_in(harbour, berth))
        """(H, B, 3): per harbour and berth, the target pose before the heading offset is drawn."""
        self._berth_poses = _per_berth(self.harbours, lambda harbour, berth: harbour.berths[berth].pose)
        """(H, B, 3): per harbour and berth, the berth pose."""
        self.fixed_current = None if current is None else _fixed_current(current)
        self.action_indices = phase.action_indices
        self.action_range = self.vessel.action_high - self.vessel.action_low
        self.observation_names = phase.observation_names
        # Column-major (N, 3) state: each of x, y, psi, u, v, r is a contiguous row in memory.
        self.eta = np.zeros((n, 3), order="F")
        self.nu_r = np.zeros((n, 3), order="F")
        self.target = np.asfortranarray(np.tile(phase.target_pose, (n, 1)))
        self.current_speed = np.zeros(n)
        self.current_direction = np.zeros(n)
        self.last_action = np.zeros((n, 5))
        """Last applied action, normalised to [-1, 1] per physical actuator."""
        self.action_change = np.zeros((n, 5))
        self.elapsed = np.zeros(n, dtype=np.int64)
        self.previous_d_d = np.zeros(n)
        self.previous_f_a = np.zeros(n)
        self.f_a_dot = np.zeros(n)
        self.scene = phase_scene(self.vessel, phase, self.harbours)
        if phase.fender_speed > 0 and not self.scene.single_convex:
            raise ValueError(
                f"phase {phase.name}: fenders (fender_speed) need one convex harbour without obstacles, "
                f"the quay being an edge line of it; got {', '.join(h.name for h in self.harbours)}"
            )
        if "near_0" in phase.observations and self.scene.vertices != WALL_VERTICES:
            raise ValueError(
                f"phase {phase.name}: the wall inputs observe {WALL_VERTICES} safety-hull vertices, "
                f"the vessel's safety hull has {self.scene.vertices}"
            )
        self.reward = PhaseReward(phase.reward, self.harbours[0].speed_limit)
        self.measurements: Measurements | None = None
        self._vertex_gaps: tuple[np.ndarray, np.ndarray] | None = None
        self._action_shape = (n, len(self.action_indices))
        self._rate_penalty = "action_change" in self.reward.inputs
        self._shield: ActionFilter | None = None
        self._replay_states = np.asarray(phase.start.replay_states).reshape(-1, 6)
        self._replay_currents = np.asarray(phase.start.replay_currents).reshape(-1, 2)
        self._replay_targets = np.asarray(phase.start.replay_targets).reshape(-1, 3)
        v = self.vessel
        self._vessel_arrays = (v.action_mean, v.action_scale, v.thrust_matrix, float(v.time_step))
        self.plant_factors = nominal_factors(n)
        """Each vessel's drawn model error (:class:`~asvdock.model.plant.PlantFactors`; nominal without the
        vessel's ``uncertainty``)."""
        self.plant = nominal_plant(v, n)
        """Each vessel's dynamics (:class:`~asvdock.model.plant.Plant`), drawn at its episode's reset."""
        self.thrust_force = np.zeros((n, 3))
        """Forces f1, f2, f3 [kN] each vessel's thrusters delivered last step (0 at an episode's start)."""
        self._has_current = False
        self._setup_disturbances(disturbances_from(disturbances) or phase.disturbances)
        self._setup_sensing(sensing_from(sensing) or phase.sensing)

    def _setup_sensing(self, sensing: Sensing | None) -> None:
        """Hold the sensors and the observer (:class:`~asvdock.model.sensing.Navigation`) and the
        :class:`~asvdock.sim.estimate.Estimate` the vessels are seen by, where sensing is on."""
        on = sensing is not None and sensing.active
        self.navigation = Navigation(sensing, self.vessel, self.num_vessels) if on else None
        self.estimate = Estimate(self) if on else None

    def _setup_disturbances(self, disturbances: Disturbances | None) -> None:
        """Hold the disturbance settings and, where on, their per-vessel states (docs/model.md)."""
        off = disturbances is None or not disturbances.active
        self.disturbances = None if off else disturbances
        self._has_loads = not off and disturbances.has_loads
        self._no_loads = np.zeros((1, 3))
        if off:
            return
        n, d, h = self.num_vessels, disturbances, float(self.vessel.time_step)
        length, beam = hull_dimensions(self.vessel.hull)
        self._dimensions = (length, beam, *windage_areas(length, beam))
        self._gust_correlation, self._gust_gain = gauss_markov_coefficients(h, d.gust_time_constant, 1.0)
        a, b = gauss_markov_coefficients(h, d.current_time_constant, d.current_sigma)
        self._drift_coefficients = (a, np.full(n, b))
        self.gust = np.zeros(n)
        """Gust of each vessel's wind speed [m/s] (Gauss-Markov about 0; the wind is ``max(V_w + gust, 0)``)."""
        self.current_drift = np.zeros(n)
        """Deviation of each vessel's current speed from its episode's mean [m/s] (Gauss-Markov)."""
        self.current_mean = np.zeros(n)
        """Each episode's mean current speed [m/s]; :attr:`current_speed` is the present one."""
        self.conditions = {name: np.full(n, lowest(getattr(d, name))) for name in DRAWN_KEYS}
        """Each episode's wind speed V_w [m/s], wind direction [rad], gust sigma [m/s], Hs [m] and wave direction
        [rad] (:data:`~asvdock.model.disturbances.DRAWN_KEYS`): the settings, or their per-episode draws."""
        self._gust_input = np.zeros(n)
        self._wind_unit, self._wave_unit = np.zeros((n, 2)), np.zeros((n, 2))
        self._update_conditions(np.arange(n))
        self.wind_speed = self.conditions["wind_speed"].copy()
        """Each vessel's present wind speed [m/s]."""
        self.environment_loads = np.zeros((n, 3))
        """tau_env [kN, kN, kNm] of the last step, in the body frame."""
        self._noise: np.random.Generator | None = None

    def _update_conditions(self, indices: np.ndarray) -> None:
        """The derived per-vessel arrays of :attr:`conditions` for episodes ``indices``: the gusts' input gain
        ``b = sigma sqrt(1 - a^2)`` and the unit vectors of the wind and wave directions."""
        self._gust_input[indices] = self.conditions["gust_sigma"][indices] * self._gust_gain
        for name, unit in (("wind_direction", self._wind_unit), ("wave_direction", self._wave_unit)):
            held = np.empty((len(indices), 2))
            unit_vectors(self.conditions[name][indices], held)
            unit[indices] = held

    # ------------------------------------------------------------------ resets
    def reset(
        self,
        rng: np.random.Generator,
        indices: np.ndarray | None = None,
        states: np.ndarray | None = None,
        targets: np.ndarray | None = None,
        harbours: object = None,
        berths: object = None,
    ) -> np.ndarray:
        """Start episodes for ``indices`` (default: all); returns their observations.

        ``states`` ``(n, 6)`` = [x, y, psi, u, v, r] fixes the start (velocity
        relative to the water); otherwise it is drawn from the phase's start
        distribution. ``targets`` ``(n, 3)`` overrides the target pose. ``harbours`` and ``berths``
        (a name or index, or one per episode) place the episodes (:meth:`places`).
        """
        indices = np.arange(self.num_vessels) if indices is None else np.asarray(indices)
        n = len(indices)
        harbour_index, berth_index = self.places(rng, n, harbours, berths)
        self.harbour_index[indices], self.berth_index[indices] = harbour_index, berth_index
        if states is None:
            eta, nu_r, target, speed, direction = self.sample_starts(rng, n, targets, harbour_index, berth_index)
        else:
            bad = np.flatnonzero(~np.isfinite(states).all(axis=1))
            if len(bad):
                row = [float(v) for v in states[bad[0]]]
                raise ValueError(f"start state {int(bad[0])} contains NaN or infinity: {row}")
            eta, nu_r = states[:, :3].copy(), states[:, 3:].copy()
            eta[:, 2] = wrap_angle(eta[:, 2])
            target = self._targets(rng, harbour_index, berth_index) if targets is None else targets
            speed, direction = self._currents(rng, n)
        self.eta[indices], self.nu_r[indices], self.target[indices] = eta, nu_r, target
        self.current_speed[indices], self.current_direction[indices] = speed, direction
        self.last_action[indices] = 0.0
        self.action_change[indices] = 0.0
        self.elapsed[indices] = 0
        self.f_a_dot[indices] = 0.0
        if self._shield is not None:
            self._shield.reset(indices)
        if self.disturbances is not None:
            self._reset_disturbances(rng, indices)
        self.thrust_force[indices] = 0.0
        if self.vessel.uncertainty is not None:
            self._draw_plant(rng, indices)
        self._has_current = bool(np.any(self.current_speed))
        self._update_measurements(indices if n < self.num_vessels else None)
        m = self.measurements
        self.previous_d_d[indices] = m.d_d[indices]
        if m.f_a is not None:
            self.previous_f_a[indices] = m.f_a[indices]
        if self.navigation is not None:
            self.navigation.reset(rng, indices, self.eta[indices], m.nu[indices])
            self.estimate.start(indices)
        return self.observations()[indices]

    def _reset_disturbances(self, rng: np.random.Generator, indices: np.ndarray) -> None:
        """New episodes ``indices``: their drawn settings (:attr:`conditions`, uniformly in each range, in the
        order of :data:`~asvdock.model.disturbances.DRAWN_KEYS`), their gust and current processes drawn from
        the stationary distributions, and (on a full reset, or the first) the generator of the steps' noise
        seeded from ``rng``."""
        d, n = self.disturbances, len(indices)
        if self._noise is None or n == self.num_vessels:
            self._noise = np.random.default_rng(rng.integers(2**63))
        if d.drawn:
            for name in d.drawn:
                self.conditions[name][indices] = rng.uniform(*getattr(d, name), size=n)
            self._update_conditions(indices)
        self.current_mean[indices] = self.current_speed[indices]
        if d.has_gusts:
            self.gust[indices] = self.conditions["gust_sigma"][indices] * rng.standard_normal(n)
        self.wind_speed[indices] = np.maximum(self.conditions["wind_speed"][indices] + self.gust[indices], 0.0)
        if d.current_sigma > 0:
            self.current_drift[indices] = d.current_sigma * rng.standard_normal(n)
            self.current_speed[indices] = np.maximum(self.current_mean[indices] + self.current_drift[indices], 0.0)

    def _draw_plant(self, rng: np.random.Generator, indices: np.ndarray) -> None:
        """New episodes ``indices``: their plant drawn from the vessel's ``uncertainty`` with ``rng``, after
        every other draw of the reset (so that the starts and disturbances are those of the nominal plant)."""
        factors = draw_factors(self.vessel.uncertainty, rng, len(indices))
        for held, drawn in zip(self.plant_factors, factors, strict=True):
            held[indices] = drawn
        for held, drawn in zip(self.plant, plant_of(self.vessel, factors), strict=True):
            held[indices] = drawn

    def _disturb(self) -> np.ndarray:
        """Advance the gust and current processes one step and return tau_env ``(N, 3)`` of the present state."""
        d = self.disturbances
        gusty, drifting = d.has_gusts, d.current_sigma > 0
        if gusty or drifting:
            noise = self._noise.standard_normal((gusty + drifting, self.num_vessels))
        if gusty:
            wind = self.conditions["wind_speed"]
            gauss_markov_clipped(self.gust, self._gust_correlation, self._gust_input, noise[0], wind, self.wind_speed)
        if drifting:
            drift = self._drift_coefficients
            gauss_markov_clipped(self.current_drift, *drift, noise[-1], self.current_mean, self.current_speed)
            self._has_current = True
        if self._has_loads:
            environment_loads(
                self.eta,
                self.nu_r,
                self.current_speed,
                self.current_direction,
                d.has_wind,
                self.wind_speed,
                self._wind_unit,
                self.conditions["wave_height"],
                self._wave_unit,
                self._dimensions,
                self.environment_loads,
            )
            return self.environment_loads
        return self._no_loads

    def unmodelled_loads(self) -> np.ndarray:
        """``tau_env + D nu_c^b`` (N, 3) [kN, kN, kNm], body frame: the loads of wind, waves (:attr:`environment_loads`
        of the last step) and current that the nominal model over ground ``M nu' + D nu = tau`` lacks, what the
        thrusters must counter to hold a vessel still (the observer's bias times M, docs/model.md)."""
        loads = self.environment_loads.copy() if self._has_loads else np.zeros((self.num_vessels, 3))
        if self._has_current:
            current = current_in_body(self.eta[:, 2], self.current_speed, self.current_direction)
            loads += current @ self.vessel.damping.T
        return loads

    def places(
        self, rng: np.random.Generator, n: int, harbours: object = None, berths: object = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Harbour and berth indices ``(n,)`` of n new episodes.

        ``harbours``: a harbour name or index into :attr:`harbours`, or one per episode; default drawn
        uniformly where the simulator holds several (nothing is drawn where it holds one).
        ``berths``: a berth name or index of each episode's harbour, or one per episode; default the
        phase's target berth, drawn uniformly per episode for ``berth = "any"``.
        """
        if harbours is None:
            harbour_index = np.zeros(n, dtype=np.int64)
            if len(self.harbours) > 1:
                harbour_index = rng.integers(len(self.harbours), size=n)
        else:
            names = [harbour.name for harbour in self.harbours]
            harbour_index = np.array([_index_of(value, names, "harbour") for value in _per_episode(harbours, n)])
        if berths is not None:
            chosen = _per_episode(berths, n)
            return harbour_index, np.array(
                [self.harbours[k].berth_index(_plain(b)) for k, b in zip(harbour_index, chosen, strict=True)],
                dtype=np.int64,
            )
        berth_index = np.zeros(n, dtype=np.int64)
        for k, harbour in enumerate(self.harbours):
            rows = np.flatnonzero(harbour_index == k)
            choices = self.phase.target.berth_choices(harbour)
            berth_index[rows] = choices[rng.integers(len(choices), size=len(rows))] if len(choices) > 1 else choices[0]
        return harbour_index, berth_index

    def _targets(self, rng: np.random.Generator, harbour_index: np.ndarray, berth_index: np.ndarray) -> np.ndarray:
        target = self._target_poses[harbour_index, berth_index]
        offsets = np.asarray(self.phase.start.target_heading_offsets)
        target[:, 2] = wrap_angle(target[:, 2] + offsets[rng.integers(len(offsets), size=len(target))])
        return target

    def _currents(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self.fixed_current is not None:
            speed, direction = self.fixed_current
            if isinstance(direction, tuple):
                return np.full(n, speed), rng.uniform(*direction, size=n)
            return np.full(n, speed), np.full(n, direction)
        start = self.phase.start
        return rng.uniform(*start.current_speed, size=n), rng.uniform(*start.current_direction, size=n)

    def sample_starts(
        self,
        rng: np.random.Generator,
        n: int,
        targets: np.ndarray | None = None,
        harbours: np.ndarray | None = None,
        berths: np.ndarray | None = None,
    ) -> tuple[np.ndarray, ...]:
        """Draw n valid start states (spec section 7): ``eta, nu_r, target, current_speed, current_direction``.

        ``harbours``, ``berths``: the starts' harbour and berth indices (default: :meth:`places`).
        Starts in contact (l = 1) are redrawn, and so are sea starts that full
        astern cannot stop safely when the phase asks for admissible braking, and
        starts the contact shield cannot keep clear when it asks for recoverable ones.
        """
        if harbours is None or berths is None:
            harbours, berths = self.places(rng, n)
        eta, nu_r = np.zeros((n, 3)), np.zeros((n, 3))
        target = self._targets(rng, harbours, berths) if targets is None else np.array(targets, dtype=float)
        drawn_speed, drawn_direction = self._currents(rng, n)
        speed, direction = drawn_speed.copy(), drawn_direction.copy()
        frame, sea = self._start_references(harbours, berths)
        pending = np.arange(n)
        for _ in range(MAX_REDRAWS):
            current = (drawn_speed[pending], drawn_direction[pending])
            place = (harbours[pending], frame[pending], sea[pending])
            drawn = self._draw(rng, target[pending], current, replay_targets=targets is None, place=place)
            eta[pending], nu_r[pending], target[pending], speed[pending], direction[pending] = drawn
            valid = self.valid_starts(
                eta[pending], nu_r[pending], speed[pending], direction[pending], rng, harbours[pending]
            )
            pending = pending[~valid]
            if len(pending) == 0:
                return eta, nu_r, target, speed, direction
        raise RuntimeError(f"phase {self.phase.name}: no valid start found in {MAX_REDRAWS} draws; check [start]")

    def _start_references(self, harbours: np.ndarray, berths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per start, the heading [rad] of the start offsets' frame and of the sea starts' heading range
        (``offset_frame``, ``sea_heading_reference``): 0 for north, else the berth's or the entrance's."""
        start = self.phase.start
        berth_heading = self._berth_poses[harbours, berths, 2]
        frame = berth_heading if start.offset_frame == "berth" else np.zeros(len(harbours))
        if start.sea_heading_reference == "berth":
            return frame, berth_heading
        if start.sea_heading_reference == "entrance":
            return frame, np.array([self.harbours[k].entrance_heading for k in harbours], dtype=float)
        return frame, np.zeros(len(harbours))

    def _draw(
        self,
        rng: np.random.Generator,
        target: np.ndarray,
        current: tuple[np.ndarray, np.ndarray],
        replay_targets: bool = True,
        place: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, ...]:
        """One draw of ``eta, nu_r, target, current_speed, current_direction`` for each target (``current``
        as drawn, ``place`` = harbour index, offset frame heading and sea heading reference of each,
        :meth:`_start_references`, by default those of the first harbour's first berth); a replayed start
        takes its recorded target where the phase keeps it and ``replay_targets`` (false: the caller fixed
        the targets)."""
        start, n = self.phase.start, len(target)
        if place is None:
            first = np.zeros(n, dtype=np.int64)
            place = (first, *self._start_references(first, first))
        harbours, frame, sea = place
        target = target.copy()
        eta = np.empty((n, 3))
        if start.offset_frame == "berth":
            along, across = rng.uniform(*start.x, size=n), rng.uniform(*start.y, size=n)
            c, s = np.cos(frame), np.sin(frame)
            eta[:, 0] = target[:, 0] + (c * along - s * across)
            eta[:, 1] = target[:, 1] + (s * along + c * across)
        else:
            eta[:, 0] = target[:, 0] + rng.uniform(*start.x, size=n)
            eta[:, 1] = target[:, 1] + rng.uniform(*start.y, size=n)
        eta[:, 2] = wrap_angle(target[:, 2] + rng.uniform(*start.psi, size=n))
        speed = rng.uniform(*start.surge, size=n)
        if start.near_fraction > 0:
            near = rng.random(n) < start.near_fraction
            eta[near, :2] = target[near, :2] + rng.uniform(*start.near_offset, size=(int(near.sum()), 2))
        at_sea = np.zeros(n, dtype=bool)
        if start.sea_surge is not None:
            _, in_zone = self.scene.contact_and_zone_at(eta, harbours)
            at_sea = ~in_zone
            low, high = start.sea_heading
            eta[at_sea, 2] = wrap_angle(rng.uniform(sea[at_sea] + low, sea[at_sea] + high))
            speed[at_sea] = rng.uniform(*start.sea_surge, size=int(at_sea.sum()))
        ahead = np.cos(eta[:, 2]) * (target[:, 0] - eta[:, 0]) + np.sin(eta[:, 2]) * (target[:, 1] - eta[:, 1])
        nu_r = np.zeros((n, 3))
        nu_r[:, 0] = np.where((ahead >= 0) | at_sea, speed, -speed)  # ships from sea move ahead (spec 7)
        current_speed, current_direction = current[0].copy(), current[1].copy()
        if start.replay_fraction > 0:
            self._replay(rng, eta, nu_r, current_speed, current_direction, target if replay_targets else None)
        return eta, nu_r, target, current_speed, current_direction

    def _replay(
        self,
        rng: np.random.Generator,
        eta: np.ndarray,
        nu_r: np.ndarray,
        current_speed: np.ndarray,
        current_direction: np.ndarray,
        target: np.ndarray | None,
    ) -> None:
        """Replace a ``replay_fraction`` of the draws by jittered rows of the phase's ``replay_states``, their
        current by the recorded one where the phase keeps it (unless the simulator fixes the current), and
        their ``target`` by the recorded one where the phase keeps it (``target`` None: left alone)."""
        start = self.phase.start
        chosen = np.flatnonzero(rng.random(len(eta)) < start.replay_fraction)
        rows = rng.integers(len(self._replay_states), size=len(chosen))
        states = self._replay_states[rows]
        position, heading = start.replay_jitter
        eta[chosen, :2] = states[:, :2] + rng.uniform(-position, position, size=(len(chosen), 2))
        eta[chosen, 2] = wrap_angle(states[:, 2] + rng.uniform(-heading, heading, size=len(chosen)))
        nu_r[chosen] = states[:, 3:]
        if len(self._replay_currents) and self.fixed_current is None:
            current_speed[chosen], current_direction[chosen] = self._replay_currents[rows].T
        if len(self._replay_targets) and target is not None:
            target[chosen] = self._replay_targets[rows]

    def valid_starts(
        self,
        eta: np.ndarray,
        nu_r: np.ndarray,
        speed: np.ndarray,
        direction: np.ndarray,
        rng: np.random.Generator,
        harbours: np.ndarray | None = None,
    ) -> np.ndarray:
        """``(M,)``: True where the phase's start rules keep a drawn start (:meth:`sample_starts` redraws
        the others): no contact, and the phase's admissible-braking, recoverable and share rules (``rng``
        draws the shares of ``harbour_keep`` and ``open_keep``); ``harbours``: each start's harbour index
        (default: the first)."""
        start = self.phase.start
        if start.sea_surge is None:
            valid = ~self.scene.contact(eta, harbours)
        else:
            # A sea start whose redrawn heading put its whole hull inside the harbour is not one.
            contact, in_zone = self.scene.contact_and_zone_at(eta, harbours)
            valid = ~contact & ~(in_zone & (np.abs(nu_r[:, 0]) > start.surge[1]))
            if start.harbour_keep < 1.0:
                valid &= ~in_zone | (rng.random(len(eta)) < start.harbour_keep)
        if start.open_keep < 1.0:
            clear = self.scene.clearance(eta, harbours) <= start.open_clearance
            valid &= clear | (rng.random(len(eta)) < start.open_keep)
        if start.admissible_braking:
            valid &= self.brakes_safely(eta, nu_r, speed, direction, harbours)
        if start.recoverable:
            valid &= self._required_shield().recoverable(eta, nu_r, speed, direction, harbours)
        return valid

    @property
    def needs_shield(self) -> bool:
        """True if the phase filters its actions (``shielded``), rewards them by the shield (the ``shield``
        term) or keeps only ``recoverable`` starts: then :meth:`attach_shield` must give it one."""
        phase = self.phase
        return phase.shielded or "unsafe" in self.reward.inputs or phase.start.recoverable

    def attach_shield(self, shield: ActionFilter) -> None:
        """Give the simulator the safety filter its phase needs (:attr:`needs_shield`); built on this
        simulator, e.g. ``asvdock.safety.ContactShield(sim)``. The simulator never builds one itself."""
        self._shield = shield

    def _required_shield(self) -> ActionFilter:
        if self._shield is None:
            raise ValueError(
                f"phase {self.phase.name} needs a contact shield (shielded, the shield reward term or recoverable "
                "starts): build the simulator with asvdock.safety.shielded_simulator"
            )
        return self._shield

    def brakes_safely(
        self,
        eta: np.ndarray,
        nu_r: np.ndarray,
        speed: np.ndarray,
        direction: np.ndarray,
        harbours: np.ndarray | None = None,
    ) -> np.ndarray:
        """True where holding full astern (f1 = f2 = min, alpha = 0, f3 = 0) stops the vessel
        (surge < 0.05 m/s) without contact and without exceeding the speed limit inside the harbour
        (less the phase's ``admissible_margin``); ``harbours``: each vessel's harbour index."""
        limit = self.harbours[0].speed_limit - self.phase.start.admissible_margin
        action = np.zeros((len(eta), 5))
        action[:, :2] = self.vessel.action_low[:2]
        tau = thrust(self.vessel, action)
        stopped = np.zeros(len(eta), dtype=bool)
        failed = np.zeros(len(eta), dtype=bool)
        for _ in range(BRAKING_HORIZON):
            surge = velocity_over_ground(nu_r, eta[:, 2], (speed, direction))[:, 0]
            stopped |= ~failed & (surge < BRAKING_STOP_SPEED)
            contact, in_zone = self.scene.contact_and_zone_at(eta, harbours)
            failed |= ~stopped & (contact | (in_zone & (surge > limit)))
            if np.all(stopped | failed):
                break
            eta, nu_r = euler_step(self.vessel, eta, nu_r, tau, (speed, direction))
        return stopped & ~failed

    # ------------------------------------------------------------------- steps
    def physical_action(self, action: np.ndarray) -> np.ndarray:
        """Map policy actions ``(M, k)`` in [-1, 1] (saturated) to physical ``[f1, f2, f3, a1, a2]`` ``(M, 5)``
        (M = N for the vessels; any M for predictions)."""
        action = np.asarray(action, dtype=float)
        if action.ndim != 2 or action.shape[1] != self._action_shape[1]:
            raise ValueError(f"action must have shape (M, {self._action_shape[1]}), got {action.shape}")
        physical = np.empty((len(action), 5))
        mean, scale = self.vessel.action_mean, self.vessel.action_scale
        self._raise_if_bad(action, _map_actions(action, self.action_indices, mean, scale, physical))
        return physical

    def _checked(self, action: np.ndarray) -> np.ndarray:
        action = np.asarray(action, dtype=float)
        if action.shape != self._action_shape:
            raise ValueError(f"action must have shape {self._action_shape}, got {action.shape}")
        return action

    def _raise_if_bad(self, action: np.ndarray, bad: int) -> None:
        """Raise ``ValueError`` naming the entry if ``bad`` (a flat index into ``action``) is >= 0."""
        if bad >= 0:
            row, column = divmod(bad, action.shape[1])
            raise ValueError(
                f"action contains {action[row, column]} at vessel {row}, entry {column} ({self.phase.actions[column]})"
            )

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every vessel one step of h seconds.

        Returns ``observations (N, d), reward (N,), terminated (N,), elapsed (N,), info`` where
        ``info`` holds every reward component and the quantities named in the env docs.
        """
        action = self._checked(action)
        unsafe = None
        if self.phase.shielded:
            action, unsafe = self._required_shield().filtered(action)
        elif "unsafe" in self.reward.inputs:
            unsafe = ~self._required_shield().stops_safely(action)
        physical = np.empty((self.num_vessels, 5))
        state = (self.eta, self.nu_r, self.elapsed)
        loads = self._no_loads
        if self.disturbances is not None:
            self._raise_if_bad(action, _first_non_finite(action))  # before the processes advance
            loads = self._disturb()
        current = (self.current_speed, self.current_direction)  # zero speed: no current
        bad = _advance(
            action,
            self.action_indices,
            self._vessel_arrays,
            (self.plant, self.thrust_force),
            current,
            state,
            self.last_action,
            self.action_change,
            physical,
            loads,
            self._has_loads,
        )
        self._raise_if_bad(action, bad)
        if self.navigation is not None:
            self.navigation.step(physical, self.eta)
        self._update_measurements()
        m = self.measurements
        d_d_dot = (m.d_d - self.previous_d_d) / self.vessel.time_step
        self.previous_d_d = m.d_d
        if m.f_a is not None:
            self.f_a_dot = (m.f_a - self.previous_f_a) / self.vessel.time_step
            self.previous_f_a = m.f_a
        change = self.action_change * self.vessel.action_scale if self._rate_penalty else None
        inputs = m.reward_inputs(d_d_dot)
        inputs.update(action_change=change, action_range=self.action_range, unsafe=unsafe)
        reward, parts = self.reward.evaluate(inputs)
        info = {
            **parts,
            "d_d": m.d_d,
            "d_d_dot": d_d_dot,
            "psi_tilde": m.psi_tilde,
            "l": m.l,
            "h": m.h,
            "d_obs": m.d_obs,
            "eta": self.eta.copy(),
            "nu": m.nu.copy(),
            "action": physical,
        }
        if m.f_a is not None:
            info["f_a"] = m.f_a
        if m.fender is not None:
            info["fender"] = m.fender.copy()
        if self.estimate is not None:
            self.estimate.advance(self.vessel.time_step)
            info.update(self._estimate_info())
        return self.observations(), reward, m.l > 0.5, self.elapsed.copy(), info

    def _estimate_info(self) -> dict[str, np.ndarray]:
        """``info``'s estimate entries: ``estimate_eta`` [m, m, rad], ``estimate_nu`` [m/s, m/s, rad/s] (N, 3),
        ``estimate_error_m`` (N,) the distance [m] of the estimated position from the true one,
        ``estimate_heading_error`` (N,) [rad] (estimate less truth, wrapped), both taken in the navigation's step
        (:attr:`~asvdock.model.sensing.Navigation.error`), ``gnss_dropout`` (N,) bool."""
        nav = self.navigation
        return {
            "estimate_eta": nav.eta_hat.copy(),
            "estimate_nu": nav.nu_hat.copy(),
            "estimate_error_m": nav.error[0],
            "estimate_heading_error": nav.error[1],
            "gnss_dropout": nav.dropout.copy(),
        }

    def seen_state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(eta, nu)`` (N, 3) a state-based controller reads: the estimate with sensing on, else the true pose
        and velocity over ground [m, m, rad, m/s, m/s, rad/s] (copies)."""
        if self.estimate is not None:
            return self.estimate.eta.copy(), self.estimate.nu.copy()
        return self.eta.copy(), self.measurements.nu.copy()

    def _update_measurements(self, indices: np.ndarray | None = None) -> None:
        """Measure every vessel, or only ``indices`` (after a partial reset)."""
        self._vertex_gaps = None
        if indices is None or self.measurements is None:
            current = (self.current_speed, self.current_direction) if self._has_current else (0.0, 0.0)
            nu = velocity_over_ground(self.nu_r, self.eta[:, 2], current)
            self.measurements = self.scene.measure(self.eta, nu, self.target, self.harbour_index)
            self.soften_quay_contacts(self.measurements, self.eta)
            return
        current = (self.current_speed[indices], self.current_direction[indices])
        nu = velocity_over_ground(self.nu_r[indices], self.eta[indices, 2], current)
        fresh = self.scene.measure(self.eta[indices], nu, self.target[indices], self.harbour_index[indices])
        m = self.measurements
        if m.nu is self.nu_r:  # measured without current: do not write into the state
            m.nu = m.nu.copy()
        m.table[:, indices] = fresh.table  # every field but nu and f_a is a row of the table
        m.nu[indices] = fresh.nu
        if fresh.f_a is not None:
            m.f_a[indices] = fresh.f_a
        if m.fender is not None:  # a fresh start is never in contact (redrawn)
            m.fender[indices] = False

    def soften_quay_contacts(self, m: Measurements, eta: np.ndarray) -> None:
        """With fenders on the quay (:attr:`Phase.fender_speed`), clear ``l`` of the vessels at poses ``eta``
        (n, 3), the n vessels ``m`` measures, whose contact is a fender touch (:meth:`Scene.fender_touch`) and
        mark them in ``m.fender``."""
        if self.phase.fender_speed <= 0.0:
            return
        m.fender = np.zeros(len(eta), dtype=bool)
        touching = np.flatnonzero(m.l > 0.5)
        if len(touching):
            soft = touching[self.scene.fender_touch(eta[touching], m.nu[touching], self.phase.fender_speed)]
            m.l[soft] = 0.0
            m.fender[soft] = True

    def observations(self) -> np.ndarray:
        """Raw observations ``(N, d)``: the phase's features (asvdock.sim.observations), in its order, of the
        true state or, with sensing on, of the estimate (:class:`~asvdock.sim.estimate.Estimate`)."""
        return fill_observations(self.estimate or self, self.observation_names)

    def vertex_gaps(self) -> tuple[np.ndarray, np.ndarray]:
        """Each safety-hull vertex's signed distance [m] to its closest docking-area edge and its speed [m/s]
        towards it ``(N, K)`` now (:meth:`~asvdock.model.scene.Scene.vertex_gaps`; computed once per step)."""
        if self._vertex_gaps is None:
            self._vertex_gaps = self.scene.vertex_gaps(self.eta, self.measurements.nu, self.harbour_index)
        return self._vertex_gaps
