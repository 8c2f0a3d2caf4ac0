"""Approach guidance: waypoints with a virtual target and a surge-speed schedule.

Each vessel follows straight legs between waypoints (Fossen 2011, section 10.3,
path following with a path variable). Stages, per vessel:

(A vessel that starts within ``near_distance`` of the berth at nearly the target heading
starts in ``FINAL``: station keeping.)

``CLEAR``    only if the start is within ``clear_radius`` of a docking-area edge and the ship must
             turn: back off the edge(s) slowly, keeping the heading, so the hull can turn freely;
``TRANSIT``  straight legs along the planned path to the approach point (:mod:`asvdock.control.planning`:
             the shortest path that keeps the safety hull clear of land and obstacles; one leg where the
             straight line is free), heading along each leg, at ``transit_speed`` (below the harbour's
             speed limit), slowing to a stop at each turning point and at the approach point;
``TURN``     hold the approach point, turn to the target heading (``psi_b`` or ``psi_b + pi``);
``FINAL``    straight leg to the berth at the target heading, slow and mostly sideways
             (the approach point is ``approach_off`` metres off the quay and ``approach_along``
             behind the berth), ending in station keeping at the berth.

The virtual target's path variable ``s`` advances at the scheduled speed, gated by the
heading error, and is pulled towards the ship's own along-path position, so that a lagging
ship is waited for and a fast one (a sea start) is not pulled back by more than ``max_lead``.
The quay is the water outline's edge closest to the target (by distance to the edge, not to its
line: in a non-convex outline a pier's flank line can pass nearer); the approach point lies on its
open-water side. Straight legs between points at least ``clear_radius`` from every edge of a
convex docking area keep the hull inside it; in any other harbour the planned path's legs keep the
origin ``hull reach + path_margin`` from land, and a start nearer than that that must turn first backs
off to the nearest point that far out. Where no free path joins the start and the approach point (a
passage narrower than the hull needs), the guidance keeps the straight leg.
"""

from __future__ import annotations

import numpy as np

from asvdock.control.gains import ControllerGains
from asvdock.control.planning import PathPlanner
from asvdock.model.geometry import wrap_angle
from asvdock.model.harbour import Harbour, Region

CLEAR, TRANSIT, TURN, FINAL = 0, 1, 2, 3
STAGE_NAMES = ("clear", "transit", "turn", "final")


