"""How many of a phase's starts does a variant's start rules redraw?

Draws ``--starts`` starts of PHASE (``--seed``) and counts those VARIANT would not keep
(``DockingSimulator.valid_starts``: for the ``*-recoverable`` variants the starts that the contact
shield cannot keep clear, for ``LP5-braking-margin`` the sea starts that full astern keeps less than
0.2 m/s under the speed limit)::

    python experiments/agent-analysis/redrawn_starts.py LP2-a LP2-a-recoverable
    python experiments/agent-analysis/redrawn_starts.py LP4 LP4-recoverable --current 0.25 45
    python experiments/agent-analysis/redrawn_starts.py LP5 LP5-braking-margin

``--write FILE`` writes the redrawn starts as a CSV with the start and target columns of an
evaluation's ``metrics.csv``, which ``asvdock evolve --replay-file`` and a phase's ``replay_file``
read (every row counts: the file has no ``success`` column)::

    python experiments/agent-analysis/redrawn_starts.py LP5 LP5-braking-margin --starts 200000 --seed 21 \
        --write experiments/training-studies/configs/lp5-tight-braking-starts.csv

``--figure STEM`` also draws the harbour with the redrawn starts' hulls (STEM.png and STEM.svg)::

    python experiments/agent-analysis/redrawn_starts.py LP2-a LP2-a-recoverable \
        --figure docs/figures/results/redrawn-starts-LP2-a

Used in experiments/history/results-2026-12-20.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from asvdock.chart.plotting import draw_harbour, draw_vessel, save_figure
from asvdock.evaluation.rollout import write_csv
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator

ZOOM_MARGIN = 60.0
"""[m] Chart around the drawn starts."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("phase")
    parser.add_argument("variant")
    parser.add_argument("--starts", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--current", nargs=2, type=float, metavar=("SPEED", "DIRECTION"), help="[m/s, degrees]")
    parser.add_argument("--figure", metavar="STEM", help="draw the redrawn starts (STEM.png, STEM.svg)")
    parser.add_argument("--write", metavar="FILE", help="write the redrawn starts as a replay CSV")
    args = parser.parse_args()
    current = None if args.current is None else (args.current[0], float(np.deg2rad(args.current[1])))
    rng = np.random.default_rng(args.seed)
    drawn = DockingSimulator(load_phase(args.phase), args.starts, current=current).sample_starts(rng, args.starts)
    eta, nu_r, target, speed, direction = drawn
    variant = DockingSimulator(load_phase(args.variant), args.starts, current=current)
    redrawn = ~variant.valid_starts(eta, nu_r, speed, direction, rng)
    print(f"{args.variant} redraws {redrawn.sum()} of {args.starts} starts of {args.phase} ({redrawn.mean():.2%})")
    if args.write:
        write_starts(args.write, eta[redrawn], nu_r[redrawn], target[redrawn], speed[redrawn], direction[redrawn])
        print("wrote", args.write)
    if args.figure:
        title = f"{args.phase}: the {redrawn.sum()} of {args.starts} starts {args.variant} redraws"
        paths = save_figure(redrawn_figure(variant, eta[redrawn], nu_r[redrawn, 0], title), args.figure)
        print("wrote", *paths)


COLUMNS = (
    *("start_x", "start_y", "start_psi", "start_u", "start_v", "start_r"),
    *("target_x", "target_y", "target_psi", "current_speed_m_s", "current_direction_rad"),
)


def write_starts(
    path: str, eta: np.ndarray, nu_r: np.ndarray, target: np.ndarray, speed: np.ndarray, direction: np.ndarray
) -> None:
    """Starts as rows of ``metrics.csv``'s start, target and current columns [m, rad, m/s]."""
    rows = np.column_stack([eta, nu_r, target, speed, direction])
    records = [{"episode": i, **dict(zip(COLUMNS, map(float, row), strict=True))} for i, row in enumerate(rows)]
    write_csv(Path(path), records)


def redrawn_figure(sim: DockingSimulator, eta: np.ndarray, surge: np.ndarray, title: str) -> plt.Figure:
    """The harbour around the starts, with each start's hull at its pose coloured by its surge [m/s]."""
    fig, ax = plt.subplots(figsize=(6, 6.5), layout="constrained")
    draw_harbour(ax, sim.phase.harbour)
    colours = plt.get_cmap("viridis")(np.abs(surge) / max(np.abs(surge).max(), 1e-9))
    for pose, colour in zip(eta, colours, strict=True):
        draw_vessel(ax, sim.vessel, pose, color=colour, alpha=0.6)
    if len(eta):
        low, high = eta[:, :2].min(axis=0) - ZOOM_MARGIN, eta[:, :2].max(axis=0) + ZOOM_MARGIN
        ax.set_xlim(low[1], high[1])
        ax.set_ylim(low[0], high[0])
    scale = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0.0, np.abs(surge).max(initial=0.0)))
    fig.colorbar(scale, ax=ax, label="|u| at the start [m/s]", shrink=0.8)
    ax.set_title(title, fontsize=10)
    return fig


if __name__ == "__main__":
    main()
