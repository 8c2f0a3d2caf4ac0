"""Figures of docking runs (PNG and SVG): trajectory maps, time series, summaries and reward maps.

* :func:`trajectory_figure` — the path on the harbour map with the docking area, the harbour
  (speed zone), the berth rectangle and pose, hull outlines every ``outline_every_s`` seconds
  and the current's arrow (thesis figures 4.2, 4.9 ...).
* :func:`state_figure`, :func:`thruster_figure`, :func:`reward_figure` — time series of the
  state (x~, y~, psi~, u, v, r), the thrusters (f1, f2, f3, a1, a2) and the reward components
  (thesis figures 4.3-4.5).
* :func:`summary_figure` — many episodes: start points coloured by outcome and histograms of
  the final errors.
* :func:`reward_map_figure` — each static reward component of a phase over the harbour for one
  heading at zero speed (thesis figures 4.26 and 4.37).
* :func:`robustness_figure` — a robustness sweep: success and contact against each disturbance's
  magnitude, one panel per axis, one colour per controller (docs/robustness.md).
* :func:`capability_figure` — a DP capability plot: the largest holdable scale of a condition and its
  thruster utilisation against the direction of the loads, in polar form (docs/capability.md).

Every function returns a matplotlib figure; :func:`asvdock.chart.plotting.save_figure` writes it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon as PolygonPatch

from asvdock.chart.plotting import (
    BERTH,
    HULL,
    draw_current,
    draw_harbour,
    draw_pose,
    draw_vessel,
    save_figure,
)
from asvdock.evaluation.metrics import Trajectory
from asvdock.evaluation.robustness import AXES
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.sim.phase import Phase, load_phase
from asvdock.sim.rewards import reward_components
from asvdock.sim.simulator import phase_scene

PATH = "#1f4e79"
OUTCOMES = {
    "success": "#2e8b57",
    "contact": "#c0392b",
    "speed violation": "#e67e22",
    "not docked": "#7f8c8d",
}
"""Outcome of an episode -> colour of its start point in :func:`summary_figure`."""
STATIC_TERMS = ("obs", "dd", "psi", "fa")
"""Reward terms that do not depend on the motion (r_ddot, r_u and r_rate are 0 at rest)."""


def trajectory_figure(
    trajectory: Trajectory,
    harbour: Harbour,
    vessel: VesselParams | None = None,
    outline_every_s: float = 60.0,
    title: str | None = None,
) -> plt.Figure:
    """The vessel's path on the harbour map, with hull outlines every ``outline_every_s`` seconds."""
    vessel = vessel or load_vessel()
    tr = trajectory
    fig, ax = plt.subplots(figsize=(6.0, 9.0))
    draw_harbour(ax, harbour)
    ax.add_patch(
        PolygonPatch(
            harbour.berth_rectangle(tr.target)[:, ::-1], closed=True, fill=False, edgecolor=BERTH, lw=1.2, ls=":"
        )
    )
    draw_pose(ax, tr.target, HULL, length=30.0)
    every = max(1, round(outline_every_s / tr.time_step))
    for row in range(0, tr.steps + 1, every):
        draw_vessel(ax, vessel, tr.eta[row], color="#e8a09a", alpha=0.5)
    draw_vessel(ax, vessel, tr.eta[-1])
    ax.plot(tr.eta[:, 1], tr.eta[:, 0], color=PATH, lw=1.2, label="path")
    ax.plot(tr.eta[0, 1], tr.eta[0, 0], "o", color=PATH, ms=5, label="start")
    contact = np.flatnonzero(tr.l > 0.5)
    if len(contact):
        ax.plot(tr.eta[contact[0], 1], tr.eta[contact[0], 0], "X", color=HULL, ms=10, label="contact")
    draw_current(ax, tr.current)
    ax.plot([], [], color="#e8a09a", lw=6, label=f"hull every {every * tr.time_step:g} s")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title or f"{tr.phase} — {tr.steps * tr.time_step:g} s", fontsize=10)
    fig.tight_layout()
    return fig