class ApproachGuidance:
    """Batched waypoint guidance for N vessels; :meth:`step` gives the desired pose and velocity."""

    def __init__(
        self, harbour: Harbour, gains: ControllerGains, speed_limit: float, time_step: float, hull_reach: float
    ) -> None:
        """``hull_reach`` [m]: the safety hull's farthest vertex from the origin
        (:func:`asvdock.control.planning.hull_reach`)."""
        self.harbour, self.gains, self.h = harbour, gains, time_step
        self.planner = PathPlanner(harbour, hull_reach + gains.path_margin)
        self.transit_speed = min(gains.transit_speed, speed_limit - gains.speed_margin)
        if self.transit_speed <= 0:
            raise ValueError(f"speed limit {speed_limit} m/s leaves no transit speed with margin {gains.speed_margin}")
        self.num_vessels = 0
        self.resize(0)

    def resize(self, n: int) -> None:
        """Allocate state for ``n`` vessels, all waiting for :meth:`start`."""
        self.num_vessels = n
        self.stage = np.zeros(n, dtype=np.int64)
        self.start_point = np.zeros((n, 2))
        self.end_point = np.zeros((n, 2))
        self.s = np.zeros(n)
        self.hold_heading = np.zeros(n)
        self.side = np.ones(n)
        self.started = np.zeros(n, dtype=bool)
        self.route = [np.zeros((0, 2))] * n
        """Per vessel, the ends ``(k, 2)`` [m] of the transit legs after the current one: the planned path's
        turning points still ahead, then the approach point."""

    # --------------------------------------------------------------- geometry
    def waypoints(self, target: np.ndarray, side: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Approach point and final setpoint ``(N, 2)`` [m] for targets ``(N, 3)``.

        ``side`` ``(N,)``: +1 puts the approach point behind the berth (final leg ahead), -1 in front
        of it (final leg astern); default: each vessel's chosen side.
        """
        side = self.side if side is None else side
        inward = quay_inward(self.harbour.docking_area, target[:, :2])
        g = self.gains
        berth = target[:, :2] + g.berth_standoff * inward
        heading = np.stack([np.cos(target[:, 2]), np.sin(target[:, 2])], axis=1)
        approach = berth - (side * g.approach_along)[:, None] * heading + g.approach_off * inward
        return approach, berth

    def _routes(self, p: np.ndarray, approach: np.ndarray) -> list[np.ndarray]:
        """Per vessel, the planned path's turning points ``(k, 2)`` [m] from ``p`` to its approach point."""
        return [self.planner.waypoints(start, goal) for start, goal in zip(p, approach, strict=True)]

    def _choose_side(self, eta: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """The approach side (+1 or -1) with the shorter estimated time, and the route to it: the path's
        length at transit speed plus its turns (to the first leg, between legs, then to the target heading)
        at the reference's yaw rate."""
        costs, routes = [], []
        for side in (1.0, -1.0):
            approach, _ = self.waypoints(target, np.full(len(target), side))
            leg = approach - eta[:, :2]
            leg_heading = np.arctan2(leg[:, 1], leg[:, 0])
            turns = np.abs(wrap_angle(leg_heading - eta[:, 2])) + np.abs(wrap_angle(target[:, 2] - leg_heading))
            cost = np.linalg.norm(leg, axis=1) / self.transit_speed + turns / self.gains.max_yaw_rate
            route = self._routes(eta[:, :2], approach)
            for k in np.flatnonzero([len(points) for points in route]):
                cost[k] = self._route_time(np.vstack([eta[k, :2], route[k], approach[k]]), eta[k, 2], target[k, 2])
            costs.append(cost)
            routes.append(route)
        first = costs[0] <= costs[1]
        return np.where(first, 1.0, -1.0), [routes[0 if f else 1][k] for k, f in enumerate(first)]

    def _route_time(self, points: np.ndarray, heading: float, target_heading: float) -> float:
        """Estimated time [s] along the polyline ``points`` ``(K, 2)`` [m], turning from ``heading`` to each leg
        and then to ``target_heading`` [rad]."""
        legs = np.diff(points, axis=0)
        headings = np.concatenate([[heading], np.arctan2(legs[:, 1], legs[:, 0]), [target_heading]])
        turns = np.sum(np.abs(wrap_angle(np.diff(headings))))
        return float(np.sum(np.linalg.norm(legs, axis=1)) / self.transit_speed + turns / self.gains.max_yaw_rate)

    def _clear_points(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which starts ``p`` ``(N, 2)`` [m] lie too near land to turn, and where each backs off to ``(N, 2)``:
        in a convex harbour without obstacles, ``clear_radius`` inside every edge line (moving across each
        line it is too near); in any other, the planner's nearest free point."""
        if self.harbour.is_convex:
            area = self.harbour.docking_area
            deficit = np.maximum(self.gains.clear_radius - (area.b[None] - p @ area.A.T), 0.0)
            return np.any(deficit > 0, axis=1), p - deficit @ area.A
        clear_point = self.planner.entry(p)
        return np.any(clear_point != p, axis=1), clear_point

    def start(self, indices: np.ndarray, eta: np.ndarray, nu: np.ndarray, target: np.ndarray) -> None:
        """Begin the guidance of vessels ``indices`` at poses ``eta`` with velocity ``nu`` (over ground)."""
        g = self.gains
        p = eta[:, :2]
        if g.choose_side:
            side, routes = self._choose_side(eta, target)
        else:
            side = np.ones(len(target))
            routes = self._routes(p, self.waypoints(target, side)[0])
        self.side[indices] = side
        approach, berth = self.waypoints(target, np.broadcast_to(side, len(target)))
        legs = [np.vstack([route, point]) for route, point in zip(routes, approach, strict=True)]
        first = np.array([ends[0] for ends in legs])
        too_near, clear_point = self._clear_points(p)
        bearing = np.arctan2(first[:, 1] - p[:, 1], first[:, 0] - p[:, 0])
        must_turn = np.abs(wrap_angle(bearing - eta[:, 2])) > g.clear_angle
        clear = too_near & must_turn
        near = (np.linalg.norm(berth - p, axis=1) < g.near_distance) & (
            np.abs(wrap_angle(eta[:, 2] - target[:, 2])) < g.near_heading
        )
        stage = np.select([near, clear], [FINAL, CLEAR], TRANSIT)
        self.stage[indices] = stage
        self.start_point[indices] = p
        self.end_point[indices] = np.select([near[:, None], clear[:, None]], [berth, clear_point], first)
        for i, ends, k in zip(indices, legs, stage, strict=True):
            self.route[i] = np.zeros((0, 2)) if k == FINAL else ends if k == CLEAR else ends[1:]
        self.s[indices] = 0.0
        self.hold_heading[indices] = eta[:, 2]
        self.started[indices] = True

    # ------------------------------------------------------------------- step
    def _advance_stages(self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray, psi_ref: np.ndarray) -> None:
        """Move vessels that reached their waypoint (or heading) to the next stage."""
        g = self.gains
        _, berth = self.waypoints(target)
        p = eta[:, :2]
        stage = self.stage.copy()  # one transition per step, decided on the stages at its start
        length = np.linalg.norm(self.end_point - self.start_point, axis=1)
        at_end = (
            (self.s >= length - 1e-9)
            & (np.linalg.norm(p - self.end_point, axis=1) < g.arrive_tolerance)
            & (np.hypot(nu[:, 0], nu[:, 1]) < g.arrive_speed)
        )
        cleared = at_end & (stage == CLEAR)
        if np.any(cleared):
            self._next_leg(np.flatnonzero(cleared))
            self.stage[cleared] = TRANSIT
        arrived = at_end & (stage == TRANSIT)
        turning_point = arrived & np.array([len(route) > 0 for route in self.route], dtype=bool)
        if np.any(turning_point):
            self._next_leg(np.flatnonzero(turning_point))
        self.stage[arrived & ~turning_point] = TURN
        heading_error = np.abs(wrap_angle(eta[:, 2] - target[:, 2]))
        reference_error = np.abs(wrap_angle(psi_ref - target[:, 2]))
        turned = (stage == TURN) & (heading_error < g.turn_tolerance) & (reference_error < 1e-3)
        if np.any(turned):
            self.start_point[turned] = self.end_point[turned]
            self.end_point[turned] = berth[turned]
            self.s[turned] = 0.0
            self.stage[turned] = FINAL

    def _next_leg(self, indices: np.ndarray) -> None:
        """Start vessels ``indices`` on the leg from their waypoint to the next end of their :attr:`route`."""
        self.start_point[indices] = self.end_point[indices]
        for i in indices:
            self.end_point[i], self.route[i] = self.route[i][0], self.route[i][1:]
        self.s[indices] = 0.0

    def step(
        self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray, psi_ref: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position ``(N, 2)`` [m], desired NED velocity ``(N, 2)`` [m/s] and heading goal ``(N,)`` [rad]
        for poses ``eta``, body velocities over ground ``nu`` and targets ``(N, 3)``, given the heading reference."""
        g = self.gains
        self._advance_stages(eta, nu, target, psi_ref)
        stage = self.stage
        leg = self.end_point - self.start_point
        length = np.linalg.norm(leg, axis=1)
        tangent = leg / np.maximum(length, 1e-9)[:, None]
        path_heading = np.where(length > 1e-6, np.arctan2(tangent[:, 1], tangent[:, 0]), eta[:, 2])
        ship_s = np.sum((eta[:, :2] - self.start_point) * tangent, axis=1)
        cap = np.select(
            [stage == CLEAR, stage == TRANSIT, stage == TURN], [g.clear_speed, self.transit_speed, 0.0], g.final_speed
        )
        deceleration = np.where(stage == FINAL, g.final_deceleration, g.transit_deceleration)
        remaining = np.maximum(length - self.s, 0.0)
        schedule = np.minimum(cap, np.sqrt(2.0 * deceleration * remaining))
        gate = np.ones_like(schedule)
        transit = stage == TRANSIT
        cos_align = np.cos(g.align_angle)
        alignment = (np.cos(wrap_angle(eta[:, 2] - path_heading)) - cos_align) / (1.0 - cos_align)
        gate[transit] = np.clip(alignment[transit], 0.0, 1.0)
        self.s = np.maximum(self.s, np.minimum(ship_s - g.max_lead, length))
        lead = ship_s - self.s
        # Waiting for a lagging ship everywhere; following a leading one only in transit (so a fast
        # sea start is braked by the speed error, not pulled back), never on the final leg.
        lead = np.where(transit, lead, np.minimum(lead, 0.0))
        s_dot = np.clip(schedule * gate + g.progress_gain * lead, 0.0, cap)
        s_dot = np.minimum(s_dot, remaining / self.h)
        self.s = np.minimum(self.s + s_dot * self.h, length)
        position = self.start_point + self.s[:, None] * tangent
        velocity = s_dot[:, None] * tangent
        heading_goal = np.select([stage == CLEAR, transit], [self.hold_heading, path_heading], target[:, 2])
        return position, velocity, heading_goal


def quay_inward(water: Region, points: np.ndarray) -> np.ndarray:
    """Unit normals ``(N, 2)`` into the water of the quay beside each of ``points`` ``(N, 2)`` [m]: the outline
    edge nearest the point. In a convex water that is the nearest edge line (the half-space row, as the
    thesis's layout gives it); in a non-convex one the nearest edge *segment*, since a pier's flank line
    runs through the water and can pass nearer than the quay."""
    if water.convex:
        return -water.A[np.argmin(water.b[None] - points @ water.A.T, axis=1)]
    segments = water.segments
    a, edge = segments[:, :2], segments[:, 2:] - segments[:, :2]
    t = np.clip(np.einsum("nkd,kd->nk", points[:, None] - a[None], edge) / np.sum(edge**2, axis=1), 0.0, 1.0)
    distance = np.linalg.norm(points[:, None] - (a[None] + t[..., None] * edge[None]), axis=2)
    nearest = edge[np.argmin(distance, axis=1)]
    return np.stack([-nearest[:, 1], nearest[:, 0]], axis=1) / np.linalg.norm(nearest, axis=1)[:, None]
