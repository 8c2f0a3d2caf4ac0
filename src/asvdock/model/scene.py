"""The scene: one vessel's safety hull in one harbour, and the compiled kernels that measure N of them.

Every quantity the learning phases observe or are rewarded on (spec section 4: ``x~, y~, psi~``,
``l``, ``h``, ``d_obs``, ``psi~_obs``, ``f_a``, the distance outside the speed zone and the non-thesis
near-field input) is computed here, in one compiled (numba) pass over the vessels. This module is the
bottom layer's geometry of a vessel in a harbour: it knows nothing of phases, rewards or policies, so that the
simulator and the contact shield both use it without knowing each other.

Units: metres, seconds, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from asvdock.model.geometry import body_to_world, polygon_area, rotation_2d, signed_distances, wrap_scalar
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams

NEAR_FIELD_SCALE = 5.0
"""[m] Distance below which x_near, y_near follow x~, y~; beyond it they tend to 5 m x the bearing's
cosine and sine, so that their running normalisation keeps metres readable at the berth."""


@njit(cache=True)
def near_field_of(x_tilde: float, y_tilde: float) -> tuple[float, float]:
    """x_near, y_near [m] for one body-frame target offset [m]: ``(x~, y~) / (1 + d_d / NEAR_FIELD_SCALE)``
    (not in the thesis; the observation features ``x_near``, ``y_near``)."""
    shrink = 1.0 / (1.0 + np.hypot(x_tilde, y_tilde) / NEAR_FIELD_SCALE)
    return x_tilde * shrink, y_tilde * shrink


@njit(cache=True)
def _near_field_vessels(x_tilde, y_tilde, out):
    for i in range(x_tilde.shape[0]):
        out[0, i], out[1, i] = near_field_of(x_tilde[i], y_tilde[i])


def near_fields(x_tilde: np.ndarray, y_tilde: np.ndarray) -> np.ndarray:
    """``(2, N)``: :func:`near_field_of` for N offsets [m] (the measurement kernel computes the same)."""
    x_tilde, y_tilde = np.asarray(x_tilde, dtype=float), np.asarray(y_tilde, dtype=float)
    out = np.empty((2, len(x_tilde)))
    _near_field_vessels(x_tilde, y_tilde, out)
    return out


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
        """The reward inputs measured here (:data:`asvdock.sim.rewards.REWARD_INPUTS`), with d_d_dot [m/s]."""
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

    def __init__(self, vessel: VesselParams, harbour: Harbour, overlap: bool = False, zone_gap: bool = False) -> None:
        """``overlap``: :meth:`measure` computes ``f_a``; ``zone_gap``: it keeps the distance outside the
        speed zone (both cost time, and most phases read neither)."""
        self.vessel, self.harbour = vessel, harbour
        self.computes_overlap, self.computes_zone_gap = overlap, zone_gap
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
        fenders (``fender_speed`` of a phase): some safety-hull vertex lies beyond the quay (the
        docking-area edge closest to a berth, :attr:`quay_lines`) and none beyond another edge, each
        vertex beyond the quay moves towards it at no more than ``fender_speed`` [m/s] (yaw included), and
        every vertex of the hull itself (the safety hull less its margin) is still inside the docking area.
        """
        area = self.harbour.docking_area
        beyond = signed_distances(body_to_world(self.vessel.safety_hull, eta), area.A, area.b) < 0.0  # (N, K, m)
        closing = self.vertex_velocities(eta, nu) @ area.A.T  # (N, K, m): towards each edge
        quay = np.isin(np.arange(len(area.b)), self.quay_lines)
        crash = np.any(beyond & (~quay | (closing > fender_speed)), axis=(1, 2))
        return np.any(beyond, axis=(1, 2)) & ~crash & area.contains(body_to_world(self.vessel.hull, eta))

    def vertex_gaps(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For vessels at ``eta`` with velocity over ground ``nu`` ``(N, 3)``: each safety-hull vertex's
        signed distance [m] to its closest docking-area edge ``(N, K)`` (negative: beyond it), and the speed
        [m/s] at which it moves towards that edge ``(N, K)``, yaw included (the inputs of
        :data:`asvdock.sim.observations.FEATURES` ``near_k``, ``closing_k``)."""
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
            f_a=self.overlap(eta, table[14], table[15], target) if self.computes_overlap else None,
            zone_gap=table[13] if self.computes_zone_gap else None,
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
near-field inputs ``x_near``, ``y_near``; ``hull_closing`` is :attr:`Measurements.hull_closing`."""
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
