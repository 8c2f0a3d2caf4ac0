"""The scene: one vessel's safety hull in one or several harbours, and the compiled kernels that measure N of them.

Every quantity the learning phases observe or are rewarded on (spec section 4: ``x~, y~, psi~``,
``l``, ``h``, ``d_obs``, ``psi~_obs``, ``f_a``, the distance outside the speed zone and the non-thesis
near-field input) is computed here, in one compiled (numba) pass over the vessels: by the thesis's
definitions in a convex harbour without obstacles, by those of :mod:`asvdock.model.boundary` in any
other (docs/harbours.md), each vessel in its own harbour where a batch holds several. This module is the
bottom layer's geometry of a vessel in a harbour: it knows nothing of phases, rewards or policies, so that the
simulator and the contact shield both use it without knowing each other.

Units: metres, seconds, radians.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numba import njit

from asvdock.model.boundary import closest_land, hull_tuple, land_contact, penetration, world_hull, zone_of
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
    """Precomputed geometry of one vessel in one or several harbours, for fast batched measurements.

    **The thesis's harbour** (one harbour, convex, without obstacles: :attr:`Harbour.is_convex`). Every
    signed distance from a safety-hull vertex ``k`` to an edge line ``j`` of the docking area or speed
    zone is linear in ``q = [1, x, y, cos psi, sin psi]``:
    ``b_j - a_j . (p + R(psi) h_k) = T[:, j, k] . q``. One matrix product
    ``(m K, 5) @ (5, N)`` therefore gives all of them (spec section 4); the
    vessel is the last axis so that the reductions over lines and vertices are
    elementwise passes over contiguous rows.

    **Any other harbour, or several** (a harbour index per vessel, ``harbours`` of the methods): a
    compiled pass per vessel over that harbour's stacked edges (:attr:`geometry`): the thesis's
    definitions above for a convex harbour without obstacles, bit for bit, and the general ones of
    :mod:`asvdock.model.boundary` for the others (docs/harbours.md).

    The overlap ``f_a`` is computed in the frame of the berth rectangle, where
    it is the box ``|x| <= L/2, |y| <= W/2``: by Green's theorem its area is half
    the sum of ``x dy - y dx`` over the hull's edges clipped to the box (each
    edge ``Q + t D`` contributes ``(t_1 - t_0) (Q x D)``) and over the box's edges
    clipped to the hull (each contributes ``(t_1 - t_0) W L / 2``), exactly as
    :func:`geometry.convex_intersection_area` does for general polygons.
    """

    def __init__(
        self,
        vessel: VesselParams,
        harbour: Harbour | Sequence[Harbour],
        overlap: bool = False,
        zone_gap: bool = False,
    ) -> None:
        """``harbour``: one harbour, or several (a vessel's index into them is the ``harbours`` argument of
        the methods, 0 by default); ``overlap``: :meth:`measure` computes ``f_a``; ``zone_gap``: it keeps
        the distance outside the speed zone (both cost time, and most phases read neither)."""
        self.harbours = (harbour,) if isinstance(harbour, Harbour) else tuple(harbour)
        if not self.harbours:
            raise ValueError("a scene needs at least one harbour")
        self.vessel, self.harbour = vessel, self.harbours[0]
        self.computes_overlap, self.computes_zone_gap = overlap, zone_gap
        self.single_convex = len(self.harbours) == 1 and self.harbour.is_convex
        """True for the thesis's case, one convex harbour without obstacles: today's vectorised kernels."""
        hull = vessel.safety_hull
        self.vertices = len(hull)
        self.hull_x, self.hull_y = hull[:, 0].copy(), hull[:, 1].copy()
        self.hull_scaled_normals = vessel.safety_hull_A / vessel.safety_hull_b[:, None]
        self.hull_area = float(polygon_area(hull))
        self.hull_arrays = hull_tuple(hull)
        """The safety hull for :mod:`asvdock.model.boundary`: vertices, unit outward normals, offsets, radius."""
        self.geometry = harbour_geometry(self.harbours, hull)
        """Stacked edges of every harbour for the per-vessel kernels (:func:`harbour_geometry`)."""
        if self.harbour.is_convex:
            self._convex_arrays(self.harbour, hull)
        self._overlap_arrays(vessel, overlap)

    def _convex_arrays(self, harbour: Harbour, hull: np.ndarray) -> None:
        """The vectorised kernels' arrays of a convex harbour (the first)."""
        area = harbour.docking_area
        self.area_lines = len(area.b)
        self.area_rows = self.area_lines * self.vertices
        self.distance_map = distance_map(harbour, hull)
        """T (5, m K): line-major, then vertex."""
        self.lines_A = np.vstack([area.A, harbour.speed_zone.A])
        berths = np.array([berth.pose[:2] for berth in harbour.berths])
        self.quay_lines = np.unique(np.argmin(area.b - berths @ area.A.T, axis=1))
        """Indices of the docking area's edges that are the quay: the edge closest to each berth."""

    def _overlap_arrays(self, vessel: VesselParams, overlap: bool) -> None:
        """Hull edges (start h_k, direction e_k) and lines (n_j . p <= b_j) in the body frame, the box's size."""
        hull = vessel.safety_hull
        edges = np.roll(hull, -1, axis=0) - hull
        self.edge_x, self.edge_y = edges[:, 0].copy(), edges[:, 1].copy()
        normals, offsets = vessel.safety_hull_A, vessel.safety_hull_b
        self.normal_x, self.normal_y = normals[:, 0].copy(), normals[:, 1].copy()
        self.normal_b = offsets.copy()
        sizes = {(h.berth_length, h.berth_width) for h in self.harbours}
        if overlap and len(sizes) > 1:
            raise ValueError(f"f_a needs one berth rectangle in every harbour of a batch, got {sorted(sizes)}")
        self.half_length = self.harbour.berth_length / 2
        self.half_width = self.harbour.berth_width / 2

    def _index(self, eta: np.ndarray, harbours: np.ndarray | None) -> np.ndarray:
        """Each vessel's harbour index ``(N,)`` (default: all in the first)."""
        if harbours is None:
            return np.zeros(len(eta), dtype=np.int64)
        return np.ascontiguousarray(harbours, dtype=np.int64)

    def _contact_zone_clearance(self, eta: np.ndarray, harbours: np.ndarray | None) -> np.ndarray:
        """(3, N): ``l``, ``h`` and :meth:`clearance` of each vessel (the per-vessel kernel)."""
        out = np.empty((3, len(eta)))
        _contact_zone_each(np.ascontiguousarray(eta), self._index(eta, harbours), self.geometry, self.hull_arrays, out)
        return out

    def _least_distances(self, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Least signed distance [m] of a safety-hull vertex to the docking area's and to the speed zone's lines."""
        area, zone = np.empty(len(eta)), np.empty(len(eta))
        _least_distances(eta, self.distance_map, self.area_rows, area, zone)
        return area, zone

    def clearance(self, eta: np.ndarray, harbours: np.ndarray | None = None) -> np.ndarray:
        """How far [m] the safety hull is from land (negative: contact). In the thesis's harbour the least
        signed distance of a hull vertex to the docking area's lines; in a general one the distance
        between the hull and the land's edges, or at contact minus the depth of the deepest hull vertex
        on land (0 where the land reaches in between the vertices)."""
        if self.single_convex:
            return self._least_distances(eta)[0]
        return self._contact_zone_clearance(eta, harbours)[2]

    def fender_touch(self, eta: np.ndarray, nu: np.ndarray, fender_speed: float) -> np.ndarray:
        """True where vessels at ``eta`` with velocity over ground ``nu`` ``(N, 3)`` rest on the quay's
        fenders (``fender_speed`` of a phase): some safety-hull vertex lies beyond the quay (the
        docking-area edge closest to a berth, :attr:`quay_lines`) and none beyond another edge, each
        vertex beyond the quay moves towards it at no more than ``fender_speed`` [m/s] (yaw included), and
        every vertex of the hull itself (the safety hull less its margin) is still inside the docking area.
        Only in the thesis's kind of harbour (one, convex, without obstacles): ``ValueError`` otherwise.
        """
        if not self.single_convex:
            raise ValueError(
                f"fenders need one convex harbour without obstacles (the quay is an edge line); "
                f"{', '.join(h.name for h in self.harbours)} is not"
            )
        area = self.harbour.docking_area
        beyond = signed_distances(body_to_world(self.vessel.safety_hull, eta), area.A, area.b) < 0.0  # (N, K, m)
        closing = self.vertex_velocities(eta, nu) @ area.A.T  # (N, K, m): towards each edge
        quay = np.isin(np.arange(len(area.b)), self.quay_lines)
        crash = np.any(beyond & (~quay | (closing > fender_speed)), axis=(1, 2))
        return np.any(beyond, axis=(1, 2)) & ~crash & area.contains(body_to_world(self.vessel.hull, eta))

    def vertex_gaps(
        self, eta: np.ndarray, nu: np.ndarray, harbours: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """For vessels at ``eta`` with velocity over ground ``nu`` ``(N, 3)``: each safety-hull vertex's
        signed distance [m] to its closest docking-area edge ``(N, K)`` (negative: beyond it), and the speed
        [m/s] at which it moves towards that edge ``(N, K)``, yaw included (the inputs of
        :data:`asvdock.sim.observations.FEATURES` ``near_k``, ``closing_k``). In a general harbour the edge
        is the closest land edge, the distance Euclidean and "towards" the direction from the vertex to
        the edge's closest point (away from it where the vertex is on land)."""
        if not self.single_convex:
            return self._general_vertex_gaps(eta, nu, self._index(eta, harbours))
        q = np.stack([np.ones(len(eta)), eta[:, 0], eta[:, 1], np.cos(eta[:, 2]), np.sin(eta[:, 2])], axis=1)
        distances = (q @ self.distance_map[:, : self.area_rows]).reshape(len(eta), self.area_lines, self.vertices)
        closest = np.argmin(distances, axis=1)  # (N, K): the edge closest to each vertex
        gaps = np.take_along_axis(distances, closest[:, None, :], axis=1)[:, 0, :]
        normals = self.lines_A[: self.area_lines][closest]  # (N, K, 2): outward unit normals
        return gaps, np.sum(self.vertex_velocities(eta, nu) * normals, axis=-1)

    def _general_vertex_gaps(self, eta: np.ndarray, nu: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vertices = body_to_world(self.vessel.safety_hull, eta)  # (N, K, 2)
        gaps, towards = np.empty(vertices.shape[:2]), np.empty(vertices.shape)
        for k, harbour in enumerate(self.harbours):
            rows = np.flatnonzero(index == k)
            if len(rows) == 0:
                continue
            segments = harbour.land_segments
            points = vertices[rows]
            start, delta = segments[:, :2], segments[:, 2:] - segments[:, :2]  # (E, 2)
            t = np.sum((points[:, :, None, :] - start) * delta, axis=-1) / np.sum(delta * delta, axis=-1)
            closest = start + np.clip(t, 0.0, 1.0)[..., None] * delta  # (n, K, E, 2)
            distance = np.linalg.norm(points[:, :, None, :] - closest, axis=-1)
            nearest = np.argmin(distance, axis=-1)  # (n, K)
            point = np.take_along_axis(closest, nearest[..., None, None], axis=2)[:, :, 0, :]
            reach = np.take_along_axis(distance, nearest[..., None], axis=2)[..., 0]
            wet = shapely.covers(harbour.free_water(), shapely.points(points))
            gaps[rows] = np.where(wet, reach, -reach)
            direction = np.where(wet[..., None], point - points, points - point)
            towards[rows] = direction / np.maximum(np.linalg.norm(direction, axis=-1, keepdims=True), 1e-12)
        return gaps, np.sum(self.vertex_velocities(eta, nu) * towards, axis=-1)

    def vertex_velocities(self, eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """``(N, K, 2)``: each safety-hull vertex's velocity over ground [m/s] in NED, yaw included, for
        vessels at ``eta`` with body velocity over ground ``nu`` ``(N, 3)``."""
        body_velocity = np.stack(
            [nu[:, None, 0] - nu[:, None, 2] * self.hull_y, nu[:, None, 1] + nu[:, None, 2] * self.hull_x], axis=-1
        )
        return np.einsum("nij,nkj->nki", rotation_2d(eta[:, 2]), body_velocity)

    def contact(self, eta: np.ndarray, harbours: np.ndarray | None = None) -> np.ndarray:
        """``l`` of vessels at ``eta``: True where the safety hull touches land (a vertex outside S_s in the
        thesis's harbour)."""
        if self.single_convex:
            return self.clearance(eta) < 0.0
        return self._contact_zone_clearance(eta, harbours)[0] > 0.5

    def contact_and_zone_at(self, eta: np.ndarray, harbours: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``l`` and ``h`` of vessels at ``eta``."""
        if self.single_convex:
            area, zone = self._least_distances(eta)
            return area < 0.0, zone >= 0.0
        table = self._contact_zone_clearance(eta, harbours)
        return table[0] > 0.5, table[1] > 0.5

    def measure(
        self,
        eta: np.ndarray,
        nu: np.ndarray,
        target: np.ndarray,
        harbours: np.ndarray | None = None,
        zone: bool = True,
    ) -> Measurements:
        """Observed quantities of vessels at ``eta`` with velocity ``nu`` heading for ``target`` ``(N, 3)``,
        each in harbour ``harbours[i]`` (default: the first).

        One compiled pass over the vessels (:func:`_measure_vessels`, or :func:`_measure_each` for
        general or several harbours) computes them all; with ``zone`` false it leaves the speed zone out
        (``h`` and the zone-gap row NaN, ``zone_gap`` None), for a measurement that reads neither (the
        estimate's of a phase that does not observe them: :class:`asvdock.sim.estimate.Estimate`).
        """
        table = np.empty((len(_MEASURED), len(eta)))
        if self.single_convex:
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
                zone,
                table,
            )
        else:
            _measure_each(
                np.ascontiguousarray(eta),
                np.ascontiguousarray(nu),
                np.ascontiguousarray(target),
                self._index(eta, harbours),
                self.geometry,
                self.hull_arrays,
                self.hull_scaled_normals,
                zone,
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
            zone_gap=table[13] if self.computes_zone_gap and zone else None,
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


THESIS, GENERAL = 0, 1
"""Kinds of harbour in :func:`harbour_geometry`: measured by the thesis's definitions or the general ones."""


def distance_map(harbour: Harbour, hull: np.ndarray) -> np.ndarray:
    """T (5, (m + m') K) of a convex harbour: column ``j K + k`` maps ``[1, x, y, cos psi, sin psi]`` to the
    signed distance [m] of hull vertex ``k`` to line ``j`` (the docking area's ``m`` lines, then the
    speed zone's ``m'``)."""
    area, zone = harbour.docking_area, harbour.speed_zone
    lines_A = np.vstack([area.A, zone.A])
    lines_b = np.concatenate([area.b, zone.b])
    hx, hy = hull[:, 0], hull[:, 1]
    a0, a1 = lines_A[:, :1], lines_A[:, 1:]
    return np.stack(
        [
            np.repeat(lines_b[:, None], len(hx), axis=1),
            np.repeat(-a0, len(hx), axis=1),
            np.repeat(-a1, len(hx), axis=1),
            -(a0 * hx + a1 * hy),
            -(a1 * hx - a0 * hy),
        ]
    ).reshape(5, -1)


def harbour_geometry(harbours: Sequence[Harbour], hull: np.ndarray) -> tuple[np.ndarray, ...]:
    """The stacked edges of H harbours for the per-vessel kernels, harbour ``k``'s rows ``start[k]:start[k+1]``:

    ``(kinds (H,), maps (5, R), map_start (H+1,), zone_rows (H,), lines (L, 2), line_start (H+1,),
    land (E, 4), land_start (H+1,), zone (Z, 4), zone_start (H+1,))``: each harbour's kind
    (:data:`THESIS` or :data:`GENERAL`); for a thesis harbour its :func:`distance_map` (the speed zone's
    columns from ``zone_rows[k]`` on) and docking-area normals; for every harbour its land edges
    (:attr:`Harbour.land_segments`) and speed-zone edges as segments ``[x0, y0, x1, y1]`` [m].
    """
    kinds = np.array([THESIS if h.is_convex else GENERAL for h in harbours], dtype=np.int64)
    maps = [distance_map(h, hull) if h.is_convex else np.zeros((5, 0)) for h in harbours]
    lines = [h.docking_area.A if h.is_convex else np.zeros((0, 2)) for h in harbours]
    map_start = _starts([m.shape[1] for m in maps])
    area_columns = [len(h.docking_area.b) * len(hull) if h.is_convex else 0 for h in harbours]
    zone_rows = map_start[:-1] + np.array(area_columns, dtype=np.int64)
    land = [h.land_segments for h in harbours]
    zone = [h.speed_zone.segments for h in harbours]
    return (
        kinds,
        np.ascontiguousarray(np.hstack(maps)),
        map_start,
        zone_rows,
        np.ascontiguousarray(np.vstack(lines)),
        _starts([len(x) for x in lines]),
        np.ascontiguousarray(np.vstack(land)),
        _starts([len(x) for x in land]),
        np.ascontiguousarray(np.vstack(zone)),
        _starts([len(x) for x in zone]),
    )


def _starts(counts: list[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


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
def _measure_vessels(
    eta, nu, target, distance_map, area_lines, vertices, lines_A, hull_x, hull_y, scaled_normals, zone_on, out
):
    """Fill ``out`` (rows as ``_MEASURED``, N) for vessels at ``eta`` ``(N, 3)`` with velocity ``nu`` heading
    for ``target``, all in one convex harbour (the thesis's case); without ``zone_on`` the speed zone's lines
    are not read and rows ``h`` and ``zone_gap`` are NaN.

    ``distance_map`` (5, m K) maps ``[1, x, y, cos psi, sin psi]`` to the signed distance of hull
    vertex k to line j (column ``j K + k``, the docking area's lines first, then the speed zone's).
    The distances run with the vessels innermost, which the compiler vectorises.
    """
    n, area_rows = eta.shape[0], area_lines * vertices
    rows = distance_map.shape[1] if zone_on else area_rows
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
        _thesis_outputs(out, i, nu, area[i], zone[i], gap, lines_A[line], vertex, hull_x, hull_y, scaled_normals)
        _target_outputs(out, i, eta, nu, target)
        if not zone_on:
            out[12, i], out[13, i] = np.nan, np.nan


@njit(cache=True, inline="always")
def _target_outputs(out, i, eta, nu, target) -> None:
    """Rows of vessel i that do not depend on the harbour: ``x~, y~, psi~`` (eqs. 3.18-3.19), ``u, v, r``,
    the near-field inputs and ``d_d``; ``out[14, i], out[15, i]`` must hold ``cos psi, sin psi``."""
    c, s = out[14, i], out[15, i]
    dx, dy = target[i, 0] - eta[i, 0], target[i, 1] - eta[i, 1]
    x_tilde, y_tilde = c * dx + s * dy, c * dy - s * dx
    out[0, i] = x_tilde
    out[1, i] = y_tilde
    out[2, i] = wrap_scalar(eta[i, 2] - target[i, 2])
    out[3, i], out[4, i], out[5, i] = nu[i, 0], nu[i, 1], nu[i, 2]
    out[9, i], out[10, i] = near_field_of(x_tilde, y_tilde)
    out[11, i] = np.hypot(x_tilde, y_tilde)


@njit(cache=True, error_model="numpy", inline="always")
def _thesis_outputs(out, i, nu, area, zone, gap, normal, vertex, hull_x, hull_y, scaled_normals) -> None:
    """Rows ``l, d_obs, psi~_obs, h, zone_gap, hull_closing`` of vessel i by the thesis's definitions, from its
    least docking-area and zone distances [m] and the closest pair: hull ``vertex`` at signed distance
    ``gap`` [m] from the line with unit outward ``normal``; ``out[14, i], out[15, i]`` hold cos, sin psi."""
    c, s = out[14, i], out[15, i]
    # The obstacle is the vertex's projection on the line; body-frame vector to it v_b = h_k + gap R(psi)^T a_j.
    nx, ny = normal[0], normal[1]
    body_x = hull_x[vertex] + gap * (c * nx + s * ny)
    body_y = hull_y[vertex] + gap * (c * ny - s * nx)
    # d_obs (eq. 3.17): |v| minus the hull's extent along v, |v| / max_j (v_b . a_j / b_j).
    reach = np.hypot(body_x, body_y)
    extent = 1e-12
    for j in range(scaled_normals.shape[0]):
        extent = max(extent, scaled_normals[j, 0] * body_x + scaled_normals[j, 1] * body_y)
    out[6, i] = 1.0 if area < 0.0 else 0.0
    out[7, i] = max(reach - reach / extent, 0.0)
    # psi~_obs = psi - atan2 of the obstacle direction in NED = -(its bearing in the body frame).
    out[8, i] = wrap_scalar(-np.arctan2(body_y, body_x))
    out[12, i] = 1.0 if zone >= 0.0 else 0.0
    out[13, i] = max(-zone, 0.0)
    # The closest vertex's velocity over ground, (u - r y_k, v + r x_k) in the body frame, on the line's
    # outward normal a_j (unit): how fast that corner closes on the edge, yaw included.
    yaw = nu[i, 2]
    along, across = nu[i, 0] - yaw * hull_y[vertex], nu[i, 1] + yaw * hull_x[vertex]
    out[16, i] = nx * (c * along - s * across) + ny * (s * along + c * across)


@njit(cache=True, error_model="numpy")
def _general_outputs(out, i, eta, nu, land, zone, hull, scratch) -> None:
    """Rows ``l, d_obs, psi~_obs, h, zone_gap, hull_closing`` of vessel i by the general definitions
    (:mod:`asvdock.model.boundary`) against ``land = (segments, lo, hi)`` and ``zone`` (the same);
    ``scratch`` (5, K) holds the world hull; ``out[14, i], out[15, i]`` hold cos, sin psi."""
    c, s = out[14, i], out[15, i]
    x, y = eta[i, 0], eta[i, 1]
    vx, vy, lx, ly, lb = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    world_hull(x, y, c, s, hull, vx, vy, lx, ly, lb)
    radius = hull[4]
    contact = land_contact(land[0], land[1], land[2], x, y, radius, lx, ly, lb)
    d2, ox, oy, px, py = closest_land(land[0], land[1], land[2], x, y, radius, vx, vy)
    inside, gap = zone_of(zone[0], zone[1], zone[2], x, y, radius, vx, vy, lx, ly, lb)
    dx, dy = ox - x, oy - y
    out[6, i] = 1.0 if contact else 0.0
    out[7, i] = 0.0 if contact else np.sqrt(d2)
    out[8, i] = wrap_scalar(-np.arctan2(c * dy - s * dx, c * dx + s * dy))
    out[12, i] = 1.0 if inside else 0.0
    out[13, i] = gap
    # The closest hull point's velocity over ground (yaw included) towards the obstacle point.
    ux, uy = ox - px, oy - py
    if np.hypot(ux, uy) < 1e-12:
        ux, uy = dx, dy
    norm = max(np.hypot(ux, uy), 1e-12)
    ux, uy = ux / norm, uy / norm
    hull_x, hull_y = c * (px - x) + s * (py - y), c * (py - y) - s * (px - x)
    yaw = nu[i, 2]
    along, across = nu[i, 0] - yaw * hull_y, nu[i, 1] + yaw * hull_x
    out[16, i] = ux * (c * along - s * across) + uy * (s * along + c * across)


@njit(cache=True)
def _thesis_least(maps, lo, split, hi, x, y, c, s) -> tuple[float, float, int]:
    """One vessel's least signed distance [m] to a thesis harbour's area lines (columns ``lo:split`` of
    the stacked maps) and zone lines (``split:hi``), and the column of the closest obstacle pair
    (eqs. 3.14-3.15: the first of least distance, a vertex outside counting as 0)."""
    area, zone, least, nearest = np.inf, np.inf, np.inf, lo
    for row in range(lo, split):
        distance = _signed_distance(maps, row, x, y, c, s)
        area = min(area, distance)
        clamped = max(distance, 0.0)
        if clamped < least:
            least, nearest = clamped, row
    for row in range(split, hi):
        zone = min(zone, _signed_distance(maps, row, x, y, c, s))
    return area, zone, nearest


@njit(cache=True, error_model="numpy")
def _measure_each(eta, nu, target, index, geometry, hull, scaled_normals, zone_on, out):
    """Fill ``out`` (rows as ``_MEASURED``, N) for vessels at ``eta`` with velocity ``nu`` heading for
    ``target``, vessel i in harbour ``index[i]`` of ``geometry`` (:func:`harbour_geometry`): a thesis
    harbour by the thesis's definitions (the numbers of :func:`_measure_vessels`, bit for bit), a general
    one by :mod:`asvdock.model.boundary`'s. Without ``zone_on`` the speed zone is given no lines (an empty
    range) and rows ``h`` and ``zone_gap`` are NaN."""
    kinds, maps, map_start, zone_rows, lines, line_start, land, land_start, zone, zone_start = geometry
    count = hull[0].shape[0]
    scratch = np.empty((5, count))
    for i in range(eta.shape[0]):
        k = index[i]
        c, s = np.cos(eta[i, 2]), np.sin(eta[i, 2])
        out[14, i], out[15, i] = c, s
        if kinds[k] == THESIS:
            lo = map_start[k]
            hi = map_start[k + 1] if zone_on else zone_rows[k]
            area, zone_least, row = _thesis_least(maps, lo, zone_rows[k], hi, eta[i, 0], eta[i, 1], c, s)
            line, vertex = line_start[k] + (row - lo) // count, (row - lo) % count
            gap = _signed_distance(maps, row, eta[i, 0], eta[i, 1], c, s)
            _thesis_outputs(out, i, nu, area, zone_least, gap, lines[line], vertex, hull[0], hull[1], scaled_normals)
        else:
            edges = (land, land_start[k], land_start[k + 1])
            zone_end = zone_start[k + 1] if zone_on else zone_start[k]
            _general_outputs(out, i, eta, nu, edges, (zone, zone_start[k], zone_end), hull, scratch)
        _target_outputs(out, i, eta, nu, target)
        if not zone_on:
            out[12, i], out[13, i] = np.nan, np.nan


@njit(cache=True)
def contact_and_zone_of(geometry, hull, k, x, y, psi, scratch) -> tuple[bool, bool]:
    """``(l, h)`` of one vessel at ``(x, y, psi)`` in harbour ``k`` of ``geometry`` (compiled, for the contact
    shield's predictions); ``scratch`` (5, K) holds the world hull. A thesis harbour gives the numbers of
    :func:`least_distances_of`: a vertex strictly beyond an area line, every vertex within the zone's."""
    kinds, maps, map_start, zone_rows, _, _, land, land_start, zone, zone_start = geometry
    c, s = np.cos(psi), np.sin(psi)
    if kinds[k] == THESIS:
        area, zone_least, _ = _thesis_least(maps, map_start[k], zone_rows[k], map_start[k + 1], x, y, c, s)
        return area < 0.0, zone_least >= 0.0
    vx, vy, lx, ly, lb = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    world_hull(x, y, c, s, hull, vx, vy, lx, ly, lb)
    contact = land_contact(land, land_start[k], land_start[k + 1], x, y, hull[4], lx, ly, lb)
    inside, _ = zone_of(zone, zone_start[k], zone_start[k + 1], x, y, hull[4], vx, vy, lx, ly, lb)
    return contact, inside


@njit(cache=True, error_model="numpy")
def _contact_zone_each(eta, index, geometry, hull, out) -> None:
    """Fill ``out`` (3, N) with ``l``, ``h`` and the clearance [m] of each vessel (:meth:`Scene.clearance`)."""
    kinds, maps, map_start, zone_rows, _, _, land, land_start, zone, zone_start = geometry
    count = hull[0].shape[0]
    scratch = np.empty((5, count))
    for i in range(eta.shape[0]):
        k, x, y = index[i], eta[i, 0], eta[i, 1]
        c, s = np.cos(eta[i, 2]), np.sin(eta[i, 2])
        if kinds[k] == THESIS:
            area, zone_least, _ = _thesis_least(maps, map_start[k], zone_rows[k], map_start[k + 1], x, y, c, s)
            out[0, i], out[1, i], out[2, i] = (1.0 if area < 0.0 else 0.0), (1.0 if zone_least >= 0.0 else 0.0), area
            continue
        vx, vy, lx, ly, lb = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
        world_hull(x, y, c, s, hull, vx, vy, lx, ly, lb)
        lo, hi = land_start[k], land_start[k + 1]
        contact = land_contact(land, lo, hi, x, y, hull[4], lx, ly, lb)
        inside, _ = zone_of(zone, zone_start[k], zone_start[k + 1], x, y, hull[4], vx, vy, lx, ly, lb)
        out[0, i], out[1, i] = (1.0 if contact else 0.0), (1.0 if inside else 0.0)
        if contact:
            out[2, i] = -penetration(land, lo, hi, vx, vy)
        else:
            out[2, i] = np.sqrt(closest_land(land, lo, hi, x, y, hull[4], vx, vy)[0])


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
