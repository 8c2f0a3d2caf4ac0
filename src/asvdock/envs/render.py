"""``render_mode="rgb_array"``: the harbour and the vessel as an RGB image."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from asvdock.chart.plotting import HULL, draw_harbour, draw_pose, draw_thrust, draw_vessel, figure_to_array
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams

FRAME_SIZE = (6.4, 4.8)  # [inch] at 100 dpi: 640 x 480 pixels


class HarbourRenderer:
    """Draws frames of one vessel in a harbour; the map is drawn once and reused."""

    def __init__(self, harbour: Harbour, vessel: VesselParams) -> None:
        self.vessel = vessel
        self.fig, self.ax = plt.subplots(figsize=FRAME_SIZE, dpi=100)
        draw_harbour(self.ax, harbour)
        self.fig.tight_layout()
        self._base_artists = len(self.ax.patches), len(self.ax.lines), len(self.ax.texts)

    def draw(self, eta: np.ndarray, target: np.ndarray, action: np.ndarray | None) -> np.ndarray:
        """An RGB frame ``(480, 640, 3)`` of the vessel at ``eta`` heading for ``target``."""
        self._clear_dynamic()
        draw_pose(self.ax, target, HULL, length=25.0)
        draw_vessel(self.ax, self.vessel, eta)
        if action is not None:
            draw_thrust(self.ax, self.vessel, eta, action)
        return figure_to_array(self.fig)

    def _clear_dynamic(self) -> None:
        patches, lines, texts = self._base_artists
        for artist in list(self.ax.patches[patches:]) + list(self.ax.lines[lines:]) + list(self.ax.texts[texts:]):
            artist.remove()

    def close(self) -> None:
        plt.close(self.fig)


class FirstVesselRenderer:
    """The frames ``render()`` of the environments returns: the first vessel of a simulator in its episode's
    harbour (``harbours[harbour_index[0]]``), the map redrawn when that episode is in another harbour."""

    def __init__(self) -> None:
        self._renderer: HarbourRenderer | None = None
        self._harbour: Harbour | None = None

    def draw(self, sim, action: np.ndarray | None) -> np.ndarray:
        """An RGB frame of vessel 0 of ``sim`` (a ``DockingSimulator``) with its last ``action``."""
        harbour = sim.harbours[int(sim.harbour_index[0])]
        if self._renderer is None or harbour is not self._harbour:
            self.close()
            self._renderer, self._harbour = HarbourRenderer(harbour, sim.vessel), harbour
        return self._renderer.draw(sim.eta[0], sim.target[0], action)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