def state_figure(trajectory: Trajectory) -> plt.Figure:
    """x~, y~ [m], psi~ [rad], u, v [m/s] and r [rad/s] over time (thesis figure 4.3)."""
    tr = trajectory
    t = tr.times
    error = tr.body_error
    series = [
        (error[:, 0], r"$\tilde{x}$ [m]"),
        (error[:, 1], r"$\tilde{y}$ [m]"),
        (tr.psi_tilde, r"$\tilde{\psi}$ [rad]"),
        (tr.nu[:, 0], "u [m/s]"),
        (tr.nu[:, 1], "v [m/s]"),
        (tr.nu[:, 2], "r [rad/s]"),
    ]
    fig, axes = plt.subplots(3, 2, figsize=(9.0, 7.0), sharex=True)
    for ax, (values, label) in zip(axes.T.ravel(), series, strict=True):
        ax.plot(t, values, color=PATH, lw=1.0)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    inside = np.where(tr.h > 0.5, tr.speed_limit, np.nan)
    axes[0, 1].plot(t, inside, color=HULL, ls="--", lw=0.8, label="limit (in harbour)")
    axes[0, 1].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{tr.phase}: state", fontsize=10)
    fig.tight_layout()
    return fig


def thruster_figure(trajectory: Trajectory) -> plt.Figure:
    """Forces f1, f2, f3 [kN] and azimuth angles a1, a2 [deg] over time (thesis figure 4.4)."""
    tr = trajectory
    t = tr.times[1:]
    fig, (forces, angles) = plt.subplots(2, 1, figsize=(9.0, 5.5), sharex=True)
    for column, name in enumerate(("f1", "f2", "f3")):
        forces.step(t, tr.action[:, column], where="post", lw=0.9, label=name)
    for column, name in ((3, "a1"), (4, "a2")):
        angles.step(t, np.rad2deg(tr.action[:, column]), where="post", lw=0.9, label=name)
    forces.set_ylabel("force [kN]")
    angles.set_ylabel("azimuth angle [deg]")
    angles.set_xlabel("time [s]")
    for ax in (forces, angles):
        ax.legend(fontsize=8, ncol=3)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{tr.phase}: thrusters", fontsize=10)
    fig.tight_layout()
    return fig


def reward_figure(trajectory: Trajectory) -> plt.Figure:
    """Each reward component per step and the cumulative return over time (thesis figure 4.5)."""
    tr = trajectory
    t = tr.times[1:]
    fig, (parts, total) = plt.subplots(2, 1, figsize=(9.0, 5.5), sharex=True)
    for name, values in tr.components.items():
        parts.plot(t, values, lw=0.9, label=name)
    parts.set_ylabel("reward per step")
    if tr.components:
        parts.legend(fontsize=8, ncol=len(tr.components))
    total.plot(t, np.cumsum(tr.reward), color=PATH)
    total.set_ylabel("return")
    total.set_xlabel("time [s]")
    for ax in (parts, total):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{tr.phase}: rewards (return {tr.reward.sum():.1f})", fontsize=10)
    fig.tight_layout()
    return fig


def outcome(record: dict[str, Any]) -> str:
    """The outcome class of an episode record: success, contact, speed violation or not docked."""
    if record["success"]:
        return "success"
    if record["contact"]:
        return "contact"
    if record["speed_violation_s"] > 0:
        return "speed violation"
    return "not docked"


