"""Training curves from a run's monitor files: mean episode return vs interactions (thesis figure 4.1)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from asvdock.plotting import plt


def read_monitor(run_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Episode returns, lengths and wall times [s] of every segment, in the order they ended.

    Interactions are counted as the cumulative episode lengths.
    """
    returns, lengths, times = [], [], []
    offset = 0.0
    for path in sorted((run_dir / "monitor").glob("segment-*.monitor.csv"), key=_segment_number):
        with path.open() as stream:
            rows = list(csv.DictReader(line for line in stream if not line.startswith("#")))
        returns += [float(r["r"]) for r in rows]
        lengths += [int(r["l"]) for r in rows]
        times += [offset + float(r["t"]) for r in rows]
        if rows:
            offset = times[-1]
    return np.array(returns), np.array(lengths), np.array(times)


def _segment_number(path: Path) -> int:
    return int(path.name.split(".")[0].split("-")[1])


def smoothed(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over ``window`` episodes."""
    if len(values) == 0:
        return values
    cumulative = np.cumsum(np.insert(values, 0, 0.0))
    counts = np.minimum(np.arange(1, len(values) + 1), window)
    return (cumulative[1:] - cumulative[np.arange(1, len(values) + 1) - counts]) / counts


def write_training_curve(run_dir: str | Path, window: int = 100) -> Path | None:
    """Write ``training_curve.png`` and ``.svg``; None if no episode has ended yet."""
    run_dir = Path(run_dir)
    returns, lengths, _ = read_monitor(run_dir)
    if len(returns) == 0:
        return None
    interactions = np.cumsum(lengths)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(interactions, returns, ".", ms=2, alpha=0.25, color="#7f8c8d", label="episode")
    ax.plot(interactions, smoothed(returns, window), color="#c0392b", label=f"mean of last {window}")
    ax.set_xlabel("interactions (vessel-steps)")
    ax.set_ylabel("episode return")
    ax.set_title(run_dir.name)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    for suffix in ("png", "svg"):
        fig.savefig(run_dir / f"training_curve.{suffix}", dpi=120)
    plt.close(fig)
    return run_dir / "training_curve.png"
