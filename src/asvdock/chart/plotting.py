"""Drawing the harbour and the vessel with matplotlib (shared by rendering, figures and animations).

Maps are drawn with East (y) to the right and North (x) up, as a chart.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon as PolygonPatch

from asvdock.model.geometry import body_to_world
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams
from asvdock.util.files import atomic_output

LAND = "#d9cfb8"
WATER = "#dcecf7"
ZONE = "#7fa7c9"
BERTH = "#2e8b57"
HULL = "#c0392b"


def _chart(points: np.ndarray) -> np.ndarray:
    """NED (x north, y east) points ``(..., 2)`` as chart (east, north) for plotting."""
    return points[..., ::-1]


def draw_harbour(ax: Axes, harbour: Harbour, margin: float = 60.0) -> None:
    """Land, water (docking area S_s), the obstacles in it, the speed zone S_h and every berth rectangle and pose."""
    area = harbour.docking_area.vertices
    low, high = area.min(axis=0) - margin, area.max(axis=0) + margin
    ax.set_facecolor(LAND)
    ax.add_patch(PolygonPatch(_chart(area), closed=True, facecolor=WATER, edgecolor="#555555", lw=1.0))
    for obstacle in harbour.obstacles:
        ax.add_patch(PolygonPatch(_chart(obstacle.vertices), closed=True, facecolor=LAND, edgecolor="#555555", lw=0.8))
    ax.add_patch(
        PolygonPatch(
            _chart(harbour.speed_zone.vertices),
            closed=True,
            fill=False,
            edgecolor=ZONE,
            lw=1.0,
            ls="--",
            label=f"harbour (limit {harbour.speed_limit:g} m/s)",
        )
    )
    for berth in harbour.berths:
        ax.add_patch(
            PolygonPatch(_chart(harbour.berth_rectangle(berth.pose)), closed=True, fill=False, edgecolor=BERTH, lw=1.2)
        )
        draw_pose(ax, berth.pose, BERTH, length=30.0)
    ax.set_xlim(low[1], high[1])
    ax.set_ylim(low[0], high[0])
    ax.set_aspect("equal")
    ax.set_xlabel("East y [m]")
    ax.set_ylabel("North x [m]")


def draw_pose(ax: Axes, pose: np.ndarray, color: str, length: float = 20.0) -> None:
    """A dot at the pose's position with an arrow along its heading."""
    x, y, psi = pose
    ax.plot([y], [x], "o", color=color, ms=3)
    ax.arrow(
        y,
        x,
        length * np.sin(psi),
        length * np.cos(psi),
        color=color,
        width=0.8,
        head_width=5,
        length_includes_head=True,
    )


def draw_vessel(ax: Axes, vessel: VesselParams, eta: np.ndarray, color: str = HULL, alpha: float = 0.9) -> None:
    """The hull outline at pose ``eta`` (3,)."""
    hull = body_to_world(vessel.hull, np.asarray(eta, float)[None])[0]
    ax.add_patch(PolygonPatch(_chart(hull), closed=True, facecolor=color, edgecolor="black", lw=0.6, alpha=alpha))


def draw_thrust(ax: Axes, vessel: VesselParams, eta: np.ndarray, action: np.ndarray, scale: float = 0.25) -> None:
    """Thrust vectors of the azimuths and the tunnel thruster [kN, drawn ``scale`` m per kN]."""
    f1, f2, f3, a1, a2 = action
    origins = np.vstack([vessel.azimuth_positions, vessel.tunnel_position])
    forces = np.array([[f1 * np.cos(a1), f1 * np.sin(a1)], [f2 * np.cos(a2), f2 * np.sin(a2)], [0.0, f3]])
    pose = np.asarray(eta, float)[None]
    start = body_to_world(origins, pose)[0]
    end = body_to_world(origins + scale * forces, pose)[0]
    for (x0, y0), (x1, y1) in zip(start, end, strict=True):
        ax.annotate("", xy=(y1, x1), xytext=(y0, x0), arrowprops={"arrowstyle": "->", "color": "#1f4e79", "lw": 1.2})


def figure_to_array(fig: plt.Figure) -> np.ndarray:
    """The figure's pixels as an RGB ``uint8`` array ``(H, W, 3)``."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def draw_current(ax: Axes, current: tuple[float, float], length: float = 0.09) -> None:
    """An arrow in the upper left corner pointing where the current flows, labelled with its speed.

    ``current`` = (speed [m/s], direction [rad] from North, the way the water moves); nothing is
    drawn for a zero speed. ``length`` is the arrow's length as a fraction of the axes.
    """
    speed, direction = current
    if speed <= 0:
        return
    x0, y0 = 0.12, 0.86
    dx, dy = length * np.sin(direction), length * np.cos(direction)
    ax.annotate(
        "",
        xy=(x0 + dx / 2, y0 + dy / 2),
        xytext=(x0 - dx / 2, y0 - dy / 2),
        xycoords="axes fraction",
        arrowprops={"arrowstyle": "-|>", "color": "#1f4e79", "lw": 2.0},
    )
    ax.text(x0, y0 - 0.075, f"current\n{speed:g} m/s", transform=ax.transAxes, ha="center", va="top", fontsize=8)


def save_figure(
    fig: plt.Figure, stem: str | Path, formats: tuple[str, ...] = ("png", "svg"), dpi: int = 120
) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.svg`` (creating the folder, each file atomically) and close it;
    returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        with atomic_output(path) as temporary:
            fig.savefig(temporary, dpi=dpi, format=fmt)
        paths.append(path)
    plt.close(fig)
    return paths