def summary_figure(
    records: list[dict[str, Any]], harbour: Harbour, position_tolerance: float = 1.0, heading_tolerance: float = 0.05
) -> plt.Figure:
    """Start points on the map coloured by outcome, and histograms of the final errors."""
    fig = plt.figure(figsize=(11.0, 8.0))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
    ax_map = fig.add_subplot(grid[:, 0])
    draw_harbour(ax_map, harbour)
    classes = np.array([outcome(r) for r in records])
    starts = np.array([[r["start_x"], r["start_y"]] for r in records]).reshape(-1, 2)
    for name, colour in OUTCOMES.items():
        chosen = classes == name
        if chosen.any():
            ax_map.plot(starts[chosen, 1], starts[chosen, 0], "o", ms=3, color=colour, label=f"{name} ({chosen.sum()})")
    ax_map.legend(loc="lower right", fontsize=8)
    n, successes = len(records), int(np.sum(classes == "success"))
    ax_map.set_title(f"{n} episodes, {successes} successes", fontsize=10)
    for row, (key, tolerance, label) in enumerate(
        (
            ("final_position_error_m", position_tolerance, "final position error [m]"),
            ("final_heading_error_rad", heading_tolerance, "final heading error [rad]"),
        )
    ):
        ax = fig.add_subplot(grid[row, 1])
        values = np.array([r[key] for r in records], dtype=float)
        values = np.maximum(values[np.isfinite(values)], 1e-4)
        if len(values):
            bins = np.geomspace(min(values.min(), tolerance / 10), max(values.max(), tolerance * 10), 40)
            ax.hist(values, bins=bins, color=PATH)
        ax.set_xscale("log")
        ax.axvline(tolerance, color=HULL, ls="--", label=f"success <= {tolerance:g}")
        ax.set_xlabel(label)
        ax.set_ylabel("episodes")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def reward_map(
    phase: Phase,
    heading: float | None = None,
    vessel: VesselParams | None = None,
    spacing: float = 2.5,
    radius: float | None = 100.0,
    target: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Static reward components on a grid at ``heading`` [rad] and zero speed.

    The grid (``spacing`` [m]) covers ``radius`` [m] around the target, or the whole docking
    area for ``radius=None``. Returns the grid's north ``x`` ``(nx,)`` and east ``y`` ``(ny,)``
    coordinates [m] and each component ``r_<term>`` ``(nx, ny)``, NaN where the safety hull
    touches land (``l = 1``). ``heading`` defaults to the target heading; ``target`` to the
    phase's target pose.
    """
    vessel = vessel or load_vessel()
    target = np.asarray(phase.target_pose if target is None else target, dtype=float)
    heading = float(target[2] if heading is None else heading)
    if radius is None:
        area = phase.harbour.docking_area.vertices
        low, high = area.min(axis=0), area.max(axis=0)
    else:
        low, high = target[:2] - radius, target[:2] + radius
    xs = np.arange(low[0], high[0] + spacing, spacing)
    ys = np.arange(low[1], high[1] + spacing, spacing)
    grid_x, grid_y = np.meshgrid(xs, ys, indexing="ij")
    n = grid_x.size
    eta = np.stack([grid_x.ravel(), grid_y.ravel(), np.full(n, heading)], axis=1)
    m = phase_scene(vessel, phase).measure(eta, np.zeros((n, 3)), np.tile(target, (n, 1)))
    quantities = {
        **m.reward_inputs(np.zeros(n)),  # at rest: no approach speed, no surge, no action change
        "action_change": np.zeros((n, 5)),
        "action_range": vessel.action_high - vessel.action_low,
        "unsafe": np.zeros(n, dtype=bool),  # at rest a vessel clear of the walls can always stop
    }
    parts = reward_components(phase.reward, quantities, phase.harbour.speed_limit)
    land = m.l > 0.5
    maps = {}
    for term in STATIC_TERMS:
        name = f"r_{term}"
        if name in parts:
            maps[name] = np.where(land, np.nan, parts[name]).reshape(grid_x.shape)
    return xs, ys, maps


def reward_map_figure(
    phase: str | Path | Phase,
    heading: float | None = None,
    vessel: VesselParams | None = None,
    spacing: float = 2.5,
    radius: float | None = 100.0,
) -> plt.Figure:
    """One panel per static reward component of ``phase`` and their sum (thesis figures 4.26, 4.37).

    The map covers ``radius`` [m] around the target (``None``: the whole harbour). Terms that
    depend on the motion (r_ddot, r_u, r_rate) are 0 at rest and are not drawn.
    """
    phase = phase if isinstance(phase, Phase) else load_phase(phase)
    vessel = vessel or load_vessel()
    xs, ys, maps = reward_map(phase, heading, vessel, spacing, radius)
    maps["sum"] = np.sum(list(maps.values()), axis=0)
    heading = float(phase.target_pose[2] if heading is None else heading)
    fig, axes = plt.subplots(1, len(maps), figsize=(3.6 * len(maps), 3.8), squeeze=False)
    for ax, (name, values) in zip(axes[0], maps.items(), strict=True):
        draw_harbour(ax, phase.harbour)
        mesh = ax.pcolormesh(ys, xs, values, shading="nearest", cmap="viridis", zorder=1.5)
        fig.colorbar(mesh, ax=ax, shrink=0.6, pad=0.02)
        draw_vessel(ax, vessel, np.array([*phase.target_pose[:2], heading]), color="none", alpha=1.0)
        ax.patches[-1].set_zorder(3)
        berth = phase.harbour.berth_rectangle(phase.target_pose)[:, ::-1]
        ax.add_patch(PolygonPatch(berth, closed=True, fill=False, edgecolor="white", lw=0.8, ls=":", zorder=3))
        ax.set_title(name, fontsize=10)
        if radius is not None:
            ax.set_xlim(ys[0], ys[-1])
            ax.set_ylim(xs[0], xs[-1])
    fig.suptitle(f"{phase.name}: reward at rest, heading {heading:.3f} rad", fontsize=10)
    fig.tight_layout()
    return fig


CONTROLLER_COLOURS = ("#1f4e79", "#c0392b", "#2e8b57", "#8e44ad")
"""Colours of the controllers of :func:`robustness_figure`, in the order their rows come."""


def robustness_figure(rows: list[dict[str, Any]], title: str = "") -> plt.Figure:
    """One panel per axis of a robustness sweep's rows (:meth:`asvdock.evaluation.robustness.Cell.row`): the
    success (solid) and contact (dashed) rates [%] of each controller against the axis's magnitude."""
    axes = list(dict.fromkeys(row["axis"] for row in rows))
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    fig, panels = plt.subplots(1, len(axes), figsize=(3.4 * len(axes) + 0.6, 3.8), sharey=True, squeeze=False)
    for panel, axis in zip(panels[0], axes, strict=True):
        for controller, colour in zip(controllers, CONTROLLER_COLOURS, strict=False):
            mine = [row for row in rows if row["axis"] == axis and row["controller"] == controller]
            magnitude = [row["magnitude"] for row in mine]
            panel.plot(
                magnitude,
                [100 * row["success_rate"] for row in mine],
                "o-",
                ms=4,
                color=colour,
                label=f"{controller}: success",
            )
            panel.plot(
                magnitude,
                [100 * row["contact_rate"] for row in mine],
                "s--",
                ms=3,
                color=colour,
                alpha=0.7,
                label=f"{controller}: contact",
            )
        unit = next(row["unit"] for row in rows if row["axis"] == axis)
        panel.set_title(axis, fontsize=10)
        panel.set_xlabel(f"{AXES[axis].quantity} [{unit}]", fontsize=9)
        panel.set_ylim(-3, 103)
        panel.grid(alpha=0.3)
    panels[0, 0].set_ylabel("episodes [%]")
    panels[0, 0].legend(fontsize=7, loc="center left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def capability_figure(rows: list[dict[str, Any]], title: str = "") -> plt.Figure:
    """A DP capability plot (IMCA M 140 style) of :meth:`asvdock.control.capability.Capability` rows: per
    direction the loads go towards (0 at the top: towards the bow; clockwise: towards starboard), the largest
    holdable scale of the condition (left) and the thrusters' utilisation at the condition (right), at the mean
    wind (solid) and with the gust allowance (dashed); the circle 1 marks the condition as given (left) and all of
    the thrusters' reach (right)."""
    theta = np.radians([row["direction_deg"] for row in rows] + [rows[0]["direction_deg"]])
    circle = np.linspace(0.0, 2.0 * np.pi, 361)
    fig, panels = plt.subplots(1, 2, figsize=(10.0, 6.0), subplot_kw={"projection": "polar"})
    for panel, column, label, unit_circle in (
        (panels[0], "max_scale", "largest holdable scale s", "s = 1: the condition as given"),
        (panels[1], "utilisation", "thruster utilisation at s = 1", "1: all the thrust there is"),
    ):
        for suffix, style, name in (("", "-", "mean wind"), ("_gust", "--", "with the gust allowance")):
            values = [row[column + suffix] for row in rows]
            panel.plot(theta, [*values, values[0]], style, color=PATH, lw=1.6, label=name)
        panel.plot(circle, np.ones_like(circle), ":", color=OUTCOMES["contact"], lw=1.6, label=unit_circle)
        panel.set_theta_zero_location("N")
        panel.set_theta_direction(-1)
        panel.set_xticks(np.radians([0, 45, 90, 135, 180, 225, 270, 315]))
        panel.set_xticklabels(["0\nbow", "45", "90\nstbd", "135", "180\nstern", "225", "270\nport", "315"], fontsize=8)
        panel.set_rlim(0.0, None)
        panel.set_rlabel_position(22.5)
        panel.tick_params(axis="y", labelsize=7)
        panel.set_title(label, fontsize=10, pad=14)
        panel.grid(alpha=0.4)
        panel.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3)
    caption = "direction: the way wind, waves and current go, relative to the bow (0: pushing the ship ahead)"
    fig.suptitle(f"{title}\n{caption}" if title else caption, fontsize=10)
    fig.tight_layout()
    return fig


def episode_figures(
    trajectory: Trajectory,
    harbour: Harbour,
    directory: str | Path,
    prefix: str = "",
    vessel: VesselParams | None = None,
) -> list[Path]:
    """Write the trajectory, state, thruster and reward figures of one episode (PNG + SVG)."""
    directory = Path(directory)
    paths = save_figure(trajectory_figure(trajectory, harbour, vessel), directory / f"{prefix}trajectory")
    paths += save_figure(state_figure(trajectory), directory / f"{prefix}states")
    paths += save_figure(thruster_figure(trajectory), directory / f"{prefix}thrusters")
    paths += save_figure(reward_figure(trajectory), directory / f"{prefix}rewards")
    return paths


def harbour_figure(
    harbour: Harbour, starts: np.ndarray, vessel: VesselParams | None = None, title: str | None = None
) -> plt.Figure:
    """The harbour map (water, obstacles, speed zone, berth rectangles) with the hull berthed at each berth
    and the start poses ``(K, 3)`` [m, m, rad] of a phase as arrows."""
    vessel = vessel or load_vessel()
    extent = np.ptp(harbour.docking_area.vertices, axis=0)
    fig, ax = plt.subplots(figsize=(7.0, max(4.0, min(10.0, 7.0 * extent[0] / max(extent[1], 1.0)))))
    draw_harbour(ax, harbour)
    for berth in harbour.berths:
        draw_vessel(ax, vessel, berth.pose)
        ax.annotate(berth.name, (berth.pose[1], berth.pose[0]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    for start in starts:
        draw_pose(ax, start, PATH, length=25.0)
    ax.plot([], [], "o", color=PATH, ms=3, label=f"{len(starts)} starts")
    ax.plot([], [], color=HULL, lw=6, label="berthed hull")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title or harbour.name, fontsize=10)
    fig.tight_layout()
    return fig
