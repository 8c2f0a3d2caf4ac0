"""How strongly a PPO agent's actor reads each input: the norm of its first layer's weights per input.

    python experiments/agent-analysis/input_weights.py LP3 runs/lp3-walls/agent.safetensors

For each agent (a bundled name or an agent file) prints, per observation, the Euclidean norm of the
column of the actor's first linear layer that multiplies it. The network sees each input normalised
(``Agent.normalise``), so the norms are comparable across inputs: an input added at zero weight (a
variant's new inputs, docs/training.md) that training has not taken up keeps a norm near 0. Used in
experiments/training-studies/configs/README.md.
"""

from __future__ import annotations

import argparse

from torch import nn

from asvdock.agents.files import load_agent


def input_weight_norms(agent) -> dict[str, float]:
    """Norm of the actor's first-layer weight column of each input, by observation name."""
    first = next(module for module in agent.actor if isinstance(module, nn.Linear))
    norms = first.weight.detach().norm(dim=0).numpy()
    return dict(zip(agent.observation_names, (float(norm) for norm in norms), strict=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agents", nargs="+", help="bundled agent names or agent files")
    for source in parser.parse_args().agents:
        norms = input_weight_norms(load_agent(source))
        print(f"{source}: " + ", ".join(f"{name} {norm:.2f}" for name, norm in norms.items()))


if __name__ == "__main__":
    main()
