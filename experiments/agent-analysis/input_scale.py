"""How far one metre at the target moves an agent's normalised position inputs.

    python experiments/agent-analysis/input_scale.py LP3-precise LP4-precise LP5-precise LP3 LP4 LP5

Prints, per agent, the running standard deviation of x~, y~ (and of x_near, y_near where the agent
reads them) that its observations are divided by, and what a metre is in those units. Used in
experiments/history/results-2026-12-20.md ("A metre at the target is a few hundredths of an input").
"""

from __future__ import annotations

import argparse

import numpy as np

from asvdock.agents.files import load_agent

POSITION_INPUTS = ("x_tilde", "y_tilde", "x_near", "y_near")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agents", nargs="+", help="agent files or bundled names")
    args = parser.parse_args()
    for name in args.agents:
        agent = load_agent(name)
        std = np.sqrt(np.asarray(agent.obs_var, dtype=float) + agent.epsilon)
        parts = [
            f"{input_name} std {std[index]:.1f} m (1 m = {1 / std[index]:.3f})"
            for index, input_name in enumerate(agent.observation_names)
            if input_name in POSITION_INPUTS
        ]
        print(f"{name}: " + "; ".join(parts))


if __name__ == "__main__":
    main()
