"""The batched docking simulator: N vessels in one harbour, one learning phase.

This is the single physics core behind every environment (the single
``DockingEnv`` is this core with N = 1). All arrays have the vessel as their
first axis; nothing loops over vessels in Python: a step is three compiled
(numba) loops over the vessels, ``_advance`` (actions, thrust, Euler step),
``_measure_vessels`` (spec 4) and the reward pass of :class:`asvdock.rewards.PhaseReward`,
so that one vessel costs microseconds and N vessels stay one call.

Units: metres, seconds, radians, kN. Start velocities are relative to the water
(equal to over ground without current); observations use velocity over ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from asvdock.geometry import body_to_world, polygon_area, rotation_2d, signed_distances, wrap_angle, wrap_scalar
from asvdock.phases import SPEED_LOG_OBSERVATIONS, WALL_OBSERVATIONS, WALL_RANGE, ZONE_RANGE, Phase, near_field_of
from asvdock.rewards import PhaseReward
from asvdock.vessel import VesselParams, euler_step, euler_step_of, load_vessel, thrust, thrust_of, velocity_over_ground

if TYPE_CHECKING:
    from asvdock.shield import ContactShield

BRAKING_STOP_SPEED = 0.05  # [m/s] surge at which a braking sea start counts as stopped (spec 7)
BRAKING_HORIZON = 600  # [steps] longest braking simulated for the admissibility test
MAX_REDRAWS = 1000


@dataclass(slots=True)
class Measurements:
    """Everything observed of N vessels at one instant (spec section 4); all ``(N,)`` unless noted."""

    x_tilde: np.ndarray
    y_tilde: np.ndarray
    psi_tilde: np.ndarray
    d_d: np.ndarray
    nu: np.ndarray
    """(N, 3): body velocity over ground [m/s, m/s, rad/s]."""
    l: np.ndarray  # noqa: E741 - the thesis's name
    h: np.ndarray
    d_obs: np.ndarray
    psi_tilde_obs: np.ndarray
    f_a: np.ndarray | None
    zone_gap: np.ndarray | None = None
    """How far [m] the safety hull is outside the harbour S_h (0 when h = 1): the largest
    distance of a hull vertex beyond a harbour line (at most that vertex's distance to S_h).
    Computed only for phases with the r_u term."""
    hull_closing: np.ndarray | None = None
    """Speed [m/s] at which the safety-hull vertex closest to an obstacle (the one of d_obs) moves towards
    that docking-area edge, yaw included (negative: away); read by r_brake_hull."""
    table: np.ndarray | None = None
    """(rows of ``_MEASURED``, N): the array the fields other than ``nu`` and ``f_a`` are rows of."""
    fender: np.ndarray | None = None
    """(N,) bool: True where the safety hull rests on the quay's fenders, a contact that is not one
    (``l = 0``; :attr:`Phase.fender_speed`); None where the quay has no fenders."""

    def reward_inputs(self, d_d_dot: np.ndarray) -> dict[str, np.ndarray | None]:
        """The quantities :func:`asvdock.rewards.reward_components` reads, with the approach speed [m/s]."""
        return {
            "l": self.l,
            "h": self.h,
            "d_obs": self.d_obs,
            "d_d": self.d_d,
            "psi_tilde": self.psi_tilde,
            "d_d_dot": d_d_dot,
            "u": self.nu[:, 0],
            "zone_gap": self.zone_gap,
            "f_a": self.f_a,
            "v": self.nu[:, 1],
            "psi_tilde_obs": self.psi_tilde_obs,
            "hull_closing": self.hull_closing,
        }


OVERLAP_TOLERANCE = 1e-10  # [m] as geometry._EDGE_TOLERANCE: how collinear edges are counted once


class Scene:
    """Precomputed geometry of one vessel in one harbour, for fast batched measurements.

    Every signed distance from a safety-hull vertex ``k`` to an edge line ``j`` of
    the docking area or speed zone is linear in ``q = [1, x, y, cos psi, sin psi]``:
    ``b_j - a_j . (p + R(psi) h_k) = T[:, j, k] . q``. One matrix product
    ``(m K, 5) @ (5, N)`` therefore gives all of them (spec section 4); the
    vessel is the last axis so that the reductions over lines and vertices are
    elementwise passes over contiguous rows.

    The overlap ``f_a`` is computed in the frame of the berth rectangle, where
    it is the box ``|x| <= L/2, |y| <= W/2``: by Green's theorem its area is half
    the sum of ``x dy - y dx`` over the hull's edges clipped to the box (each
    edge ``Q + t D`` contributes ``(t_1 - t_0) (Q x D)``) and over the box's edges
    clipped to the hull (each contributes ``(t_1 - t_0) W L / 2``), exactly as
    :func:`geometry.convex_intersection_area` does for general polygons.
    """

    def __init__(self, vessel: VesselParams, phase: Phase) -> None:
        self.vessel, self.phase = vessel, phase
        harbour = phase.harbour
        area, zone = harbour.docking_area, harbour.speed_zone
        hull = vessel.safety_hull
        self.vertices = len(hull)
        self.area_lines = len(area.b)
        self.area_rows = self.area_lines * self.vertices
        lines_A = np.vstack([area.A, zone.A])
        lines_b = np.concatenate([area.b, zone.b])
        hx, hy = hull[:, 0], hull[:, 1]
        a0, a1 = lines_A[:, :1], lines_A[:, 1:]
        self.distance_map = np.stack(
            [
                np.repeat(lines_b[:, None], len(hx), axis=1),
                np.repeat(-a0, len(hx), axis=1),
                np.repeat(-a1, len(hx), axis=1),
                -(a0 * hx + a1 * hy),
                -(a1 * hx - a0 * hy),
            ]
        ).reshape(5, -1)
        """T (5, m K): line-major, then vertex."""
        self.lines_A = lines_A
        self.hull_x, self.hull_y = hx.copy(), hy.copy()
        self.hull_scaled_normals = vessel.safety_hull_A / vessel.safety_hull_b[:, None]
        self.hull_area = float(polygon_area(hull))
        # Overlap: hull edges (start h_k, direction e_k) and lines (n_j . p <= b_j) in the body frame.
        edges = np.roll(hull, -1, axis=0) - hull
        self.edge_x, self.edge_y = edges[:, 0].copy(), edges[:, 1].copy()
        normals, offsets = vessel.safety_hull_A, vessel.safety_hull_b
        self.normal_x, self.normal_y = normals[:, 0].copy(), normals[:, 1].copy()
        self.normal_b = offsets.copy()
        self.half_length = harbour.berth_length / 2
        self.half_width = harbour.berth_width / 2
        berths = np.array([berth.pose[:2] for berth in harbour.berths])
        self.quay_lines = np.unique(np.argmin(area.b - berths @ area.A.T, axis=1))
        """Indices of the docking area's edges that are the quay: the edge closest to each berth."""

    def _least_distances(self, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Least signed distance [m] of a safety-hull vertex to the docking area's and to the speed zone's lines."""
        area, zone = np.empty(len(eta)), np.empty(len(eta))
        _least_distances(eta, self.distance_map, self.area_rows, area, zone)
        return area, zone

    def clearance(self, eta: np.ndarray) -> np.ndarray:
        """Least signed distance [m] of a safety-hull vertex to the docking area's lines (negative: contact)."""
        return self._least_distances(eta)[0]

    def fender_touch(self, eta: np.ndarray, nu: np.ndarray, fender_speed: float) -> np.ndarray:
        """True where vessels at ``eta`` with velocity over ground ``nu`` ``(N, 3)`` rest on the quay's
        fenders (:attr:`Phase.fender_speed`): some safety-hull vertex lies beyond the quay (the
        docking-area edge closest to a berth, :attr:`quay_lines`) and none beyond another edge, each
        vertex beyond the quay moves towards it at no more than ``fender_speed`` [m/s] (yaw included), and
        every vertex of the hull itself (the safety hull less its margin) is still inside the docking area.
        """
        area = self.phase.harbour.docking_area
        beyond = signed_distances(body_to_world(self.vessel.safety_hull, eta), area.A, area.b) < 0.0  # (N, K, m)
        closing = self.vertex_velocities(eta, nu) @ area.A.T  # (N, K, m): towards each edge
        quay = np.isin(np.arange(len(area.b)), self.quay_lines)
        crash = np.any(beyond & (~quay | (closing > fender_speed)), axis=(1, 2))
        return np.any(beyond, axis=(1, 2)) & ~crash & area.contains(body_to_world(self.vessel.hull, eta))

    def vertex_gaps(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For vessels at ``eta`` with velocity over ground ``nu`` ``(N, 3)``: each safety-hull vertex's
        signed distance [m] to its closest docking-area edge ``(N, K)`` (negative: beyond it), and the speed
        [m/s] at which it moves towards that edge ``(N, K)``, yaw included (the inputs of
        :data:`asvdock.phases.WALL_OBSERVATIONS`)."""
        q = np.stack([np.ones(len(eta)), eta[:, 0], eta[:, 1], np.cos(eta[:, 2]), np.sin(eta[:, 2])], axis=1)
        distances = (q @ self.distance_map[:, : self.area_rows]).reshape(len(eta), self.area_lines, self.vertices)
        closest = np.argmin(distances, axis=1)  # (N, K): the edge closest to each vertex
        gaps = np.take_along_axis(distances, closest[:, None, :], axis=1)[:, 0, :]
        normals = self.lines_A[: self.area_lines][closest]  # (N, K, 2): outward unit normals
        return gaps, np.sum(self.vertex_velocities(eta, nu) * normals, axis=-1)

    def vertex_velocities(self, eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """``(N, K, 2)``: each safety-hull vertex's velocity over ground [m/s] in NED, yaw included, for
        vessels at ``eta`` with body velocity over ground ``nu`` ``(N, 3)``."""
        body_velocity = np.stack(
            [nu[:, None, 0] - nu[:, None, 2] * self.hull_y, nu[:, None, 1] + nu[:, None, 2] * self.hull_x], axis=-1
        )
        return np.einsum("nij,nkj->nki", rotation_2d(eta[:, 2]), body_velocity)

    def contact(self, eta: np.ndarray) -> np.ndarray:
        """``l`` of vessels at ``eta``: True where a safety-hull vertex lies outside S_s."""
        return self.clearance(eta) < 0.0

    def contact_and_zone_at(self, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``l`` and ``h`` of vessels at ``eta``."""
        area, zone = self._least_distances(eta)
        return area < 0.0, zone >= 0.0

    def measure(self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray) -> Measurements:
        """Observed quantities of vessels at ``eta`` with velocity ``nu`` heading for ``target`` ``(N, 3)``.

        One compiled pass over the vessels (:func:`_measure_vessels`) computes them all.
        """
        table = np.empty((len(_MEASURED), len(eta)))
        _measure_vessels(
            eta,
            nu,
            target,
            self.distance_map,
            self.area_lines,
            self.vertices,
            self.lines_A,
            self.hull_x,
            self.hull_y,
            self.hull_scaled_normals,
            table,
        )
        return Measurements(
            x_tilde=table[0],
            y_tilde=table[1],
            psi_tilde=table[2],
            d_d=table[11],
            nu=nu,
            l=table[6],
            h=table[12],
            d_obs=table[7],
            psi_tilde_obs=table[8],
            f_a=self.overlap(eta, table[14], table[15], target) if self.phase.needs_overlap else None,
            zone_gap=table[13] if self.phase.needs_zone_gap else None,
            hull_closing=table[16],
            table=table,
        )

    def overlap(self, eta: np.ndarray, cos: np.ndarray, sin: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``f_a`` = area(S_b ∩ S_be) / area(S_b) ``(N,)`` for hulls at ``eta`` and berth rectangles on ``target``.

        ``cos``, ``sin`` are those of ``eta``'s heading. Equal to
        :func:`geometry.convex_intersection_area` divided by the hull area.
        """
        f_a = np.empty(len(eta))
        _overlap_vessels(
            eta,
            target,
            cos,
            sin,
            self.half_length,
            self.half_width,
            self.hull_x,
            self.hull_y,
            self.edge_x,
            self.edge_y,
            self.normal_x,
            self.normal_y,
            self.normal_b,
            self.hull_area,
            f_a,
        )
        return f_a


_MEASURED = (
    *("x_tilde", "y_tilde", "psi_tilde", "u", "v", "r", "l", "d_obs", "psi_tilde_obs"),
    *("x_near", "y_near", "d_d", "h", "zone_gap", "cos", "sin", "hull_closing"),
)
"""Rows of the array :func:`_measure_vessels` fills, named as in :class:`Measurements`; the first nine are
the SV1 observations in the order of spec table 4 (``u, v, r`` a copy of ``nu``), the next two the
near-field inputs (``Phase.near_field``); ``hull_closing`` is :attr:`Measurements.hull_closing`."""
SV1_ROWS = 9
NEAR_FIELD_ROWS = slice(9, 11)


# Compiled kernels. They loop over vessels in machine code (numba), so that one vessel costs a few
# microseconds instead of the ~60 numpy calls a batched pass needs, and N vessels stay one call.
@njit(cache=True)
def _signed_distance(distance_map, row, x, y, cos, sin) -> float:
    """Signed distance [m] of hull vertex k to line j (``row = j K + k``) for a vessel at (x, y, psi)."""
    return (
        distance_map[0, row]
        + distance_map[1, row] * x
        + distance_map[2, row] * y
        + distance_map[3, row] * cos
        + distance_map[4, row] * sin
    )


@njit(cache=True)
def least_distances_of(distance_map, area_rows, x, y, psi) -> tuple[float, float]:
    """One vessel's least signed distance [m] to the docking area's lines (rows below ``area_rows``)
    and to the speed zone's (compiled; negative area distance: contact; zone distance >= 0: inside)."""
    cos, sin = np.cos(psi), np.sin(psi)
    area, zone = np.inf, np.inf
    for row in range(distance_map.shape[1]):
        distance = _signed_distance(distance_map, row, x, y, cos, sin)
        if row < area_rows:
            area = min(area, distance)
        else:
            zone = min(zone, distance)
    return area, zone


@njit(cache=True)
def _least_distances(eta, distance_map, area_rows, area, zone) -> None:
    """Fill ``area`` and ``zone`` (N,) with :func:`least_distances_of` of each vessel."""
    for i in range(eta.shape[0]):
        area[i], zone[i] = least_distances_of(distance_map, area_rows, eta[i, 0], eta[i, 1], eta[i, 2])


@njit(cache=True, error_model="numpy")
def _measure_vessels(eta, nu, target, distance_map, area_lines, vertices, lines_A, hull_x, hull_y, scaled_normals, out):
    """Fill ``out`` (rows as ``_MEASURED``, N) for vessels at ``eta`` ``(N, 3)`` with velocity ``nu`` heading
    for ``target``.

    ``distance_map`` (5, m K) maps ``[1, x, y, cos psi, sin psi]`` to the signed distance of hull
    vertex k to line j (column ``j K + k``, the docking area's lines first, then the speed zone's).
    The distances run with the vessels innermost, which the compiler vectorises.
    """
    n, rows, area_rows = eta.shape[0], distance_map.shape[1], area_lines * vertices
    x, y, cos, sin = eta[:, 0], eta[:, 1], out[14], out[15]
    for i in range(n):
        cos[i], sin[i] = np.cos(eta[i, 2]), np.sin(eta[i, 2])
    area, zone, least = np.full(n, np.inf), np.full(n, np.inf), np.full(n, np.inf)
    nearest = np.zeros(n, dtype=np.int64)
    for row in range(rows):
        if row < area_rows:
            for i in range(n):
                distance = _signed_distance(distance_map, row, x[i], y[i], cos[i], sin[i])
                area[i] = min(area[i], distance)
                # Closest obstacle, thesis eqs. 3.14-3.15: the first vertex/area-line pair (line-major)
                # of least distance, a vertex outside counting as 0.
                clamped = max(distance, 0.0)
                closer = clamped < least[i]
                least[i] = clamped if closer else least[i]
                nearest[i] = row if closer else nearest[i]
        else:
            for i in range(n):
                zone[i] = min(zone[i], _signed_distance(distance_map, row, x[i], y[i], cos[i], sin[i]))
    for i in range(n):
        c, s, row = cos[i], sin[i], nearest[i]
        line, vertex = row // vertices, row % vertices
        gap = _signed_distance(distance_map, row, x[i], y[i], c, s)
        # The obstacle is the vertex's projection on the line; body-frame vector to it v_b = h_k + gap R(psi)^T a_j.
        nx, ny = lines_A[line, 0], lines_A[line, 1]
        body_x = hull_x[vertex] + gap * (c * nx + s * ny)
        body_y = hull_y[vertex] + gap * (c * ny - s * nx)
        # d_obs (eq. 3.17): |v| minus the hull's extent along v, |v| / max_j (v_b . a_j / b_j).
        reach = np.hypot(body_x, body_y)
        extent = 1e-12
        for j in range(scaled_normals.shape[0]):
            extent = max(extent, scaled_normals[j, 0] * body_x + scaled_normals[j, 1] * body_y)
        dx, dy = target[i, 0] - x[i], target[i, 1] - y[i]
        x_tilde, y_tilde = c * dx + s * dy, c * dy - s * dx
        out[0, i] = x_tilde
        out[1, i] = y_tilde
        out[2, i] = wrap_scalar(eta[i, 2] - target[i, 2])
        out[3, i], out[4, i], out[5, i] = nu[i, 0], nu[i, 1], nu[i, 2]
        out[6, i] = 1.0 if area[i] < 0.0 else 0.0
        out[7, i] = max(reach - reach / extent, 0.0)
        # psi~_obs = psi - atan2 of the obstacle direction in NED = -(its bearing in the body frame).
        out[8, i] = wrap_scalar(-np.arctan2(body_y, body_x))
        out[9, i], out[10, i] = near_field_of(x_tilde, y_tilde)
        out[11, i] = np.hypot(x_tilde, y_tilde)
        out[12, i] = 1.0 if zone[i] >= 0.0 else 0.0
        out[13, i] = max(-zone[i], 0.0)
        # The closest vertex's velocity over ground, (u - r y_k, v + r x_k) in the body frame, on the line's
        # outward normal a_j (unit): how fast that corner closes on the edge, yaw included.
        yaw = nu[i, 2]
        along, across = nu[i, 0] - yaw * hull_y[vertex], nu[i, 1] + yaw * hull_x[vertex]
        out[16, i] = nx * (c * along - s * across) + ny * (s * along + c * across)


@njit(cache=True)
def _slab(start: float, delta: float, half: float) -> tuple[float, float]:
    """Parameter interval ``(t_enter, t_exit)`` of ``start + t delta`` inside ``|.| <= half`` (empty: enter > exit)."""
    if delta == 0.0:
        return (-np.inf, np.inf) if abs(start) <= half else (np.inf, -np.inf)
    first = (-half - start) / delta
    second = (half - start) / delta
    return min(first, second), max(first, second)


@njit(cache=True, error_model="numpy")
def _overlap_vessels(
    eta, target, cos, sin, a, c, hull_x, hull_y, edge_x, edge_y, normal_x, normal_y, normal_b, hull_area, out
):
    """Fill ``out`` (N,) with ``f_a`` (see :meth:`Scene.overlap` and the :class:`Scene` docstring).

    The box is ``|x| <= a, |y| <= c`` in the berth frame; the hull has vertices ``hull_*``,
    edges ``edge_*`` and lines ``normal . p <= normal_b`` in the body frame.
    """
    eps = OVERLAP_TOLERANCE
    corner_x = (a, -a, -a, a)  # box edges from these corners along (-2a, 0), (0, -2c), (2a, 0), (0, 2c)
    corner_y = (c, c, -c, -c)
    along_x = (-2 * a, 0.0, 2 * a, 0.0)
    along_y = (0.0, -2 * c, 0.0, 2 * c)
    for i in range(eta.shape[0]):
        target_cos, target_sin = np.cos(target[i, 2]), np.sin(target[i, 2])
        dx, dy = eta[i, 0] - target[i, 0], eta[i, 1] - target[i, 1]
        # Vessel origin and heading in the box frame.
        ox = target_cos * dx + target_sin * dy
        oy = target_cos * dy - target_sin * dx
        cd = cos[i] * target_cos + sin[i] * target_sin
        sd = sin[i] * target_cos - cos[i] * target_sin
        twice_area = 0.0
        # Hull edges Q + t D, t in [0, 1], clipped to the box enlarged by eps (Liang-Barsky).
        for k in range(hull_x.shape[0]):
            qx = hull_x[k] * cd - hull_y[k] * sd + ox
            qy = hull_x[k] * sd + hull_y[k] * cd + oy
            ex = edge_x[k] * cd - edge_y[k] * sd
            ey = edge_x[k] * sd + edge_y[k] * cd
            enter_x, exit_x = _slab(qx, ex, a + eps)
            enter_y, exit_y = _slab(qy, ey, c + eps)
            inside = min(exit_x, exit_y, 1.0) - max(enter_x, enter_y, 0.0)
            if inside > 0.0:
                twice_area += inside * (qx * ey - qy * ex)
        # Box edges clipped to the hull's lines n'.p <= b' (in the box frame).
        for edge in range(4):
            low, high, outside = 0.0, 1.0, False
            for j in range(normal_x.shape[0]):
                nx = normal_x[j] * cd - normal_y[j] * sd
                ny = normal_x[j] * sd + normal_y[j] * cd
                num = normal_b[j] + nx * ox + ny * oy - (nx * corner_x[edge] + ny * corner_y[edge])
                den = nx * along_x[edge] + ny * along_y[edge]
                # An edge on a hull line with the same outward normal is left to the hull (counted once):
                # the outward normal of box edge i is along the direction of edge i - 1.
                previous = (edge + 3) % 4
                num += -eps if nx * along_x[previous] + ny * along_y[previous] > 0.0 else eps
                if abs(den) <= 1e-12 * (2 * a if edge % 2 == 0 else 2 * c):
                    outside |= num < 0.0
                elif den > 0.0:
                    high = min(high, num / den)
                else:
                    low = max(low, num / den)
            if not outside and high > low:
                twice_area += (high - low) * (2.0 * a * c)
        out[i] = max(0.5 * twice_area / hull_area, 0.0)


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
def _advance(action, columns, vessel, current, state, last_action, action_change, physical) -> int:
    """One step of every vessel in place: map the actions, record their change, thrust, Euler step.

    ``vessel`` = (mean, scale, thrust_matrix, velocity_matrix, force_matrix, h); ``current`` =
    (speed, direction) ``(N,)``; ``state`` = (eta, nu_r, elapsed). ``last_action`` and ``action_change``
    (N, 5) are normalised to [-1, 1] per actuator; the change is 0 on an episode's first step.
    Returns :func:`_first_non_finite` of ``action``; nothing is changed if it is >= 0.
    """
    bad = _first_non_finite(action)
    if bad >= 0:
        return bad
    mean, scale, thrust_matrix, velocity_matrix, force_matrix, h = vessel
    eta, nu_r, elapsed = state
    for i in range(action.shape[0]):
        _map_action_of(action, i, columns, mean, scale, physical)
        for a in range(5):
            normalised = (physical[i, a] - mean[a]) / scale[a]
            action_change[i, a] = normalised - last_action[i, a] if elapsed[i] > 0 else 0.0
            last_action[i, a] = normalised
        f1, f2, f3, a1, a2 = physical[i, 0], physical[i, 1], physical[i, 2], physical[i, 3], physical[i, 4]
        tau = thrust_of(f1, f2, f3, a1, a2, thrust_matrix)
        pose, velocity = euler_step_of(
            (eta[i, 0], eta[i, 1], eta[i, 2]),
            (nu_r[i, 0], nu_r[i, 1], nu_r[i, 2]),
            tau,
            current[0][i],
            current[1][i],
            velocity_matrix,
            force_matrix,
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


class DockingSimulator:
    """N vessels in one phase: reset, step, observe and reward, all batched.

    Parameters
    ----------
    phase:
        The learning phase (observations, actions, rewards, starts).
    num_vessels:
        N, the batch size.
    vessel:
        Vessel parameters (default: the thesis vessel).
    current:
        Constant ocean current (speed [m/s], direction [rad] the water moves towards).
        ``None`` uses the phase's per-episode current range (none for the thesis phases).
    """

    def __init__(
        self,
        phase: Phase,
        num_vessels: int,
        vessel: VesselParams | None = None,
        current: tuple[float, float] | None = None,
    ) -> None:
        if num_vessels < 1:
            raise ValueError(f"num_vessels must be at least 1, got {num_vessels}")
        self.phase = phase
        self.vessel = vessel or load_vessel()
        self.num_vessels = n = num_vessels
        self.fixed_current = None if current is None else (float(current[0]), float(current[1]))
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
        self.scene = Scene(self.vessel, phase)
        if phase.wall_input and 2 * self.scene.vertices != len(WALL_OBSERVATIONS):
            raise ValueError(
                f"phase {phase.name}: wall_input observes {len(WALL_OBSERVATIONS) // 2} safety-hull vertices, "
                f"the vessel's safety hull has {self.scene.vertices}"
            )
        self.reward = PhaseReward(phase.reward, phase.harbour.speed_limit)
        self.measurements: Measurements | None = None
        self._action_shape = (n, len(self.action_indices))
        self._rate_penalty = "rate" in phase.reward.terms
        self._shield = None
        self._shield_of_starts = None
        self._replay_states = np.asarray(phase.start.replay_states).reshape(-1, 6)
        self._replay_currents = np.asarray(phase.start.replay_currents).reshape(-1, 2)
        self._replay_targets = np.asarray(phase.start.replay_targets).reshape(-1, 3)
        if "shield" in phase.reward.terms or phase.shielded:
            from asvdock.shield import ContactShield  # the shield predicts with this simulator

            self._shield = ContactShield(self)
        v = self.vessel
        self._vessel_arrays = (
            v.action_mean,
            v.action_scale,
            v.thrust_matrix,
            v.velocity_matrix,
            v.force_matrix,
            float(v.time_step),
        )
        self._has_current = False

    # ------------------------------------------------------------------ resets
    def reset(
        self,
        rng: np.random.Generator,
        indices: np.ndarray | None = None,
        states: np.ndarray | None = None,
        targets: np.ndarray | None = None,
    ) -> np.ndarray:
        """Start episodes for ``indices`` (default: all); returns their observations.

        ``states`` ``(n, 6)`` = [x, y, psi, u, v, r] fixes the start (velocity
        relative to the water); otherwise it is drawn from the phase's start
        distribution. ``targets`` ``(n, 3)`` overrides the target pose.
        """
        indices = np.arange(self.num_vessels) if indices is None else np.asarray(indices)
        n = len(indices)
        if states is None:
            eta, nu_r, target, speed, direction = self.sample_starts(rng, n, targets)
        else:
            eta, nu_r = states[:, :3].copy(), states[:, 3:].copy()
            eta[:, 2] = wrap_angle(eta[:, 2])
            target = self._targets(rng, n) if targets is None else targets
            speed, direction = self._currents(rng, n)
        self.eta[indices], self.nu_r[indices], self.target[indices] = eta, nu_r, target
        self.current_speed[indices], self.current_direction[indices] = speed, direction
        self.last_action[indices] = 0.0
        self.action_change[indices] = 0.0
        self.elapsed[indices] = 0
        self.f_a_dot[indices] = 0.0
        if self._shield is not None:
            self._shield.reset(indices)
        self._has_current = bool(np.any(self.current_speed))
        self._update_measurements(indices if n < self.num_vessels else None)
        m = self.measurements
        self.previous_d_d[indices] = m.d_d[indices]
        if m.f_a is not None:
            self.previous_f_a[indices] = m.f_a[indices]
        return self.observations()[indices]

    def _targets(self, rng: np.random.Generator, n: int) -> np.ndarray:
        target = np.tile(self.phase.target_pose, (n, 1))
        offsets = np.asarray(self.phase.start.target_heading_offsets)
        target[:, 2] = wrap_angle(target[:, 2] + offsets[rng.integers(len(offsets), size=n)])
        return target

    def _currents(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self.fixed_current is not None:
            return np.full(n, self.fixed_current[0]), np.full(n, self.fixed_current[1])
        start = self.phase.start
        return rng.uniform(*start.current_speed, size=n), rng.uniform(*start.current_direction, size=n)

    def sample_starts(
        self, rng: np.random.Generator, n: int, targets: np.ndarray | None = None
    ) -> tuple[np.ndarray, ...]:
        """Draw n valid start states (spec section 7): ``eta, nu_r, target, current_speed, current_direction``.

        Starts in contact (l = 1) are redrawn, and so are sea starts that full
        astern cannot stop safely when the phase asks for admissible braking, and
        starts the contact shield cannot keep clear when it asks for recoverable ones.
        """
        eta, nu_r = np.zeros((n, 3)), np.zeros((n, 3))
        target = self._targets(rng, n) if targets is None else np.array(targets, dtype=float)
        drawn_speed, drawn_direction = self._currents(rng, n)
        speed, direction = drawn_speed.copy(), drawn_direction.copy()
        pending = np.arange(n)
        for _ in range(MAX_REDRAWS):
            current = (drawn_speed[pending], drawn_direction[pending])
            drawn = self._draw(rng, target[pending], current, replay_targets=targets is None)
            eta[pending], nu_r[pending], target[pending], speed[pending], direction[pending] = drawn
            valid = self.valid_starts(eta[pending], nu_r[pending], speed[pending], direction[pending], rng)
            pending = pending[~valid]
            if len(pending) == 0:
                return eta, nu_r, target, speed, direction
        raise RuntimeError(f"phase {self.phase.name}: no valid start found in {MAX_REDRAWS} draws; check [start]")

    def _draw(
        self,
        rng: np.random.Generator,
        target: np.ndarray,
        current: tuple[np.ndarray, np.ndarray],
        replay_targets: bool = True,
    ) -> tuple[np.ndarray, ...]:
        """One draw of ``eta, nu_r, target, current_speed, current_direction`` for each target (``current``
        as drawn); a replayed start takes its recorded target where the phase keeps it and
        ``replay_targets`` (false: the caller fixed the targets)."""
        start, n = self.phase.start, len(target)
        target = target.copy()
        eta = np.empty((n, 3))
        eta[:, 0] = target[:, 0] + rng.uniform(*start.x, size=n)
        eta[:, 1] = target[:, 1] + rng.uniform(*start.y, size=n)
        eta[:, 2] = wrap_angle(target[:, 2] + rng.uniform(*start.psi, size=n))
        speed = rng.uniform(*start.surge, size=n)
        if start.near_fraction > 0:
            near = rng.random(n) < start.near_fraction
            eta[near, :2] = target[near, :2] + rng.uniform(*start.near_offset, size=(int(near.sum()), 2))
        at_sea = np.zeros(n, dtype=bool)
        if start.sea_surge is not None:
            _, in_zone = self.scene.contact_and_zone_at(eta)
            at_sea = ~in_zone
            eta[at_sea, 2] = rng.uniform(*start.sea_heading, size=int(at_sea.sum()))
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
        self, eta: np.ndarray, nu_r: np.ndarray, speed: np.ndarray, direction: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """``(M,)``: True where the phase's start rules keep a drawn start (:meth:`sample_starts` redraws
        the others): no contact, and the phase's admissible-braking, recoverable and share rules (``rng``
        draws the shares of ``harbour_keep`` and ``open_keep``)."""
        start = self.phase.start
        if start.sea_surge is None:
            valid = ~self.scene.contact(eta)
        else:
            # A sea start whose redrawn heading put its whole hull inside the harbour is not one.
            contact, in_zone = self.scene.contact_and_zone_at(eta)
            valid = ~contact & ~(in_zone & (np.abs(nu_r[:, 0]) > start.surge[1]))
            if start.harbour_keep < 1.0:
                valid &= ~in_zone | (rng.random(len(eta)) < start.harbour_keep)
        if start.open_keep < 1.0:
            valid &= (self.scene.clearance(eta) <= start.open_clearance) | (rng.random(len(eta)) < start.open_keep)
        if start.admissible_braking:
            valid &= self.brakes_safely(eta, nu_r, speed, direction)
        if start.recoverable:
            valid &= self._recovery_check().recoverable(eta, nu_r, speed, direction)
        return valid

    def _recovery_check(self) -> ContactShield:
        """The :class:`asvdock.shield.ContactShield` that tests ``recoverable`` starts: the phase's own, if it
        has one, else one built once (the test reads no per-vessel state of the shield)."""
        if self._shield_of_starts is None:
            from asvdock.shield import ContactShield  # the shield imports this module

            self._shield_of_starts = self._shield or ContactShield(self)
        return self._shield_of_starts

    def brakes_safely(self, eta: np.ndarray, nu_r: np.ndarray, speed: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """True where holding full astern (f1 = f2 = min, alpha = 0, f3 = 0) stops the vessel
        (surge < 0.05 m/s) without contact and without exceeding the speed limit inside the harbour
        (less the phase's ``admissible_margin``)."""
        limit = self.phase.harbour.speed_limit - self.phase.start.admissible_margin
        action = np.zeros((len(eta), 5))
        action[:, :2] = self.vessel.action_low[:2]
        tau = thrust(self.vessel, action)
        stopped = np.zeros(len(eta), dtype=bool)
        failed = np.zeros(len(eta), dtype=bool)
        for _ in range(BRAKING_HORIZON):
            surge = velocity_over_ground(nu_r, eta[:, 2], (speed, direction))[:, 0]
            stopped |= ~failed & (surge < BRAKING_STOP_SPEED)
            contact, in_zone = self.scene.contact_and_zone_at(eta)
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
            action, unsafe = self._shield.filtered(action)
        elif self._shield is not None:
            unsafe = ~self._shield.stops_safely(action)
        physical = np.empty((self.num_vessels, 5))
        state = (self.eta, self.nu_r, self.elapsed)
        current = (self.current_speed, self.current_direction)  # zero speed: no current
        bad = _advance(
            action,
            self.action_indices,
            self._vessel_arrays,
            current,
            state,
            self.last_action,
            self.action_change,
            physical,
        )
        self._raise_if_bad(action, bad)
        self._update_measurements()
        m = self.measurements
        d_d_dot = (m.d_d - self.previous_d_d) / self.vessel.time_step
        self.previous_d_d = m.d_d
        if m.f_a is not None:
            self.f_a_dot = (m.f_a - self.previous_f_a) / self.vessel.time_step
            self.previous_f_a = m.f_a
        change = self.action_change * self.vessel.action_scale if self._rate_penalty else None
        reward, parts = self.reward.evaluate(
            *(m.l, m.d_obs, m.d_d, m.psi_tilde, d_d_dot, m.nu[:, 0], m.zone_gap, m.f_a, change, self.action_range),
            *(m.nu[:, 1], m.psi_tilde_obs, unsafe, m.hull_closing),
        )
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
        return self.observations(), reward, m.l > 0.5, self.elapsed.copy(), info

    def _update_measurements(self, indices: np.ndarray | None = None) -> None:
        """Measure every vessel, or only ``indices`` (after a partial reset)."""
        if indices is None or self.measurements is None:
            current = (self.current_speed, self.current_direction) if self._has_current else (0.0, 0.0)
            nu = velocity_over_ground(self.nu_r, self.eta[:, 2], current)
            self.measurements = self.scene.measure(self.eta, nu, self.target)
            self._soften_quay_contacts()
            return
        current = (self.current_speed[indices], self.current_direction[indices])
        nu = velocity_over_ground(self.nu_r[indices], self.eta[indices, 2], current)
        fresh = self.scene.measure(self.eta[indices], nu, self.target[indices])
        m = self.measurements
        if m.nu is self.nu_r:  # measured without current: do not write into the state
            m.nu = m.nu.copy()
        m.table[:, indices] = fresh.table  # every field but nu and f_a is a row of the table
        m.nu[indices] = fresh.nu
        if fresh.f_a is not None:
            m.f_a[indices] = fresh.f_a
        if m.fender is not None:  # a fresh start is never in contact (redrawn)
            m.fender[indices] = False

    def _soften_quay_contacts(self) -> None:
        """With fenders on the quay (:attr:`Phase.fender_speed`), clear ``l`` of the vessels whose contact
        is a fender touch (:meth:`Scene.fender_touch`) and mark them in ``measurements.fender``."""
        if self.phase.fender_speed <= 0.0:
            return
        m = self.measurements
        m.fender = np.zeros(self.num_vessels, dtype=bool)
        touching = np.flatnonzero(m.l > 0.5)
        if len(touching):
            soft = touching[self.scene.fender_touch(self.eta[touching], m.nu[touching], self.phase.fender_speed)]
            m.l[soft] = 0.0
            m.fender[soft] = True

    def observations(self) -> np.ndarray:
        """Raw observations ``(N, d)`` in the order of the phase's state vector (spec table 4)."""
        m = self.measurements
        vector = self.phase.state_vector
        if vector == "SV1" and not (self.phase.speed_log or self.phase.zone_input or self.phase.wall_input):
            return np.ascontiguousarray(m.table[: NEAR_FIELD_ROWS.stop if self.phase.near_field else SV1_ROWS].T)
        obs = np.empty((len(self.observation_names), self.num_vessels))
        obs[:SV1_ROWS] = m.table[:SV1_ROWS]
        if vector == "SV2":
            obs[9], obs[10] = m.f_a, self.f_a_dot
        elif vector == "SV3":
            obs[9] = m.h
        elif vector == "SV4":
            obs[9:14] = self.last_action.T
            obs[14:19] = self.action_change.T
        column = self.phase.near_field_column
        if column is not None:
            obs[column : column + 2] = m.table[NEAR_FIELD_ROWS]
        if self.phase.zone_input:
            obs[self.phase.zone_column] = np.minimum(m.zone_gap, ZONE_RANGE)
        if self.phase.speed_log:
            column = self.observation_names.index(SPEED_LOG_OBSERVATIONS[0])
            obs[column : column + 2] = self.nu_r[:, :2].T
        if self.phase.wall_input:
            gaps, closing = self.scene.vertex_gaps(self.eta, m.nu)
            nearness = np.maximum(1.0 - gaps / WALL_RANGE, 0.0)  # 0 from WALL_RANGE on, as the closing speed
            obs[-2 * self.scene.vertices :] = np.vstack([nearness.T, np.where(nearness > 0.0, closing, 0.0).T])
        return np.ascontiguousarray(obs.T)
