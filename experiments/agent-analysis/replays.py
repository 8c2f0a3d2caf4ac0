"""What the scripts that replay an evaluation's episodes share: their arguments and what they load.

``contact_states.py`` and ``slow_arrivals.py`` take an agent and the ``metrics.csv`` of its evaluation
(``asvdock evaluate``), with that evaluation's ``--phase`` and ``--current``, and sail some of its
episodes again.
"""

from __future__ import annotations

import argparse
import csv
from collections.abc import Callable

import numpy as np

from asvdock.agents.files import Agent, load_agent
from asvdock.sim.phase import Phase, load_phase, observing


def replay_parser(doc: str) -> argparse.ArgumentParser:
    """A parser with the agent, the metrics.csv and the evaluation's ``--phase`` and ``--current``."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agent")
    parser.add_argument("metrics", help="metrics.csv of asvdock evaluate")
    parser.add_argument("--phase", help="the evaluation's phase (default: the agent's evaluation phase)")
    parser.add_argument("--current", nargs=2, type=float, metavar=("SPEED", "DIRECTION"))
    return parser


def replay_setup(args: argparse.Namespace) -> tuple[Agent, Phase, tuple[float, float] | None]:
    """The agent, the phase as it observes it, and the current (speed [m/s], direction [rad]) or None."""
    agent = load_agent(args.agent)
    phase = observing(load_phase(args.phase or agent.evaluation_phase), agent.observation_names)
    current = None if args.current is None else (args.current[0], float(np.deg2rad(args.current[1])))
    return agent, phase, current


def metric_rows(path: str, keep: Callable[[dict[str, str]], bool]) -> list[dict[str, str]]:
    """The rows of a metrics.csv for which ``keep`` is true."""
    with open(path) as handle:
        return [row for row in csv.DictReader(handle) if keep(row)]
