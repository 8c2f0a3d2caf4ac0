"""Training curves (thesis figure 4.1) and progress figures of a run: return, success and contact
against interactions.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from asvdock.chart.plotting import plt, save_figure
from asvdock.util.files import atomic_output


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
        with atomic_output(run_dir / f"training_curve.{suffix}") as temporary:
            fig.savefig(temporary, dpi=120, format=suffix)
    plt.close(fig)
    return run_dir / "training_curve.png"


def write_progress(rows: list[dict[str, float]], out: str | Path, title: str = "") -> list[Path]:
    """``progress.csv`` and the figure ``progress.png`` / ``.svg`` (rates and median error vs interactions)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / "progress.csv") as temporary, temporary.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    millions = np.array([row["interactions"] for row in rows], dtype=float) / 1e6
    fig, (success, failures, error) = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    success.plot(millions, [100 * row["success_rate"] for row in rows], "o-", ms=3, color="#27ae60")
    success.set_ylabel("success [%]")
    failure_kinds = (("contact_rate", "contact", "#c0392b"), ("violation_rate", "speed violation", "#8e44ad"))
    for key, label, colour in failure_kinds:
        failures.plot(millions, [100 * row[key] for row in rows], "o-", ms=3, color=colour, label=label)
    failures.set_ylabel("episodes [%]")
    failures.set_ylim(bottom=0)
    failures.legend(loc="lower right")
    error.plot(millions, [row["median_final_position_error_m"] for row in rows], "s-", ms=3, color="#2c3e50")
    error.set_ylabel("median final\nposition error [m]")
    error.set_ylim(bottom=0)
    error.set_xlabel("interactions [millions of vessel-steps]")
    for ax in (success, failures, error):
        ax.grid(alpha=0.3)
    success.set_title(title)
    fig.tight_layout()
    return [out / "progress.csv", *save_figure(fig, out / "progress")]
