"""Animation: a GIF of the expected size and frame count; MP4 only where ffmpeg exists."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from asvdock.agents.controllers import constant_controller
from asvdock.evaluation.rollout import evaluate
from asvdock.sim.phase import load_phase
from asvdock.viz.animation import EpisodeAnimator, animate, frame_rows, mp4_available


@pytest.fixture(scope="module")
def trajectory():
    start = [[317.0, 664.0, 0.334, 3.0, 0.0, 0.0]]
    result = evaluate(constant_controller([0.2, 0.2, 0.5, 0.3, 0.3]), "LP5", starts=start, max_steps=60, keep=1)
    return result.trajectories[0]


def test_frame_rows_subsample_and_keep_the_last():
    class Stub:
        steps, time_step = 23, 1.0

    assert frame_rows(Stub(), 5.0).tolist() == [0, 5, 10, 15, 20, 23]


def test_gif_is_written_with_the_expected_size_and_frames(tmp_path, trajectory):
    paths = animate(trajectory, load_phase("LP5").harbour, tmp_path / "episode.gif", every_s=10.0, mp4=False)
    assert paths == [tmp_path / "episode.gif"]
    frames = iio.imread(paths[0], index=None)
    assert frames.shape[:3] == (7, 720, 480)  # t = 0, 10, ..., 60 s
    assert not np.array_equal(frames[0], frames[-1])  # the vessel moved
    assert frames[0].std() > 10


def test_frames_show_the_moving_hull(trajectory):
    animator = EpisodeAnimator(trajectory, load_phase("LP5").harbour)
    try:
        first, again, last = animator.frame(0), animator.frame(0), animator.frame(trajectory.steps)
    finally:
        animator.close()
    assert first.shape == (720, 480, 3)
    np.testing.assert_array_equal(first, again)  # blitting restores the map exactly
    assert np.abs(first.astype(int) - last.astype(int)).sum() > 0


@pytest.mark.skipif(not mp4_available(), reason="ffmpeg is not installed")
def test_mp4_where_ffmpeg_exists(tmp_path, trajectory):
    paths = animate(trajectory, load_phase("LP5").harbour, tmp_path / "episode.gif", every_s=20.0)
    assert paths[-1].suffix == ".mp4" and paths[-1].stat().st_size > 0
