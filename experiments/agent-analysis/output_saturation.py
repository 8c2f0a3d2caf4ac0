"""How often a PPO agent's network output lies where its exploration noise cannot move the action.

    asvdock evaluate LP3 --episodes 200 --seed 1 --out /tmp/lp3
    python experiments/agent-analysis/output_saturation.py LP3 /tmp/lp3/metrics.csv

Sails the agent (deterministic, as the evaluation) from the starts of the ``metrics.csv`` on its
evaluation phase for ``--seconds`` (default 200) and, per action, prints the share of the steps at
which the network's output lies beyond the bound of ``saturation_penalty`` and the median |output|:
for an agent with SB3's linear mean, the mean beyond the action clip (1), where noise of the printed
standard deviation never changes the applied action; for one with the mean bounded by tanh, the
output before the tanh beyond 2, where tanh' is below 0.07 and scales the policy gradient on the mean
down by as much. Used in docs/training.md and experiments/training-studies/configs/README.md.
"""

from __future__ import annotations

import argparse
import csv

import numpy as np
import torch
from sea_starts import started

from asvdock.agents.files import load_agent
from asvdock.rl.policies import CLIP_SATURATION_BOUND, TANH_SATURATION_BOUND
from asvdock.sim.phase import load_phase, observing


def network_outputs(agent, phase, rows: list[dict[str, str]], seconds: int) -> np.ndarray:
    """(seconds x episodes, k) the network's output before any tanh, every step of every episode."""
    simulator = started(phase, rows)
    network = agent.actor[:-1] if agent.layout.output == "tanh" else agent.actor
    observations, outputs = simulator.observations(), []
    for _ in range(seconds):
        with torch.no_grad():
            outputs.append(network(torch.as_tensor(agent.normalise(observations), dtype=torch.float32)).numpy())
        observations, *_ = simulator.step(agent.act(observations))
    return np.concatenate(outputs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agent")
    parser.add_argument("metrics", help="metrics.csv of asvdock evaluate (its starts are sailed again)")
    parser.add_argument("--seconds", type=int, default=200, help="steps sailed from each start [s]")
    args = parser.parse_args()
    agent = load_agent(args.agent)
    if agent.log_std is None:
        parser.error(f"{args.agent} is not a PPO agent: it has no exploration noise")
    with open(args.metrics) as handle:
        rows = list(csv.DictReader(handle))
    phase = observing(load_phase(agent.evaluation_phase), agent.observation_names)
    outputs = network_outputs(agent, phase, rows, args.seconds)
    bound = TANH_SATURATION_BOUND if agent.layout.output == "tanh" else CLIP_SATURATION_BOUND
    noise = np.exp(agent.log_std.numpy())
    print(f"{args.agent}: {agent.layout.output} output, {len(rows)} starts x {args.seconds} s, bound {bound:g}")
    print("action | share beyond the bound | median |output| | noise std")
    for index, name in enumerate(agent.action_names):
        column = np.abs(outputs[:, index])
        print(f"{name} | {(column > bound).mean():.2f} | {np.median(column):.2f} | {noise[index]:.3f}")


if __name__ == "__main__":
    main()
