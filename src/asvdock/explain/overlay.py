"""Relative contributions drawn beside the docking episode, frame by frame (issue 6, item 5).

Each frame shows the harbour with the vessel, its track so far and the target (left) and,
for every action, the relative contributions ``|phi_j| / sum_i |phi_i|`` (eq. 3.39) of
the states at that instant as one stacked bar (right). Frames are written as a GIF with imageio.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import matplotlib.pyplot as plt
import numpy as np

from asvdock.chart.plotting import HULL, draw_harbour, draw_pose, draw_vessel, figure_to_array
from asvdock.explain.analysis import relative_contribution
from asvdock.explain.figures import OUTPUT_LABELS, STATE_LABELS, input_colours
from asvdock.explain.shapley import Explanation
from asvdock.explain.states import Episode
from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.util.files import atomic_output


def contribution_frames(
    episode: Episode,
    explanation: Explanation,
    harbour: Harbour,
    every: int = 10,
    vessel: VesselParams | None = None,
) -> np.ndarray:
    """RGB frames ``(F, H, W, 3)``, one every ``every`` steps of the episode."""
    if len(explanation.values) != len(episode.observations):
        raise ValueError("the explanation must cover every step of the episode")
    if every < 1:
        raise ValueError(f"every must be at least 1, got {every}")
    vessel = vessel or load_vessel()
    shares = relative_contribution(explanation.values)  # (T, d, k)
    colors = input_colours(len(explanation.input_names))
    states = [STATE_LABELS.get(n, n) for n in explanation.input_names]
    actions = [OUTPUT_LABELS.get(n, n) for n in explanation.output_names]
    fig, (chart, bars) = plt.subplots(1, 2, figsize=(11, 4.8), dpi=90, gridspec_kw={"width_ratios": [1.2, 1]})
    draw_harbour(chart, harbour)
    base_patches, base_lines = len(chart.patches), len(chart.lines)
    frames = []
    for t in range(0, len(episode.observations), every):
        for artist in [*chart.patches[base_patches:], *chart.lines[base_lines:]]:
            artist.remove()
        chart.plot(episode.eta[: t + 1, 1], episode.eta[: t + 1, 0], color=HULL, lw=0.8)
        draw_pose(chart, episode.target, HULL, length=25.0)
        draw_vessel(chart, vessel, episode.eta[t])
        chart.set_title(f"t = {t} s", fontsize=10)
        bars.clear()
        left = np.zeros(len(actions))
        for j, label in enumerate(states):
            bars.barh(actions, shares[t, j], left=left, color=colors[j], label=label)
            left += shares[t, j]
        bars.set_xlim(0, 1)
        bars.invert_yaxis()
        bars.set_xlabel("relative contribution (eq. 3.39)")
        bars.legend(ncol=3, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 1.25))
        fig.tight_layout()
        frames.append(figure_to_array(fig))
    plt.close(fig)
    return np.stack(frames)


def write_contribution_gif(
    episode: Episode, explanation: Explanation, harbour: Harbour, path: str | Path, every: int = 10, fps: float = 8
) -> Path:
    """Write :func:`contribution_frames` as a GIF; returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = contribution_frames(episode, explanation, harbour, every)
    with atomic_output(path) as temporary:
        iio.imwrite(temporary, frames, extension=".gif", duration=1000.0 / fps, loop=0)
    return path
