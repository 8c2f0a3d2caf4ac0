"""Animation of one docking episode: GIF always (Pillow), MP4 where ffmpeg is available (imageio).

The harbour map is drawn once; each frame only moves the hull polygon, the thrust arrows,
the path and the text (time, speed over ground, surge against the harbour's limit), so a
20-minute episode subsampled every 5 s takes a few seconds to render.
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import imageio.v3 as iio
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon as PolygonPatch
from PIL import Image

from asvdock.chart.plotting import HULL, draw_current, draw_harbour, draw_pose
from asvdock.evaluation.metrics import Trajectory
from asvdock.model.geometry import body_to_world
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.util.files import atomic_output

FRAME_SIZE = (4.8, 7.2)
"""Frame size [inch] at :data:`FRAME_DPI`: 480 x 720 pixels (the harbour is tall)."""
FRAME_DPI = 100
THRUST_SCALE = 0.8
"""Drawn length of a thrust vector [m per kN]."""


def mp4_available() -> bool:
    """True if an ffmpeg executable (or the imageio-ffmpeg package) can write MP4."""
    return shutil.which("ffmpeg") is not None or importlib.util.find_spec("imageio_ffmpeg") is not None


class EpisodeAnimator:
    """Draws frames of one trajectory on a map drawn once."""

    def __init__(self, trajectory: Trajectory, harbour: Harbour, vessel: VesselParams | None = None) -> None:
        self.trajectory, self.vessel = trajectory, vessel or load_vessel()
        self.fig, self.ax = plt.subplots(figsize=FRAME_SIZE, dpi=FRAME_DPI)
        ax = self.ax
        draw_harbour(ax, harbour)
        draw_pose(ax, trajectory.target, HULL, length=30.0)
        draw_current(ax, trajectory.current)
        (self.path,) = ax.plot([], [], color="#1f4e79", lw=1.0)
        self.hull = PolygonPatch(np.zeros((5, 2)), closed=True, facecolor=HULL, edgecolor="black", lw=0.6, zorder=3)
        ax.add_patch(self.hull)
        self.arrows = ax.quiver(
            np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
            angles="xy", scale_units="xy", scale=1.0, color="#1f4e79", width=0.008, zorder=4,
        )  # fmt: skip
        self.text = ax.text(
            0.98, 0.99, "", transform=ax.transAxes, va="top", ha="right", multialignment="left",
            fontsize=8, family="monospace", zorder=5,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
        )  # fmt: skip
        ax.set_title(trajectory.phase, fontsize=10)
        self.fig.tight_layout()
        # Blitting: the static map is rendered once; each frame redraws only the moving artists.
        self.dynamic = (self.path, self.hull, self.arrows, self.text)
        for artist in self.dynamic:
            artist.set_animated(True)
        self.fig.canvas.draw()
        self.background = self.fig.canvas.copy_from_bbox(self.fig.bbox)

    def frame(self, row: int) -> np.ndarray:
        """The RGB frame ``(720, 480, 3)`` of state row ``row``."""
        tr, vessel = self.trajectory, self.vessel
        eta = tr.eta[row]
        self.hull.set_xy(body_to_world(vessel.hull, eta[None])[0][:, ::-1])
        self.path.set_data(tr.eta[: row + 1, 1], tr.eta[: row + 1, 0])
        action = tr.action[min(max(row - 1, 0), tr.steps - 1)] if tr.steps else np.zeros(5)
        f1, f2, f3, a1, a2 = action
        origins = np.vstack([vessel.azimuth_positions, vessel.tunnel_position])
        forces = np.array([[f1 * np.cos(a1), f1 * np.sin(a1)], [f2 * np.cos(a2), f2 * np.sin(a2)], [0.0, f3]])
        start = body_to_world(origins, eta[None])[0]
        end = body_to_world(origins + THRUST_SCALE * forces, eta[None])[0]
        self.arrows.set_offsets(start[:, ::-1])
        self.arrows.set_UVC(end[:, 1] - start[:, 1], end[:, 0] - start[:, 0])
        u, v, _ = tr.nu[row]
        over = tr.h[row] > 0.5 and u > tr.speed_limit
        zone = f"in harbour, limit {tr.speed_limit:g} m/s" if tr.h[row] > 0.5 else "outside harbour"
        self.text.set_text(
            f"t = {row * tr.time_step:6.0f} s\n"
            f"u = {u:5.2f} m/s{'  OVER LIMIT' if over else ''}\n"
            f"speed = {np.hypot(u, v):5.2f} m/s\n"
            f"d_d = {tr.d_d[row]:7.1f} m\n{zone}" + ("\nCONTACT" if tr.l[row] > 0.5 else "")
        )
        self.text.set_color(HULL if over or tr.l[row] > 0.5 else "black")
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        for artist in self.dynamic:
            self.ax.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        plt.close(self.fig)


def frame_rows(trajectory: Trajectory, every_s: float) -> np.ndarray:
    """State rows shown: every ``every_s`` seconds, always with the last one."""
    every = max(1, round(every_s / trajectory.time_step))
    rows = np.arange(0, trajectory.steps + 1, every)
    return rows if rows[-1] == trajectory.steps else np.append(rows, trajectory.steps)


def write_gif(frames: np.ndarray, path: Path, fps: float, colors: int = 64) -> None:
    """Write RGB frames ``(F, H, W, 3)`` as a looping GIF with one palette taken from the first frame
    (the map does not change, so one palette fits all frames and encoding is fast)."""
    palette = Image.fromarray(frames[0]).quantize(colors=colors, method=Image.Quantize.FASTOCTREE)
    images = [Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE) for frame in frames]
    with atomic_output(path) as temporary:
        images[0].save(
            temporary, format="GIF", save_all=True, append_images=images[1:], duration=round(1000.0 / fps), loop=0
        )


def animate(
    trajectory: Trajectory,
    harbour: Harbour,
    path: str | Path,
    vessel: VesselParams | None = None,
    every_s: float = 5.0,
    fps: float = 10.0,
    mp4: bool = True,
) -> list[Path]:
    """Write ``path`` (a GIF) showing one frame every ``every_s`` simulated seconds at ``fps``, and
    the same as MP4 beside it when ``mp4`` and ffmpeg is available. Returns the written paths."""
    path = Path(path).with_suffix(".gif")
    path.parent.mkdir(parents=True, exist_ok=True)
    animator = EpisodeAnimator(trajectory, harbour, vessel)
    try:
        frames = np.stack([animator.frame(int(row)) for row in frame_rows(trajectory, every_s)])
    finally:
        animator.close()
    write_gif(frames, path, fps)
    written = [path]
    if mp4 and mp4_available():
        video = path.with_suffix(".mp4")
        with atomic_output(video) as temporary:
            iio.imwrite(temporary, frames, extension=".mp4", fps=fps)
        written.append(video)
    return written
