"""Approach guidance: waypoints with a virtual target and a surge-speed schedule.

Each vessel follows straight legs between waypoints (Fossen 2011, section 10.3,
path following with a path variable). Stages, per vessel:

(A vessel that starts within ``near_distance`` of the berth at nearly the target heading
starts in ``FINAL``: station keeping.)

``CLEAR``    only if the start is within ``clear_radius`` of a docking-area edge and the ship must
             turn: back off the edge(s) slowly, keeping the heading, so the hull can turn freely;
``TRANSIT``  straight leg to the approach point, heading along the leg, at ``transit_speed``
             (below the harbour's speed limit), slowing to a stop at the approach point;
``TURN``     hold the approach point, turn to the target heading (``psi_b`` or ``psi_b + pi``);
``FINAL``    straight leg to the berth at the target heading, slow and mostly sideways
             (the approach point is ``approach_off`` metres off the quay and ``approach_along``
             behind the berth), ending in station keeping at the berth.

The virtual target's path variable ``s`` advances at the scheduled speed, gated by the
heading error, and is pulled towards the ship's own along-path position, so that a lagging
ship is waited for and a fast one (a sea start) is not pulled back by more than ``max_lead``.
The quay is the docking-area edge closest to the berth; the approach point lies on its
open-water side. Straight legs between points at least ``clear_radius`` from every edge of a
convex docking area keep the hull inside it.
"""

from __future__ import annotations

import numpy as np

from asvdock.control.gains import ControllerGains
from asvdock.model.geometry import wrap_angle
from asvdock.model.harbour import Harbour

CLEAR, TRANSIT, TURN, FINAL = 0, 1, 2, 3
STAGE_NAMES = ("clear", "transit", "turn", "final")


class ApproachGuidance:
    """Batched waypoint guidance for N vessels; :meth:`step` gives the desired pose and velocity."""

    def __init__(self, harbour: Harbour, gains: ControllerGains, speed_limit: float, time_step: float) -> None:
        self.harbour, self.gains, self.h = harbour, gains, time_step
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

    # --------------------------------------------------------------- geometry
    def waypoints(self, target: np.ndarray, side: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Approach point and final setpoint ``(N, 2)`` [m] for targets ``(N, 3)``.

        ``side`` ``(N,)``: +1 puts the approach point behind the berth (final leg ahead), -1 in front
        of it (final leg astern); default: each vessel's chosen side.
        """
        side = self.side if side is None else side
        area = self.harbour.docking_area
        quay = np.argmin(area.b[None] - target[:, :2] @ area.A.T, axis=1)
        inward = -area.A[quay]
        g = self.gains
        berth = target[:, :2] + g.berth_standoff * inward
        heading = np.stack([np.cos(target[:, 2]), np.sin(target[:, 2])], axis=1)
        approach = berth - (side * g.approach_along)[:, None] * heading + g.approach_off * inward
        return approach, berth

    def _choose_side(self, eta: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The approach side (+1 or -1) with the shorter estimated time: distance at transit speed
        plus the turns to the leg and then to the target heading at the reference's yaw rate."""
        costs = []
        for side in (1.0, -1.0):
            approach, _ = self.waypoints(target, np.full(len(target), side))
            leg = approach - eta[:, :2]
            leg_heading = np.arctan2(leg[:, 1], leg[:, 0])
            turns = np.abs(wrap_angle(leg_heading - eta[:, 2])) + np.abs(wrap_angle(target[:, 2] - leg_heading))
            costs.append(np.linalg.norm(leg, axis=1) / self.transit_speed + turns / self.gains.max_yaw_rate)
        return np.where(costs[0] <= costs[1], 1.0, -1.0)

    def start(self, indices: np.ndarray, eta: np.ndarray, nu: np.ndarray, target: np.ndarray) -> None:
        """Begin the guidance of vessels ``indices`` at poses ``eta`` with velocity ``nu`` (over ground)."""
        g, area = self.gains, self.harbour.docking_area
        p = eta[:, :2]
        self.side[indices] = side = self._choose_side(eta, target) if g.choose_side else 1.0
        approach, _ = self.waypoints(target, np.broadcast_to(side, len(target)))
        edge_distance = area.b[None] - p @ area.A.T
        deficit = np.maximum(g.clear_radius - edge_distance, 0.0)
        clear_point = p - deficit @ area.A
        bearing = np.arctan2(approach[:, 1] - p[:, 1], approach[:, 0] - p[:, 0])
        must_turn = np.abs(wrap_angle(bearing - eta[:, 2])) > g.clear_angle
        clear = np.any(deficit > 0, axis=1) & must_turn
        _, berth = self.waypoints(target, np.broadcast_to(side, len(target)))
        near = (np.linalg.norm(berth - p, axis=1) < g.near_distance) & (
            np.abs(wrap_angle(eta[:, 2] - target[:, 2])) < g.near_heading
        )
        self.stage[indices] = np.select([near, clear], [FINAL, CLEAR], TRANSIT)
        self.start_point[indices] = p
        self.end_point[indices] = np.select([near[:, None], clear[:, None]], [berth, clear_point], approach)
        self.s[indices] = 0.0
        self.hold_heading[indices] = eta[:, 2]
        self.started[indices] = True

    # ------------------------------------------------------------------- step
    def _advance_stages(self, eta: np.ndarray, nu: np.ndarray, target: np.ndarray, psi_ref: np.ndarray) -> None:
        """Move vessels that reached their waypoint (or heading) to the next stage."""
        g = self.gains
        approach, berth = self.waypoints(target)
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
            self.start_point[cleared] = self.end_point[cleared]
            self.end_point[cleared] = approach[cleared]
            self.s[cleared] = 0.0
            self.stage[cleared] = TRANSIT
        arrived = at_end & (stage == TRANSIT)
        self.stage[arrived] = TURN
        heading_error = np.abs(wrap_angle(eta[:, 2] - target[:, 2]))
        reference_error = np.abs(wrap_angle(psi_ref - target[:, 2]))
        turned = (stage == TURN) & (heading_error < g.turn_tolerance) & (reference_error < 1e-3)
        if np.any(turned):
            self.start_point[turned] = self.end_point[turned]
            self.end_point[turned] = berth[turned]
            self.s[turned] = 0.0
            self.stage[turned] = FINAL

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
