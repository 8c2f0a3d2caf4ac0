"""Start sets of evaluations: starts recorded in an evaluation's CSV, the targets for given starts, and the
thesis's own test starts (``thesis_tables.csv``) with the thesis's robustness current."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from asvdock.model.geometry import wrap_angle
from asvdock.sim.phase import Phase
from asvdock.util.config import ConfigError, data_path

THESIS_CURRENT = (0.25, math.pi / 4)
"""The thesis's robustness current: 0.25 m/s towards 45 degrees (spec section 2)."""


def closest_targets(phase: Phase, states: np.ndarray) -> np.ndarray:
    """Target poses ``(N, 3)`` for given starts: the phase's target with the heading offset
    (quay on port or starboard, spec section 7) closest to each start's heading."""
    states = np.atleast_2d(np.asarray(states, dtype=float))
    offsets = np.asarray(phase.start.target_heading_offsets)
    headings = wrap_angle(phase.target_pose[2] + offsets)
    choice = np.abs(wrap_angle(states[:, 2:3] - headings[None])).argmin(axis=1)
    targets = np.tile(phase.target_pose, (len(states), 1))
    targets[:, 2] = headings[choice]
    return targets


def recorded_starts(rows: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    """The start states ``(E, 6)`` [x, y, psi, u, v, r] and targets ``(E, 3)`` of episode records (rows of a
    metrics.csv, or :attr:`Evaluation.records`), to run those episodes again."""
    starts = [[float(row[f"start_{k}"]) for k in ("x", "y", "psi", "u", "v", "r")] for row in rows]
    targets = [[float(row[f"target_{k}"]) for k in ("x", "y", "psi")] for row in rows]
    return np.array(starts).reshape(-1, 6), np.array(targets).reshape(-1, 3)


def read_starts_file(
    path: str | Path, failed_only: bool = False, role: str = "starts file"
) -> tuple[np.ndarray, np.ndarray]:
    """The start states ``(E, 6)`` and targets ``(E, 3)`` of a CSV of episode rows: an evaluation's
    ``metrics.csv``, a ``--failed-starts`` file or any CSV with the ``start_*`` and ``target_*`` columns.
    ``failed_only``: only rows whose ``success`` column is not True (all rows where there is none).
    Raises ``FileNotFoundError`` or ``ValueError`` naming ``role`` and the file."""
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"{role}: no file {file}")
    with file.open(newline="") as handle:
        rows = [row for row in csv.DictReader(handle) if not (failed_only and row.get("success") == "True")]
    if not rows:
        raise ValueError(f"{role} {file}: no {'failed episodes' if failed_only else 'rows'} to run")
    try:
        return recorded_starts(rows)
    except KeyError as error:
        raise ValueError(f"{role} {file}: lacks the column {error} of an evaluation's metrics.csv") from error
    except ValueError as error:
        raise ValueError(f"{role} {file}: {error}") from error


@dataclass(frozen=True)
class ThesisStart:
    """One distinct test start of the thesis's tables (``thesis_tables.csv``)."""

    state: tuple[float, ...]
    """[x, y, psi, u, v, r] [m, m, rad, m/s, m/s, rad/s]."""
    current: tuple[float, float]
    """(speed [m/s], direction [rad])."""
    duration_s: float
    tables: tuple[str, ...]
    """The tables or figures that report this start."""


def thesis_starts(phase: str, path: str | Path | None = None) -> list[ThesisStart]:
    """The thesis's distinct test starts of ``phase`` (identical start, current and length merged)."""
    path = Path(path) if path is not None else data_path("thesis_tables.csv")
    with path.open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    found: dict[tuple, list[str]] = {}
    for row in rows:
        if row["phase"] != phase:
            continue
        state = tuple(float(row[k]) for k in ("x", "y", "psi", "u", "v", "r"))
        current = THESIS_CURRENT if float(row["current"] or 0) > 0 else (0.0, 0.0)
        key = (state, current, float(row["duration_s"]))
        found.setdefault(key, [])
        if row["table"] not in found[key]:
            found[key].append(row["table"])
    if not found:
        phases = sorted({row["phase"] for row in rows})
        raise ConfigError(f"{path}: no thesis test starts for phase '{phase}'; phases with starts: {phases}")
    return [
        ThesisStart(state, current, duration, tuple(tables)) for (state, current, duration), tables in found.items()
    ]
