"""Copy trained agents into the package (``src/asvdock/data/agents``) under their bundled names.

    python benchmarks/bundle_agents.py --runs runs

Which run becomes which bundled agent is the table below; docs/results.md says the
same. Agents trained on a variant phase get ``evaluate_on`` (the thesis phase they
vary) in their metadata, so that ``asvdock evaluate LP5`` judges them on LP5.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from asvdock.agents import load_agent
from asvdock.config import data_path

BUNDLE = {
    "LP1-a": ("bundle/LP1-a-precise/agent.safetensors", "LP1-a"),
    "LP1-a-thesis": ("bundle/LP1-a/agent.safetensors", None),
    "LP1-eta": ("bundle/LP1-eta-precise/agent.safetensors", "LP1-eta"),
    "LP1-eta-thesis": ("bundle/LP1-eta/agent.safetensors", None),
    "LP2-a": ("bundle/LP2-a-precise/agent.safetensors", "LP2-a"),
    "LP2-a-thesis": ("bundle/LP2-a/agent.safetensors", None),
    "LP2-eta": ("bundle/LP2-eta-precise/agent.safetensors", "LP2-eta"),
    "LP2-eta-thesis": ("bundle/LP2-eta/agent.safetensors", None),
    "LP3": ("bundle/LP3/agent.safetensors", None),
    "LP3-precise": ("bundle/LP3-precise/agent.safetensors", "LP3"),
    "LP4": ("lp4-precise-4M.safetensors", "LP4"),
    "LP4-thesis": ("bundle/LP4/agent.safetensors", None),
    "LP4-penalty": ("lp4-penalty-strong/agent.safetensors", "LP4-penalty"),
    "LP4-penalty-thesis": ("bundle/LP4-penalty/agent.safetensors", None),
    "LP5": ("lp5-precise-3M.safetensors", "LP5"),
    "LP5-thesis": ("bundle/LP5/agent.safetensors", None),
}
"""Bundled name -> (agent file under --runs, thesis phase to evaluate on if trained on a variant).

``runs/bundle`` is ``asvdock curriculum --config configs/bundled-agents.toml --out runs/bundle`` followed by
``asvdock curriculum --config configs/precise-agents.toml --out runs/bundle`` (the precise variants);
``runs/lp4-penalty-strong`` is ``asvdock train --config configs/lp4-penalty-strong.toml`` (after the
LP4-precise run was continued to 7 M steps, which it starts from);
``runs/lp4-precise`` and ``runs/lp5-precise`` are ``asvdock train --config configs/lp4-precise.toml``
and ``configs/lp5-precise.toml``. ``lp4-precise-4M.safetensors`` and ``lp5-precise-3M.safetensors``
are the agents those runs wrote at their configured 4 M and 3 M steps, copied aside before the runs
were continued (``--resume --steps``) to 7 M and 6 M, which scored lower on 200 seeded starts
(LP4: 91.5 % against 96.0 %; LP5: 84.0 % against 85.5 %).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("runs"))
    args = parser.parse_args()
    folder = data_path("agents")
    folder.mkdir(parents=True, exist_ok=True)
    for name, (run, evaluate_on) in BUNDLE.items():
        agent = load_agent(args.runs / run)
        if evaluate_on:
            agent.metadata["evaluate_on"] = evaluate_on
        path = agent.save(folder / f"{name}.safetensors")
        print(f"{name}: {args.runs / run} ({agent.metadata['trained_steps']:,} steps) -> {path}")


if __name__ == "__main__":
    main()
